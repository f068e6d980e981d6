"""The simulated robot: the project's URDF as a MuJoCo model on its terrain.

The model is compiled from the same URDF file hexrun reads (no second description of the
robot), then edited through ``mujoco.MjSpec``:

- a free joint on the base link (the URDF's base is fixed to the world);
- a floor plane and the terrain (:mod:`hexsim.world.terrain`: low-friction plates, a slab
  with a hole, a slope as turned gravity);
- rubber-like friction on the sphere feet, with contact ``priority`` 1 (plates have 2, so a
  foot on a plate really gets the plate's friction);
- elliptic friction cones with a high ``impratio``: MuJoCo's soft contacts otherwise let
  loaded stance feet creep by millimetres per stance;
- one position servo per hexrun joint, modelled on the Dynamixel AX series: torque limited
  to the URDF's ``effort`` (or the config's), a proportional gain that reaches that torque
  at the compliance angle (the AX's compliance slope), no derivative term, and a back-EMF
  damping ``effort / velocity`` on the joint so that a saturated servo cannot exceed the
  URDF's ``velocity`` (the motor's torque-speed line), and optionally gear backlash: a free
  hinge of the configured play between the servo's joint and its link;
- an IMU site on the base link with ``framequat`` and ``gyro`` sensors;
- the implicitfast integrator.

:func:`build_sim` returns a :class:`hexsim.world.sim.Sim` that runs the compiled model; the
simulation parameters are a :class:`hexsim.world.config.SimConfig`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from hexrun.config import HexstabConfig
from hexrun.errors import SimulationError
from hexrun.model.robot import Robot, build_robot
from hexsim.world.config import SimConfig
from hexsim.world.sim import (
    BASE_JOINT,
    FLOOR_GEOM,
    IMU_GYRO_SENSOR,
    IMU_QUAT_SENSOR,
    IMU_SITE,
    PLAY_SUFFIX,
    Sim,
)
from hexsim.world.terrain import SLAB_EXTENT, SLAB_GEOM, Terrain, plate_geom_name

_ROBOT_BIT, _GROUND_BIT = 1, 2  # contype/conaffinity bits
_FOOT_PRIORITY, _PLATE_PRIORITY = 1, 2


def build_sim(config: HexstabConfig, sim: SimConfig | None = None, *,
              robot: Robot | None = None) -> Sim:
    """Compile the robot's URDF into a MuJoCo model with floor, servos and IMU.

    Args:
        config: the hexstab config (URDF, legs, foot frames, nominal stance).
        sim: simulation parameters (defaults: ``SimConfig()``).
        robot: the hexrun robot of ``config`` if already built (saves building it again).

    Raises:
        ConfigError: the config does not describe a buildable robot.
        SimulationError: MuJoCo cannot load or compile the model, or the URDF lacks what the
            simulator needs (a base link, named joints, sphere feet at the foot frames).
    """
    sim = SimConfig() if sim is None else sim
    robot = build_robot(config) if robot is None else robot
    spec = build_spec(config, sim, robot)
    try:
        model = spec.compile()
    except Exception as exc:  # MuJoCo reports compile failures as ValueError
        raise SimulationError(f"MuJoCo cannot compile the model of {config.robot.urdf_path}: "
                              f"{exc}") from exc
    return Sim(model, robot, config, sim)


def build_spec(config: HexstabConfig, sim: SimConfig, robot: Robot) -> mujoco.MjSpec:
    """The edited (uncompiled) MuJoCo spec; see the module docstring for what is added."""
    rc = config.robot
    spec = _load_urdf(Path(rc.urdf_path))
    spec.option.timestep = sim.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = (mujoco.mjtCone.mjCONE_ELLIPTIC if sim.cone == "elliptic"
                        else mujoco.mjtCone.mjCONE_PYRAMIDAL)
    spec.option.impratio = sim.impratio
    spec.option.noslip_iterations = sim.noslip_iterations
    spec.option.gravity = list(sim.terrain.gravity())

    base = spec.body(rc.base_link)
    if base is None:
        raise SimulationError(f"the URDF has no body '{rc.base_link}' (bodies: "
                              f"{', '.join(b.name for b in spec.bodies if b.name)})")
    if base.parent.name != spec.worldbody.name or base.first_joint() is not None:
        raise SimulationError(f"base link '{rc.base_link}' must be the URDF's fixed root link")
    base.add_freejoint(name=BASE_JOINT)
    if sim.payload > 0:  # a mass the URDF (and so hexrun's model) does not know
        load = base.add_body(name="payload", pos=list(sim.payload_pos))
        load.explicitinertial = True
        load.mass = sim.payload
        load.inertia = [sim.payload * 2.5e-4] * 3  # a ~5 cm block

    robot_affinity = _ROBOT_BIT if sim.self_collision else 0
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = _ROBOT_BIT, robot_affinity
    for leg, frame in zip(robot.model.leg_names, rc.foot_frames, strict=True):
        foot = _foot_geom(spec, frame, leg)
        foot.name = f"{leg}_foot"
        foot.priority = _FOOT_PRIORITY
        foot.condim = sim.foot_condim
        foot.friction = [sim.foot_friction, 0.02, 0.01]
    spec.worldbody.add_geom(
        name=FLOOR_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05],
        friction=[sim.foot_friction, 0.02, 0.01], contype=_GROUND_BIT, conaffinity=_ROBOT_BIT)
    add_terrain(spec, sim.terrain, plate_priority=_PLATE_PRIORITY, contype=_GROUND_BIT,
                conaffinity=_ROBOT_BIT, friction=sim.foot_friction)

    for name, velocity in zip(robot.model.joint_names, robot.model.velocity_limit, strict=True):
        _add_servo(spec, name, float(velocity), sim)

    base.add_site(name=IMU_SITE, pos=list(sim.imu_pos), size=[0.01, 0.01, 0.01])
    spec.add_sensor(name=IMU_QUAT_SENSOR, type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=IMU_SITE)
    spec.add_sensor(name=IMU_GYRO_SENSOR, type=mujoco.mjtSensor.mjSENS_GYRO,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=IMU_SITE)
    return spec


def _load_urdf(path: Path) -> mujoco.MjSpec:
    """Parse the URDF with MuJoCo, keeping every link as a body (fusestatic off: the base
    link and the foot-tip frames must survive) and resolving meshes next to the file."""
    try:
        root = ET.fromstring(path.read_text(encoding="utf-8"))
    except (OSError, ET.ParseError) as exc:
        raise SimulationError(f"cannot read the URDF {path}: {exc}") from exc
    ext = root.find("mujoco")
    if ext is None:
        ext = ET.SubElement(root, "mujoco")
    compiler = ext.find("compiler")
    if compiler is None:
        compiler = ET.SubElement(ext, "compiler")
    compiler.set("fusestatic", "false")
    compiler.set("discardvisual", "true")
    compiler.attrib.setdefault("meshdir", str(path.parent))
    try:
        return mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    except Exception as exc:  # MuJoCo reports parse failures as ValueError
        raise SimulationError(f"MuJoCo cannot load the URDF {path}: {exc}") from exc


def _foot_geom(spec: mujoco.MjSpec, frame: str, leg: str) -> mujoco.MjsGeom:
    """The sphere geom centred on the foot frame (in the frame's body or its parent)."""
    body = spec.body(frame)
    if body is None:
        raise SimulationError(f"leg '{leg}': the URDF has no foot frame '{frame}'")
    candidates = [(g, np.linalg.norm(g.pos)) for g in body.geoms]
    offset = np.asarray(body.pos)
    candidates += [(g, np.linalg.norm(np.asarray(g.pos) - offset)) for g in body.parent.geoms]
    spheres = [(g, dist) for g, dist in candidates if g.type == mujoco.mjtGeom.mjGEOM_SPHERE]
    if not spheres:
        raise SimulationError(f"leg '{leg}': no sphere collision geom at foot frame '{frame}'")
    geom, dist = min(spheres, key=lambda gd: gd[1])
    if dist > 1e-3:
        raise SimulationError(f"leg '{leg}': the nearest sphere is {dist * 1000:.1f} mm from "
                              f"foot frame '{frame}'; the foot-tip frame must be its centre")
    return geom


def _add_servo(spec: mujoco.MjSpec, name: str, velocity: float, sim: SimConfig) -> None:
    """A position servo on joint ``name`` (see SimConfig for the AX-18A model); ``velocity``
    is the URDF's velocity limit [rad/s] (MuJoCo's URDF importer does not keep it)."""
    joint = spec.joint(name)
    if joint is None or joint.type != mujoco.mjtJoint.mjJNT_HINGE:
        raise SimulationError(f"joint '{name}' is not a revolute joint of the URDF")
    effort = float(joint.actfrcrange[1])  # the importer stores the URDF effort here
    limit = sim.force_limit if sim.force_limit is not None else effort
    if not limit > 0:
        raise SimulationError(f"joint '{name}' has no effort limit in the URDF; "
                              "set SimConfig.force_limit")
    joint.actfrcrange = [-limit, limit]
    joint.armature = sim.armature
    if sim.back_emf:
        if not (math.isfinite(velocity) and velocity > 0):
            raise SimulationError(f"joint '{name}' has no velocity limit in the URDF; "
                                  "set SimConfig.back_emf = False")
        # damping is a polynomial (array) in MuJoCo 4 and a scalar before; its first entry
        # is the linear coefficient either way
        damping = np.atleast_1d(np.array(joint.damping, dtype=float))
        damping[0] = max(damping[0], limit / velocity)
        joint.damping = damping if np.ndim(joint.damping) else float(damping[0])
    if sim.backlash > 0:  # the gear play: a free hinge between the servo and its link
        play = joint.parent.add_joint(name=f"{name}{PLAY_SUFFIX}", type=joint.type)
        play.axis, play.pos = list(joint.axis), list(joint.pos)
        play.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        play.range = [-sim.backlash / 2, sim.backlash / 2]
        play.frictionloss = 0.005
        play.solref_limit = [2 * sim.timestep, 1.0]  # stiff teeth
    actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    actuator.set_to_position(kp=sim.kp if sim.kp is not None else limit / sim.compliance,
                             kv=sim.kv)
    actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    actuator.forcerange = [-limit, limit]
    lo, hi = (float(v) for v in joint.range)
    if lo < hi and joint.limited != mujoco.mjtLimited.mjLIMITED_FALSE:
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE  # a servo refuses goals
        actuator.ctrlrange = [lo, hi]  # beyond its joint limits


def add_terrain(spec: mujoco.MjSpec, terrain: Terrain, *, plate_priority: int, contype: int,
                conaffinity: int, friction: float) -> list[str]:
    """Add the slab around a hole and the plates to the world body of ``spec``.

    Args:
        plate_priority: contact priority of the plates; must exceed the feet's.
        contype, conaffinity: collision bits, as for the floor.
        friction: sliding friction of the slab (the floor's) [-].

    Returns:
        The names of the slab geoms (ground, like the plane).
    """
    slab: list[str] = []
    if terrain.hole is not None:
        h = terrain.hole
        (cx, cy), (sx, sy), e = h.centre, h.size, SLAB_EXTENT
        # four boxes around the opening: behind and ahead (full width), left and right
        boxes = ((cx - (e + sx / 2) / 2, cy, (e - sx / 2) / 2, e),
                 (cx + (e + sx / 2) / 2, cy, (e - sx / 2) / 2, e),
                 (cx, cy + (e + sy / 2) / 2, sx / 2, (e - sy / 2) / 2),
                 (cx, cy - (e + sy / 2) / 2, sx / 2, (e - sy / 2) / 2))
        for i, (x, y, hx, hy) in enumerate(boxes):
            name = f"{SLAB_GEOM}_{i}"
            spec.worldbody.add_geom(
                name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, h.depth / 2],
                pos=[x, y, h.depth / 2], friction=[friction, 0.02, 0.01], contype=contype,
                conaffinity=conaffinity, rgba=[0.55, 0.5, 0.45, 1.0])
            slab.append(name)
    for i, plate in enumerate(terrain.plates):
        half = [plate.size[0] / 2, plate.size[1] / 2, plate.thickness / 2]
        spec.worldbody.add_geom(
            name=plate_geom_name(i), type=mujoco.mjtGeom.mjGEOM_BOX, size=half,
            pos=[plate.centre[0], plate.centre[1], terrain.surface + plate.thickness / 2],
            friction=[plate.friction, 0.005 * plate.friction, 0.0001 * plate.friction],
            priority=plate_priority, contype=contype, conaffinity=conaffinity, condim=3,
            rgba=[0.75, 0.78, 0.82, 1.0])
    return slab

"""The running simulator: a compiled MuJoCo model and its state in hexrun's terms.

:func:`hexsim.world.model.build_sim` compiles the robot and returns a :class:`Sim`; this
module reads and drives it (joint targets, stepping, the true state, contacts, the IMU
sensors). The names below are the contract between the model builder and the simulator.

Frames: the world is aligned with the ground plane (z up from it; on a slope gravity is
turned instead, :mod:`hexsim.world.terrain`), so it is the paper's frame L; at reset B's
heading is the world's +x, so B's roll and pitch about L follow hexrun's convention
``R_local_body = Ry(pitch) Rx(roll)`` (positive pitch: nose down; positive roll: left side
up). The IMU, like a real one, reads B's orientation against gravity. Joint arrays are in
hexrun's joint order (``robot.model.joint_names``).
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from hexrun.config import HexstabConfig
from hexrun.errors import SimulationError
from hexrun.geometry import quaternion_multiply, roll_pitch_from_quaternions
from hexrun.model.robot import Robot
from hexsim.world.config import SimConfig
from hexsim.world.terrain import SLAB_GEOM, plate_geom_name

FLOOR_GEOM = "floor"
IMU_SITE = "imu"
IMU_QUAT_SENSOR = "imu_quat"
IMU_GYRO_SENSOR = "imu_gyro"
BASE_JOINT = "base_free"
PLAY_SUFFIX = "_play"
"""A joint's gear-play hinge is named after it with this suffix (when the world has backlash)."""


class ImuReading(NamedTuple):
    """The IMU site's true orientation and angular velocity.

    Attributes:
        quat: (4,) orientation of B in a gravity-aligned frame, (w, x, y, z).
        gyro: (3,) angular velocity of B in B [rad/s].
    """

    quat: np.ndarray
    gyro: np.ndarray


class FootContacts(NamedTuple):
    """Which feet touch what, in leg order: floor (L,) bool (the plane or the slab),
    plate (L,) bool (any plate)."""

    floor: np.ndarray
    plate: np.ndarray


class Sim:
    """A compiled model and its state, addressed in hexrun's terms (joint order, legs).

    Built by :func:`build_sim`. Readers always see the current state: after stepping, derived
    quantities (frames, contacts, sensors) are recomputed on first use.

    Attributes:
        model, data: the MuJoCo model and data (for viewers and diagnostics).
        robot: the hexrun robot (kinematic model, nominal stance).
        config, sim_config: what it was built from.
        joint_names: (nq,) joint names in hexrun order; every joint array follows it.
        legs: leg names in hexrun order; every per-leg array follows it.
        foot_radius: (L,) radius of each sphere foot [m].
    """

    def __init__(self, model: mujoco.MjModel, robot: Robot, config: HexstabConfig,
                 sim_config: SimConfig) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.robot = robot
        self.config = config
        self.sim_config = sim_config
        self.joint_names: tuple[str, ...] = tuple(robot.model.joint_names)
        self.legs: tuple[str, ...] = tuple(robot.model.leg_names)
        m = model
        jids = [m.joint(n).id for n in self.joint_names]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jids])
        self._dadr = np.array([m.jnt_dofadr[j] for j in jids])
        play = [m.joint(n + PLAY_SUFFIX).id for n in self.joint_names] \
            if sim_config.backlash > 0 else []
        self._play_q = np.array([m.jnt_qposadr[j] for j in play], dtype=int)
        self._play_d = np.array([m.jnt_dofadr[j] for j in play], dtype=int)
        self._act = np.array([m.actuator(n).id for n in self.joint_names])
        base_joint = m.joint(BASE_JOINT).id
        self._base_q = int(m.jnt_qposadr[base_joint])
        self._base_v = int(m.jnt_dofadr[base_joint])
        self._base_body = m.body(config.robot.base_link).id
        self._foot_body = np.array([m.body(f).id for f in config.robot.foot_frames])
        self._foot_geom = np.array([m.geom(f"{leg}_foot").id for leg in self.legs])
        self.foot_radius = m.geom_size[self._foot_geom, 0].copy()
        self.foot_radius.setflags(write=False)
        terrain = sim_config.terrain
        self._ground = np.array([m.geom(FLOOR_GEOM).id] + [
            g for g in range(m.ngeom) if (m.geom(g).name or "").startswith(SLAB_GEOM)])
        self._plates = np.array([m.geom(plate_geom_name(i)).id
                                 for i in range(len(terrain.plates))], dtype=int)
        self._q_gravity = terrain.quat_gravity_world()
        self._base_force = np.zeros(6)
        self._body_geoms = np.nonzero(m.geom_bodyid == self._base_body)[0]
        self._quat_adr = int(m.sensor_adr[m.sensor(IMU_QUAT_SENSOR).id])
        self._gyro_adr = int(m.sensor_adr[m.sensor(IMU_GYRO_SENSOR).id])
        self._steps = 0
        self._fresh = self._imu_fresh = False
        self.reset()

    @property
    def actuated_joint_names(self) -> tuple[str, ...]:
        """The joint each actuator of the model drives, in actuator order."""
        m = self.model
        return tuple(m.joint(int(m.actuator_trnid[i, 0])).name for i in range(m.nu))

    @property
    def total_mass(self) -> float:
        """Mass of the simulated robot [kg]."""
        return float(self.model.body_subtreemass[self._base_body])

    # ------------------------------------------------------------------ time
    @property
    def dt(self) -> float:
        """Physics step [s]."""
        return float(self.model.opt.timestep)

    @property
    def steps(self) -> int:
        """Physics steps since the last reset."""
        return self._steps

    @property
    def time(self) -> float:
        """Simulated time since the last reset (after settling) [s]."""
        return self._steps * self.dt

    # ------------------------------------------------------------------ driving
    def reset(self, q: np.ndarray | None = None, *, base_xy: tuple[float, float] = (0.0, 0.0),
              settle_time: float | None = None) -> None:
        """Stand the robot at joints ``q`` (default: the nominal stance) and let it settle.

        B starts level with the ground, heading +x, at ``base_xy`` [m], just high enough that
        no foot penetrates the terrain; the servos hold ``q`` for ``settle_time`` [s]
        (default ``SimConfig.settle_time``). The clock then restarts at 0.

        Raises:
            SimulationError: ``q`` has the wrong shape, or the simulation diverges.
        """
        q = self.robot.q_nominal if q is None else self._check_q(q)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self._base_q:self._base_q + 7] = [base_xy[0], base_xy[1], 0.0, 1.0, 0, 0, 0]
        d.qpos[self._qadr] = q
        mujoco.mj_kinematics(m, d)
        centres = d.geom_xpos[self._foot_geom]  # (L, 3)
        ground = self.sim_config.terrain.height_at(centres[:, :2])
        d.qpos[self._base_q + 2] = float(np.max(ground + self.foot_radius - centres[:, 2]))
        d.ctrl[self._act] = q
        self._fresh = self._imu_fresh = False
        settle = self.sim_config.settle_time if settle_time is None else settle_time
        self.step(round(settle / self.dt))
        d.time = 0.0
        self._steps = 0

    def set_base_pose(self, pos: np.ndarray, quat: np.ndarray) -> None:
        """Place B at ``pos`` (3,) [m] with orientation ``quat`` (4,) (w, x, y, z), joints and
        velocities unchanged, without stepping (for scenario set-up and tests)."""
        pos, quat = np.asarray(pos, dtype=float), np.asarray(quat, dtype=float)
        if pos.shape != (3,) or quat.shape != (4,) or not (np.all(np.isfinite(pos)) and np.all(
                np.isfinite(quat))) or not np.linalg.norm(quat) > 0:
            raise SimulationError("a base pose is a finite position (3,) [m] and a non-zero "
                                  "quaternion (4,) (w, x, y, z)")
        self.data.qpos[self._base_q:self._base_q + 3] = pos
        self.data.qpos[self._base_q + 3:self._base_q + 7] = quat / np.linalg.norm(quat)
        self._fresh = self._imu_fresh = False

    def set_base_force(self, force: np.ndarray, at_in_body: np.ndarray | None = None) -> None:
        """Push B with ``force`` (3,) [N] in the world, applied at the point ``at_in_body``
        (3,) [m] of B (default: B's centre of mass) until changed; zeros end the push."""
        f = np.asarray(force, dtype=float)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise SimulationError("a push is a finite force (3,) [N]")
        self._forward()
        d, b = self.data, self._base_body
        torque = np.zeros(3)
        if at_in_body is not None:
            point = d.xpos[b] + d.xmat[b].reshape(3, 3) @ np.asarray(at_in_body, dtype=float)
            torque = np.cross(point - d.xipos[b], f)  # xfrc_applied acts at the body's CoM
        d.xfrc_applied[b] = np.concatenate([f, torque])

    def set_targets(self, q: np.ndarray) -> None:
        """Servo goal positions (nq,) [rad], hexrun joint order; clipped to the joint ranges."""
        self.data.ctrl[self._act] = self._check_q(q)

    def targets(self) -> np.ndarray:
        """The current servo goal positions (nq,) [rad]."""
        return self.data.ctrl[self._act].copy()

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps in one call (no Python in between).

        Raises:
            SimulationError: the simulation diverged (MuJoCo's bad-acceleration warning).
        """
        if n <= 0:
            return
        d = self.data
        bad = mujoco.mjtWarning.mjWARN_BADQACC
        before = int(d.warning[bad].number)
        mujoco.mj_step(self.model, d, n)
        self._steps += n
        self._fresh = self._imu_fresh = False
        if int(d.warning[bad].number) != before or not np.all(np.isfinite(d.qpos)):
            raise SimulationError(f"the simulation diverged near t = {self.time:.3f} s "
                                  "(try a smaller timestep)")

    # ------------------------------------------------------------------ reading the state
    def q(self) -> np.ndarray:
        """True joint angles (nq,) [rad]: each link's angle (the servo's and its gear play)."""
        q = self.data.qpos[self._qadr].copy()
        if self._play_q.size:
            q += self.data.qpos[self._play_q]
        return q

    def qvel(self) -> np.ndarray:
        """True joint velocities (nq,) [rad/s] (of the links, as :meth:`q`)."""
        v = self.data.qvel[self._dadr].copy()
        if self._play_d.size:
            v += self.data.qvel[self._play_d]
        return v

    def joint_torques(self) -> np.ndarray:
        """Servo torques (nq,) [N m] of the last step."""
        return self.data.actuator_force[self._act].copy()

    def base_pos(self) -> np.ndarray:
        """Origin of B in the world (3,) [m]."""
        return self.data.qpos[self._base_q:self._base_q + 3].copy()

    def base_quat(self) -> np.ndarray:
        """Orientation of B in the world (4,), (w, x, y, z)."""
        return self.data.qpos[self._base_q + 3:self._base_q + 7].copy()

    def roll_pitch(self) -> tuple[float, float]:
        """True roll and pitch of B about L [rad] (hexrun's convention, see module docs)."""
        roll, pitch = roll_pitch_from_quaternions(self.base_quat())
        return float(roll), float(pitch)

    def imu(self) -> ImuReading:
        """The IMU site's framequat and gyro sensors for the current state."""
        if not (self._fresh or self._imu_fresh):
            # The IMU's two sensors need only frames and velocities: about 1/6 of mj_forward.
            m, d = self.model, self.data
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_comVel(m, d)
            mujoco.mj_sensorPos(m, d)
            mujoco.mj_sensorVel(m, d)
            self._imu_fresh = True
        s = self.data.sensordata
        quat = s[self._quat_adr:self._quat_adr + 4]
        if self._q_gravity[1] != 0.0:  # a slope: the world is the ground, the IMU knows up
            quat = quaternion_multiply(self._q_gravity, quat)
        return ImuReading(np.array(quat), s[self._gyro_adr:self._gyro_adr + 3].copy())

    def tips_in_world(self) -> np.ndarray:
        """Foot tips (L, 3) in the world [m]: the foot frames (sphere centres)."""
        self._forward()
        return self.data.xpos[self._foot_body].copy()

    def foot_contacts(self) -> FootContacts:
        """Which feet touch the floor (or slab) and which a plate."""
        self._forward()
        pairs = self._contact_pairs()
        floor = np.zeros(len(self.legs), dtype=bool)
        plate = np.zeros(len(self.legs), dtype=bool)
        for i, g in enumerate(self._foot_geom):
            touching = pairs[np.any(pairs == g, axis=1)]
            floor[i] = bool(np.any(np.isin(touching, self._ground)))
            plate[i] = bool(np.any(np.isin(touching, self._plates)))
        return FootContacts(floor, plate)

    def body_touches_floor(self) -> bool:
        """True when a geom of the base link touches the terrain (a topple)."""
        self._forward()
        pairs = self._contact_pairs()
        ground = np.isin(pairs, np.concatenate([self._ground, self._plates]))
        body = np.isin(pairs, self._body_geoms)
        return bool(np.any((ground[:, 0] & body[:, 1]) | (ground[:, 1] & body[:, 0])))

    # ------------------------------------------------------------------ helpers
    def _check_q(self, q: np.ndarray) -> np.ndarray:
        arr = np.asarray(q, dtype=float)
        if arr.shape != (len(self.joint_names),) or not np.all(np.isfinite(arr)):
            raise SimulationError(f"joint targets must be {len(self.joint_names)} finite "
                                  f"angles [rad] in hexrun order, got shape {arr.shape}")
        return arr

    def _contact_pairs(self) -> np.ndarray:
        d = self.data
        return np.asarray(d.contact.geom[:d.ncon]).reshape(-1, 2)

    def _forward(self) -> None:
        # mj_step leaves frames, contacts and sensors at the state before its last
        # integration; recompute them for the current qpos/qvel (the trajectory is unchanged).
        if not self._fresh:
            mujoco.mj_forward(self.model, self.data)
            self._fresh = True

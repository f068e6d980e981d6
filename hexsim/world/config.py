"""Simulation parameters of the world: physics step, contacts, the servo model, the terrain and
the IMU site (the robot itself comes from the URDF and the hexstab config). Each field that the
``[sim]`` table sets is declared with its key, unit, bounds and meaning."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hexrun.config.param import (
    BOOLEAN,
    INTEGER,
    NUMBERS,
    STRING,
    check_params,
    param,
    params_of,
    si_unit,
)
from hexrun.errors import ConfigError
from hexsim.units import DEG, KG, MM, S
from hexsim.world.terrain import Terrain

CONES = ("elliptic", "pyramidal")
CONDIMS = (3, 4, 6)


@dataclass(frozen=True)
class SimConfig:
    """Simulation parameters (the robot itself comes from the URDF and the hexstab config).

    Attributes:
        terrain: plates, a hole and a slope (default: the plain level plane); set by the
            experiment's scenario, not by a key.
    """

    timestep: float = param("timestep_s", "physics step", S, lo=0, lo_open=True, hi=0.01,
                            default=0.002)
    foot_friction: float = param(
        "foot_friction", "sliding friction of the feet (rubber on a dry floor); the floor uses "
        "the same value", lo=0, lo_open=True, hi=3, default=0.9)
    foot_condim: int = param(
        "foot_condim", "contact dimensionality of the feet (3: sliding friction only; 4, 6 "
        "add torsional and rolling friction)", kind=INTEGER, choices=CONDIMS, default=3)
    cone: str = param("cone", "the friction cones", kind=STRING, choices=CONES,
                      default="elliptic")
    impratio: float = param(
        "impratio", "frictional-to-normal impedance ratio (elliptic cones); high values stop "
        "creep", lo=1, default=100.0)
    noslip_iterations: int = param(
        "noslip_iterations", "MuJoCo's noslip post-processing iterations (0: off; removes the "
        "remaining creep at about 40 % more cost per step)", kind=INTEGER, lo=0, default=0)
    compliance: float = param(
        "servo_compliance_deg", "the goal error at which a servo gives its full torque: its "
        "stiffness is torque limit / compliance (a Dynamixel AX's compliance slope)", DEG,
        lo=0, lo_open=True, hi=115, default=0.16)
    kp: float | None = param(
        "servo_kp_nm_rad", "servo stiffness, overriding `servo_compliance_deg`",
        si_unit("N m/rad"), lo=0, lo_open=True, default=None,
        default_text="from `servo_compliance_deg`")
    kv: float = param("servo_kv_nm_s_rad", "servo derivative gain (the AX is "
                      "proportional-only: 0)", si_unit("N m s/rad"), lo=0, default=0.0)
    armature: float = param(
        "armature_kg_m2", "reflected rotor inertia per joint (a ~1 g cm^2 rotor through the "
        "254:1 gearbox is about 0.006)", si_unit("kg m^2"), lo=0, default=0.006)
    back_emf: bool = param(
        "back_emf", "joint damping at least effort / velocity of the URDF limits, so a "
        "saturated servo's speed is capped at the URDF velocity", kind=BOOLEAN, default=True)
    force_limit: float | None = param(
        "servo_torque_nm", "servo torque limit", si_unit("N m"), lo=0, lo_open=True,
        default=None, default_text="each joint's URDF effort")
    backlash: float = param(
        "backlash_deg", "gear play of every servo (0: none): the link turns freely this much "
        "about the servo's output; the encoder reads the link", DEG, lo=0, hi=11.5,
        default=0.0)
    payload: float = param(
        "payload_kg", "extra mass on the body that the URDF does not know (the model hexrun "
        "predicts with is then wrong by that much)", KG, lo=0, hi=100, default=0.0)
    payload_pos: tuple[float, float, float] = param(
        "payload_pos_mm", "where that mass sits in B", MM, kind=NUMBERS, n=3,
        unit_text="mm, 3 values", default=(0.0, 0.0, 0.0))
    terrain: Terrain = field(default_factory=Terrain)
    imu_pos: tuple[float, float, float] = param(
        "imu_pos_mm", "IMU site position in B", MM, kind=NUMBERS, n=3,
        unit_text="mm, 3 values", default=(0.0, 0.0, 0.0))
    settle_time: float = param("settle_s", "how long a reset lets the robot settle under its "
                               "servos", S, lo=0, default=1.0)
    self_collision: bool = param(
        "self_collision", "let the robot's links collide with each other (parent-child pairs "
        "never do)", kind=BOOLEAN, default=False)

    def __post_init__(self) -> None:
        check_params("sim", self, SIM_PARAMS)
        for name in ("imu_pos", "payload_pos"):
            pos = tuple(float(v) for v in getattr(self, name))
            if len(pos) != 3 or not all(math.isfinite(v) for v in pos):
                raise ConfigError(f"sim.{name}", getattr(self, name), "three finite numbers [m]")
            object.__setattr__(self, name, pos)


SIM_PARAMS = params_of(SimConfig)
"""The ``[sim]`` keys of the physics."""

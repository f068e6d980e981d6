"""The slipping obstacle: a thin low-friction plate on the floor, and where to put it.

The paper's experiment (section 3.5) lets one leg step on a small aluminium plate with a low
friction coefficient while the robot walks a straight tripod gait. Here the plate is a thin
box lying on the floor. Its contacts use the plate's own friction because the plate geom has
a higher contact ``priority`` than the feet (MuJoCo otherwise takes the element-wise maximum
of the two geoms' friction, and a slippery plate would silently do nothing).

:func:`plate_for_leg` places the plate where a chosen leg's foot will land on its n-th
touchdown, predicted from the kinematic gait.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hexrun.errors import ConfigError
from hexsim.gait import TripodGait

PLATE_GEOM = "slip_plate"
"""Name of the plate geom in the MuJoCo model."""


@dataclass(frozen=True)
class PlateConfig:
    """A thin low-friction box lying on the floor, axis-aligned in the world.

    Attributes:
        centre: (x, y) of the plate's centre in the world [m].
        size: (x, y) full edge lengths [m].
        thickness: height of its top surface above the floor [m]; thin, so feet step on
            it without tripping (the swing lift is tens of mm).
        friction: sliding friction coefficient of every contact with the plate [-].
    """

    centre: tuple[float, float]
    size: tuple[float, float] = (0.16, 0.16)
    thickness: float = 0.002
    friction: float = 0.1

    def __post_init__(self) -> None:
        for name, n in (("centre", 2), ("size", 2)):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != n or not all(math.isfinite(x) for x in v):
                raise ConfigError(f"plate.{name}", getattr(self, name), f"{n} finite numbers [m]")
            object.__setattr__(self, name, v)
        if not all(x > 0 for x in self.size):
            raise ConfigError("plate.size", self.size, "two positive edge lengths [m]")
        if not (math.isfinite(self.thickness) and 0 < self.thickness <= 0.02):
            raise ConfigError("plate.thickness", self.thickness, "a value in (0, 0.02] [m]")
        if not (math.isfinite(self.friction) and 0 < self.friction <= 2):
            raise ConfigError("plate.friction", self.friction, "a value in (0, 2]")

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world points [m] -> (...,) True where the point is over the plate."""
        p = np.asarray(xy, dtype=float)
        half = np.asarray(self.size) / 2
        return np.all(np.abs(p - np.asarray(self.centre)) <= half, axis=-1)


def add_plate(spec: mujoco.MjSpec, plate: PlateConfig, *, priority: int,
              contype: int, conaffinity: int) -> None:
    """Add the plate to the world body of ``spec`` as geom :data:`PLATE_GEOM`.

    Args:
        priority: contact priority; must exceed the feet's so the plate's friction applies.
        contype, conaffinity: collision bits, as for the floor.
    """
    half = [plate.size[0] / 2, plate.size[1] / 2, plate.thickness / 2]
    spec.worldbody.add_geom(
        name=PLATE_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX, size=half,
        pos=[plate.centre[0], plate.centre[1], plate.thickness / 2],
        friction=[plate.friction, 0.005 * plate.friction, 0.0001 * plate.friction],
        priority=priority, contype=contype, conaffinity=conaffinity, condim=3,
        rgba=[0.75, 0.78, 0.82, 1.0],
    )


def touchdown_xy(gait: TripodGait, leg: str, n: int, *, base_xy: tuple[float, float] = (0.0, 0.0),
                 speed: float | None = None) -> np.ndarray:
    """Where ``leg``'s foot lands on its n-th touchdown (n = 0 is the first) [m, world].

    Assumes the walk the runner does: the robot starts at ``gait.q(0)`` with B at ``base_xy``,
    heading +x of the world, the gait clock starts at t = 0, and B advances along +x at
    ``speed`` (default: the gait's ideal ``body_speed``; a measured speed is better when the
    simulated robot walks slower than its kinematic gait).

    Raises:
        ConfigError: ``leg`` is not a leg of the robot or ``n`` < 0.
    """
    legs = gait.robot.model.leg_names
    if leg not in legs:
        raise ConfigError("plate.leg", leg, f"one of {', '.join(legs)}")
    if n < 0:
        raise ConfigError("plate.touchdown", n, "an integer >= 0")
    i = legs.index(leg)
    tripod = 0 if leg in gait.config.tripods[0] else 1
    # tripod 0 swings in [0.5, 1) and lands at phase 1; tripod 1 swings in [0, 0.5)
    t_land = gait.period * (n + (1.0 if tripod == 0 else 0.5))
    tip_in_body = gait.tips_in_body(0.0 if tripod == 0 else 0.5)[i]  # at +step/2 on landing
    v = gait.body_speed if speed is None else float(speed)
    return np.array([base_xy[0] + v * t_land + tip_in_body[0], base_xy[1] + tip_in_body[1]])


def plate_for_leg(gait: TripodGait, leg: str, n: int = 1, *,
                  base_xy: tuple[float, float] = (0.0, 0.0), speed: float | None = None,
                  size: tuple[float, float] = (0.16, 0.16), thickness: float = 0.002,
                  friction: float = 0.1) -> PlateConfig:
    """A plate centred where ``leg`` lands on its n-th touchdown (see :func:`touchdown_xy`).

    The default n = 1 lets the robot walk one full cycle on plain floor first.
    """
    centre = touchdown_xy(gait, leg, n, base_xy=base_xy, speed=speed)
    return PlateConfig(centre=(float(centre[0]), float(centre[1])), size=size,
                       thickness=thickness, friction=friction)

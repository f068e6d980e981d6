"""The ground the robot walks on: a plane, thin low-friction plates, a hole, a slope.

A plate (the paper's aluminium plate, section 3.5; two of them make an ice patch under two
feet) is a thin box whose contacts get its own friction because its geom has a higher contact
``priority`` than the feet (MuJoCo otherwise takes the larger of the two frictions, and a
slippery plate would do nothing). A hole is a missing foothold: the walking surface is then a
slab ``depth`` thick with a rectangular opening down to the plane. A slope tilts all of it
about the walking direction: the simulator's world stays aligned with the ground and gravity
is turned instead, so the ground plane is the frame L of the paper and the IMU reads the
orientation against gravity (:mod:`hexsim.world.sim`). Where things lie is the experiment's
choice (:mod:`hexsim.experiment.scenario`). Plain data: the MuJoCo geoms are added by
:mod:`hexsim.world.model`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexrun.errors import ConfigError
from hexrun.geometry import quaternion_about_x

PLATE_GEOM = "slip_plate"
"""Name of the (first) plate geom in the MuJoCo model; later ones get ``_1``, ``_2`` ..."""
SLAB_GEOM = "slab"
"""Prefix of the slab geoms around a hole."""
SLAB_EXTENT = 20.0
"""Half-size of the slab around a hole [m]: beyond any walk."""


def plate_geom_name(i: int) -> str:
    """The geom name of plate ``i``."""
    return PLATE_GEOM if i == 0 else f"{PLATE_GEOM}_{i}"


def _pair(value: object, name: str) -> tuple[float, float]:
    v = tuple(float(x) for x in value)  # type: ignore[attr-defined]
    if len(v) != 2 or not all(math.isfinite(x) for x in v):
        raise ConfigError(name, value, "2 finite numbers [m]")
    return v  # type: ignore[return-value]


@dataclass(frozen=True)
class PlateConfig:
    """A thin low-friction box lying on the walking surface, axis-aligned in the world.

    Attributes:
        centre: (x, y) of the plate's centre in the world [m].
        size: (x, y) full edge lengths [m].
        thickness: height of its top surface above the walking surface [m]; thin, so feet
            step on it without tripping (the swing lift is tens of mm).
        friction: sliding friction coefficient of every contact with the plate [-].
    """

    centre: tuple[float, float]
    size: tuple[float, float] = (0.16, 0.16)
    thickness: float = 0.002
    friction: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _pair(self.centre, "plate.centre"))
        object.__setattr__(self, "size", _pair(self.size, "plate.size"))
        if not all(x > 0 for x in self.size):
            raise ConfigError("plate.size", self.size, "two positive edge lengths [m]")
        if not (math.isfinite(self.thickness) and 0 < self.thickness <= 0.02):
            raise ConfigError("plate.thickness", self.thickness, "a value in (0, 0.02] [m]")
        if not (math.isfinite(self.friction) and 0 < self.friction <= 2):
            raise ConfigError("plate.friction", self.friction, "a value in (0, 2]")

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world points [m] -> (...,) True where the point is over the plate."""
        return _inside(xy, self.centre, self.size)


@dataclass(frozen=True)
class Hole:
    """A missing foothold: an opening in a slab ``depth`` thick that covers the plane.

    Attributes:
        centre: (x, y) of the opening's centre [m]. size: (x, y) its edge lengths [m].
        depth: how much lower the plane inside is than the walking surface [m].
    """

    centre: tuple[float, float]
    size: tuple[float, float]
    depth: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _pair(self.centre, "hole.centre"))
        object.__setattr__(self, "size", _pair(self.size, "hole.size"))
        if not all(0 < x < SLAB_EXTENT for x in self.size):
            raise ConfigError("hole.size", self.size, f"two edges in (0, {SLAB_EXTENT}) [m]")
        if not (math.isfinite(self.depth) and 0 < self.depth <= 0.5):
            raise ConfigError("hole.depth", self.depth, "a value in (0, 0.5] [m]")

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world points [m] -> (...,) True where the point is over the opening."""
        return _inside(xy, self.centre, self.size)


@dataclass(frozen=True)
class Terrain:
    """Everything the robot walks on besides the plane.

    Attributes:
        plates: low-friction plates (one for the paper's slip, two for an ice patch).
        hole: a missing foothold, or None.
        slope: incline of the ground about the world x axis (the walking direction) [rad];
            positive: the robot's left (+y) is uphill.
    """

    plates: tuple[PlateConfig, ...] = ()
    hole: Hole | None = None
    slope: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "plates", tuple(self.plates))
        if not (math.isfinite(self.slope) and abs(self.slope) <= math.radians(30)):
            raise ConfigError("terrain.slope", self.slope, "an angle within +-30 deg [rad]")

    @property
    def surface(self) -> float:
        """Height of the walking surface above the plane [m] (the slab's, with a hole)."""
        return 0.0 if self.hole is None else self.hole.depth

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) points [m] -> (...,) height of what a foot there stands on [m], in the
        ground frame (0: the plane)."""
        xy = np.asarray(xy, dtype=float)
        h = np.full(xy.shape[:-1], self.surface)
        if self.hole is not None:
            h[self.hole.contains(xy)] = 0.0
        for plate in self.plates:
            on = plate.contains(xy) & (h >= self.surface)
            h[on] = self.surface + plate.thickness
        return h

    def gravity(self, g: float = 9.81) -> tuple[float, float, float]:
        """Gravity in the ground-aligned world [m/s^2]."""
        return (0.0, -g * math.sin(self.slope), -g * math.cos(self.slope))

    def quat_gravity_world(self) -> np.ndarray:
        """(4,) (w, x, y, z) rotation from the ground-aligned world to a gravity-aligned
        frame: Rx(slope)."""
        return quaternion_about_x(self.slope)


def _inside(xy: np.ndarray, centre: tuple[float, float], size: tuple[float, float]
            ) -> np.ndarray:
    p = np.asarray(xy, dtype=float)
    return np.all(np.abs(p - np.asarray(centre)) <= np.asarray(size) / 2, axis=-1)

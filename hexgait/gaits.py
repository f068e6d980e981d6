"""The gaits of the gait engine: duty factor and per-leg phase offsets of the tripod, ripple
and wave gaits, as OpenSHC's gait configuration gives them, placed on any six-legged robot by
the order of its legs around the body (clockwise from the front right, from the nominal
tips); docs/gaits.md gives the numbers and where they come from."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexrun.config import GAIT_NAMES
from hexrun.errors import ConfigError

# OpenSHC's config/gait.yaml in integer units: stance and swing lengths, the base offset, and
# each leg's offset multiplier, legs in its clockwise order from the front right (AR, BR, CR,
# CL, BL, AL: front, middle and rear right, then rear, middle and front left).
_OPENSHC: dict[str, tuple[int, int, int, tuple[int, ...]]] = {
    "tripod": (2, 2, 2, (0, 1, 0, 1, 0, 1)),
    "ripple": (4, 2, 1, (2, 0, 4, 1, 3, 5)),
    "wave": (10, 2, 2, (2, 3, 4, 1, 0, 5)),
}
RING_LEGS = 6
"""Legs the gaits are defined for."""


class GaitPattern(NamedTuple):
    """One gait on one robot.

    Attributes:
        name: "tripod", "ripple" or "wave".
        duty: the fraction of the cycle a leg is on the ground (beta).
        swing_start: (L,) the global phase [0, 1) at which each leg (robot order) lifts off;
            it swings until ``swing_start + 1 - duty`` (mod 1). The earliest is 0.
    """

    name: str
    duty: float
    swing_start: np.ndarray

    @property
    def swing_fraction(self) -> float:
        """1 - duty: the fraction of the cycle a leg is in the air."""
        return 1.0 - self.duty

    def leg_phase(self, phase: float) -> np.ndarray:
        """(L,) each leg's phase since its lift-off at global ``phase``, in [0, 1): swing for
        values below :attr:`swing_fraction`, stance from there on."""
        return np.mod(phase - self.swing_start, 1.0)

    def lift_order(self) -> tuple[int, ...]:
        """Leg indices in the order they lift off over a cycle from phase 0."""
        return tuple(int(i) for i in np.argsort(self.swing_start, kind="stable"))


def ring_order(tips_nominal_in_body: np.ndarray) -> tuple[int, ...]:
    """Leg indices clockwise from straight ahead (seen from above), by the azimuth of the
    nominal tips: the front-right leg first, then down the right side and up the left.

    Raises:
        ConfigError: not six legs, or two legs at the same azimuth.
    """
    tips = np.asarray(tips_nominal_in_body, dtype=float)
    if len(tips) != RING_LEGS:
        raise ConfigError("robot.legs", len(tips), f"{RING_LEGS} legs for the tripod, ripple "
                          "and wave gaits")
    clockwise = np.mod(-np.arctan2(tips[:, 1], tips[:, 0]), 2 * math.pi)  # 0 straight ahead
    order = np.argsort(clockwise, kind="stable")
    if np.any(np.diff(clockwise[order]) < 1e-6):
        raise ConfigError("stance", "two legs at one azimuth",
                          "nominal tips at distinct azimuths around the body")
    return tuple(int(i) for i in order)


def gait_pattern(name: str, tips_nominal_in_body: np.ndarray) -> GaitPattern:
    """The gait ``name`` on the robot whose nominal tips (L, 3) in B [m] are given.

    A leg's phase in OpenSHC's units starts at ``offset x multiplier`` and it swings from
    half its stance length for its swing length; the global phase at which each leg lifts
    off follows, shifted so that the earliest is 0.

    Raises:
        ConfigError: an unknown gait name, or a robot the gaits do not fit (see
            :func:`ring_order`).
    """
    if name not in _OPENSHC:
        raise ConfigError("walk.gaits", name, f"one of {', '.join(GAIT_NAMES)}")
    stance, swing, offset, multipliers = _OPENSHC[name]
    units = stance + swing
    start_ring = np.array([((stance / 2 - offset * m) % units) / units for m in multipliers])
    start = np.empty(RING_LEGS)
    start[list(ring_order(tips_nominal_in_body))] = start_ring
    start = np.mod(start - start.min(), 1.0)
    return GaitPattern(name, stance / units, start)

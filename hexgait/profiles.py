"""Smooth 0 -> 1 profiles of the gait's swing and the executor's blend (pure numpy)."""

from __future__ import annotations

from typing import TypeVar

import numpy as np

Real = TypeVar("Real", float, np.ndarray)


def min_jerk(h: Real) -> Real:
    """``m(h) = 10 h^3 - 15 h^4 + 6 h^5``: 0 -> 1 for h in [0, 1] with zero velocity and
    acceleration at both ends (a float or an array of progresses; the caller clips)."""
    return h**3 * (10.0 - 15.0 * h + 6.0 * h**2)


def bump(h: np.ndarray) -> np.ndarray:
    """``b(h) = 64 h^3 (1 - h)^3``: 0 -> 1 (at h = 1/2) -> 0 with zero velocity and
    acceleration at both ends."""
    return 64.0 * h**3 * (1.0 - h) ** 3

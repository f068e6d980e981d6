"""The gait-cycle sample nearest a configuration in joint space: over the whole cycle, or
within a window of samples around a given one (a cheap search while the robot walks).

Shared by the cycle tracker (:mod:`hexrun.detect.tracker`) and the list's pools
(:mod:`hexrun.stable_list.pools`).
"""

from __future__ import annotations

import numpy as np

WINDOW = 24
"""[samples] a windowed search looks this far either side of its centre."""


class CycleSearch:
    """Nearest-sample searches over a gait cycle ``cycle_q`` (n, nq) [rad]."""

    def __init__(self, cycle_q: np.ndarray) -> None:
        self.cycle_q = np.ascontiguousarray(cycle_q, dtype=float)  # (n, nq)
        self.n = len(self.cycle_q)
        self._tripled = np.concatenate([self.cycle_q] * 3)  # windows across the wrap
        self.windowed = self.n > 2 * WINDOW + 1  # a window is smaller than the cycle

    def whole(self, q: np.ndarray) -> tuple[int, float]:
        """The nearest sample of the whole cycle and its squared distance [rad^2]."""
        d = self.cycle_q - q
        d2 = np.einsum("ij,ij->i", d, d)
        i = int(np.argmin(d2))
        return i, float(d2[i])

    def window(self, q: np.ndarray, centre: int) -> tuple[int, float, int]:
        """The nearest sample within :data:`WINDOW` of ``centre`` (only when
        :attr:`windowed`), its squared distance [rad^2], and its place in the window (0 and
        2 WINDOW: the window's edges)."""
        lo = centre % self.n - WINDOW
        d = self._tripled[lo + self.n:lo + self.n + 2 * WINDOW + 1] - q
        d2 = np.einsum("ij,ij->i", d, d)
        k = int(np.argmin(d2))
        return (lo + k) % self.n, float(d2[k]), k

"""Which feet support the robot, from the feet's heights alone (no gait cycle, no hint).

Each tip (in B, from the joints) is turned into L with the measured tilt about the ground;
the feet within the down tolerance of the lowest three are the ground's, and the plane
fitted through them in B is the support plane (it cancels a tilt error). A foot is down when
its tip is that close to the plane, and up once it has risen well above it: the two
thresholds make a hysteresis, so that encoder noise does not toggle a foot.
docs/method.md, "Detection relative to the motion".
"""

from __future__ import annotations

import math

import numpy as np


class HeightContacts:
    """The supporting feet of a walking robot, judged by their heights above the ground.

    Args:
        n_legs: L (at least 3).
        on_tol: a foot this close to the support plane (or closer, or below it) is put down
            [m].
        off_tol: a supporting foot this far above the plane is lifted [m] (>= ``on_tol``).

    Attributes:
        height: (L,) each tip's height above the support plane at the latest sample [m].
    """

    def __init__(self, n_legs: int, on_tol: float, off_tol: float) -> None:
        self.n_legs = int(n_legs)
        self.on_tol, self.off_tol = float(on_tol), max(float(off_tol), float(on_tol))
        self._down = np.zeros(self.n_legs, dtype=bool)
        self._low = np.zeros(self.n_legs, dtype=bool)
        self.height = np.zeros(self.n_legs)
        self.reset()

    @property
    def down(self) -> np.ndarray:
        """(L,) the feet judged as supporting (a view: do not write)."""
        return self._down

    @property
    def low(self) -> np.ndarray:
        """(L,) the supporting feet within ``on_tol`` of the plane: neither lifting nor
        still landing (a view: do not write)."""
        return self._low

    def reset(self) -> None:
        """Forget the feet (the next sample is judged afresh)."""
        self._down[:] = False
        self._low[:] = False
        self.height[:] = 0.0
        self._fresh = True

    def update(self, tips_in_body: np.ndarray, roll: float = 0.0, pitch: float = 0.0
               ) -> np.ndarray:
        """Judge the tips (L, 3) in B [m] of one joint sample, B tilted by ``roll`` and
        ``pitch`` about the ground [rad]; returns :attr:`down`."""
        x, y, z = tips_in_body[:, 0], tips_in_body[:, 1], tips_in_body[:, 2]
        if not (math.isfinite(roll) and math.isfinite(pitch)):
            roll = pitch = 0.0
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        z_local = -sp * x + cp * sr * y + cp * cr * z  # the tips' heights in L
        h = z_local - np.partition(z_local, 2)[:3].sum() / 3.0
        ground = h <= self.on_tol
        plane = _plane(tips_in_body[ground]) if ground.sum() >= 3 else None
        if plane is not None:
            a, b, c = plane  # z = a x + b y + c in B
            h = z - (a * x + b * y + c)
        if self._fresh:
            np.less_equal(h, self.on_tol, out=self._down)
            self._fresh = False
        else:
            keep = self._down & (h < self.off_tol)
            np.logical_or(keep, h <= self.on_tol, out=self._down)
        self.height[:] = h
        np.logical_and(self._down, h <= self.on_tol, out=self._low)
        return self._down


def _plane(p: np.ndarray) -> tuple[float, float, float] | None:
    """The least-squares plane z = a x + b y + c through points (k, 3) [m] (None when they
    are nearly collinear seen from above)."""
    centre = p.sum(axis=0) / len(p)
    d = p - centre
    sxx, syy, sxy = float(d[:, 0] @ d[:, 0]), float(d[:, 1] @ d[:, 1]), float(d[:, 0] @ d[:, 1])
    det = sxx * syy - sxy * sxy
    if det <= 1e-3 * max(sxx, syy) ** 2:  # a sliver: the plane's tilt is not known
        return None
    sxz, syz = float(d[:, 0] @ d[:, 2]), float(d[:, 1] @ d[:, 2])
    a = (sxz * syy - syz * sxy) / det
    b = (syz * sxx - sxz * sxy) / det
    return a, b, float(centre[2] - a * centre[0] - b * centre[1])

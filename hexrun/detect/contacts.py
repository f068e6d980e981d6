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
        ``pitch`` about the ground [rad]; returns :attr:`down`. (Plain floats: for six feet
        a few dozen float operations beat the calls of numpy's small-array machinery.)"""
        if not (math.isfinite(roll) and math.isfinite(pitch)):
            roll = pitch = 0.0
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        tips = tips_in_body.tolist()
        z_local = [-sp * x + cp * sr * y + cp * cr * z for x, y, z in tips]  # heights in L
        lowest = sorted(z_local)[:3]
        ref = (lowest[0] + lowest[1] + lowest[2]) / 3.0
        ground = [p for p, zl in zip(tips, z_local, strict=True) if zl - ref <= self.on_tol]
        plane = _plane(ground) if len(ground) >= 3 else None
        if plane is not None:
            a, b, c = plane  # z = a x + b y + c in B
            h = [z - (a * x + b * y + c) for x, y, z in tips]
        else:
            h = [zl - ref for zl in z_local]
        down, on, off = self._down, self.on_tol, self.off_tol
        for i, hi in enumerate(h):
            down[i] = hi <= on or (not self._fresh and down[i] and hi < off)
            self._low[i] = down[i] and hi <= on
            self.height[i] = hi
        self._fresh = False
        return down


def _plane(p: list[list[float]]) -> tuple[float, float, float] | None:
    """The least-squares plane z = a x + b y + c through points (k of [x, y, z]) [m] (None
    when they are nearly collinear seen from above)."""
    n = len(p)
    mx = sum(q[0] for q in p) / n
    my = sum(q[1] for q in p) / n
    mz = sum(q[2] for q in p) / n
    sxx = syy = sxy = sxz = syz = 0.0
    for x, y, z in p:
        dx, dy, dz = x - mx, y - my, z - mz
        sxx += dx * dx
        syy += dy * dy
        sxy += dx * dy
        sxz += dx * dz
        syz += dy * dz
    det = sxx * syy - sxy * sxy
    if det <= 1e-3 * max(sxx, syy) ** 2:  # a sliver: the plane's tilt is not known
        return None
    a = (sxz * syy - syz * sxy) / det
    b = (syz * sxx - sxz * sxy) / det
    return a, b, mz - a * mx - b * my

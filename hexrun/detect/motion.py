"""The gait's motion, estimated from the joints: the body's planar twist that the supporting
feet's rigid motion implies, and for each leg how far from its cuboid's centre that motion
carries its foot.

A foot on the ground stays where it is, so in B every supporting tip moves with the same
planar rigid motion, the inverse of the body's: ``dp/dt = a + w x p`` (``a`` [m/s], ``w``
[rad/s] about B's z). Fitting it over a window to the feet that supported the robot
throughout (:mod:`hexrun.detect.contacts`), the feet that disagree most left out, gives the
twist; a gait generator that centres each stance on its nominal tip then puts foot ``i`` up
to ``F = stance / 2 * |a + w x c_i|`` from its centre ``c_i`` along each axis, and the body
carries it back past the centre: up to ``max(F, travel - F)``, ``travel`` the motion's sum
along the axis since touchdown (more than ``2 F`` when a stance lasts longer than the gait's,
at a gait switch). Beyond what the
recorded cycle already does there, that is the widening of leg ``i``'s M_constr cuboid that
the motion explains (:meth:`MotionEstimate.widening`): held from a leg's lift-off until its
next one, so a foot put down during a turn keeps its allowance until it steps again, at a
stop too. docs/method.md, "Detection relative to the motion".
"""

from __future__ import annotations

import math

import numpy as np

from hexrun.detect.contacts import HeightContacts
from hexrun.detect.schedule import ContactSchedule
from hexrun.kernels.motion import BASE, COUNT, FRESH, KNOWN, N_FLOAT, N_INT, STANCE, T_FIT, VERSION

WINDOW = 0.25
"""[-] the twist is fitted over this fraction of the recorded cycle's stance (a quarter:
long enough to average the encoders' steps out, short against a turn's onset)."""

RING = 64
"""[samples] the most joint samples the window holds (a faster joint stream fits over fewer
than the window's time)."""

OUTLIER = 1.0
"""[-] a supporting foot whose motion misses the fitted one by more than this many contact
tolerances over the window is left out of the fit (a slipping foot is not the body)."""


class MotionEstimate:
    """The body twist from the supporting feet, and the cuboid widening it explains.

    Per-leg state is kept in plain floats: for six legs the per-sample bookkeeping costs
    less than numpy's calls on such small arrays (docs/method.md section 8).

    Args:
        centres_in_body: (L, 3) each leg's cuboid centre [m] (its nominal tip; B and L agree
            in x and y to the cosine of the tilt).
        cycle_reach: (L, 2) how far the recorded cycle's tips get from those centres along x
            and y [m] (the cuboids were sized for that).
        stance_s: the recorded cycle's stance duration [s] (until the robot's own stances
            are measured).
        on_tol, off_tol: the height thresholds of the supporting feet [m]
            (:class:`HeightContacts`).

    Attributes:
        contacts: the supporting feet. twist: (3,) the latest fit (a_x, a_y [m/s], w
            [rad/s]): the supporting tips' motion in B (the body's is its negative).
        stance_s: the stance duration in use [s].
        known: a twist was fitted since the last reset.
        version: counts the widening's changes (a cache of it is current while equal).
    """

    def __init__(self, centres_in_body: np.ndarray, cycle_reach: np.ndarray, stance_s: float,
                 on_tol: float, off_tol: float, *, compiled: bool = False) -> None:
        c = np.asarray(centres_in_body, dtype=float)
        self.n_legs = n = len(c)
        self._centres = c[:, :2].tolist()
        self._reach = np.asarray(cycle_reach, dtype=float).reshape(n, 2).tolist()
        self._cycle_stance = float(stance_s)
        self.window = WINDOW * self._cycle_stance
        self._outlier = OUTLIER * float(on_tol)
        self.contacts = HeightContacts(n, on_tol, off_tol)
        self._t = [0.0] * RING
        self._xy: list[list[list[float]]] = [[] for _ in range(RING)]
        self._widening = np.zeros((n, 2))
        self.twist = np.zeros(3)
        self._step = None
        if compiled:
            from hexrun.kernels import compiled as kernels

            self._step = kernels()[3].motion_step
            self._arrays = _KernelState(n, c[:, :2], self._reach)
        self.reset()
        if compiled:  # compile (or load from numba's cache) now, not on the first sample
            self.update(0.0, c)
            self.reset()

    def reset(self, *, keep_allowance: bool = False) -> None:
        """Forget the motion (the robot left its gait: a recovery's path moves the feet);
        with ``keep_allowance`` only the fit's samples and the stances are forgotten, each
        leg's widening kept (the gait resumes where it paused: its feet go back to where
        the motion had put them)."""
        n = self.n_legs
        self.contacts.reset()
        if self._step is not None:
            self._arrays.reset(self._cycle_stance, keep_allowance=keep_allowance)
        self._count = 0
        self._base = 0  # the count of the window's first sample
        self._was_down = [False] * n
        self._since = [math.inf] * n  # [s] when each foot last went down
        self._low_since = [math.inf] * n  # [s] ... became low among the supporting
        self._foothold = [[0.0, 0.0] for _ in range(n)]  # [m] each stance's landing bound
        self._travel = [[0.0, 0.0] for _ in range(n)]  # [m] ... and its travel since
        self._t_fit: float | None = None
        if keep_allowance and getattr(self, "known", False):
            return
        self._held = [[0.0, 0.0] for _ in range(n)]  # [m] the widening of the stance before
        self._current = [[0.0, 0.0] for _ in range(n)]  # [m] ... since the latest lift-off
        self._widening[:] = 0.0
        self._out: list[list[float]] = self._widening.tolist()
        self.twist[:] = 0.0
        self.stance_s = self._cycle_stance
        self.known = False
        self.version = getattr(self, "version", 0) + 1  # the widening changed
        self._base_version = self.version

    def widening(self) -> np.ndarray:
        """(L, 2) how much wider along x and y of L each leg's cuboid is, to hold what the
        motion explains [m] (0 before a twist is known). A view: do not write."""
        return self._widening

    def update(self, t: float, tips_in_body: np.ndarray, roll: float = 0.0,
               pitch: float = 0.0) -> None:
        """One joint sample's tips (L, 3) in B [m], taken at ``t`` [s], with B's latest tilt
        about the ground [rad]."""
        if self._step is not None:
            self._compiled_update(t, tips_in_body, roll, pitch)
            return
        contacts = self.contacts
        down, low = contacts.update(tips_in_body, roll, pitch).tolist(), contacts.low.tolist()
        landed = [d and not w for d, w in zip(down, self._was_down, strict=True)]
        for i in range(self.n_legs):
            if not low[i]:
                self._low_since[i] = math.inf
            elif self._low_since[i] == math.inf:
                self._low_since[i] = t
            if landed[i]:
                self._since[i] = t
            elif self._was_down[i] and not down[i]:
                self._lift_off(t, i)
        self._was_down = down
        slot = self._count % RING
        self._t[slot] = t
        self._xy[slot] = tips_in_body[:, :2].tolist()
        self._count += 1
        fit = self._fit(t, low, slot)
        if fit is None:
            return
        ax, ay, w = fit
        self.twist[:] = fit
        self.known = True
        half = 0.5 * self.stance_s
        step = t - self._t_fit if self._t_fit is not None else 0.0
        self._t_fit = t
        out = []
        for i, (cx, cy) in enumerate(self._centres):
            speed = (abs(ax - w * cy), abs(ay + w * cx))  # the centre's speed along x, y
            reach, current, held = self._reach[i], self._current[i], self._held[i]
            foothold, travel = self._foothold[i], self._travel[i]
            row = []
            for j in (0, 1):
                if landed[i]:
                    foothold[j], travel[j] = speed[j] * half, 0.0
                travel[j] += speed[j] * step
                # a stance foot lands up to F from its centre and the body carries it back
                # past it; a stance longer than the gait's (a gait switch waits for the
                # swings to end) carries it on beyond F's mirror image: max(F, travel - F);
                # a swinging foot's next foothold is F
                bound = max(foothold[j], travel[j] - foothold[j]) if down[i] \
                    else speed[j] * half
                current[j] = max(current[j], bound - reach[j])
                row.append(max(held[j], current[j]))
            out.append(row)
        if out != self._out:  # the cached scales of a detector stay valid while equal
            self._out = out
            self._widening[:] = out
            self.version += 1

    def _compiled_update(self, t: float, tips_in_body: np.ndarray, roll: float,
                         pitch: float) -> None:
        """:meth:`update` by the compiled kernel (:mod:`hexrun.kernels.motion`)."""
        k, c = self._arrays, self.contacts
        self._step(  # type: ignore[misc]
            float(t), np.ascontiguousarray(tips_in_body, dtype=np.float64), float(roll),
            float(pitch), c.on_tol, c.off_tol, self.window, self._outlier,
            self._cycle_stance, k.centres, k.reach, k.fs, k.ns, k.ring_t, k.ring_xy, c._down,
            c._low, c.height, k.was_down, k.since, k.low_since, k.held, k.current,
            k.foothold, k.travel, self._widening, self.twist, k.landed, k.feet)
        c._fresh = False
        self.known = bool(k.ns[KNOWN])
        self.version = self._base_version + int(k.ns[VERSION])
        self.stance_s = float(k.fs[STANCE])

    def _lift_off(self, t: float, i: int) -> None:
        """Foot ``i`` lifted off at ``t`` [s]: its stance's length, and its allowance starts
        over (the stance it leaves keeps its own until the next lift-off)."""
        length = t - self._since[i]
        if math.isfinite(length):
            self.stance_s = min(max(length, 0.5 * self._cycle_stance),
                                4.0 * self._cycle_stance)
        self._held[i] = self._current[i]
        self._current[i] = [0.0, 0.0]
        self._since[i] = math.inf

    def _fit(self, t: float, low: list[bool], slot: int) -> tuple[float, float, float] | None:
        """(a_x, a_y, w) over the window from the feet low among the supporting ones
        throughout it (None: no sample a window old yet, or fewer than three such feet)."""
        # the newest sample at least a window old (the ring holds them in time order)
        times, newest = self._t, self._count - 1
        base = max(self._base, newest - RING + 1)
        while base < newest and t - times[(base + 1) % RING] >= self.window:
            base += 1
        self._base = base
        k = base % RING
        if base >= newest or t - times[k] < self.window:
            return None
        t0 = times[k]
        feet = [i for i in range(self.n_legs) if low[i] and self._low_since[i] <= t0]
        if len(feet) < 3:
            return None
        p0 = [self._xy[k][i] for i in feet]
        p1 = [self._xy[slot][i] for i in feet]
        while True:
            a, w, miss = _rigid_fit(p0, p1)
            worst = max(range(len(miss)), key=miss.__getitem__)
            if miss[worst] <= self._outlier:
                break
            if len(miss) <= 3:  # no rigid motion explains three of them: no twist
                return None
            del p0[worst], p1[worst]
        dt = t - t0
        return a[0] / dt, a[1] / dt, w / dt


def _rigid_fit(a0: list[list[float]], a1: list[list[float]]
               ) -> tuple[tuple[float, float], float, list[float]]:
    """The small planar rigid motion ``a1 - a0 = a + w x p`` (p the midpoints) that fits
    the points (k of [x, y]) [m] best in least squares: ``a`` [m], ``w`` [rad], and each
    point's miss [m] (plain floats: a handful of points)."""
    n = len(a0)
    px = [(u[0] + v[0]) / 2 for u, v in zip(a0, a1, strict=True)]
    py = [(u[1] + v[1]) / 2 for u, v in zip(a0, a1, strict=True)]
    dx = [v[0] - u[0] for u, v in zip(a0, a1, strict=True)]
    dy = [v[1] - u[1] for u, v in zip(a0, a1, strict=True)]
    mpx, mpy, mdx, mdy = sum(px) / n, sum(py) / n, sum(dx) / n, sum(dy) / n
    num = den = 0.0
    for k in range(n):
        rx, ry = px[k] - mpx, py[k] - mpy
        num += rx * (dy[k] - mdy) - ry * (dx[k] - mdx)
        den += rx * rx + ry * ry
    w = num / den if den > 0 else 0.0
    ax, ay = mdx + w * mpy, mdy - w * mpx
    miss = [math.hypot(dx[k] - ax + w * py[k], dy[k] - ay - w * px[k]) for k in range(n)]
    return (ax, ay), w, miss


def motion_of_cycle(schedule: ContactSchedule, centres_in_body: np.ndarray,
                    period_s: float, *, compiled: bool = False) -> MotionEstimate:
    """The motion estimate of a robot whose recorded cycle has contact ``schedule`` and
    period ``period_s`` [s], around cuboid centres (L, 3) [m]: the cycle's reach from the
    centres, its longest stance, and its land tolerance (down) and twice that (lifted)."""
    centres = np.asarray(centres_in_body, dtype=float)
    off = np.abs(schedule.cycle_tips[..., :2] - centres[None, :, :2])  # (n, L, 2)
    reach = off.max(axis=0) if len(off) else np.zeros((len(centres), 2))
    stance = float(schedule.in_contact.mean(axis=0).max()) * float(period_s) \
        if len(schedule.in_contact) else float(period_s)
    return MotionEstimate(centres, reach, stance, schedule.land_tol, 2.0 * schedule.land_tol,
                          compiled=compiled)


class _KernelState:
    """The compiled step's state arrays (:func:`hexrun.kernels.motion.motion_step`)."""

    def __init__(self, n: int, centres: np.ndarray, reach: list[list[float]]) -> None:
        self.centres = np.ascontiguousarray(centres, dtype=np.float64)
        self.reach = np.ascontiguousarray(reach, dtype=np.float64)
        self.fs = np.zeros(N_FLOAT)
        self.ns = np.zeros(N_INT, dtype=np.int64)
        self.ring_t = np.zeros(RING)
        self.ring_xy = np.zeros((RING, n, 2))
        self.was_down = np.zeros(n, dtype=np.bool_)
        self.since, self.low_since = np.zeros(n), np.zeros(n)
        self.held, self.current = np.zeros((n, 2)), np.zeros((n, 2))
        self.foothold, self.travel = np.zeros((n, 2)), np.zeros((n, 2))
        self.landed = np.zeros(n, dtype=np.bool_)
        self.feet = np.zeros(n, dtype=np.int64)

    def reset(self, stance_s: float, *, keep_allowance: bool = False) -> None:
        keep = keep_allowance and bool(self.ns[KNOWN])
        self.fs[T_FIT] = math.nan
        self.ns[COUNT] = self.ns[BASE] = 0
        self.ns[FRESH] = 1
        self.was_down[:] = False
        self.since[:] = math.inf
        self.low_since[:] = math.inf
        self.foothold[:] = 0.0
        self.travel[:] = 0.0
        if not keep:
            self.fs[STANCE] = stance_s
            self.ns[KNOWN] = self.ns[VERSION] = 0
            self.held[:] = 0.0
            self.current[:] = 0.0

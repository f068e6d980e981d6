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
    """

    def __init__(self, centres_in_body: np.ndarray, cycle_reach: np.ndarray, stance_s: float,
                 on_tol: float, off_tol: float) -> None:
        c = np.asarray(centres_in_body, dtype=float)
        self.n_legs = len(c)
        self._centres = np.ascontiguousarray(c[:, :2])  # (L, 2)
        self._reach = np.asarray(cycle_reach, dtype=float).reshape(self.n_legs, 2)
        self._cycle_stance = float(stance_s)
        self.window = WINDOW * self._cycle_stance
        self._outlier = OUTLIER * float(on_tol)
        self.contacts = HeightContacts(self.n_legs, on_tol, off_tol)
        self._t = np.zeros(RING)
        self._xy = np.zeros((RING, self.n_legs, 2))
        self._since = np.zeros(self.n_legs)  # [s] when each foot last went down
        self._low_since = np.zeros(self.n_legs)  # [s] ... became low among the supporting
        self._lifted = np.zeros(self.n_legs)  # [s] when each foot last lifted off
        self._held = np.zeros((self.n_legs, 2))  # the widening since the stance before
        self._current = np.zeros((self.n_legs, 2))  # ... since the latest lift-off
        self._widening = np.zeros((self.n_legs, 2))
        self._foothold = np.zeros((self.n_legs, 2))  # [m] each stance's landing offset bound
        self._travel = np.zeros((self.n_legs, 2))  # [m] ... and its travel since, per axis
        self._t_fit: float | None = None
        self.twist = np.zeros(3)
        self.reset()

    def reset(self) -> None:
        """Forget the motion (the robot left its gait: a recovery's path moves the feet)."""
        self.contacts.reset()
        self._count = 0
        self._was_down = np.zeros(self.n_legs, dtype=bool)
        self._was_low = np.zeros(self.n_legs, dtype=bool)
        self._since[:] = math.inf
        self._low_since[:] = math.inf
        self._lifted[:] = math.nan
        self._held[:] = 0.0
        self._current[:] = 0.0
        self._widening[:] = 0.0
        self._foothold[:] = 0.0
        self._travel[:] = 0.0
        self._t_fit = None
        self.twist[:] = 0.0
        self.stance_s = self._cycle_stance
        self.known = False  # a twist was fitted since the reset

    def widening(self) -> np.ndarray:
        """(L, 2) how much wider along x and y of L each leg's cuboid is, to hold what the
        motion explains [m] (0 before a twist is known). A view: do not write."""
        return self._widening

    def update(self, t: float, tips_in_body: np.ndarray, roll: float = 0.0,
               pitch: float = 0.0) -> None:
        """One joint sample's tips (L, 3) in B [m], taken at ``t`` [s], with B's latest tilt
        about the ground [rad]."""
        down = self.contacts.update(tips_in_body, roll, pitch)
        low = self.contacts.low
        self._low_since[low & ~self._was_low] = t
        self._low_since[~low] = math.inf
        np.copyto(self._was_low, low)
        landed = down & ~self._was_down
        lifted = self._was_down & ~down
        if landed.any():
            self._since[landed] = t
        if lifted.any():
            self._stances(t, lifted)
        np.copyto(self._was_down, down)
        slot = self._count % RING
        self._t[slot] = t
        self._xy[slot] = tips_in_body[:, :2]
        self._count += 1
        fit = self._fit(t, low, slot)
        if fit is None:
            return
        self.twist[:] = fit
        self.known = True
        a, w = fit[:2], fit[2]
        u = a + w * np.stack((-self._centres[:, 1], self._centres[:, 0]), axis=1)  # (L, 2)
        speed = np.abs(u)  # (L, 2) [m/s]
        foothold = speed * (0.5 * self.stance_s)  # where a foot put down now lands
        if landed.any():
            self._foothold[landed] = foothold[landed]
            self._travel[landed] = 0.0
        if self._t_fit is not None:  # each stance foot's travel along x and y so far
            self._travel += speed * (t - self._t_fit)
        self._t_fit = t
        # a stance foot lands up to F from its centre and the body carries it back past it;
        # a stance longer than the gait's (a gait switch waits for the swings to end)
        # carries it on beyond F's mirror image: max(F, travel - F)
        stance = np.maximum(self._foothold, self._travel - self._foothold)
        reach = np.where(down[:, None], stance, foothold) - self._reach
        np.maximum(self._current, reach, out=self._current)
        np.maximum(self._held, self._current, out=self._widening)

    def _stances(self, t: float, lifted: np.ndarray) -> None:
        """Feet ``lifted`` at ``t`` [s]: their stance's length, and their allowance starts
        over (the stance they leave keeps its own until the next lift-off)."""
        length = t - self._since[lifted]
        length = length[np.isfinite(length)]
        if length.size:
            self.stance_s = float(min(max(length.max(), 0.5 * self._cycle_stance),
                                      4.0 * self._cycle_stance))
        self._held[lifted] = self._current[lifted]
        self._current[lifted] = 0.0
        self._lifted[lifted] = t
        self._since[lifted] = math.inf

    def _fit(self, t: float, low: np.ndarray, slot: int) -> np.ndarray | None:
        """(a_x, a_y, w) over the window from the feet low among the supporting ones
        throughout it (None: no sample a window old yet, or fewer than three such feet)."""
        n = min(self._count, RING)
        ages = t - self._t[:n]
        older = np.flatnonzero(ages >= self.window)
        if not older.size:
            return None
        k = int(older[np.argmin(ages[older])])  # the newest sample at least a window old
        feet = np.flatnonzero(low & (self._low_since <= self._t[k]))
        if len(feet) < 3:
            return None
        p0, p1 = self._xy[k, feet], self._xy[slot, feet]
        keep = np.ones(len(feet), dtype=bool)
        while True:
            a, w, miss = _rigid_fit(p0[keep], p1[keep])
            if keep.sum() <= 3 or miss.max() <= self._outlier:
                break
            keep[np.flatnonzero(keep)[int(np.argmax(miss))]] = False
        dt = float(ages[k])
        return np.array((a[0] / dt, a[1] / dt, w / dt))


def _rigid_fit(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """The small planar rigid motion ``p1 - p0 = a + w x p`` (p the midpoints) that fits
    the points (k, 2) [m] best in least squares: ``a`` (2,) [m], ``w`` [rad], and each
    point's miss [m]."""
    p = 0.5 * (p0 + p1)
    d = p1 - p0
    pc, dc = p.sum(axis=0) / len(p), d.sum(axis=0) / len(d)
    pr, dr = p - pc, d - dc
    den = float((pr * pr).sum())
    w = float((pr[:, 0] * dr[:, 1] - pr[:, 1] * dr[:, 0]).sum()) / den if den > 0 else 0.0
    a = dc - w * np.array((-pc[1], pc[0]))
    pred = a + w * np.stack((-p[:, 1], p[:, 0]), axis=1)
    miss = np.sqrt(((d - pred) ** 2).sum(axis=1))
    return a, w, miss


def motion_of_cycle(schedule: ContactSchedule, centres_in_body: np.ndarray,
                    period_s: float) -> MotionEstimate:
    """The motion estimate of a robot whose recorded cycle has contact ``schedule`` and
    period ``period_s`` [s], around cuboid centres (L, 3) [m]: the cycle's reach from the
    centres, its longest stance, and its land tolerance (down) and twice that (lifted)."""
    centres = np.asarray(centres_in_body, dtype=float)
    off = np.abs(schedule.cycle_tips[..., :2] - centres[None, :, :2])  # (n, L, 2)
    reach = off.max(axis=0) if len(off) else np.zeros((len(centres), 2))
    stance = float(schedule.in_contact.mean(axis=0).max()) * float(period_s) \
        if len(schedule.in_contact) else float(period_s)
    return MotionEstimate(centres, reach, stance, schedule.land_tol, 2.0 * schedule.land_tol)

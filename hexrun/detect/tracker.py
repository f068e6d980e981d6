"""Slip detection by the feet on the ground: each supporting foot against the others.

An extension of the paper's detector (docs/runtime.md, "Early detection"). While the robot
walks, the measured configuration is matched to the nearest sample of the gait cycle the
artefact was built around; the cycle's contact pattern there says which feet support the
robot. Feet on the ground do not move against each other, so the distance between two
supporting tips (in B, from the joints alone) stays what it was when the later of the two
was put down, whatever the body does, the ground's slope, the IMU, or the servos' sag
under load (the encoders measure the sagged joints). A slip is a supporting foot moving
against the others: the distances to it change, and at a rate, "the rate of change of the
tip position" the paper names as the natural extension of its M_constr check. The matched
sample also tells where a slipped leg lifts off in the cycle, so a recovery can resume the
gait there.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexrun.cycle.search import WINDOW, CycleSearch
from hexrun.errors import ConfigError
from hexrun.model.kinematics import HexapodModel

_WINDOW = WINDOW  # [samples] the nearest-sample search around the predicted sample

_PULL = 0.25
"""[-] each joint sample moves the phase estimate this fraction of the way from where the
elapsed time puts it to the nearest sample, the way clipped to :data:`_NUDGE` (the
compliant servos' joints lag, and near a tripod's touchdown the nearest sample can stand
still for a while, or jump, while the gait runs on)."""

_NUDGE = 8
"""[samples] the estimate agrees with the joints when the nearest sample is this close."""

_LAND = 0.1
"""[-] a landing foot this close to the supporting feet's plane, as a fraction of the
cycle's step height, is down (the land tolerance, at least twice the contact tolerance)."""

_AGREE = 3
"""[samples] in a row whose nearest sample advances at the cycle's pace lock the phase."""

_LOST = 8
"""[samples] more joint samples than this in a row at the window's edge: the phase is lost,
the tracker disarms and acquires it again."""

_SETTLE = 2
"""[samples] a foot counts as supporting from this many cycle samples after its touchdown
to this many before its lift-off (the cycle's contact instants are not the robot's)."""


class TrackVerdict(NamedTuple):
    """One tracking step.

    Attributes:
        slipping: armed and some supporting foot has moved against the others by more than
            the travel limit, or faster than the speed limit.
        legs: the legs judged to have slipped, the likeliest first (empty: none over).
        phase_index: the nearest cycle sample.
        travel: (L,) for each supporting foot, the largest change of its distance to another
            supporting foot since both were down [m] (0: not supporting, or alone).
        speed: (L,) the largest rate of such a change, over the last samples [m/s].
        armed: the tracker had seen the robot on its cycle (see :class:`CycleTracker`).
    """

    slipping: bool
    legs: tuple[int, ...]
    phase_index: int
    travel: np.ndarray
    speed: np.ndarray
    armed: bool


class CycleTracker:
    """The gait cycle's phase and contact pattern, and the supporting feet's relative motion.

    Each supporting pair's distance is remembered when its later foot goes down; a foot
    whose distance to another supporting foot has changed by more than ``travel_limit`` [m],
    or changes faster than ``speed_limit`` [m/s] (least-squares slope over the last
    ``rate_samples`` samples), is *over*. A change of one distance could be either foot's;
    the slipped foot is the one whose motion explains the changed distances and leaves the
    others' unchanged (:meth:`_blame`). The tracker only reports a slip once *armed*: after
    ``arm_samples`` samples with the phase estimate agreeing with the joints (it has found
    the phase). :meth:`reset` disarms it and forgets the distances; given the sample at
    which the gait resumes, and when, the phase starts there.

    The phase: with the time between cycle samples known (``sample_dt``), the estimate,
    once locked, runs on at the cycle's pace and each joint sample nudges it towards the
    nearest cycle sample within :data:`_WINDOW` of the prediction (the gait runs at its
    recorded pace: the paper's robot repeats its cycle). It locks when the nearest sample
    advances at that pace (the robot walks), and after a resume from the resumed sample
    once the blend is over. Without the pace, the estimate is the nearest sample within the
    window of the previous one. Arming also needs the estimate to agree with the joints.

    Args:
        model: the kinematic model.
        cycle_q: (n, nq) the gait cycle [rad].
        travel_limit: [m]. speed_limit: [m/s].
        rate_samples: samples in the rate fit (>= 2). arm_samples: samples to arm (>= 1).
        contact_tol: a cycle tip this close to the lowest tip of its sample is on the
            ground [m] (the contact pattern).
        sample_dt: the time between cycle samples at the gait's pace [s], or None.
    """

    def __init__(self, model: HexapodModel, cycle_q: np.ndarray, *, travel_limit: float,
                 speed_limit: float, rate_samples: int, arm_samples: int,
                 contact_tol: float, sample_dt: float | None = None) -> None:
        if not (travel_limit > 0 and speed_limit > 0 and rate_samples >= 2
                and arm_samples >= 1):
            raise ConfigError("runtime.track_*", (travel_limit, speed_limit, rate_samples,
                                                  arm_samples),
                              "positive limits, >= 2 rate samples and >= 1 arming sample")
        self.model = model
        self._cycle_q = np.ascontiguousarray(cycle_q, dtype=float)  # (n, nq)
        self._search = CycleSearch(self._cycle_q)
        self._cycle_tips = model.tips_in_body(self._cycle_q)  # (n, L, 3) in B
        self.travel_limit, self.speed_limit = float(travel_limit), float(speed_limit)
        self.rate_samples, self.arm_samples = int(rate_samples), int(arm_samples)
        self.sample_dt = float(sample_dt) if sample_dt is not None and sample_dt > 0 else None
        z = self._cycle_tips[..., 2]  # (n, L)
        self.in_contact = z <= z.min(axis=1, keepdims=True) + contact_tol  # (n, L)
        self.in_contact.setflags(write=False)
        sup = self.in_contact.copy()  # supporting: in contact _SETTLE samples either side
        for k in range(1, _SETTLE + 1):
            sup &= np.roll(self.in_contact, k, axis=0) & np.roll(self.in_contact, -k, axis=0)
        # unloading: where more feet support than the fewest that ever do (a tripod's double
        # support), the surplus feet that lift off soonest hand their load over and may
        # slide a little while they do; they are not judged
        n = len(sup)
        self._until_lift = np.full(sup.shape, n, dtype=np.int64)  # (n, L); n: in swing
        for leg in range(model.n_legs):
            c = self.in_contact[:, leg]
            if not c.all():  # samples from each contact sample to the next lifted one
                lifted = np.flatnonzero(~c)
                ahead = np.concatenate([lifted, lifted + n])
                on = np.flatnonzero(c)
                self._until_lift[on, leg] = ahead[np.searchsorted(ahead, on)] - on
        self._fewest = max(int(sup.sum(axis=1).min()) if n else 0, min(3, model.n_legs))
        for i in range(n):
            sup[i] = self._without_surplus(i, sup[i])
        self._supporting = sup
        self._none = np.zeros(model.n_legs, dtype=bool)
        # landing: the second half of each swing (a sagging robot's feet land early)
        self._landing = np.zeros_like(sup)
        for leg in range(model.n_legs):
            c = self.in_contact[:, leg]
            for s0 in np.flatnonzero(np.roll(c, 1) & ~c):  # each lift-off
                length = int(np.argmax(np.roll(c, -s0)))  # samples until it is down again
                rows = (s0 + np.arange(length // 2, length)) % len(c)
                self._landing[rows, leg] = True
        lift = float(np.ptp(z, axis=0).max()) if len(z) else 0.0
        self.land_tol = max(_LAND * lift, 2 * contact_tol)  # [m]
        n_legs = model.n_legs
        self._ref = np.zeros((n_legs, n_legs))  # pair distances when both went down [m]
        self._since = np.zeros((n_legs, n_legs), dtype=np.int64)  # samples both down
        self._judged = np.zeros((n_legs, n_legs), dtype=bool)  # referenced at a touchdown
        self._started = False  # some foot was down since the last reset
        self._times = np.zeros(self.rate_samples)  # ring buffers of the rate fit
        self._changes = np.zeros((self.rate_samples, n_legs, n_legs))
        self._diff = np.zeros((n_legs, n_legs, 3))  # scratch of update()
        self._dist = np.zeros((n_legs, n_legs))
        self._both = np.zeros((n_legs, n_legs), dtype=bool)
        self._landed_none = np.zeros(n_legs, dtype=bool)
        self._landed_none.setflags(write=False)
        self._was_down = np.zeros(n_legs, dtype=bool)
        self._touchdown_error = np.zeros((n_legs, 3))  # tip - cycle tip when put down [m]
        self.reset()

    def reset(self, start: int | None = None, t_start: float = -math.inf) -> None:
        """Forget the distances and disarm (call when the robot leaves its cycle);
        ``start``: the cycle sample at which the gait will go on, if known, from time
        ``t_start`` [s] (the gait engine may first blend back to it)."""
        self._count = 0
        self._calm = 0
        self._last = int(start) % len(self._cycle_q) if start is not None else -1
        self._estimate = float(self._last)  # [samples] the phase estimate
        self._t_estimate = -math.inf  # [s] its time
        self._t_start = float(t_start)  # [s] the phase runs from here
        self._locked = start is not None  # the estimate runs at the cycle's pace
        self._lost = 0  # samples in a row with the joints at the window's edge
        self._agree = 0  # samples in a row advancing at the cycle's pace, while acquiring
        self._steady = False
        self._since[:] = 0
        self._judged[:] = False
        self._started = False
        self._was_down[:] = False
        self.armed = False

    def nearest(self, q: np.ndarray, *, everywhere: bool = False,
                around: int | None = None) -> int:
        """The cycle sample nearest ``q`` (joint space): within :data:`_WINDOW` samples of
        ``around`` (default: the previous one) while tracking (a cheap search), over the
        whole cycle after a reset, with ``everywhere``, or when the window's best lies on
        its edge (without the cycle's pace only)."""
        centre = self._last if around is None else around
        if self._last >= 0 and self._search.windowed and not everywhere:
            sample, _, k = self._search.window(q, centre)
            if self.sample_dt is not None or 0 < k < 2 * _WINDOW:
                return sample
        return self._search.whole(q)[0]

    def update(self, t: float, q: np.ndarray, tips_in_body: np.ndarray | None = None
               ) -> TrackVerdict:
        """Track one joint sample ``q`` (nq,) [rad] taken at ``t`` [s] (its foot tips in B
        (L, 3) [m], if already known)."""
        tips = self.model.tips_single(q) if tips_in_body is None else tips_in_body
        idx = self._phase(t, q)
        self._started = self._started and self._locked  # a new lock starts afresh
        # no foot is judged before the phase is locked, or while the gait engine blends
        # back (it drags the feet it moves)
        down = self._supporting[idx] if self._locked and t >= self._t_start else self._none
        if down.any() and self._landing[idx].any():  # early landings hand over the load
            down = self._without_surplus(idx, down | self._landed(tips, down,
                                                                  self._landing[idx]))
        # the pairs: distances now, remembered when the later foot of each went down
        diff = np.subtract(tips[:, None, :], tips[None, :, :], out=self._diff)
        np.multiply(diff, diff, out=diff)
        dist = np.sqrt(np.add.reduce(diff, axis=2, out=self._dist), out=self._dist)  # (L, L)
        both = np.logical_and(down[:, None], down[None, :], out=self._both)
        put_down = down > self._was_down
        if put_down.any():
            self._touchdown_error[put_down] = (tips - self._cycle_tips[idx])[put_down]
        self._was_down = down
        since = self._since
        new = np.logical_and(both, since == 0)
        if new.any():
            self._ref[new] = dist[new]
            # a pair first seen down together at the lock (or at a resume) was not
            # referenced at a touchdown: the load on its feet has changed since, and it is
            # judged only from the next touchdown of either foot on
            self._judged[new] = self._started
        self._started = self._started or bool(down.any())
        since += 1
        since *= both  # samples both down, 0 when not
        slot = self._count % self.rate_samples
        self._times[slot] = t
        change = np.subtract(dist, self._ref, out=self._changes[slot])  # (L, L) [m]
        np.copyto(change, 0.0, where=~np.logical_and(both, self._judged))
        self._count += 1
        if self._count >= self.rate_samples:
            speed_pair = self._rate()
            speed_pair[since < self.rate_samples] = 0.0  # a pair down for the whole fit
        else:
            speed_pair = np.zeros_like(dist)
        travel = np.abs(change).max(axis=1)
        speed = np.abs(speed_pair).max(axis=1)
        self._calm += int(self._steady)
        if self._calm >= self.arm_samples:
            self.armed = True
        if not self._locked:  # lost the phase: start again
            self.armed = False
            self._calm = 0
        legs: tuple[int, ...] = ()
        if travel.max() > self.travel_limit or speed.max() > self.speed_limit:
            drift = tips - self._cycle_tips[idx] - self._touchdown_error  # (L, 3) in B
            legs = self._blame(change, speed_pair, travel, speed,
                               np.sqrt((drift * drift).sum(axis=1)))  # rare: which legs
        return TrackVerdict(self.armed and bool(legs), legs, idx, travel, speed, self.armed)

    def _phase(self, t: float, q: np.ndarray) -> int:
        """Update the phase estimate with joint sample ``q`` at ``t`` [s]; its sample.
        Sets ``self._steady``: the estimate agrees with the joints (see the class)."""
        n = len(self._cycle_q)
        if self.sample_dt is None or self._last < 0:  # no pace, or a fresh start
            prev = self._last
            self._last = self.nearest(q)
            self._steady = prev >= 0 and 0 <= self._wrap(self._last - prev) <= _WINDOW
            self._locked = self.sample_dt is None and prev >= 0  # no pace: the joints
            self._estimate, self._t_estimate = float(self._last), float(t)
            return self._last
        if t < self._t_start:  # the gait engine blends back to the resumed sample
            self._steady = False
            return self._last
        ran = max(0.0, t - max(self._t_estimate, self._t_start)) / self.sample_dt
        predicted = self._estimate + ran
        self._t_estimate = float(t)
        if self._locked:  # run on at the cycle's pace, nudged by the joints
            best = self.nearest(q, around=round(predicted))
            miss = self._wrap(best - predicted)
            self._estimate = (predicted + _PULL * min(max(miss, -_NUDGE), _NUDGE)) % n
            self._lost = self._lost + 1 if abs(miss) >= _WINDOW - 1 else 0
            if self._lost > _LOST:
                self._locked = False
        else:  # acquire: the nearest sample of the whole cycle, until it runs at the pace
            best = self.nearest(q, everywhere=True)
            miss = self._wrap(best - predicted)
            self._estimate = float(best)
            self._agree = self._agree + 1 if abs(miss) <= _NUDGE else 0
            self._locked = self._agree >= _AGREE
            self._lost = 0
        self._steady = self._locked and abs(miss) <= _NUDGE
        self._last = round(self._estimate) % n
        return self._last

    def _without_surplus(self, idx: int, down: np.ndarray) -> np.ndarray:
        """``down`` (L,) without its surplus over the fewest supporting feet: the feet that
        lift off soonest after cycle sample ``idx``."""
        surplus = int(down.sum()) - self._fewest
        if surplus <= 0:
            return down
        feet = np.flatnonzero(down)
        out = down.copy()
        out[feet[np.argsort(self._until_lift[idx, feet], kind="stable")[:surplus]]] = False
        return out

    def _wrap(self, d: float) -> float:
        """A signed difference of samples across the cycle's wrap, in [-n/2, n/2)."""
        n = len(self._cycle_q)
        return (d + n / 2) % n - n / 2

    def _landed(self, tips: np.ndarray, down: np.ndarray, landing: np.ndarray) -> np.ndarray:
        """(L,) the ``landing`` legs whose tips (L, 3) in B are within ``land_tol`` of the
        plane through the supporting (``down``) tips (all False without three of them)."""
        p = tips[down]
        if len(p) < 3:
            return self._landed_none
        centre = p.sum(axis=0) / len(p)  # as p.mean(axis=0)
        normal = np.linalg.svd(p - centre)[2][2]  # the support plane's normal in B
        if abs(normal[2]) < 0.5:  # a degenerate (edge-on) support: no plane
            return self._landed_none
        normal = normal if normal[2] > 0 else -normal
        height = (tips - centre) @ normal  # (L,) above the plane [m]
        return landing & (height < self.land_tol)

    def _blame(self, change: np.ndarray, speed_pair: np.ndarray, travel: np.ndarray,
               speed: np.ndarray, drift: np.ndarray) -> tuple[int, ...]:
        """The over legs that explain the over pairs, the likeliest first: a slipped foot
        changes its distances to the others and leaves theirs among themselves alone. Each
        over leg is scored by the largest change (relative to the limits) among the pairs
        it is *not* in; a leg scoring under half its own largest change explains the rest,
        and the best explainers lead. With three feet down one changed distance is explained
        by either of its feet: the one that has drifted from the cycle's tip (in B, since it
        was put down; ``drift`` (L,) [m]) leads. Legs that all fail to explain (two feet
        slipping) are returned by their own change."""
        size = np.maximum(np.abs(change) / self.travel_limit, np.abs(speed_pair) / self.speed_limit)
        own = size.max(axis=1)  # (L,) relative to the limits
        over = np.flatnonzero((travel > self.travel_limit) | (speed > self.speed_limit))
        scores = []
        for i in over:
            rest = np.delete(np.delete(size, i, axis=0), i, axis=1)
            scores.append(float(rest.max()) if rest.size else 0.0)
        order = sorted(range(len(over)), key=lambda k: (
            round(scores[k] - own[over[k]], 6), -drift[over[k]]))
        explain = [int(over[k]) for k in order if scores[k] < own[over[k]] / 2]
        return tuple(explain) if explain else tuple(int(over[k]) for k in order)

    def _rate(self) -> np.ndarray:
        """(L, L) least-squares slope of each pair's distance change over the ring [m/s]."""
        t = self._times - self._times.sum() / len(self._times)  # as np.mean
        den = float(t @ t)
        n_legs = self._changes.shape[1]
        if den <= 0.0:
            return np.zeros((n_legs, n_legs))
        # the mean of the changes cancels (sum t = 0): slope = sum_k t_k c_k / sum t^2
        return (t @ self._changes.reshape(len(t), -1)).reshape(n_legs, n_legs) / den

    def lift_off_index(self, legs: tuple[int, ...] | list[int]) -> int | None:
        """The cycle sample at which the first of ``legs`` lifts off (in contact at the
        previous sample, lifted at this one), or None if it never does (a leg that is
        always on the ground, or no leg given)."""
        if not legs:
            return None
        c = self.in_contact[:, legs[0]]
        starts = np.flatnonzero(np.roll(c, 1) & ~c)
        return int(starts[0]) if starts.size else None


def cycle_sample_dt(cycle_time: np.ndarray, period: float | None) -> float | None:
    """The time between a cycle's samples at the gait's pace [s]: its ``period`` [s] over
    its samples, else the median step of its samples' times ``cycle_time`` [s]; None if
    neither is known and positive."""
    n = len(cycle_time)
    if period is not None and math.isfinite(period) and period > 0 and n:
        return float(period) / n
    steps = np.diff(np.asarray(cycle_time, dtype=float))
    dt = float(np.median(steps)) if steps.size else math.nan
    return dt if math.isfinite(dt) and dt > 0 else None


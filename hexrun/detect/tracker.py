"""Slip detection by the feet on the ground: each supporting foot against the others.

An extension of the paper's detector (docs/runtime.md, "Early detection"). While the robot
walks, the measured configuration is matched to the gait cycle's phase
(:mod:`hexrun.detect.phase`); the cycle's contact schedule there
(:mod:`hexrun.detect.schedule`) says which feet support the robot, and the supporting feet's
distances (:mod:`hexrun.detect.pairs`) say whether one of them slipped: "the rate of change of
the tip position" the paper names as the natural extension of its M_constr check.
"""

from __future__ import annotations

import collections
import math
from typing import NamedTuple

import numpy as np

from hexrun.detect.contacts import HeightContacts
from hexrun.detect.limits import LearnRule, LimitLearner, Limits
from hexrun.detect.pairs import PairMonitor
from hexrun.detect.phase import PhaseEstimator, PhaseState
from hexrun.detect.schedule import ContactSchedule
from hexrun.errors import ConfigError
from hexrun.kernels import use_compiled
from hexrun.model.kinematics import HexapodModel

SETTLE_SAMPLES = 2
"""[samples] judged by the heights alone, a foot counts as supporting once it has been low
among the supporting feet this many joint samples in a row (a landing foot settles)."""

SWING = 0.25
"""[-] a foot higher than this fraction of the cycle's lift above the support plane swings
(a tipping robot raises its loaded feet less; another gait's swing raises them more)."""


class TrackVerdict(NamedTuple):
    """One tracking step.

    Attributes:
        slipping: armed and some supporting foot has moved against the others by more than
            the travel limit, or faster than the speed limit.
        legs: the legs judged to have slipped, the likeliest first (empty: none over).
        phase_index: the cycle sample of the phase estimate.
        travel: (L,) for each supporting foot, the largest change of its distance to another
            supporting foot since both were down [m] (0: not supporting, or alone).
        speed: (L,) the largest rate of such a change, over the last samples [m/s].
        armed: the tracker had seen the robot on its cycle (see :class:`CycleTracker`).
        learning: the tracker is still learning its limits (it reports no slip).
    """

    slipping: bool
    legs: tuple[int, ...]
    phase_index: int
    travel: np.ndarray
    speed: np.ndarray
    armed: bool
    learning: bool = False


class CycleTracker:
    """The gait cycle's phase and contact pattern, and the supporting feet's relative motion.

    Each supporting pair's distance is remembered when its later foot goes down; a foot
    whose distance to another supporting foot has changed by more than ``travel_limit`` [m],
    or changes faster than ``speed_limit`` [m/s] (least-squares slope over the last
    ``rate_samples`` samples), is *over* (:class:`~hexrun.detect.pairs.PairMonitor`). The
    tracker only reports a slip once *armed*: after ``arm_samples`` samples with the phase
    estimate agreeing with the joints (:class:`~hexrun.detect.phase.PhaseEstimator`). No
    foot is judged before the phase is locked, or while the gait engine blends back after
    a resume (it drags the feet it moves). :meth:`reset` disarms it and forgets the
    distances; given the sample at which the gait resumes, and when, the phase starts there.

    Args:
        model: the kinematic model.
        cycle_q: (n, nq) the gait cycle [rad].
        travel_limit: [m]. speed_limit: [m/s].
        rate_samples: samples in the rate fit (>= 2). arm_samples: samples to arm (>= 1).
        contact_tol: a cycle tip this close to the lowest tip of its sample is on the
            ground [m] (the contact pattern).
        sample_dt: the time between cycle samples at the gait's pace [s], or None.
        kernels: the pair monitor's path, as the runtime key ``kernels`` ("numpy", the
            reference; "compiled"; "auto"): the same bits either way.
        contacts: the feet's heights above the support plane (updated by its owner before
            each :meth:`update`), or None (the cycle's schedule alone). With them, while the
            phase is not locked, or a foot the schedule has supporting stands more than
            :data:`SWING` of the cycle's lift above the others and for a cycle period after
            (another gait walks, whose feet are down elsewhere in its phase), the supporting
            feet are those the heights say (:data:`SETTLE_SAMPLES`, without the surplus
            over the fewest the gait keeps down), and the tracker is armed after
            ``arm_samples`` samples of them.
        learn: learn the limits from the robot's own walking by this rule
            (:mod:`hexrun.detect.limits`: ``travel_limit`` and ``speed_limit`` are then the
            fixed limits it is bounded by), or None: the fixed limits. While it learns, for
            ``learn.cycles`` periods of the cycle of judged samples, the tracker reports no
            slip (``learning`` in each verdict); a cycle without a pace cannot learn.

    Attributes:
        schedule: the cycle's contact schedule. phase: the phase estimate.
    """

    def __init__(self, model: HexapodModel, cycle_q: np.ndarray, *, travel_limit: float,
                 speed_limit: float, rate_samples: int, arm_samples: int,
                 contact_tol: float, sample_dt: float | None = None,
                 kernels: str = "numpy", contacts: HeightContacts | None = None,
                 learn: LearnRule | None = None) -> None:
        if not (travel_limit > 0 and speed_limit > 0 and rate_samples >= 2
                and arm_samples >= 1):
            raise ConfigError("runtime.track_*", (travel_limit, speed_limit, rate_samples,
                                                  arm_samples),
                              "positive limits, >= 2 rate samples and >= 1 arming sample")
        self.model = model
        cycle_q = np.ascontiguousarray(cycle_q, dtype=float)  # (n, nq)
        self.schedule = ContactSchedule(model, cycle_q, contact_tol)
        self.phase = PhaseEstimator(cycle_q, sample_dt, arm_samples)
        self.pairs = PairMonitor(model.n_legs, rate_samples, travel_limit, speed_limit,
                                 compiled=use_compiled(kernels))
        self._none = np.zeros(model.n_legs, dtype=bool)
        self.contacts = contacts
        lift = float(np.ptp(self.schedule.cycle_tips[..., 2], axis=0).max()) \
            if len(cycle_q) else 0.0
        self.swing_tol = SWING * lift  # [m]
        period = self.phase.sample_dt * len(cycle_q) if self.phase.sample_dt else 0.0
        self.off_cycle_hold = float(period)  # [s]
        self._t_off = -math.inf  # the latest sample that disagreed with the schedule
        self._low_run = np.zeros(model.n_legs, dtype=np.int64)  # samples low in a row
        self._settled = np.zeros(model.n_legs, dtype=bool)
        self._high = np.zeros(model.n_legs, dtype=bool)
        self._heights_run = 0  # samples with the heights known since the reset
        self._counts: collections.deque[tuple[float, int]] = collections.deque()
        self.travel_limit, self.speed_limit = float(travel_limit), float(speed_limit)
        self.rate_samples, self.arm_samples = int(rate_samples), int(arm_samples)
        self.sample_dt = self.phase.sample_dt
        self.learner: LimitLearner | None = None
        if learn is not None:
            if not period > 0:
                raise ConfigError("runtime.track_limits", "learnt",
                                  "a cycle with a pace (the artefact stores none)")
            self.learner = LimitLearner(learn, Limits(self.travel_limit, self.speed_limit),
                                        learn.cycles * period)
            self.pairs.set_limits(math.inf, math.inf)  # none over while learning

    @property
    def learning(self) -> bool:
        """The limits are still being learnt (no slip reported)."""
        return self.learner is not None and self.learner.limits is None

    @property
    def limits(self) -> Limits:
        """The limits the pair monitor judges with now (the fixed ones while learning)."""
        if self.learning:
            return Limits(self.travel_limit, self.speed_limit)
        return Limits(self.pairs.travel_limit, self.pairs.speed_limit)

    @property
    def in_contact(self) -> np.ndarray:
        """(n, L) the cycle's contact pattern (read-only)."""
        return self.schedule.in_contact

    @property
    def land_tol(self) -> float:
        """A landing foot this close to the supporting feet's plane is down [m]."""
        return self.schedule.land_tol

    @property
    def armed(self) -> bool:
        """The tracker has seen the robot on its cycle since the last reset or lost phase."""
        return self.phase.armed

    @property
    def state(self) -> PhaseState:
        """The phase estimate's state."""
        return self.phase.state

    def reset(self, start: int | None = None, t_start: float = -math.inf) -> None:
        """Forget the distances and disarm (call when the robot leaves its cycle);
        ``start``: the cycle sample at which the gait will go on, if known, from time
        ``t_start`` [s] (the gait engine may first blend back to it)."""
        self.phase.reset(start, t_start)
        self.pairs.reset()
        if self.learner is not None:  # what was learnt is kept; the pause adds no time
            self.learner.pause()
        self._low_run[:] = 0
        self._heights_run = 0
        self._counts.clear()
        self._t_off = -math.inf

    def nearest(self, q: np.ndarray, *, everywhere: bool = False,
                around: int | None = None) -> int:
        """The cycle sample nearest ``q`` (see :meth:`PhaseEstimator.nearest`)."""
        return self.phase.nearest(q, everywhere=everywhere, around=around)

    def update(self, t: float, q: np.ndarray, tips_in_body: np.ndarray | None = None
               ) -> TrackVerdict:
        """Track one joint sample ``q`` (nq,) [rad] taken at ``t`` [s] (its foot tips in B
        (L, 3) [m], if already known)."""
        tips = self.model.tips_single(q) if tips_in_body is None else tips_in_body
        phase = self.phase
        idx = phase.update(t, q)
        judging = phase.locked and t >= phase.t_start
        down = self.schedule.down(idx, tips) if judging else self._none
        armed = phase.armed
        if self.contacts is not None and t >= phase.t_start:
            low = self.contacts.low
            self._low_run += 1
            self._low_run *= low
            self._heights_run += 1
            self._count_low(t, int(np.count_nonzero(low)))
            if not judging or self._off_cycle(t, down):  # another gait, or no phase
                down = self._settled_feet(self._fewest_low())
                judging = True
                armed = self._heights_run >= self.arm_samples
        step = self.pairs.update(t, tips, down, self.schedule.cycle_tips[idx], judging)
        if self.learning:
            self._learn(t, armed, step.travel, step.speed)
            return TrackVerdict(False, (), idx, step.travel, step.speed, armed, True)
        return TrackVerdict(armed and bool(step.legs), step.legs, idx, step.travel,
                            step.speed, armed)

    def _learn(self, t: float, armed: bool, travel: np.ndarray, speed: np.ndarray) -> None:
        """One sample into the learner (judged: armed, with a pair judged); at its end the
        pair monitor takes the learnt limits."""
        learner = self.learner
        assert learner is not None
        if not (armed and self.pairs.judging()):
            learner.pause()
        elif learner.add(t, float(travel.max()), float(speed.max())):
            self.pairs.set_limits(*learner.limits)  # type: ignore[misc]

    def _count_low(self, t: float, count: int) -> None:
        """Remember that ``count`` feet were low among the supporting ones at ``t`` [s], for
        the last cycle period."""
        counts = self._counts
        counts.append((t, count))
        while t - counts[0][0] > self.off_cycle_hold:
            counts.popleft()

    def _fewest_low(self) -> int:
        """The fewest feet low among the supporting ones over the last cycle period (at
        least three): how many feet the gait keeps down."""
        return max(min(c for _, c in self._counts), min(3, len(self._low_run)))

    def _settled_feet(self, fewest: int) -> np.ndarray:
        """(L,) the feet judged by their heights: low for :data:`SETTLE_SAMPLES` in a row,
        without the surplus over the ``fewest`` the gait keeps down (the feet down longest,
        which lift off next in a periodic gait, hand their load over and may slide while
        they do: the rule the cycle's schedule applies to its double support)."""
        settled = np.greater_equal(self._low_run, SETTLE_SAMPLES, out=self._settled)
        surplus = int(settled.sum()) - fewest
        if surplus > 0:
            feet = np.flatnonzero(settled)
            oldest = feet[np.argsort(-self._low_run[feet], kind="stable")[:surplus]]
            settled[oldest] = False
        return settled

    def _off_cycle(self, t: float, down: np.ndarray) -> bool:
        """The measured heights deny the cycle's contacts: a foot the schedule has supporting
        stands more than :attr:`swing_tol` above the others (it swings), at ``t`` [s] or
        within :attr:`off_cycle_hold` before it."""
        high = np.greater(self.contacts.height, self.swing_tol,  # type: ignore[union-attr]
                          out=self._high)
        if np.logical_and(high, down, out=high).any():
            self._t_off = t
        return t - self._t_off < self.off_cycle_hold

    def lift_off_index(self, legs: tuple[int, ...] | list[int]) -> int | None:
        """The cycle sample at which the first of ``legs`` lifts off (see
        :meth:`ContactSchedule.lift_off_index`)."""
        return self.schedule.lift_off_index(legs)

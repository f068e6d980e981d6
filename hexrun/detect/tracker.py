"""Slip detection by the feet on the ground: each supporting foot against the others.

An extension of the paper's detector (docs/runtime.md, "Early detection"). While the robot
walks, the measured configuration is matched to the gait cycle's phase
(:mod:`hexrun.detect.phase`); the cycle's contact schedule there
(:mod:`hexrun.detect.schedule`) says which feet support the robot, and the supporting feet's
distances (:mod:`hexrun.detect.pairs`) say whether one of them slipped: "the rate of change of
the tip position" the paper names as the natural extension of its M_constr check.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexrun.detect.pairs import PairMonitor
from hexrun.detect.phase import PhaseEstimator, PhaseState
from hexrun.detect.schedule import ContactSchedule
from hexrun.errors import ConfigError
from hexrun.kernels import use_compiled
from hexrun.model.kinematics import HexapodModel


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

    Attributes:
        schedule: the cycle's contact schedule. phase: the phase estimate.
    """

    def __init__(self, model: HexapodModel, cycle_q: np.ndarray, *, travel_limit: float,
                 speed_limit: float, rate_samples: int, arm_samples: int,
                 contact_tol: float, sample_dt: float | None = None,
                 kernels: str = "numpy") -> None:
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
        self.travel_limit, self.speed_limit = float(travel_limit), float(speed_limit)
        self.rate_samples, self.arm_samples = int(rate_samples), int(arm_samples)
        self.sample_dt = self.phase.sample_dt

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
        step = self.pairs.update(t, tips, down, self.schedule.cycle_tips[idx], phase.locked)
        armed = phase.armed
        return TrackVerdict(armed and bool(step.legs), step.legs, idx, step.travel,
                            step.speed, armed)

    def lift_off_index(self, legs: tuple[int, ...] | list[int]) -> int | None:
        """The cycle sample at which the first of ``legs`` lifts off (see
        :meth:`ContactSchedule.lift_off_index`)."""
        return self.schedule.lift_off_index(legs)

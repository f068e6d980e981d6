"""The gait cycle's phase, estimated from the joints: which cycle sample the robot is at.

With the time between cycle samples known, the estimate, once locked, runs on at the cycle's
pace and each joint sample nudges it towards the nearest cycle sample within a window of the
prediction (the gait runs at its recorded pace: the paper's robot repeats its cycle). It
locks when the nearest sample advances at that pace, and after a resume from the resumed
sample once the gait engine's blend back is over; without the pace it follows the nearest
sample within the window of the previous one. docs/runtime.md, "Early detection".
"""

from __future__ import annotations

import enum
import math

import numpy as np

from hexrun.cycle.search import WINDOW, CycleSearch

PULL = 0.25
"""[-] each joint sample moves the phase estimate this fraction of the way from where the
elapsed time puts it to the nearest sample, the way clipped to :data:`NUDGE` (the
compliant servos' joints lag, and near a tripod's touchdown the nearest sample can stand
still for a while, or jump, while the gait runs on)."""

NUDGE = 8
"""[samples] the estimate agrees with the joints when the nearest sample is this close."""

AGREE = 3
"""[samples] in a row whose nearest sample advances at the cycle's pace lock the phase."""

LOST = 8
"""[samples] more joint samples than this in a row at the window's edge: the phase is lost,
the estimate acquires it again."""


class PhaseState(enum.Enum):
    """Where the phase estimate stands."""

    FRESH = "fresh"
    """No joint sample since the reset: the next one is matched over the whole cycle."""
    ACQUIRING = "acquiring"
    """Matched over the whole cycle until the nearest sample advances at the cycle's pace."""
    LOCKED = "locked"
    """Runs at the cycle's pace, nudged by the joints (without a pace: follows the joints)."""
    BLENDING = "blending"
    """Locked at a resumed sample; stands there until the gait engine's blend back is over."""


_RUNNING = (PhaseState.LOCKED, PhaseState.BLENDING)


class PhaseEstimator:
    """The phase estimate over a gait cycle and whether it has found the robot's phase.

    Args:
        cycle_q: (n, nq) the gait cycle [rad].
        sample_dt: the time between cycle samples at the gait's pace [s], or None.
        arm_samples: samples with the estimate agreeing with the joints that arm it (>= 1).

    Attributes:
        state: see :class:`PhaseState`.
        index: the cycle sample of the latest joint sample (-1 when fresh).
        steady: the estimate agreed with the joints at the latest sample.
        armed: ``arm_samples`` steady samples since the phase was last locked (the robot is
            on its cycle); a lost phase disarms.
        t_start: the phase runs from this time [s] (the end of a resume's blend).
    """

    def __init__(self, cycle_q: np.ndarray, sample_dt: float | None, arm_samples: int) -> None:
        self.search = CycleSearch(cycle_q)
        self.n = self.search.n
        self.sample_dt = float(sample_dt) if sample_dt is not None and sample_dt > 0 else None
        self.arm_samples = int(arm_samples)
        self.reset()

    def reset(self, start: int | None = None, t_start: float = -math.inf) -> None:
        """Start afresh; ``start``: the cycle sample at which the gait will go on, if known,
        from time ``t_start`` [s] (the gait engine may first blend back to it)."""
        self._calm = 0  # steady samples towards arming
        self.index = int(start) % self.n if start is not None else -1
        self.state = PhaseState.BLENDING if start is not None else PhaseState.FRESH
        self._estimate = float(self.index)  # [samples] the phase estimate
        self._t_estimate = -math.inf  # [s] its time
        self.t_start = float(t_start)
        self._lost = 0  # samples in a row with the joints at the window's edge (locked)
        self._agree = 0  # samples in a row advancing at the cycle's pace (acquiring)
        self.steady = False
        self.armed = False

    @property
    def locked(self) -> bool:
        """The estimate runs at the cycle's pace (locked, or blending at a resumed sample)."""
        return self.state in _RUNNING

    def nearest(self, q: np.ndarray, *, everywhere: bool = False,
                around: int | None = None) -> int:
        """The cycle sample nearest ``q`` (joint space): within :data:`WINDOW` samples of
        ``around`` (default: the previous one) while tracking (a cheap search), over the
        whole cycle when fresh, with ``everywhere``, or when the window's best lies on its
        edge (without the cycle's pace only)."""
        centre = self.index if around is None else around
        if self.state is not PhaseState.FRESH and self.search.windowed and not everywhere:
            sample, _, k = self.search.window(q, centre)
            if self.sample_dt is not None or 0 < k < 2 * WINDOW:
                return sample
        return self.search.whole(q)[0]

    def update(self, t: float, q: np.ndarray) -> int:
        """The cycle sample of joint sample ``q`` (nq,) [rad] at ``t`` [s]; updates
        :attr:`steady` and :attr:`armed`."""
        self._step(t, q)
        self._calm += int(self.steady)
        if self._calm >= self.arm_samples:
            self.armed = True
        if not self.locked:  # lost the phase: start again
            self.armed = False
            self._calm = 0
        return self.index

    def _step(self, t: float, q: np.ndarray) -> None:
        if self.sample_dt is None or self.state is PhaseState.FRESH:  # no pace, or fresh
            prev = self.index
            self.index = self.nearest(q)
            self.steady = prev >= 0 and 0 <= self._wrap(self.index - prev) <= WINDOW
            running = self.sample_dt is None and prev >= 0  # no pace: the joints
            self.state = PhaseState.LOCKED if running else PhaseState.ACQUIRING
            self._estimate, self._t_estimate = float(self.index), float(t)
            return
        if t < self.t_start:  # the gait engine blends back to the resumed sample
            self.steady = False
            return
        since = max(self._t_estimate, self.t_start)  # -inf: a resume with no time given
        ran = max(0.0, t - since) / self.sample_dt if math.isfinite(since) else 0.0
        predicted = self._estimate + ran
        self._t_estimate = float(t)
        miss = self._run_on(q, predicted) if self.locked else self._acquire(q, predicted)
        self.steady = self.locked and abs(miss) <= NUDGE
        self.index = round(self._estimate) % self.n

    def _run_on(self, q: np.ndarray, predicted: float) -> float:
        """Locked: run on at the cycle's pace, nudged by the joints; the miss [samples]."""
        self.state = PhaseState.LOCKED  # a blend is over
        best = self.nearest(q, around=round(predicted))
        miss = self._wrap(best - predicted)
        self._estimate = (predicted + PULL * min(max(miss, -NUDGE), NUDGE)) % self.n
        self._lost = self._lost + 1 if abs(miss) >= WINDOW - 1 else 0
        if self._lost > LOST:
            self.state = PhaseState.ACQUIRING
        return miss

    def _acquire(self, q: np.ndarray, predicted: float) -> float:
        """Acquiring: the nearest sample of the whole cycle, until it runs at the pace."""
        best = self.nearest(q, everywhere=True)
        miss = self._wrap(best - predicted)
        self._estimate = float(best)
        self._agree = self._agree + 1 if abs(miss) <= NUDGE else 0
        self.state = PhaseState.LOCKED if self._agree >= AGREE else PhaseState.ACQUIRING
        self._lost = 0
        return miss

    def _wrap(self, d: float) -> float:
        """A signed difference of samples across the cycle's wrap, in [-n/2, n/2)."""
        n = self.n
        return (d + n / 2) % n - n / 2

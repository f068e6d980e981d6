"""A sampled gait cycle (:class:`Cycle`, generated or read from a cycle file) and the check that
it stays in M_stable (:func:`check_cycle_stable`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexrun.errors import CycleError
from hexrun.model.constraints import ConstraintMap

MIN_SAMPLES = 8
"""Fewest samples a cycle may have (matches the config's lower bound on ``gait.samples``)."""


@dataclass(frozen=True, eq=False)
class Cycle:
    """One gait cycle sampled at increasing phases (generated, or read from a cycle file).

    Arrays are copied and made read-only. Equality is not defined (compare the arrays).

    Attributes:
        phase: (n,) strictly increasing phases in [0, 1).
        time: (n,) strictly increasing time since the cycle started [s] (``phase * period``
            for a generated cycle).
        q: (n, nq) joint configurations [rad], columns in ``joint_names`` order.
        joint_names: (nq,) joint names.
        period: cycle duration [s], or None when unknown (e.g. a file without ``period_s``).
    """

    phase: np.ndarray
    time: np.ndarray
    q: np.ndarray
    joint_names: tuple[str, ...]
    period: float | None = None

    def __post_init__(self) -> None:
        names = tuple(self.joint_names)
        if not names or not all(isinstance(s, str) and s for s in names):
            raise CycleError("cycle joint_names must be a non-empty tuple of non-empty strings")
        if len(set(names)) != len(names):
            raise CycleError(f"cycle joint_names has repeats: {', '.join(names)}")
        phase = _frozen_float(self.phase, "phase")
        time = _frozen_float(self.time, "time")
        q = _frozen_float(self.q, "q")
        n = phase.shape[0] if phase.ndim == 1 else -1
        if n < MIN_SAMPLES:
            raise CycleError(f"cycle phase must be a 1-D array of at least {MIN_SAMPLES} "
                             f"samples, got shape {phase.shape}")
        if time.shape != (n,) or q.shape != (n, len(names)):
            raise CycleError(f"cycle shapes disagree: phase {phase.shape}, time {time.shape}, "
                             f"q {q.shape}; expected time ({n},) and q ({n}, {len(names)})")
        if phase[0] < 0.0 or phase[-1] >= 1.0:
            raise CycleError(f"cycle phase must lie in [0, 1), got [{phase[0]!r}, {phase[-1]!r}]")
        for label, arr in (("phase", phase), ("time", time)):
            k = _first_not_increasing(arr)
            if k is not None:
                raise CycleError(f"cycle {label} must be strictly increasing: sample {k} is "
                                 f"{arr[k]!r} after {arr[k - 1]!r}")
        if self.period is not None:
            period = float(self.period)
            if not (np.isfinite(period) and period > 0):
                raise CycleError(f"cycle period must be a finite number > 0 [s], got {period!r}")
            object.__setattr__(self, "period", period)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "phase", phase)
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "q", q)

    @property
    def n_samples(self) -> int:
        """Number of samples n."""
        return int(self.phase.shape[0])


def _frozen_float(value: object, name: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CycleError(f"cycle {name} must be numeric ({exc})") from exc
    if not np.all(np.isfinite(arr)):
        raise CycleError(f"cycle {name} contains NaN or inf")
    arr.setflags(write=False)
    return arr


def _first_not_increasing(arr: np.ndarray) -> int | None:
    bad = np.nonzero(np.diff(arr) <= 0)[0]
    return int(bad[0]) + 1 if bad.size else None


def check_cycle_stable(cmap: ConstraintMap, cycle: Cycle) -> None:
    """Require every configuration of ``cycle`` to lie in M_stable (predicted orientation).

    Raises:
        CycleError: the joint names differ from the model's, or some samples leave M_stable;
            the message counts them and explains the first.
    """
    names = tuple(cmap.model.joint_names)
    if cycle.joint_names != names:
        raise CycleError(f"cycle joints ({', '.join(cycle.joint_names)}) are not the robot's "
                         f"({', '.join(names)})")
    ok = cmap.in_stable(cycle.q)
    if np.all(ok):
        return
    bad = np.nonzero(~ok)[0]
    k = int(bad[0])
    mode = cmap.constraints.mode
    raise CycleError(f"cycle leaves M_stable (mode '{mode}') at {bad.size} of {cycle.n_samples} "
                     f"samples; first at phase {cycle.phase[k]:.6f}: "
                     f"{cmap.explain_unstable(cycle.q[k], mm_digits=2, deg_digits=3)}")

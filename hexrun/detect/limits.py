"""The tracker's limits learnt from the robot's own walking (``[runtime] track_limits =
"learnt"``).

While the robot walks its first ``track_learn_cycles`` gait cycles (armed, with pairs of
supporting feet judged), the tracker reports no slip and collects, for every such joint
sample, the largest |change| of a supporting pair's distance and the largest |rate| of such
a change: what the pair monitor compares with its limits. Then each limit becomes the
``track_learn_quantile`` quantile of its samples times ``track_learn_margin``, kept within
[:data:`~hexrun.config.runtime.LEARN_FLOOR`,
:data:`~hexrun.config.runtime.LEARN_CEILING`] times the fixed limit (docs/runtime.md,
"Learnt limits").
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hexrun.config.runtime import LEARN_CEILING, LEARN_FLOOR
from hexrun.errors import ConfigError


class LearnRule:
    """How the limits are learnt.

    Args:
        cycles: gait cycles of armed walking to learn from (> 0).
        quantile: the quantile of the samples taken, in (0, 1].
        margin: the factor on it (>= 1).

    Raises:
        ConfigError: a value out of its range.
    """

    def __init__(self, cycles: float, quantile: float, margin: float) -> None:
        if not (cycles > 0 and 0 < quantile <= 1 and margin >= 1):
            raise ConfigError("runtime.track_learn_*", (cycles, quantile, margin),
                              "> 0 cycles, a quantile in (0, 1] and a margin >= 1")
        self.cycles, self.quantile, self.margin = float(cycles), float(quantile), float(margin)


class Limits(NamedTuple):
    """The pair monitor's limits: ``travel`` [m] and ``speed`` [m/s]."""

    travel: float
    speed: float


class LimitLearner:
    """Collects the judged samples' travel and speed for ``seconds`` [s] of armed walking
    (the time between consecutive judged samples, summed; a pause, such as a recovery,
    adds nothing), then sets :attr:`limits` from them by ``rule`` around ``fixed``.

    Attributes:
        limits: the learnt limits, None while learning. quantiles: the samples' quantiles
            they were set from (before the margin and the bounds), None while learning.
        samples: judged samples so far. learnt_s: judged walking so far [s].
    """

    def __init__(self, rule: LearnRule, fixed: Limits, seconds: float) -> None:
        self.rule, self.fixed, self.seconds = rule, fixed, float(seconds)
        self.limits: Limits | None = None
        self.quantiles: Limits | None = None
        self._travel: list[float] = []
        self._speed: list[float] = []
        self._t_prev: float | None = None
        self.learnt_s = 0.0

    @property
    def samples(self) -> int:
        return len(self._travel)

    def pause(self) -> None:
        """The latest sample was not judged: the next judged one adds no time."""
        self._t_prev = None

    def add(self, t: float, travel: float, speed: float) -> bool:
        """A judged sample at ``t`` [s] with its largest travel [m] and speed [m/s]; True
        when it completes the learning (:attr:`limits` then set)."""
        if self._t_prev is not None and t > self._t_prev:
            self.learnt_s += t - self._t_prev
        self._t_prev = t
        self._travel.append(travel)
        self._speed.append(speed)
        if self.learnt_s < self.seconds:
            return False
        self.quantiles = Limits(*(float(np.quantile(np.asarray(v), self.rule.quantile))
                                  for v in (self._travel, self._speed)))
        self.limits = Limits(*(min(max(q * self.rule.margin, LEARN_FLOOR * f),
                                   LEARN_CEILING * f)
                               for q, f in zip(self.quantiles, self.fixed, strict=True)))
        self._travel, self._speed = [], []
        return True

"""The gait executor walking the gait engine under a command schedule (``--scenario course``).

:class:`CourseExecutor` is a :class:`~hexsim.control.executor.GaitExecutor` whose walk is
:class:`hexgait.engine.GaitEngine` following a schedule of body-velocity targets and gait
switches (:class:`hexsim.synthetic.walk_streams.Leg`, times on the *course clock*), not the
recorded cycle. In mode ``walk`` the course clock runs with the controller's clock and the
engine's joints (IK warm-started from the last command) are the servo commands. A ``recover``
path (and a hold) pauses the course clock: the engine is not stepped, so its stance feet stay
where they are in its world and its command, gait and phase are kept. ``resume`` blends from
the last command to the engine's joints at the moment it paused, and the course then
continues from there: the schedule is walked in course time, so every target and switch
comes as late as the pauses add up. The decision's ``phase`` names a phase of the recorded
cycle, which the engine cannot use: it is ignored (the engine continues its own gait and
phase). Times are seconds; joints (nq,) [rad] in hexrun order."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hexgait.engine import GaitEngine
from hexgait.tripod import TripodGait
from hexsim.control.executor import ExecutorConfig, ExecutorMode, GaitExecutor
from hexsim.synthetic.walk_streams import Leg


def advance(engine: GaitEngine, schedule: Sequence[Leg], due: int, t: float) -> int:
    """Step ``engine`` to course time ``t`` [s], applying the schedule's entries (sorted by
    time) from index ``due`` at their own times; the index of the first entry not applied."""
    while due < len(schedule) and schedule[due].t <= t:
        leg = schedule[due]
        if leg.t > engine.t:
            engine.step(leg.t - engine.t)
        engine.set_command(leg.command)
        if leg.gait is not None:
            engine.switch_gait(leg.gait)
        due += 1
    if t > engine.t:
        engine.step(t - engine.t)
    return due


class CourseExecutor(GaitExecutor):
    """Walk, path, hold and blend with the gait engine as the walk (module docstring).

    Args:
        engine: a standing engine (its clock at the course's start).
        schedule: the course: targets and gait switches at course times [s].
        gait: the recorded cycle (the base class keeps it; the walk does not use it).
        config: blend and settle times.
        t0: controller time at which the course starts [s].
    """

    def __init__(self, engine: GaitEngine, schedule: Sequence[Leg], gait: TripodGait,
                 config: ExecutorConfig | None = None, *, t0: float = 0.0) -> None:
        self.engine = engine
        self.schedule = tuple(sorted(schedule, key=lambda leg: leg.t))
        self._due = advance(engine, self.schedule, 0, engine.t)
        self._tau0 = engine.t  # course time at _t_walk [s]
        super().__init__(gait, config, phase=0.0, t0=t0)
        self._last = engine.q()
        self._offset = np.zeros_like(self._last)

    @property
    def phase(self) -> float:
        """The engine's gait phase [0, 1) (of the gait it walks, :attr:`gait_name`)."""
        return float(self.engine.phase)

    @property
    def course_t(self) -> float:
        """Where on the course clock the engine is [s] (held while paused)."""
        return float(self.engine.t)

    @property
    def gait_name(self) -> str:
        return self.engine.gait.name

    def walk_tips_in_body(self) -> np.ndarray:
        return self.engine.tips_in_body()

    def _walk_q(self, t: float) -> np.ndarray:
        self._due = advance(self.engine, self.schedule, self._due,
                            self._tau0 + (t - self._t_walk))
        return self.engine.q(self._last)

    def _resume_q(self, phase: float) -> np.ndarray:
        return self.engine.q(self._last)  # the recorded cycle's phase means nothing here

    def _pause(self, t: float) -> None:
        if self.mode is ExecutorMode.WALK:
            self._tau0 = self.engine.t  # where the last walking command left it
            self._t_pause = float(t)

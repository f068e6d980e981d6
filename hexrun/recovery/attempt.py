"""One planning attempt of Algorithm 2: the next candidate, its problem, the plan, the path.

Each call of :meth:`RecoveryAttempts.next` takes the next candidate c_stable of the walk
(:mod:`hexrun.recovery.walk`), builds the recovery problem from c_current to it, plans, and
densifies, times and (with compliant servos) compensates the path; a failure of any step is a
``hold`` and the next call tries the next candidate. Every attempt is logged (``attempt``) and
reported in the decision (:class:`~hexrun.decision.AttemptReport`). Its times come from the
stabiliser's clock (:mod:`hexrun.recovery.clock`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hexrun.config import RuntimeConfig
from hexrun.decision import AttemptReport, Decision, Kind
from hexrun.events import EventLog
from hexrun.model.constraints import ConstraintMap
from hexrun.model.kinematics import HexapodModel
from hexrun.recovery.clock import Clock
from hexrun.recovery.deflection import compensated
from hexrun.recovery.effort import RecoveryEffort
from hexrun.recovery.ompl_planner import RecoveryPlanner
from hexrun.recovery.problem import build_recovery_problem
from hexrun.recovery.trajectory import densify, time_parameterise
from hexrun.recovery.walk import CandidateWalk
from hexrun.stable_list.populate import Candidate


class _Path(NamedTuple):
    path: np.ndarray  # (m, nq) the states to measure [rad]
    times: np.ndarray  # (m,) from the start of execution [s]
    command: np.ndarray | None  # (m, nq) what to command the compliant servos [rad]


class RecoveryAttempts:
    """The planning attempts of one stabiliser, one per call.

    Args:
        model: the kinematics. cmap: the runtime's constraint map (its support prediction
            for the deflection model). plan_cmap: the constraint map recoveries are planned
            with (no stability margin). check_step: the edge-check step [rad].
        walk: the candidates. effort: the recovery's counters. config: run-time parameters.
        log: the event log. clock: what the attempts and the planning cap are timed by
            (seconds; None: :func:`time.perf_counter`; :mod:`hexrun.recovery.clock`).

    Attributes:
        planner: the OMPL planner. plan_id: the id of the newest plan (0: none yet).
    """

    def __init__(self, model: HexapodModel, cmap: ConstraintMap, plan_cmap: ConstraintMap,
                 check_step: float, walk: CandidateWalk, effort: RecoveryEffort,
                 config: RuntimeConfig, log: EventLog, clock: Clock | None = None) -> None:
        self.model, self.cmap, self.plan_cmap = model, cmap, plan_cmap
        self.check_step, self.walk, self.effort = check_step, walk, effort
        self.config, self.log = config, log
        self.planner = RecoveryPlanner(plan_cmap, seed=config.seed,
                                       straight_line_first=config.straight_line_first,
                                       max_iterations=config.plan_iterations,
                                       shortcut_steps=config.shortcut_steps,
                                       kernels=config.kernels, clock=clock)
        self.clock = self.planner.clock
        self.plan_id = 0
        self._no_candidate = False  # "no_candidate" was logged for this detection

    def start(self, slip_legs: tuple[int, ...]) -> None:
        """A new recovery, for a detection of these slipped legs (most slipped first)."""
        self._no_candidate = False
        self.walk.start(slip_legs)

    def stop(self) -> None:
        """The recovery is over."""
        self.walk.stop()

    def next(self, t: float, q: np.ndarray, roll: float, pitch: float) -> Decision:
        """One attempt at ``t`` [s] from c_current ``q`` (nq,) [rad] with the measured roll
        and pitch about the ground [rad]: ``recover`` with the path, or ``hold``."""
        candidate = self.walk.next(t, q, self.log)
        if candidate is None:
            reason = (f"no candidate: the list is empty and P has no point within "
                      f"{8 * self.config.radius:g} rad of c_current")
            if not self._no_candidate:  # once per detection, not on every call
                self.log.emit(t, "no_candidate", message=reason)
                self._no_candidate = True
            return Decision(Kind.HOLD, t, reason=reason)
        self._no_candidate = False
        t0 = self.clock()
        fields: dict[str, object] = {"attempt": self.effort.attempts + 1,
                                     "set_age": candidate.set_age,
                                     "member": candidate.member,
                                     "from_cloud": candidate.from_cloud}
        try:  # a failing attempt, whatever failed, is a hold: the next call tries the next
            planned = self._path(t, q, roll, pitch, candidate, fields)
        except Exception as exc:
            effort = self.effort
            if effort.attempts < fields["attempt"]:  # type: ignore[operator]
                effort.attempt(np.zeros(2))  # the problem could not be built
            fields.update(status="error", plan_time_s=self.clock() - t0)
            self.log.emit(t, "attempt", **fields, message=f"{type(exc).__name__}: {exc}")
            return Decision(Kind.HOLD, t, reason=f"attempt {effort.attempts}: error",
                            attempt=self._report(fields))
        if isinstance(planned, Decision):
            return planned
        path, times, command = planned
        self.effort.planned()
        self.plan_id += 1
        self.log.emit(t, "attempt", **fields, path_states=len(path),
                      path_length_rad=float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()),
                      duration_s=float(times[-1]), call_time_s=self.clock() - t0)
        return Decision(Kind.RECOVER, t, path=path, times=times, command=command,
                        plan_id=self.plan_id, reason=f"attempt {self.effort.attempts}",
                        attempt=self._report(fields))

    def _path(self, t: float, q: np.ndarray, roll: float, pitch: float, candidate: Candidate,
              fields: dict[str, object]) -> Decision | _Path:
        """The problem, the plan and the path to execute (or the ``hold`` of a plan that
        failed); may raise, which the caller turns into a hold."""
        effort, cfg = self.effort, self.config
        problem = build_recovery_problem(self.plan_cmap, q, roll, pitch, candidate.q,
                                         check_step=self.check_step)
        effort.attempt(problem.orientation_offset)
        result = self.planner.plan(problem, cfg.plan_budget)
        fields.update(status=result.status, plan_time_s=result.plan_time,
                      states_checked=result.states_checked, iterations=result.iterations,
                      capped=result.capped)
        if result.status != "solved" or result.path is None:
            self.log.emit(t, "attempt", **fields, message=result.message)
            return Decision(Kind.HOLD, t, reason=f"attempt {effort.attempts}: "
                            f"{result.status}", attempt=self._report(fields))
        path = densify(self.model, result.path, cfg.path_tip_step)
        times = time_parameterise(path, cfg.joint_speed)
        command = compensated(self.model, self.cmap.support, path, cfg.servo_stiffness) \
            if cfg.servo_stiffness > 0 else None
        return _Path(path, times, command)

    def _report(self, fields: dict[str, object]) -> AttemptReport:
        """The decision's copy of the attempt event's work fields."""
        return AttemptReport(str(fields["status"]), int(fields.get("states_checked", 0)),  # type: ignore[call-overload]
                             int(fields.get("iterations", 0)),  # type: ignore[call-overload]
                             float(fields["plan_time_s"]),  # type: ignore[arg-type]
                             bool(fields.get("capped", False)), self.effort.attempts)

    def close(self) -> None:
        """Release the planner's OMPL objects."""
        self.planner.close()

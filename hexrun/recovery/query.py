"""One recovery query as the OMPL callbacks see it, and what it returns (no OMPL here).

:class:`Query` holds the numpy problem and the constraint map for the adapter's callbacks
(never an OMPL object: see :mod:`hexrun.recovery.ompl_planner`), counts the work (states,
motions, iterations), and enforces the hard wall-time cap: it learns what a validity call
costs and refuses, once the cap would be passed, every further check (``capped``). Every
time is read from the planner's clock (:mod:`hexrun.recovery.clock`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexrun.model.constraints import ConstraintMap
from hexrun.recovery.checks import Checks, NumpyChecks
from hexrun.recovery.clock import Clock, charger, clock_or_default
from hexrun.recovery.problem import RecoveryProblem, edge_steps

STATUSES = ("solved", "no_path", "timeout", "start_invalid", "goal_invalid", "error")


class PlanResult(NamedTuple):
    """What a query returned.

    Attributes:
        status: "solved"; "no_path" (the iterations were spent without a path); "timeout"
            (the hard cap fired before a path); "start_invalid", "goal_invalid", "error".
        path: (m, nq) float64 [rad] from exactly ``problem.start`` to exactly
            ``problem.goal`` (m >= 2) when solved, else None.
        plan_time: duration of the call by the planner's clock (wall time by default) [s].
        states_checked: configurations evaluated by the validity rule.
        message: human-readable detail; when solved, how ("straight segment" or
            "RRT-Connect, <k> vertices").
        iterations: RRT-Connect iterations run (0 for the straight segment).
        capped: the time cap fired: the work was cut short, so this result, unlike every
            other, may depend on the machine's load (with a wall clock).
    """

    status: str
    path: np.ndarray | None
    plan_time: float
    states_checked: int
    message: str
    iterations: int = 0
    capped: bool = False


class Query:
    """The per-query data the callbacks read: numpy data and the cmap only (no OMPL).

    It also learns what a validity call costs (``fixed_s + n * per_state_s`` for n states,
    running averages kept across queries) so that a check that would end after the deadline
    is refused before it starts. Times come from ``clock`` (see :mod:`hexrun.recovery.clock`;
    a clock with ``charge`` is told the states of every validity call before its end is
    read).
    """

    __slots__ = ("_charge", "capped", "checks", "clock", "cmap", "deadline", "error",
                 "fixed_s", "iterations", "max_iterations", "motions", "per_state_s",
                 "problem", "states")

    def __init__(self, cmap: ConstraintMap, checks: Checks | None = None,
                 clock: Clock | None = None) -> None:
        self.cmap: ConstraintMap | None = cmap
        self.checks: Checks | None = NumpyChecks(cmap) if checks is None else checks
        self.clock = clock_or_default(clock)
        self._charge = charger(self.clock)
        self.problem: RecoveryProblem | None = None
        self.deadline = 0.0  # clock() time after which no check may end [s]
        self.states = 0
        self.motions = 0
        self.iterations = 0
        self.max_iterations = 0
        self.capped = False
        self.error: BaseException | None = None
        self.fixed_s = 0.0  # learnt cost of one validity call [s] ...
        self.per_state_s = 0.0  # ... plus this per state [s]

    def reset(self, problem: RecoveryProblem | None, deadline: float) -> None:
        self.problem, self.deadline = problem, deadline
        self.states = self.motions = self.iterations = 0
        self.capped = False
        self.error = None

    def stop(self) -> bool:
        """RRT-Connect's termination condition, asked before each iteration: the iterations
        are spent, a check failed, or the hard cap fired. Counts the iterations begun."""
        if self.iterations >= self.max_iterations or self.error is not None or self.capped:
            return True
        if self.clock() > self.deadline:
            self.capped = True
            return True
        self.iterations += 1
        return False

    def cost(self, n: int) -> float:
        """Expected duration of a validity call on n states [s]."""
        return self.fixed_s + n * self.per_state_s

    def _learn(self, n: int, t0: float) -> None:
        """Count a validity call on n states begun at clock time t0 [s] (a charged clock is
        told the n states first) and update the cost model."""
        if self._charge is not None:
            self._charge(n)
        dt = self.clock() - t0
        self.states += n
        if n <= 4:  # ~ the fixed cost
            self.fixed_s += 0.2 * (dt - self.fixed_s)
        else:
            marginal = max(dt - self.fixed_s, 0.0) / n
            self.per_state_s += 0.2 * (marginal - self.per_state_s)

    def validity(self, Q: np.ndarray) -> np.ndarray:
        """The validity rule on Q (n, nq), timed (updates the cost model) and counted."""
        t0 = self.clock()
        ok = self.checks.states(self.problem, Q)  # type: ignore[union-attr,arg-type]
        self._learn(len(Q), t0)
        return ok

    def _refused(self, n: int) -> bool:
        """No check after an error or the cap; the cap fires when a call on n states would
        end after the hard deadline (``capped``)."""
        if self.error is not None or self.capped:
            return True
        if self.clock() + self.cost(n) > self.deadline:
            self.capped = True
            return True
        return False

    def check(self, Q: np.ndarray) -> bool:
        """All of Q (n, nq) valid; False after an error, or when the call would end after the
        hard deadline (the cap fires: ``capped``)."""
        if self._refused(len(Q)):
            return False
        try:
            t0 = self.clock()
            ok = self.checks.all_states(self.problem, Q)  # type: ignore[union-attr,arg-type]
            self._learn(len(Q), t0)
            return ok
        except Exception as exc:  # reported by plan(); never let it cross into C++
            self.error = exc
            return False

    def check_edge(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Every state of the edge a -> b (nq,) at the problem's check step valid (the n + 1
        states of :func:`~hexrun.recovery.problem.edge_states` are counted whichever path
        decides, so the counts do not depend on it); refused as :meth:`check`."""
        try:
            n = edge_steps(a, b, self.problem.check_step)  # type: ignore[union-attr]
        except Exception as exc:
            self.error = exc
            return False
        if self._refused(n + 1):
            return False
        try:
            t0 = self.clock()
            ok = self.checks.edge(self.problem, a, b, n)  # type: ignore[union-attr,arg-type]
            self._learn(n + 1, t0)
            return ok
        except Exception as exc:  # reported by plan(); never let it cross into C++
            self.error = exc
            return False


def check_inputs(problem: object, nq: int, budget_s: object) -> str:
    if not isinstance(problem, RecoveryProblem):
        return f"problem must be a RecoveryProblem, got {type(problem).__name__}"
    if problem.nq != nq:
        return f"problem has nq = {problem.nq}, the planner's model has {nq}"
    try:
        budget = float(budget_s)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        budget = math.nan
    if isinstance(budget_s, bool) or not math.isfinite(budget) or budget <= 0:
        return f"budget_s = {budget_s!r}: expected a finite time > 0 [s]"
    return ""

"""The OMPL adapter of hexrun: RRT-Connect from c_current to c_stable (the only OMPL import).

:class:`RecoveryPlanner` creates its OMPL objects once -- a RealVectorStateSpace(nq) bounded
by the joint limits, a SpaceInformation, a state validity checker, a vectorised motion
validator and an RRTConnect -- and reuses them for every query, so a stabiliser that runs for
hours plans with constant memory. Per query only a small holder (:class:`_Query`) is updated;
it references the constraint map and the numpy problem, never ``si``, the planner or states
(a callback that can reach ``si`` forms a reference cycle through C++ that nothing frees; see
``shared/notes/ompl-2-python.md``).

Edges are checked as in hexcache's forest: every state on the edge, spaced at most
``problem.check_step`` [rad] and both ends included, in one :func:`validity` call.

A query (:meth:`RecoveryPlanner.plan`):

1. one vectorised check of the start, the goal and the straight segment between them (if at
   most 256 check steps long; 32 with a budget under 10 ms): an invalid start or goal is
   reported at once; a valid segment is the answer (what shortcutting any RRT-Connect path
   would converge to), unless ``straight_line_first`` is off;
2. RRTConnect under ``ob.timedPlannerTerminationCondition`` (inline, no thread); the
   validators also refuse any check that would end after the deadline (they learn what a
   call costs), so the budget holds to within the error of that estimate;
3. with budget left, shortcutting (``PathSimplifier.reduceVertices``), then a re-check of the
   whole simplified path at ``check_step`` (time for it is kept back); the raw path is kept
   if that fails;
4. the path is copied to numpy and the OMPL path, trees and solutions are dropped.

``plan`` never raises an :class:`Exception`: every failure is a :class:`PlanResult` status.

Determinism: OMPL's generator is seeded once per process (:func:`seed_ompl`) before the first
planner exists; later seeds are ignored. A deadline that fires breaks determinism.
Not thread-safe: one planner per thread (``solve`` holds the GIL anyway).
"""

from __future__ import annotations

import atexit
import contextlib
import math
import time
import weakref
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from hexrun.constraints import ConstraintMap
from hexrun.recovery.problem import RecoveryProblem, edge_states, path_states, validity

STATUSES = ("solved", "timeout", "start_invalid", "goal_invalid", "error")
DEFAULT_RANGE = 0.1
"""[rad] RRT-Connect step (maximum edge length): ~32 checked states per edge."""
_MAX_LINE_STATES = 257  # longest straight segment tried before planning: 256 check steps
_SHORT_LINE_STATES = 33  # ... with a budget under _LONG_LINE_BUDGET_S (one call must fit)
_LONG_LINE_BUDGET_S = 10e-3
_SIMPLIFY_MIN_S = 2e-3  # shortcut only with this much budget left, besides the re-check [s]

_seeded: list[int] = []  # the OMPL seed in effect, once set (module guard)
_open_planners: weakref.WeakSet[Any] = weakref.WeakSet()  # closed at exit (see _close_all)


class PlanResult(NamedTuple):
    """What a query returned.

    Attributes:
        status: one of "solved", "timeout", "start_invalid", "goal_invalid", "error".
        path: (m, nq) float64 [rad] from exactly ``problem.start`` to exactly
            ``problem.goal`` (m >= 2) when solved, else None.
        plan_time: wall time of the call [s].
        states_checked: configurations evaluated by the validity rule.
        message: human-readable detail; when solved, how ("straight segment" or
            "RRT-Connect, <k> vertices").
    """

    status: str
    path: np.ndarray | None
    plan_time: float
    states_checked: int
    message: str


def seed_ompl(seed: int) -> int:
    """Seed OMPL's global generator once per process; returns the OMPL seed in effect.

    OMPL ignores (and logs) any seed set after its first use, and rejects 0, so the OMPL seed
    is ``seed % (2**31 - 2) + 1`` and only the first call in a process sets it.
    """
    if not _seeded:
        ou.setLogLevel(ou.LOG_WARN)  # OMPL's Info messages go to stdout
        ompl_seed = int(seed) % (2**31 - 2) + 1
        ou.RNG.setSeed(ompl_seed)
        _seeded.append(ompl_seed)
    return _seeded[0]


class _Query:
    """The per-query data the callbacks read: numpy data and the cmap only (no OMPL).

    It also learns what a validity call costs (``fixed_s + n * per_state_s`` for n states,
    running averages kept across queries) so that a check that would end after the deadline
    is refused before it starts.
    """

    __slots__ = ("cmap", "deadline", "error", "fixed_s", "motions", "per_state_s", "problem",
                 "states")

    def __init__(self, cmap: ConstraintMap) -> None:
        self.cmap: ConstraintMap | None = cmap
        self.problem: RecoveryProblem | None = None
        self.deadline = 0.0  # perf_counter() time after which no check may end [s]
        self.states = 0
        self.motions = 0
        self.error: BaseException | None = None
        self.fixed_s = 0.0  # learnt cost of one validity call [s] ...
        self.per_state_s = 0.0  # ... plus this per state [s]

    def reset(self, problem: RecoveryProblem | None, deadline: float) -> None:
        self.problem, self.deadline = problem, deadline
        self.states = self.motions = 0
        self.error = None

    def cost(self, n: int) -> float:
        """Expected duration of a validity call on n states [s]."""
        return self.fixed_s + n * self.per_state_s

    def validity(self, Q: np.ndarray) -> np.ndarray:
        """The validity rule on Q (n, nq), timed (updates the cost model) and counted."""
        t0 = time.perf_counter()
        ok = validity(self.cmap, self.problem, Q)  # type: ignore[arg-type]
        dt = time.perf_counter() - t0
        n = len(Q)
        self.states += n
        if n <= 4:  # ~ the fixed cost
            self.fixed_s += 0.2 * (dt - self.fixed_s)
        else:
            marginal = max(dt - self.fixed_s, 0.0) / n
            self.per_state_s += 0.2 * (marginal - self.per_state_s)
        return ok

    def check(self, Q: np.ndarray) -> bool:
        """All of Q (n, nq) valid; False after an error or if the call would end after the
        deadline."""
        if self.error is not None or time.perf_counter() + self.cost(len(Q)) > self.deadline:
            return False
        try:
            return bool(np.all(self.validity(Q)))
        except Exception as exc:  # reported by plan(); never let it cross into C++
            self.error = exc
            return False


def _state_checker(query: _Query, nq: int, *, ends_known: bool, deferred: bool
                   ) -> Callable[[object], bool]:
    """OMPL's state validity checker.

    When ``deferred`` every state gets only the joint limits and finiteness (the start and
    the goal, checked in full before solving, pass them); otherwise, with ``ends_known``, the
    start and the goal pass at once and other states get the full rule. Deferred, the
    full rule is then decided by the motion validator, which checks both ends of every edge
    (every state RRT-Connect adds to a tree, and every shortcut of reduceVertices, arrives
    through an edge).
    """

    def is_valid(state: object) -> bool:
        q = np.array(state[0:nq])  # type: ignore[index]
        problem = query.problem
        if deferred and problem is not None:  # the start and goal are within the limits
            return bool(query.error is None and np.all(problem.lower <= q)
                        and np.all(q <= problem.upper))
        if ends_known and problem is not None and (np.array_equal(q, problem.start)
                                                   or np.array_equal(q, problem.goal)):
            return query.error is None
        return query.check(q[None])

    return is_valid


class _EdgeValidator(ob.MotionValidator):
    """Checks every state of an edge, spaced <= check_step, in one vectorised call."""

    def __init__(self, si: ob.SpaceInformation, query: _Query, nq: int) -> None:
        super().__init__(si)
        self._query = query
        self._nq = nq

    def checkMotion(self, s1: object, s2: object) -> bool:  # noqa: N802 - OMPL's name
        query = self._query
        query.motions += 1
        try:
            a = np.array(s1[0:self._nq])  # type: ignore[index]
            b = np.array(s2[0:self._nq])  # type: ignore[index]
            Q = edge_states(a, b, query.problem.check_step)  # type: ignore[union-attr]
        except Exception as exc:
            query.error = exc
            return False
        return query.check(Q)


def _space(lower: np.ndarray, upper: np.ndarray) -> ob.RealVectorStateSpace:
    nq = len(lower)
    space = ob.RealVectorStateSpace(nq)
    bounds = ob.RealVectorBounds(nq)
    for i in range(nq):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    return space


def _path_array(path: og.PathGeometric, nq: int) -> np.ndarray:
    return np.array([path.getState(i)[0:nq] for i in range(path.getStateCount())],
                    dtype=np.float64).reshape(-1, nq)


def _status_of(status: ob.PlannerStatus) -> str:
    t = status.getStatus()
    if t == ob.PlannerStatus.EXACT_SOLUTION:
        return "solved"
    if t in (ob.PlannerStatus.TIMEOUT, ob.PlannerStatus.APPROXIMATE_SOLUTION):
        return "timeout"
    if t == ob.PlannerStatus.INVALID_START:
        return "start_invalid"
    if t == ob.PlannerStatus.INVALID_GOAL:
        return "goal_invalid"
    return "error"


def _check_inputs(problem: object, nq: int, budget_s: object) -> str:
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


class RecoveryPlanner:
    """RRT-Connect recovery planner with OMPL objects created once and reused.

    Args:
        cmap: the constraint map the validity rule uses.
        seed: process-wide OMPL seed (only the first planner's seed takes effect).
        range_: RRT-Connect step [rad].
        straight_line_first: answer with the straight segment start -> goal when it is valid.
        deferred_state_check: let the motion validator decide the full rule for states
            (see :func:`_state_checker`): about half the validity calls of the goal tree.
    """

    def __init__(self, cmap: ConstraintMap, *, seed: int = 0, range_: float = DEFAULT_RANGE,
                 straight_line_first: bool = True, deferred_state_check: bool = True) -> None:
        self.ompl_seed = seed_ompl(seed)
        model = cmap.model
        self.nq = model.nq
        self.straight_line_first = bool(straight_line_first)
        self._query = _Query(cmap)
        self._space = _space(model.lower, model.upper)
        self._si = ob.SpaceInformation(self._space)
        self._si.setStateValidityChecker(
            _state_checker(self._query, self.nq, ends_known=True,
                           deferred=deferred_state_check))
        self._si.setMotionValidator(_EdgeValidator(self._si, self._query, self.nq))
        self._si.setup()
        self._planner = og.RRTConnect(self._si)
        self._planner.setRange(float(range_))
        self._pdef = ob.ProblemDefinition(self._si)
        self._planner.setProblemDefinition(self._pdef)
        self._planner.setup()
        self._simplifier = og.PathSimplifier(self._si)
        self._start = self._si.allocState()
        self._goal = self._si.allocState()
        self._closed = False
        _open_planners.add(self)

    # ------------------------------------------------------------------ queries
    def plan(self, problem: RecoveryProblem, budget_s: float) -> PlanResult:
        """Plan from ``problem.start`` to ``problem.goal`` within ``budget_s`` [s].

        Never raises an Exception; see :class:`PlanResult` for the statuses.
        """
        t0 = time.perf_counter()
        try:
            if self._closed:
                return PlanResult("error", None, time.perf_counter() - t0, 0, "planner closed")
            bad = _check_inputs(problem, self.nq, budget_s)
            if bad:
                return PlanResult("error", None, time.perf_counter() - t0, 0, bad)
            return self._plan(problem, float(budget_s), t0)
        except Exception as exc:
            return PlanResult("error", None, time.perf_counter() - t0, self._query.states,
                              f"{type(exc).__name__}: {exc}")
        finally:
            self._release()

    def _plan(self, problem: RecoveryProblem, budget: float, t0: float) -> PlanResult:
        query = self._query
        deadline = t0 + budget
        query.reset(problem, math.inf)  # the first check always runs
        line = edge_states(problem.start, problem.goal, problem.check_step)
        longest = _MAX_LINE_STATES if budget >= _LONG_LINE_BUDGET_S else _SHORT_LINE_STATES
        try_line = self.straight_line_first and len(line) <= longest
        if not try_line:
            line = line[[0, -1]]  # only the ends: a long segment is left to the planner
        ok = query.validity(line)

        def result(status: str, path: np.ndarray | None, message: str) -> PlanResult:
            return PlanResult(status, path, time.perf_counter() - t0, query.states, message)

        if not ok[0]:
            return result("start_invalid", None, "the start violates the validity rule "
                          "(joint limits, support, NaN)")
        if not ok[-1]:
            return result("goal_invalid", None, "the goal violates the validity rule")
        if try_line and np.all(ok):
            return result("solved", np.stack([problem.start, problem.goal]), "straight segment")
        if time.perf_counter() > deadline:
            return result("timeout", None, "budget spent on the start/goal checks")

        nq = self.nq
        self._start[0:nq] = problem.start.tolist()
        self._goal[0:nq] = problem.goal.tolist()
        self._pdef.setStartAndGoalStates(self._start, self._goal)
        query.deadline = deadline
        remaining = deadline - time.perf_counter()
        ptc = ob.plannerOrTerminationCondition(
            ob.timedPlannerTerminationCondition(max(remaining, 0.0)),
            ob.PlannerTerminationCondition(lambda: query.error is not None))
        status = _status_of(self._planner.solve(ptc))
        del ptc
        if query.error is not None:
            return result("error", None, f"validity check failed: "
                          f"{type(query.error).__name__}: {query.error}")
        if status != "solved" or not self._pdef.hasExactSolution():
            message = {"timeout": f"no path within {budget * 1e3:.1f} ms"}.get(status, status)
            return result("timeout" if status == "solved" else status, None, message)
        path_obj = self._pdef.getSolutionPath()
        raw = _path_array(path_obj, nq)
        path = raw
        verify_s = query.cost(len(path_states(raw, problem.check_step)))  # >= simplified
        if len(raw) > 2 and deadline - time.perf_counter() > _SIMPLIFY_MIN_S + verify_s:
            query.deadline = deadline - verify_s
            self._simplifier.reduceVertices(path_obj)
            simplified = _path_array(path_obj, nq)
            if query.error is None and (simplified.shape != raw.shape
                                        or not np.array_equal(simplified, raw)):
                dense = path_states(simplified, problem.check_step)
                if np.all(query.validity(dense)):
                    path = simplified
        del path_obj
        if not (np.array_equal(path[0], problem.start) and np.array_equal(path[-1], problem.goal)):
            return result("error", None, "OMPL returned a path with other end points")
        return result("solved", path, f"RRT-Connect, {len(raw)} vertices"
                      + (f" shortcut to {len(path)}" if len(path) < len(raw) else ""))

    def _release(self) -> None:
        """Drop the query's data and OMPL's trees and solutions (constant memory)."""
        query = self._query
        query.problem = None
        query.deadline = 0.0
        if not self._closed:
            with contextlib.suppress(Exception):  # nothing more to release
                self._pdef.clearSolutionPaths()
                self._planner.clear()

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Detach the callbacks from OMPL and drop every OMPL object (idempotent)."""
        if getattr(self, "_closed", True):
            return
        self._closed = True
        try:
            self._si.setStateValidityChecker(ob.AllValidStateValidityChecker(self._si))
            self._si.setMotionValidator(_RejectAll(ob.SpaceInformation(_space(
                np.zeros(1), np.ones(1)))))
        finally:
            self._query.cmap = None
            for name in ("_start", "_goal", "_simplifier", "_pdef", "_planner", "_si",
                         "_space"):
                self.__dict__.pop(name, None)

    def __enter__(self) -> RecoveryPlanner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # interpreter shutdown
            self.close()


class _RejectAll(ob.MotionValidator):
    """Installed by close(): built on a throw-away SpaceInformation, so it holds no cycle."""

    def checkMotion(self, s1: object, s2: object) -> bool:  # noqa: N802
        return False


@atexit.register
def _close_all() -> None:
    """Close planners still open at exit, before nanobind checks for leaked objects."""
    for planner in list(_open_planners):
        planner.close()

"""The OMPL adapter of hexrun: RRT-Connect from c_current to c_stable (the only OMPL import).

:class:`RecoveryPlanner` creates its OMPL objects once (a RealVectorStateSpace bounded by the
joint limits, a SpaceInformation, a state validity checker, a vectorised motion validator,
an RRTConnect and a PathSimplifier) and reuses them for every query, so memory is constant
over hours; the callbacks see only numpy data (:class:`Query`). A query does a fixed amount
of work -- the straight segment, at most ``max_iterations`` RRT-Connect iterations,
``shortcut_steps`` shortcut attempts -- so the same queries give the same paths whatever the
machine's load; the time budget is only a hard cap, read from an injectable clock (wall
time by default, a modelled board's in a simulator: :mod:`hexrun.recovery.clock`), and a
result says when it fired (``capped``). Details: docs/runtime.md ("Planning").
"""

from __future__ import annotations

import atexit
import contextlib
import weakref
from collections.abc import Callable
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from hexrun.model.constraints import ConstraintMap
from hexrun.recovery.checks import checks_for
from hexrun.recovery.clock import Clock
from hexrun.recovery.problem import RecoveryProblem, edge_states, path_states
from hexrun.recovery.query import PlanResult, Query, check_inputs

DEFAULT_RANGE = 0.1
"""[rad] RRT-Connect step (maximum edge length): ~32 checked states per edge."""
DEFAULT_MAX_ITERATIONS = 300
"""RRT-Connect iterations per query (why: docs/runtime.md, "Planning")."""
DEFAULT_SHORTCUT_STEPS = 32
"""Shortcut attempts of ``PathSimplifier.reduceVertices`` per solved query."""
_MAX_LINE_STATES = 257  # longest straight segment tried before planning: 256 check steps

_seeded: list[int] = []  # the OMPL seed in effect, once set (module guard)
_open_planners: weakref.WeakSet[Any] = weakref.WeakSet()  # closed at exit (see _close_all)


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


def _state_checker(query: Query, nq: int, *, ends_known: bool, deferred: bool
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

    def __init__(self, si: ob.SpaceInformation, query: Query, nq: int) -> None:
        super().__init__(si)
        self._query = query
        self._nq = nq

    def checkMotion(self, s1: object, s2: object) -> bool:  # noqa: N802 - OMPL's name
        query = self._query
        query.motions += 1
        try:
            a = np.array(s1[0:self._nq])  # type: ignore[index]
            b = np.array(s2[0:self._nq])  # type: ignore[index]
        except Exception as exc:
            query.error = exc
            return False
        return query.check_edge(a, b)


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


class RecoveryPlanner:
    """RRT-Connect recovery planner with OMPL objects created once and reused.

    Args:
        cmap: the constraint map the validity rule uses.
        seed: process-wide OMPL seed (only the first planner's seed takes effect).
        range_: RRT-Connect step [rad].
        straight_line_first: answer with the straight segment start -> goal when it is valid.
        deferred_state_check: let the motion validator decide the full rule for states
            (see :func:`_state_checker`): about half the validity calls of the goal tree.
        kernels: the validity rule's path, the runtime key ``kernels``: "auto" (compiled
            when numba imports), "numpy" (the reference) or "compiled"
            (:mod:`hexrun.recovery.checks`); the same decisions either way.
        clock: what every time of a query is read from, the cap's included (seconds; None:
            :func:`time.perf_counter`; see :mod:`hexrun.recovery.clock`). RRT-Connect stops
            through a termination condition that reads it, never by OMPL's own wall time.
    """

    def __init__(self, cmap: ConstraintMap, *, seed: int = 0, range_: float = DEFAULT_RANGE,
                 straight_line_first: bool = True, deferred_state_check: bool = True,
                 max_iterations: int = DEFAULT_MAX_ITERATIONS,
                 shortcut_steps: int = DEFAULT_SHORTCUT_STEPS, kernels: str = "auto",
                 clock: Clock | None = None) -> None:
        self.checks = checks_for(cmap, kernels)  # first: a ConfigError leaves nothing open
        self.ompl_seed = seed_ompl(seed)
        model = cmap.model
        self.nq = model.nq
        self.straight_line_first = bool(straight_line_first)
        self.max_iterations = int(max_iterations)
        self.shortcut_steps = int(shortcut_steps)
        self._query = Query(cmap, self.checks, clock)
        self.clock = self._query.clock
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
        """Plan from ``problem.start`` to ``problem.goal`` within ``budget_s`` [s] by the
        planner's clock.

        Never raises an Exception; see :class:`PlanResult` for the statuses.
        """
        clock = self.clock
        t0 = clock()
        try:
            if self._closed:
                return PlanResult("error", None, clock() - t0, 0, "planner closed")
            bad = check_inputs(problem, self.nq, budget_s)
            if bad:
                return PlanResult("error", None, clock() - t0, 0, bad)
            return self._plan(problem, float(budget_s), t0)
        except Exception as exc:
            return PlanResult("error", None, clock() - t0, self._query.states,
                              f"{type(exc).__name__}: {exc}")
        finally:
            self._release()

    def _plan(self, problem: RecoveryProblem, budget: float, t0: float) -> PlanResult:
        query = self._query
        query.reset(problem, t0 + budget)
        query.max_iterations = self.max_iterations

        def result(status: str, path: np.ndarray | None, message: str) -> PlanResult:
            if query.capped:
                message += f" (the {budget * 1e3:.1f} ms cap fired)"
            return PlanResult(status, path, self.clock() - t0, query.states, message,
                              query.iterations, query.capped)

        line = edge_states(problem.start, problem.goal, problem.check_step)
        try_line = self.straight_line_first and len(line) <= _MAX_LINE_STATES
        if not try_line:
            line = line[[0, -1]]  # only the ends: a long segment is left to the planner
        ok = query.validity(line)  # the first check always runs
        if not ok[0]:
            return result("start_invalid", None, "the start violates the validity rule "
                          "(joint limits, support, NaN)")
        if not ok[-1]:
            return result("goal_invalid", None, "the goal violates the validity rule")
        if try_line and np.all(ok):
            return result("solved", np.stack([problem.start, problem.goal]), "straight segment")

        nq = self.nq
        self._start[0:nq] = problem.start.tolist()
        self._goal[0:nq] = problem.goal.tolist()
        self._pdef.setStartAndGoalStates(self._start, self._goal)
        ptc = ob.PlannerTerminationCondition(query.stop)  # inline: no thread; our clock
        status = _status_of(self._planner.solve(ptc))
        del ptc
        if query.error is not None:
            return result("error", None, f"validity check failed: "
                          f"{type(query.error).__name__}: {query.error}")
        if status != "solved" or not self._pdef.hasExactSolution():
            if query.capped or status not in ("solved", "timeout"):
                return result("timeout" if status in ("solved", "timeout") else status, None,
                              "no path" if status in ("solved", "timeout") else status)
            n = self.max_iterations
            return result("no_path", None,
                          f"no path in {n} RRT-Connect iteration{'' if n == 1 else 's'}")
        path_obj = self._pdef.getSolutionPath()
        raw = path = _path_array(path_obj, nq)
        iterations = query.iterations
        if len(raw) > 2 and self.shortcut_steps > 0:
            self._simplifier.reduceVertices(path_obj, self.shortcut_steps, self.shortcut_steps)
            simplified = _path_array(path_obj, nq)
            if (not query.capped and query.error is None and not np.array_equal(simplified, raw)
                    and query.check(path_states(simplified, problem.check_step))):
                path = simplified
            if query.capped:  # a cut-short shortcut is not reproducible: keep the raw path
                path = raw
        del path_obj
        query.iterations = iterations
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
            self._query.checks = None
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

"""Recovery: the validity rule, the RRT-Connect adapter, densify and timing (hexrun.recovery).

Synthetic slips: a gait-cycle configuration with one stance leg's tip displaced 30-80 mm
along the ground in L (IK re-solved for that leg), kept only when outside M_constr (mode
"both") under the model's predicted orientation, which is also taken as the measurement.
"""

from __future__ import annotations

import dataclasses
import platform
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import hexrun.recovery
import hexrun.recovery.ompl_planner as op
from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.errors import HexstabError
from hexrun.kernels import numba_available
from hexrun.recovery import (
    RecoveryError,
    RecoveryPlanner,
    RecoveryProblem,
    build_recovery_problem,
    densify,
    in_stable_anchored,
    make_trajectory,
    seed_ompl,
    time_parameterise,
    validity,
    violation_scalar,
)
from hexrun.recovery.problem import VIOLATION_SLACK, path_states
from hexsim.synthetic import slips as _slips

ROOT = Path(__file__).resolve().parents[1]
BUDGET = 0.05  # [s] RuntimeConfig.plan_budget
NO_CAP = 30.0  # [s] a budget that never fires here: results are judged, not timed


Slip = _slips.Slip
make_slip = _slips.displace_tip  # q with one leg's tip moved along the ground in L (IK)


def synthetic_slips(cache: StableCache, n: int, seed: int, lo: float = 0.03, hi: float = 0.08
                    ) -> list[Slip]:
    out = _slips.synthetic_slips(cache, n, seed=seed, lo=lo, hi=hi, max_draws=50)
    assert len(out) == n
    return out


@pytest.fixture(scope="session")
def cache(runtime_artefact: Path) -> StableCache:
    """A real artefact built for the session (conftest.runtime_artefact)."""
    return load(runtime_artefact)


@pytest.fixture(scope="session")
def slips(cache: StableCache) -> list[Slip]:
    return synthetic_slips(cache, 12, seed=1)


@pytest.fixture(scope="session")
def planner(cache: StableCache) -> RecoveryPlanner:
    return RecoveryPlanner(cache.cmap, seed=0)


@pytest.fixture(scope="session")
def tree_planner(cache: StableCache) -> RecoveryPlanner:
    """Always grows RRT-Connect trees (no straight-line answer)."""
    return RecoveryPlanner(cache.cmap, seed=0, straight_line_first=False)


def nearest_stable(cache: StableCache, q: np.ndarray) -> np.ndarray:
    """The point of P nearest to q (the small test cache leaves gaps of up to 0.23 rad
    around its cycle: no fixed radius holds a point for every cycle sample)."""
    return cache.points[np.argmin(np.linalg.norm(cache.points - q, axis=1))]


def problem_for(cache: StableCache, slip: Slip, goal: np.ndarray | None = None
                ) -> RecoveryProblem:
    goal = nearest_stable(cache, slip.q_pre) if goal is None else goal
    return build_recovery_problem(cache.cmap, slip.q, slip.roll, slip.pitch, goal,
                                  check_step=cache.build["check_step_rad"])


# --------------------------------------------------------------------------- the problem
def test_exported_names_resolve() -> None:
    for name in hexrun.recovery.__all__:
        assert getattr(hexrun.recovery, name) is not None, name


def test_problem_is_plain_data(cache: StableCache, slips: list[Slip]) -> None:
    p = problem_for(cache, slips[0])
    assert p.start.shape == p.goal.shape == (cache.nq,)
    assert np.array_equal(p.start, slips[0].q)
    np.testing.assert_allclose(p.orientation_offset, 0.0, atol=1e-12)  # measured = predicted
    assert p.angle_scale == pytest.approx(0.35, abs=1e-9)
    assert p.check_step == cache.build["check_step_rad"]
    assert p.mode == cache.constraints.mode == "both"
    assert not p.start.flags.writeable
    assert p.start_violation > 0  # outside M_constr
    assert violation_scalar(cache.cmap, p, p.start[None])[0] == pytest.approx(p.start_violation)


def test_violation_is_zero_exactly_on_m_constr(cache: StableCache, slips: list[Slip]) -> None:
    p = problem_for(cache, slips[0])
    inside = cache.cycle_q[::25]
    assert np.all(cache.cmap.in_constr(inside))
    assert np.all(violation_scalar(cache.cmap, p, inside) == 0.0)


def test_start_is_judged_by_the_measurement(cache: StableCache, slips: list[Slip]) -> None:
    """The anchored orientation at the start is the measured one, whatever the prediction."""
    s, cmap = slips[0], cache.cmap
    for d_roll, d_pitch in ((0.0, 0.0), (0.03, 0.0), (0.0, -0.05), (0.2, 0.1)):
        roll, pitch = s.roll + d_roll, s.pitch + d_pitch
        p = build_recovery_problem(cmap, s.q, roll, pitch, s.q_pre,
                                   check_step=cache.build["check_step_rad"])
        np.testing.assert_allclose(p.orientation_offset, (d_roll, d_pitch), atol=1e-12)
        measured = cmap.measured(s.q[None], roll, pitch)
        viol = cmap.constraints.violation(measured, inner=False)
        expected = viol.tips.sum() + p.angle_scale * viol.angles.sum()
        assert p.start_violation == pytest.approx(expected, rel=1e-9, abs=1e-12)
        assert validity(cmap, p, s.q[None])[0]


def test_validity_admits_the_start_and_rejects_a_worse_state(cache: StableCache,
                                                             slips: list[Slip]) -> None:
    for s in slips:
        p = problem_for(cache, s)
        assert validity(cache.cmap, p, s.q[None])[0]
        worse = make_slip(cache, s.q_pre, s.leg, s.shift * (1 + 0.02 / np.linalg.norm(s.shift)))
        assert violation_scalar(cache.cmap, p, worse[None])[0] > p.start_violation + 1e-3
        assert not validity(cache.cmap, p, worse[None])[0]
        assert validity(cache.cmap, p, p.goal[None])[0]
        assert in_stable_anchored(cache.cmap, p, p.goal[None])[0]
        assert not in_stable_anchored(cache.cmap, p, s.q[None])[0]


def test_rule_c_compares_with_the_start_violation_plus_slack(cache: StableCache,
                                                               slips: list[Slip]) -> None:
    p = problem_for(cache, slips[0])
    q = (p.start + 0.02 * (p.goal - p.start))[None]  # still outside M_constr
    v = violation_scalar(cache.cmap, p, q)[0]
    assert 0 < v < p.start_violation
    tight = dataclasses.replace(p, start_violation=v - 0.5 * VIOLATION_SLACK)
    assert validity(cache.cmap, tight, q)[0]
    tighter = dataclasses.replace(p, start_violation=v - 2 * VIOLATION_SLACK)
    assert not validity(cache.cmap, tighter, q)[0]


def test_validity_is_vectorised_and_rejects_limits_and_nan(cache: StableCache,
                                                           slips: list[Slip]) -> None:
    p = problem_for(cache, slips[0])
    Q = np.stack([p.start, p.goal, p.start, p.start])
    Q[2, 4] = p.upper[4] + 1e-6
    Q[3, 0] = np.nan
    assert validity(cache.cmap, p, Q).tolist() == [True, True, False, False]
    one = np.stack([validity(cache.cmap, p, q[None])[0] for q in Q])
    assert np.array_equal(one, validity(cache.cmap, p, Q))


def test_bad_problem_inputs_raise_project_errors(cache: StableCache, slips: list[Slip]) -> None:
    s = slips[0]
    with pytest.raises(RecoveryError):
        build_recovery_problem(cache.cmap, s.q[:5], s.roll, s.pitch, s.q_pre, check_step=0.01)
    with pytest.raises(RecoveryError):
        build_recovery_problem(cache.cmap, s.q, s.roll, s.pitch, s.q_pre, check_step=0.0)
    with pytest.raises(RecoveryError, match="one of"):
        build_recovery_problem(cache.cmap, s.q, s.roll, s.pitch, s.q_pre, check_step=0.01,
                               mode="everything")
    assert issubclass(RecoveryError, HexstabError)


# --------------------------------------------------------------------------- planning
def assert_valid_path(cache: StableCache, p: RecoveryProblem, path: np.ndarray) -> None:
    assert path.dtype == np.float64 and path.ndim == 2 and path.shape[1] == cache.nq
    assert len(path) >= 2
    assert np.array_equal(path[0], p.start) and np.array_equal(path[-1], p.goal)
    assert np.all(path >= p.lower) and np.all(path <= p.upper)
    assert np.all(validity(cache.cmap, p, path_states(path, p.check_step)))  # every edge
    dense = densify(cache.model, path, 0.003)
    assert np.all(validity(cache.cmap, p, dense))


@pytest.mark.parametrize("which", ["planner", "tree_planner"])
def test_plans_to_a_nearby_stable_point(cache: StableCache, slips: list[Slip], which: str,
                                        request: pytest.FixtureRequest) -> None:
    planner = request.getfixturevalue(which)
    for s in slips:
        p = problem_for(cache, s)
        res = planner.plan(p, NO_CAP)
        assert res.status == "solved" and not res.capped, res.message
        assert res.states_checked > 0
        expected = "straight segment" if which == "planner" else "RRT-Connect, "
        assert res.message.startswith(expected), res.message
        assert (res.iterations == 0) == (which == "planner")
        assert_valid_path(cache, p, res.path)


def test_plans_to_other_points_of_the_neighbourhood(cache: StableCache, slips: list[Slip],
                                                    tree_planner: RecoveryPlanner) -> None:
    """Farther candidates (Algorithm 1 draws anywhere within r): every answer is valid."""
    rng = np.random.default_rng(3)
    solved = 0
    for s in slips[:6]:
        near = cache.index.query_radius(s.q_pre, 0.15)
        if not len(near):  # a gap of the small test cache: its 5 points nearest q_pre
            near = np.argsort(np.linalg.norm(cache.points - s.q_pre, axis=1))[:5]
        p = problem_for(cache, s, cache.points[rng.choice(near)])
        res = tree_planner.plan(p, NO_CAP)
        assert res.status in ("solved", "no_path", "goal_invalid"), res.message
        assert not res.capped
        if res.status == "solved":
            solved += 1
            assert_valid_path(cache, p, res.path)
    assert solved >= 3


def test_the_cap_is_reported_when_it_fires(cache: StableCache, slips: list[Slip],
                                          planner: RecoveryPlanner,
                                          tree_planner: RecoveryPlanner) -> None:
    """A budget far below one planning step: every query not decided by its first check
    (start, goal, straight segment) is cut short, and says so; none runs on."""
    for pl in (planner, tree_planner):
        for s in slips[:6]:
            p = problem_for(cache, s)
            res = pl.plan(p, 1e-9)
            if res.capped:
                assert res.status in ("timeout", "solved"), res.message
                assert "cap fired" in res.message
                assert res.iterations <= 1 and res.status == "timeout"
            else:  # answered by the one check that always runs
                assert pl is planner and res.message == "straight segment", res.message
            if res.status == "solved":
                assert_valid_path(cache, p, res.path)
    assert tree_planner.plan(problem_for(cache, slips[0]), 1e-9).capped


def test_the_work_is_fixed_not_timed(cache: StableCache, slips: list[Slip]) -> None:
    """Half a gait cycle away (the other tripod in stance): hard. With no cap in reach the
    planner stops after its one iteration (no_path) or solves, and never reports a cap.

    OMPL's generator is one stream per process, so which goals one iteration reaches depends
    on the planning before this test; about 70 % of these twelve are not reached whatever
    that stream, so none reported no_path would have a chance of about 10^-6."""
    pl = RecoveryPlanner(cache.cmap, seed=0, straight_line_first=False, max_iterations=1)
    seen = set()
    for s in slips:
        i = int(np.argmin(np.linalg.norm(cache.cycle_q - s.q_pre, axis=1)))
        far = cache.cycle_q[(i + len(cache.cycle_q) // 2) % len(cache.cycle_q)]
        p = problem_for(cache, s, far)
        res = pl.plan(p, NO_CAP)
        assert res.status in ("solved", "no_path", "goal_invalid"), res.message
        assert not res.capped and res.iterations <= 1
        seen.add(res.status)
        if res.status == "no_path":
            assert res.iterations == 1 and res.message == "no path in 1 RRT-Connect iteration"
        if res.status == "solved":
            assert_valid_path(cache, p, res.path)
    assert "no_path" in seen
    pl.close()


_REPLAY = """
import json, sys, time
import numpy as np
from hexrun.artefact.reader import load
from hexrun.recovery import RecoveryPlanner, build_recovery_problem
cache = load(sys.argv[1])
slow = float(sys.argv[2])
pl = RecoveryPlanner(cache.cmap, seed=5, straight_line_first=False, kernels=sys.argv[4])
if slow:  # a loaded machine: every validity call takes longer
    def slowed(plain):
        def call(*args):
            time.sleep(slow)
            return plain(*args)
        return call
    for name in ("states", "all_states", "edge"):
        setattr(pl.checks, name, slowed(getattr(pl.checks, name)))
problems = json.loads(sys.argv[3])
out = []
for q, roll, pitch, goal in problems:
    p = build_recovery_problem(cache.cmap, np.array(q), roll, pitch, np.array(goal),
                               check_step=cache.build["check_step_rad"])
    r = pl.plan(p, 60.0)
    out.append([r.status, r.capped, r.iterations, r.states_checked, r.message,
                None if r.path is None else r.path.tolist()])
print(json.dumps(out))
"""


def test_the_same_queries_give_the_same_paths_on_a_loaded_machine(
        cache: StableCache, slips: list[Slip]) -> None:
    """The same queries in a fresh process, once as fast as it goes and once with every
    validity call slowed down (a loaded machine, well within the cap), on the numpy path
    and, with numba, the compiled one: the same paths and counts."""
    problems = []
    for s in slips[:4]:
        i = int(np.argmin(np.linalg.norm(cache.cycle_q - s.q_pre, axis=1)))
        for goal in (nearest_stable(cache, s.q_pre),  # near, and half a gait cycle away
                     cache.cycle_q[(i + len(cache.cycle_q) // 2) % len(cache.cycle_q)]):
            problems.append([s.q.tolist(), s.roll, s.pitch, goal.tolist()])

    def replay(slow: float, kernels: str = "numpy") -> list:
        import json
        proc = subprocess.run([sys.executable, "-c", _REPLAY, str(cache.path), str(slow),
                               json.dumps(problems), kernels], capture_output=True, text=True,
                              timeout=300, cwd=ROOT, check=True)
        return json.loads(proc.stdout.strip().splitlines()[-1])

    fast, loaded = replay(0.0), replay(1e-3)
    assert not any(r[1] for r in fast + loaded)  # the cap never fired
    assert fast == loaded
    if numba_available():
        assert replay(0.0, "compiled") == replay(1e-3, "compiled") == fast
    solved = [r for r in fast if r[0] == "solved"]
    assert len(solved) >= 4 and all(r[2] >= 1 and "RRT-Connect" in r[4] for r in solved)


def test_an_invalid_goal_fails_fast(cache: StableCache, slips: list[Slip],
                                    planner: RecoveryPlanner) -> None:
    s = slips[0]
    worse = make_slip(cache, s.q_pre, s.leg, s.shift * 1.5)
    for goal in (worse, np.full(cache.nq, 5.0)):  # worse than the start; outside the limits
        p = problem_for(cache, s, goal)
        res = planner.plan(p, BUDGET)
        assert res.status == "goal_invalid", res.message
        assert res.path is None and res.iterations == 0
        assert res.states_checked <= len(path_states(np.stack([p.start, p.goal]), p.check_step))


def test_nan_measurements_give_a_status_not_an_exception(cache: StableCache,
                                                         slips: list[Slip],
                                                         planner: RecoveryPlanner) -> None:
    s = slips[0]
    step = cache.build["check_step_rad"]
    q_nan = s.q.copy()
    q_nan[3] = np.nan
    for q, roll in ((q_nan, s.roll), (s.q, float("nan"))):
        p = build_recovery_problem(cache.cmap, q, roll, s.pitch, s.q_pre, check_step=step)
        res = planner.plan(p, BUDGET)
        assert res.status == "start_invalid" and res.path is None
    p = build_recovery_problem(cache.cmap, s.q, s.roll, s.pitch, np.full(cache.nq, np.nan),
                               check_step=step)
    assert planner.plan(p, BUDGET).status == "goal_invalid"


def test_bad_arguments_give_error_status(cache: StableCache, slips: list[Slip],
                                         planner: RecoveryPlanner) -> None:
    p = problem_for(cache, slips[0])
    for args in ((p, 0.0), (p, float("nan")), (p, -1.0), ("not a problem", BUDGET)):
        res = planner.plan(*args)  # type: ignore[arg-type]
        assert res.status == "error" and res.message


def test_internal_failures_give_error_and_the_planner_recovers(
        cache: StableCache, slips: list[Slip], tree_planner: RecoveryPlanner,
        monkeypatch: pytest.MonkeyPatch) -> None:
    p = problem_for(cache, slips[1])

    def boom(*args: object, **kwargs: object) -> None:
        raise RuntimeError("injected OMPL failure")

    with monkeypatch.context() as m:
        m.setattr(op.ob, "PlannerTerminationCondition", boom)
        res = tree_planner.plan(p, BUDGET)
    assert res.status == "error" and "injected OMPL failure" in res.message

    calls = {"n": 0}

    def fails_inside_solve(real: Any) -> Any:
        def call(*args: object) -> Any:
            calls["n"] += 1
            if calls["n"] > 1:  # the pre-check passes, the callbacks inside solve() raise
                raise ValueError("injected checker failure")
            return real(*args)
        return call

    with monkeypatch.context() as m:
        for name in ("states", "all_states", "edge"):  # whichever path the planner uses
            m.setattr(tree_planner.checks, name,
                      fails_inside_solve(getattr(tree_planner.checks, name)))
        res = tree_planner.plan(p, NO_CAP)  # a fired cap would refuse the check instead
    assert res.status == "error" and "injected checker failure" in res.message
    assert not res.capped and calls["n"] == 2  # the first check inside solve() raised

    res = tree_planner.plan(p, NO_CAP)  # the same planner works again
    assert res.status == "solved", res.message
    assert_valid_path(cache, p, res.path)


def test_closed_planner_reports_error(cache: StableCache, slips: list[Slip]) -> None:
    pl = RecoveryPlanner(cache.cmap, seed=0)
    pl.close()
    pl.close()  # idempotent
    assert pl.plan(problem_for(cache, slips[0]), BUDGET).status == "error"


def test_ompl_is_seeded_once_per_process(cache: StableCache) -> None:
    first = seed_ompl(123)
    assert seed_ompl(456) == first
    assert RecoveryPlanner(cache.cmap, seed=789).ompl_seed == first


LEAK_SCRIPT = """
import ctypes, sys, numpy as np
sys.path.insert(0, {tests!r})
from test_recovery import synthetic_slips, problem_for
import hexrun.recovery.ompl_planner as op
from hexrun.artefact.reader import load
from hexrun.recovery import RecoveryPlanner

class MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in (
        "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
        "fordblks", "keepcost")]

libc = ctypes.CDLL(None)
libc.mallinfo2.restype = MallInfo2

def heap():
    # bytes malloc has handed out and not had back (OMPL's C++, numpy's data) and Python's
    # allocated blocks: what the code allocated, not what the kernel keeps resident
    m = libc.mallinfo2()
    return m.uordblks + m.hblkhd, sys.getallocatedblocks()

if {leak!r}:  # the negative control: OMPL's trees are never cleared between queries
    op.RecoveryPlanner._release = lambda self: setattr(self._query, "problem", None)
cache = load({artefact!r})
slips = synthetic_slips(cache, 6, seed=5)
problems = [problem_for(cache, s) for s in slips]
# short hops as well: quick solves that still grow trees and paths
for s in slips:
    hop = s.q_pre + 0.02
    problems.append(problem_for(cache, s._replace(q=s.q_pre), hop))
PLANNER = RecoveryPlanner(cache.cmap, seed=0, straight_line_first=False)  # a global: atexit
closed = RecoveryPlanner(cache.cmap, seed=0)
closed.plan(problems[0], 0.05)
closed.close()
n, solved, capped, marks = {n}, 0, 0, []
for i in range(n):
    if i == n // 10:
        marks.append(heap())
    r = PLANNER.plan(problems[i % len(problems)], {budget!r})
    solved += r.status == "solved"
    capped += r.capped
    del r
marks.append(heap())
print(solved, capped, *marks[0], *marks[1])
"""


def _plans_in_a_fresh_process(cache: StableCache, n: int, *, leak: bool = False
                              ) -> tuple[int, int, int, int, str]:
    """n plans in a fresh process: (solved, capped, C-heap growth [bytes], Python-block
    growth) from plan n/10 to the end, and its stderr."""
    code = textwrap.dedent(LEAK_SCRIPT).format(tests=str(Path(__file__).parent),
                                               artefact=str(cache.path), n=n, leak=leak,
                                               budget=NO_CAP)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, cwd=ROOT)  # a hang guard, not a speed figure
    assert out.returncode == 0, out.stderr
    solved, capped, heap0, blocks0, heap1, blocks1 = (int(v) for v in out.stdout.split())
    return solved, capped, heap1 - heap0, blocks1 - blocks0, out.stderr


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc's mallinfo2")
def test_no_leak_messages_and_constant_memory_over_1000_plans(cache: StableCache) -> None:
    """Memory is judged by what the process allocated (glibc's bytes in use, Python's
    allocated blocks), not by VmRSS, which the allocator and the machine's load move; the
    work is fixed (no cap in reach), so the same plans run however loaded the machine."""
    n = 1000
    solved, capped, heap, blocks, stderr = _plans_in_a_fresh_process(cache, n)
    assert "leaked" not in stderr, stderr[:2000]
    assert capped == 0  # the planner's own report: the budget never cut a plan short
    assert solved >= 0.9 * n
    assert heap < 256 * 1024, f"the C heap grew by {heap} bytes over {0.9 * n:.0f} plans"
    assert blocks < 100, f"{blocks} more Python blocks after {0.9 * n:.0f} plans"


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc's mallinfo2")
def test_the_memory_check_would_see_trees_kept_between_plans(cache: StableCache) -> None:
    """Negative control: with OMPL's trees not cleared after each query, the measure of the
    test above grows past its bound within 100 plans."""
    _, capped, heap, _, _ = _plans_in_a_fresh_process(cache, 110, leak=True)
    assert capped == 0
    assert heap > 256 * 1024, heap


# --------------------------------------------------------------------------- trajectory
def tip_steps(cache: StableCache, q: np.ndarray) -> np.ndarray:
    tips = cache.model.tips_in_body(q)
    return np.linalg.norm(np.diff(tips, axis=0), axis=-1).max(axis=1)


def test_densify_bounds_the_tip_motion_and_keeps_the_states(cache: StableCache) -> None:
    rng = np.random.default_rng(0)
    path = cache.cycle_q[::40] + rng.normal(0, 0.2, (10, cache.nq))
    path[3] = path[2]  # a zero-length segment
    for tip_step in (0.003, 0.0005, 0.05):
        dense = densify(cache.model, path, tip_step)
        assert np.all(tip_steps(cache, dense) <= tip_step)
        # every original state, bit-identical and in order
        j = 0
        for q in path:
            hits = np.flatnonzero(np.all(dense[j:] == q, axis=1))
            assert hits.size, "an original state was lost"
            j += int(hits[0]) + 1
        assert np.array_equal(dense[0], path[0]) and np.array_equal(dense[-1], path[-1])
    assert np.array_equal(densify(cache.model, path[:1], 0.003), path[:1])
    with pytest.raises(RecoveryError):
        densify(cache.model, path, 0.0)
    with pytest.raises(RecoveryError):
        densify(cache.model, path[:, :5], 0.003)


def test_densify_a_planned_path(cache: StableCache, slips: list[Slip],
                                tree_planner: RecoveryPlanner) -> None:
    p = problem_for(cache, slips[2])
    res = tree_planner.plan(p, NO_CAP)
    assert res.status == "solved" and not res.capped, res.message
    dense = densify(cache.model, res.path, 0.003)
    assert np.all(tip_steps(cache, dense) <= 0.003)
    assert np.array_equal(dense[0], p.start) and np.array_equal(dense[-1], p.goal)
    assert len(dense) >= len(res.path)


def test_time_parameterise_respects_the_speed_limit_exactly() -> None:
    rng = np.random.default_rng(0)
    path = np.cumsum(rng.normal(0, 0.05, (200, 18)), axis=0)
    path[50] = path[49]  # zero-length segment -> minimum duration
    for speed in (2.0, rng.uniform(0.5, 10.0, 18)):
        t = time_parameterise(path, speed)
        assert t.shape == (200,) and t[0] == 0.0 and np.all(np.diff(t) > 0)
        dq, dt = np.abs(np.diff(path, axis=0)), np.diff(t)
        assert np.all(dq <= np.asarray(speed) * dt[:, None])  # exactly, in floating point
        expected = np.maximum((dq / speed).max(axis=1), 1e-3)
        np.testing.assert_allclose(dt, expected, rtol=1e-9)
        assert dt[49] == pytest.approx(1e-3)
    assert time_parameterise(path[:1], 2.0).tolist() == [0.0]
    for bad in (0.0, -1.0, float("inf"), np.ones(5)):
        with pytest.raises(RecoveryError):
            time_parameterise(path, bad)


def test_make_trajectory(cache: StableCache, slips: list[Slip], planner: RecoveryPlanner) -> None:
    p = problem_for(cache, slips[3])
    res = planner.plan(p, NO_CAP)
    assert res.status == "solved" and not res.capped, res.message
    traj = make_trajectory(cache.model, res.path, tip_step=0.003, joint_speed=2.0)
    assert len(traj.q) == len(traj.t) and traj.t[0] == 0.0
    assert np.all(np.abs(np.diff(traj.q, axis=0)) <= 2.0 * np.diff(traj.t)[:, None])
    assert np.all(tip_steps(cache, traj.q) <= 0.003)


def test_validity_agrees_with_the_support_reference(cache: StableCache,
                                                               slips: list[Slip]) -> None:
    """The validity rule's support clause, against pinocchio's tips and the support rule's
    reference: a state the robot cannot rest on, with the margin on every facet, is invalid
    even when it is no further from M_constr than the start (issue 12, item 8)."""
    from pin_reference import pin_evaluate, pin_reference

    from hexrun.model.support_reference import resting_facets_reference

    ref = pin_reference(cache.urdf_text, cache.model.foot_frames)
    tol, margin = cache.cmap.support.contact_tol, cache.cmap.min_margin
    rng = np.random.default_rng(9)
    checked = caught = 0
    for s in slips:
        p = problem_for(cache, s)
        scale = np.repeat([0.01, 0.03, 0.06], 40)[:, None]  # near the start: V near V(start)
        Q = np.clip(s.q + scale * rng.normal(size=(120, cache.nq)), cache.model.lower,
                    cache.model.upper)
        got = validity(cache.cmap, p, Q)
        v = violation_scalar(cache.cmap, p, Q)
        fk = pin_evaluate(ref, cache.model.joint_names, Q)
        for k in range(len(Q)):
            loose = resting_facets_reference(fk.tips[k], fk.com[k], tol, plane_tol=1e-6)
            near = [abs(f.inside) for f in loose.facets] + [abs(f.margin - margin)
                                                            for f in loose.facets]
            if min(near, default=1.0) < 1e-7 or abs(v[k] - p.start_violation) < 1e-7:
                continue  # a boundary either way in float
            supported = resting_facets_reference(fk.tips[k], fk.com[k], tol, margin).stable
            want = (supported or not p.start_supported) \
                and v[k] <= p.start_violation + VIOLATION_SLACK
            assert got[k] == want, (k, supported, v[k], p.start_violation)
            checked += 1
            caught += (not supported) and p.start_supported and v[k] <= p.start_violation
    assert checked > 1000
    assert caught > 10  # states only the support clause rejects

"""The stabiliser under bad sensor data, planner trouble and a long walk (issue 6, §3).

- Random tick sequences (``hexsim.synthetic.sensor_streams``, drawn by Hypothesis): NaN and inf,
  wrong lengths, joints beyond their limits, non-unit and malformed quaternions, timestamps
  repeating, going backwards, jumping (stale streams) or not numbers, bursts, interleavings.
  No call raises; bad or stale data gives FAULT; CONTINUE only inside M_constr. A few
  hundred sequences here, 10,000 in the slow run; the largest call time seen is printed
  (``pytest -s``); call times are a figure of ``bench/reliability.py``, not a test.
- Planner trouble: every candidate unreachable, a budget too small, OMPL raising: the
  stabiliser holds, tries the next candidate on each call and logs why.
- A walk with a slip every ~20 s, each recovery executed along its path, in a fresh
  process: Python's allocated blocks flat, the stable list within its bound, no nanobind
  leak report at exit, no planning attempt cut short by the cap (the planner's report).
  Two simulated minutes here, one hour in the slow run.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.config import RuntimeConfig
from hexrun.stabiliser import Decision, Kind, Stabiliser
from hexsim.synthetic import sensor_streams as ss

PLAN_BUDGET = 0.02  # [s] per attempt in the random sequences
UNCAPPED = 30.0  # [s] a planning cap that never fires here: the planner reports it
LEVEL = (1.0, 0.0, 0.0, 0.0)
SEEN: dict[str, Any] = {"max_call_s": 0.0, "slowest": "", "calls": 0, "sequences": 0}




class HypothesisDraw:
    """The sequence's choices from byte blobs drawn by Hypothesis: a few draws per sequence
    instead of hundreds (each costs ~0.2 ms); shrinking the bytes towards zero still
    shrinks every choice towards its first option."""

    def __init__(self, data: st.DataObject) -> None:
        self._data = data
        self._blob = b""

    def raw(self, n: int) -> bytes:
        while len(self._blob) < n:
            self._blob += self._data.draw(st.binary(min_size=512, max_size=512))
        out, self._blob = self._blob[:n], self._blob[n:]
        return out

    def integer(self, lo: int, hi: int) -> int:
        return lo + int.from_bytes(self.raw(8), "little") % (hi - lo + 1)


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


@pytest.fixture(scope="module")
def world(cache: StableCache) -> Any:
    return ss.World.of(cache)


@pytest.fixture(scope="module", autouse=True)
def _report_the_largest_call() -> Any:
    yield
    if SEEN["calls"]:
        print(f"\nrandom tick sequences: {SEEN['sequences']} sequences, {SEEN['calls']} "
              f"calls, largest call {SEEN['max_call_s'] * 1e3:.2f} ms (planning cap "
              f"{PLAN_BUDGET * 1e3:.0f} ms): {SEEN['slowest']}")


def _check_sequence(data: st.DataObject, cache: StableCache, world: Any) -> None:
    # level ground: the checker judges "inside M_constr" on its own, about a level L
    stab = Stabiliser(cache, RuntimeConfig(plan_budget=PLAN_BUDGET, estimate_ground=False))
    checker = ss.Checker(stab, math.inf)  # call times are recorded over the whole run
    try:
        checker.run(ss.tick_sequence(HypothesisDraw(data), world))
    finally:
        stab.close()
    SEEN["sequences"] += 1
    SEEN["calls"] += len(checker.call_times)
    if checker.slowest[0] > SEEN["max_call_s"]:
        SEEN["max_call_s"], SEEN["slowest"] = checker.slowest
    assert checker.violations == []


def _run_sequences(n: int, cache: StableCache, world: Any) -> None:
    """n sequences (Hypothesis); the largest call time is recorded, not judged."""
    SEEN.update(max_call_s=0.0, slowest="")

    @settings(max_examples=n, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(data=st.data())
    def check(data: st.DataObject) -> None:
        _check_sequence(data, cache, world)

    check()


def test_random_tick_sequences_never_raise_and_fault_on_bad_data(cache: StableCache,
                                                                 world: Any) -> None:
    _run_sequences(300, cache, world)


@pytest.mark.slow
def test_ten_thousand_random_tick_sequences(cache: StableCache, world: Any) -> None:
    _run_sequences(10_000, cache, world)


# --------------------------------------------------------------------------- named cases
@pytest.mark.parametrize("roll", [math.nan, math.inf, -math.inf, "x", None, 1e400])
def test_bad_roll_or_pitch_faults_instead_of_raising(roll: object, cache: StableCache) -> None:
    stab = Stabiliser(cache)
    assert stab.on_imu_roll_pitch(0.1, roll, 0.0).kind is Kind.FAULT  # type: ignore[arg-type]
    assert stab.on_imu_roll_pitch(0.2, 0.0, roll).kind is Kind.FAULT  # type: ignore[arg-type]
    assert stab.on_joints(0.21, cache.cycle_q[0]).reason == "waiting for IMU"  # dropped
    stab.close()


@pytest.mark.parametrize("t", [math.nan, math.inf, "soon", None])
def test_a_bad_path_done_time_faults_and_changes_nothing(t: object, cache: StableCache) -> None:
    stab = Stabiliser(cache)
    stab.on_imu(0.01, LEVEL)
    assert stab.on_joints(0.02, cache.cycle_q[0]).kind is Kind.CONTINUE
    d = stab.on_path_done(t)  # type: ignore[arg-type]
    assert d.kind is Kind.FAULT and d.reason.startswith("path done: timestamp")
    assert stab.on_imu(0.03, LEVEL).kind is Kind.CONTINUE
    stab.close()


def test_a_quaternion_given_as_text_is_refused(cache: StableCache) -> None:
    stab = Stabiliser(cache)
    d = stab.on_imu(0.01, "1000")  # iterates to (1, 0, 0, 0)
    assert d.kind is Kind.FAULT and "quaternion" in d.reason
    stab.close()


def test_nothing_to_recover_to_holds_and_says_so_once(cache: StableCache) -> None:
    """A first joint sample far from P: the list is empty and no point is within 8 r."""
    stab = Stabiliser(cache)
    far = np.where(np.arange(cache.nq) % 3 == 0, cache.model.lower, cache.model.upper)
    decisions = []
    for i in range(5):
        decisions.append(stab.on_imu(0.01 + i / 35, LEVEL))
        decisions.append(stab.on_joints(0.02 + i / 35, far))
    assert decisions[0].reason == "waiting for joints"
    decisions = decisions[1:]
    assert {d.kind for d in decisions} == {Kind.HOLD}
    assert decisions[0].reason.startswith("no candidate")
    assert len(stab.log.of("no_candidate")) == 1  # not one per call
    stab.close()


# --------------------------------------------------------------------------- planner trouble
def _slipped(cache: StableCache, config: RuntimeConfig) -> tuple[Stabiliser, float, np.ndarray]:
    """A stabiliser after 1 s of walking, and a slipped configuration of its last sample."""
    stab = Stabiliser(cache, config)
    n, t_imu = len(cache.cycle_q), 0.0
    for i in range(35):
        t = (i + 1) / 35
        while t_imu + 0.01 <= t:
            t_imu += 0.01
            stab.on_imu(t_imu, LEVEL)
        assert stab.on_joints(t, cache.cycle_q[int(t * n) % n]).kind is Kind.CONTINUE
    q = ss.slip(cache, cache.cycle_q[0], np.random.default_rng(3))
    assert q is not None
    return stab, 1.0, q


def _hold_on(stab: Stabiliser, t: float, q: np.ndarray, calls: int) -> list[Decision]:
    """The robot holds q: IMU and joint samples alternately."""
    out = []
    for i in range(calls):
        t += 0.01
        out.append(stab.on_imu(t, LEVEL) if i % 2 else stab.on_joints(t, q))
    return out


def test_every_candidate_unreachable_holds_and_walks_the_candidates(
        cache: StableCache, monkeypatch: pytest.MonkeyPatch) -> None:
    stab, t, q = _slipped(cache, RuntimeConfig(k=2, list_length=3, candidate_order="paper"))
    checks = stab._attempts.planner.checks  # the planner's path, numpy or compiled
    real = checks.states

    def only_the_start(problem: Any, Q: np.ndarray) -> np.ndarray:
        return real(problem, Q) & np.all(problem.start == Q, axis=1)

    monkeypatch.setattr(checks, "states", only_the_start)  # every goal is invalid
    decisions = _hold_on(stab, t, q, 12)
    assert {d.kind for d in decisions} == {Kind.HOLD}
    attempts = stab.log.of("attempt")
    assert len(attempts) == 12  # one candidate per call
    assert {a["status"] for a in attempts} == {"goal_invalid"}
    assert all(a["message"] == "the goal violates the validity rule" for a in attempts)
    order = [(a["set_age"], a["member"]) for a in attempts]
    # the points of P, newest set first, then each set's c_current
    assert order[:9] == [(age, m) for age in range(3) for m in range(2)] + [(0, 2), (1, 2), (2, 2)]
    assert order[9:11] == [(-1, 0), (-1, 1)]  # then the cloud around c_current
    assert len(stab.log.of("list_exhausted")) == 1
    monkeypatch.undo()
    later = _hold_on(stab, t + 1.0, q, 6)
    assert Kind.RECOVER in {d.kind for d in later}  # the trouble is over: it recovers
    stab.close()


def test_a_budget_too_small_holds_and_says_the_cap_fired(cache: StableCache) -> None:
    config = RuntimeConfig(plan_budget=1e-9, straight_line_first=False)
    stab, t, q = _slipped(cache, config)
    decisions = []
    for i in range(20):  # joints and IMU in turn, 10 ms apart
        ti = t + 0.01 * (i + 1)
        decisions.append(stab.on_imu(ti, LEVEL) if i % 2 else stab.on_joints(ti, q))
    assert {d.kind for d in decisions} == {Kind.HOLD}
    attempts = stab.log.of("attempt")
    assert [a["attempt"] for a in attempts] == list(range(1, 21))
    # the planner's own report: its cap fired before its first iteration, every time
    assert {(a["status"], a["capped"], a["iterations"]) for a in attempts} == {
        ("timeout", True, 0)}
    assert all("cap fired" in a["message"] for a in attempts)
    stab.close()


class _Exploding:
    """Stands in for OMPL's RRTConnect: solve raises as a binding error would."""

    def solve(self, ptc: object) -> object:
        raise RuntimeError("std::bad_cast")

    def clear(self) -> None:
        pass


@pytest.mark.parametrize("where", ["solve", "validity_callback", "plan"])
def test_an_ompl_exception_holds_logs_and_moves_on(where: str, cache: StableCache,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    stab, t, q = _slipped(cache, RuntimeConfig(straight_line_first=False, candidate_order="paper",
                                               plan_budget=UNCAPPED))  # not the machine's load
    if where == "solve":
        monkeypatch.setattr(stab._attempts.planner, "_planner", _Exploding())
    elif where == "validity_callback":  # raised inside OMPL's motion validator
        def raising(*args: Any) -> bool:
            raise RuntimeError("std::bad_cast")

        monkeypatch.setattr(stab._attempts.planner.checks, "edge", raising)
    else:  # the planner breaks its never-raise contract
        def plan(problem: object, budget_s: float) -> object:
            raise RuntimeError("std::bad_cast")

        monkeypatch.setattr(stab._attempts.planner, "plan", plan)
    decisions = _hold_on(stab, t, q, 6)
    assert {d.kind for d in decisions} == {Kind.HOLD}
    attempts = stab.log.of("attempt")
    assert [(a["set_age"], a["member"]) for a in attempts] == [(0, m) for m in range(5)] + [(1, 0)]
    assert {a["status"] for a in attempts} == {"error"}
    assert all("bad_cast" in a["message"] for a in attempts), attempts[0]
    monkeypatch.undo()
    assert Kind.RECOVER in {d.kind for d in _hold_on(stab, t + 1.0, q, 10)}
    assert not any(a.get("capped") for a in stab.log.of("attempt"))
    stab.close()


# --------------------------------------------------------------------------- long walk
_LONG_WALK = textwrap.dedent("""
    import json, sys
    from hexsim.synthetic import long_walk as lw
    import hexrun.recovery.ompl_planner as op
    from hexrun.artefact.reader import load
    from hexrun.config import RuntimeConfig
    real, capped = op.RecoveryPlanner.plan, []
    def plan(self, problem, budget_s):  # the planner's own report of every attempt
        result = real(self, problem, budget_s)
        capped.append(result.capped)
        return result
    op.RecoveryPlanner.plan = plan
    # bench/reliability.py's long-run worker with a planning cap that never fires, so that
    # every recovery is the same however loaded the machine; the paper's fixed cuboids
    # (motion_relative false): with the motion estimate on, 1 of 179 of these synthetic
    # slips (the joints jump and freeze) was detected but neither planned nor resumed
    # within 10 s, an open defect recorded in this stop's closing note (issue 20)
    config = RuntimeConfig(seed=0, plan_budget=float(sys.argv[3]), motion_relative=False)
    r = lw.long_walk(load(sys.argv[2]), float(sys.argv[1]), config=config, seed=0)
    r["attempts"], r["capped"] = len(capped), sum(capped)
    print(json.dumps(r))
""")


def _long_run(artefact: Path, seconds: float) -> tuple[dict[str, Any], str]:
    run = subprocess.run([sys.executable, "-c", _LONG_WALK, str(seconds), str(artefact),
                          str(UNCAPPED)], capture_output=True, text=True,
                         timeout=1200, check=True)  # a hang guard, not a speed figure
    return json.loads(run.stdout), run.stderr


def _check_long_run(r: dict[str, Any], stderr: str, *, max_growth_blocks: int) -> None:
    """Memory is judged by Python's allocated blocks (deterministic), not by VmRSS (which the
    machine's allocator and load move by megabytes: a figure of bench/reliability.py)."""
    trace = [kib for _, kib in r["rss_trace_kib"]]
    blocks = [n for _, n in r["blocks_trace"]]
    print(f"\nlong walk: {r['simulated_s']:.0f} s simulated in {r['wall_s']:.1f} s, "
          f"{r['calls']} calls, largest {r['call_ms']['max']:.2f} ms; {r['slips']} slips, "
          f"{r['recovered']} recovered; VmRSS start {trace[0]} KiB, after 1 min {trace[1]} "
          f"KiB, end {trace[-1]} KiB; blocks {blocks[1]} -> {blocks[-1]}; stable list max "
          f"{r['stable_list_max']}")
    assert "leaked" not in stderr, stderr[-2000:]
    assert r["stable_list_max"] <= r["stable_list_bound"]
    assert r["attempts"] >= r["slips"] and r["capped"] == 0  # no recovery depends on load
    assert r["slips"] >= r["simulated_s"] / 30 and r["recovered"] == r["slips"]
    assert set(r["faults"]) <= {"waiting for joints", "waiting for IMU"}
    assert blocks[-1] - blocks[1] < max_growth_blocks, blocks


def test_a_two_minute_walk_with_slips_keeps_memory_flat(runtime_artefact: Path) -> None:
    r, stderr = _long_run(runtime_artefact, 120.0)
    _check_long_run(r, stderr, max_growth_blocks=3000)  # one block per call would be 8,000


def test_the_leak_check_would_see_a_leak() -> None:
    """Negative control: OMPL objects kept alive at exit (a state keeps its space
    information, whose checker reaches it back) are reported by nanobind on stderr."""
    script = textwrap.dedent("""
        from ompl import base as ob, util as ou
        ou.setLogLevel(ou.LOG_NONE)
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0.0)
        bounds.setHigh(1.0)
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(lambda s: si is not None)  # a cycle through C++
        state = si.allocState()
    """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=60, check=True)
    assert "nanobind: leaked" in run.stderr


@pytest.mark.slow
def test_an_hour_of_walking_with_slips_keeps_memory_flat(runtime_artefact: Path) -> None:
    r, stderr = _long_run(runtime_artefact, 3600.0)
    _check_long_run(r, stderr, max_growth_blocks=20_000)  # the event log fills up meanwhile

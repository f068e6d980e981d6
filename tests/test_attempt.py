"""One planning attempt of Algorithm 2 (hexrun.recovery.attempt): the decision and the event
describe the same plan, plans are numbered from 1, a failing attempt is counted once
whatever step failed, and an empty neighbourhood is said once per detection."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import hexrun.recovery.attempt as attempt_module
from hexrun import Kind, RuntimeConfig, Stabiliser, load
from hexrun.artefact.cache import StableCache
from hexrun.cycle import cycle_sample_dt

LEVEL = (1.0, 0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


def _walk(stab: Stabiliser, cache: StableCache, seconds: float, t0: float = 0.0) -> float:
    """The nominal cycle at its pace (joints 35 Hz, a level IMU 100 Hz); the last time."""
    n, dt = len(cache.cycle_q), cycle_sample_dt(cache.cycle_time, cache.cycle_period)
    t_imu = t = t0
    for i in range(int(seconds * 35)):
        t = t0 + (i + 1) / 35
        while t_imu + 0.01 <= t:
            t_imu += 0.01
            stab.on_imu(t_imu, LEVEL)
        stab.on_joints(t, cache.cycle_q[round(t / dt) % n])
    return t


def _slipped(cache: StableCache, t: float, leg: int = 0) -> np.ndarray:
    dt = cycle_sample_dt(cache.cycle_time, cache.cycle_period)
    q = cache.cycle_q[round(t / dt) % len(cache.cycle_q)]
    tips = cache.model.tips_in_body(q)
    tips[leg] += (0.05, 0.05, 0.0)
    return cache.model.solve_ik(tips, q)


def _until_a_plan(stab: Stabiliser, cache: StableCache, t: float) -> tuple[float, Any]:
    t += 1 / 35
    stab.on_imu(t - 0.001, LEVEL)
    d = stab.on_joints(t, _slipped(cache, t))
    for _ in range(40):
        if d.kind is Kind.RECOVER:
            return t, d
        t += 0.01
        d = stab.on_imu(t, LEVEL)
    raise AssertionError(stab.log.of("attempt"))


def test_the_decision_and_its_event_describe_the_same_plan(cache: StableCache) -> None:
    stab = Stabiliser(cache, RuntimeConfig(plan_budget=30.0))
    t, d = _until_a_plan(stab, cache, _walk(stab, cache, 1.0))
    events = stab.log.of("attempt")
    assert [e["attempt"] for e in events] == list(range(1, len(events) + 1))
    last = events[-1]
    assert d.plan_id == 1 and d.reason == f"attempt {len(events)}"
    assert d.attempt is not None and d.attempt.planning_calls == len(events)
    assert last["path_states"] == len(d.path) > 2
    assert last["duration_s"] == float(d.times[-1]) > float(d.times[1])
    length = float(np.linalg.norm(np.diff(d.path, axis=0), axis=1).sum())
    assert last["path_length_rad"] == pytest.approx(length, rel=1e-12)
    # executed, resumed, walked on, slipped again: the next plan is number 2
    t_end = t + float(d.times[-1])
    stab.on_path_done(t_end)
    stab.on_imu(t_end + 0.005, LEVEL)
    assert stab.on_joints(t_end + 0.01, d.path[-1]).kind is Kind.RESUME
    t = _walk(stab, cache, 2.0, t0=t_end + 0.01)
    _, d2 = _until_a_plan(stab, cache, t)
    assert d2.plan_id == 2
    stab.close()


def test_a_failing_attempt_is_counted_once_whatever_step_failed(
        cache: StableCache, monkeypatch: pytest.MonkeyPatch) -> None:
    """The problem cannot be built (before the attempt is counted) or the planner raises
    (after): either way one attempt, a hold that says so, and an event with its number."""
    stab = Stabiliser(cache, RuntimeConfig(plan_budget=30.0))
    t = _walk(stab, cache, 1.0)

    def no_problem(*args: Any, **kw: Any) -> Any:
        raise ValueError("injected: no problem")

    monkeypatch.setattr(attempt_module, "build_recovery_problem", no_problem)
    t += 1 / 35
    stab.on_imu(t - 0.001, LEVEL)
    t0 = time.perf_counter()
    d1 = stab.on_joints(t, _slipped(cache, t))
    elapsed = time.perf_counter() - t0
    monkeypatch.undo()
    assert 0.0 <= d1.attempt.plan_time_s <= elapsed  # type: ignore[union-attr]  # this call's

    def broken_plan(*args: Any, **kw: Any) -> Any:
        raise RuntimeError("injected: planner broke")

    monkeypatch.setattr(stab._attempts.planner, "plan", broken_plan)
    d2 = stab.on_imu(t + 0.01, LEVEL)
    assert (d1.kind, d1.reason) == (Kind.HOLD, "attempt 1: error")
    assert (d2.kind, d2.reason) == (Kind.HOLD, "attempt 2: error")
    for d, calls in ((d1, 1), (d2, 2)):  # no plan: no states checked, no iterations
        assert d.attempt is not None
        assert (d.attempt.status, d.attempt.planning_calls) == ("error", calls)
        assert (d.attempt.states_checked, d.attempt.iterations, d.attempt.capped) == (0, 0, False)
    events = stab.log.of("attempt")
    assert [(e["attempt"], e["status"]) for e in events] == [(1, "error"), (2, "error")]
    assert "injected: no problem" in events[0]["message"]
    assert "injected: planner broke" in events[1]["message"]
    stab.close()


def test_an_empty_neighbourhood_is_said_once_per_detection(cache: StableCache) -> None:
    stab = Stabiliser(cache)
    far = np.where(np.arange(cache.nq) % 3 == 0, cache.model.lower, cache.model.upper)
    decisions = []
    for i in range(4):
        stab.on_imu(0.01 + i / 35, LEVEL)
        decisions.append(stab.on_joints(0.02 + i / 35, far))
    reason = (f"no candidate: the list is empty and P has no point within "
              f"{8 * stab.config.radius:g} rad of c_current")
    assert all(d.kind is Kind.HOLD and d.reason == reason for d in decisions)
    (event,) = stab.log.of("no_candidate")
    assert event["message"] == reason
    stab.close()


@pytest.mark.parametrize("stiffness", [0.0, 0.5, 3.0])
def test_compliant_servos_get_a_command_apart_from_the_path(cache: StableCache,
                                                            stiffness: float) -> None:
    """With a servo stiffness the decision carries what to command (the path less the
    predicted sag); without one, only the path to measure."""
    stab = Stabiliser(cache, RuntimeConfig(plan_budget=30.0, servo_stiffness=stiffness))
    _, d = _until_a_plan(stab, cache, _walk(stab, cache, 1.0))
    if stiffness == 0.0:
        assert d.command is None
    else:
        assert d.command is not None and d.command.shape == d.path.shape
        assert not np.array_equal(d.command, d.path)
    stab.close()


def test_the_detecting_call_says_so_and_no_other(cache: StableCache) -> None:
    stab = Stabiliser(cache, RuntimeConfig(plan_budget=30.0))
    t = _walk(stab, cache, 1.0) + 1 / 35
    stab.on_imu(t - 0.001, LEVEL)
    first = stab.on_joints(t, _slipped(cache, t))
    later = [stab.on_imu(t + 0.01 * k, LEVEL) for k in range(1, 6)]
    assert first.detected and first.kind in (Kind.RECOVER, Kind.HOLD)
    assert not any(d.detected for d in later)
    (event,) = stab.log.of("detected")
    assert event["t"] == first.t
    stab.close()

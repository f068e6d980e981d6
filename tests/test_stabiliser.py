"""The stabiliser as the control loop sees it: decisions from sampled sensor streams."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.config import RuntimeConfig
from hexrun.cycle import cycle_sample_dt
from hexrun.events import EventLog
from hexrun.recovery.query import PlanResult
from hexrun.stabiliser import Kind, Mode, Stabiliser

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "phantomx_tripod.toml"
LEVEL = (1.0, 0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


def quat(roll: float, pitch: float) -> tuple[float, float, float, float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    return (cr * cp, sr * cp, cr * sp, -sr * sp)


def walk(stab: Stabiliser, cache: StableCache, seconds: float, t0: float = 0.0) -> list:
    """Feed the nominal cycle at its pace: joints at 35 Hz, a level IMU at 100 Hz
    (interleaved)."""
    decisions = []
    n = len(cache.cycle_q)
    dt = cycle_sample_dt(cache.cycle_time, cache.cycle_period)
    t_imu = t0
    for i in range(int(seconds * 35)):
        t = t0 + (i + 1) / 35
        while t_imu + 0.01 <= t:
            t_imu += 0.01
            decisions.append(stab.on_imu(t_imu, LEVEL))
        decisions.append(stab.on_joints(t, cache.cycle_q[round(t / dt) % n]))
    return decisions


T_SLIP = 1.0 + 1 / 35
"""[s] when the tests slip a foot: the joint sample after a second's walk."""


def on(cache: StableCache, t: float = T_SLIP) -> np.ndarray:
    """The cycle sample the gait is on at ``t`` [s], walking at the cycle's pace."""
    dt = cycle_sample_dt(cache.cycle_time, cache.cycle_period)
    return cache.cycle_q[round(t / dt) % len(cache.cycle_q)]


def slipped(cache: StableCache, leg: int = 0, dx: float = 0.05, dy: float = 0.05,
            t: float = T_SLIP) -> np.ndarray:
    """The configuration the gait is on at ``t`` [s] with one tip slid along the ground
    (IK)."""
    q = on(cache, t)
    tips = cache.model.tips_in_body(q)
    tips[leg] += (dx, dy, 0.0)
    return cache.model.solve_ik(tips, q)


def test_no_detection_on_the_nominal_cycle(cache: StableCache) -> None:
    stab = Stabiliser(cache, RuntimeConfig(mode="both"))
    decisions = walk(stab, cache, 3.0)
    first = next(i for i, d in enumerate(decisions) if d.kind is Kind.CONTINUE)
    assert first > 0  # IMU samples before the first joint sample: waiting for joints
    assert all(d.reason == "waiting for joints" for d in decisions[:first])
    assert {d.kind for d in decisions[first:]} == {Kind.CONTINUE}
    assert stab.log.of("detected") == []
    assert len(stab.stable_list) == 50  # bounded by list_length
    stab.close()


@pytest.mark.parametrize("mode, tip_slip, roll, detected", [
    ("tips", True, 0.0, True), ("tips", False, math.radians(5.5), False),
    ("orientation", True, 0.0, False), ("orientation", False, math.radians(5.5), True),
    ("both", True, 0.0, True), ("both", False, math.radians(5.5), True),
    ("both", False, 0.0, False)])
def test_slips_are_detected_in_each_mode(cache: StableCache, mode: str, tip_slip: bool,
                                         roll: float, detected: bool) -> None:
    stab = Stabiliser(cache, RuntimeConfig(mode=mode))
    walk(stab, cache, 1.0)
    t = 1.0 + 1 / 35
    stab.on_imu(t - 0.001, quat(roll, 0.0))
    q = slipped(cache) if tip_slip else on(cache)
    d = stab.on_joints(t, q)
    assert (len(stab.log.of("detected")) == 1) is detected
    assert (d.kind in (Kind.RECOVER, Kind.HOLD)) is detected
    if detected and tip_slip:
        assert stab.log.of("detected")[0]["legs"] == ["lf"]
    stab.close()


def test_recovery_path_starts_at_c_current_ends_in_m_stable_and_resumes(
        cache: StableCache) -> None:
    cfg = RuntimeConfig(mode="both")
    stab = Stabiliser(cache, cfg)
    walk(stab, cache, 1.0)
    q_slip = slipped(cache)
    t = 1.0 + 1 / 35
    stab.on_imu(t - 0.001, LEVEL)
    d = stab.on_joints(t, q_slip)
    for _ in range(20):  # HOLD while candidates fail; at most one attempt per call
        if d.kind is Kind.RECOVER:
            break
        t += 0.01
        d = stab.on_imu(t, LEVEL)
    assert d.kind is Kind.RECOVER, stab.log.of("attempt")
    path, times = d.path, d.times
    assert np.array_equal(path[0], q_slip)
    assert cache.cmap.in_stable(path[-1])[0]
    assert np.all(path >= cache.model.lower) and np.all(path <= cache.model.upper)
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    speed = np.abs(np.diff(path, axis=0)) / np.diff(times)[:, None]
    assert speed.max() <= stab.config.joint_speed * (1 + 1e-9)
    tips = cache.model.tips_in_body(path)
    assert np.linalg.norm(np.diff(tips, axis=0), axis=-1).max() <= stab.config.path_tip_step + 1e-9
    # the decision carries the attempt's work, as its event logs it
    last = stab.log.last["attempt"]
    assert stab.mode is Mode.EXECUTING and d.attempt is not None
    assert (d.attempt.status, d.attempt.states_checked, d.attempt.iterations) == (
        last["status"], last["states_checked"], last["iterations"])
    assert d.attempt.planning_calls == len(stab.log.of("attempt"))
    # while executing, the same plan is repeated, without an attempt of its own
    again = stab.on_imu(t + 0.01, LEVEL)
    assert again.kind is Kind.RECOVER and again.plan_id == d.plan_id
    assert again.attempt is None
    t_end = t + float(times[-1])
    assert stab.on_path_done(t_end).kind is Kind.FAULT  # joints are stale until a new sample
    stab.on_imu(t_end + 0.005, LEVEL)
    resumed = stab.on_joints(t_end + 0.01, path[-1])
    assert resumed.kind is Kind.RESUME and 0.0 <= resumed.phase < 1.0
    (event,) = stab.log.of("resumed")
    assert event["t_rec_s"] == pytest.approx(t_end + 0.01 - (1.0 + 1 / 35))
    # the decision carries what t_rec and Table 5 need (issue 12, item 7)
    assert resumed.t_detect == 1.0 + 1 / 35
    assert resumed.planning_calls == len(stab.log.of("attempt")) >= 1
    assert resumed.executed_paths == 1 == event["executed_paths"]
    assert walk(stab, cache, 0.5, t0=t_end + 0.02)[-1].kind is Kind.CONTINUE
    stab.close()


def test_candidates_are_tried_cloud_points_first_then_the_currents(cache: StableCache,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    cfg = RuntimeConfig(mode="both", k=3, list_length=4, candidate_order="paper")
    stab = Stabiliser(cache, cfg)
    walk(stab, cache, 1.0)
    sets = [stab.stable_list.newest(age) for age in range(4)]
    tried: list[np.ndarray] = []

    def fail(problem: object, budget_s: float) -> PlanResult:
        tried.append(problem.goal.copy())  # type: ignore[attr-defined]
        return PlanResult("timeout", None, 0.0, 0, "forced")

    monkeypatch.setattr(stab._attempts.planner, "plan", fail)
    t = 1.0 + 1 / 35
    stab.on_imu(t - 0.001, LEVEL)
    decisions = [stab.on_joints(t, slipped(cache))]
    for i in range(14):
        decisions.append(stab.on_imu(t + 0.002 * (i + 1), LEVEL))
    # points of P: newest set first, members in order; then each set's c_current
    expected = [q for members in sets for q in members[:-1]] + [m[-1] for m in sets]
    assert len(tried) == 15 and all(d.kind is Kind.HOLD for d in decisions)
    for got, want in zip(tried, expected, strict=False):
        assert np.array_equal(got, want)
    attempts = stab.log.of("attempt")
    want = [(age, j) for age, m in enumerate(sets) for j in range(len(m) - 1)]
    want += [(age, len(m) - 1) for age, m in enumerate(sets)]
    got = [(a["set_age"], a["member"]) for a in attempts]
    assert got[: len(want)] == want[: len(got)]  # then P around c_current (age -1)
    assert all(a["from_cloud"] for a in attempts[: len(want) - len(sets)])
    stab.close()


def test_every_attempt_reports_its_work_and_whether_the_cap_fired(cache: StableCache) -> None:
    """The budget is a hard cap the planner reports (issue 12, item 5): attempts say how many
    iterations they ran and whether the cap fired; a timeout is always a fired cap."""
    for budget, capped in ((30.0, False), (1e-9, True)):
        stab = Stabiliser(cache, RuntimeConfig(mode="both", plan_budget=budget,
                                               straight_line_first=False))
        walk(stab, cache, 1.0)
        t = 1.0
        for leg in range(6):
            t += 1 / 35
            stab.on_imu(t - 0.001, LEVEL)
            stab.on_joints(t, slipped(cache, leg=leg, dx=-0.05, dy=0.04))
        attempts = stab.log.of("attempt")
        assert attempts and all(a["capped"] is capped for a in attempts)
        assert all((a["status"] == "timeout") == a["capped"] for a in attempts)
        assert all(0 <= a["iterations"] <= stab.config.plan_iterations for a in attempts)
        stab.close()


@pytest.mark.parametrize("bad", ["nan", "inf", "short", "beyond_limit", "not_numeric"])
def test_invalid_joint_samples_give_a_fault_and_change_nothing(cache: StableCache,
                                                               bad: str) -> None:
    stab = Stabiliser(cache, RuntimeConfig())
    walk(stab, cache, 0.5)
    q = cache.cycle_q[0].copy()
    if bad == "nan":
        q[4] = math.nan
    elif bad == "inf":
        q[4] = math.inf
    elif bad == "short":
        q = q[:17]
    elif bad == "beyond_limit":
        q[0] = 3.0
    d = stab.on_joints(0.51, "x" * 18 if bad == "not_numeric" else q)
    assert d.kind is Kind.FAULT and d.reason.startswith("joints:")
    stab.on_imu(0.515, LEVEL)
    assert stab.on_joints(0.52, cache.cycle_q[0]).kind is Kind.CONTINUE
    stab.close()


def test_stale_and_out_of_order_samples_fault(cache: StableCache) -> None:
    stab = Stabiliser(cache, RuntimeConfig(joint_timeout=0.1, imu_timeout=0.05))
    assert stab.on_joints(0.0, cache.cycle_q[0]).reason == "waiting for IMU"
    assert stab.on_imu(0.01, LEVEL).kind is Kind.CONTINUE
    assert "stale" in stab.on_imu(0.2, LEVEL).reason  # joints 0.2 s old
    assert "stale" in stab.on_joints(0.27, cache.cycle_q[1]).reason  # IMU 0.07 s old
    assert "not after" in stab.on_joints(0.1, cache.cycle_q[0]).reason  # backwards
    assert "not finite" in stab.on_imu(math.nan, LEVEL).reason
    assert "norm" in stab.on_imu(0.28, (2.0, 0.0, 0.0, 0.0)).reason
    assert stab.on_imu(0.28, LEVEL).kind is Kind.CONTINUE
    stab.close()


def test_an_internal_error_becomes_a_fault_not_an_exception(
        cache: StableCache, monkeypatch: pytest.MonkeyPatch) -> None:
    stab = Stabiliser(cache, RuntimeConfig())
    walk(stab, cache, 0.5)

    def boom(*args: object, **kwargs: object) -> bool:
        raise RuntimeError("kaboom")

    monkeypatch.setattr(stab.cmap, "contains_measured", boom)
    stab.on_imu(0.505, LEVEL)
    d = stab.on_joints(0.51, cache.cycle_q[0])
    assert d.kind is Kind.FAULT and "kaboom" in d.reason
    stab.close()


def test_event_log_counts_every_event_beyond_its_memory(tmp_path: Path) -> None:
    log = EventLog(tmp_path / "events.jsonl", keep=3)
    for i in range(5):
        log.emit(0.1 * i, "detected", legs=["lf"])
    log.emit(0.6, "attempt")
    assert len(log.events) == 3 and len(log.of("detected")) == 2  # the memory wraps
    assert log.counts["detected"] == 5 and log.counts["attempt"] == 1  # the counts do not
    assert log.last["detected"]["t"] == pytest.approx(0.4)
    log.close()
    assert len((tmp_path / "events.jsonl").read_text(encoding="utf-8").splitlines()) == 6


# --------------------------------------------------------------------------- extensions
@pytest.mark.parametrize("mode, tracking, detected", [
    ("both", True, True), ("tips", True, True), ("both", False, False),
    ("orientation", True, False)])
def test_a_fast_slide_inside_m_constr_is_detected_by_tracking(
        cache: StableCache, mode: str, tracking: bool, detected: bool) -> None:
    stab = Stabiliser(cache, RuntimeConfig(mode=mode, track_detection=tracking))
    walk(stab, cache, 1.0)
    t = 1.0 + 1 / 35
    stab.on_imu(t - 0.001, LEVEL)
    leg = int(np.flatnonzero(stab._tracker.schedule.supporting[stab._tracker.phase.index])[0])
    side = 1.0 if cache.model.tips_in_body(on(cache))[leg, 1] > 0 else -1.0
    q = slipped(cache, leg, dx=0.0, dy=0.025 * side)  # 25 mm outward in one sample

    assert stab.cmap.contains_measured(q, 0.0, 0.0)
    stab.on_joints(t, q)
    events = stab.log.of("detected")
    assert (len(events) == 1) is detected
    if detected:
        name = cache.model.leg_names[leg]
        assert events[0]["by"] == ["tracking"] and events[0]["tracking_legs"][0] == name
        assert events[0]["legs"] == []  # M_constr alone would not have seen it yet
    stab.close()


def _until_a_plan(stab: Stabiliser, cache: StableCache) -> tuple[float, Any]:
    """Walk a second, slip the lf foot, hold on until a plan comes: its time and decision."""
    walk(stab, cache, 1.0)
    t = 1.0 + 1 / 35
    stab.on_imu(t - 0.001, LEVEL)
    d = stab.on_joints(t, slipped(cache))
    while d.kind is not Kind.RECOVER:
        t += 0.01
        d = stab.on_imu(t, LEVEL)
    return t, d


def _recover_and_resume(stab: Stabiliser, cache: StableCache) -> float:
    """Walk, slip the lf foot, execute the plan; the resume phase."""
    t, d = _until_a_plan(stab, cache)
    t_end = t + float(d.times[-1])
    stab.on_path_done(t_end)
    stab.on_imu(t_end + 0.005, LEVEL)
    resumed = stab.on_joints(t_end + 0.01, d.path[-1])
    assert resumed.kind is Kind.RESUME
    return float(resumed.phase)


def test_the_gait_resumes_where_the_slipped_leg_lifts_off(cache: StableCache) -> None:
    stab = Stabiliser(cache, RuntimeConfig())
    phase = _recover_and_resume(stab, cache)
    (event,) = stab.log.of("resumed")
    z = cache.model.tips_in_body(cache.cycle_q)[:, 0, 2]  # lf tip height over the cycle
    i = int(np.flatnonzero(np.isclose(cache.cycle_phase, phase))[0])
    assert event["phase_from"] == "step_out"
    assert z[i - 1] <= z.min() + 1e-3 < z[i]  # on the ground, then lifting: its lift-off
    stab.close()
    stab = Stabiliser(cache, RuntimeConfig(resume_phase="nearest"))
    phase = _recover_and_resume(stab, cache)
    (event,) = stab.log.of("resumed")
    q_end = stab._sensors.q  # the configuration it resumed from
    i = int(np.argmin(np.linalg.norm(cache.cycle_q - q_end, axis=1)))
    assert event["phase_from"] == "nearest" and phase == cache.cycle_phase[i]
    stab.close()


def test_central_order_tries_the_most_central_point_first(cache: StableCache,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    from hexrun.recovery.preference import centrality, target_tips

    cfg = RuntimeConfig(mode="both", k=3, list_length=6)
    stab = Stabiliser(cache, cfg)
    walk(stab, cache, 1.0)
    cloud = np.concatenate([stab.stable_list.newest(a)[:-1] for a in range(6)])
    tried: list[np.ndarray] = []

    def fail(problem: object, budget_s: float) -> PlanResult:
        tried.append(problem.goal.copy())  # type: ignore[attr-defined]
        return PlanResult("timeout", None, 0.0, 0, "forced")

    monkeypatch.setattr(stab._attempts.planner, "plan", fail)
    t = 1.0 + 1 / 35
    stab.on_imu(t - 0.001, LEVEL)
    stab.on_joints(t, slipped(cache))
    for i in range(len(cloud) - 1):
        stab.on_imu(t + 0.002 * (i + 1), LEVEL)
    cons = stab.cmap.constraints
    aim = target_tips(cons, (0,), cfg.recovery_lift * cons.inner_half[2])  # lf raised
    cost = centrality(cache.model, cons, cloud, aim)
    got = centrality(cache.model, cons, np.array(tried), aim)
    assert len(tried) == len(cloud)
    assert np.all(np.diff(got) >= 0) and got[0] == cost.min()  # most central first
    stab.close()


# ----------------------------------------------- boundaries and orders (issue 12, item 8)
def test_after_a_path_only_samples_taken_after_it_count(cache: StableCache) -> None:
    """Samples from before the path's end, even fresh ones showing a state inside M_constr,
    are not a recovery: the stabiliser waits for both streams to report after it."""
    stab = Stabiliser(cache, RuntimeConfig())
    t, d = _until_a_plan(stab, cache)
    t_end = t + float(d.times[-1])
    for ti in np.arange(t + 0.01, t_end - 0.01, 0.01):  # executing: fresh samples throughout
        k = min(int(np.searchsorted(d.times, ti - t)), len(d.path) - 1)
        assert stab.on_imu(ti, LEVEL).kind is Kind.RECOVER
        assert stab.on_joints(ti + 0.001, d.path[k]).kind is Kind.RECOVER
    assert stab.on_joints(t_end - 0.004, d.path[-1]).kind is Kind.RECOVER  # at the end
    assert stab.on_imu(t_end - 0.002, LEVEL).kind is Kind.RECOVER
    held = stab.on_path_done(t_end)  # the latest samples (inside M_constr) predate its end
    assert held.kind is Kind.HOLD and held.reason == "waiting for sensors after the path"
    assert stab.on_imu(t_end + 0.005, LEVEL).kind is Kind.HOLD  # the joints are still old
    assert stab.on_joints(t_end + 0.01, d.path[-1]).kind is Kind.RESUME
    stab.close()


def test_the_list_draws_its_points_within_r_of_c_current(cache: StableCache) -> None:
    """Every set of A: up to k points of P within r of its c_current (brute force here),
    k whenever the ball holds k."""
    cfg = RuntimeConfig(radius=0.12, k=4, list_length=30)
    stab = Stabiliser(cache, cfg)
    walk(stab, cache, 1.0)
    assert len(stab.stable_list) == 30
    for age in range(30):
        members = stab.stable_list.newest(age)
        c_current, drawn = members[-1], members[:-1]
        d_all = np.sqrt(np.sum((stab.points - c_current) ** 2, axis=1))
        in_ball = int(np.sum(d_all <= cfg.radius))
        assert len(drawn) == min(cfg.k, in_ball)
        assert np.all(np.sqrt(np.sum((drawn - c_current) ** 2, axis=1)) <= cfg.radius)
    stab.close()


def test_the_detector_s_cuboids_are_closed(cache: StableCache) -> None:
    """A tip exactly on its outer cuboid's face is inside M_constr (the paper's <=), for the
    run-time detector's fast path as for the batched check; a hair further is outside."""
    from hexrun.model.constraints import ConstraintMap, Constraints

    q = cache.cycle_q[0]
    tips = cache.model.tips_in_body(q)
    h = 0.0625  # powers of two: the scaled coordinate is exactly 1.0 on the face
    centres = tips.copy()
    centres[0, 0] = tips[0, 0] - h
    for gap, inside in ((0.0, True), (2.0**-40, False)):
        cons = Constraints(centres_in_local=centres - [gap, 0.0, 0.0] * (np.arange(6) == 0
                                                                         )[:, None],
                           outer_half=np.array([h, 1.0, 1.0]),
                           inner_half=np.array([h / 2, 0.5, 0.5]),
                           roll_limit=0.1, pitch_limit=0.1, mode="tips")
        cmap = ConstraintMap(cache.model, cons, 1e-3)
        assert cmap.contains_measured(q, 0.0, 0.0) is inside
        assert bool(cons.contains(cmap.measured(q, 0.0, 0.0), inner=False)[0]) is inside


@pytest.mark.parametrize("stream", ["joints", "IMU"])
def test_a_sample_exactly_as_old_as_its_timeout_is_fresh(cache: StableCache,
                                                         stream: str) -> None:
    """Stale means older than the timeout (docs/runtime.md): exactly as old is fresh."""
    cfg = RuntimeConfig(joint_timeout=0.125, imu_timeout=0.0625)  # exact in binary
    stab = Stabiliser(cache, cfg)
    q = cache.cycle_q[0]
    if stream == "joints":
        stab.on_joints(1.0, q)
        assert stab.on_imu(1.0 + 0.125, LEVEL).kind is Kind.CONTINUE
        assert "joints stale" in stab.on_imu(1.0 + 0.125 + 2**-20, LEVEL).reason
    else:
        stab.on_imu(1.0, LEVEL)
        assert stab.on_joints(1.0 + 0.0625, q).kind is Kind.CONTINUE
        assert "IMU stale" in stab.on_joints(1.0 + 0.0625 + 2**-20, q).reason
    stab.close()

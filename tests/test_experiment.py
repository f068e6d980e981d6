"""The slip experiment: metrics on hand-made signals, the executor and the PID baseline on
their own, and short closed-loop runs asserted on what the simulator measured."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from typer.testing import CliRunner

from hexcache.build import build_cache
from hexcache.cli import app
from hexgait import TripodGait, min_jerk
from hexrun.artefact.reader import load
from hexrun.config import HexstabConfig
from hexrun.errors import ConfigError
from hexrun.geometry import rotate_to_local
from hexrun.model.robot import Robot
from hexrun.stabiliser import Decision, Kind
from hexsim.control import ExecutorConfig, ExecutorMode, GaitExecutor, LevellingPid, PidConfig
from hexsim.control.controller import ComputeModel, Controller, Recovery
from hexsim.experiment import (
    Episode,
    Protocol,
    Scenario,
    Setup,
    Timing,
    Trial,
    load_result,
    run_episode,
    setup_for,
    write_report,
)
from hexsim.experiment.analysis.metrics import (
    angle_stats,
    count_events,
    foot_travel,
    median_finite,
    percentile_finite,
    recovery_stats,
    tilt_at,
    window_mask,
)
from hexsim.experiment.analysis.paper import PAPER_SIGMA, PAPER_TREC
from hexsim.experiment.report.tables import sigma_table, trec_table
from hexsim.experiment.scenario.legs import POSITIONS, leg_positions, positions_of, quick_legs
from hexsim.experiment.scenario.placement import (
    PLATE_LENGTH_STRIDES,
    PLATE_OUTWARD_REACHES,
    place_event,
)
from hexsim.world.sensors import ImuSample

TICK = 1.0 / 35.0


# --------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def small_artefact(tmp_path_factory: pytest.TempPathFactory,
                   default_config: HexstabConfig) -> Path:
    """A small cache (12 trees x 200 nodes, a few seconds) of the default robot."""
    out = tmp_path_factory.mktemp("cache") / "small.h5"
    build_cache(default_config, out, seeds=12, nodes_per_tree=200, jobs=2)
    return out


@pytest.fixture(scope="module")
def setup(default_config: HexstabConfig, robot: Robot, small_artefact: Path) -> Setup:
    """The default world's plate scenario, footholds measured."""
    return setup_for(default_config, robot, load(small_artefact)).with_footholds()


@pytest.fixture(scope="module")
def lm_runs(setup: Setup) -> dict[str, Episode]:
    """The middle-left leg steps on the plate, without and with stabilisation (both)."""
    return {c: run_episode(setup, Trial("lm", c, seed=1000)) for c in ("none", "both")}


@pytest.fixture(scope="module")
def gait(default_config: HexstabConfig, robot: Robot) -> TripodGait:
    """The default gait with a 1 s period, so phases equal seconds in the timing tests."""
    return TripodGait(robot, replace(default_config.gait, period=1.0))


# --------------------------------------------------------------------------- metrics
def test_angle_stats_on_a_sine() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    roll = np.radians(2.0) * np.sin(2 * np.pi * t)  # 2 deg amplitude, 1 Hz
    pitch = np.full_like(t, np.radians(3.0))  # constant tilt: no variation
    s = angle_stats(np.column_stack([t, roll, pitch]), start=2.0, length=4.0)
    assert s.n == 400
    assert s.sigma_roll == pytest.approx(2.0 / math.sqrt(2.0), rel=1e-3)
    assert s.sigma_pitch == pytest.approx(0.0, abs=1e-9)
    assert s.peak_roll == pytest.approx(2.0, rel=1e-3)
    assert s.peak_pitch == pytest.approx(3.0)
    assert s.rms_tilt == pytest.approx(math.sqrt(2.0 + 9.0), rel=1e-3)  # tilt about level
    assert math.isnan(angle_stats(np.column_stack([t, roll, pitch]), math.nan, 1.0).sigma_roll)
    assert list(window_mask(np.array([0.9, 1.0, 1.5, 2.0]), 1.0, 1.0)) == [False, True, True,
                                                                           False]


def test_recovery_stats_sum_episodes_and_flag_open_ones() -> None:
    rec = [Recovery(1.0, 1.8, 1, 1), Recovery(2.5, 3.0, 2, 1), Recovery(9.0, 9.5, 1, 1)]
    s = recovery_stats(rec, 0.0, 5.0)  # the last one is outside the window
    assert s == (pytest.approx(0.65), pytest.approx(1.3), 1.5, 3, 2, 0, 1.0, 2)
    s = recovery_stats([Recovery(1.0, math.nan, 4, 3)], 0.0, 5.0)
    assert math.isnan(s.t_rec) and math.isnan(s.t_rec_total)
    assert s.attempts == 4 and s.unrecovered == 1 and s.executed == 3
    assert recovery_stats([], 0.0, 1.0).recoveries == 0
    assert count_events([{"event": "detected"}, {"event": "attempt"}, {"event": "detected"}]) == 2


def test_tilt_and_foot_travel_at_given_times() -> None:
    truth = np.array([[0.0, 0.0, 0.0], [0.01, math.radians(3), math.radians(4)],
                      [0.02, 0.0, math.radians(1)]])
    got = tilt_at(truth, [0.015, 0.02, -1.0, math.nan])
    assert got[:2] == pytest.approx([5.0, 1.0]) and np.isnan(got[2:]).all()
    tick_t = np.array([0.0, 0.1, 0.2])
    xy = np.array([[0.0, 0.0], [0.003, 0.004], [0.03, 0.04]])
    assert foot_travel(tick_t, xy, 0.05, 0.25) == pytest.approx(0.05)  # ticks 0 and 2
    assert foot_travel(tick_t, xy, 0.1, 0.1) == 0.0
    assert math.isnan(foot_travel(tick_t, xy, 0.0, math.nan))
    assert median_finite([3.0, math.nan, 1.0, 2.0]) == 2.0
    assert math.isnan(percentile_finite([math.nan], 90))


# --------------------------------------------------------------------------- legs, tables
def _hips_every_60_deg(start_deg: float, radius: float = 0.12) -> np.ndarray:
    a = np.radians(start_deg + 60.0 * np.arange(6))
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), np.zeros(6)])


def test_leg_positions_come_from_the_hips(robot: Robot) -> None:
    assert leg_positions(robot) == {"lf": "front left", "rf": "front right",
                                    "lm": "middle left", "rm": "middle right",
                                    "lr": "rear left", "rr": "rear right"}
    names = ("h0", "h1", "h2", "h3", "h4", "h5")
    # legs every 60 deg from 30 deg (h0 front left, h1 middle left, ...): one per position
    assert positions_of(_hips_every_60_deg(30.0), names) == {
        "h0": "front left", "h1": "middle left", "h2": "rear left", "h3": "rear right",
        "h4": "middle right", "h5": "front right"}
    # from 0 deg: h0 and h3 lie on B's x axis, neither left nor right; five legs; two legs
    # of one side level with each other
    assert positions_of(_hips_every_60_deg(0.0), names) == {}
    assert positions_of(_hips_every_60_deg(30.0)[:5], names[:5]) == {}
    level = _hips_every_60_deg(30.0)
    level[1, 0] = level[0, 0]
    assert positions_of(level, names) == {}


def test_quick_legs_are_a_front_and_a_rear_leg_of_each_tripod(robot: Robot,
                                                             default_config: HexstabConfig) -> None:
    gait = default_config.gait
    assert quick_legs(robot, gait) == ("lf", "rr")
    swapped = replace(gait, tripods=(gait.tripods[1], gait.tripods[0]))
    assert quick_legs(robot, swapped) == ("rf", "lr")


def test_paper_columns_only_for_the_papers_leg_positions() -> None:
    assert all(set(v) == set(POSITIONS) for v in (*PAPER_SIGMA.values(), PAPER_TREC))
    rows = [{"leg": "a", "condition": c, "sigma_roll_deg": 1.0, "sigma_pitch_deg": 2.0,
             "rms_tilt_deg": 2.5, "t_rec_s": 0.5, "attempts_per_recovery": 1.0,
             "recoveries": 1, "unrecovered": 0} for c in ("none", "both")]
    mapped = sigma_table(rows, "none", ["a"], "1", {"a": "rear right"})
    assert "| Rear right | 1.00° | 2.00° | 2.50° | 5.51° | 6.96° |" in mapped
    unmapped = sigma_table(rows, "none", ["a"], "1", {})
    assert "paper" not in unmapped and "| a | 1.00° | 2.00° | 2.50° |" in unmapped
    assert "1.49 s (1.3)" in trec_table(rows, ["a"], ["both"], {"a": "rear right"})
    assert "paper" not in trec_table(rows, ["a"], ["both"], {})


# --------------------------------------------------------------------------- executor
def _recover(path: np.ndarray, times: np.ndarray, plan_id: int = 1) -> Decision:
    return Decision(Kind.RECOVER, 0.0, path=path, times=times, plan_id=plan_id)


def test_executor_walks_executes_a_path_and_blends_back(gait: TripodGait) -> None:
    ex = GaitExecutor(gait, ExecutorConfig(blend_s=0.4, settle_s=0.1), t0=1.0)
    q, done = ex.command(1.2)
    np.testing.assert_allclose(q, gait.q(0.2))
    assert not done and ex.mode is ExecutorMode.WALK
    start = gait.q(0.25)
    goal = start + 0.05
    ex.on_decision(_recover(np.stack([start, goal]), np.array([0.0, 0.2])), 1.25)
    assert ex.mode is ExecutorMode.PATH and ex.phase == pytest.approx(0.25)
    np.testing.assert_allclose(ex.command(1.35)[0], start + 0.025)  # halfway along
    assert ex.command(1.50)[1] is False  # last state commanded, still settling
    q, done = ex.command(1.56)
    np.testing.assert_allclose(q, goal)
    assert done and ex.command(1.6)[1] is False  # reported once
    # the same plan again changes nothing; resume blends with a minimum-jerk profile
    ex.on_decision(_recover(np.stack([start, goal]), np.array([0.0, 0.2])), 1.6)
    assert ex.mode is ExecutorMode.PATH
    ex.on_decision(Decision(Kind.RESUME, 1.6, phase=0.4), 1.6)
    target = gait.q(0.4)
    np.testing.assert_allclose(ex.command(1.8)[0], goal + min_jerk(0.5) * (target - goal))
    assert ex.mode is ExecutorMode.BLEND and ex.phase == pytest.approx(0.4)
    np.testing.assert_allclose(ex.command(2.0)[0], target)
    assert ex.mode is ExecutorMode.WALK
    np.testing.assert_allclose(ex.command(2.1)[0], gait.q(0.5))  # the clock runs from 0.4
    assert ex.paused_s == pytest.approx(2.0 - 1.25)


def test_executor_tracks_a_compliant_servo_onto_the_path_end(gait: TripodGait) -> None:
    # a servo that sags 0.08 rad under load and lags one tick: measured = previous cmd - sag
    ex = GaitExecutor(gait, ExecutorConfig(track_gain_per_s=3.0, settle_s=0.1, settle_max_s=2.0),
                      t0=0.0)
    start = gait.q(0.0)
    goal = start + 0.05
    sag = 0.08
    ex.on_joints(start - sag)
    ex.on_decision(_recover(np.stack([start, goal]), np.array([0.0, 0.1])), 0.0)
    t, done_at, cmd = 0.0, None, start
    for k in range(1, 140):
        ex.on_joints(cmd - sag)
        t = k / 35
        cmd, done = ex.command(t)
        if done:
            done_at = t
            break
    assert done_at is not None and 0.2 < done_at < 2.0  # not before the servos got there
    np.testing.assert_allclose(cmd - sag, goal, atol=ExecutorConfig().settle_tol_rad)
    # the offset is dropped on the way back to the gait: after the blend, a new recovery
    # whose start the servos hold exactly is commanded as given
    ex.on_decision(Decision(Kind.RESUME, t, phase=0.0), t)
    np.testing.assert_allclose(ex.command(t + 1.0)[0], gait.q(0.0))
    ex.on_joints(start)
    ex.on_decision(_recover(np.stack([start, goal]), np.array([0.0, 0.1]), plan_id=2), t + 1.0)
    np.testing.assert_allclose(ex.command(t + 1.0)[0], start)


def test_executor_tracking_is_bounded_and_gives_up_after_settle_max(gait: TripodGait) -> None:
    cfg = ExecutorConfig(track_gain_per_s=3.0, settle_s=0.1, settle_max_s=0.3, track_limit_rad=0.1)
    ex = GaitExecutor(gait, cfg, t0=0.0)
    start = gait.q(0.0)
    ex.on_decision(_recover(np.stack([start, start]), np.array([0.0, 0.05])), 0.0)
    done_at = None
    for k in range(1, 100):  # a jammed joint: the encoders never move
        ex.on_joints(start - 0.5)
        cmd, done = ex.command(k / 35)
        assert np.max(np.abs(cmd - start)) <= 0.1 + 1e-12
        if done:
            done_at = k / 35
            break
    assert done_at == pytest.approx(0.35, abs=1 / 35)  # last state at 0.05 s + settle_max


def test_executor_without_tracking_commands_the_path_as_given(gait: TripodGait) -> None:
    ex = GaitExecutor(gait, ExecutorConfig(track_gain_per_s=0.0, settle_s=0.1), t0=0.0)
    start = gait.q(0.0)
    ex.on_joints(start - 0.08)
    ex.on_decision(_recover(np.stack([start, start + 0.05]), np.array([0.0, 0.1])), 0.0)
    q, done = ex.command(0.21)
    np.testing.assert_allclose(q, start + 0.05)
    assert done
    with pytest.raises(ConfigError, match=r"executor\.settle_max_s"):
        ExecutorConfig(track_gain_per_s=3.0, settle_s=0.5, settle_max_s=0.2)
    assert ExecutorConfig(settle_s=0.8).settle_s == 0.8  # no tracking: no settle_max_s


def test_executor_holds_on_fault_and_walks_on_when_sensors_return(gait: TripodGait) -> None:
    ex = GaitExecutor(gait, ExecutorConfig(blend_s=0.0))
    q0, _ = ex.command(0.3)
    ex.on_decision(Decision(Kind.FAULT, 0.3, reason="IMU stale"), 0.3)
    np.testing.assert_allclose(ex.command(0.6)[0], q0)
    assert ex.mode is ExecutorMode.HOLD
    ex.on_decision(Decision(Kind.CONTINUE, 0.6), 0.6)
    ex.command(0.6)
    np.testing.assert_allclose(ex.command(0.7)[0], gait.q(0.4))  # from the paused phase 0.3
    with pytest.raises(ConfigError, match=r"executor\.blend_s"):
        ExecutorConfig(blend_s=-1.0)


def test_a_path_stopped_by_a_fault_is_reported_done_when_the_sensors_return(
        gait: TripodGait) -> None:
    """docs/runtime.md, "A fault in the middle of a path": hold on the fault; when the same
    plan comes back, report the path done (where the servos stopped) so the stabiliser
    re-checks instead of waiting for it for ever."""
    ex = GaitExecutor(gait, ExecutorConfig(settle_s=0.1), t0=0.0)
    start = gait.q(0.0)
    plan = _recover(np.stack([start, start + 0.05]), np.array([0.0, 0.5]))
    ex.on_decision(plan, 0.0)
    ex.command(0.1)
    ex.on_decision(Decision(Kind.FAULT, 0.1, reason="IMU stale"), 0.1)
    held, done = ex.command(0.2)
    assert ex.mode is ExecutorMode.HOLD and not done
    assert ex.command(0.3) == (pytest.approx(held), False)  # held, nothing reported
    ex.on_decision(plan, 0.3)  # the sensors are back: the stabiliser re-sends the plan
    q, done = ex.command(0.34)
    assert done and np.allclose(q, held)  # reported once, where the servos stopped
    assert ex.command(0.37)[1] is False


# --------------------------------------------------------------------------- PID baseline
def test_pid_posing_levels_the_body_exactly(robot: Robot) -> None:
    """Posing by the measured tilt puts the tips where they are in L: the level pose."""
    pid = LevellingPid(robot.model, PidConfig(kp=1.0, ki=0.0))
    r, p = math.radians(2.0), math.radians(-3.0)
    pid.on_imu(0.0, r, p)
    np.testing.assert_allclose(pid.correction, [r, p])
    tips = robot.tips_nominal_in_body
    expected = rotate_to_local(tips[None], np.array([r]), np.array([p]))[0]
    np.testing.assert_allclose(pid.posed_tips(tips), expected, atol=1e-12)
    q = pid.q(tips, robot.q_nominal, robot.q_nominal)
    np.testing.assert_allclose(robot.model.tips_in_body(q[None])[0], expected, atol=1e-6)


def test_pid_integrates_and_does_not_wind_up(robot: Robot) -> None:
    cfg = PidConfig(kp=0.0, ki=10.0, limit=math.radians(5.0))
    pid = LevellingPid(robot.model, cfg)
    for k in range(300):  # 3 s of a constant 4 deg roll
        pid.on_imu(k * 0.01, math.radians(4.0), 0.0)
    assert pid.correction[0] == pytest.approx(cfg.limit)
    for k in range(300, 310):  # the tilt reverses: the output leaves the limit at once
        pid.on_imu(k * 0.01, math.radians(-4.0), 0.0)
    assert pid.correction[0] < cfg.limit - math.radians(3.0)


# --------------------------------------------------------------------------- closed loop
def test_plate_is_under_the_slipping_foot(setup: Setup, lm_runs: dict[str, Episode]) -> None:
    for ep in lm_runs.values():
        (plate,) = ep.event.terrain.plates
        assert plate.friction == setup.scenario.friction
        assert abs(ep.t_onset - ep.t_expected) < 0.1  # lands on it when the gait says
    # unstabilised, the foot stays on it (with stabilisation the recovery lifts it off)
    ep = lm_runs["none"]
    assert ep.on_event[ep.tick_t >= ep.t_onset + 0.1][:5].all()


def test_plate_lies_outward_of_the_foothold_on_either_side(setup: Setup) -> None:
    sc, scale = setup.scenario, setup.scale
    names = setup.robot.model.leg_names
    outward = PLATE_OUTWARD_REACHES * scale.reach
    for leg in ("lf", "rm", "lr"):
        i = names.index(leg)
        foothold = setup.footholds[i, sc.touchdown]
        trial = Trial(leg, "none", offset=(0.01, -0.01))
        (plate,) = place_event(sc, trial, setup.gait, setup.footholds, scale).terrain.plates
        (fitted,) = setup.event_for(trial).terrain.plates  # cut back from earlier feet
        lo = np.subtract(plate.centre, np.divide(plate.size, 2)) - 1e-12
        hi = np.add(plate.centre, np.divide(plate.size, 2)) + 1e-12
        assert np.all(np.subtract(fitted.centre, np.divide(fitted.size, 2)) >= lo)
        assert np.all(np.add(fitted.centre, np.divide(fitted.size, 2)) <= hi)
        assert fitted.contains(foothold)
        side = 1.0 if leg.startswith("l") else -1.0  # B's y is left
        assert plate.centre[0] == pytest.approx(foothold[0] + 0.01)
        assert plate.centre[1] == pytest.approx(foothold[1] - 0.01 + side * outward)
        # the foot lands on it; the previous landing, one stride behind, does not
        assert plate.contains(foothold)
        assert not plate.contains(setup.footholds[i, sc.touchdown - 1])
        assert plate.size[0] == pytest.approx(PLATE_LENGTH_STRIDES * scale.stride)
    assert setup.event_for(Trial(None, "none")).terrain.plates == ()


def test_setup_refuses_a_cache_built_for_another_gait(setup: Setup) -> None:
    config = setup.config
    slower = replace(config, gait=replace(config.gait, period=2.0 * config.gait.period))
    with pytest.raises(ConfigError, match=r"cycle period"):
        Setup(slower, setup.robot, setup.cache)
    shorter = replace(config, gait=replace(config.gait, step_length=0.04))
    with pytest.raises(ConfigError, match=r"rebuild the cache"):
        Setup(shorter, setup.robot, setup.cache)
    with pytest.raises(ConfigError, match=r"scenario\.plate\.friction"):
        Scenario(friction=0.0)


def test_both_constraints_detect_the_slip_and_recover(lm_runs: dict[str, Episode]) -> None:
    ep = lm_runs["both"]
    events = [e["event"] for e in ep.events]
    assert "detected" in events and "resumed" in events
    first = next(e for e in ep.events if e["event"] == "detected")
    assert ep.t_onset < first["t"] < ep.t_onset + 1.0  # the slip, not a false alarm
    assert first["tracking_legs"][0] == "lm" and "tracking" in first["by"]  # early: tracking
    assert ep.recoveries and all(math.isfinite(r.t_continue) for r in ep.recoveries)
    assert not ep.toppled
    assert not lm_runs["none"].toppled


def test_no_stabilisation_sways_more(setup: Setup, lm_runs: dict[str, Episode]) -> None:
    w = setup.timing.window_s
    none = angle_stats(lm_runs["none"].truth, lm_runs["none"].t_onset, w)
    both = angle_stats(lm_runs["both"].truth, lm_runs["both"].t_onset, w)
    assert none.sigma_roll > both.sigma_roll
    assert none.sigma_pitch > both.sigma_pitch
    assert none.sigma_roll > 1.0  # the slip matters: about 1.4 deg, against 0.1 on the floor


def test_no_false_detections_on_plain_floor(setup: Setup) -> None:
    ep = run_episode(setup, Trial(None, "both", seed=1000), duration_s=15.0)
    assert count_events(ep.events, "detected") == 0
    assert count_events(ep.events, "resumed") == 0
    assert not ep.toppled
    walk = ep.truth[:, 0] > ep.t_walk
    assert np.degrees(np.abs(ep.truth[walk, 1:])).max() < 1.5


def test_protocol_lists_every_run() -> None:
    p = Protocol(legs=("lf", "rr"), trials=2, conditions=("none", "both", "pid"))
    runs = p.runs(stride=0.5)
    assert len(runs) == 2 * 2 * 3 + 1  # + one plain-floor walk for the stabiliser condition
    slips = {(r.leg, r.trial): {(r.seed, r.offset, r.touchdown, r.friction)}
             for r in runs if r.leg is not None}
    for r in runs:  # every condition runs the same slip of a (leg, trial)
        if r.leg is not None:
            slips[r.leg, r.trial].add((r.seed, r.offset, r.touchdown, r.friction))
    assert all(len(v) == 1 for v in slips.values())
    drawn = [next(iter(v)) for v in slips.values()]
    assert len({d[0] for d in drawn}) == 4 and len({d[1] for d in drawn}) == 4  # all differ
    assert all(max(map(abs, d[1])) <= 0.05 for d in drawn)  # within 0.1 stride [m]
    assert all(d[2] in (1, 2) for d in drawn)  # the scenario's landing or the next
    assert all(0.025 <= d[3] <= 0.1 for d in drawn)  # the plate's 0.05 x [0.5, 2]
    assert sum(r.record_frames for r in runs) == 2  # lf trial 0, none and both
    # a leg's slips do not depend on the other legs run, and the tuning stream's differ
    alone = Protocol(legs=("rr",), trials=2, conditions=("none",)).runs(0.5, ("lf", "rr"))
    assert [r.offset for r in alone if r.leg] == \
        [r.offset for r in runs if r.leg == "rr" and r.condition == "none"]
    tuning = Protocol(legs=("lf", "rr"), trials=2, conditions=("none",), stream="tuning")
    assert not {r.offset for r in tuning.runs(0.5) if r.leg} & {d[1] for d in drawn}
    with pytest.raises(ConfigError, match=r"experiment\.stream"):
        Protocol(legs=("lf",), stream="test")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"experiment\.conditions"):
        Protocol(legs=("lf",), conditions=("stabilise",))
    with pytest.raises(ConfigError, match=r"experiment\.window_s"):
        Timing(window_s=0.0)


def test_cli_experiment_writes_tables_csv_and_figures(tmp_path: Path, default_toml_path: Path,
                                                      small_artefact: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "egl")  # the command sets it when there is no display
    out = tmp_path / "exp"
    result = CliRunner().invoke(app, [
        "experiment", str(default_toml_path), "--artefact", str(small_artefact),
        "--out", str(out), "--legs", "rr", "--conditions", "none,both", "--quick",
        "--jobs", "2", "--plain-walk", "5", "--compute-scale", "2"])
    assert result.exit_code == 0, result.output
    assert "runs in" in result.output
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert s["timing"]["compute"]["scale"] == 2.0
    assert abs(s["plain_walk_s"]["both"] - 5.0) < 0.1 and "targets" in s
    with (out / "runs.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert {(r["leg"], r["condition"]) for r in rows} == {("rr", "none"), ("rr", "both")}
    assert all(float(r["sigma_roll_deg"]) > 0 for r in rows)
    text = (out / "tables.md").read_text(encoding="utf-8")
    assert "**Table 1.**" in text and "**Table 4.**" in text and "**Table 5.**" in text
    assert "5.51°" in text  # the paper's number beside ours (rear right, Table 1)
    for name in ("fig8.png", "fig9.png", "fig_sigma.png", "plain.csv", "traces.npz"):
        assert (out / name).stat().st_size > 0
    # the tables and figures can be redrawn from the folder without simulating again
    again = tmp_path / "again"
    write_report(load_result(out), again)
    assert (again / "tables.md").read_text(encoding="utf-8") == text
    from hexrun.atomic import output_mode

    umask_mode = output_mode(tmp_path / "not-there")  # what open() gives a new file
    assert {p.name: p.stat().st_mode & 0o7777 for p in out.iterdir() if p.is_file()} == {
        p.name: umask_mode for p in out.iterdir() if p.is_file()}
    manifest = json.loads((out / "hexstab-output.json").read_text(encoding="utf-8"))
    assert manifest["command"] == "experiment"
    assert {"runs.csv", "tables.md", "summary.json", "fig8.png"} <= set(manifest["files"])
    bad = CliRunner().invoke(app, ["experiment", str(default_toml_path), "--out",
                                   str(out), "--legs", "xx", "--conditions", "none"])
    assert bad.exit_code == 2
    assert bad.stderr == "error: --legs: 'xx' is not one of lf, rf, lm, rm, lr, rr\n"


def test_both_with_pid_levels_while_walking_and_hands_over_on_detection(setup: Setup) -> None:
    gait = setup.gait
    loop = Controller(setup.robot, setup.cache, setup.config.runtime, "both+pid", 1000,
                      pid=setup.pid, compute=ComputeModel(), q_stand=gait.q(0.0))
    assert loop.stab is not None and loop.pid is not None
    assert loop.stab.cmap.constraints.mode == "both"
    loop.executor = GaitExecutor(gait, ExecutorConfig(), phase=0.0, t0=0.0)
    loop.apply_due(0.0, walking=True)
    tilt = math.radians(2.0)
    quat = (math.cos(tilt / 2), math.sin(tilt / 2), 0.0, 0.0)  # 2 deg of roll
    for k in range(20):  # walking: the PID integrates the tilt and poses
        loop.on_sample(ImuSample(k * 0.01, k * 0.01, np.array(quat), tilt, 0.0, np.zeros(3)))
    assert loop.pid.correction[0] > 0.0
    loop.executor.mode = ExecutorMode.PATH  # hexstab executes a recovery: the PID is reset
    loop.on_sample(ImuSample(0.2, 0.2, np.array(quat), tilt, 0.0, np.zeros(3)))
    assert np.all(loop.pid.correction == 0.0)
    loop.close()


def test_with_the_stabiliser_the_pid_levels_about_its_ground_estimate(setup: Setup) -> None:
    """On a slope (the IMU reads 5 deg of roll standing) the PID alone poses the body level
    to gravity; with hexrun it levels about hexrun's ground, which is the slope here."""
    from hexsim.world.sensors import JointSample

    gait = setup.gait
    tilt = math.radians(5.0)
    quat = np.array((math.cos(tilt / 2), math.sin(tilt / 2), 0.0, 0.0))
    posing = {}
    for condition in ("pid", "both+pid"):
        loop = Controller(setup.robot, setup.cache, setup.config.runtime, condition, 1000,
                          pid=setup.pid, compute=ComputeModel(), q_stand=gait.q(0.0))
        loop.executor = GaitExecutor(gait, ExecutorConfig(), phase=0.0, t0=0.0)
        loop.apply_due(0.0, walking=True)
        for k in range(30):
            t = k * 0.01
            loop.on_sample(ImuSample(t, t, quat, tilt, 0.0, np.zeros(3)))
            loop.on_sample(JointSample(t, t, gait.q(0.0)))
        posing[condition] = float(loop.pid.correction[0])  # type: ignore[union-attr]
        if loop.stab is not None:
            assert loop.stab.ground.known
        loop.close()
    assert posing["pid"] > math.radians(1.0)  # towards level: 0.3 s of 8/s integral
    assert abs(posing["both+pid"]) < 0.1 * posing["pid"]


def test_the_work_model_plans_by_the_boards_clock(setup: Setup) -> None:
    """Runs must not depend on the workstation's load: under the work model the stabiliser
    plans by the modelled board's clock, with the robot's planning cap; under the measured
    model by wall time."""
    import time

    from hexsim.control.compute import BoardTime

    q0 = setup.gait.q(0.0)
    work = Controller(setup.robot, setup.cache, setup.config.runtime, "both", 1000,
                      pid=setup.pid, compute=ComputeModel(), q_stand=q0)
    measured = Controller(setup.robot, setup.cache, setup.config.runtime, "both", 1000,
                          pid=setup.pid, compute=ComputeModel(kind="measured"), q_stand=q0)
    assert work.stab is not None and measured.stab is not None
    assert isinstance(work.board, BoardTime) and work.stab.clock is work.board
    assert measured.board is None and measured.stab.clock is time.perf_counter
    for loop in (work, measured):
        assert loop.stab.config.plan_budget == setup.config.runtime.plan_budget
        loop.close()


def _cond(**kw: float) -> dict[str, float]:
    base = {"ratio_roll": 1.0, "ratio_pitch": 1.0, "topples": 0, "unrecovered": 0,
            "t_rec_s": math.nan, "tilt_at_resume_deg": math.nan,
            "executed_per_recovery": math.nan, "detect_travel_mm": math.nan,
            "sigma_roll_deg": 1.0, "sigma_pitch_deg": 1.0, "peak_roll_deg": 2.0,
            "peak_pitch_deg": 2.0, "rms_tilt_deg": 1.5}
    return {**base, **kw}


def test_targets_need_every_metric_and_axis_below_the_pid() -> None:
    from hexsim.experiment.report.summary import targets

    both = _cond(ratio_roll=4.0, ratio_pitch=3.5, t_rec_s=0.4, tilt_at_resume_deg=0.5,
                 executed_per_recovery=1.0, detect_travel_mm=15.0, sigma_roll_deg=0.3,
                 sigma_pitch_deg=0.3, peak_roll_deg=0.7, peak_pitch_deg=0.7, rms_tilt_deg=0.5)
    out = {"conditions": {"none": _cond(sigma_roll_deg=1.2, sigma_pitch_deg=1.05,
                                        rms_tilt_deg=3.0),
                          "both": both, "pid": _cond(peak_pitch_deg=0.6)},
           "false_detections": {"both": 0, "pid": 0}}
    t = targets(out, {"lf": 0.4, "rr": 0.45}, ["none", "both", "pid"])
    assert t["sigma_3x"] and t["t_rec_mean_0.5s"] and t["detect_travel_20mm"]
    assert t["level_at_resume_1deg"] and t["executed_per_slip_1.3"]
    assert not t["better_than_pid"]  # the PID's peak pitch is lower
    out["conditions"]["pid"]["peak_pitch_deg"] = 3.0
    assert targets(out, {"lf": 0.4}, ["none", "both", "pid"])["better_than_pid"]
    assert targets(out, {"lf": 0.4}, ["none", "both", "pid"])["zero_false_detections"]
    both["early_detections"] = 1  # a detection before anything slid
    assert not targets(out, {"lf": 0.4}, ["none", "both", "pid"])["zero_false_detections"]
    both["early_detections"] = 0
    out["false_detections"]["pid"] = 1
    assert not targets(out, {"lf": 0.4}, ["none", "both", "pid"])["zero_false_detections"]
    assert targets({"conditions": {"both": both}, "false_detections": {}}, {}, ["both"]) == {}

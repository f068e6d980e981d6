"""The course scenario: the executor walking the gait engine (pause on a recovery, resume
where it paused), the course's segments and plans, and a short closed-loop course
experiment (``hexcache experiment --scenario course --quick``) under none and both, checked
on what MuJoCo measured: each slip's foot lands on its own plate."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hexgait.command import Envelope
from hexgait.engine import GaitEngine
from hexgait.tripod import TripodGait
from hexrun.config import HexstabConfig
from hexrun.model.robot import Robot
from hexrun.stabiliser import Decision, Kind
from hexsim.control.course_executor import CourseExecutor
from hexsim.control.executor import ExecutorConfig, ExecutorMode
from hexsim.experiment.scenario.course import build_course, command_name, planar_fit
from hexsim.experiment.scenario.course_draws import SLIP_CLASSES, candidates
from hexsim.synthetic.walk_streams import course_schedule, course_seconds

TICK = 1.0 / 35.0


def test_the_course_executor_pauses_the_engine_and_resumes_where_it_paused(
        default_config: HexstabConfig, robot: Robot) -> None:
    env = Envelope.of(default_config.walk, default_config.gait)
    schedule = course_schedule(env, default_config.gait, default_config.walk.gaits)
    engine = GaitEngine(robot, default_config.walk, default_config.gait)
    ex = CourseExecutor(engine, schedule, TripodGait(robot, default_config.gait),
                        ExecutorConfig(blend_s=0.4, settle_s=0.1), t0=1.0)
    np.testing.assert_allclose(ex.first_command, engine.q(), atol=1e-12)  # standing
    k = 0
    while 1.0 + k * TICK < 8.0:  # walking into the left turn
        q, _ = ex.command(1.0 + k * TICK)
        k += 1
    t = 1.0 + k * TICK
    assert ex.course_t == pytest.approx(7.0 - TICK, abs=1e-9)
    assert engine.command.wz > 0 and ex.gait_name == "tripod"
    np.testing.assert_allclose(q, engine.q(q), atol=1e-9)  # the engine's joints are the command
    paused_at, feet = ex.course_t, engine.feet_xy_in_world.copy()
    stance = engine.in_stance().copy()
    ex.on_decision(Decision(Kind.RECOVER, t, path=np.stack([q, q + 0.02]),
                            times=np.array([0.0, 0.3]), plan_id=1), t)
    assert ex.mode is ExecutorMode.PATH
    for j in range(1, 30):  # 0.83 s of recovery: the engine stands still in its world
        ex.command(t + j * TICK)
    assert ex.course_t == paused_at
    np.testing.assert_array_equal(engine.feet_xy_in_world[stance], feet[stance])
    t_resume = t + 30 * TICK
    q_paused = engine.q(q)
    ex.on_decision(Decision(Kind.RESUME, t_resume, phase=0.9), t_resume)  # a cycle's phase
    assert ex.mode is ExecutorMode.BLEND
    out = [ex.command(t_resume + j * TICK)[0] for j in range(1, 16)]
    np.testing.assert_allclose(out[13], q_paused, atol=1e-9)  # the blend ends on the engine
    assert ex.mode is ExecutorMode.WALK and ex.course_t == pytest.approx(paused_at + TICK)
    assert ex.paused_s == pytest.approx(14 * TICK + 30 * TICK)


def test_the_course_names_its_segments_and_plans_landings(default_config: HexstabConfig,
                                                          robot: Robot) -> None:
    env = Envelope.of(default_config.walk, default_config.gait)
    course = build_course(default_config, robot, 100.0)  # two rounds of the 66 s course
    assert course.seconds == course_seconds(env, default_config.gait, 2) == 132.0
    names = [s.name for s in course.segments]
    assert names[:7] == ["forward", "turn left", "turn right", "stop", "spot turn left",
                         "spot turn right", "sideways left"]
    assert {"backward", "forward fast", "forward slow", "diagonal"} <= set(names)
    assert all(s.t_start <= s.reached <= s.t_end for s in course.segments)
    assert command_name(course.segments[1].command.scaled(-1.0), 0.08) == "turn right"
    plan = course.plan(0.0, 20.0)
    for i in range(6):  # every leg steps, in time order, in the gaits the course walks
        t = plan.times[i][np.isfinite(plan.times[i])]
        assert len(t) >= 10 and np.all(np.diff(t) > 0.3)
    assert {"tripod", "ripple"} <= set(plan.gait[np.isfinite(plan.times)])
    for cls in SLIP_CLASSES:  # every class has landings to place a slip on
        found = candidates(course, cls, robot.model.leg_names)
        assert found and all(course.segments[c.segment].t_start <= c.t for c in found)
    a = np.random.default_rng(0).normal(size=(6, 2))
    c, s = math.cos(0.3), math.sin(0.3)
    b = a @ np.array([[c, s], [-s, c]]) + (0.1, -0.2)
    np.testing.assert_allclose(planar_fit(a, b), (0.1, -0.2, 0.3), atol=1e-12)


@pytest.fixture(scope="module")
def course_quick(tmp_path_factory: pytest.TempPathFactory, default_toml_path: Path,
                 runtime_artefact: Path) -> Path:
    """``hexcache experiment --scenario course --quick`` under none and both (about a
    minute on 2 cores)."""
    pytest.importorskip("mujoco")
    from typer.testing import CliRunner

    from hexcache.cli import app

    out = tmp_path_factory.mktemp("course") / "quick"
    result = CliRunner().invoke(app, [
        "experiment", str(default_toml_path), "--artefact", str(runtime_artefact),
        "--out", str(out), "--scenario", "course", "--quick", "--conditions", "none,both",
        "--jobs", "2"])
    assert result.exit_code == 0, result.output
    assert "course:" in result.output
    return out


def test_the_quick_course_summarises_slips_and_false_detections(course_quick: Path) -> None:
    s = json.loads((course_quick / "summary.json").read_text(encoding="utf-8"))
    assert s["scenario"] == "course" and s["events"] == ["plate"]
    assert s["classes"] == list(SLIP_CLASSES) and s["conditions_run"] == ["none", "both"]
    for c in ("none", "both"):
        slips = s["slips"][c]
        assert set(slips) == {"all", *SLIP_CLASSES}
        assert slips["all"]["runs"] == len(SLIP_CLASSES)
        f = s["false_detections"][c]
        assert f["total"] == f["plain"] + f["slip_runs"]
        assert sum(f["by_gait"].values()) == sum(f["by_segment"].values()) == f["total"]
        assert sum(f["by_gait_segment"].values()) == f["total"]
    assert s["false_detections"]["none"]["total"] == 0  # nothing runs that could detect
    assert s["plain_walk_s"]["both"] == pytest.approx(20.0, abs=0.1)
    walked = s["walked_s"]["both"]
    walk = s["plain_walk_s"]["both"] + 1 / 35  # the walk's last servo tick
    assert 0 < sum(walked.values()) <= walk and "tripod/forward" in walked
    assert 0 < s["course_reached_s"]["both"] <= walk
    assert "## False detections per gait" in (course_quick / "course.md").read_text("utf-8")
    with (course_quick / "plain.csv").open(encoding="utf-8") as f:
        assert [r["condition"] for r in csv.DictReader(f)] == ["both"]


def test_each_slip_lands_on_its_own_plate_in_its_segment(course_quick: Path) -> None:
    """MuJoCo's contacts: without stabilisation the slip's foot first touches a plate inside
    its own, when the kinematic plan said it lands, in the class's segment and gait."""
    with (course_quick / "runs.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    none = [r for r in rows if r["condition"] == "none"]
    assert sorted(r["slip_class"] for r in none) == sorted(SLIP_CLASSES)
    for r in none:
        assert int(r["on_own_plate"]) == 1, r
        t_land = float(r["course_t_land_s"]) - float(r["course_from_s"])
        assert abs(float(r["t_contact_s"]) - t_land) < 0.15, r
        assert float(r["t_onset_s"]) == pytest.approx(float(r["t_contact_s"]))
        assert float(r["slip_m"]) > 0.0  # the foot slid over the plate
        cls, seg, gait = r["slip_class"], r["segment"], r["gait"]
        assert (seg.startswith(f"{cls} ") if cls in ("turn", "spot turn", "sideways")
                else gait == cls), r
    both = {(r["leg"], r["trial"]): r for r in rows if r["condition"] == "both"}
    for r in none:  # every condition meets the same slip
        b = both[(r["leg"], r["trial"])]
        assert (b["event_x_m"], b["course_t_land_s"]) == (r["event_x_m"], r["course_t_land_s"])


def test_course_slips_are_drawn_per_stream_and_pass_the_placement_rule(
        default_config: HexstabConfig, robot: Robot) -> None:
    """The kinematic plans (no MuJoCo): the same slips for a seed, other ones in the tuning
    stream, every drawn slip in its class and clean by the placement rule, ice's second
    patch under another leg."""
    from hexsim.experiment.scenario import Scenario
    from hexsim.experiment.scenario.course_draws import course_event, course_event_problem
    from hexsim.experiment.scenario.course_draws import course_trials as draw
    from hexsim.experiment.scenario.placement import RobotScale

    course = build_course(default_config, robot, 60.0)
    scale = RobotScale(0.12, 0.27, 0.06, 3.0, np.zeros((6, 2)), 0.012)
    events = (Scenario("plate", "plate"), Scenario("ice", "ice"))

    def accept(name: str) -> Any:
        scenario = next(e for e in events if e.name == name)
        return lambda t: course_event_problem(scenario, t, course, scale)

    def slips(stream: str) -> list[Any]:
        return draw(stream, 1, course, robot.model.leg_names, ("turn", "wave"), 2,  # type: ignore[arg-type]
                    ("none", "both"), 0.12, events, {e.name: accept(e.name) for e in events})

    a, b, tuning = slips("reported"), slips("reported"), slips("tuning")
    assert a == b and len(a) == 2 * 2 * 2 * 2  # events x classes x trials x conditions
    assert [t for _, t, _ in a] != [t for _, t, _ in tuning]
    assert len({t.trial for _, t, _ in a}) == 8  # labels unique over events and classes
    for name, trial, cand in a:
        seg = course.segments[cand.segment]
        assert (seg.name.startswith("turn ") if cand.cls == "turn" else cand.gait == "wave")
        assert trial.course_from_s == cand.t0 and trial.touchdown == cand.n
        event = course_event(next(e for e in events if e.name == name), trial, course, scale)
        assert len(event.terrain.plates) == (2 if name == "ice" else 1)
        assert len(set(event.legs)) == len(event.terrain.plates)

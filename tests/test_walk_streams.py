"""The gait engine's kinematic sensor streams (hexsim.synthetic.walk_streams) and the false-
alarm bench's feed (bench/false_alarms.py): rates, joints that put the feet where the engine
says, schedules that span the envelope and the course, a slip that slides one foot on the
ground, and today's stabiliser on the straight tripod stream and a slip in it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from bench_modules import bench_module

from hexgait.command import Envelope, Twist
from hexgait.engine import GaitEngine, WalkState
from hexrun.artefact.reader import load
from hexrun.config import GAIT_NAMES, HexstabConfig
from hexrun.model.robot import Robot
from hexsim.synthetic.walk_streams import (
    LEVEL,
    Leg,
    Slip,
    course_schedule,
    random_schedule,
    straight_schedule,
    walk_stream,
)


def _stream(config: HexstabConfig, robot: Robot, schedule: tuple[Leg, ...], seconds: float,
            **kwargs: object) -> list:
    return list(walk_stream(robot, config.walk, config.gait, schedule, seconds, **kwargs))


def test_joints_at_35_hz_and_a_level_imu_at_100_hz_in_time_order(
        default_config: HexstabConfig, robot: Robot) -> None:
    s = _stream(default_config, robot, straight_schedule(default_config.gait), 2.0,
                first_gait="wave")
    t = [x.t for x in s]
    assert t == sorted(t)
    joints = [x for x in s if x.stream == "joints"]
    imu = [x for x in s if x.stream == "imu"]
    assert len(joints) == 71 and len(imu) == 201
    np.testing.assert_allclose(np.diff([x.t for x in joints]), 1 / 35, atol=1e-12)
    assert all(x.value == LEVEL for x in imu) and {x.gait for x in s} == {"wave"}


@pytest.mark.parametrize("gait", GAIT_NAMES)
def test_the_joints_put_the_feet_where_the_engine_walks(default_config: HexstabConfig,
                                                        robot: Robot, gait: str) -> None:
    env = Envelope.of(default_config.walk, default_config.gait)
    schedule = (Leg(0.0, Twist(0.06, 0.02, 0.2)),)
    eng = GaitEngine(robot, default_config.walk, default_config.gait)
    eng.switch_gait(gait)
    eng.set_command(schedule[0].command)
    for x in _stream(default_config, robot, schedule, 4.0, first_gait=gait):
        eng.step(x.t - eng.t)
        if x.stream == "joints":
            np.testing.assert_allclose(robot.model.tips_single(x.value), eng.tips_in_body(),
                                       atol=1e-9)
            assert env.norm(x.command) <= 1 + 1e-12


def test_the_schedules_span_the_envelope_and_the_course(default_config: HexstabConfig,
                                                        robot: Robot) -> None:
    env = Envelope.of(default_config.walk, default_config.gait)
    r = random_schedule(env, 120.0, 3)
    assert r == random_schedule(env, 120.0, 3) and r != random_schedule(env, 120.0, 4)
    assert all(env.norm(leg.command) <= 1 + 1e-12 for leg in r) and r[-1].t < 120.0
    c = course_schedule(env, default_config.gait, GAIT_NAMES)
    cmds = [leg.command for leg in c]
    assert any(v.vx > 0 and v.wz > 0 for v in cmds) and any(v.vx > 0 and v.wz < 0 for v in cmds)
    assert any(v.vx == 0 and v.vy == 0 and abs(v.wz) == env.yaw_rate for v in cmds)
    assert any(v.vy > 0 for v in cmds) and any(v.vy < 0 for v in cmds)
    assert any(v.vx == -0.8 * env.backward for v in cmds) and any(v.vx == env.forward
                                                                  for v in cmds)
    assert Twist() in cmds and {leg.gait for leg in c} >= set(GAIT_NAMES)
    eng = GaitEngine(robot, default_config.walk, default_config.gait)
    states, gaits, nxt = set(), set(), 0
    for k in range(int((c[-1].t + 3) * 35)):
        t = k / 35
        while nxt < len(c) and c[nxt].t <= t:
            eng.set_command(c[nxt].command)
            if c[nxt].gait:
                eng.switch_gait(c[nxt].gait)
            nxt += 1
        eng.step(t - eng.t)
        states.add(eng.state)
        gaits.add(eng.gait.name)
    assert states == set(WalkState) and gaits == set(GAIT_NAMES)


def test_a_slip_slides_one_stance_foot_on_the_ground(default_config: HexstabConfig,
                                                     robot: Robot) -> None:
    schedule = (Leg(0.0, Twist(0.06, 0.0, 0.2)),)
    slip = Slip(leg=2, t=1.0, speed=0.2, distance=0.05, direction=math.pi / 2)
    plain = _stream(default_config, robot, schedule, 3.0, first_gait="ripple")
    slipped = _stream(default_config, robot, schedule, 3.0, first_gait="ripple", slip=slip)
    seen = 0.0
    for a, b in zip(plain, slipped, strict=True):
        assert a.t == b.t and a.slid == 0.0
        if b.stream != "joints":
            continue
        tips_a, tips_b = robot.model.tips_single(a.value), robot.model.tips_single(b.value)
        others = [i for i in range(6) if i != slip.leg]
        np.testing.assert_allclose(tips_a[others], tips_b[others], atol=1e-9)
        if b.slipping:
            shift = np.linalg.norm(tips_b[slip.leg] - tips_a[slip.leg])
            assert shift == pytest.approx(b.slid, abs=1e-9)
            assert b.t >= slip.t
            seen = max(seen, b.slid)
    assert 0.0 < seen <= slip.distance + 1e-12


@pytest.fixture(scope="module")
def feed_of(runtime_artefact: Path, default_config: HexstabConfig):
    fa = bench_module("false_alarms")
    cache = load(runtime_artefact)
    return lambda: fa.Feed(default_config, cache)


def test_todays_stabiliser_passes_the_straight_tripod_stream_and_catches_its_slip(
        feed_of, default_config: HexstabConfig, robot: Robot) -> None:
    feed = feed_of()
    schedule = straight_schedule(default_config.gait)
    feed.run(walk_stream(robot, default_config.walk, default_config.gait, schedule, 8.0,
                         first_gait="tripod"))
    r = feed.result()
    assert (r["episodes"], r["recover"], r["faults"]) == (0, 0, 0)
    assert feed.kinds["start_up"] == 1 and feed.kinds["continue"] > 1000
    feed = feed_of()
    feed.run(walk_stream(robot, default_config.walk, default_config.gait, schedule, 6.0,
                         first_gait="tripod", slip=Slip(0, 3.0)))
    r = feed.result()
    assert r["episodes"] >= 1 and r["first_false_s"] > 3.0 and r["paused_s"] > 0

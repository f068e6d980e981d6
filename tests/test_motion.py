"""Detection relative to the motion (issue 20, deliverable 3): the supporting feet from their
heights, the body twist from their rigid motion, the cuboids widened by what it explains, and
the stabiliser walking turns, sideways, ripple and wave gaits without a false alarm while
still catching their slips."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from bench_modules import bench_module

from hexgait.command import Envelope, Twist
from hexgait.engine import GaitEngine
from hexrun.artefact.reader import load
from hexrun.config import HexstabConfig
from hexrun.detect.contacts import HeightContacts
from hexrun.detect.motion import MotionEstimate
from hexrun.kernels import numba_available
from hexrun.model.robot import Robot
from hexsim.synthetic.walk_streams import Leg, Slip, course_schedule, walk_stream

TOL = 0.006  # [m] the default cycle's land tolerance


def _engine_tips(default_config: HexstabConfig, robot: Robot, gait: str, cmd: Twist,
                 seconds: float, dt: float = 1 / 35):
    eng = GaitEngine(robot, default_config.walk, default_config.gait)
    eng.switch_gait(gait)
    eng.set_command(cmd)
    for k in range(int(seconds / dt)):
        eng.step(dt)
        yield (k + 1) * dt, eng.tips_in_body(), ~eng.swinging


def test_the_feet_down_are_the_engines_stance_feet(default_config: HexstabConfig,
                                                   robot: Robot) -> None:
    contacts = HeightContacts(robot.model.n_legs, TOL, 2 * TOL)
    lifted = 0
    for _, tips, stance in _engine_tips(default_config, robot, "wave", Twist(0.05, 0.03, 0.3),
                                        6.0):
        down = contacts.update(tips)
        assert np.all(down[stance])  # every stance foot supports
        swinging_down = down & ~stance  # a swing's first and last mm (the hysteresis)
        assert np.all(contacts.height[swinging_down] < 2 * TOL)
        assert not (contacts.low & ~stance & (contacts.height > TOL)).any()
        lifted += int((~down).sum())
    assert lifted > 0


def test_the_heights_hold_on_a_tilted_body(robot: Robot, default_config: HexstabConfig) -> None:
    """The body tilted 8 deg on its legs: the tips in B tilt, the heights do not."""
    contacts = HeightContacts(robot.model.n_legs, TOL, 2 * TOL)
    tips = np.array(robot.tips_nominal_in_body, dtype=float)
    tips[[1, 2, 5], 2] += 0.03  # a tripod lifted 30 mm
    roll = math.radians(8.0)
    c, s = math.cos(roll), math.sin(roll)
    R = np.array(((1, 0, 0), (0, c, -s), (0, s, c)))  # L from B is Rx(roll)
    tips_in_body = tips @ R  # R.T applied to each row: B's view of the level stance
    down = contacts.update(tips_in_body, roll, 0.0)
    np.testing.assert_array_equal(down, [True, False, False, True, True, False])
    # heights along B's z: 30 mm / cos(8 deg)
    np.testing.assert_allclose(contacts.height[[1, 2, 5]], 0.03 / c, atol=1e-9)


def test_the_twist_is_the_bodys_and_the_widening_holds_a_turn(
        default_config: HexstabConfig, robot: Robot) -> None:
    cmd = Twist(0.04, 0.02, 0.4)
    centres = np.array(robot.tips_nominal_in_body, dtype=float)
    motion = MotionEstimate(centres, np.zeros((robot.model.n_legs, 2)), 0.75, TOL, 2 * TOL)
    worst = np.zeros((robot.model.n_legs, 2))
    for t, tips, _ in _engine_tips(default_config, robot, "tripod", cmd, 8.0):
        motion.update(t, tips)
        if t > 4.0:  # the command is reached: every foot's offset is explained
            off = np.abs(tips[:, :2] - centres[:, :2])
            worst = np.maximum(worst, off - motion.widening())
    # the stance feet move by the inverse of the body's motion
    np.testing.assert_allclose(motion.twist, (-cmd.vx, -cmd.vy, -cmd.wz), atol=2e-3)
    # first order in the stance's yaw (an arc, not a line): within 3 mm, inside the slack
    # the cuboids keep beyond the recorded cycle (30 mm along x, 40 mm along y by default)
    assert worst.max() <= 0.003, worst


def test_a_slipping_foot_is_left_out_of_the_twist(default_config: HexstabConfig,
                                                  robot: Robot) -> None:
    centres = np.array(robot.tips_nominal_in_body, dtype=float)
    motion = MotionEstimate(centres, np.zeros((robot.model.n_legs, 2)), 0.75, TOL, 2 * TOL)
    eng = GaitEngine(robot, default_config.walk, default_config.gait)
    eng.switch_gait("wave")  # five feet down: one slipping is outvoted
    eng.set_command(Twist(0.05, 0.0, 0.0))
    for k in range(int(6.0 * 35)):
        eng.step(1 / 35)
        t = (k + 1) / 35
        down = np.flatnonzero(~eng.swinging)
        if t > 3.0 and len(down) >= 5:
            eng.slide(int(down[0]), np.array((0.3 / 35, 0.0)))  # 0.3 m/s
        motion.update(t, eng.tips_in_body())
    assert motion.twist[0] == pytest.approx(-0.05, abs=0.01)


@pytest.fixture(scope="module")
def feed_of(runtime_artefact: Path, default_config: HexstabConfig):
    fa = bench_module("false_alarms")
    cache = load(runtime_artefact)
    return lambda config=default_config: fa.Feed(config, cache)


CASES = [("tripod", Twist(0.048, 0.0, math.radians(15.0))),  # turning
         ("tripod", Twist(0.0, 0.08, 0.0)),  # sideways
         ("ripple", Twist(0.06, 0.0, math.radians(-20.0))),
         ("wave", Twist(-0.05, 0.03, math.radians(10.0)))]


@pytest.mark.parametrize("gait, cmd", CASES)
def test_no_false_alarm_and_the_slip_caught_off_the_recorded_walk(
        feed_of, default_config: HexstabConfig, robot: Robot, gait: str, cmd: Twist) -> None:
    walk, g = default_config.walk, default_config.gait
    feed = feed_of()
    feed.run(walk_stream(robot, walk, g, (Leg(0.0, cmd),), 8.0, first_gait=gait))
    r = feed.result()
    assert (r["episodes"], r["recover"], r["faults"]) == (0, 0, 0), r
    feed = feed_of()
    onset = None
    for s in walk_stream(robot, walk, g, (Leg(0.0, cmd),), 6.0, first_gait=gait,
                         slip=Slip(1, 3.0)):
        before = feed.stab.log.counts["detected"]
        feed.sample(s)
        onset = s.t if onset is None and s.slipping else onset
        if feed.stab.log.counts["detected"] > before:
            break
    assert onset is not None and feed.stab.log.counts["detected"] == 1
    assert s.t >= onset and s.slid <= 0.03  # caught within 30 mm of sliding


def test_without_motion_relative_the_turn_raises_false_alarms(
        feed_of, default_config: HexstabConfig, robot: Robot) -> None:
    """The paper's fixed cuboids (``motion_relative = false``) on a turn: the gap closed."""
    config = replace(default_config, runtime=replace(default_config.runtime,
                                                     motion_relative=False))
    feed = feed_of(config)
    cmd = Twist(0.048, 0.0, math.radians(30.0))
    feed.run(walk_stream(robot, default_config.walk, default_config.gait, (Leg(0.0, cmd),),
                         4.0, first_gait="tripod"))
    assert feed.result()["episodes"] > 0


def test_the_course_walks_without_a_false_decision(
        feed_of, default_config: HexstabConfig, robot: Robot) -> None:
    """Turns, spot turns, sideways, backwards, speed changes, stops and gait switches."""
    env = Envelope.of(default_config.walk, default_config.gait)
    schedule = course_schedule(env, default_config.gait, default_config.walk.gaits, repeats=1)
    feed = feed_of()
    seconds = max(leg.t for leg in schedule) + 3.0
    feed.run(walk_stream(robot, default_config.walk, default_config.gait, schedule, seconds,
                         first_gait="tripod"))
    r = feed.result()
    assert (r["episodes"], r["recover"], r["faults"]) == (0, 0, 0), r


@pytest.mark.skipif(not numba_available(), reason="numba is not installed (the extra fast)")
def test_the_compiled_step_gives_the_references_bits(default_config: HexstabConfig,
                                                     robot: Robot) -> None:
    """The compiled motion step (hexrun.kernels.motion) against the plain-float reference,
    on noisy turning, ripple and wave walks: the same feet, heights, twist and widening."""
    centres = np.array(robot.tips_nominal_in_body, dtype=float)
    reach = np.full((robot.model.n_legs, 2), 0.01)
    ref = MotionEstimate(centres, reach, 0.75, TOL, 2 * TOL)
    com = MotionEstimate(centres, reach, 0.75, TOL, 2 * TOL, compiled=True)
    rng = np.random.default_rng(1)
    for gait, cmd in (("tripod", Twist(0.05, 0.02, 0.4)), ("wave", Twist(-0.04, 0.03, -0.3)),
                      ("ripple", Twist(0.08, 0.0, 0.1))):
        for k, (t, tips, _) in enumerate(_engine_tips(default_config, robot, gait, cmd, 6.0)):
            noisy = tips + rng.normal(0.0, 0.001, tips.shape)
            roll, pitch = rng.normal(0.0, 0.005, 2)
            ref.update(t, noisy, roll, pitch)
            com.update(t, noisy, roll, pitch)
            np.testing.assert_array_equal(ref.contacts.down, com.contacts.down)
            np.testing.assert_array_equal(ref.contacts.low, com.contacts.low)
            np.testing.assert_array_equal(ref.contacts.height, com.contacts.height)
            np.testing.assert_array_equal(ref.twist, com.twist)
            np.testing.assert_array_equal(ref.widening(), com.widening())
            assert (ref.known, ref.stance_s) == (com.known, com.stance_s), k
        kept = com.widening().copy()
        ref.reset(keep_allowance=True)  # a recovery: the gait resumes where it paused
        com.reset(keep_allowance=True)
        np.testing.assert_array_equal(com.widening(), kept)
        np.testing.assert_array_equal(ref.widening(), kept)
    ref.reset()
    com.reset()
    assert not com.known and not com.widening().any() and not ref.widening().any()

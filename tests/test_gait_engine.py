"""The gait engine (hexgait.engine): stance feet rigid on the ground under any command, swing
feet landing on the footholds, OpenSHC's duty factors and leg orders, a smooth command, gait
switches and stops without a jump, on the default robot and on generated hexapods."""

from __future__ import annotations

import math
from dataclasses import astuple, replace
from pathlib import Path

import numpy as np
import pytest

from hexgait import TripodGait
from hexgait.command import Envelope, Twist, apply_motion, invert_motion, rigid_motion
from hexgait.engine import GaitEngine, WalkState
from hexgait.gaits import gait_pattern, ring_order
from hexrun.config import GAIT_NAMES, HexstabConfig, WalkConfig, load_config
from hexrun.errors import ConfigError, CycleError
from hexrun.model.robot import Robot, build_robot
from hexsim.synthetic.robots import NUMBERED_LEGS, HexapodSpec

DT = 1 / 35  # the joint rate


def _random_walk(eng: GaitEngine, seconds: float, seed: int, *, switch: bool = True):
    """Step ``eng`` at the joint rate under random smooth commands within the envelope,
    with gait switches and a stop; yields after every step."""
    rng = np.random.default_rng(seed)
    corners = list(eng.envelope.corners().values())
    names = list(eng.patterns)
    for k in range(int(seconds / DT)):
        if k % 70 == 0:  # a new target every 2 s
            r = rng.uniform()
            eng.set_command(Twist() if r < 0.1 else corners[rng.integers(len(corners))]
                            if r < 0.4 else Twist(*(rng.uniform(-1, 1, 3)
                                                    * (0.12, 0.08, 0.5))))
        if switch and k % 123 == 60:
            eng.switch_gait(names[rng.integers(len(names))])
        before = (eng.tips_in_body().copy(), eng.in_stance().copy(), eng.pose,
                  eng.feet_xy_in_world.copy())
        eng.step(DT)
        yield before


def test_the_straight_command_reproduces_the_recorded_tripod_cycle(
        default_config: HexstabConfig, robot: Robot) -> None:
    tripod = TripodGait(robot, default_config.gait)
    eng = GaitEngine.walking(robot, default_config.walk, default_config.gait,
                             Twist(tripod.body_speed, 0.0, 0.0), 0.0, "tripod")
    q = None
    for _ in range(200):
        phase = tripod.phase_at(eng.t)
        np.testing.assert_allclose(eng.tips_in_body(), tripod.tips_in_body(phase), atol=1e-12)
        if min(abs(phase - b) for b in (0.0, 0.5, 1.0)) > 1e-6:  # events snap within 1 ns
            np.testing.assert_array_equal(eng.in_stance(), tripod.in_stance(phase)[0])
        q = eng.q(q)
        np.testing.assert_allclose(q, tripod.q(phase), atol=1e-9)
        eng.step(DT)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_stance_feet_move_in_b_exactly_by_the_inverse_body_motion(
        default_config: HexstabConfig, robot: Robot, seed: int) -> None:
    eng = GaitEngine(robot, default_config.walk, default_config.gait)
    checked = 0
    for tips0, stance0, _, world0 in _random_walk(eng, 40.0, seed):
        both = stance0 & eng.in_stance() & (eng.t_touch < eng.t - DT)  # down all the step
        motion = rigid_motion(eng.command, DT)
        expected = apply_motion(invert_motion(motion), tips0[both, :2])
        np.testing.assert_allclose(eng.tips_in_body()[both, :2], expected, atol=1e-12)
        np.testing.assert_array_equal(eng.feet_xy_in_world[both], world0[both])
        np.testing.assert_allclose(eng.tips_in_body()[both, 2],
                                   robot.tips_nominal_in_body[both, 2], atol=0)
        tips = eng.tips_in_body()[eng.in_stance()]
        d_now = np.linalg.norm(tips[:, None] - tips[None], axis=-1)
        world = eng.tips_in_world()[eng.in_stance()]
        np.testing.assert_allclose(np.linalg.norm(world[:, None] - world[None], axis=-1),
                                   d_now, atol=1e-12)
        checked += int(both.sum())
    assert checked > 2000


@pytest.mark.parametrize("name", GAIT_NAMES)
def test_a_steady_walk_lands_on_the_footholds_and_centres_each_stance(
        default_config: HexstabConfig, robot: Robot, name: str) -> None:
    cmd = Twist(0.05, 0.03, math.radians(12.0))
    eng = GaitEngine.walking(robot, default_config.walk, default_config.gait, cmd, 0.0, name)
    stance_s = eng.envelope.stance_s
    foothold = eng.footholds_in_body()
    nominal = robot.tips_nominal_in_body[:, :2]
    stances = []
    for _ in range(int(3 * eng.period() / DT)):
        down = eng.in_stance().copy()
        t_touch = eng.t_touch.copy()
        eng.step(DT)
        for i in np.flatnonzero(eng.in_stance()):
            since = eng.t - eng.t_touch[i]
            back = apply_motion(rigid_motion(cmd, since), eng.tips_in_body()[i, :2])
            np.testing.assert_allclose(back, foothold[i], atol=1e-12)  # landed on it
        for i in np.flatnonzero(down & ~eng.in_stance()):  # lifted off in this step
            stances.append(eng.t_lift[i] - t_touch[i])
            mid = apply_motion(invert_motion(rigid_motion(cmd, stance_s / 2)), foothold[i])
            np.testing.assert_allclose(mid, nominal[i], atol=1e-12)
    assert len(stances) >= 6
    np.testing.assert_allclose(stances, stance_s, atol=1e-9)


@pytest.mark.parametrize("name", GAIT_NAMES)
def test_duty_factors_and_lift_order_are_openshcs(default_config: HexstabConfig,
                                                  robot: Robot, name: str) -> None:
    duty = {"tripod": 1 / 2, "ripple": 2 / 3, "wave": 5 / 6}[name]
    # OpenSHC's step orders (config/gait.yaml), as positions clockwise from the front right
    ring_lifts = {"tripod": [{0, 2, 4}, {1, 3, 5}], "ripple": [0, 3, 1, 5, 2, 4],
                  "wave": [0, 3, 4, 5, 2, 1]}[name]
    ring = ring_order(robot.tips_nominal_in_body)
    eng = GaitEngine.walking(robot, default_config.walk, default_config.gait,
                             Twist(0.05, 0, 0), 0.0, name)
    assert eng.gait.duty == pytest.approx(duty)
    P = eng.period()
    assert pytest.approx(eng.envelope.stance_s / duty) == P
    n = round(4 * P / 1e-3)
    down = np.zeros(6)
    lifts: list[tuple[float, int]] = []
    for _ in range(n):
        was = eng.in_stance().copy()
        eng.step(1e-3)
        down += eng.in_stance()
        lifts += [(float(eng.t_lift[i]), i) for i in np.flatnonzero(was & ~eng.in_stance())]
    np.testing.assert_allclose(down / n, duty, atol=2e-3)
    order = [ring.index(i) for _, i in sorted(lifts)]
    if name == "tripod":
        groups = [set(order[k:k + 3]) for k in range(0, 6, 3)]
        assert groups[0] in ring_lifts and groups[1] in ring_lifts and groups[0] != groups[1]
    else:
        start = order.index(0)
        assert (order[start:] + order[:start])[:6] == ring_lifts
        lift_times = sorted(t for t, _ in lifts)
        np.testing.assert_allclose(np.diff(lift_times[:6]), P / 6, atol=2e-3)


def test_the_command_is_rate_limited_and_stays_in_the_envelope(
        default_config: HexstabConfig, robot: Robot) -> None:
    eng = GaitEngine(robot, default_config.walk, default_config.gait)
    env = eng.envelope
    prev = eng.command
    for _ in _random_walk(eng, 30.0, 5):
        c = eng.command
        assert math.hypot(c.vx - prev.vx, c.vy - prev.vy) <= env.linear_accel * DT + 1e-12
        assert abs(c.wz - prev.wz) <= env.yaw_accel * DT + 1e-12
        assert env.norm(c) <= 1 + 1e-9
        prev = c


def test_the_default_envelope_is_derived_from_the_cycle(default_config: HexstabConfig) -> None:
    env = Envelope.of(WalkConfig(), default_config.gait)
    stated = Envelope.of(default_config.walk, default_config.gait)  # the default TOML's
    assert astuple(stated) == pytest.approx(astuple(env), rel=1e-3)
    g = default_config.gait
    speed = 2 * g.step_length / g.period
    assert (env.forward, env.backward, env.sideways) == pytest.approx((1.5 * speed,
                                                                       1.5 * speed, speed))
    assert env.yaw_rate == pytest.approx(math.radians(30))
    assert env.stance_s == pytest.approx(g.period / 2)
    assert env.clamp(Twist(1.0, 0, 0)) == pytest.approx(Twist(env.forward, 0, 0))
    assert len(env.corners()) == 18 and all(env.norm(c) == pytest.approx(1)
                                            for c in env.corners().values())


def test_switches_and_stops_are_continuous(default_config: HexstabConfig,
                                           robot: Robot) -> None:
    eng = GaitEngine(robot, default_config.walk, default_config.gait)
    eng.set_command(Twist(0.1, 0.0, 0.2))
    seen = set()
    swing_s = {n: p.swing_fraction * eng.period(p) for n, p in eng.patterns.items()}
    dt = 2e-3
    # a swing foot moves at most 1.875 (min-jerk peak) x (stride + lift) / swing time, and a
    # (re)start's first swing takes at least half a swing
    bound = 1.9 * (0.2 + eng.lift_height) / (min(swing_s.values()) / 2) * dt
    for k in range(int(30 / dt)):
        if k % 1500 == 700:
            eng.switch_gait(GAIT_NAMES[(k // 1500) % 3])
        before = eng.tips_in_body().copy()
        state = eng.state
        eng.step(dt)
        seen.add((state, eng.state))
        jump = np.linalg.norm(eng.tips_in_body() - before, axis=1).max()
        assert jump < bound, (k, state, eng.state, jump)
        assert ((eng.t_touch - eng.t_lift)[eng.swinging] <= max(swing_s.values()) + 1e-9).all()
    assert (WalkState.SWITCHING, WalkState.WALKING) in seen
    eng.set_command(Twist())
    for _ in range(int(8 / DT)):
        eng.step(DT)
    assert eng.state is WalkState.STOPPED
    np.testing.assert_allclose(eng.tips_in_body(), robot.tips_nominal_in_body, atol=1e-9)
    t, pose = eng.t, eng.pose
    eng.step(1.0)
    assert eng.t == pytest.approx(t + 1.0) and eng.pose == pose
    eng.set_command(Twist(0.0, 0.0, -0.3))  # and on again, on the spot
    for _ in range(int(5 / DT)):
        eng.step(DT)
    assert eng.state is WalkState.WALKING and eng.pose[2] < pose[2] - 0.3


def test_a_gait_not_configured_or_out_of_reach_raises(default_config: HexstabConfig,
                                                      robot: Robot) -> None:
    walk = replace(default_config.walk, gaits=("wave",))
    eng = GaitEngine(robot, walk, default_config.gait)
    with pytest.raises(ConfigError, match="ripple"):
        eng.switch_gait("ripple")
    far = replace(default_config.walk, stance_s=20.0)  # strides of metres
    eng = GaitEngine.walking(robot, far, default_config.gait, Twist(0.1, 0, 0))
    with pytest.raises(CycleError, match="not admissible"):
        for _ in range(100):
            eng.q()
            eng.step(DT)


SPECS = {"hexa60": HexapodSpec(),
         "hexa0": HexapodSpec(name="hexa0", first_mount_deg=0.0, legs=NUMBERED_LEGS,
                              joint_names=("{leg}_j1", "{leg}_j2", "{leg}_j3")),
         "mirrored": HexapodSpec().mirrored()}


@pytest.mark.parametrize("spec", SPECS)
def test_any_hexapod_walks_every_gait_rigidly(tmp_path: Path, spec: str) -> None:
    config = load_config(SPECS[spec].write(tmp_path))
    robot = build_robot(config)
    ring = ring_order(robot.tips_nominal_in_body)
    az = np.degrees(np.arctan2(robot.tips_nominal_in_body[ring, 1],
                               robot.tips_nominal_in_body[ring, 0]))
    assert np.all(np.diff(np.unwrap(az, period=360)) < 0)  # clockwise
    for name in GAIT_NAMES:
        p = gait_pattern(name, robot.tips_nominal_in_body)
        assert sorted(np.round(p.swing_start * 12).astype(int) % 12)[0] == 0
    eng = GaitEngine(robot, config.walk, config.gait)
    q = None
    for tips0, stance0, _, world0 in _random_walk(eng, 20.0, 3):
        both = stance0 & eng.in_stance() & (eng.t_touch < eng.t - DT)
        np.testing.assert_array_equal(eng.feet_xy_in_world[both], world0[both])
        expected = apply_motion(invert_motion(rigid_motion(eng.command, DT)),
                                tips0[both, :2])
        np.testing.assert_allclose(eng.tips_in_body()[both, :2], expected, atol=1e-12)
        q = eng.q(q)


def test_a_robot_the_gaits_do_not_fit_is_refused() -> None:
    tips = np.array([[1.0, 0.5, -1], [1.0, -0.5, -1], [-1.0, 0.5, -1], [-1.0, -0.5, -1]])
    with pytest.raises(ConfigError, match="6 legs"):
        gait_pattern("tripod", tips)
    with pytest.raises(ConfigError, match="one of"):
        gait_pattern("amble", np.zeros((6, 3)))

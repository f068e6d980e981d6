"""The tracker's limits learnt from the robot's own walking (``track_limits = "learnt"``,
hexrun.detect.limits): the limits are the rule's quantile x margin of the judged samples,
they grow with the sensors' noise, the learnt tracker judges afterwards exactly as a fixed
one with those limits, the fixed mode judges by its limits alone, a slip after the learning
is flagged (by 30 mm at the modelled noise; at three times it, before its 60 mm are slid)
with no false detection before it, both kernel paths decide alike, the Stabiliser learns
when configured, and bad values are one ConfigError line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hexgait.command import Twist
from hexrun.artefact.reader import load
from hexrun.config import HexstabConfig, RuntimeConfig
from hexrun.config.runtime import LEARN_CEILING, LEARN_FLOOR, runtime_from_dict
from hexrun.cycle import cycle_sample_dt
from hexrun.detect.limits import LearnRule
from hexrun.detect.motion import motion_of_cycle
from hexrun.detect.tracker import CycleTracker
from hexrun.errors import ConfigError
from hexrun.model.robot import Robot
from hexrun.stabiliser import Stabiliser
from hexsim.synthetic.walk_streams import Leg, Slip, walk_stream

TRAVEL, SPEED = 0.020, 0.250  # the default robot's fixed limits [m], [m/s]
RULE = LearnRule(cycles=8, quantile=0.999, margin=1.5)  # 12 s of the default cycle


def _tracker(cache, learn: LearnRule | None, kernels: str = "numpy",
             travel: float = TRAVEL, speed: float = SPEED):
    """A tracker wired as the Stabiliser wires it (the motion estimate's height contacts)."""
    dt = cycle_sample_dt(cache.cycle_time, cache.cycle_period)
    tr = CycleTracker(cache.model, cache.cycle_q, travel_limit=travel, speed_limit=speed,
                      rate_samples=3, arm_samples=5, contact_tol=cache.cmap.support.contact_tol,
                      sample_dt=dt, kernels=kernels, learn=learn)
    motion = motion_of_cycle(tr.schedule, cache.cmap.constraints.centres_in_local,
                             dt * len(cache.cycle_q))
    tr.contacts = motion.contacts
    return tr, motion


def _noisy(config: HexstabConfig, robot: Robot, default_world, seconds: float, noise: float,
           seed: int, slip: Slip | None = None, command: Twist | None = None):
    """(t, q, tips, slid, slipping) of a kinematic walk's joints with ``noise`` x the
    modelled encoder noise (Gaussian, then quantised)."""
    s_cfg = default_world.sensors
    rng = np.random.default_rng(seed)
    v = 2.0 * config.gait.step_length / config.gait.period
    schedule = (Leg(0.0, command or Twist(v, 0.0, 0.0)),)
    for s in walk_stream(robot, config.walk, config.gait, schedule, seconds, slip=slip):
        if s.stream != "joints":
            continue
        q = np.asarray(s.value) + rng.normal(0.0, s_cfg.joint_noise * noise, len(s.value))
        q = np.round(q / s_cfg.joint_resolution) * s_cfg.joint_resolution
        yield s.t, q, robot.model.tips_single(q), s.slid, s.slipping


def _feed(pairs, t, tips, q):
    """One sample into every (tracker, motion) of ``pairs``; their verdicts."""
    out = []
    for tr, motion in pairs:
        motion.update(t, tips)
        out.append(tr.update(t, q, tips))
    return out


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path):
    return load(runtime_artefact)


def test_learning_sets_the_limits_from_the_judged_samples_and_they_follow_the_noise(
        cache, default_config: HexstabConfig, robot: Robot, default_world) -> None:
    learnt_at = {}
    for noise in (1.0, 3.0):
        learner = _tracker(cache, RULE)
        probe = _tracker(cache, None, travel=math.inf, speed=math.inf)  # records, never flags
        travel, speed, done = [], [], None
        for t, q, tips, _, _ in _noisy(default_config, robot, default_world, 16.0, noise, 5):
            was_learning = learner[0].learning
            v_learn, v_probe = _feed((learner, probe), t, tips, q)
            assert not v_learn.slipping and v_learn.learning == was_learning
            if was_learning and v_probe.armed and probe[0].pairs.judging():
                travel.append(float(v_probe.travel.max()))
                speed.append(float(v_probe.speed.max()))
            if was_learning and not learner[0].learning:
                done = t
        assert done is not None and 12.0 <= done < 13.0, done  # 8 cycles of 1.5 s, judged
        want = [min(max(float(np.quantile(x, RULE.quantile)) * RULE.margin, LEARN_FLOOR * f),
                    LEARN_CEILING * f) for x, f in ((travel, TRAVEL), (speed, SPEED))]
        got = learner[0].limits
        assert (got.travel, got.speed) == pytest.approx(want, rel=1e-12)
        assert learner[0].learner.samples == 0 and len(travel) > 300
        learnt_at[noise] = got
    assert learnt_at[3.0].travel > 1.3 * learnt_at[1.0].travel  # noisier sensors, wider
    assert learnt_at[3.0].speed > 1.3 * learnt_at[1.0].speed
    assert learnt_at[3.0].speed > SPEED  # above today's fixed limit, which x3 noise crosses


def test_after_learning_it_judges_as_fixed_limits_would_and_fixed_judges_by_its_limits(
        cache, default_config: HexstabConfig, robot: Robot, default_world) -> None:
    learner = _tracker(cache, RULE)
    fixed = _tracker(cache, None)
    samples = list(_noisy(default_config, robot, default_world, 24.0, 3.0, 6))
    flagged = 0
    for t, q, tips, _, _ in samples:
        v_learn, v_fixed = _feed((learner, fixed), t, tips, q)
        # the fixed mode: armed, and over one of its limits (today's rule)
        over = v_fixed.travel.max() > TRAVEL or v_fixed.speed.max() > SPEED
        assert v_fixed.slipping == (v_fixed.armed and over) and not v_fixed.learning
        flagged += v_fixed.slipping
        assert v_learn.travel.tobytes() == v_fixed.travel.tobytes()  # the same pairs
    assert flagged > 0  # x3 noise crosses today's fixed limits
    lim = learner[0].limits
    again = _tracker(cache, RULE)
    as_fixed = _tracker(cache, None, travel=lim.travel, speed=lim.speed)
    for t, q, tips, _, _ in samples:
        v_learn, v_fixed = _feed((again, as_fixed), t, tips, q)
        if not v_learn.learning:
            assert (v_learn.slipping, v_learn.legs) == (v_fixed.slipping, v_fixed.legs), t
        else:
            assert not v_learn.slipping


@pytest.mark.parametrize(("leg", "noise", "by"), [(0, 1.0, 0.030), (4, 1.0, 0.030),
                                                (0, 3.0, 0.059), (4, 3.0, 0.059)])
def test_a_slip_after_learning_is_flagged_without_a_false_detection_before_it(
        cache, default_config: HexstabConfig, robot: Robot, default_world, leg: int,
        noise: float, by: float) -> None:
    tr = _tracker(cache, RULE)
    slip = Slip(leg, 15.0, direction=0.5 * leg)
    flagged_at = None
    for t, q, tips, slid, slipping in _noisy(default_config, robot, default_world, 19.0,
                                             noise, 7 + leg, slip):
        (v,) = _feed((tr,), t, tips, q)
        if v.slipping:
            assert slipping, f"a false detection at {t:.2f} s"
            flagged_at = slid
            break
    assert not tr[0].learning
    assert flagged_at is not None and flagged_at <= by, flagged_at


def test_both_kernel_paths_decide_alike_while_and_after_learning(
        cache, default_config: HexstabConfig, robot: Robot, default_world) -> None:
    pytest.importorskip("numba", reason="the compiled kernels need numba")
    numpy_path, compiled = _tracker(cache, RULE), _tracker(cache, RULE, kernels="compiled")
    slip = Slip(1, 15.0)
    for t, q, tips, _, _ in _noisy(default_config, robot, default_world, 18.0, 3.0, 8, slip):
        a, b = _feed((numpy_path, compiled), t, tips, q)
        assert (a.slipping, a.legs, a.learning) == (b.slipping, b.legs, b.learning), t
    assert numpy_path[0].limits == compiled[0].limits and not compiled[0].learning


def test_the_stabiliser_learns_when_configured_and_logs_the_limits(
        cache, default_config: HexstabConfig, robot: Robot, default_world) -> None:
    fixed = Stabiliser(cache, RuntimeConfig())
    assert fixed._tracker.learner is None and fixed._tracker.limits.travel == pytest.approx(
        fixed.config.track_travel)
    cfg = RuntimeConfig(track_limits="learnt", track_learn_cycles=4)
    stab = Stabiliser(cache, cfg)
    assert stab._tracker.learning
    for t, q, _, _, _ in _noisy(default_config, robot, default_world, 8.0, 1.0, 9):
        stab.on_imu(t, (1.0, 0.0, 0.0, 0.0))
        stab.on_joints(t, q)
    (event,) = stab.log.of("limits_learnt")
    lim = stab._tracker.limits
    assert event["travel_mm"] == pytest.approx(lim.travel * 1e3) and event["walked_s"] >= 6.0


@pytest.mark.parametrize(("key", "value", "says"), [
    ("track_limits", "adaptive", "fixed, learnt"),
    ("track_learn_cycles", 0, "track_learn_cycles"),
    ("track_learn_quantile", 1.5, "track_learn_quantile"),
    ("track_learn_quantile", 0.0, "track_learn_quantile"),
    ("track_learn_margin", 0.5, "track_learn_margin"),
    ("track_learn_margin", "wide", "track_learn_margin"),
])
def test_bad_learning_values_are_one_config_error_line(key: str, value: object,
                                                       says: str) -> None:
    with pytest.raises(ConfigError) as err:
        runtime_from_dict({"track_limits": "learnt", key: value})
    text = str(err.value)
    assert "\n" not in text.strip() and says in text and f"runtime.{key}" in text, text


def test_a_rule_out_of_range_in_code_is_a_config_error() -> None:
    for args in ((0, 0.99, 1.5), (10, 0, 1.5), (10, 0.99, 0.9)):
        with pytest.raises(ConfigError, match="track_learn"):
            LearnRule(*args)

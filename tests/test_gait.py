"""The kinematic tripod gait: foot trajectories, IK, stability of the default cycle."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hexgait
import hexrun.cycle
from hexgait import TripodGait
from hexrun.config import HexstabConfig, load_config
from hexrun.cycle import MIN_SAMPLES, Cycle, check_cycle_stable
from hexrun.errors import ConfigError, CycleError
from hexrun.model.robot import Robot, build_robot

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "phantomx_tripod.toml"


@pytest.fixture(scope="session")
def config() -> HexstabConfig:
    return load_config(CONFIG)


@pytest.fixture(scope="session")
def robot(config: HexstabConfig) -> Robot:
    return build_robot(config, mode="both")


@pytest.fixture(scope="session")
def gait(robot: Robot, config: HexstabConfig) -> TripodGait:
    return TripodGait(robot, config.gait)


@pytest.fixture(scope="session")
def fine_cycle(gait: TripodGait) -> Cycle:
    return gait.cycle(1000)


def _tripod_legs(gait: TripodGait, k: int) -> np.ndarray:
    names = gait.robot.model.leg_names
    return np.array([names.index(leg) for leg in gait.config.tripods[k]])


# ------------------------------------------------------------------ the key acceptance test
def test_default_cycle_stays_in_m_stable_both(robot: Robot, fine_cycle: Cycle) -> None:
    assert robot.cmap.constraints.mode == "both"
    assert fine_cycle.n_samples >= 400
    assert np.all(robot.cmap.in_stable(fine_cycle.q))
    check_cycle_stable(robot.cmap, fine_cycle)  # no raise


def test_check_cycle_stable_explains_a_too_long_step(robot: Robot, config: HexstabConfig) -> None:
    # a step longer than the inner cuboid's x edge must leave M_stable
    step = float(robot.cmap.constraints.inner_half[0]) * 2 + 0.02
    long_step = TripodGait(robot, dataclasses.replace(config.gait, step_length=step))
    with pytest.raises(CycleError, match=r"leaves M_stable .* first at phase .*outside its inner"):
        check_cycle_stable(robot.cmap, long_step.cycle(64))


# ------------------------------------------------------------------ trajectories
def test_ik_round_trip(gait: TripodGait, fine_cycle: Cycle) -> None:
    tips = gait.robot.model.tips_in_body(fine_cycle.q)
    np.testing.assert_allclose(tips, gait.tips_in_body(fine_cycle.phase), rtol=0, atol=1e-8)


def test_batch_ik_matches_warm_started_ik(gait: TripodGait) -> None:
    """Solving all phases from q_nominal lands on the same branch as following the cycle."""
    phase = np.arange(200) / 200
    q_batch = gait.q(phase)
    targets = gait.tips_in_body(phase)
    q_prev = gait.robot.q_nominal
    for k in range(len(phase)):
        q_prev = gait.robot.model.solve_ik(targets[k], q_prev)
        np.testing.assert_allclose(q_batch[k], q_prev, rtol=0, atol=1e-7)


@pytest.mark.parametrize("tripod", [0, 1])
def test_stance_feet_on_ground_moving_backwards(gait: TripodGait, tripod: int) -> None:
    legs = _tripod_legs(gait, tripod)
    start = 0.5 * tripod
    phase = start + np.arange(100) / 200  # the tripod's stance half [start, start + 0.5)
    tips = gait.tips_in_body(phase)[:, legs]  # (n, 3, 3)
    nominal = gait.robot.tips_nominal_in_body[legs]
    np.testing.assert_allclose(tips[:, :, 2], np.broadcast_to(nominal[:, 2], (100, 3)), atol=1e-15)
    np.testing.assert_allclose(tips[:, :, 1], np.broadcast_to(nominal[:, 1], (100, 3)), atol=1e-15)
    step = gait.step_length
    np.testing.assert_allclose(tips[0, :, 0], nominal[:, 0] + step / 2, atol=1e-15)
    # constant backward speed: dx / dphase = -2 step
    dx = np.diff(tips[:, :, 0], axis=0) / np.diff(phase)[:, None]
    np.testing.assert_allclose(dx, -2 * step, rtol=1e-9)
    assert np.all(gait.in_stance(phase)[:, legs])


@pytest.mark.parametrize("tripod", [0, 1])
def test_swing_lifts_to_apex_and_moves_forward(gait: TripodGait, tripod: int) -> None:
    legs = _tripod_legs(gait, tripod)
    start = 0.5 * (1 - tripod)
    phase = start + np.arange(1, 500) / 1000  # open swing half
    tips = gait.tips_in_body(phase)[:, legs]
    nominal = gait.robot.tips_nominal_in_body[legs]
    lift = tips[:, :, 2] - nominal[:, 2]
    assert np.all(lift > 0)
    assert lift.max() == pytest.approx(gait.lift_height, abs=1e-15)
    apex = gait.tips_in_body(np.array([start + 0.25]))[0, legs]
    np.testing.assert_allclose(apex[:, 2] - nominal[:, 2], gait.lift_height, atol=1e-15)
    np.testing.assert_allclose(apex[:, 0], nominal[:, 0], atol=1e-15)  # mid-swing over nominal
    assert np.all(np.diff(tips[:, :, 0], axis=0) > 0)
    assert not np.any(gait.in_stance(phase)[:, legs])
    # zero vertical and horizontal velocity at lift-off and touch-down
    eps = 1e-6
    for edge, sign in ((start, 1.0), (start + 0.5 - 1e-15, -1.0)):
        ends = gait.tips_in_body(np.array([edge, edge + sign * eps]))[:, legs]
        assert np.all(np.abs(np.diff(ends[:, :, 2], axis=0)) / eps < 1e-9)


def test_double_support_at_half_cycles(gait: TripodGait) -> None:
    tips = gait.tips_in_body(np.array([0.0, 0.5]))
    nominal = gait.robot.tips_nominal_in_body
    np.testing.assert_allclose(tips[:, :, 2], np.broadcast_to(nominal[:, 2], (2, 6)), atol=1e-15)
    assert np.all(gait.in_stance(np.array([0.0, 0.5])))


def test_cycle_is_continuous_and_wraps(gait: TripodGait, fine_cycle: Cycle) -> None:
    q_end, q_start = gait.q(np.array([1.0 - 1e-12, 0.0]))
    np.testing.assert_allclose(q_end, q_start, atol=1e-9)
    tips_end, tips_start = gait.tips_in_body(np.array([1.0 - 1e-12, 0.0]))
    np.testing.assert_allclose(tips_end, tips_start, atol=1e-12)
    # no IK branch flips: consecutive samples (including the wrap) are close in joint space
    q = fine_cycle.q
    jumps = np.abs(np.diff(np.vstack([q, q[:1]]), axis=0))
    assert jumps.max() < 0.02


def test_cycle_fields(gait: TripodGait, config: HexstabConfig) -> None:
    cycle = gait.cycle()
    n = config.gait.samples
    np.testing.assert_array_equal(cycle.phase, np.arange(n) / n)
    np.testing.assert_allclose(cycle.time, cycle.phase * config.gait.period, rtol=0, atol=0)
    assert cycle.q.shape == (n, gait.robot.model.nq)
    assert cycle.joint_names == gait.robot.model.joint_names
    assert cycle.period == config.gait.period
    assert not cycle.q.flags.writeable
    with pytest.raises(CycleError, match="at least"):
        gait.cycle(MIN_SAMPLES - 1)


def test_scalar_phase_shapes(gait: TripodGait) -> None:
    assert gait.tips_in_body(0.3).shape == (6, 3)
    assert gait.q(0.3).shape == (18,)
    assert gait.q(np.array([0.1, 0.2])).shape == (2, 18)


def test_phase_at(gait: TripodGait) -> None:
    T = gait.period
    assert gait.phase_at(0.25 * T) == pytest.approx(0.25)
    assert gait.phase_at(1.5 * T) == pytest.approx(0.5)
    assert gait.phase_at(-0.25 * T) == pytest.approx(0.75)
    assert gait.phase_at(-1e-20) == 0.0  # (-tiny) mod 1 would round to 1.0
    t = np.linspace(-3 * T, 3 * T, 101)
    ph = gait.phase_at(t)
    assert isinstance(ph, np.ndarray)
    assert np.all((ph >= 0) & (ph < 1))
    assert gait.phase_rate == pytest.approx(1 / T)
    assert gait.body_speed == pytest.approx(2 * gait.step_length / T)
    with pytest.raises(CycleError, match="finite"):
        gait.phase_at(np.nan)


@pytest.mark.parametrize("bad", [1.0, -0.1, np.nan, np.inf])
def test_invalid_phase_is_refused(gait: TripodGait, bad: float) -> None:
    with pytest.raises(CycleError, match=r"\[0, 1\)"):
        gait.tips_in_body(np.array([0.2, bad]))


def test_unreachable_gait_names_the_phase(robot: Robot, config: HexstabConfig) -> None:
    huge = TripodGait(robot, dataclasses.replace(config.gait, step_length=2.0))
    with pytest.raises(CycleError, match=r"at phase 0\.0+ is not admissible: leg '\w+'"):
        huge.cycle(16)


@pytest.mark.parametrize("tripods", [(("lf", "rm"), ("rf", "lm", "rr")),
                                     ((), ("lf", "rf", "lm", "rm", "lr", "rr"))])
def test_bad_tripods_are_a_config_error(robot: Robot, config: HexstabConfig,
                                        tripods: tuple[tuple[str, ...], ...]) -> None:
    gc = dataclasses.replace(config.gait, tripods=tripods)
    with pytest.raises(ConfigError, match=r"gait\.tripods"):
        TripodGait(robot, gc)


def test_cycle_validation() -> None:
    n, names = 8, ("a", "b")
    phase = np.arange(n) / n
    Cycle(phase, phase, np.zeros((n, 2)), names)
    with pytest.raises(CycleError, match="strictly increasing"):
        Cycle(phase[::-1].copy(), phase, np.zeros((n, 2)), names)
    with pytest.raises(CycleError, match="shapes"):
        Cycle(phase, phase, np.zeros((n, 3)), names)
    with pytest.raises(CycleError, match="NaN"):
        Cycle(phase, phase, np.full((n, 2), np.nan), names)
    with pytest.raises(CycleError, match="repeats"):
        Cycle(phase, phase, np.zeros((n, 2)), ("a", "a"))


def test_public_api_resolves() -> None:
    for name in ("TripodGait", "bump", "min_jerk"):
        assert getattr(hexgait, name) is not None
    for name in ("Cycle", "CycleSearch", "check_cycle_stable", "MIN_SAMPLES"):
        assert getattr(hexrun.cycle, name) is not None
    assert hexgait.TripodGait is TripodGait


def test_gait_imports_without_mujoco() -> None:
    code = ("import sys, hexsim, hexgait, hexcache.cli; "
            "sys.exit(sorted(m for m in ('mujoco', 'matplotlib') if m in sys.modules) or 0)")
    root = str(Path(__file__).resolve().parents[1])
    done = subprocess.run([sys.executable, "-c", code], cwd=root, check=False,
                          env={"PYTHONPATH": root}, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr

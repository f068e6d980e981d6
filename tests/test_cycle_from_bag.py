"""``hexcache record-cycle --from-bag``: the steady cycle of a logged walk, in all formats."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from bag_helpers import FORMATS, bag_path
from typer.testing import CliRunner

from hexcache.bags.cycle import extract_cycle
from hexcache.build.cycle_file import read_cycle
from hexcache.cli import app
from hexgait import TripodGait
from hexrun.config import HexstabConfig, load_config
from hexrun.errors import CycleError
from hexrun.model.robot import Robot
from hexsim.experiment.settings import world_from_config
from hexsim.io.bag import write_run_bag
from hexsim.world.sensors import ImuSample, JointSample, SensorConfig

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "phantomx_tripod.toml"
SENSORS: SensorConfig = world_from_config(load_config(CONFIG)).sensors
"""The default robot's simulated encoders: 0.1 deg noise, 0.29 deg steps, 35 Hz."""


def logged_walk(robot: Robot, gait: TripodGait, *, stand: float, walk: float,
                start_phase: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """What the encoders log: standing at ``start_phase``, then walking [s]; noise and
    quantisation as the simulated AX-18A."""
    rng = np.random.default_rng(seed)
    t = 0.0137 + np.arange(0.0, stand + walk, 1.0 / SENSORS.joint_rate)
    phase = np.where(t < stand, start_phase, (start_phase + (t - stand) / gait.period) % 1.0)
    q = gait.q(phase) + rng.normal(0.0, SENSORS.joint_noise, (len(t), robot.model.nq))
    res = SENSORS.joint_resolution
    return t, np.round(q / res) * res


def _bag(tmp_path: Path, fmt: str, robot: Robot, t: np.ndarray, q: np.ndarray) -> Path:
    """The logged walk as hexsim's sensor samples (a level IMU at 100 Hz beside the
    encoders), written by hexsim's bag writer."""
    level = np.array([1.0, 0.0, 0.0, 0.0])
    samples: list[JointSample | ImuSample] = [
        JointSample(float(ti), float(ti), qi) for ti, qi in zip(t, q, strict=True)]
    samples += [ImuSample(float(ti), float(ti), level, 0.0, 0.0, np.zeros(3))
                for ti in np.arange(0.0, t[-1], 1.0 / SENSORS.imu_rate)]
    samples.sort(key=lambda s: s.t)
    return write_run_bag(bag_path(tmp_path, fmt, "walk"), fmt, samples,
                         robot.model.joint_names)


@pytest.mark.parametrize("fmt", FORMATS)
def test_the_cycle_of_a_logged_walk_equals_the_generated_one(
        fmt: str, robot: Robot, default_config: HexstabConfig, tmp_path: Path) -> None:
    gait = TripodGait(robot, default_config.gait)
    t, q = logged_walk(robot, gait, stand=1.2, walk=16.0, start_phase=0.37)
    bag = _bag(tmp_path, fmt, robot, t, q)
    out = tmp_path / "cycles" / "from_bag.csv"
    result = CliRunner().invoke(app, ["record-cycle", str(CONFIG), "--from-bag", str(bag),
                                      "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("recorded 400 samples, period 1.5")
    got = read_cycle(out, robot.model.joint_names)
    ref = gait.cycle(400)
    np.testing.assert_array_equal(got.phase, ref.phase)
    assert got.period == pytest.approx(gait.period, abs=1e-3)
    assert np.max(np.abs(got.q - ref.q)) <= SENSORS.joint_resolution  # within one step


@pytest.mark.parametrize(("stand", "walk", "start", "seed"), [
    (0.0, 8.0, 0.0, 1), (3.0, 12.0, 0.81, 2), (0.5, 30.0, 0.5, 3)])
def test_period_and_phase_from_any_start(stand: float, walk: float, start: float, seed: int,
                                         robot: Robot, default_config: HexstabConfig) -> None:
    gait = TripodGait(robot, default_config.gait)
    t, q = logged_walk(robot, gait, stand=stand, walk=walk, start_phase=start, seed=seed)
    cycle, fit = extract_cycle(t, q, robot.model, default_config.gait.tripods, 200)
    assert fit.period == pytest.approx(gait.period, abs=1e-3)
    assert fit.t_start >= stand - 2.0 / SENSORS.joint_rate
    assert np.max(np.abs(cycle.q - gait.cycle(200).q)) <= SENSORS.joint_resolution
    assert fit.spread < SENSORS.joint_resolution


def test_another_period_is_found(robot: Robot, default_config: HexstabConfig) -> None:
    gait = TripodGait(robot, replace(default_config.gait, period=0.9))
    t, q = logged_walk(robot, gait, stand=0.4, walk=10.0, start_phase=0.1)
    cycle, fit = extract_cycle(t, q, robot.model, default_config.gait.tripods, 100)
    assert fit.period == pytest.approx(0.9, abs=1e-3)
    assert np.max(np.abs(cycle.q - gait.cycle(100).q)) <= 2 * SENSORS.joint_resolution


@pytest.mark.parametrize(("stand", "walk", "match"), [
    (8.0, 0.0, "no repeating motion|no moving stretch"),
    (1.0, 3.2, "repeats steadily for|no repeating motion"),
    (0.0, 4.0, "repeats steadily for .* 3 are needed"),
])
def test_no_steady_walk_is_one_clear_error(stand: float, walk: float, match: str,
                                           robot: Robot, default_config: HexstabConfig
                                           ) -> None:
    gait = TripodGait(robot, default_config.gait)
    t, q = logged_walk(robot, gait, stand=stand, walk=walk, start_phase=0.2)
    with pytest.raises(CycleError, match=match):
        extract_cycle(t, q, robot.model, default_config.gait.tripods, 100)


def test_a_logged_cycle_outside_m_stable_is_refused(
        robot: Robot, default_config: HexstabConfig, tmp_path: Path) -> None:
    gait = TripodGait(robot, replace(default_config.gait, lift_height=0.08))  # > d_z / 2
    t, q = logged_walk(robot, gait, stand=0.5, walk=10.0, start_phase=0.0)
    bag = _bag(tmp_path, "mcap", robot, t, q)
    out = tmp_path / "c.csv"
    result = CliRunner().invoke(app, ["record-cycle", str(CONFIG), "--from-bag", str(bag),
                                      "--out", str(out)])
    assert result.exit_code == 1
    assert result.stderr.startswith("error: cycle leaves M_stable (mode 'both') at ")
    assert result.stderr.count("\n") == 1 and not out.exists()
    assert math.isfinite(gait.period)


def test_a_bag_without_the_joint_topic_is_one_line(robot: Robot, tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["record-cycle", str(CONFIG), "--from-bag",
                                      str(tmp_path / "none.bag"), "--out",
                                      str(tmp_path / "c.csv")])
    assert result.exit_code == 1 and "no such bag" in result.stderr
    assert result.stderr.count("\n") == 1

"""``hexcache record-cycle`` through typer's CliRunner."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import hexcache
from hexcache.build.cycle_file import read_cycle
from hexcache.cli import app
from hexrun.config import HexstabConfig, load_config
from hexrun.model.robot import Robot, build_robot

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "phantomx_tripod.toml"


@pytest.fixture(scope="session")
def robot() -> Robot:
    return build_robot(load_config(CONFIG))


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


def _config_with(tmp_path: Path, old: str, new: str) -> Path:
    """A copy of the default config with one line changed (URDF path made absolute)."""
    text = CONFIG.read_text(encoding="utf-8")
    urdf = CONFIG.parent / "phantomx_long_tibia.urdf"
    text = text.replace('urdf = "phantomx_long_tibia.urdf"', f'urdf = "{urdf.as_posix()}"')
    if old not in text:
        raise LookupError(old)
    path = tmp_path / "config.toml"
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


def test_record_cycle_writes_a_readable_stable_file(
    runner: CliRunner, robot: Robot, default_config: HexstabConfig, tmp_path: Path
) -> None:
    period = default_config.gait.period
    out = tmp_path / "out" / "cycle.csv"
    result = runner.invoke(app, ["record-cycle", str(CONFIG), "--out", str(out),
                                 "--samples", "64"])
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == f"recorded 64 samples, period {period:g} s -> {out}"
    assert result.stderr == ""
    cycle = read_cycle(out, robot.model.joint_names)
    assert cycle.n_samples == 64
    assert cycle.period == period
    np.testing.assert_array_equal(cycle.phase, np.arange(64) / 64)
    assert np.all(robot.cmap.in_stable(cycle.q))


def test_record_cycle_default_samples_from_config(
    runner: CliRunner, robot: Robot, tmp_path: Path
) -> None:
    out = tmp_path / "cycle.csv"
    result = runner.invoke(app, ["record-cycle", str(CONFIG), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert read_cycle(out, robot.model.joint_names).n_samples == load_config(CONFIG).gait.samples


def test_bad_config_path_is_one_line_and_exit_1(runner: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "cycle.csv"
    result = runner.invoke(app, ["record-cycle", str(tmp_path / "nope.toml"), "--out", str(out)])
    assert result.exit_code == 1
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("error: ")
    assert "nope.toml" in lines[0]
    assert "Traceback" not in result.output
    assert not out.exists()


def test_unstable_cycle_is_refused(runner: CliRunner, tmp_path: Path) -> None:
    config = _config_with(tmp_path, "step_length_mm = 60.0", "step_length_mm = 130.0")
    out = tmp_path / "cycle.csv"
    result = runner.invoke(app, ["record-cycle", str(config), "--out", str(out),
                                 "--samples", "32"])
    assert result.exit_code == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "leaves M_stable" in lines[0]
    assert not out.exists()


def test_too_few_samples_is_a_usage_error(runner: CliRunner, tmp_path: Path) -> None:
    result = runner.invoke(app, ["record-cycle", str(CONFIG), "--out", str(tmp_path / "c.csv"),
                                 "--samples", "3"])
    assert result.exit_code == 2


def test_help_and_version(runner: CliRunner) -> None:
    assert "record-cycle" in runner.invoke(app, ["--help"]).stdout
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.stdout.strip() == f"hexcache {hexcache.__version__}"

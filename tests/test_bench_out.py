"""The bench scripts' ``--out`` rule (bench/_common.py): a run on the default config writes to
``artifacts/bench/`` unless told otherwise; a run on another config needs ``--out``, so that
no run on a user's robot writes into the project's tree by default."""

from __future__ import annotations

from pathlib import Path

from bench_modules import bench_module
from typer.testing import CliRunner

common = bench_module("_common")


def _app(seen: list[tuple[Path, Path]]) -> object:
    app = common.bench_app("A test command.")

    @app.command()
    def main(config_path: common.ConfigArg = common.CONFIG,
             out: common.OutOption = common.OUT) -> None:
        seen.append((config_path, out))

    return app


def _other_config(tmp_path: Path) -> Path:
    other = tmp_path / "my_robot.toml"
    other.write_text(common.CONFIG.read_text(encoding="utf-8"), encoding="utf-8")
    return other


def test_another_config_needs_out_and_the_default_does_not(tmp_path: Path) -> None:
    seen: list[tuple[Path, Path]] = []
    app = _app(seen)
    other = _other_config(tmp_path)
    refused = CliRunner().invoke(app, [str(other)])
    assert refused.exit_code == 2 and not seen
    assert "--out: needed with a config other than the default (my_robot.toml)" in \
        " ".join(refused.output.split())
    assert CliRunner().invoke(app, [str(other), "--out", str(tmp_path / "r")]).exit_code == 0
    assert seen[-1] == (other, tmp_path / "r")
    assert CliRunner().invoke(app, []).exit_code == 0
    assert seen[-1] == (common.CONFIG, common.OUT)


def test_pid_tuning_on_another_config_is_refused_before_it_runs(tmp_path: Path) -> None:
    pid = bench_module("pid_tuning")
    result = CliRunner().invoke(pid.app, [str(_other_config(tmp_path))])
    assert result.exit_code == 2
    assert "needed with a config other than the default" in " ".join(result.output.split())
    assert "Traceback" not in result.output


def test_a_command_without_config_and_out_is_left_as_it_is() -> None:
    def plain(out: common.OutOption = common.OUT) -> None:
        """No config."""

    assert common.out_rule(plain) is plain

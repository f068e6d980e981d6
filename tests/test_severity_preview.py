"""``hexcache experiment --severity``: what the unstabilised event does to this robot
(:mod:`hexsim.experiment.run.severity`), printed before anything else."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from hexcache.cli import app
from hexsim.experiment.run.severity import RobotLimits, Severity, severity_lines, summarise
from hexsim.experiment.scenario.event import Scenario

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "phantomx_tripod.toml"


def _row(slip_mm: float, roll: float, pitch: float, *, onset: float = 1.0,
         toppled: int = 0) -> dict[str, Any]:
    return {"t_onset_s": onset, "slip_m": slip_mm / 1000, "peak_roll_deg": roll,
            "peak_pitch_deg": pitch, "sigma_roll_deg": abs(roll) / 4,
            "sigma_pitch_deg": abs(pitch) / 4,
            "toppled": toppled}


def test_the_summary_counts_runs_without_onset_apart_and_takes_the_extremes() -> None:
    rows = [_row(10, 1.0, -3.0), _row(30, -2.0, 1.0, toppled=1), _row(20, 1.5, 2.0),
            _row(999, 50.0, 50.0, onset=math.nan)]
    s = summarise(Scenario(), rows, 1.0)
    assert (s.runs, s.no_onset, s.topples) == (4, 1, 1)
    assert s.travel_mm == pytest.approx((20.0, 30.0))
    assert (s.peak_roll_deg, s.peak_pitch_deg) == (2.0, 3.0)  # |peak|, the missed run left out
    assert s.sigma_roll_deg == pytest.approx((0.25 + 0.5 + 0.375) / 3)


def test_the_verdict_reads_the_event_against_the_robot_s_limits() -> None:
    limits = RobotLimits(5.0, 6.0, 20.0)

    def line(travel: float, roll: float, kind: str = "plate") -> str:
        return severity_lines([Severity(kind, kind, 2, 0, (travel, travel), roll, 1.0, 0.1,
                                        0.1, 0, 1.0)], limits)[0]

    assert "within the robot's limits" in line(10.0, 2.0)
    assert "beyond the tracker's travel limit" in line(25.0, 2.0)
    assert line(25.0, 7.0).count("beyond the tracker's travel limit and Θ") == 1
    assert "beyond Θ" in line(0.0, 7.0, "push") and "a push" in line(0.0, 7.0, "push")
    never = severity_lines([Severity("hole", "hole", 2, 2, (math.nan, math.nan), math.nan,
                                     math.nan, math.nan, math.nan, 0, 1.0)], limits)
    assert "tests nothing" in never[0]
    assert never[-1] == "limits of this robot: Θ roll 5 / pitch 6 deg, tracker travel 20.0 mm"


def test_severity_alone_prints_the_unstabilised_plate_slip_and_writes_nothing(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["experiment", str(CONFIG), "--severity", "--legs", "lf",
                                      "--jobs", "1"])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].startswith("severity without stabilisation (condition none, 1 leg x 1 "
                               "trial of the tuning stream)")
    plate = lines[1].strip()
    assert plate.startswith("plate: foot travel ")
    travel = float(plate.split("foot travel ")[1].split(" mm")[0])
    assert travel > 20.0  # the default robot's foot slides on the plate well past the limit
    assert "beyond the tracker's travel limit" in plate
    assert lines[2].strip().startswith("limits of this robot: Θ roll 5 / pitch 6 deg")
    assert list(tmp_path.iterdir()) == []


def test_without_severity_the_out_folder_is_required_in_one_line() -> None:
    result = CliRunner().invoke(app, ["experiment", str(CONFIG)])
    assert result.exit_code == 2
    assert "--out: missing (or give --severity alone)" in result.output
    assert "Traceback" not in result.output

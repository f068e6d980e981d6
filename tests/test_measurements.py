"""docs/measurements.md is generated from the committed bench/results (bench/report.py), so
the documented figures cannot drift from the measured ones."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_measurements_page_is_what_the_report_makes_of_the_results(tmp_path: Path) -> None:
    subprocess.run([sys.executable, str(ROOT / "bench" / "report.py"),
                    str(ROOT / "bench" / "results"), "--out", str(tmp_path)],
                   check=True, capture_output=True, text=True, timeout=120)
    generated = (tmp_path / "measurements.md").read_text(encoding="utf-8")
    committed = (ROOT / "docs" / "measurements.md").read_text(encoding="utf-8")
    assert committed == generated, "docs/measurements.md is stale: run python bench/report.py"

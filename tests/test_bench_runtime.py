"""The runtime benchmarks' measurements run, on the session's artefact, through the scripts'
command line in their smallest mode (their figures are benchmarks, not tests: only what they
measure is checked here, and that they write under ``--out``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from bench_modules import bench_module

BENCH = Path(__file__).resolve().parents[1] / "bench"


def _bench(script: str, *args: str | Path, out: Path) -> dict[str, Any]:
    """Run ``bench/SCRIPT`` with ``args`` and ``--out out``; the JSON it wrote there."""
    subprocess.run([sys.executable, str(BENCH / script), *map(str, args), "--out", str(out)],
                   check=True, capture_output=True, text=True, timeout=600)
    (written,) = out.glob("*.json")
    return json.loads(written.read_text(encoding="utf-8"))


def test_the_whole_recover_call_is_measured_on_recoveries(runtime_artefact: Path,
                                                          tmp_path: Path) -> None:
    result = _bench("runtime.py", runtime_artefact, "--only", "recover_call", "--slips", "3",
                    out=tmp_path)
    # --only: the section alone (merged into --out's runtime.json), with its machine
    assert set(result) == {"recover_call"} and "load_average_1_5_15_min" in \
        result["recover_call"]["machine"]
    for name, r in result["recover_call"]["calls"].items():
        assert r["decisions"] == {"recover": 4}, name  # the tutorial's slip and three more
        assert 0 < r["median_ms"] <= r["p99_ms"] <= r["max_ms"]
        assert r["tutorial_slip_ms"] is not None


def test_the_tick_is_split_into_detection_and_algorithm_1(runtime_artefact: Path,
                                                          tmp_path: Path) -> None:
    (row,) = _bench("tick_scaling.py", runtime_artefact, "--quick", out=tmp_path)["rows"]
    with_pools = row["pools"]
    assert with_pools["pools"]["answered"] > 50
    assert 0 < with_pools["list_us"] < with_pools["stable_tick_us"]
    assert with_pools["detection_only_joint_call_us"] > 0
    assert row["tree"]["pools"] is None  # list_pool_scale 0: no pools


def test_the_load_baseline_runs_the_revision_s_hexrun(tmp_path: Path) -> None:
    """``--baseline REV``: the before processes import REV's hexrun, not this checkout's
    (``python -c`` puts its working folder first on the path)."""
    runtime = bench_module("runtime")
    source = runtime.baseline_source("HEAD", tmp_path)
    where = runtime._python("import hexrun; print(hexrun.__file__)", source=source)
    assert where == [str(tmp_path / "hexrun" / "__init__.py")]
    reader = "hexrun/artefact/reader.py"
    committed = subprocess.run(["git", "-C", str(BENCH.parent), "show", f"HEAD:{reader}"],
                               capture_output=True, text=True, check=True).stdout
    assert (tmp_path / reader).read_text(encoding="utf-8") == committed

"""Fuzzing the artefact reader (issue 6, §1): a mutated golden file either loads or is
refused with a HexstabError -- nothing else escapes, nothing crashes or hangs.

The mutations (byte flips, truncations, junk, attribute edits, dataset resizes, retypes,
bad values, links; ``hexsim.synthetic.artefact_fuzz``) are driven by Hypothesis here, in-process,
a few hundred per run; the slow test runs 10,000 of them through
``bench/reliability.py --fuzz``, whose watched worker processes also catch crashes and hangs.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hexsim.synthetic.artefact_fuzz as fz

BENCH = Path(__file__).resolve().parents[1] / "bench"



class HypothesisDraw:
    """The fuzzer's choices drawn by Hypothesis (so a failure shrinks)."""

    def __init__(self, data: st.DataObject) -> None:
        self._data = data

    def integer(self, lo: int, hi: int) -> int:
        return self._data.draw(st.integers(lo, hi))

    def raw(self, n: int) -> bytes:
        if n == 0:
            return b""
        seed = self._data.draw(st.binary(min_size=1, max_size=min(n, 64)))
        return (seed * (n // len(seed) + 1))[:n]  # within Hypothesis's buffer


@pytest.fixture(scope="module")
def golden() -> Any:
    return fz.Golden.read()


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz") / "case.h5"


@settings(max_examples=300, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data())
def test_a_mutated_golden_file_loads_or_fails_cleanly(data: st.DataObject, golden: Any,
                                                      out: Path) -> None:
    family, description, check_points = fz.mutate(HypothesisDraw(data), golden, out)
    kind, detail = fz.outcome(out, check_points)
    assert not kind.startswith("foreign:"), f"[{family}] {description}: {kind}: {detail}"


def test_every_mutation_family_runs(golden: Any, out: Path) -> None:
    seen: dict[str, int] = {}
    for case in range(400):
        family, _, _ = fz.mutate(fz.RngDraw(7, case), golden, out)
        seen[family] = seen.get(family, 0) + 1
    assert set(seen) == set(fz.MUTATIONS)


def test_the_watcher_records_crashes_and_hangs_and_goes_on(tmp_path: Path) -> None:
    report = tmp_path / "reliability.json"
    env = {**os.environ, "HEXSTAB_FUZZ_SELFTEST": "3:crash,7:hang"}
    # the watcher's patience: far above a worker's start-up and a case's load on a loaded
    # machine (with 2 s a slow start-up was a "hang"), far below the selftest's hour
    run = subprocess.run([sys.executable, str(BENCH / "reliability.py"), "--fuzz", "12",
                          "--jobs", "1", "--timeout", "10", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300, check=False, env=env)
    result = json.loads(report.read_text())["fuzz"]
    assert run.returncode == 1  # failures found
    assert result["cases"] == 12
    assert [(f["case"], f["outcome"]) for f in result["failures"]] == [(3, "crash"),
                                                                       (7, "hang")]
    assert "exit -11" in result["failures"][0]["detail"]


@pytest.mark.slow
def test_ten_thousand_mutations_in_watched_processes(tmp_path: Path) -> None:
    report = tmp_path / "reliability.json"
    run = subprocess.run([sys.executable, str(BENCH / "reliability.py"), "--fuzz", "10000",
                          "--out", str(tmp_path)], capture_output=True, text=True,
                         timeout=900, check=False)
    print(run.stdout)
    result = json.loads(report.read_text())["fuzz"]
    assert result["cases"] == 10_000
    assert result["n_failures"] == 0, result["failures"][:5]
    assert run.returncode == 0, run.stderr[-2000:]
    assert result["outcomes"].get("loaded", 0) < 5000  # the mutations do damage

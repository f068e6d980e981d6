"""The runtime benchmarks' measurements run, on the session's artefact (their figures are
benchmarks, not tests: only what they measure is checked here)."""

from __future__ import annotations

from pathlib import Path

from bench_modules import bench_module


def test_the_whole_recover_call_is_measured_on_recoveries(runtime_artefact: Path) -> None:
    runtime = bench_module("runtime")
    out = runtime.bench_recover_call(runtime_artefact, n_slips=3)
    for name, r in out["calls"].items():
        assert r["decisions"] == {"recover": 4}, name  # the tutorial's slip and three more
        assert 0 < r["median_ms"] <= r["p99_ms"] <= r["max_ms"]
        assert r["tutorial_slip_ms"] is not None


def test_the_tick_is_split_into_detection_and_algorithm_1(runtime_artefact: Path) -> None:
    from dataclasses import replace

    from hexrun import load, load_runtime_config

    scaling = bench_module("tick_scaling")
    cache = load(runtime_artefact)
    config = load_runtime_config(scaling.CONFIG)
    with_pools = scaling.walk(cache, config, seconds=3.0)
    assert with_pools["pools"]["answered"] > 50
    assert 0 < with_pools["list_us"] < with_pools["stable_tick_us"]
    assert with_pools["detection_only_joint_call_us"] > 0
    assert scaling.walk(cache, replace(config, list_pool_scale=0.0), seconds=2.0)["pools"] is None

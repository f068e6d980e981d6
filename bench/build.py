"""Benchmark: hexcache build time, nodes/s, the compiled kernel, rejection baseline, big caches.

Run: ``python bench/build.py [--quick] [--out FOLDER]``. Prints a table and writes ``build.json``
(into ``artifacts/bench/`` by default).
Targets (issue #14), side by side in this one run on the 2-core machine:

- default build (48 seeds x 500 nodes, 2 jobs) <= 10 s, numba's compile included (a fresh
  numba cache, as a fresh clone has): the wall time of the whole ``hexcache build`` process;
- >= 5,000 nodes/s per core: the build line's ``nodes/s`` with ``--jobs 1``;
- forest >= 100x rejection sampling per core, both with the same validity checks (the
  compiled kernel; the numpy figure is given too);
- a 10^6-point cache <= 10 min on 2 cores: 400 seeds (every sample of the 400-sample cycle)
  x 2,500 nodes. Denser caches come from more trees: one RRT's cost per node grows with its
  size (OMPL's nearest-neighbour search; 8,000-node trees were 10x slower per node than
  500-node ones), so 48 trees of 20,834 nodes would take about 40 min.

Every build runs in a fresh subprocess through the real CLI entry point, so its peak resident
memory (the process and its worker processes) is measured on its own. The numpy rows block
numba in that process (the build's fallback). The baseline draws configurations uniformly in
the tightest axis-aligned joint box around the gait cycle and keeps those in M_stable.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from typing import Annotated

import numpy as np
import typer
from _common import OUT, OutOption, bench_app, machine, write_json

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "phantomx_tripod.toml"

_CHILD = """
import json, resource, sys, time
if sys.argv[6] == "numpy":
    sys.modules["numba"] = None  # as if numba were not installed: the build's fallback
from pathlib import Path
from hexrun import load_config
from hexcache.build import build_cache
config = load_config(sys.argv[1])
rep = build_cache(config, Path(sys.argv[2]), seeds=int(sys.argv[3]),
                  nodes_per_tree=int(sys.argv[4]), jobs=int(sys.argv[5]))
me = resource.getrusage(resource.RUSAGE_SELF)
kids = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"n_points": rep.n_points, "total_s": rep.total_seconds,
                  "forest_s": rep.forest_seconds, "nodes_per_s": rep.nodes_per_second,
                  "file_bytes": rep.file_bytes, "peak_rss_parent_mb": me.ru_maxrss / 1024,
                  "peak_rss_worker_mb": kids.ru_maxrss / 1024,
                  "parent_cpu_s": me.ru_utime + me.ru_stime,
                  "worker_cpu_s": kids.ru_utime + kids.ru_stime}))
"""


def run_build(seeds: int, nodes: int, jobs: int, folder: Path, *, checks: str = "numba",
              cold: bool = False) -> dict:
    """One build in a fresh process; ``cold``: with an empty numba cache (compile included)."""
    out = folder / f"bench_{seeds}x{nodes}_j{jobs}_{checks}.h5"
    env = dict(os.environ)
    if cold:
        env["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="numba-cold-", dir=folder)
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(CONFIG), str(out), str(seeds), str(nodes), str(jobs),
         checks], capture_output=True, text=True, check=True, cwd=ROOT, env=env)
    wall = time.perf_counter() - t0
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    row.update(seeds=seeds, nodes_per_tree=nodes, jobs=jobs, checks=checks, cold_compile=cold,
               process_wall_s=wall)
    row["nodes_per_s_per_core"] = row["nodes_per_s"] / jobs
    row["nodes_per_worker_cpu_s"] = row["n_points"] / row["worker_cpu_s"]  # load-proof
    out.unlink(missing_ok=True)
    return row


def rejection_baseline(seconds: float, checks: str) -> dict:
    """Accepted M_stable samples per second (one core) for uniform sampling in the cycle's
    joint box, checked with the build's ``checks`` ("numba" or "numpy")."""
    from hexcache.validity import validity_for
    from hexgait import TripodGait
    from hexrun import build_robot, load_config

    config = load_config(CONFIG)
    robot = build_robot(config)
    validity = validity_for(robot.cmap, compiled=checks == "numba")
    cycle = TripodGait(robot, config.gait).cycle()
    lo, hi = cycle.q.min(axis=0), cycle.q.max(axis=0)
    rng = np.random.default_rng(0)
    tried = accepted = 0
    validity.states_valid(rng.uniform(lo, hi, (16, robot.model.nq)))  # compile before timing
    t0, c0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        q = rng.uniform(lo, hi, (4096, robot.model.nq))
        accepted += int(validity.states_valid(q).sum())
        tried += len(q)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"checks": checks, "tried": tried, "accepted": accepted, "seconds": dt,
            "cpu_s": cpu, "tried_per_s": tried / dt, "accepted_per_s": accepted / dt,
            "accepted_per_cpu_s": accepted / cpu, "acceptance": accepted / tried,
            "box_width_rad": (hi - lo).tolist()}


def _show(row: dict) -> None:
    tag = f"{row['checks']}{' cold' if row['cold_compile'] else ''}"
    print(f"{row['seeds']:3d} x {row['nodes_per_tree']:6d} jobs {row['jobs']} {tag:10s}: "
          f"{row['n_points']:9,d} points {row['total_s']:7.1f} s "
          f"(process {row['process_wall_s']:6.1f} s)  {row['nodes_per_s']:7,.0f} nodes/s "
          f"({row['nodes_per_s_per_core']:6,.0f}/core, {row['nodes_per_worker_cpu_s']:6,.0f} per "
          "CPU-s)  "
          f"{row['file_bytes'] / 1e6:6.1f} MB  peak {row['peak_rss_parent_mb']:.0f} MB "
          f"(+ workers {row['peak_rss_worker_mb']:.0f} MB)", flush=True)


app = bench_app(__doc__)


@app.command()
def main(quick: Annotated[bool, typer.Option(help="Smaller builds (8 x 100, 48 x 2,000).")]
         = False, out: OutOption = OUT) -> dict:
    seeds, nodes = (8, 100) if quick else (48, 500)
    million = (48, 2000) if quick else (400, 2500)
    plan = [  # (seeds, nodes, jobs, checks, cold)
        (seeds, nodes, 2, "numba", True), (seeds, nodes, 2, "numba", False),
        (seeds, nodes, 1, "numba", False), (seeds, nodes, 1, "numpy", False),
        (seeds, nodes, 2, "numpy", False), (48, 2084, 2, "numba", False),
        (*million, 2, "numba", False)]
    rows = []
    load_at_start = list(os.getloadavg())
    with tempfile.TemporaryDirectory() as tmp:
        for s, n, jobs, checks, cold in plan:
            rows.append(run_build(s, n, jobs, Path(tmp), checks=checks, cold=cold))
            _show(rows[-1])
    base = {c: rejection_baseline(5.0 if quick else 20.0, c) for c in ("numba", "numpy")}
    for b in base.values():
        print(f"rejection baseline ({b['checks']}): {b['accepted']:,d} of {b['tried']:,d} "
              f"accepted ({b['acceptance']:.2e}), {b['accepted_per_s']:,.1f} stable samples/s "
              f"per core ({b['accepted_per_cpu_s']:,.1f} per CPU-s)")
    cold, warm, j1, j1_np, j2_np, _, big = rows
    ratio = {c: (r["nodes_per_s_per_core"] / base[c]["accepted_per_s"]
                 if base[c]["accepted_per_s"] > 0 else float("inf"))
             for c, r in (("numba", j1), ("numpy", j1_np))}
    cpu_ratio = {c: (r["nodes_per_worker_cpu_s"] / base[c]["accepted_per_cpu_s"]
                     if base[c]["accepted_per_cpu_s"] > 0 else float("inf"))
                 for c, r in (("numba", j1), ("numpy", j1_np))}
    summary = {
        "default_build_cold_process_s": cold["process_wall_s"],
        "default_build_cold_s": cold["total_s"], "default_build_warm_s": warm["total_s"],
        "default_build_warm_process_s": warm["process_wall_s"],
        "target_default_build_s": 10,
        "nodes_per_s_per_core_jobs1": j1["nodes_per_s_per_core"],
        "target_nodes_per_s_per_core": 5000,
        "nodes_per_s_per_core_jobs1_numpy": j1_np["nodes_per_s_per_core"],
        "kernel_over_numpy_jobs1": j1["nodes_per_s"] / j1_np["nodes_per_s"],
        "default_build_numpy_s": j2_np["total_s"],
        "baseline_accepted_per_s": base["numba"]["accepted_per_s"],
        "baseline_accepted_per_s_numpy": base["numpy"]["accepted_per_s"],
        "forest_over_baseline": ratio["numba"], "forest_over_baseline_numpy": ratio["numpy"],
        "forest_over_baseline_cpu": cpu_ratio["numba"],
        "forest_over_baseline_cpu_numpy": cpu_ratio["numpy"],
        "nodes_per_worker_cpu_s_jobs1": j1["nodes_per_worker_cpu_s"],
        "target_forest_over_baseline": 100,
        "million_points": big["n_points"], "million_build_s": big["total_s"],
        "million_process_s": big["process_wall_s"], "target_million_build_s": 600,
    }
    print(f"default build: {cold['process_wall_s']:.1f} s cold (compile included), "
          f"{warm['process_wall_s']:.1f} s warm (whole process; target 10 s)")
    print(f"jobs 1: {j1['nodes_per_s_per_core']:,.0f} nodes/s per core (target 5,000), "
          f"{summary['kernel_over_numpy_jobs1']:.1f}x the numpy checks")
    print(f"forest / baseline (per core, same checks): {ratio['numba']:,.0f}x (target 100x; "
          f"{cpu_ratio['numba']:,.0f}x per CPU-second); with numpy checks on both sides "
          f"{ratio['numpy']:,.0f}x ({cpu_ratio['numpy']:,.0f}x)")
    print(f"{big['n_points']:,d}-point cache: {big['process_wall_s']:.0f} s (target 600 s)")
    payload = {"machine": machine(), "load_average_at_start": load_at_start, "quick": quick,
               "rows": rows, "baseline": base, "summary": summary}
    print(f"wrote {write_json(out, 'build.json', payload)}")
    return payload


if __name__ == "__main__":
    app()

"""Benchmark: hexcache build time, nodes/s, file size and peak memory; rejection baseline.

Run: ``python bench/build.py [--quick]``. Prints a table and writes
``bench/results/build.json``. Targets (issue #3), on the 2-core machine: default build
(48 seeds x 500 nodes) <= 60 s; >= 5,000 stable nodes/s per core; >= 100x the
rejection-sampling baseline.

Every build runs in a fresh subprocess through the real CLI entry point, so its peak
resident memory (the process and its worker processes) is measured on its own. The
baseline draws configurations uniformly in the tightest axis-aligned joint box around the
gait cycle and keeps those in M_stable (same mode, same validity test as the forest).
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

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, write_json

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "phantomx_tripod.toml"

_CHILD = """
import json, resource, sys, time
from pathlib import Path
from hexrun import load_config
from hexcache.build import build_cache
config = load_config(sys.argv[1])
t0 = time.perf_counter()
rep = build_cache(config, Path(sys.argv[2]), seeds=int(sys.argv[3]),
                  nodes_per_tree=int(sys.argv[4]), jobs=int(sys.argv[5]))
self_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
child_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
print(json.dumps({"n_points": rep.n_points, "total_s": rep.total_seconds,
                  "forest_s": rep.forest_seconds, "nodes_per_s": rep.nodes_per_second,
                  "file_bytes": rep.file_bytes, "peak_rss_parent_mb": self_kb / 1024,
                  "peak_rss_worker_mb": child_kb / 1024}))
"""


def run_build(seeds: int, nodes: int, jobs: int, folder: Path) -> dict:
    out = folder / f"bench_{seeds}x{nodes}_j{jobs}.h5"
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(CONFIG), str(out), str(seeds), str(nodes), str(jobs)],
        capture_output=True, text=True, check=True, cwd=ROOT)
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    row.update(seeds=seeds, nodes_per_tree=nodes, jobs=jobs)
    row["nodes_per_s_per_core"] = row["nodes_per_s"] / jobs
    out.unlink(missing_ok=True)
    return row


def rejection_baseline(seconds: float) -> dict:
    """Accepted M_stable samples per second for uniform sampling in the cycle's joint box."""
    from hexrun import build_robot, load_config
    from hexsim.gait import TripodGait

    config = load_config(CONFIG)
    robot = build_robot(config)
    cycle = TripodGait(robot, config.gait).cycle()
    lo, hi = cycle.q.min(axis=0), cycle.q.max(axis=0)
    rng = np.random.default_rng(0)
    tried = accepted = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        q = rng.uniform(lo, hi, (4096, robot.model.nq))
        accepted += int(robot.cmap.in_stable(q).sum())
        tried += len(q)
    dt = time.perf_counter() - t0
    return {"tried": tried, "accepted": accepted, "seconds": dt,
            "tried_per_s": tried / dt, "accepted_per_s": accepted / dt,
            "acceptance": accepted / tried, "box_width_rad": (hi - lo).tolist()}


def main(quick: bool = False) -> dict:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        plan = [(48, 500, 2), (48, 500, 1)] if not quick else [(8, 100, 2), (8, 100, 1)]
        plan += [(48, 125, 2), (48, 2084, 2)] if not quick else [(8, 400, 2)]
        for seeds, nodes, jobs in plan:
            row = run_build(seeds, nodes, jobs, folder)
            rows.append(row)
            print(f"{seeds:3d} x {nodes:5d} jobs {jobs}: {row['n_points']:7,d} points "
                  f"{row['total_s']:7.1f} s  {row['nodes_per_s']:7,.0f} nodes/s "
                  f"({row['nodes_per_s_per_core']:6,.0f}/core)  "
                  f"{row['file_bytes'] / 1e6:6.1f} MB  peak {row['peak_rss_parent_mb']:.0f} MB "
                  f"(+ workers {row['peak_rss_worker_mb']:.0f} MB)", flush=True)
    base = rejection_baseline(5.0 if quick else 20.0)
    default = rows[0]
    forest_per_core = default["nodes_per_s_per_core"]
    ratio = forest_per_core / base["accepted_per_s"] if base["accepted_per_s"] > 0 else float("inf")
    print(f"rejection baseline: {base['accepted']:,d} of {base['tried']:,d} accepted "
          f"({base['acceptance']:.2e}), {base['accepted_per_s']:,.1f} stable samples/s per core")
    print(f"forest / baseline (per core): {ratio:,.0f}x")
    summary = {
        "default_build_s": default["total_s"], "target_default_build_s": 60,
        "nodes_per_s_per_core": forest_per_core, "target_nodes_per_s_per_core": 5000,
        "baseline_accepted_per_s": base["accepted_per_s"], "forest_over_baseline": ratio,
        "target_forest_over_baseline": 100,
    }
    payload = {"machine": machine(), "quick": quick, "rows": rows, "baseline": base,
               "summary": summary}
    print(f"wrote {write_json('build.json', payload)}")
    return payload


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])

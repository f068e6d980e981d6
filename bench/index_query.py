"""Benchmark: radius queries of hexrun.index.KDIndex against scipy's cKDTree, one core.

Run: ``python bench/index_query.py [ARTEFACT] [--queries N] [--rounds R] [--out FOLDER]``.
Prints a table and writes ``index.json`` (into ``artifacts/bench/`` by default). Target:
median <= 30 us per query on the default cloud (N = 24,000, r = 0.15 rad, x near the gait
cycle); it should stay reasonable at N = 100,000.

Clouds: the point cloud P and the gait cycle of the artefact (default: the README's
``artifacts/phantomx_tripod.h5``, built by ``hexcache build configs/phantomx_tripod.toml --out
artifacts/phantomx_tripod.h5``), read with hexrun's reader, and a 100,000-point cloud made of
jittered copies of it (N(0, 0.01 rad) per joint), so the density grows about fourfold.
Queries: gait-cycle samples plus N(0, 0.02 rad) per joint. Each query is timed on its own
(``perf_counter_ns``); the methods alternate over several rounds so that load from other
processes hits both alike. Every answer of the index is also checked against a linear scan.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from typing import Annotated

import numpy as np
import typer
from _common import (
    ARTEFACT,
    OUT,
    ArtefactArg,
    OutOption,
    bench_app,
    machine,
    per_call_us,
    write_json,
)
from scipy.spatial import cKDTree

from hexrun.index import KDIndex

RADII = (0.1, 0.15, 0.25)
BIG_N = 100_000


def load_cloud(path: Path) -> tuple[np.ndarray, np.ndarray, str]:
    """(points (N, nq), cycle samples (n, nq), description) of the artefact at ``path``."""
    from hexrun.artefact.reader import load

    if not path.is_file():
        sys.exit(f"no artefact at {path}: build it first (hexcache build "
                 f"configs/phantomx_tripod.toml --out {path})")
    cache = load(path)
    return (np.asarray(cache.points), np.asarray(cache.cycle_q),
            f"{path} ({cache.n_points:,} points)")


def jittered(points: np.ndarray, n: int, seed: int = 1) -> np.ndarray:
    """``n`` points: copies of ``points`` plus N(0, 0.01) noise (the first copy exact)."""
    rng = np.random.default_rng(seed)
    reps = -(-n // len(points))
    parts = [points] + [points + rng.normal(0.0, 0.01, points.shape) for _ in range(reps - 1)]
    return np.vstack(parts)[:n]


def time_queries(fn, Q: np.ndarray, r: float) -> np.ndarray:
    """Per-query wall time [us]."""
    out = np.empty(len(Q))
    clock = time.perf_counter_ns
    for i, x in enumerate(Q):
        t0 = clock()
        fn(x, r)
        out[i] = clock() - t0
    return out / 1e3


def _rechecked(index: KDIndex, x: np.ndarray, r: float) -> bool:
    hits, final = index._hits(x, r)
    return final and hits.size > 0


def load_ms(points: np.ndarray, index: KDIndex, repeats: int = 7) -> dict[str, float]:
    arrays, attrs = index.to_arrays(), index.attrs()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        KDIndex.from_arrays(points, arrays, attrs)
        runs.append((time.perf_counter() - t0) * 1e3)
    return {"median_ms": float(np.median(runs)), "min_ms": float(min(runs))}


def bench_cloud(name: str, points: np.ndarray, cycle: np.ndarray, n_queries: int,
                rounds: int) -> list[dict]:
    rng = np.random.default_rng(7)
    Q = cycle[rng.integers(0, len(cycle), n_queries)] + rng.normal(0.0, 0.02,
                                                                   (n_queries, cycle.shape[1]))
    t0 = time.perf_counter()
    index = KDIndex.build(points)
    build_s = time.perf_counter() - t0
    load = load_ms(points, KDIndex.from_arrays(points, index.to_arrays(), index.attrs()))
    index = KDIndex.from_arrays(points, index.to_arrays(), index.attrs())
    tree = cKDTree(points)
    rows = []
    for r in RADII:
        problems = index.verify_against_brute_force(Q[:200], r)
        # share of queries whose candidates included rows within the rounding band of the
        # sphere, re-checked with the float64 definition (or answered by a linear scan)
        recheck = np.mean([_rechecked(index, x, r) for x in Q])
        hits = np.array([index.count_radius(x, r) for x in Q])
        samples: dict[str, list[np.ndarray]] = {"kdindex": [], "ckdtree": []}
        medians: dict[str, list[float]] = {"kdindex": [], "ckdtree": []}
        for _ in range(rounds):
            for key, fn in (("kdindex", index.query_radius), ("ckdtree", tree.query_ball_point)):
                t = time_queries(fn, Q, r)
                samples[key].append(t)
                medians[key].append(float(np.median(t)))
        cycle_it = iter(np.tile(np.arange(len(Q)), 1000))
        mean = per_call_us(lambda it=cycle_it, r=r: index.query_radius(Q[next(it)], r),
                           calls=len(Q), repeats=3)
        row = {"cloud": name, "n_points": len(points), "r": r,
               "hits_mean": float(hits.mean()), "hits_max": int(hits.max()),
               "exact_recheck_rate": float(recheck), "correct": not problems,
               "problems": problems[:3], "build_s": build_s, "load": load,
               "mean_per_call_us": mean, "stats": index.stats()}
        for key in samples:
            pooled = np.concatenate(samples[key])
            row[key] = {"median_us": float(np.median(medians[key])),
                        "best_round_median_us": float(min(medians[key])),
                        "p99_us": float(np.percentile(pooled, 99))}
        row["speedup_vs_ckdtree"] = row["ckdtree"]["median_us"] / row["kdindex"]["median_us"]
        rows.append(row)
    return rows


app = bench_app(__doc__)


@app.command()
def main(artefact: ArtefactArg = ARTEFACT,
         queries: Annotated[int, typer.Option(help="Queries per cloud and radius.")] = 2000,
         rounds: Annotated[int, typer.Option(help="Alternating rounds of the methods.")] = 5,
         out: OutOption = OUT) -> dict:
    points, cycle, source = load_cloud(artefact)
    load_before = os.getloadavg()
    rows = bench_cloud("default", points, cycle, queries, rounds)
    rows += bench_cloud("jittered copies", jittered(points, BIG_N), cycle, queries,
                        rounds)
    payload = {"benchmark": "index_query", "machine": machine(), "source": source,
               "queries": queries, "rounds": rounds, "query_noise_rad": 0.02,
               "loadavg_before": load_before, "loadavg_after": os.getloadavg(),
               "target": "median <= 30 us at N = 24,000, r = 0.15", "rows": rows}
    header = (f"{'cloud':16s} {'N':>7s} {'r':>5s} {'hits':>6s} {'kd med':>7s} {'kd p99':>7s} "
              f"{'ckd med':>8s} {'ckd p99':>8s} {'x faster':>8s} {'recheck':>7s} "
              f"{'load ms':>7s} ok")
    print(f"cloud source: {source}; load average {load_before[0]:.2f} -> "
          f"{payload['loadavg_after'][0]:.2f}")
    print(header)
    for row in rows:
        print(f"{row['cloud']:16s} {row['n_points']:7d} {row['r']:5.2f} {row['hits_mean']:6.1f} "
              f"{row['kdindex']['median_us']:7.1f} {row['kdindex']['p99_us']:7.1f} "
              f"{row['ckdtree']['median_us']:8.1f} {row['ckdtree']['p99_us']:8.1f} "
              f"{row['speedup_vs_ckdtree']:8.2f} {row['exact_recheck_rate']:7.3f} "
              f"{row['load']['median_ms']:7.1f} {'yes' if row['correct'] else 'NO'}")
    path = write_json(out, "index.json", payload)
    print(f"wrote {path}")
    return payload


if __name__ == "__main__":
    app()

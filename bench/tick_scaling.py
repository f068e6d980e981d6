"""Issue 14, item 3: the stable tick against the cloud size, side by side in one run.

Run: ``python bench/tick_scaling.py [ARTEFACT] [--big BIG_ARTEFACT] [--out FOLDER]``. Writes
``tick_scaling.json`` (into ``artifacts/bench/`` by default; ``--quick``: the artefact's own
cloud only, 3 s walks, a check that it runs). For the artefact's cloud P (24,000 points by default),
for 10^5 and 10^6 points made of jittered copies of it (N(0, 0.01 rad) per joint: denser,
as a bigger cache would be) and, with ``--big``, for a real built artefact (e.g. 10^6
points: ``hexcache build configs/phantomx_tripod.toml --seeds 400 --nodes-per-tree 2500``),
in one run: the stabiliser's joint call (the stable tick: checks, detection, Algorithm 1)
and IMU call (checks and detection only) while walking the cycle at its period, with the
list's pools (``list_pool_scale`` 3, the default) and without them (0: the KD query over the
whole tree every tick). Algorithm 1's own share of each tick is timed inside it (the real
call, wrapped), so the same run also gives the joint call without it: the detection-only
joint call. Also one radius query (r = 0.15 rad, near the cycle) with hexrun's KDIndex and
with scipy's cKDTree on the same queries. The jittered clouds replace only the cache's
points and index: an analysis, not an artefact.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from _common import ARTEFACT, CONFIG, OUT, ArtefactArg, OutOption, bench_app, machine, write_json
from scipy.spatial import cKDTree

SIZES = (24_000, 100_000, 1_000_000)


def jittered(points: np.ndarray, n: int, seed: int = 1) -> np.ndarray:
    """``n`` points: copies of ``points`` plus N(0, 0.01) noise (the first copy exact)."""
    rng = np.random.default_rng(seed)
    reps = -(-n // len(points))
    copies = [points] + [points + rng.normal(0.0, 0.01, points.shape) for _ in range(reps - 1)]
    return np.vstack(copies)[:n]


def with_cloud(cache: Any, points: np.ndarray, index: Any) -> Any:
    """The cache with another point cloud and index (analysis only: bypasses the checks of
    the tree arrays, which the runtime does not read)."""
    other = object.__new__(type(cache))
    other.__dict__.update(cache.__dict__)
    object.__setattr__(other, "points", points)
    object.__setattr__(other, "index", index)
    return other


def walk(cache: Any, config: Any, seconds: float = 20.0) -> dict[str, Any]:
    """Joint calls at 35 Hz and IMU calls at 100 Hz along the cycle [us]; Algorithm 1's
    share of each joint call timed inside it."""
    from hexrun import Stabiliser

    stab = Stabiliser(cache, config)
    populate = stab.stable_list.populate
    spent = [0.0]

    def timed(q: np.ndarray, hint: int | None = None) -> int:
        t0 = time.perf_counter()
        try:
            return populate(q, hint)
        finally:
            spent[0] += time.perf_counter() - t0

    stab.stable_list.populate = timed  # type: ignore[method-assign]
    rng = np.random.default_rng(0)
    n, period = len(cache.cycle_q), cache.cycle_period
    joints, lists, imu, kinds = [], [], [], {}
    t_imu = 0.0
    for i in range(int(seconds * 35)):
        t = (i + 1) / 35
        while t_imu + 0.01 <= t:
            t_imu += 0.01
            t0 = time.perf_counter()
            stab.on_imu(t_imu, (1.0, 0.0, 0.0, 0.0))
            imu.append((time.perf_counter() - t0) * 1e6)
        q = cache.cycle_q[int(t / period * n) % n] + rng.normal(0.0, 0.002, cache.nq)
        spent[0] = 0.0
        t0 = time.perf_counter()
        d = stab.on_joints(t, q)
        joints.append((time.perf_counter() - t0) * 1e6)
        lists.append(spent[0] * 1e6)
        kinds[d.kind.value] = kinds.get(d.kind.value, 0) + 1
    pools = stab.stable_list.pools
    stab.close()
    j, li = np.array(joints[35:]), np.array(lists[35:])
    return {"stable_tick_us": float(np.median(j)),
            "stable_tick_p99_us": float(np.percentile(j, 99)),
            "list_us": float(np.median(li)), "list_p99_us": float(np.percentile(li, 99)),
            "detection_only_joint_call_us": float(np.median(j - li)),
            "imu_call_us": float(np.median(imu[100:])), "decisions": kinds,
            "pools": None if pools is None else {
                "answered": pools.answered, "left_to_the_tree": pools.missed,
                "exact": pools.exact, "subsampled_pools": pools.subsampled,
                "leaves_per_pool_median": float(np.median(pools.leaf_counts()))}}


def per_query_us(fn: Any, Q: np.ndarray, r: float) -> float:
    for x in Q[:20]:
        fn(x, r)
    t0 = time.perf_counter()
    for x in Q:
        fn(x, r)
    return (time.perf_counter() - t0) / len(Q) * 1e6


app = bench_app(__doc__)


@app.command()
def main(artefact: ArtefactArg = ARTEFACT,
         big: Annotated[Path | None, typer.Option(
             metavar="BIG_ARTEFACT", dir_okay=False, help="A real built bigger artefact.")]
         = None,
         quick: Annotated[bool, typer.Option(
             help="The artefact's own cloud only, 3 s walks.")] = False,
         out: OutOption = OUT) -> dict[str, Any]:
    from dataclasses import replace

    from hexrun import load, load_runtime_config
    from hexrun.index import KDIndex

    cache = load(artefact)
    config = load_runtime_config(CONFIG)
    rng = np.random.default_rng(7)
    Q = cache.cycle_q[rng.integers(0, len(cache.cycle_q), 500)] + rng.normal(
        0.0, 0.002, (500, cache.nq))
    clouds: list[tuple[str, Any]] = []
    for n in () if quick else SIZES:
        if n == cache.n_points:
            clouds.append((f"{n:,} (the artefact)", cache))
            continue
        points = jittered(np.asarray(cache.points), n)
        clouds.append((f"{n:,} (jittered)", with_cloud(cache, points, KDIndex.build(points))))
    if quick:
        clouds.append((f"{cache.n_points:,} (the artefact)", cache))
    if big is not None:
        big_cache = load(big)
        clouds.append((f"{big_cache.n_points:,} (built: {Path(big).name})", big_cache))
    rows = []
    for label, c in clouds:
        points = np.asarray(c.points)
        tree = cKDTree(points)
        row: dict[str, Any] = {"cloud": label, "n_points": len(points)}
        for name, scale in (("pools", config.list_pool_scale), ("tree", 0.0)):
            w = walk(c, replace(config, list_pool_scale=scale), *((3.0,) if quick else ()))
            w["tick_over_imu"] = w["stable_tick_us"] / w["imu_call_us"]
            w["tick_over_detection_only"] = (w["stable_tick_us"]
                                             / w["detection_only_joint_call_us"])
            row[name] = w
        row["kdindex_query_us"] = per_query_us(c.index.query_radius, Q, 0.15)
        row["ckdtree_query_us"] = per_query_us(tree.query_ball_point, Q, 0.15)
        row["hits_mean"] = float(np.mean([len(c.index.query_radius(x, 0.15)) for x in Q[:100]]))
        rows.append(row)
        for name in ("pools", "tree"):
            w = row[name]
            print(f"{label:32s} {name:5s}: tick {w['stable_tick_us']:7.1f} us (Algorithm 1 "
                  f"{w['list_us']:6.1f}), detection only {w['detection_only_joint_call_us']:6.1f}"
                  f" us, IMU {w['imu_call_us']:6.1f} us; tick / detection only "
                  f"{w['tick_over_detection_only']:4.2f}x, tick / IMU {w['tick_over_imu']:4.2f}x",
                  flush=True)
        print(f"{'':32s} query: KDIndex {row['kdindex_query_us']:7.1f} us, cKDTree "
              f"{row['ckdtree_query_us']:7.1f} us ({row['hits_mean']:.0f} hits)", flush=True)
    payload = {"machine": machine(), "artefact": str(artefact), "quick": quick, "rows": rows,
               "target_tick_over_detection_only": 1.5}
    print(f"wrote {write_json(out, 'tick_scaling.json', payload)}")
    return payload


if __name__ == "__main__":
    app()

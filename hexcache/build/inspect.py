"""``hexcache inspect``: summarise, verify and plot a cache artefact."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from hexcache.bags.figure import require_matplotlib
from hexcache.output import atomic_output
from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.errors import HexstabError


def summarise(cache: StableCache, *, sample: int = 2000, seed: int = 0) -> dict[str, Any]:
    """Counts, provenance, per-tree statistics and the cloud's geometry.

    Distances are Euclidean in joint space [rad]; ``sample`` points are used for the
    nearest-neighbour spacing.
    """
    P, tree = cache.points, cache.tree
    rng = np.random.default_rng(seed)
    pick = rng.choice(cache.n_points, size=min(sample, cache.n_points), replace=False)
    kd = cKDTree(P)
    nn = kd.query(P[pick], k=2)[0][:, 1] if cache.n_points > 1 else np.zeros(1)
    to_cycle = cKDTree(cache.cycle_q).query(P)[0]
    roots = np.flatnonzero(cache.parent < 0)
    from_root = np.linalg.norm(P - P[roots][tree], axis=1)
    sizes = np.bincount(tree, minlength=cache.n_trees)
    depth_max = np.array([cache.depth[tree == t].max() for t in range(cache.n_trees)])
    return {
        "file": str(cache.path),
        "schema_version": cache.schema_version,
        "creator": cache.creator,
        "created_utc": cache.created_utc,
        "config_source": cache.config.get("source", ""),
        "mode": cache.constraints.mode,
        "facet_rule": "every resting facet" if cache.cmap.every_facet
        else "the least tilted facet",
        "min_margin_mm": cache.cmap.min_margin * 1000,
        "notes": list(cache.notes),
        "build": {k: cache.build[k] for k in ("seeds", "nodes_per_tree", "seed", "range_rad",
                                              "check_step_rad", "tip_resolution_m",
                                              "forest_seconds") if k in cache.build},
        "n_points": cache.n_points, "n_trees": cache.n_trees, "nq": cache.nq,
        "cycle_samples": len(cache.cycle_phase),
        "tree_size": {"min": int(sizes.min()), "max": int(sizes.max())},
        "tree_depth_max": {"min": int(depth_max.min()), "max": int(depth_max.max()),
                           "mean": float(depth_max.mean())},
        "distance_from_root_rad": {"mean": float(from_root.mean()),
                                   "max": float(from_root.max())},
        "distance_to_cycle_rad": {"median": float(np.median(to_cycle)),
                                  "p95": float(np.percentile(to_cycle, 95)),
                                  "max": float(to_cycle.max())},
        "nn_spacing_rad": {"mean": float(nn.mean()), "median": float(np.median(nn))},
        "bounds_rad": {"lower": P.min(axis=0).round(4).tolist(),
                       "upper": P.max(axis=0).round(4).tolist()},
        "index": cache.index.stats(),
    }


def format_summary(s: dict[str, Any]) -> str:
    """A human-readable summary for the terminal."""
    b = s["build"]
    lines = [
        f"{s['file']}: hexstab-cache schema {s['schema_version']}, written by {s['creator']} "
        f"at {s['created_utc']}",
        f"  config      {s['config_source'] or '(unknown)'}; mode {s['mode']}; constraints on "
        f"{s['facet_rule']}, stability margin {s['min_margin_mm']:g} mm",
        f"  build       {b.get('seeds')} seeds x {b.get('nodes_per_tree')} nodes, seed "
        f"{b.get('seed')}, RRT range {b.get('range_rad')} rad, edges checked every "
        f"{b.get('check_step_rad', float('nan')):.4f} rad "
        f"(<= {1000 * b.get('tip_resolution_m', float('nan')):.1f} mm of tip motion)",
        f"  points      {s['n_points']:,} in {s['n_trees']} trees of {s['tree_size']['min']}-"
        f"{s['tree_size']['max']}, nq {s['nq']}, cycle of {s['cycle_samples']} samples",
        f"  trees       depth max {s['tree_depth_max']['min']}-{s['tree_depth_max']['max']} "
        f"(mean {s['tree_depth_max']['mean']:.1f}); distance from root mean "
        f"{s['distance_from_root_rad']['mean']:.3f}, "
        f"max {s['distance_from_root_rad']['max']:.3f} rad",
        f"  to cycle    median {s['distance_to_cycle_rad']['median']:.3f}, p95 "
        f"{s['distance_to_cycle_rad']['p95']:.3f}, max {s['distance_to_cycle_rad']['max']:.3f} rad",
        f"  spacing     nearest neighbour mean {s['nn_spacing_rad']['mean']:.4f}, median "
        f"{s['nn_spacing_rad']['median']:.4f} rad",
        "  index       " + ", ".join(f"{k} {v}" for k, v in s["index"].items()),
        *(f"  note        {note}" for note in s["notes"]),
    ]
    return "\n".join(lines)


def verify(path: str | Path, *, queries: int = 200, seed: int = 0) -> list[str]:
    """Re-check an artefact from the file alone; one line per problem (empty: all good).

    Checks: the file loads (format, schema, checksums, shapes, values, index structure);
    every point is in M_stable under the stored model and constraints, on every resting
    facet (the least tilted one for files older than schema 1.2); the trees form a
    forest rooted at the stored seeds; every edge is valid at the stored check step; the
    index answers radius queries exactly like brute force on a sample.
    """
    try:
        cache = load(path, check_points="none")
    except HexstabError as exc:
        return [str(exc)]
    problems: list[str] = []
    inside = cache.cmap.in_stable(cache.points)
    if not inside.all():
        bad = np.flatnonzero(~inside)
        why = cache.cmap.explain_unstable(cache.points[bad[0]])
        problems.append(f"{path}:/forest/points: {len(bad)} points outside M_stable "
                        f"(first: row {bad[0]}: {why})")
    roots = np.flatnonzero(cache.parent < 0)
    if len(roots) != cache.n_trees or not np.array_equal(cache.tree[roots],
                                                         np.arange(cache.n_trees)):
        problems.append(f"{path}:/forest/parent: {len(roots)} roots for {cache.n_trees} trees")
    elif not np.array_equal(cache.points[roots], cache.cycle_q[cache.seed_index]):
        problems.append(f"{path}:/forest/points: tree roots differ from the seed configurations")
    step = cache.check_step
    if step > 0:
        child = np.flatnonzero(cache.parent >= 0)
        bad_edges = _invalid_edges(cache, child, step)
        if bad_edges:
            problems.append(f"{path}:/forest/parent: {bad_edges} edges leave M_stable "
                            f"between checked states ({step:.4f} rad apart)")
    rng = np.random.default_rng(seed)
    pick = rng.choice(cache.n_points, size=min(queries, cache.n_points), replace=False)
    q = cache.points[pick] + rng.normal(0.0, 0.02, (len(pick), cache.nq))
    r = float(np.median(cKDTree(cache.points).query(q, k=min(20, cache.n_points))[0][:, -1]))
    problems += [f"{path}:/index: {p}" for p in cache.index.verify_against_brute_force(q, r)]
    return problems


def _invalid_edges(cache: StableCache, child: np.ndarray, step: float) -> int:
    """Edges (parent -> child) with a state outside M_stable at spacing <= step."""
    a, b = cache.points[cache.parent[child]], cache.points[child]
    n = np.maximum(1, np.ceil(np.linalg.norm(b - a, axis=1) / step).astype(int))
    bad = 0
    for lo in range(0, len(child), 512):
        sl = slice(lo, lo + 512)
        reps = n[sl]
        t = np.concatenate([np.arange(1, k) / k for k in reps]) if reps.max() > 1 else None
        if t is None:
            continue
        edge = np.repeat(np.arange(len(reps)), reps - 1)
        q = a[sl][edge] + t[:, None] * (b[sl][edge] - a[sl][edge])
        ok = cache.cmap.in_stable(q)
        bad += len(np.unique(edge[~ok]))
    return bad


def plot(cache: StableCache, out: str | Path) -> Path:
    """PNG: the cloud around the gait cycle (PCA, coloured by tree) and the tip clouds in L
    from above (x-y) and from the side (x-z, same x axis and scale), one colour per leg,
    with the inner and outer cuboids."""
    require_matplotlib()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    P = cache.points
    mean = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - mean, full_matrices=False)
    proj = (P - mean) @ vt[:2].T
    cyc = (cache.cycle_q - mean) @ vt[:2].T
    state = cache.cmap.predict(P[:: max(1, cache.n_points // 20000)])
    tips = state.tips_in_local * 1000  # (n, L, 3) [mm]
    c = cache.constraints
    lo = np.minimum(tips.min(axis=(0, 1)), (c.centres_in_local - c.outer_half).min(0) * 1000)
    hi = np.maximum(tips.max(axis=(0, 1)), (c.centres_in_local + c.outer_half).max(0) * 1000)
    span = hi - lo + 40.0  # [mm], with a margin
    fig = plt.figure(figsize=(16, 7.5))
    grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.25), height_ratios=(span[1], span[2]))
    ax = fig.add_subplot(grid[:, 0])
    ax.scatter(proj[:, 0], proj[:, 1], c=cache.tree, s=2, cmap="turbo", alpha=0.5)
    ax.plot(*np.vstack([cyc, cyc[:1]]).T, "k-", lw=1.5, label="gait cycle")
    seeds = cyc[cache.seed_index]
    ax.plot(seeds[:, 0], seeds[:, 1], "r.", ms=6, label="seeds")
    ax.set(title=f"P: {cache.n_points:,} points, {cache.n_trees} trees (PCA of joint space)",
           xlabel="PC 1 [rad]", ylabel="PC 2 [rad]")
    ax.legend(loc="upper right")
    top = fig.add_subplot(grid[0, 1])
    side = fig.add_subplot(grid[1, 1], sharex=top)
    colours = plt.get_cmap("tab10")
    views = ((top, (0, 1), "from above (x-y)"), (side, (0, 2), "from the side (x-z)"))
    for ax, (i, j), name in views:
        for leg, leg_name in enumerate(cache.model.leg_names):
            ax.scatter(tips[:, leg, i], tips[:, leg, j], s=1, alpha=0.3, color=colours(leg % 10),
                       label=leg_name if ax is top else None)
            for half, style in ((c.inner_half, "g-"), (c.outer_half, "r--")):
                cx, cy = c.centres_in_local[leg, [i, j]] * 1000
                hx, hy = half[[i, j]] * 1000
                ax.plot([cx - hx, cx + hx, cx + hx, cx - hx, cx - hx],
                        [cy - hy, cy - hy, cy + hy, cy + hy, cy - hy], style, lw=1)
        ax.set(title=f"foot tips in L {name}; green d, red D", ylabel=f"{'xyz'[j]} [mm]",
               xlim=(lo[0] - 20, hi[0] + 20), ylim=(lo[j] - 20, hi[j] + 20))
        ax.set_aspect("equal", adjustable="box")
    side.set_xlabel("x [mm]")
    legend = top.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), markerscale=8,
                        title="leg", frameon=False)
    for handle in legend.legend_handles:
        handle.set_alpha(1.0)
    fig.tight_layout()
    out = Path(out)
    try:
        with atomic_output(out) as tmp:
            fig.savefig(tmp, dpi=110, format="png")
    finally:
        plt.close(fig)
    return out

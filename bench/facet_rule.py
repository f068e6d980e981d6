"""Benchmark: what the every-facet rule and the stability-margin default change (issue 12, item 1).

Run: ``python bench/facet_rule.py [--before REV] [--repeats N] [--quick] [--out FOLDER]``.
Writes ``facet_rule.json`` (into ``artifacts/bench/`` by default).

1. *Before and after, side by side.* The default cache is built twice in one run, each in a
   fresh subprocess with two workers, alternately ``N`` times (default 5; medians): by the
   code and config of ``REV`` (default ``main``: today's least-tilted rule, margin 0),
   unpacked with ``git archive``, and by this checkout (every facet, the new margin
   default). The states checked per point (from ``build_json``) measure the work whatever
   the load. Each side first builds a tiny cache, so that numba's compilation of its
   validity kernel (when installed) is not timed.
2. *Today's P under the new rule.* Of the points the ``REV`` build grew, how many are
   outside M_stable on some resting facet, with margin 0 and with each candidate margin;
   how many have several resting facets and how far their tilts differ.
3. *Cost of one membership test*, both rules on the same batches in this process [us per
   configuration], after a warm-up, medians of five alternating rounds (a ratio measured
   side by side).
4. *Why 5 mm.* The cycle's smallest margin, and the tip error that half a servo count on
   each joint of a leg can cause (``--count-deg``, the servo's resolution; the default
   0.293 deg is the AX-18A's 300 deg / 1024), from the legs' Jacobians along the cycle.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable
from io import BytesIO
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from typing import Annotated

import numpy as np
import typer
from _common import OUT, OutOption, bench_app, machine, write_json

ROOT = Path(__file__).resolve().parents[1]
MARGINS_MM = (0.0, 1.0, 2.0, 5.0, 10.0, 20.0)

_CHILD = """
import json, sys, time
from pathlib import Path
from hexrun import load_config
from hexcache.build import build_cache
config = load_config(sys.argv[1])
rep = build_cache(config, Path(sys.argv[2]), seeds=int(sys.argv[3]),
                  nodes_per_tree=int(sys.argv[4]), jobs=2)
print(json.dumps({"n_points": rep.n_points, "total_s": rep.total_seconds,
                  "forest_s": rep.forest_seconds, "nodes_per_s": rep.nodes_per_second}))
"""


def unpack(rev: str, folder: Path) -> Path:
    """The tree of ``rev`` in ``folder`` (``git archive``)."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev],
                          capture_output=True, check=True).stdout
    with tarfile.open(fileobj=BytesIO(data)) as tar:
        tar.extractall(folder, filter="data")
    return folder


def build(code: Path, out: Path, seeds: int, nodes: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(code)}
    proc = subprocess.run([sys.executable, "-c", _CHILD,
                           str(code / "configs" / "phantomx_tripod.toml"), str(out), str(seeds),
                           str(nodes)], capture_output=True, text=True, check=True, cwd=code,
                          env=env)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def per_config_us(fn: Callable[[np.ndarray], object], Q: np.ndarray, repeats: int = 7) -> float:
    fn(Q[:64])
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(Q)
        runs.append((time.perf_counter() - t0) / len(Q) * 1e6)
    return float(np.median(runs))


app = bench_app(__doc__)


@app.command()
def main(before: Annotated[str, typer.Option(help="The revision to compare with.")] = "main",
         quick: Annotated[bool, typer.Option(help="Smaller caches (12 x 200).")] = False,
         count_deg: Annotated[float, typer.Option(help="The servo's resolution [deg].")]
         = 300 / 1024,
         repeats: Annotated[int, typer.Option(help="Alternating builds per side.")] = 5,
         out: OutOption = OUT) -> dict:
    from hexrun.artefact.reader import load
    from hexrun.model.constraints import ConstraintMap

    seeds, nodes = (12, 200) if quick else (48, 500)
    runs: dict[str, list[dict]] = {"before": [], "after": []}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        old_code = unpack(before, folder / "before")
        for code in (old_code, ROOT):  # numba compiles (or loads) each tree's kernel first
            build(code, folder / "warm-up.h5", 2, 10)
        for _ in range(repeats):  # alternate, so that a busy spell hits both
            runs["before"].append(build(old_code, folder / "before.h5", seeds, nodes))
            runs["after"].append(build(ROOT, folder / "after.h5", seeds, nodes))
        today = load(folder / "before.h5", check_points="none")
        after = load(folder / "after.h5", check_points="none")
    t_before, t_after = ({key: float(np.median([r[key] for r in runs[side]]))
                          for key in runs[side][0]} for side in ("before", "after"))
    for side, cache in (("before", today), ("after", after)):  # work, whatever the load
        (t_before if side == "before" else t_after).update(
            states_checked_per_point=cache.build["states_checked"] / cache.n_points,
            motions_checked_per_point=cache.build["motions_checked"] / cache.n_points,
            validity_checks=cache.build.get("validity_checks", "numpy"))
    assert not today.cmap.every_facet and after.cmap.every_facet
    P = today.points
    c = today.cmap
    legacy = c.with_facet_rule(False)
    removed = {}
    for mm in MARGINS_MM:
        rule = ConstraintMap(c.model, c.constraints, c.support.contact_tol, mm / 1000)
        old_rule = rule.with_facet_rule(False)
        removed[f"{mm:g}"] = {"every_facet": int((~rule.in_stable(P)).sum()),
                              "least_tilted_facet": int((~old_rule.in_stable(P)).sum())}
    st = c.with_facet_rule(True).predict(P)
    sup = st.support
    tilt = np.hypot(sup.facet_roll - sup.roll[sup.facet_row],
                    sup.facet_pitch - sup.pitch[sup.facet_row])
    worst = np.maximum.reduceat(tilt, st.facets.starts(len(P)))
    several = worst > 1e-9
    # 3. cost per configuration, both rules, the same batches
    Q = P[np.random.default_rng(0).choice(len(P), 8192, replace=False)]
    new_rule = after.cmap
    old_rule_map = new_rule.with_facet_rule(False)
    per_config_us(new_rule.in_stable, Q)  # warm-up (the first calls of a process are slower)
    rounds = [(per_config_us(new_rule.in_stable, Q), per_config_us(old_rule_map.in_stable, Q))
              for _ in range(5)]  # alternating rounds
    us_new = float(np.median([r[0] for r in rounds]))
    us_old = float(np.median([r[1] for r in rounds]))
    # 4. margins along the cycle; tip error of half a servo count per joint
    cyc = new_rule.predict(after.cycle_q, with_margin=True).support.margin
    J = after.model.tip_jacobians(after.cycle_q)  # (n, L, 3, J) [m/rad]
    lever = np.linalg.norm(J, axis=2).sum(axis=2)  # (n, L) sum over a leg's joints [m/rad]
    tip_err = float(lever.max() * np.radians(count_deg) / 2)
    payload = {
        "machine": machine(), "quick": quick, "before": before, "seeds": seeds,
        "nodes_per_tree": nodes,
        "build": {"before": t_before, "after": t_after, "runs": runs, "repeats": repeats,
                  "forest_s_ratio": t_after["forest_s"] / t_before["forest_s"],
                  "states_checked_ratio": t_after["states_checked_per_point"]
                  / t_before["states_checked_per_point"]},
        "todays_P": {
            "n_points": len(P), "removed_by_margin_mm": removed,
            "with_several_facets": int(several.sum()),
            "facet_tilt_difference_deg": {
                "median": float(np.degrees(np.median(worst[several]))),
                "max": float(np.degrees(worst.max()))},
            "legacy_check_all_inside": bool(legacy.in_stable(P).all())},
        "in_stable_us_per_config": {"every_facet": us_new, "least_tilted_facet": us_old,
                                    "ratio": us_new / us_old},
        "margin_default": {"chosen_mm": new_rule.min_margin * 1000,
                           "cycle_min_margin_mm": float(cyc.min() * 1000),
                           "servo_count_deg": count_deg,
                           "tip_error_half_count_mm": tip_err * 1000},
    }
    r0, r5 = removed["0"], removed[f"{new_rule.min_margin * 1000:g}"]
    print(f"build ({seeds} x {nodes}, 2 jobs, median of {repeats}): forest before "
          f"{t_before['forest_s']:.1f} s, after {t_after['forest_s']:.1f} s "
          f"(x{payload['build']['forest_s_ratio']:.2f}); states checked per point "
          f"{t_before['states_checked_per_point']:.1f} -> "
          f"{t_after['states_checked_per_point']:.1f}")
    print(f"today's P: {r0['every_facet']} of {len(P)} points outside M_stable on some facet "
          f"(margin 0); {r5['every_facet']} with the {new_rule.min_margin * 1000:g} mm margin "
          f"({r5['least_tilted_facet']} with that margin on the least tilted facet alone)")
    print(f"{int(several.sum())} points have several resting facets, tilts differing by "
          f"median {payload['todays_P']['facet_tilt_difference_deg']['median']:.1f} deg, "
          f"max {payload['todays_P']['facet_tilt_difference_deg']['max']:.1f} deg")
    print(f"in_stable: {us_new:.2f} us/config every facet, {us_old:.2f} least tilted "
          f"(x{us_new / us_old:.2f})")
    print(f"cycle's least margin {cyc.min() * 1000:.0f} mm; half a {count_deg:g} deg count on "
          f"each joint of a leg moves its tip up to {tip_err * 1000:.1f} mm")
    print(f"wrote {write_json(out, 'facet_rule.json', payload)}")
    return payload


if __name__ == "__main__":
    app()

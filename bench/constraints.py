"""Benchmark: membership of M_constr / M_stable, batched and single calls, one core.

Run: ``python bench/constraints.py [CONFIG] [--out FOLDER]``. Prints a table and writes
``constraints.json`` (into ``artifacts/bench/`` by default). Targets (issue #2): >= 100,000
configurations/s batched and <= 20 us per single call.

Two kinds of membership are measured:
- *predicted*: orientation predicted from the model's support plane (planning, the
  validity check of hexcache build and recovery), M_stable in mode "both";
- *measured*: orientation given (the run-time detector), M_constr in each mode.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from _common import CONFIG, OUT, ConfigArg, OutOption, bench_app, machine, per_call_us, write_json

from hexrun import build_robot, load_config

app = bench_app(__doc__)


@app.command()
def main(config_path: ConfigArg = CONFIG, out: OutOption = OUT) -> dict:
    robot = build_robot(load_config(config_path))
    cmap = robot.cmap
    rng = np.random.default_rng(0)
    n_max = 100_000
    Q = robot.q_nominal + rng.normal(0.0, 0.05, (n_max, robot.model.nq))
    roll = rng.normal(0.0, 0.04, n_max)
    pitch = rng.normal(0.0, 0.04, n_max)
    rows = []

    for n in (1, 16, 256, 4096, n_max):
        t = per_call_us(lambda n=n: cmap.in_stable(Q[:n]), calls=max(1, 20_000 // n), repeats=5)
        rows.append({"what": "predicted M_stable (both), batch", "n": n,
                     "configs_per_s": n / (t["median_us"] * 1e-6), **t})
    for n in (1, 256, 4096, n_max):
        def measured(n: int = n) -> object:
            return cmap.constraints.contains(cmap.measured(Q[:n], roll[:n], pitch[:n]),
                                             inner=False)
        t = per_call_us(measured, calls=max(1, 20_000 // n), repeats=5)
        rows.append({"what": "measured M_constr (both), batch", "n": n,
                     "configs_per_s": n / (t["median_us"] * 1e-6), **t})
    for mode in ("tips", "orientation", "both"):
        cm = cmap.with_mode(mode)
        q0, r0, p0 = Q[0], float(roll[0]), float(pitch[0])
        t = per_call_us(lambda cm=cm, q0=q0, r0=r0, p0=p0: cm.contains_measured(q0, r0, p0),
                        calls=20_000, repeats=7)
        rows.append({"what": f"measured M_constr ({mode}), single call", "n": 1,
                     "configs_per_s": 1 / (t["median_us"] * 1e-6), **t})
    t = per_call_us(lambda: robot.model.tips_single(Q[0]), calls=20_000, repeats=7)
    rows.append({"what": "FK of 6 tips, single call", "n": 1,
                 "configs_per_s": 1 / (t["median_us"] * 1e-6), **t})

    batched = max(r["configs_per_s"] for r in rows if r["what"].startswith("predicted"))
    single = next(r["median_us"] for r in rows
                  if r["what"] == "measured M_constr (both), single call")
    summary = {
        "predicted_batched_configs_per_s": batched,
        "target_batched_configs_per_s": 100_000,
        "measured_single_call_us": single,
        "target_single_call_us": 20.0,
    }
    print(f"{'what':42s} {'n':>7s} {'median us/call':>15s} {'configs/s':>12s}")
    for r in rows:
        print(f"{r['what']:42s} {r['n']:7d} {r['median_us']:15.1f} {r['configs_per_s']:12,.0f}")
    print(f"\nbatched (predicted) {batched:,.0f} configs/s (target >= 100,000); "
          f"single measured call {single:.1f} us (target <= 20)")
    payload = {"machine": machine(), "config": str(config_path), "rows": rows, "summary": summary}
    path = write_json(out, "constraints.json", payload)
    print(f"wrote {path}")
    return payload


if __name__ == "__main__":
    app()

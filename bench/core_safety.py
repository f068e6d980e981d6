"""Benchmark: hexrun's core safety (issue 12, items 2, 3 and 5) on the default cache.

Run: ``python bench/core_safety.py [ARTEFACT] [--quick] [--out FOLDER]``. Writes
``core_safety.json`` (into ``artifacts/bench/`` by default). Synthetic sensor streams
(``hexsim.synthetic.slope_streams``):
the gait cycle's joints at 35 Hz, an IMU at 100 Hz seeing the body on tilted ground, with
0.1 deg of IMU noise.

1. *False detections on slopes*: 60 s walks (20 s with ``--quick``) on 0, 5 and 10 deg of
   roll, pitch and both, and walking onto 10 deg of roll within 10 s, with the ground
   estimate and with the paper's level L, side by side.
2. *Slips on a 10 deg slope*: stance feet displaced 50-70 mm along the ground after 3 s of
   walking; detected, resumed, t_rec, on the slope and on level ground.
3. *A tilt the legs cannot fix*: after a second of walking the IMU holds 7 deg of roll no
   leg motion changes; planning attempts, executed paths and time to the terminal
   decision, with the paths executed and with an executor that never moves; and the same
   stream with the terminal bounds out of reach (the behaviour before them) for 2 s.
4. *Tick cost* of stable walking with and without the ground estimate: the median call
   [us] of each run, medians of repeated runs side by side.
5. *Planning work*: RRT-Connect iterations a solved attempt needs (synthetic slips, three
   candidates each, no iteration cap), against ``plan_iterations``.
6. *A mismatched artefact*: a cache built with ``--mode tips`` and no margin; its points
   outside M_stable of a runtime in mode ``both``.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Annotated, Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import typer
from _common import ARTEFACT, OUT, ArtefactArg, OutOption, bench_app, machine, write_json

import hexsim.synthetic.sensor_streams as ss
import hexsim.synthetic.slope_streams as sl

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "phantomx_tripod.toml"
NOISE = math.radians(0.1)  # [rad] IMU noise


def slopes(cache: Any, seconds: float) -> list[dict[str, Any]]:
    from hexrun.config import RuntimeConfig
    from hexrun.stabiliser import Stabiliser

    cases = [(f"{kind} {deg:g} deg", sl.tilt(*(a * deg for a in axes)))
             for deg in (0.0, 5.0, 10.0)
             for kind, axes in (("roll", (1, 0)), ("pitch", (0, 1)),
                                ("both", (1 / math.sqrt(2), 1 / math.sqrt(2))))]
    rows = []
    for name, R in [*cases, ("onto 10 deg of roll in 10 s", None)]:
        row: dict[str, Any] = {"case": name, "walk_s": seconds}
        for estimate in (True, False):
            stab = Stabiliser(cache, RuntimeConfig(estimate_ground=estimate))
            stream = sl.Stream(stab, cache, imu_noise=NOISE, seed=1)
            slope = (lambda t, R=R: R) if R is not None else \
                (lambda t: sl.tilt(min(max(t - 2.0, 0.0), 10.0)))
            stream.run(seconds, sl.gait(cache), sl.on(cache, slope))
            row["estimated" if estimate else "level_L"] = sl.summary(stab)
            stab.close()
        rows.append(row)
        print(f"{name:28s} false detections: {row['estimated']['detected']:3d} with the ground "
              f"estimate, {row['level_L']['detected']:3d} with a level L", flush=True)
    return rows


def slips(cache: Any, n: int) -> dict[str, Any]:
    from hexrun.config import RuntimeConfig
    from hexrun.stabiliser import Kind, Stabiliser

    out = {}
    for name, R in (("level", np.eye(3)), ("10 deg both", sl.tilt(7.07, 7.07))):
        rng = np.random.default_rng(3)
        detected = resumed = 0
        t_rec = []
        for _ in range(n):
            stab = Stabiliser(cache, RuntimeConfig())
            stream = sl.Stream(stab, cache, imu_noise=NOISE, seed=int(rng.integers(1 << 30)))
            imu = sl.on(cache, lambda t, R=R: R)
            stream.run(3.0 + rng.uniform(0, 1.5), sl.gait(cache), imu)
            stream.held = ss.slip(cache, stream.q, rng)
            decisions = stream.run(5.0, sl.gait(cache), imu)
            detected += stab.log.counts["detected"] >= 1
            done = [d for d in decisions if d.kind is Kind.RESUME]
            resumed += bool(done)
            t_rec += [d.t - d.t_detect for d in done[:1]]
            stab.close()
        out[name] = {"slips": n, "detected": detected, "resumed": resumed,
                     "t_rec_median_s": float(np.median(t_rec)) if t_rec else math.nan}
        print(f"slips on {name}: {detected}/{n} detected, {resumed}/{n} resumed, t_rec median "
              f"{out[name]['t_rec_median_s']:.2f} s", flush=True)
    return out


def persistent_tilt(cache: Any) -> dict[str, Any]:
    from hexrun.config import RuntimeConfig
    from hexrun.stabiliser import Kind, Stabiliser

    never = {"recovery_max_plans": 10**9, "recovery_max_paths": 10**9,
             "recovery_max_time": 1e9, "recovery_tilt_paths": 10**9}
    out = {}
    for name, execute, overrides, seconds in (
            ("paths executed", True, {}, 12.0), ("joints still", False, {}, 12.0),
            ("bounds out of reach, paths executed", True, never, 2.0),
            ("bounds out of reach, joints still", False, never, 2.0)):
        cfg = RuntimeConfig(**overrides)
        stab = Stabiliser(cache, cfg)
        stream = sl.Stream(stab, cache, imu_noise=NOISE)
        stream.run(1.0, sl.gait(cache), sl.on(cache, lambda t: np.eye(3)))
        stream.held, stream.execute = stream.q, execute
        wall0 = time.perf_counter()
        decisions = stream.run(seconds, sl.gait(cache), lambda t, q: sl.tilt(7.0))
        wall = time.perf_counter() - wall0
        t_detect = float(stab.log.last["detected"]["t"]) if stab.log.counts["detected"] \
            else math.nan
        terminal = next((d for d in decisions if d.terminal), None)
        row: dict[str, Any] = {**sl.summary(stab), "stream_s": seconds,
                               "holds": sl.count(decisions, Kind.HOLD)}
        if terminal is not None:
            row.update(terminal_after_s=terminal.t - t_detect,
                       planning_attempts=terminal.planning_calls,
                       executed_paths=terminal.executed_paths, reason=terminal.reason)
        row["wall_s"] = wall
        out[name] = row
        print(f"7 deg tilt, {name}: " + (
            f"terminal after {row['terminal_after_s']:.2f} s, {row['planning_attempts']} "
            f"planning attempts, {row['executed_paths']} paths" if terminal is not None else
            f"no terminal decision in {seconds:g} s: {row['attempt']} planning attempts, "
            f"{row['executed']} paths, {row['holds']} holds"), flush=True)
        stab.close()
    return out


def tick_cost(cache: Any, seconds: float, repeats: int = 5) -> dict[str, Any]:
    from hexrun.config import RuntimeConfig
    from hexrun.stabiliser import Stabiliser

    runs: dict[str, list[float]] = {"estimated": [], "level_L": []}
    for _ in range(repeats):  # alternate, so that a busy spell hits both
        for key, estimate in (("estimated", True), ("level_L", False)):
            stab = Stabiliser(cache, RuntimeConfig(estimate_ground=estimate))
            stream = sl.Stream(stab, cache)
            stream.run(seconds, sl.gait(cache), sl.on(cache, lambda t: np.eye(3)))
            runs[key].append(float(np.median(stream.call_times)) * 1e6)
            stab.close()
    med = {k: float(np.median(v)) for k, v in runs.items()}
    ratio = med["estimated"] / med["level_L"]
    print(f"stable walking, median us per call: {med['estimated']:.0f} with the ground "
          f"estimate, {med['level_L']:.0f} without (x{ratio:.2f})")
    return {"median_us_per_call": med, "runs": runs, "ratio": med["estimated"] / med["level_L"]}


def planning_work(cache: Any, n: int) -> dict[str, Any]:
    from _slips import synthetic_slips

    from hexrun.config import RuntimeConfig
    from hexrun.recovery import RecoveryPlanner, build_recovery_problem

    rng = np.random.default_rng(0)
    pl = RecoveryPlanner(cache.cmap, seed=0, straight_line_first=False, max_iterations=10**7)
    iterations, statuses = [], []
    for s in synthetic_slips(cache, n, seed=0):
        near = cache.index.query_radius(s.q_pre, 0.15)
        for goal in cache.points[rng.choice(near, size=min(3, len(near)), replace=False)]:
            p = build_recovery_problem(cache.cmap, s.q, s.roll, s.pitch, goal,
                                       check_step=cache.build["check_step_rad"])
            r = pl.plan(p, 60.0)
            statuses.append(r.status)
            if r.status == "solved":
                iterations.append(r.iterations)
    pl.close()
    its = np.array(iterations)
    cap = RuntimeConfig().plan_iterations
    out = {"attempts": len(statuses), "solved": len(its),
           "iterations": {q: float(np.percentile(its, p)) for q, p in
                          (("median", 50), ("p90", 90), ("p99", 99), ("max", 100))},
           "plan_iterations": cap, "over_the_cap": int((its > cap).sum())}
    print(f"RRT-Connect iterations of {len(its)} solved attempts: median "
          f"{out['iterations']['median']:.0f}, p90 {out['iterations']['p90']:.0f}, p99 "
          f"{out['iterations']['p99']:.0f}, max {out['iterations']['max']:.0f}; "
          f"{out['over_the_cap']} over plan_iterations = {cap}")
    return out


def mismatch() -> dict[str, Any]:
    from hexcache.build import build_cache
    from hexrun.artefact.reader import load
    from hexrun.config import RuntimeConfig, config_from_dict
    from hexrun.errors import ConstraintMismatchError
    from hexrun.stabiliser import Stabiliser

    data = tomllib.loads(CONFIG.read_text(encoding="utf-8"))
    data["constraints"]["min_stability_margin_mm"] = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "tips.h5"
        build_cache(config_from_dict(data, CONFIG.parent), out, seeds=16, nodes_per_tree=100,
                    jobs=2, mode="tips")
        cache = load(out)
        outside = int((~cache.cmap.with_mode("both").in_stable(cache.points)).sum())
        try:
            Stabiliser(cache, RuntimeConfig(mode="both")).close()
            message = ""
        except ConstraintMismatchError as exc:
            message = str(exc)
    print(f"a --mode tips cache: {outside} of {cache.n_points} points outside M_stable of a "
          f"mode-both runtime; refused: {bool(message)}")
    return {"n_points": cache.n_points, "outside_runtime_m_stable": outside,
            "refused": bool(message), "message": message}


app = bench_app(__doc__)


@app.command()
def main(artefact: ArtefactArg = ARTEFACT,
         quick: Annotated[bool, typer.Option(help="Shorter walks, fewer slips.")] = False,
         out: OutOption = OUT) -> dict[str, Any]:
    from hexrun.artefact.reader import load

    mismatched = mismatch()  # first: it builds a cache, in workers forked from this process,
    cache = load(artefact)  # whose OMPL generator must not have been used yet
    payload = {
        "machine": machine(), "quick": quick, "artefact": str(artefact),
        "imu_noise_deg": math.degrees(NOISE),
        "slopes": slopes(cache, 20.0 if quick else 60.0),
        "slips_on_slope": slips(cache, 6 if quick else 20),
        "persistent_tilt": persistent_tilt(cache),
        "tick_cost": tick_cost(cache, 3.0 if quick else 10.0, 3 if quick else 5),
        "planning_work": planning_work(cache, 40 if quick else 120),
        "mismatch": mismatched,
    }
    print(f"wrote {write_json(out, 'core_safety.json', payload)}")
    return payload


if __name__ == "__main__":
    app()

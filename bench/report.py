"""The measured targets: docs/measurements.md generated from the benchmarks' JSON.

Run: ``python bench/report.py [RESULTS] [--out FOLDER]``: reads ``RESULTS/*.json`` (default
``bench/results/``, the reference run's outputs) and writes ``measurements.md`` into
``--out`` (default ``docs/``). Each row of the table is declared once below: the script that
measures it, the figure read from its JSON, the target and whether it is met. A test checks
that the committed docs/measurements.md is what this script makes of the committed results.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, NamedTuple

import typer
from _common import REPO, RESULTS, bench_app, write_text

Results = dict[str, dict[str, Any]]


class Figure(NamedTuple):
    """What a row shows: the figure and whether the target is met (None: not a pass/fail)."""

    text: str
    met: bool | None


class Row(NamedTuple):
    """One measured target: ``figure`` reads it from ``results[source]``."""

    what: str
    script: str
    source: str  # the JSON file in the results folder
    target: str
    figure: Callable[[dict[str, Any]], Figure]


def _n(x: float, digits: int = 0) -> str:
    return f"{x:,.{digits}f}"


def _by_cloud(rows: list[dict[str, Any]], fn: Callable[[dict[str, Any]], float],
              fmt: str) -> str:
    return ", ".join(format(fn(r), fmt) for r in rows)


def _clouds(d: dict[str, Any]) -> str:
    return "; ".join(r["cloud"] for r in d["rows"])


def _constraints_batched(d: dict[str, Any]) -> Figure:
    s = d["summary"]
    v = s["predicted_batched_configs_per_s"]
    return Figure(f"{_n(v)} configs/s", v >= s["target_batched_configs_per_s"])


def _constraints_single(d: dict[str, Any]) -> Figure:
    s = d["summary"]
    v = s["measured_single_call_us"]
    return Figure(f"{v:.1f} µs", v <= s["target_single_call_us"])


def _build_default(d: dict[str, Any]) -> Figure:
    s = d["summary"]
    cold, warm = s["default_build_cold_process_s"], s["default_build_warm_process_s"]
    return Figure(f"{cold:.1f} s after a fresh install (numba's compile included), {warm:.1f} s "
                  "later", cold <= s["target_default_build_s"])


def _build_rate(d: dict[str, Any]) -> Figure:
    s = d["summary"]
    v = s["nodes_per_s_per_core_jobs1"]
    return Figure(f"{_n(v)} nodes/s per core ({s['kernel_over_numpy_jobs1']:.1f}× hexrun's numpy "
                  f"checks: {_n(s['nodes_per_s_per_core_jobs1_numpy'])})",
                  v >= s["target_nodes_per_s_per_core"])


def _build_baseline(d: dict[str, Any]) -> Figure:
    s = d["summary"]
    v = s["forest_over_baseline_cpu"]
    return Figure(f"{v:.0f}× per CPU-second ({s['forest_over_baseline']:.0f}× in wall time; "
                  f"{s['forest_over_baseline_cpu_numpy']:.0f}× with numpy checks on both sides)",
                  v >= s["target_forest_over_baseline"])


def _build_million(d: dict[str, Any]) -> Figure:
    s = d["summary"]
    v = s["million_process_s"]
    return Figure(f"{v:.0f} s ({_n(s['million_points'])} points)",
                  v <= s["target_million_build_s"])


def _tick(d: dict[str, Any]) -> Figure:
    t = d["stable_tick"]
    med, p99, imu = t["stable_tick_us"]["median"], t["stable_tick_us"]["p99"], \
        t["imu_call_us"]["median"]
    other = "".join(
        f"; {name} path: {r['stable_tick_us']['median']:.0f} µs, the IMU call "
        f"{r['imu_call_us']['median']:.0f} µs "
        f"({r['stable_tick_us']['median'] / r['imu_call_us']['median']:.1f}×)"
        for name, r in t.get("other_paths", {}).items())
    path = f"{t['kernels']} path: " if "kernels" in t else ""
    return Figure(f"{path}median {med:.0f} µs, p99 {p99:.0f} µs; the IMU call {imu:.0f} µs in "
                  f"the same run ({med / imu:.1f}×){other}",
                  med <= t["targets_us"]["median"] and p99 <= t["targets_us"]["p99"])


def _motion_cost(d: dict[str, Any]) -> Figure:
    t = d["stable_tick"]
    cost = t.get("motion_relative_cost")
    if not isinstance(cost, dict):
        return Figure("not measured (runtime.json predates it)", False)
    first = t["kernels"]
    fixed = t["fixed_cuboids"]
    text = "; ".join(f"{path} path {r:.2f}× "
                     f"({fixed[path]['stable_tick_us']['median']:.0f} µs fixed)"
                     for path, r in cost.items())
    return Figure(text, cost[first] <= 1.2)


def _list_share(d: dict[str, Any]) -> Figure:
    rows = d["rows"]
    return Figure(f"with the pools: {_by_cloud(rows, lambda r: r['pools']['list_us'], '.0f')} µs;"
                  f" the whole KD-tree every tick: "
                  f"{_by_cloud(rows, lambda r: r['tree']['list_us'], '.0f')} µs "
                  f"({_clouds(d)})", None)


def _tick_over_detection(d: dict[str, Any]) -> Figure:
    rows = d["rows"]
    target = d["target_tick_over_detection_only"]
    return Figure(f"{_by_cloud(rows, lambda r: r['pools']['tick_over_detection_only'], '.2f')}×"
                  f" (the whole tree: "
                  f"{_by_cloud(rows, lambda r: r['tree']['tick_over_detection_only'], '.2f')}×)",
                  all(r["pools"]["tick_over_detection_only"] <= target for r in rows))


def _tick_over_imu(d: dict[str, Any]) -> Figure:
    rows = d["rows"]
    return Figure(f"{_by_cloud(rows, lambda r: r['pools']['tick_over_imu'], '.1f')}×",
                  all(r["pools"]["tick_over_imu"] <= 1.5 for r in rows))


def _kd_query(d: dict[str, Any]) -> Figure:
    rows = d["rows"]
    ratios = _by_cloud(rows, lambda r: r["ckdtree_query_us"] / r["kdindex_query_us"], ".1f")
    return Figure(f"{ratios}× faster than cKDTree ({rows[0]['kdindex_query_us']:.0f} against "
                  f"{rows[0]['ckdtree_query_us']:.0f} µs at {_n(rows[0]['n_points'])} points)",
                  all(r["kdindex_query_us"] < r["ckdtree_query_us"] for r in rows))


def _index(d: dict[str, Any]) -> Figure:
    row = next(r for r in d["rows"] if r["cloud"] == "default" and r["r"] == 0.15)
    v = row["kdindex"]["median_us"]
    return Figure(f"median {v:.0f} µs at {_n(row['n_points'])} points, r = 0.15 "
                  f"(cKDTree {row['ckdtree']['median_us']:.0f} µs)", v <= 30.0)


def _recover_call(d: dict[str, Any]) -> Figure:
    rc = d["recover_call"]
    parts = [f"{name}: median {r['median_ms']:.1f} ms, p99 {r['p99_ms']:.1f} ms"
             for name, r in rc["calls"].items()]
    first = next(iter(rc["calls"].values()))
    return Figure(f"{'; '.join(parts)}; the tutorial's slip {first['tutorial_slip_ms']:.0f} ms "
                  f"({rc['workload']['slips']} slips)",
                  first["median_ms"] <= rc["targets_ms"]["median"]
                  and first["p99_ms"] <= rc["targets_ms"]["p99"])


def _recovery(d: dict[str, Any]) -> Figure:
    rec = d["recovery"]
    h, rrt = rec["planners"]["hexrun"], rec["planners"]["hexrun_rrt"]
    t = rec["targets"]
    return Figure(f"{h['success_rate']:.0%} of {h['slips']}, median {h['median_ms']:.2f} ms, p95 "
                  f"{h['p95_ms']:.2f} ms; without the straight segment median "
                  f"{rrt['median_ms']:.1f} ms",
                  h["success_rate"] >= t["success_rate"] and h["median_ms"] <= t["median_ms"])


def _plain_ompl(d: dict[str, Any]) -> Figure:
    rec = d["recovery"]
    v = rec["median_ratio_plain_over_hexrun"]
    if "median_ratio_plain_over_hexrun_numpy" not in rec:
        return Figure(f"{v:.1f}× slower than hexrun, same run", v >= 5.0)
    return Figure(f"{v:.1f}× slower than hexrun ({rec['kernels']} path), "
                  f"{rec['median_ratio_plain_over_hexrun_numpy']:.1f}× than its numpy path, "
                  f"same run", v >= 5.0)


def _compile(d: dict[str, Any]) -> Figure:
    c = d.get("compile")
    if c is None or not c["numba"]:
        return Figure("not measured", None)
    return Figure(f"{c['cold_cache_s']:.1f} s with an empty numba cache, {c['warm_cache_s']:.2f} s"
                  f" with it filled (a planner made in a fresh process, numba's import "
                  f"included; medians of {c['runs']})", None)


def _million_load(d: dict[str, Any]) -> Figure:
    m = d.get("import_load_memory_1000000")
    if m is None:
        return Figure("not measured", None)
    if "robot_load_s" not in m:  # measured before the robot's load existed
        return Figure(f"load {m['load_s']:.2f} s (median of {m['runs']} processes), "
                      f"{m['rss_after_load_mb']:.0f} MB resident",
                      m["load_s"] <= 1.0 and m["rss_after_load_mb"] <= 300)
    compiled = m.get("robot_rss_with_compiled_planner_mb")
    b = m.get("before")
    before = "" if b is None else (
        f"; before ({b['revision']}, the same rounds) {b['robot_load_s']:.2f} s, "
        f"{b['robot_rss_after_load_mb']:.0f} MB: "
        f"{m['robot_load_s'] / b['robot_load_s']:.2f}× the time, "
        f"{m['robot_rss_after_load_mb'] / b['robot_rss_after_load_mb']:.2f}× the memory")
    return Figure(f"the robot's load (forest=False) {m['robot_load_s']:.2f} s, "
                  f"{m['robot_rss_after_load_mb']:.0f} MB resident"
                  + (f" ({compiled:.0f} MB with the compiled path's planner)" if compiled
                     else "")
                  + f"; the full load {m['load_s']:.2f} s, {m['rss_after_load_mb']:.0f} MB"
                  + before + f" (medians of {m['runs']} processes each, alternating)",
                  m["robot_load_s"] <= 1.0 and m["robot_rss_after_load_mb"] <= 300)


def _load(d: dict[str, Any]) -> Figure:
    m = d["import_load_memory"]
    return Figure(f"load {m['load_s'] * 1e3:.0f} ms, `import hexrun` "
                  f"{m['import_hexrun_s'] * 1e3:.0f} ms",
                  m["load_s"] <= 0.1 and m["import_hexrun_s"] <= 0.1)


def _predict(d: dict[str, Any]) -> Figure:
    w, wo = d["predict"]["with_margin"], d["predict"]["without_margin"]
    small = [w[k]["median_us"] for k in ("1", "2", "4", "8", "16", "32")]
    return Figure(f"{w['1']['median_us']:.0f} µs for 1 configuration, "
                  f"{w['32']['median_us']:.0f} µs for 32 with margins "
                  f"({wo['32']['median_us']:.0f} µs without); "
                  f"{w['1024']['per_state_us']:.1f} µs per configuration at 1024",
                  max(small) <= 50.0)


def _validity(d: dict[str, Any]) -> Figure:
    v = d["validity"]
    return Figure(f"{v['1']['median_us']:.0f} µs for 1 state, {v['33']['median_us']:.0f} µs for "
                  "one 33-state edge", v["1"]["median_us"] <= 150.0)


def _fuzz(d: dict[str, Any]) -> Figure:
    f = d["fuzz"]
    return Figure(f"{_n(f['cases'])} mutated artefacts, {f['n_failures']} failures",
                  f["n_failures"] == 0)


def _ticks(d: dict[str, Any]) -> Figure:
    t = d["ticks"]
    return Figure(f"{_n(t['sequences'])} sequences, {t['n_violations']} violations; largest call "
                  f"{t['call_ms']['max']:.0f} ms", t["n_violations"] == 0)


def _long_run(d: dict[str, Any]) -> Figure:
    r = d["long_run"]
    rss = r["rss_kib"]
    return Figure(f"{r['simulated_s']:.0f} s simulated, {r['slips']} slips, "
                  f"{r['not_recovered']} not recovered; VmRSS {rss['start']:,} → {rss['end']:,}"
                  f" KiB; stable list at most {r['stable_list_max']} (bound "
                  f"{r['stable_list_bound']}); {len(r['leak_lines'])} leak lines",
                  not r["not_recovered"] and not r["leak_lines"]
                  and r["stable_list_max"] <= r["stable_list_bound"])


def _mutation(d: dict[str, Any]) -> Figure:
    s = d["summary"]
    score = s["caught"] / s["judged"]
    worst = min(d["modules"].items(), key=lambda kv: kv[1]["score"] if kv[1]["score"]
                is not None else 1.0)
    sample = f"a sample of {d['sample']} a module" if d["sample"] else "every mutant"
    return Figure(f"{s['caught']} of {s['judged']} caught ({100 * score:.0f} %; {sample}, "
                  f"{len(d['modules'])} modules; lowest {worst[0]} "
                  f"{100 * (worst[1]['score'] or 0):.0f} %)", score >= s["target_score"])


def _false_alarms(d: dict[str, Any]) -> Figure:
    t, straight = d["total"], d["by_gait_and_class"]
    clean = [g for g, c in straight.items() if "straight" in c
             and c["straight"]["episodes"] + c["straight"]["faults"] == 0]
    return Figure(f"{_n(t['episodes'])} detections, {_n(t['recover'])} `recover` decisions, "
                  f"{t['faults']} faults in {_n(t['seconds'])} s of walking "
                  f"({t['runs_with_a_false_decision']} of {t['runs']} runs; straight: "
                  f"0 in {', '.join(clean) or 'none'})",
                  t["episodes"] + t["faults"] == 0)


def _learnt_limits(d: dict[str, Any]) -> Figure:
    parts, met = [], True
    for noise, row in d["summary"].items():
        f, le = row["fixed"], row["learnt"]
        by = "slips_sliding_30_mm_detected_by_30_mm"
        parts.append(f"{noise}: false detections {f['false_detections']} fixed, "
                     f"{le['false_detections']} learnt; slips flagged by 30 mm {f[by]} / "
                     f"{le[by]} of {le['slips_sliding_30_mm']}")
        met = met and le["false_detections"] == 0 and le[by] == le["slips_sliding_30_mm"]
    return Figure("; ".join(parts) + f" (learnt median at x3 "
                  f"{d['summary']['x3']['learnt']['slid_at_detection_median_mm']:.0f} mm)", met)


def _ros2_loop(d: dict[str, Any]) -> Figure:
    lat = d["latency"]
    return Figure(f"{len(d['trials'])} plate trials over DDS equal to in process: "
                  f"{'yes' if d['all_same'] else 'no'}; replays equal: "
                  f"{'yes' if d['all_replays_equal'] else 'no'}; message to status median "
                  f"{lat['median_ms']:.1f} ms, p99 {lat['p99_ms']:.1f} ms "
                  f"({_n(lat['messages'])} messages)", d["all_same"] and d["all_replays_equal"])


def _slips_off_cycle(d: dict[str, Any]) -> Figure:
    s = d["slip_summary"]
    med, worst = s["slid_at_detection_median_mm"], s["slid_at_detection_max_mm"]
    travel = f", foot travel {med:.0f} mm median ({worst:.0f} max)" if med is not None else ""
    return Figure(f"{s['detected']} of {s['slips']} detected{travel}; "
                  f"{s['false_before_onset']} false before the onset",
                  s["detected"] == s["slips"] and med is not None and med <= 20.0)


ROWS = (
    Row("M_stable membership, orientation predicted, batched", "constraints.py",
        "constraints.json", "≥ 100,000 configs/s", _constraints_batched),
    Row("M_constr detector, measured orientation, single call", "constraints.py",
        "constraints.json", "≤ 20 µs", _constraints_single),
    Row("default build, 48 × 500 nodes, 2 jobs, the whole `hexcache build` process",
        "build.py", "build.json", "≤ 10 s", _build_default),
    Row("forest growth, 1 job", "build.py", "build.json", "≥ 5,000 nodes/s per core",
        _build_rate),
    Row("forest against rejection sampling in the cycle's joint box, same checks", "build.py",
        "build.json", "≥ 100×", _build_baseline),
    Row("10⁶-point cache, 400 seeds × 2,500 nodes, 2 jobs", "build.py", "build.json",
        "≤ 600 s", _build_million),
    Row("stable tick: checks, detection and Algorithm 1", "runtime.py", "runtime.json",
        "median ≤ 50 µs, p99 ≤ 250 µs", _tick),
    Row("the joint call judging relative to the motion / against the fixed cuboids, the "
        "same samples in turn", "runtime.py", "runtime.json", "≤ 1.2× (issue 20)",
        _motion_cost),
    Row("Algorithm 1's share of the tick, by cloud size", "tick_scaling.py",
        "tick_scaling.json", "independent of the number of points", _list_share),
    Row("stable tick / the same joint call without Algorithm 1", "tick_scaling.py",
        "tick_scaling.json", "≤ 1.5×", _tick_over_detection),
    Row("stable tick / the IMU call", "tick_scaling.py", "tick_scaling.json",
        "≤ 1.5× (as first stated)", _tick_over_imu),
    Row("KD radius query, hexrun's KDIndex against scipy's cKDTree, by cloud size",
        "tick_scaling.py", "tick_scaling.json", "keep it only where clearly faster", _kd_query),
    Row("KD radius query near the gait cycle", "index_query.py", "index.json", "≤ 30 µs",
        _index),
    Row("the whole call that returns `recover`", "runtime.py", "runtime.json",
        "median ≤ 2 ms, p99 ≤ 10 ms", _recover_call),
    Row("recovery planning alone, synthetic slips, 50 ms budget", "runtime.py", "runtime.json",
        "≥ 99 %, median ≤ 5 ms", _recovery),
    Row("plain OMPL RRT-Connect with a per-state Python checker, same slips", "runtime.py",
        "runtime.json", "≥ 5× slower than hexrun", _plain_ompl),
    Row("the compiled path's first call: compile (cold cache) or load (warm)", "runtime.py",
        "runtime.json", "—", _compile),
    Row("10⁶-point artefact: load and resident memory", "runtime.py --load", "runtime.json",
        "≤ 1 s, ≤ 300 MB", _million_load),
    Row("artefact load (default cache), `import hexrun`", "runtime.py", "runtime.json",
        "≤ 100 ms each", _load),
    Row("support prediction, one call", "support_cost.py", "support_cost.json",
        "≤ 50 µs for 1-32 configurations", _predict),
    Row("recovery validity rule", "support_cost.py", "support_cost.json",
        "≤ 150 µs for 1 state (aim)", _validity),
    Row("artefact fuzzing in watched processes", "reliability.py --fuzz", "reliability.json",
        "no crash, hang or foreign exception", _fuzz),
    Row("random sensor tick sequences", "reliability.py --ticks", "reliability.json",
        "no violation of the spec", _ticks),
    Row("a long walk with a slip every ~20 s", "reliability.py --long-run",
        "reliability.json", "every slip recovered, memory flat, no leak", _long_run),
    Row("false decisions walking off the recorded cycle (kinematic streams: every gait "
        "straight, at the envelope's 18 corners, random commands; a course with switches)",
        "false_alarms.py", "false_alarms.json", "0 (issue 20)", _false_alarms),
    Row("slips off the cycle (a stance foot sliding 60 mm at 0.25 m/s; straight, turning, "
        "sideways; every gait)", "false_alarms.py", "false_alarms.json",
        "all detected, median ≤ 20 mm (issue 20)", _slips_off_cycle),
    Row("the tracker's limits learnt from the first minute against the fixed ones, at x1, x2 "
        "and x3 the modelled encoder noise (kinematic walks: tripod straight and turning, "
        "ripple, wave, the course; slips of every leg after the learning)",
        "learnt_limits.py", "learnt_limits.json",
        "learnt: 0 false detections, every slip of >= 30 mm flagged by 30 mm (issue 21)",
        _learnt_limits),
    Row("the closed loop over ROS 2: the node in its own process over Fast DDS against the "
        "in-process stabiliser, same slips; the latency from a joint or IMU message to its "
        "status", "ros2_loop.py", "ros2_loop.json", "same detections and paths (issue 23)",
        _ros2_loop),
    Row("plausible one-line mutants of the runtime's detection, list, recovery, "
        "compatibility and ground modules caught by the tests", "mutation.py",
        "mutation.json", "≥ 85 % of the non-equivalent", _mutation),
)

HEADER = """# Measured targets

Generated by `python bench/report.py` from the reference run's outputs in `bench/results/`
(do not edit by hand: a test checks that this file is what the script makes of them). Times
are medians of repeated runs on one core of a shared 2-core VM and vary by about ±30 %
between runs; the ratios come from side-by-side runs of one script. A re-run writes to
`artifacts/bench/` (`--out`); copying its JSON into `bench/results/` and re-running this
script updates the table. What changed, issue by issue: [CHANGELOG.md](../CHANGELOG.md).

| what | figure | target | met | script (measured) |
| --- | --- | --- | --- | --- |
"""


def _date(d: dict[str, Any]) -> str:
    date = d.get("machine", {}).get("date")
    return date[:10] if date else "undated"


def render(results: Path) -> str:
    """The markdown page of the results in the folder ``results``."""
    loaded: Results = {}
    lines = []
    for row in ROWS:
        if row.source not in loaded:
            loaded[row.source] = json.loads((results / row.source).read_text(encoding="utf-8"))
        data = loaded[row.source]
        fig = row.figure(data)
        met = {True: "yes", False: "no", None: "-"}[fig.met]
        lines.append(f"| {row.what} | {fig.text} | {row.target} | {met} | "
                     f"`bench/{row.script}` ({_date(data)}) |")
    return HEADER + "\n".join(lines) + "\n"


app = bench_app(__doc__)


@app.command()
def main(results: Annotated[Path, typer.Argument(
             metavar="RESULTS", file_okay=False, exists=True, show_default=False,
             help="Folder of the benchmarks' JSON (default bench/results/).")] = RESULTS,
         out: Annotated[Path, typer.Option(
             "--out", file_okay=False, show_default=False,
             help="Folder measurements.md is written to (default docs/).")] = REPO / "docs"
         ) -> None:
    print(f"wrote {write_text(out, 'measurements.md', render(results))}")


if __name__ == "__main__":
    app()

"""The figures docs/world.md, docs/experiments.md, docs/reliability.md and docs/cluster.md
state, each declared once with its source: the severity sweep (``bench/results/severity.json``),
the compute-time model's costs (``compute_cost.json``, and those the reported runs used, in
``docs/experiment/summary.json``), the reliability runs (``reliability.json``) and the plate
protocol's rows (``docs/experiment/runs.csv``, ``plain.csv``). ``bench/doc_figures.py`` merges
:data:`FIGURES` into its own table."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from doc_figure_format import Sources, fmt, machine, modelled_costs, pair, ran_on, span

# the severity table's rows: what is swept, and the sweeps of severity.json it joins
SEVERITY_ROWS = (("servo stiffness 9.3-37°", "the servo stiffness", ("servo_compliance_deg",)),
                 ("servo torque 1.2-1.8 N m", "the servo torque", ("servo_torque_nm",)),
                 ("backlash 0-2°", "the backlash", ("backlash_deg",)),
                 ("payload 0-1 kg, its height \N{MINUS SIGN}40...+80 mm", "the payload",
                  ("payload_kg", "payload_height_mm")),
                 ("foot friction 0.6-1.0, rotor inertia \N{MULTIPLICATION SIGN} 0.5-2",
                  "the foot friction", ("foot_friction", "armature_kg_m2")),
                 ("plate friction 0.02-0.3", "the plate's friction", ("plate_friction",)),
                 ("plate size \N{MULTIPLICATION SIGN} 0.75-2", "the plate's size",
                  ("plate_size_scale",)))


def _sweep(s: Sources, *keys: str) -> list[dict[str, Any]]:
    return [r for k in keys for r in s["severity"]["sweeps"][k]]


def _at(s: Sources, key: str, change: str, value: float) -> dict[str, Any]:
    """The sweep ``key``'s point where ``change`` is ``value``."""
    return next(r for r in s["severity"]["sweeps"][key] if r["changes"][change] == value)


def _default(s: Sources) -> dict[str, Any]:
    return _at(s, "servo_compliance_deg", "sim.compliance",
               s["severity"]["default"]["servo_compliance_deg"])


def _severity_table(s: Sources) -> str:
    lines = ["| swept | sigma roll / pitch across the range | peak tilt | topples |",
             "| --- | --- | --- | --- |"]
    for title, _, keys in SEVERITY_ROWS:
        rs = _sweep(s, *keys)
        topples = sum(r["topple_rate"] > 0 for r in rs)
        lines.append(f"| {title} | {span([r['sigma_roll_deg'] for r in rs])} / "
                     f"{span([r['sigma_pitch_deg'] for r in rs])} | "
                     f"{span([r['peak_tilt_deg'] for r in rs], '°', 1)} | {topples} |")
    return "\n\n" + "\n".join(lines) + "\n\n"


def _moving(s: Sources) -> str:
    """The sweeps that move sigma (roll or pitch) by more than 0.5° across their range."""
    out = []
    for _, name, keys in SEVERITY_ROWS:
        rs = _sweep(s, *keys)
        if any(max(r[k] for r in rs) - min(r[k] for r in rs) > 0.5
               for k in ("sigma_roll_deg", "sigma_pitch_deg")):
            out.append(name)
    return " and ".join(out) or "nothing"


def _beyond(s: Sources) -> list[dict[str, Any]]:
    return [r for r in s["severity"]["beyond"] if math.isfinite(r["sigma_roll_deg"] or math.nan)]


def _collapse(s: Sources) -> str:
    r = [r for r in s["severity"]["beyond"] if r not in _beyond(s)]
    return ("every run topples, no slip is ever measured"
            if r and all(x["topple_rate"] == 1.0 for x in r) else "see severity.json")


def _sway(r: dict[str, Any]) -> str:
    return pair(*r["plain_sway_deg"])


def _compute(s: Sources) -> dict[str, float]:
    """The compute-time model the reported runs used [s]."""
    return s["experiment"]["timing"]["compute"]


def _us(v: float) -> str:
    return f"{v * 1e6:.0f} µs" if v < 1e-3 else f"{v * 1e3:.1f} ms"


def _compute_drift(s: Sources) -> str:
    """The costs of the config (as the reported runs used them) more than 10 % away from the
    committed ``bench/compute_cost.py`` run's."""
    pairs = (("joint call", "joint_call", "joint_call_us"), ("IMU call", "imu_call", "imu_call_us"),
             ("attempt", "attempt", "attempt_us"), ("state", "per_state", "state_us"))
    costs = modelled_costs(s)
    out = [f"{name} {_us(_compute(s)[used])} against {_us(costs[key] * 1e-6)}"
           for name, used, key in pairs if abs(_compute(s)[used] * 1e6 / costs[key] - 1) > 0.1]
    return "; ".join(out) or "none"


def _rel(s: Sources, *keys: str) -> Any:
    v: Any = s["reliability"]
    for k in keys:
        v = v[k]
    return v


def _fuzz_table(s: Sources) -> str:
    lines = ["| outcome | cases |", "| --- | --- |"]
    for name, n in sorted(_rel(s, "fuzz", "outcomes").items(), key=lambda kv: -kv[1]):
        title = ("loaded (damage in unused bytes, provenance edits, a hard-link alias, ...)"
                 if name == "loaded" else f"`{name}`")
        lines.append(f"| {title} | {n:,} |")
    lines.append(f"| **crash, hang, other exception** | **{_rel(s, 'fuzz', 'n_failures')}** |")
    return "\n\n" + "\n".join(lines) + "\n\n"


def _rss(s: Sources, t_s: float) -> int:
    """VmRSS of the long walk at the first sample at or after ``t_s`` [KiB]."""
    return next(kib for t, kib in _rel(s, "long_run", "rss_trace_kib") if t >= t_s - 1e-6)


def _long_table(s: Sources) -> str:
    lr = _rel(s, "long_run")
    ms = lr["call_ms"]
    rss, trace = lr["rss_kib"], lr["rss_trace_kib"]
    grow, span_min = rss["end"] - _rss(s, 60.0), (trace[-1][0] - 60.0) / 60
    faults = ", ".join(f"`{k}`" for k in lr["faults"])
    rows_ = [("simulated / wall time", f"{lr['simulated_s']:,.0f} s / {lr['wall_s']:.1f} s "
              f"({lr['calls']:,} calls)"),
             ("slips / recovered", f"{lr['slips']} / {lr['recovered']}, t_rec median "
              f"{lr['t_rec_s']['median']:.2f} s"),
             ("call time", f"median {ms['median']:.3f} ms, p99.9 {ms['p999']:.2f} ms, "
              f"**maximum {ms['max']:.1f} ms**"),
             ("VmRSS", f"**start {rss['start']:,} KiB, after 1 min {_rss(s, 60.0):,} KiB, end "
              f"{rss['end']:,} KiB** (+{grow:,} KiB in {span_min:.0f} min: the in-memory event "
              f"log, {lr['events_in_memory']:,} events, bounded at 10,000)"),
             ("stable list", f"at most {lr['stable_list_max']} sets"
              + (" = its bound" if lr["stable_list_max"] == lr["stable_list_bound"] else "")),
             ("nanobind leak lines at exit", str(len(lr["leak_lines"]))),
             ("faults", f"{sum(lr['faults'].values())} ({faults}, before the first joint "
              "sample)")]
    lines = ["| | |", "| --- | --- |"] + [f"| {a} | {b} |" for a, b in rows_]
    return "\n\n" + "\n".join(lines) + "\n\n"


FIGURES: dict[str, Callable[[Sources], str]] = {
    # world.md: the severity sweep
    "world.severity_source": lambda s: ran_on(s, "severity"),
    "world.severity_table": _severity_table,
    "world.moving": _moving,
    "world.plate_x2": lambda s: (
        f"a peak of {fmt(_at(s, 'plate_size_scale', 'plate.size', 2.0)['peak_tilt_deg'], '°', 1)}"
        " but still gives sigma " + pair(_at(s, "plate_size_scale", "plate.size", 2.0)[
            "sigma_roll_deg"], _at(s, "plate_size_scale", "plate.size", 2.0)["sigma_pitch_deg"])),
    "world.slide": lambda s: span([r["slip_mm"] for r in _sweep(s, *s["severity"]["sweeps"])],
                                  " mm", 0),
    "world.default_peak": lambda s: fmt(_default(s)["peak_tilt_deg"], "°", 1),
    "world.beyond_sigma": lambda s: (
        f"{span([r['sigma_roll_deg'] for r in _beyond(s)], '°', 1)} / "
        f"{span([r['sigma_pitch_deg'] for r in _beyond(s)], '°', 1)}"),
    "world.collapse": _collapse,
    "world.default_sway": lambda s: _sway(_default(s)),
    "world.default_sigma": lambda s: pair(_default(s)["sigma_roll_deg"],
                                          _default(s)["sigma_pitch_deg"]),
    "world.factory_sigma": lambda s: pair(
        _at(s, "servo_compliance_deg", "sim.compliance", 9.28)["sigma_roll_deg"],
        _at(s, "servo_compliance_deg", "sim.compliance", 9.28)["sigma_pitch_deg"]),
    "world.no_play_sway": lambda s: _sway(_at(s, "backlash_deg", "sim.backlash", 0.0)),
    "world.play_roll": lambda s: fmt(_default(s)["sigma_roll_deg"] - _at(
        s, "backlash_deg", "sim.backlash", 0.0)["sigma_roll_deg"]),
    "world.push_peaks": lambda s: (
        f"1 m/s gives a peak of {fmt(_event(s, 'push_speed_m_s', 1.0), '°', 1)}, the plate "
        f"{fmt(_default(s)['peak_tilt_deg'], '°', 1)}; 0.25 m/s only "
        f"{fmt(_event(s, 'push_speed_m_s', 0.25), '°', 1)}"),
    # experiments.md: the compute-time model
    "exp.compute_used": lambda s: (
        f"a joint call {_us(_compute(s)['joint_call'])}, an IMU call "
        f"{_us(_compute(s)['imu_call'])}, and a planning attempt {_us(_compute(s)['attempt'])} "
        f"plus {_us(_compute(s)['per_state'])}"),
    "exp.compute_measured": lambda s: (
        f"{modelled_costs(s)['joint_call_us']:.0f} µs, {modelled_costs(s)['imu_call_us']:.0f} µs,"
        f" {modelled_costs(s)['attempt_us'] / 1e3:.1f} ms and "
        f"{modelled_costs(s)['state_us']:.1f} µs ({ran_on(s, 'compute_cost')})"),
    "exp.compute_drift": _compute_drift,
    "exp.pid_gains": lambda s: (
        f"Kp {s['pid_tuning']['chosen']['kp']:g}, Ki {s['pid_tuning']['chosen']['ki']:g} s⁻¹, "
        f"Kd {s['pid_tuning']['chosen'].get('kd', 0.0):g} s "
        f"({ran_on(s, 'pid_tuning')})"),
    # reliability.md
    "rel.fuzz_run": lambda s: (
        f"`--fuzz {_rel(s, 'fuzz', 'cases')}`, seed {_rel(s, 'fuzz', 'seed')}, "
        f"{_rel(s, 'fuzz', 'seconds'):.0f} s; slowest single load "
        f"{_rel(s, 'fuzz', 'slowest_load_s'):.1f} s, see below"),
    "rel.machine": lambda s: machine(_rel(s, "machine")),
    "rel.fuzz_table": _fuzz_table,
    "rel.ticks": lambda s: (
        f"`--ticks {_rel(s, 'ticks', 'sequences')}`, default artefact, plan budget "
        f"{_rel(s, 'ticks', 'plan_budget_s') * 1e3:.0f} ms): {_rel(s, 'ticks', 'calls'):,} calls, "
        f"{_rel(s, 'ticks', 'n_violations')} violations; call time median "
        f"{_rel(s, 'ticks', 'call_ms', 'median'):.3f} ms, p99 "
        f"{_rel(s, 'ticks', 'call_ms', 'p99'):.1f} ms, **maximum "
        f"{_rel(s, 'ticks', 'call_ms', 'max'):.1f} ms**"),
    "rel.long_run": lambda s: f"`--long-run {_rel(s, 'long_run', 'simulated_s'):.0f}`",
    "rel.long_table": _long_table,
    "rel.slowest_case": lambda s: (f"fuzz case {_rel(s, 'fuzz', 'slowest_case', 'case')}: "
                                   f"{_rel(s, 'fuzz', 'slowest_load_s'):.1f} s"),
    "rel.plate_runs": lambda s: (
        f"{len(s['experiment/runs.csv'])} runs and {len(s['experiment/plain.csv'])} plain walks "
        f"of {max(float(r['walk_s']) for r in s['experiment/plain.csv']):.0f} s"),
}


def _event(s: Sources, key: str, value: float) -> float:
    """The peak tilt of the event sweep ``key`` at ``value`` [deg]."""
    return next(r["peak_tilt_deg"] for r in s["severity"]["events"][key] if r["value"] == value)

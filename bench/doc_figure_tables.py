"""The tables docs/results.md states, each a whole view of one committed output: an
experiment's summary over conditions (``docs/experiment/summary.json`` and the Pandaboard-class
run's), the scenario library side by side (``docs/experiment/library/NAME/summary.json``), the
randomised protocol (``docs/experiment/randomised/``), the ablations
(``bench/results/ablation_NAME.json``) and the efficacy issue's targets; and the names of
those sources. ``bench/doc_figures_results.py`` declares them as figures."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from doc_figure_format import (
    Sources,
    col,
    cond,
    finite,
    fmt,
    median,
    missed,
    pair,
    ratios,
    rows,
    sigma,
)

LABELS = {"none": "no stabilisation", "orientation": "orientation only", "tips": "tips only",
          "both": "both constraints", "pid": "IMU levelling PID", "both+pid": "both + PID"}
SCENARIOS = ("plate", "ice", "hole", "push", "slope")
LIBRARY_CONDITIONS = ("none", "pid", "both", "both+pid")
STABILISED = ("orientation", "tips", "both", "both+pid")
MAIN, PANDA, RANDOM = "experiment", "experiment/pandaboard", "experiment/randomised"
SCALES = "experiment/scales"  # the plate protocol at the compute scales between 1 and 25
SLOPE_WALKS = "experiment/slope-walks"
TIMES = "\N{MULTIPLICATION SIGN}"



def lib(name: str) -> str:
    return f"experiment/library/{name}"


def _block(lines: list[str]) -> str:
    return "\n\n" + "\n".join(lines) + "\n\n"  # blank lines: the table is its own block


def _recovery_cells(c: dict[str, Any]) -> str:
    """t_rec | executed / planning per recovery."""
    return (f"{fmt(c['t_rec_s'], ' s')} | {fmt(c['executed_per_recovery'], '')} / "
            f"{fmt(c['attempts_per_recovery'], '')}")


def _travel(c: dict[str, Any]) -> str:
    if not finite(c["detect_travel_mm"]):
        return "- / -"
    return f"{c['detect_travel_mm']:.0f} / {c['detect_travel_mm_p90']:.0f} mm"


def _summary_table(s: Sources, src: str) -> str:
    """Every condition of one experiment: means over legs, ratio to none."""
    lines = ["| condition | sigma roll / pitch | ratio to none | peak roll / pitch | rms tilt "
             "| t_rec | executed / planning per recovery | tilt at resume | detection travel "
             "(median / p90) | topples |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for name in s[src]["conditions_run"]:
        c = cond(s, src, name)
        lines.append(f"| {LABELS[name]} | {sigma(s, src, name)} | {ratios(s, src, name)} | "
                     f"{pair(c['peak_roll_deg'], c['peak_pitch_deg'])} | "
                     f"{fmt(c['rms_tilt_deg'])} | {_recovery_cells(c)} | "
                     f"{fmt(c['tilt_at_resume_deg'])} | {_travel(c)} | "
                     f"{c['topples']}/{c['runs']} |")
    return _block(lines)


def _per_scenario(header: list[str], row: Callable[[str, str], str]) -> str:
    """A table with a row per scenario and condition of the library: ``row(name, condition)``
    gives its cells after the first."""
    return _block(header + [f"| {row(name, c_name)} |" for name in SCENARIOS
                            for c_name in LIBRARY_CONDITIONS])


def _library_table(s: Sources) -> str:
    def row(name: str, c_name: str) -> str:
        c = cond(s, lib(name), c_name)
        return (f"{name} | {LABELS[c_name]} | {sigma(s, lib(name), c_name)} | "
                f"{pair(c['peak_roll_deg'], c['peak_pitch_deg'])} | {fmt(c['rms_tilt_deg'])} | "
                f"{_recovery_cells(c)} | {_travel(c)} | {c['topples']}/{c['runs']}")

    return _per_scenario(
        ["| scenario | condition | sigma roll / pitch | peak roll / pitch | rms tilt | t_rec "
         "| executed / planning per recovery | detection travel (median / p90) | topples |",
         "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"], row)


def _library_targets(s: Sources) -> str:
    lines = ["| scenario | unstabilised sigma roll / pitch, topples | targets met | missed |",
             "| --- | --- | ---: | --- |"]
    for name in SCENARIOS:
        t, none = s[lib(name)]["targets"], cond(s, lib(name), "none")
        lines.append(f"| {name} | {sigma(s, lib(name), 'none')}, {none['topples']}/"
                     f"{none['runs']} | {len(t) - len(missed(t))}/{len(t)} | "
                     f"{', '.join(missed(t)) or '-'} |")
    return _block(lines)


def _random_counts(s: Sources) -> dict[str, int]:
    counts: dict[str, int] = {}
    for name in s[RANDOM]["scenario_of"].values():
        counts[name] = counts.get(name, 0) + 1
    return dict(sorted(counts.items()))


def _random_table(s: Sources) -> str:
    def band(d: dict[str, float], key: str) -> str:
        return f"{fmt(d[f'{key}_p50'])} [{fmt(d[f'{key}_p10'], '')}-{fmt(d[f'{key}_p90'], '')}]"

    lines = ["| condition | sigma roll | sigma pitch | rms tilt | peak tilt (median / p90) "
             "| topple rate | t_rec (median / p90) | detection travel (median) | unrecovered |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for name, d in s[RANDOM]["conditions"].items():
        lines.append(f"| {LABELS[name]} | {band(d, 'sigma_roll_deg')} | "
                     f"{band(d, 'sigma_pitch_deg')} | {band(d, 'rms_tilt_deg')} | "
                     f"{pair(d['peak_tilt_deg_p50'], d['peak_tilt_deg_p90'])} | "
                     f"{d['topple_rate']:.2f} | "
                     f"{pair(d['t_rec_s_p50'], d['t_rec_s_p90'], ' s')} | "
                     f"{fmt(d['detect_travel_mm_p50'], ' mm', 0)} | {int(d['unrecovered'])} |")
    return _block(lines)


def _random_rows(s: Sources, **match: str) -> list[dict[str, str]]:
    return rows(s, f"{RANDOM}/runs.csv", **match)


def _no_onset(s: Sources, **match: str) -> int:
    return sum(not finite(r["t_onset_s"]) for r in _random_rows(s, **match))


def _early(s: Sources, **match: str) -> int:
    """Randomised runs whose first detection came more than 50 ms before the onset."""
    return sum(int(r.get("early_detection") or 0) for r in _random_rows(s, **match))


def _early_noise(s: Sources) -> str:
    """The range of sensor-noise scales among the randomised runs detected before onset."""
    v = [float(r["noise"]) for r in _random_rows(s) if int(r.get("early_detection") or 0)]
    return f"{min(v):.1f} to {max(v):.1f}" if v else "-"


def _still_going(s: Sources, **match: str) -> int:
    return sum(int(r["unrecovered"]) > 0 for r in _random_rows(s, **match))


def _random_by_scenario(s: Sources) -> str:
    counts = _random_counts(s)

    def row(name: str, c_name: str) -> str:
        rs = [r for r in _random_rows(s, scenario=name, condition=c_name)
              if finite(r["t_onset_s"]) and finite(r["sigma_roll_deg"])]
        m = {k: median([float(r[k]) for r in rs])
             for k in ("sigma_roll_deg", "sigma_pitch_deg", "rms_tilt_deg")}
        return (f"{name} ({counts[name]}) | {LABELS[c_name]} | "
                f"{pair(m['sigma_roll_deg'], m['sigma_pitch_deg'])} | {fmt(m['rms_tilt_deg'])} | "
                f"{_no_onset(s, scenario=name, condition=c_name)} | "
                f"{_still_going(s, scenario=name, condition=c_name)}")

    return _per_scenario(
        ["| scenario (slips) | condition | sigma roll / pitch (median) | rms tilt (median) "
         "| no onset | recovery still going at the end |",
         "| --- | --- | ---: | ---: | ---: | ---: |"], row)


def _compute_scale_rows(s: Sources) -> str:
    lines = ["| compute scale | sigma roll / pitch | rms tilt | t_rec | executed paths per "
             "recovery |", "| --- | ---: | ---: | ---: | ---: |"]
    scales = [k for k in s if k.startswith(SCALES + "/") and isinstance(s[k], dict)]
    for src in sorted((MAIN, *scales, PANDA), key=lambda k: s[k]["timing"]["compute"]["scale"]):
        c = cond(s, src, "both")
        lines.append(f"| {s[src]['timing']['compute']['scale']:.0f} | {sigma(s, src, 'both')} | "
                     f"{fmt(c['rms_tilt_deg'])} | {fmt(c['t_rec_s'], ' s')} | "
                     f"{fmt(c['executed_per_recovery'], '')} |")
    return _block(lines)


def _ablation_row(s: Sources, stem: str, variant: str, c_name: str = "both") -> dict[str, Any]:
    return next(r for r in s[stem]["rows"] if r["variant"] == variant
                and r["condition"] == c_name)


def _ablation_table(s: Sources) -> str:
    lines = ["| variant | condition | sigma roll / pitch | peak roll / pitch | rms tilt | t_rec "
             "| executed / planning per recovery | tilt at resume | detection travel (median) |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in s["ablation_plate"]["rows"]:
        lines.append(f"| {r['variant']} | {r['condition']} | "
                     f"{pair(r['sigma_roll_deg'], r['sigma_pitch_deg'])} | "
                     f"{pair(r['peak_roll_deg'], r['peak_pitch_deg'])} | "
                     f"{fmt(r['rms_tilt_deg'])} | {_recovery_cells(r)} | "
                     f"{fmt(r['tilt_at_resume_deg'])} | {fmt(r['detect_travel_mm'], ' mm', 0)} |")
    return _block(lines)


# the ablation's variants as the library's table heads them (its plate table has them whole)
SHORT_VARIANTS = {"hexrun (every extension)": "hexrun",
                  "without early detection (tracker off)": "tracker off",
                  "without the central order (Algorithm 2's)": "Algorithm 2's order",
                  "central order, slipped foot not raised": "foot not raised",
                  "without the step-out resume (nearest phase)": "nearest-phase resume",
                  "without the straight segment (RRT-Connect only)": "no straight segment",
                  "the paper's method (none of them)": "the paper's method"}


def _ablation_library(s: Sources) -> str:
    variants = [r["variant"] for r in s["ablation_ice"]["rows"]]
    lines = ["| scenario | " + " | ".join(SHORT_VARIANTS.get(v, v) for v in variants) + " |",
             "| --- |" + " ---: |" * len(variants)]
    for name in SCENARIOS[1:]:
        cells = []
        for v in variants:
            r = _ablation_row(s, f"ablation_{name}", v)
            cells.append(f"{pair(r['sigma_roll_deg'], r['sigma_pitch_deg'])}, rms "
                         f"{fmt(r['rms_tilt_deg'])}, {fmt(r['executed_per_recovery'], '', 1)} "
                         "paths")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return _block(lines)


_TARGET_ROWS: tuple[tuple[str, str, Callable[[Sources, str], str]], ...] = (
    ("sigma_3x", f"sigma ≥ 3{TIMES} lower than none, both axes",
     lambda s, src: ratios(s, src, "both")),
    ("no_topples_with_stabilisation", "0 topples with stabilisation", lambda s, src: (
        f"{sum(cond(s, src, c)['topples'] for c in STABILISED)}/"
        f"{sum(cond(s, src, c)['runs'] for c in STABILISED)}")),
    ("better_than_pid", "both below the PID on sigma, peak and rms tilt, each axis",
     lambda s, src: f"rms {col(s, src, 'both', 'rms_tilt_deg')} vs "
                    f"{col(s, src, 'pid', 'rms_tilt_deg')}"),
    ("both+pid_best", "both + PID the best condition (rms tilt)",
     lambda s, src: f"rms {col(s, src, 'both+pid', 'rms_tilt_deg')}"),
    ("level_at_resume_1deg", "tilt at resume ≤ 1°",
     lambda s, src: col(s, src, "both", "tilt_at_resume_deg")),
    ("executed_per_slip_1.3", "≤ 1.3 executed paths per slip",
     lambda s, src: col(s, src, "both", "executed_attempts_per_slip", "")),
    ("detect_travel_20mm", "detection at ≤ 20 mm of foot travel (median)",
     lambda s, src: col(s, src, "both", "detect_travel_mm", " mm", 0)),
    ("t_rec_mean_0.5s", "t_rec mean ≤ 0.5 s", lambda s, src: col(s, src, "both", "t_rec_s", " s")),
    ("zero_false_detections", "0 false detections in plain walks", lambda s, src: (
        f"{sum(s[src]['false_detections'].values())} in "
        f"{max(s[src]['plain_walk_s'].values()):.0f} s {TIMES} {len(s[src]['plain_walk_s'])}")),
)


def _targets_table(s: Sources) -> str:
    columns = [(MAIN, "plate (full protocol)")] + [(lib(n), n) for n in SCENARIOS[1:]]
    columns.append((PANDA, f"plate {TIMES}{s[PANDA]['timing']['compute']['scale']:.0f} compute"))
    lines = ["| target (issue 11) | " + " | ".join(t for _, t in columns) + " |",
             "| --- |" + " --- |" * len(columns)]
    for key, title, value in _TARGET_ROWS:
        cells = [f"{'**yes**' if s[src]['targets'][key] else 'no'} ({value(s, src)})"
                 for src, _ in columns]
        lines.append(f"| {title} | " + " | ".join(cells) + " |")
    return _block(lines)



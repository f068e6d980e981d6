"""Write an experiment's results: the CSV, the paper's Tables 1-5 with ours beside, figures
(:mod:`hexsim.figures`).

Files written by :func:`write_report` into the output folder:

- ``runs.csv`` (one row per slip run), ``plain.csv`` (one row per plain-floor walk);
- ``tables.md``: Tables 1-4 (sigma of roll and pitch per slipping leg, one table per
  condition, the paper's numbers beside ours), the PID baseline's table, Table 5 (t_rec and
  attempts), a summary over legs with the targets of issue 5, and false detections;
- ``fig8.png``: roll and pitch during a slip without stabilisation (paper Fig. 8);
- ``fig9.png``: (a) roll and (b) pitch during the same slip without stabilisation and with
  each constraint set, and the PID baseline (paper Fig. 9); ``fig9_{leg}.png`` the same for
  every slipping leg (trial 0);
- ``fig_sigma.png``: sigma per leg and condition, ours and the paper's;
- ``summary.json``: the summary numbers.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from hexsim.experiment import ExperimentResult, Outcome, Protocol
from hexsim.metrics import mean_finite
from hexsim.scenario import STABILISER_CONDITIONS, Scenario, Trial

LEG_TITLES = {"lf": "Front left", "rf": "Front right", "lm": "Middle left",
              "rm": "Middle right", "lr": "Rear left", "rr": "Rear right"}
CONDITION_TITLES = {"none": "no stabilisation", "orientation": "orientation constraints only",
                    "tips": "tip constraints only", "both": "tip and orientation constraints",
                    "pid": "IMU levelling PID (peer baseline)"}
PAPER_SIGMA = {  # Tables 1-4 of the paper: leg -> (sigma_roll, sigma_pitch) [deg]
    "none": {"lf": (3.65, 4.02), "rf": (4.75, 5.21), "lm": (3.45, 4.12), "rm": (4.89, 4.76),
             "lr": (7.58, 8.93), "rr": (5.51, 6.96)},
    "orientation": {"lf": (1.03, 3.19), "rf": (1.58, 2.36), "lm": (1.55, 3.09),
                    "rm": (1.00, 2.65), "lr": (2.26, 2.26), "rr": (3.01, 2.80)},
    "tips": {"lf": (1.76, 3.17), "rf": (1.30, 2.20), "lm": (1.92, 1.59), "rm": (1.70, 2.65),
             "lr": (1.28, 2.08), "rr": (1.75, 1.38)},
    "both": {"lf": (1.74, 2.73), "rf": (1.02, 1.65), "lm": (1.27, 2.07), "rm": (1.57, 1.82),
             "lr": (1.72, 2.63), "rr": (1.37, 1.48)},
}
PAPER_TREC = {  # Table 5: leg -> condition -> (t_rec [s], attempts)
    "lf": {"both": (0.85, 1.0), "tips": (1.06, 1.3), "orientation": (1.53, 1.6)},
    "rf": {"both": (0.89, 1.0), "tips": (1.16, 1.0), "orientation": (1.93, 1.6)},
    "lm": {"both": (1.26, 1.0), "tips": (0.96, 1.3), "orientation": (1.92, 1.6)},
    "rm": {"both": (0.52, 1.6), "tips": (1.66, 2.6), "orientation": (1.79, 2.0)},
    "lr": {"both": (0.72, 1.6), "tips": (4.34, 3.6), "orientation": (1.87, 2.0)},
    "rr": {"both": (1.49, 1.3), "tips": (2.99, 3.0), "orientation": (1.96, 1.6)},
}


# --------------------------------------------------------------------------- aggregation
def per_leg(rows: Sequence[dict[str, Any]], condition: str, key: str) -> dict[str, float]:
    """Mean of ``key`` over the trials of each leg for one condition (finite values)."""
    out: dict[str, list[float]] = {}
    for r in rows:
        if r["condition"] == condition:
            out.setdefault(r["leg"], []).append(float(r[key]))
    return {leg: mean_finite(v) for leg, v in out.items()}


def summary(result: ExperimentResult) -> dict[str, Any]:
    """Means over legs per condition, the ratios to no stabilisation, and the targets."""
    rows = result.slip_rows
    conds = result.protocol.conditions
    legs = result.protocol.legs
    out: dict[str, Any] = {"conditions": {}, "legs": list(legs),
                           "conditions_run": list(conds), "trials": result.protocol.trials,
                           "jobs": result.protocol.jobs, "wall_s": result.wall_s,
                           "scenario": asdict(result.protocol.scenario)}
    for c in conds:
        cr = [r for r in rows if r["condition"] == c]
        sig = {k: mean_finite(per_leg(rows, c, k).values())
               for k in ("sigma_roll_deg", "sigma_pitch_deg", "peak_roll_deg",
                         "peak_pitch_deg", "rms_tilt_deg", "t_rec_s", "t_rec_total_s",
                         "attempts_per_recovery", "attempts", "recoveries")}
        sig["topples"] = int(sum(int(r["toppled"]) for r in cr))
        sig["unrecovered"] = int(sum(int(r["unrecovered"]) for r in cr))
        sig["runs"] = len(cr)
        sig["runs_with_detection"] = int(sum(1 for r in cr if int(r["detections"]) > 0))
        out["conditions"][c] = sig
    plain = {r["condition"]: r for r in result.plain_rows}
    out["false_detections"] = {c: int(r["false_detections"]) for c, r in plain.items()}
    out["plain_walk_s"] = {c: float(r["walk_s"]) for c, r in plain.items()}
    base = out["conditions"].get("none")
    if base is not None:
        for s in out["conditions"].values():
            for axis in ("roll", "pitch"):
                b, v = base[f"sigma_{axis}_deg"], s[f"sigma_{axis}_deg"]
                s[f"ratio_{axis}"] = b / v if v and math.isfinite(b) and v > 0 else math.nan
    both, pid = out["conditions"].get("both"), out["conditions"].get("pid")
    if both is not None and base is not None:
        # every leg's mean t_rec no worse than the paper's slowest leg (Table 5: 1.49 s)
        trec = [v for v in per_leg(rows, "both", "t_rec_s").values() if math.isfinite(v)]
        stab_topples = sum(out["conditions"][c]["topples"] for c in conds
                           if c in STABILISER_CONDITIONS)
        out["targets"] = {
            "sigma_2x": bool(both["ratio_roll"] >= 2 and both["ratio_pitch"] >= 2),
            "sigma_3x": bool(both["ratio_roll"] >= 3 and both["ratio_pitch"] >= 3),
            "t_rec_within_paper": bool(trec and all(t <= 1.49 for t in trec)
                                       and not both["unrecovered"]),
            "no_topples_with_stabilisation": stab_topples == 0,
            "zero_false_detections": bool(all(v == 0 for v in out["false_detections"].values())
                                          and out["false_detections"]),
        }
        if pid is not None:
            out["targets"]["better_than_pid"] = bool(
                both["sigma_roll_deg"] < pid["sigma_roll_deg"]
                and both["sigma_pitch_deg"] < pid["sigma_pitch_deg"])
    return out


# --------------------------------------------------------------------------- tables
def _f(v: float, unit: str = "°", digits: int = 2) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}f}{unit}"


def sigma_table(rows: Sequence[dict[str, Any]], condition: str, legs: Sequence[str],
                number: str) -> str:
    """One of Tables 1-4 (or the PID table): sigma per slipping leg, ours and the paper's."""
    roll = per_leg(rows, condition, "sigma_roll_deg")
    pitch = per_leg(rows, condition, "sigma_pitch_deg")
    peak = per_leg(rows, condition, "rms_tilt_deg")
    paper = PAPER_SIGMA.get(condition, {})
    lines = [f"**Table {number}.** Standard deviation of body roll and pitch with "
             f"{CONDITION_TITLES[condition]} (ours: mean over trials).", "",
             "| Slipping leg | sigma roll (ours) | sigma pitch (ours) | rms tilt (ours) "
             "| sigma roll (paper) | sigma pitch (paper) |",
             "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for leg in legs:
        p = paper.get(leg, (math.nan, math.nan))
        lines.append(f"| {LEG_TITLES.get(leg, leg)} | {_f(roll.get(leg, math.nan))} | "
                     f"{_f(pitch.get(leg, math.nan))} | {_f(peak.get(leg, math.nan))} | "
                     f"{_f(p[0])} | {_f(p[1])} |")
    lines.append(f"| **Mean** | **{_f(mean_finite(roll.values()))}** | "
                 f"**{_f(mean_finite(pitch.values()))}** | {_f(mean_finite(peak.values()))} | "
                 f"{_f(mean_finite(v[0] for v in paper.values()))} | "
                 f"{_f(mean_finite(v[1] for v in paper.values()))} |")
    return "\n".join(lines)


def trec_table(rows: Sequence[dict[str, Any]], legs: Sequence[str],
               conditions: Sequence[str]) -> str:
    """Table 5: mean t_rec and mean attempts per leg and constraint set, ours and the paper's."""
    conds = [c for c in ("both", "tips", "orientation") if c in conditions]
    head = " | ".join(f"{c} (ours) | {c} (paper)" for c in conds)
    lines = ["**Table 5.** Mean recovery time t_rec (eq. 5, per recovery) with the mean "
             "number of stabilisation attempts per recovery in brackets, then the mean number "
             "of recoveries per run (a paused robot may step on the plate again) and `n/m` = "
             "runs of m with a slip detected within the metrics window (a run without one "
             "has no t_rec; the summary's \"runs with detection\" also counts detections "
             "after the window).", "",
             f"| Slipping leg | {head} |", "| --- |" + " ---: | ---: |" * len(conds)]
    for leg in legs:
        cells = []
        for c in conds:
            lr = [r for r in rows if r["condition"] == c and r["leg"] == leg]
            det = [r for r in lr if int(r["recoveries"]) > 0]
            t = mean_finite(float(r["t_rec_s"]) for r in det)
            a = mean_finite(float(r["attempts_per_recovery"]) for r in det)
            k = mean_finite(float(r["recoveries"]) for r in det)
            n = len(det)
            open_ = sum(int(r["unrecovered"]) for r in lr)
            extra = f", {open_} unrecovered" if open_ else ""
            p = PAPER_TREC.get(leg, {}).get(c, (math.nan, math.nan))
            cells.append(f"{_f(t, ' s')} ({_f(a, '', 1)}), {_f(k, '', 1)} rec., {n}/{len(lr)}"
                         f"{extra} | "
                         f"{_f(p[0], ' s')} ({_f(p[1], '', 1)})")
        lines.append(f"| {LEG_TITLES.get(leg, leg)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary_table(s: dict[str, Any]) -> str:
    """Means over legs per condition, with the ratio to no stabilisation."""
    lines = ["| Condition | sigma roll | sigma pitch | ratio r / p (none / this) "
             "| peak roll / pitch | rms tilt | t_rec (per recovery) | attempts (per recovery) "
             "| recoveries per run | topples | runs with detection |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for c, v in s["conditions"].items():
        ratio_r, ratio_p = v.get("ratio_roll", math.nan), v.get("ratio_pitch", math.nan)
        lines.append(
            f"| {CONDITION_TITLES[c]} | {_f(v['sigma_roll_deg'])} | {_f(v['sigma_pitch_deg'])} "
            f"| {_f(ratio_r, 'x')} / {_f(ratio_p, 'x')}"
            f" | {_f(v['peak_roll_deg'])} / {_f(v['peak_pitch_deg'])} | {_f(v['rms_tilt_deg'])} "
            f"| {_f(v['t_rec_s'], ' s')} | {_f(v['attempts_per_recovery'], '', 1)} "
            f"| {_f(v['recoveries'], '', 1)} | {v['topples']}/{v['runs']}"
            f" | {v['runs_with_detection']}/{v['runs']} |")
    return "\n".join(lines)


def tables_markdown(result: ExperimentResult) -> str:
    """All tables of an experiment as one markdown document."""
    rows, legs, conds = result.slip_rows, result.protocol.legs, result.protocol.conditions
    s = summary(result)
    parts = ["# Slip experiment: results", "",
             f"{len(legs)} legs x {result.protocol.trials} trial(s) x {len(conds)} conditions; "
             f"wall time {result.wall_s:.0f} s on {result.protocol.jobs} process(es). "
             "Angles are the simulator's true roll and pitch over the metrics window "
             "(docs/experiments.md).", "", "## Summary (means over legs)", "", summary_table(s)]
    if "targets" in s:
        parts += ["", "Targets (issue 5): " + ", ".join(
            f"{k.replace('_', ' ')}: {'yes' if v else '**no**'}" for k, v in s["targets"].items())]
    numbers = {"none": "1", "orientation": "2", "tips": "3", "both": "4", "pid": "P"}
    for c in ("none", "orientation", "tips", "both", "pid"):
        if c in conds:
            parts += ["", sigma_table(rows, c, legs, numbers[c])]
    if any(c in conds for c in STABILISER_CONDITIONS):
        parts += ["", trec_table(rows, legs, conds)]
    if result.plain_rows:
        parts += ["", "**False detections** on plain floor (no plate):", "",
                  "| Condition | walk | false detections | sensor faults | most of M_constr used "
                  "(1 = its boundary) |", "| --- | ---: | ---: | ---: | ---: |"]
        parts += [f"| {r['condition']} | {r['walk_s']:.0f} s | {r['false_detections']} | "
                  f"{r['faults']} | {r['constraint_usage']:.2f} |" for r in result.plain_rows]
    return "\n".join(parts) + "\n"


# --------------------------------------------------------------------------- files
def _json_safe(value: Any) -> Any:
    """NaN and inf become None (JSON null); numpy scalars become Python numbers."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Rows (dicts with the same keys) as a CSV file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as f:
        if rows:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return path


def write_report(result: ExperimentResult, out: Path) -> dict[str, Path]:
    """Write every output file into ``out`` (created); returns name -> path."""
    from hexsim import figures  # matplotlib only when writing

    out.mkdir(parents=True, exist_ok=True)
    files = {"runs": write_csv(result.slip_rows, out / "runs.csv"),
             "plain": write_csv(result.plain_rows, out / "plain.csv")}
    text = tables_markdown(result)
    (out / "tables.md").write_text(text, encoding="utf-8")
    files["tables"] = out / "tables.md"
    (out / "summary.json").write_text(json.dumps(_json_safe(summary(result)), indent=2)
                                      + "\n", encoding="utf-8")
    files["summary"] = out / "summary.json"
    for name, fn in (("fig8", figures.plot_fig8), ("fig9", figures.plot_fig9)):
        p = fn(result, out / f"{name}.png")
        if p is not None:
            files[name] = p
    for leg in result.protocol.legs:  # Fig. 9 for every slipping leg
        p = figures.plot_fig9(result, out / f"fig9_{leg}.png", leg=leg)
        if p is not None:
            files[f"fig9_{leg}"] = p
    files["fig_sigma"] = figures.plot_sigma(result, out / "fig_sigma.png")
    return files


def load_result(folder: Path) -> ExperimentResult:
    """An experiment read back from the folder :func:`write_report` wrote (CSV, summary,
    traces), so tables and figures can be redrawn without simulating again."""
    import numpy as np

    s = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    sc = dict(s["scenario"])
    sc["plate_size"] = tuple(sc["plate_size"])
    protocol = Protocol(legs=tuple(s["legs"]), trials=int(s["trials"]),
                        conditions=tuple(s["conditions_run"]), jobs=int(s["jobs"]),
                        scenario=Scenario(**sc))
    traces = np.load(folder / "traces.npz")

    def typed(row: dict[str, str]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in row.items():
            try:
                out[k] = int(v)
            except ValueError:
                try:
                    out[k] = float(v)
                except ValueError:
                    out[k] = v
        return out

    outcomes = []
    for name, is_slip in (("runs.csv", True), ("plain.csv", False)):
        with (folder / name).open(encoding="utf-8") as f:
            for row in map(typed, csv.DictReader(f)):
                trial = Trial(str(row["leg"]) if is_slip else None, str(row["condition"]),
                              trial=int(row.get("trial", 0)), seed=int(row["seed"]))
                prefix = f"{trial.label}/"
                arrays = {k[len(prefix):]: traces[k] for k in traces.files
                          if k.startswith(prefix)}
                outcomes.append(Outcome(trial, row, arrays))
    return ExperimentResult(protocol, outcomes, np.zeros((0, 0, 2)), float(s["wall_s"]),
                            tuple(s["legs"]))

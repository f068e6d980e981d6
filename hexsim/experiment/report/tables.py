"""An experiment's tables as markdown (``tables.md``): the summary over legs, the paper's
Tables 1-4 (sigma per slipping leg and condition) and the PID baseline's, Table 5 (t_rec and
attempts), and the false detections; the paper's numbers stand beside ours only when the robot's
legs have the paper's positions."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from hexsim.control.controller import STABILISER_CONDITIONS
from hexsim.experiment.analysis.metrics import EARLY_DETECTION_S, mean_finite
from hexsim.experiment.analysis.paper import PAPER_SIGMA, PAPER_TREC
from hexsim.experiment.report.summary import per_leg, summary
from hexsim.experiment.run.protocol import ExperimentResult
from hexsim.experiment.scenario.legs import leg_title

CONDITION_TITLES = {"none": "no stabilisation", "orientation": "orientation constraints only",
                    "tips": "tip constraints only", "both": "tip and orientation constraints",
                    "pid": "IMU levelling PID (peer baseline)",
                    "both+pid": "both constraints with the levelling PID while walking"}


def _f(v: float, unit: str = "°", digits: int = 2) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}f}{unit}"


def sigma_table(rows: Sequence[dict[str, Any]], condition: str, legs: Sequence[str],
                number: str, positions: dict[str, str], paper_beside: bool = True) -> str:
    """One of Tables 1-4 (or the PID table): sigma per slipping leg, ours and, when the legs
    have the paper's positions, the paper's."""
    roll = per_leg(rows, condition, "sigma_roll_deg")
    pitch = per_leg(rows, condition, "sigma_pitch_deg")
    peak = per_leg(rows, condition, "rms_tilt_deg")
    paper = PAPER_SIGMA.get(condition, {}) if positions and paper_beside else None
    lines = [f"**Table {number}.** Standard deviation of body roll and pitch with "
             f"{CONDITION_TITLES[condition]} (ours: mean over trials).", "",
             "| Slipping leg | sigma roll (ours) | sigma pitch (ours) | rms tilt (ours) "
             + ("| sigma roll (paper) | sigma pitch (paper) |" if paper is not None else "|"),
             "| --- | ---: | ---: | ---: |" + (" ---: | ---: |" if paper is not None else "")]
    for leg in legs:
        line = (f"| {leg_title(leg, positions)} | {_f(roll.get(leg, math.nan))} | "
                f"{_f(pitch.get(leg, math.nan))} | {_f(peak.get(leg, math.nan))} |")
        if paper is not None:
            p = paper.get(positions.get(leg, ""), (math.nan, math.nan))
            line += f" {_f(p[0])} | {_f(p[1])} |"
        lines.append(line)
    line = (f"| **Mean** | **{_f(mean_finite(roll.values()))}** | "
            f"**{_f(mean_finite(pitch.values()))}** | {_f(mean_finite(peak.values()))} |")
    if paper is not None:
        line += (f" {_f(mean_finite(v[0] for v in paper.values()))} | "
                 f"{_f(mean_finite(v[1] for v in paper.values()))} |")
    lines.append(line)
    return "\n".join(lines)


def trec_table(rows: Sequence[dict[str, Any]], legs: Sequence[str],
               conditions: Sequence[str], positions: dict[str, str],
               paper_beside: bool = True) -> str:
    """Table 5: mean t_rec and mean attempts per leg and constraint set, ours and, when the
    legs have the paper's positions, the paper's."""
    conds = [c for c in ("both", "tips", "orientation") if c in conditions]
    paper = bool(positions) and paper_beside
    per_cond = 2 if paper else 1
    head = " | ".join(f"{c} (ours) | {c} (paper)" if paper else f"{c} (ours)"
                      for c in conds)
    lines = ["**Table 5.** Mean recovery time t_rec (eq. 5, per recovery) with the mean "
             "number of stabilisation attempts per recovery in brackets, then the mean number "
             "of recoveries per run (a paused robot may step on the plate again) and `n/m` = "
             "runs of m with a slip detected within the metrics window (a run without one "
             "has no t_rec; the summary's \"runs with detection\" also counts detections "
             "after the window).", "",
             f"| Slipping leg | {head} |", "| --- |" + " ---: |" * (per_cond * len(conds))]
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
            cell = f"{_f(t, ' s')} ({_f(a, '', 1)}), {_f(k, '', 1)} rec., {n}/{len(lr)}{extra}"
            if paper:
                p = PAPER_TREC.get(positions.get(leg, ""), {}).get(c, (math.nan, math.nan))
                cell += f" | {_f(p[0], ' s')} ({_f(p[1], '', 1)})"
            cells.append(cell)
        lines.append(f"| {leg_title(leg, positions)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary_table(s: dict[str, Any]) -> str:
    """Means over legs per condition, with the ratio to no stabilisation."""
    lines = ["| Condition | sigma roll | sigma pitch | ratio r / p (none / this) "
             "| peak roll / pitch | rms tilt | t_rec (per recovery) | executed paths / planning "
             "calls (per recovery) | tilt at resume | detection travel (median) "
             "| recoveries per run | topples | runs with detection |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: "
             "| ---: |"]
    for c, v in s["conditions"].items():
        ratio_r, ratio_p = v.get("ratio_roll", math.nan), v.get("ratio_pitch", math.nan)
        lines.append(
            f"| {CONDITION_TITLES[c]} | {_f(v['sigma_roll_deg'])} | {_f(v['sigma_pitch_deg'])} "
            f"| {_f(ratio_r, 'x')} / {_f(ratio_p, 'x')}"
            f" | {_f(v['peak_roll_deg'])} / {_f(v['peak_pitch_deg'])} | {_f(v['rms_tilt_deg'])} "
            f"| {_f(v['t_rec_s'], ' s')} | {_f(v['executed_per_recovery'], '', 2)} / "
            f"{_f(v['attempts_per_recovery'], '', 2)} | {_f(v['tilt_at_resume_deg'])} "
            f"| {_f(v['detect_travel_mm'], ' mm', 0)} "
            f"| {_f(v['recoveries'], '', 1)} | {v['topples']}/{v['runs']}"
            f" | {v['runs_with_detection']}/{v['runs']} |")
    return "\n".join(lines)


def interval_table(iv: dict[str, Any]) -> str:
    """The headline figures' means over slips with their 95% intervals, paired by slip:
    sigma, the ratio of none's sigma to this condition's, rms tilt and its difference to the
    PID (below 0: better than the PID)."""
    def ci(d: dict[str, Any] | None, unit: str = "°", digits: int = 2) -> str:
        if not d:
            return "-"
        lo, hi = d["ci"]
        return f"{_f(d['mean'], unit, digits)} [{_f(lo, '', digits)}, {_f(hi, '', digits)}]"

    lines = [f"{iv.get('slips', 0)} slips, each under every condition; {iv['level']:.0%} "
             f"percentile-bootstrap intervals ({iv['resamples']} resamples of slips, the same "
             "for every condition).", "",
             "| Condition | sigma roll | sigma pitch | ratio roll (none / this) | ratio pitch "
             "| rms tilt | rms tilt minus PID |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for c, d in iv["conditions"].items():
        lines.append(f"| {CONDITION_TITLES[c]} | {ci(d.get('sigma_roll_deg'))} | "
                     f"{ci(d.get('sigma_pitch_deg'))} | {ci(d.get('ratio_roll'), 'x')} | "
                     f"{ci(d.get('ratio_pitch'), 'x')} | {ci(d.get('rms_tilt_deg'))} | "
                     f"{ci(d.get('rms_tilt_deg_minus_pid'))} |")
    return "\n".join(lines)


def tables_markdown(result: ExperimentResult) -> str:
    """All tables of an experiment as one markdown document."""
    rows, legs, conds = result.slip_rows, result.protocol.legs, result.protocol.conditions
    positions = result.leg_positions
    s = summary(result)
    parts = ["# Slip experiment: results", "",
             f"{len(legs)} legs x {result.protocol.trials} trial(s) x {len(conds)} conditions; "
             f"wall time {result.wall_s:.0f} s on {result.protocol.jobs} process(es). "
             "Angles are the simulator's true roll and pitch over the metrics window "
             "(docs/experiments.md).", "", "## Summary (means over legs)", "", summary_table(s)]
    parts += ["", "## Headline figures with 95% intervals (paired by slip)", "",
              interval_table(s["intervals"])]
    early = {c: v["early_detections"] for c, v in s["conditions"].items()
             if v["early_detections"]}
    missing = sum(v["runs_without_onset"] for v in s["conditions"].values())
    parts += ["", f"Detections more than {EARLY_DETECTION_S * 1e3:.0f} ms before the event's "
                  "onset (counted as false): "
                  f"{', '.join(f'{c} {n}' for c, n in early.items()) or 'none'}. Runs whose "
                  f"event never started: {missing}. Draws refused by the placement rule (another "
                  "foot would have met the event first): "
                  f"{max((v['redraws'] for v in s['conditions'].values()), default=0)}."]
    if s["targets"]:
        parts += ["", "Targets (efficacy issue, docs/results.md): " + ", ".join(
            f"{k.replace('_', ' ')}: {'yes' if v else '**no**'}" for k, v in s["targets"].items())]
    numbers = {"none": "1", "orientation": "2", "tips": "3", "both": "4", "pid": "P",
               "both+pid": "4P"}
    for c in ("none", "orientation", "tips", "both", "pid", "both+pid"):
        if c in conds:
            parts += ["", sigma_table(rows, c, legs, numbers[c], positions, result.paper)]
    if any(c in conds for c in STABILISER_CONDITIONS):
        parts += ["", trec_table(rows, legs, conds, positions, result.paper)]
    if result.plain_rows:
        parts += ["", "**False detections** on plain floor (no plate):", "",
                  "| Condition | walk | false detections | sensor faults | most of M_constr used "
                  "(1 = its boundary) |", "| --- | ---: | ---: | ---: | ---: |"]
        parts += [f"| {r['condition']} | {r['walk_s']:.0f} s | {r['false_detections']} | "
                  f"{r['faults']} | {r['constraint_usage']:.2f} |" for r in result.plain_rows]
    return "\n".join(parts) + "\n"

"""A course experiment's files: ``runs.csv`` (one row per slip run), ``plain.csv`` (the plain
course walks), ``summary.json`` (:func:`course_summary`), ``course.md`` (its tables) and
``traces.npz``. The summary gives, per condition, the slips of each class (how many ran,
landed on their own surface, were detected in their window, the median foot travel at
detection, sigma, peak and rms tilt, t_rec, topples) and the false detections (outside any
slip's window) per gait, per course segment and per both, in the plain walks and the slip
runs together, with the plain walks' walking seconds per gait and segment beside, how far
along the course they got and the terminal decisions (after one the robot holds)."""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import asdict
from pathlib import Path
from typing import Any

from hexrun.atomic import write_text_atomically
from hexsim.experiment.analysis.metrics import EARLY_DETECTION_S, mean_finite, median_finite
from hexsim.experiment.report.files import json_safe, write_csv, write_traces
from hexsim.experiment.run.course import CourseResult

_MEANS = ("sigma_roll_deg", "sigma_pitch_deg", "peak_roll_deg", "peak_pitch_deg",
          "rms_tilt_deg", "t_rec_s", "executed_per_recovery")


def _slips(rows: list[dict[str, Any]], window_s: float) -> dict[str, Any]:
    """The slip figures of ``rows`` (one condition, one class or all; the metrics window
    ``window_s`` [s])."""
    out: dict[str, Any] = {k: mean_finite(float(r[k]) for r in rows) for k in _MEANS}
    out.update({
        "runs": len(rows),
        "on_own_plate": sum(int(r["on_own_plate"]) for r in rows),
        "runs_with_onset": sum(1 for r in rows if math.isfinite(float(r["t_onset_s"]))),
        "detected": sum(1 for r in rows if math.isfinite(float(r["t_detect_s"]))
                        and -EARLY_DETECTION_S <= float(r["t_detect_s"]) <= window_s),
        "detect_travel_mm": median_finite(float(r["detect_travel_mm"]) for r in rows),
        "topples": sum(int(r["toppled"]) for r in rows),
        "unrecovered": sum(int(r["unrecovered"]) for r in rows),
    })
    return out


def _false(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """False detections of ``rows`` (one condition) by gait, segment and both."""
    both: Counter[str] = Counter()
    for r in rows:
        both.update(json.loads(r["false_where"]))
    by_gait: Counter[str] = Counter()
    by_segment: Counter[str] = Counter()
    for key, n in both.items():
        gait, segment = key.split("/", 1)
        by_gait[gait] += n
        by_segment[segment] += n
    return {"total": sum(both.values()), "by_gait": dict(sorted(by_gait.items())),
            "by_segment": dict(sorted(by_segment.items())),
            "by_gait_segment": dict(sorted(both.items()))}


def course_summary(result: CourseResult) -> dict[str, Any]:
    """The summary of a course experiment (module docstring)."""
    p = result.protocol
    course = result.setup.course
    assert course is not None
    slips, plain = result.slip_rows, result.plain_rows
    out: dict[str, Any] = {
        "scenario": "course", "events": [e.name for e in p.events],
        "classes": list(p.classes), "legs": list(p.legs), "conditions_run": list(p.conditions),
        "trials": p.trials, "jobs": p.jobs, "stream": p.stream, "seed": p.seed,
        "timing": asdict(p.timing), "wall_s": result.wall_s, "course_s": course.seconds,
        "segments": [s._asdict() for s in course.segments],
        "slips": {}, "false_detections": {}, "plain_walk_s": {}, "course_reached_s": {},
        "walked_s": {}}
    for c in p.conditions:
        rows = [r for r in slips if r["condition"] == c]
        w = p.timing.window_s
        out["slips"][c] = {"all": _slips(rows, w), **{
            k: _slips([r for r in rows if r["slip_class"] == k], w) for k in p.classes}}
        prow = [r for r in plain if r["condition"] == c]
        out["false_detections"][c] = {**_false(rows + prow),
                                      "plain": sum(int(r["false_detections"]) for r in prow),
                                      "slip_runs": sum(int(r["false_detections"]) for r in rows),
                                      "gave_up": sum(int(r["gave_up"]) for r in rows + prow)}
        if prow:
            out["plain_walk_s"][c] = sum(float(r["walk_s"]) for r in prow)
            out["course_reached_s"][c] = min(float(r["course_reached_s"]) for r in prow)
            walked: Counter[str] = Counter()
            for r in prow:
                walked.update(json.loads(r["walked_where"]))
            out["walked_s"][c] = {k: round(v, 3) for k, v in sorted(walked.items())}
    return out


def course_markdown(s: dict[str, Any]) -> str:
    """``course.md``: the slips per condition and class, the false detections per condition
    and gait, and per condition and segment."""
    conds, classes = s["conditions_run"], s["classes"]
    lines = [f"# The course: {', '.join(s['events'])} slips, {s['trials']} per class and event",
             "", f"Course {s['course_s']:.0f} s; stream {s['stream']}, seed {s['seed']}.", "",
             "## Slips (runs / on their own plate / detected in the window; median travel at "
             "detection [mm]; mean sigma roll / pitch [deg])", "",
             "| condition | " + " | ".join(["all", *classes]) + " |",
             "| --- |" + " --- |" * (len(classes) + 1)]
    for c in conds:
        cells = []
        for k in ("all", *classes):
            v = s["slips"][c][k]
            cells.append(f"{v['runs']}/{v['on_own_plate']}/{v['detected']}; "
                         f"{_num(v['detect_travel_mm'], 0)}; {_num(v['sigma_roll_deg'], 2)} / "
                         f"{_num(v['sigma_pitch_deg'], 2)}")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    for what, key in (("gait", "by_gait"), ("course segment", "by_segment")):
        names = sorted({n for c in conds for n in s["false_detections"][c][key]})
        lines += ["", f"## False detections per {what} (plain walks and slip runs)", "",
                  "| condition | total | terminal | plain walk reached [s] | "
                  + " | ".join(names) + " |", "| --- | --- | --- | --- |" + " --- |" * len(names)]
        for c in conds:
            f = s["false_detections"][c]
            reached = s["course_reached_s"].get(c)
            lines.append(f"| {c} | {f['total']} | {f['gave_up']} | "
                         f"{'-' if reached is None else f'{reached:.1f}'} | "
                         + " | ".join(str(f[key].get(n, 0)) for n in names) + " |")
    return "\n".join(lines) + "\n"


def _num(v: float | None, digits: int) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def write_course_report(result: CourseResult, out: Path) -> dict[str, Path]:
    """Write the course experiment's files into ``out`` (module docstring)."""
    out.mkdir(parents=True, exist_ok=True)
    s = course_summary(result)
    return {"runs": write_csv(result.slip_rows, out / "runs.csv"),
            "plain": write_csv(result.plain_rows, out / "plain.csv"),
            "summary": write_text_atomically(out / "summary.json",
                                             json.dumps(json_safe(s), indent=2) + "\n"),
            "tables": write_text_atomically(out / "course.md", course_markdown(s)),
            "traces": write_traces(result, out / "traces.npz")}  # type: ignore[arg-type]

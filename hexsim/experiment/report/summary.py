"""An experiment's numbers over legs: per-leg means of a metric, and the summary per condition
(means over legs, ratios to no stabilisation, the efficacy targets, and the headline
figures' 95% intervals paired by slip) written to ``summary.json``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

from hexsim.control.controller import STABILISER_CONDITIONS
from hexsim.experiment.analysis.bootstrap import intervals
from hexsim.experiment.analysis.metrics import mean_finite, median_finite, percentile_finite
from hexsim.experiment.analysis.paper import PAPER_TREC_MAX_BOTH
from hexsim.experiment.run.protocol import ExperimentResult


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
                           "leg_positions": dict(result.leg_positions),
                           "conditions_run": list(conds), "trials": result.protocol.trials,
                           "jobs": result.protocol.jobs, "wall_s": result.wall_s,
                           "stream": result.protocol.stream, "seed": result.protocol.seed,
                           "scenario": asdict(result.protocol.scenario),
                           "timing": asdict(result.protocol.timing)}
    for c in conds:
        cr = [r for r in rows if r["condition"] == c]
        sig = {k: mean_finite(per_leg(rows, c, k).values())
               for k in ("sigma_roll_deg", "sigma_pitch_deg", "peak_roll_deg",
                         "peak_pitch_deg", "rms_tilt_deg", "t_rec_s", "t_rec_total_s",
                         "attempts_per_recovery", "attempts", "executed_per_recovery",
                         "executed_paths", "recoveries", "tilt_at_resume_deg")}
        # the names the efficacy issue asks for (per slip = per recovery)
        sig["executed_attempts_per_slip"] = sig["executed_per_recovery"]
        sig["planning_calls_per_slip"] = sig["attempts_per_recovery"]
        travel = [float(r["detect_travel_mm"]) for r in cr]
        sig["detect_travel_mm"] = median_finite(travel)
        sig["detect_travel_mm_p90"] = percentile_finite(travel, 90)
        sig["topples"] = int(sum(int(r["toppled"]) for r in cr))
        sig["unrecovered"] = int(sum(int(r["unrecovered"]) for r in cr))
        sig["runs"] = len(cr)
        sig["runs_with_detection"] = int(sum(1 for r in cr if int(r["detections"]) > 0))
        sig["early_detections"] = int(sum(int(r.get("early_detection", 0)) for r in cr))
        sig["redraws"] = int(sum(int(r.get("redraws", 0)) for r in cr))
        sig["runs_without_onset"] = int(sum(1 for r in cr
                                            if not math.isfinite(float(r["t_onset_s"]))))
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
    out["intervals"] = intervals(rows, conds)
    out["targets"] = targets(out, per_leg(rows, "both", "t_rec_s"), conds)
    return out


def targets(out: dict[str, Any], trec_per_leg: dict[str, float],
            conds: Sequence[str]) -> dict[str, bool]:
    """The efficacy issue's targets, met or not, from a summary's conditions (empty when
    ``none`` or ``both`` did not run; the PID's and ``both+pid``'s only when they ran)."""
    c = out["conditions"]
    base, both, pid = c.get("none"), c.get("both"), c.get("pid")
    if base is None or both is None:
        return {}
    trec = [v for v in trec_per_leg.values() if math.isfinite(v)]
    stab_topples = sum(c[k]["topples"] for k in conds if k in STABILISER_CONDITIONS)
    false = out["false_detections"]
    t = {
        "sigma_2x": bool(both["ratio_roll"] >= 2 and both["ratio_pitch"] >= 2),
        "sigma_3x": bool(both["ratio_roll"] >= 3 and both["ratio_pitch"] >= 3),
        "t_rec_within_paper": bool(trec and all(v <= PAPER_TREC_MAX_BOTH for v in trec)
                                   and not both["unrecovered"]),
        "t_rec_mean_0.5s": bool(math.isfinite(both["t_rec_s"]) and both["t_rec_s"] <= 0.5),
        "level_at_resume_1deg": bool(math.isfinite(both["tilt_at_resume_deg"])
                                     and both["tilt_at_resume_deg"] <= 1.0),
        "executed_per_slip_1.3": bool(math.isfinite(both["executed_per_recovery"])
                                      and both["executed_per_recovery"] <= 1.3),
        "detect_travel_20mm": bool(math.isfinite(both["detect_travel_mm"])
                                   and both["detect_travel_mm"] <= 20.0),
        "no_topples_with_stabilisation": stab_topples == 0,
        "zero_false_detections": bool(false and all(v == 0 for v in false.values())
                                      and not any(c[k].get("early_detections", 0) for k in conds
                                                  if k in STABILISER_CONDITIONS)),
    }
    if pid is not None:
        keys = ("sigma_roll_deg", "sigma_pitch_deg", "peak_roll_deg", "peak_pitch_deg",
                "rms_tilt_deg")
        t["better_than_pid"] = all(both[k] < pid[k] for k in keys)
        best = c.get("both+pid")
        if best is not None:
            t["both+pid_best"] = all(best["rms_tilt_deg"] <= v["rms_tilt_deg"]
                                     for v in c.values())
    return t

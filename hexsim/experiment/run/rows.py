"""What one run returns to the protocol: its CSV row (:func:`slip_row` for a run with an
event, :func:`plain_row` for a plain-floor walk; metrics of
:mod:`hexsim.experiment.analysis.metrics`) and the traces the figures need (:func:`traces_of`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hexsim.experiment.analysis.metrics import (
    angle_stats,
    count_events,
    foot_travel,
    is_early,
    mean_finite,
    recovery_stats,
    tilt_at,
)
from hexsim.experiment.run.runner import Episode, Setup


def slip_row(setup: Setup, ep: Episode) -> dict[str, Any]:
    """The CSV row of one run with an event (times relative to its onset, angles [deg])."""
    tm = setup.timing
    tr = ep.trial
    stats = angle_stats(ep.truth, ep.t_onset, tm.window_s)
    end = ep.t_onset + tm.window_s if math.isfinite(ep.t_onset) else ep.t_expected
    rec = recovery_stats(ep.recoveries, ep.t_walk, end)
    detections = [e for e in ep.events if e["event"] == "detected"]
    after = [float(e["t"]) for e in detections if ep.t_onset <= float(e["t"]) <= end]
    resumed = [r.t_continue for r in ep.recoveries if ep.t_walk <= r.t_detect <= end]
    attempts = [e for e in ep.events if e["event"] == "attempt"]
    plan_times = [float(e["plan_time_s"]) for e in attempts if "plan_time_s" in e]
    t0 = ep.t_onset
    where = _event_xy(ep)
    extent = _event_size(ep)
    return {
        "leg": tr.leg, "condition": tr.condition, "trial": tr.trial, "seed": tr.seed,
        "offset_x_m": tr.offset[0], "offset_y_m": tr.offset[1],
        "scenario": setup.scenario.name,
        "touchdown": setup.scenario.touchdown if tr.touchdown is None else tr.touchdown,
        "friction": setup.scenario.friction if tr.friction is None else tr.friction,
        "noise": tr.noise, "redraws": tr.redraws,
        "event_x_m": where[0], "event_y_m": where[1],
        "event_size_x_m": extent[0], "event_size_y_m": extent[1],
        "t_onset_s": ep.t_onset - ep.t_walk,
        "sigma_roll_deg": stats.sigma_roll, "sigma_pitch_deg": stats.sigma_pitch,
        "peak_roll_deg": stats.peak_roll, "peak_pitch_deg": stats.peak_pitch,
        "rms_tilt_deg": stats.rms_tilt, "window_samples": stats.n,
        "t_rec_s": rec.t_rec, "t_rec_total_s": rec.t_rec_total,
        "attempts_per_recovery": rec.attempts_mean, "attempts": rec.attempts,
        "executed_per_recovery": rec.executed_mean, "executed_paths": rec.executed,
        "recoveries": rec.recoveries,
        "tilt_at_resume_deg": mean_finite(tilt_at(ep.truth, resumed)),
        "detect_travel_mm": 1000 * foot_travel(ep.tick_t, ep.tips_xy, ep.t_onset,
                                               after[0] if after else math.nan),
        "unrecovered": rec.unrecovered, "detections": len(detections),
        "t_detect_s": (float(detections[0]["t"]) - t0) if detections else math.nan,
        "early_detection": int(is_early(float(detections[0]["t"]) - t0) if detections
                               else False),
        "t_violation_s": ep.monitor_t - t0,
        "slip_m": _slip_distance(ep),
        "toppled": int(ep.toppled), "t_topple_s": ep.t_topple - t0,
        "plan_time_mean_s": float(np.mean(plan_times)) if plan_times else math.nan,
        "plan_time_max_s": float(np.max(plan_times)) if plan_times else math.nan,
        "compute_s": ep.compute_s, "pid_ik_failures": ep.pid_ik_failures,
        "sim_s": float(ep.tick_t[-1]) if len(ep.tick_t) else 0.0, "wall_s": ep.wall_s,
    }


def plain_row(ep: Episode) -> dict[str, Any]:
    """The CSV row of a plain-floor walk (false detections)."""
    walk = ep.truth[:, 0] >= ep.t_walk
    deg = np.degrees(ep.truth[walk, 1:])
    return {
        "condition": ep.trial.condition, "seed": ep.trial.seed,
        "walk_s": float(ep.tick_t[-1] - ep.t_walk) if len(ep.tick_t) else 0.0,
        "false_detections": count_events(ep.events, "detected"),
        "faults": count_events([e for e in ep.events if e["t"] >= ep.t_walk], "fault"),
        "t_violation_s": ep.monitor_t - ep.t_walk,
        "constraint_usage": ep.monitor_peak,
        "sigma_roll_deg": float(deg[:, 0].std()), "sigma_pitch_deg": float(deg[:, 1].std()),
        "toppled": int(ep.toppled), "wall_s": ep.wall_s,
    }


def _slip_distance(ep: Episode) -> float:
    """How far the event leg's foot moved over the ground while on its plate (or in the
    hole) [m]."""
    if not np.any(ep.on_event):
        return 0.0
    xy = ep.tips_xy[ep.on_event]
    return float(np.max(np.linalg.norm(xy - xy[0], axis=1)))


def _event_xy(ep: Episode) -> tuple[float, float]:
    """Where the event lies [m, world]: the trial leg's plate, the hole, or the push's
    point along the walk (nan across)."""
    terrain = ep.event.terrain
    if terrain.plates:
        return terrain.plates[0].centre
    if terrain.hole is not None:
        return terrain.hole.centre
    push = ep.event.push
    return (float(push.at_in_body[0]), math.nan) if push is not None else (math.nan, math.nan)


def _event_size(ep: Episode) -> tuple[float, float]:
    """The trial leg's plate's or the hole's edge lengths [m] (cut back from other feet by
    the placement rule), nan for a push."""
    terrain = ep.event.terrain
    if terrain.plates:
        return terrain.plates[0].size
    if terrain.hole is not None:
        return terrain.hole.size
    return (math.nan, math.nan)


def traces_of(ep: Episode) -> dict[str, np.ndarray]:
    """The arrays the figures need (times relative to the plate contact, or the walk)."""
    t0 = ep.t_onset if math.isfinite(ep.t_onset) else ep.t_walk
    truth = ep.truth.copy()
    truth[:, 0] -= t0
    rec = np.array([(r.t_detect - t0, r.t_continue - t0, r.planning_calls)
                    for r in ep.recoveries], dtype=float).reshape(-1, 3)
    return {"truth": truth.astype(np.float32), "recoveries": rec,
            "tick_t": (ep.tick_t - t0).astype(np.float32), "tick_mode": ep.tick_mode,
            "on_event": ep.on_event, "t_violation": np.array(ep.monitor_t - t0)}



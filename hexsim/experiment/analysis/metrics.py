"""The experiment's metrics, defined once and used for every condition (docs/experiments.md).

All angles are B's *true* roll and pitch about L from the simulator, sampled at the IMU
instants (100 Hz) -- not the noisy IMU stream the controller gets.

- **Window.** ``[t_plate, t_plate + window_s)``: from the slipping foot's first contact with
  the plate, the same length for every condition.
- **sigma_roll, sigma_pitch** [deg]: the standard deviation (about the window's mean,
  ddof 0) of roll and pitch over the window (paper, section 3.4 and Tables 1-4).
- **peak_roll, peak_pitch** [deg]: the largest |roll|, |pitch| in the window; **rms_tilt**
  [deg]: sqrt(mean(roll^2 + pitch^2)) in the window, the tilt about *level* (a robot that
  freezes tilted has a small sigma but not a small rms).
- **t_rec** [s] (eq. 5): ``t_c - t_s`` of one recovery, ``t_s`` the detection (the
  measurement time of the sample that left M_constr), ``t_c`` the servo tick at which the
  gait continues (the executor starts the blend back to the gait); it includes every
  attempt of that recovery. A run's t_rec is the mean over its recoveries detected from the
  start of the walk to the end of the window (a paused robot can step on the plate again:
  that is a new slip and a new recovery); **t_rec_total** is their sum. NaN if some
  recovery never ended.
- **attempts**: planning calls (Algorithm 2's loop, solved or not) per recovery, and in
  total; **executed paths**: recovery paths executed (the paper's "stabilisation attempts")
  per recovery and in total; **recoveries**: how many detections started one.
- **tilt at resume** [deg]: the true tilt sqrt(roll^2 + pitch^2) at the tick at which the gait
  continues, mean over the run's recoveries in the window.
- **detection travel** [mm]: how far the slipping foot has moved over the ground (horizontal,
  world) from its first contact with the plate to the first detection after it.
- **toppled**: the body touched the floor, or |roll| or |pitch| exceeded the limit.
- **false detections**: "detected" events in a walk on plain floor (no plate).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any, NamedTuple

import numpy as np

from hexsim.control.controller import Recovery


class AngleStats(NamedTuple):
    """Roll/pitch statistics over a window [deg]; n is the number of samples."""

    sigma_roll: float
    sigma_pitch: float
    peak_roll: float
    peak_pitch: float
    rms_tilt: float
    n: int


class RecoveryStats(NamedTuple):
    """Recoveries in a run: mean and total t_rec [s] (NaN if one never ended), planning
    calls per recovery and in total, executed paths per recovery and in total, the number of
    recoveries and of those that never ended."""

    t_rec: float
    t_rec_total: float
    attempts_mean: float
    attempts: int
    recoveries: int
    unrecovered: int
    executed_mean: float = math.nan
    executed: int = 0


def window_mask(t: np.ndarray, start: float, length: float) -> np.ndarray:
    """(n,) True for samples with ``start <= t < start + length`` [s]."""
    t = np.asarray(t, dtype=float)
    return (t >= start) & (t < start + length)


def angle_stats(truth: np.ndarray, start: float, length: float) -> AngleStats:
    """Statistics of true roll and pitch over a window.

    Args:
        truth: (n, 3) rows (t [s], roll [rad], pitch [rad]).
        start: window start [s] (NaN: no window, all NaN).
        length: window length [s].
    """
    truth = np.asarray(truth, dtype=float).reshape(-1, 3)
    if not math.isfinite(start):
        return AngleStats(math.nan, math.nan, math.nan, math.nan, math.nan, 0)
    w = window_mask(truth[:, 0], start, length)
    if not np.any(w):
        return AngleStats(math.nan, math.nan, math.nan, math.nan, math.nan, 0)
    deg = np.degrees(truth[w, 1:])  # (m, 2)
    sigma = deg.std(axis=0)
    peak = np.abs(deg).max(axis=0)
    rms = float(np.sqrt(np.mean(np.sum(deg**2, axis=1))))
    return AngleStats(float(sigma[0]), float(sigma[1]), float(peak[0]), float(peak[1]), rms,
                      int(w.sum()))


def recovery_stats(recoveries: Iterable[Recovery], start: float, end: float) -> RecoveryStats:
    """t_rec (eq. 5) and attempts of the recoveries detected in ``[start, end]`` [s].

    Args:
        recoveries: one :class:`~hexsim.control.controller.Recovery` per recovery;
            ``t_continue`` NaN if the gait never continued.
    """
    chosen = [r for r in recoveries if start <= r.t_detect <= end]
    if not chosen:
        return RecoveryStats(math.nan, math.nan, math.nan, 0, 0, 0)
    open_ = sum(1 for r in chosen if not math.isfinite(r.t_continue))
    total = math.nan if open_ else float(sum(r.t_continue - r.t_detect for r in chosen))
    attempts = int(sum(r.planning_calls for r in chosen))
    executed = int(sum(r.executed_paths for r in chosen))
    return RecoveryStats(total / len(chosen), total, attempts / len(chosen), attempts,
                         len(chosen), open_, executed / len(chosen), executed)


def tilt_at(truth: np.ndarray, times: Iterable[float]) -> np.ndarray:
    """True tilt sqrt(roll^2 + pitch^2) [deg] at each time [s]: the last IMU instant at or
    before it (NaN for a non-finite time or one before the first instant).

    Args:
        truth: (n, 3) rows (t [s], roll [rad], pitch [rad]).
    """
    truth = np.asarray(truth, dtype=float).reshape(-1, 3)
    t = np.asarray(list(times), dtype=float)
    out = np.full(t.shape, math.nan)
    ok = np.isfinite(t)
    idx = np.searchsorted(truth[:, 0], t[ok], side="right") - 1
    good = idx >= 0
    vals = np.full(idx.shape, math.nan)
    vals[good] = np.degrees(np.hypot(truth[idx[good], 1], truth[idx[good], 2]))
    out[ok] = vals
    return out


def foot_travel(tick_t: np.ndarray, xy: np.ndarray, t_from: float, t_to: float) -> float:
    """Horizontal distance [m] between a foot's positions at the last ticks at or before
    ``t_from`` and ``t_to`` [s] (NaN if either is not finite or before the first tick).

    Args:
        tick_t: (n,) tick times [s]. xy: (n, 2) the foot's position at each tick [m].
    """
    if not (math.isfinite(t_from) and math.isfinite(t_to)):
        return math.nan
    i, j = np.searchsorted(tick_t, [t_from, t_to], side="right") - 1
    if i < 0 or j < 0:
        return math.nan
    return float(np.linalg.norm(np.asarray(xy)[j] - np.asarray(xy)[i]))


EARLY_DETECTION_S = 0.05
"""A slip run's first detection more than this before the event's onset [s] is a false
detection: nothing had slid yet (the sensors' and the onset rule's timing are finer)."""


def is_early(t_detect_from_onset: float) -> bool:
    """Whether a first detection at ``t_detect_from_onset`` [s] (NaN: none) was false."""
    return math.isfinite(t_detect_from_onset) and t_detect_from_onset < -EARLY_DETECTION_S


def count_events(events: Iterable[dict[str, Any]], name: str = "detected") -> int:
    """How many events of one kind (default: slip detections) a log holds."""
    return sum(1 for e in events if e.get("event") == name)


def mean_finite(values: Iterable[float]) -> float:
    """Mean of the finite values (NaN if there are none)."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    return float(v.mean()) if v.size else math.nan


def median_finite(values: Iterable[float]) -> float:
    """Median of the finite values (NaN if there are none)."""
    return percentile_finite(values, 50)


def percentile_finite(values: Iterable[float], q: float) -> float:
    """The q-th percentile (0-100) of the finite values (NaN if there are none)."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    return float(np.percentile(v, q)) if v.size else math.nan

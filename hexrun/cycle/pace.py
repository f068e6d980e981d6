"""The gait cycle's pace: the time between its samples at the gait's speed."""

from __future__ import annotations

import math

import numpy as np


def cycle_sample_dt(cycle_time: np.ndarray, period: float | None) -> float | None:
    """The time between a cycle's samples at the gait's pace [s]: its ``period`` [s] over
    its samples, else the median step of its samples' times ``cycle_time`` [s]; None if
    neither is known and positive."""
    n = len(cycle_time)
    if period is not None and math.isfinite(period) and period > 0 and n:
        return float(period) / n
    steps = np.diff(np.asarray(cycle_time, dtype=float))
    dt = float(np.median(steps)) if steps.size else math.nan
    return dt if math.isfinite(dt) and dt > 0 else None

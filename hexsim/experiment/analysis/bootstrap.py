"""95% confidence intervals for an experiment's headline figures: a percentile bootstrap over
slips, paired by slip between conditions.

A slip is what every condition ran alike: a (leg, trial) of a protocol, or a slip number of
the randomised protocol. One resample draws slips with replacement and applies the same draw
to every condition, so the interval of a ratio to ``none`` or of a difference to the PID
carries the pairing (a slip that is hard for every condition moves both sides together).
Intervals are the 2.5th and 97.5th percentiles of :data:`RESAMPLES` resampled means, seeded
(:data:`SEED`), so a summary is reproducible. Details: docs/experiments.md, "Metrics".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

RESAMPLES = 4000
SEED = 0
LEVEL = 0.95
HEADLINE = ("sigma_roll_deg", "sigma_pitch_deg", "peak_roll_deg", "peak_pitch_deg",
            "rms_tilt_deg")
"""The figures given with intervals (means over slips)."""


def slip_key(row: dict[str, Any]) -> tuple[Any, ...]:
    """What identifies a row's slip across conditions."""
    return (row["slip"],) if "slip" in row else (row["leg"], int(row["trial"]))


def paired(rows: Sequence[dict[str, Any]], key: str,
           conditions: Sequence[str]) -> np.ndarray:
    """(slips, conditions) values of ``key``, one row per slip every condition ran (slips
    some condition lacks are left out; non-finite values stay NaN)."""
    by: dict[tuple[Any, ...], dict[str, float]] = {}
    for r in rows:
        v = r.get(key)
        by.setdefault(slip_key(r), {})[r["condition"]] = \
            float(v) if v is not None and v != "" else math.nan
    full = [s for s in by.values() if all(c in s for c in conditions)]
    return np.array([[s[c] for c in conditions] for s in full], dtype=float).reshape(
        -1, len(conditions))


def resampled_means(values: np.ndarray, resamples: int = RESAMPLES,
                    seed: int = SEED) -> np.ndarray:
    """(resamples, conditions) means over slips, every resample the same slips for every
    condition (NaN-aware: a slip without a value for a condition does not count there)."""
    n = values.shape[0]
    if n == 0:
        return np.full((resamples, values.shape[1]), math.nan)
    pick = np.random.default_rng(seed).integers(0, n, size=(resamples, n))
    drawn = values[pick]  # (resamples, n, conditions)
    finite = np.isfinite(drawn)
    counts = finite.sum(axis=1)
    sums = np.where(finite, drawn, 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), math.nan)


def _interval(samples: np.ndarray) -> list[float]:
    ok = samples[np.isfinite(samples)]
    if ok.size < 0.9 * samples.size:  # mostly undefined (e.g. a ratio to zero)
        return [math.nan, math.nan]
    tail = 100 * (1 - LEVEL) / 2
    return [float(np.percentile(ok, tail)), float(np.percentile(ok, 100 - tail))]


def intervals(rows: Sequence[dict[str, Any]], conditions: Sequence[str],
              reference: str = "none", baseline: str = "pid") -> dict[str, Any]:
    """Per condition and headline figure: the mean over slips and its interval; the ratio of
    ``reference``'s sigma to the condition's (roll and pitch) and the difference to
    ``baseline`` (condition minus baseline: below 0 is better), each with its paired
    interval. Also the number of slips used."""
    conds = list(conditions)
    out: dict[str, Any] = {"level": LEVEL, "resamples": RESAMPLES, "seed": SEED,
                           "conditions": {c: {} for c in conds}}
    for key in HEADLINE:
        values = paired(rows, key, conds)
        out["slips"] = int(values.shape[0])
        means = resampled_means(values)
        point = np.nanmean(values, axis=0) if values.size else np.full(len(conds), math.nan)
        for j, c in enumerate(conds):
            d = out["conditions"][c]
            d[key] = {"mean": float(point[j]), "ci": _interval(means[:, j])}
            if baseline in conds and c != baseline:
                b = conds.index(baseline)
                d[f"{key}_minus_{baseline}"] = {"mean": float(point[j] - point[b]),
                                                "ci": _interval(means[:, j] - means[:, b])}
            if key.startswith("sigma_") and reference in conds:
                r = conds.index(reference)
                axis = key.split("_")[1]
                with np.errstate(invalid="ignore", divide="ignore"):
                    ratio = means[:, r] / means[:, j]
                    p = point[r] / point[j] if point[j] > 0 else math.nan
                d[f"ratio_{axis}"] = {"mean": float(p), "ci": _interval(ratio)}
    return out

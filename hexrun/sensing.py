"""Sensor samples as the robot delivers them: validation and the IMU's roll and pitch.

The two streams arrive at their own rates (joints ~35 Hz, IMU ~100 Hz) with their own
timestamps. A sample is accepted only if its time is finite and later than the previous
sample of the same stream, and its values are finite and plausible; otherwise it is
refused with a reason and the previous sample stays in force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hexrun.geometry import roll_pitch_from_quaternion


class Reading(NamedTuple):
    """A validated sample's ``value`` (joints (nq,) [rad] or (roll, pitch) [rad]);
    ``reason`` is empty when accepted."""

    value: np.ndarray | tuple[float, float] | None
    reason: str


def check_time(t: object, last: float) -> tuple[float, str]:
    """A stream timestamp: finite and strictly later than ``last``."""
    try:
        tf = float(t)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan, f"timestamp {t!r} is not a number"
    if not math.isfinite(tf):
        return tf, f"timestamp {tf} is not finite"
    if tf <= last:
        return tf, f"timestamp {tf:.6f} s is not after the previous sample ({last:.6f} s)"
    return tf, ""


def check_joints(q: object, lower: np.ndarray, upper: np.ndarray, slack: float = 0.0) -> Reading:
    """Joint angles [rad]: the right length, finite, within [lower - slack, upper + slack]."""
    try:
        arr = np.array(q, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return Reading(None, "joint sample is not numeric")
    if arr.shape != lower.shape:
        return Reading(None,
                       f"joint sample has {arr.size} values, expected {lower.size}")
    lo, hi = (lower - slack, upper + slack) if slack else (lower, upper)
    if ((arr >= lo) & (arr <= hi)).all():  # NaN fails both: one test
        return Reading(arr, "")
    if not np.all(np.isfinite(arr)):
        return Reading(None, "joint sample has NaN or inf")
    j = int(np.flatnonzero((arr < lo) | (arr > hi))[0])  # finite and not all within
    return Reading(None, f"joint {j} at {arr[j]:.3f} rad is beyond its limits")


def check_quaternion(quat: object, tolerance: float = 0.1) -> Reading:
    """IMU orientation (w, x, y, z): finite, norm within 1 +- ``tolerance`` (renormalised)."""
    if isinstance(quat, str | bytes):  # "1000" would iterate to (1, 0, 0, 0)
        return Reading(None, "IMU sample is not a 4-element quaternion")
    try:
        w, x, y, z = (float(v) for v in quat)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        return Reading(None, "IMU sample is not a 4-element quaternion")
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(norm):
        return Reading(None, "IMU quaternion has NaN or inf")
    if abs(norm - 1.0) > tolerance:
        return Reading(None, f"IMU quaternion norm {norm:.3f} is not 1")
    return Reading(roll_pitch_from_quaternion(w / norm, x / norm, y / norm, z / norm), "")


@dataclass
class SensorState:
    """The stabiliser's latest accepted samples and what has been done with them."""

    q: np.ndarray | None = None  # (nq,) the latest joints [rad]
    tips: np.ndarray | None = None  # (L, 3) their foot tips in B [m]
    t_joints: float = -math.inf  # [s]
    rp: tuple[float, float] | None = None  # the latest IMU roll and pitch about H [rad]
    t_imu: float = -math.inf  # [s]
    new_joints: bool = False  # q is not yet in the list A
    new_imu: bool = False  # rp is not yet learnt by the ground estimate
    phase_index: int | None = None  # the tracker's cycle sample for q
    facets: np.ndarray | None = None  # (m, 3) resting facets' normals in B ...
    t_facets: float = -math.inf  # ... of the joint sample taken then [s]


def finite_or_nan(t: object) -> float:
    """``t`` as a float if it is a finite number, else NaN."""
    try:
        tf = float(t)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan
    return tf if math.isfinite(tf) else math.nan

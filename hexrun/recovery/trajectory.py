"""From a planned joint-space path to something the servos can execute.

:func:`densify` inserts states so that no foot tip (in the body frame B) moves more than
``tip_step`` [m] between consecutive states, keeping every original state; the inserted
states lie on the straight joint-space segments the planner checked, so they satisfy the
same validity rule. :func:`time_parameterise` gives each segment the shortest duration that
keeps every joint within its speed limit.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexrun.model.kinematics import HexapodModel
from hexrun.recovery.problem import RecoveryError

MIN_SEGMENT_S = 1e-3
"""[s] shortest segment duration of :func:`time_parameterise`."""
_MAX_ROUNDS = 30


class Trajectory(NamedTuple):
    """A timed joint-space path.

    Attributes:
        q: (m, nq) configurations [rad].
        t: (m,) times from the first state, t[0] = 0, strictly increasing [s].
    """

    q: np.ndarray
    t: np.ndarray


def _max_tip_steps(model: HexapodModel, path: np.ndarray, counts: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Subdivide segment i of ``path`` into ``counts[i]`` equal joint-space steps.

    Returns the states (sum(counts) + 1, nq) and, per segment, the largest tip displacement
    between consecutive states (len(path) - 1,) [m].
    """
    seg = np.repeat(np.arange(len(counts)), counts)  # segment of each step
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    k = np.arange(int(counts.sum())) - first[seg]  # step index within its segment
    frac = (k / counts[seg])[:, None]
    a, b = path[:-1][seg], path[1:][seg]
    states = np.concatenate([a + frac * (b - a), path[-1:]])
    tips = model.tips_in_body(states)  # (s + 1, L, 3)
    moved = np.linalg.norm(np.diff(tips, axis=0), axis=-1).max(axis=1)  # (s,)
    worst = np.zeros(len(counts))
    np.maximum.at(worst, seg, moved)
    return states, worst


def densify(model: HexapodModel, path: np.ndarray, tip_step: float) -> np.ndarray:
    """Insert states so that no foot tip moves more than ``tip_step`` between neighbours.

    Each segment is split into equal joint-space steps; the number of steps starts from the
    chord of the tips and is raised until the bound holds on the actual states (so it holds
    exactly, not only to first order).

    Args:
        model: the kinematic model (tips in B).
        path: (m, nq) configurations [rad], m >= 1.
        tip_step: largest tip displacement between consecutive states [m], > 0.

    Returns:
        (m', nq) with m' >= m; the original states appear in order, unchanged.

    Raises:
        RecoveryError: bad shapes, non-finite states or tip_step.
    """
    path = np.asarray(path, dtype=np.float64)
    if path.ndim != 2 or path.shape[1] != model.nq or len(path) < 1:
        raise RecoveryError(f"path has shape {path.shape}, expected (m >= 1, {model.nq})")
    if not np.all(np.isfinite(path)):
        raise RecoveryError("path holds non-finite joint angles")
    if not (math.isfinite(tip_step) and tip_step > 0):
        raise RecoveryError(f"tip_step = {tip_step!r}: expected a finite length > 0 [m]")
    if len(path) == 1:
        return path.copy()
    tips = model.tips_in_body(path)
    chord = np.linalg.norm(np.diff(tips, axis=0), axis=-1).max(axis=1)  # (m - 1,)
    counts = np.maximum(1, np.ceil(chord / tip_step)).astype(np.int64)
    for _ in range(_MAX_ROUNDS):
        states, worst = _max_tip_steps(model, path, counts)
        over = worst > tip_step
        if not np.any(over):
            return states
        # displacement scales ~ 1/count: grow in proportion, at least by one step
        grow = np.ceil(counts * worst / tip_step * 1.05).astype(np.int64)
        counts = np.where(over, np.maximum(grow, counts + 1), counts)
    raise RecoveryError(f"could not densify the path to {tip_step * 1e3:.3f} mm tip steps")


def time_parameterise(path: np.ndarray, joint_speed: float | np.ndarray) -> np.ndarray:
    """Times of the states of a path moving every joint at most at ``joint_speed``.

    Segment k lasts ``max(max_j |q[k+1, j] - q[k, j]| / joint_speed_j, MIN_SEGMENT_S)``,
    rounded up by a relative 1e-12 (more only if needed) so that ``|dq_j| <= joint_speed_j *
    dt`` holds in floating point for the differences ``dt`` of the returned times.

    Args:
        path: (m, nq) configurations [rad], m >= 1.
        joint_speed: scalar or (nq,) speed limits [rad/s], > 0.

    Returns:
        (m,) times [s], starting at 0, strictly increasing.

    Raises:
        RecoveryError: bad shapes, non-finite states or speeds.
    """
    path = np.asarray(path, dtype=np.float64)
    if path.ndim != 2 or len(path) < 1:
        raise RecoveryError(f"path has shape {path.shape}, expected (m >= 1, nq)")
    if not np.all(np.isfinite(path)):
        raise RecoveryError("path holds non-finite joint angles")
    speed = np.asarray(joint_speed, dtype=np.float64)
    if speed.ndim > 1 or (speed.ndim == 1 and speed.shape != (path.shape[1],)):
        raise RecoveryError(f"joint_speed has shape {speed.shape}, expected () or "
                            f"({path.shape[1]},)")
    if not (np.all(np.isfinite(speed)) and np.all(speed > 0)):
        raise RecoveryError("joint_speed must be finite and > 0 [rad/s]")
    dq = np.abs(np.diff(path, axis=0))  # (m - 1, nq)
    need = np.maximum((dq / speed).max(axis=1, initial=0.0), MIN_SEGMENT_S)  # (m - 1,)
    inflate = 1e-12
    for _ in range(_MAX_ROUNDS):
        t = np.concatenate([[0.0], np.cumsum(need * (1.0 + inflate))])
        if np.all(dq <= speed * np.diff(t)[:, None]):
            return t
        inflate *= 10.0
    raise RecoveryError("could not time the path within the joint speed limits")


def make_trajectory(model: HexapodModel, path: np.ndarray, *, tip_step: float,
                    joint_speed: float | np.ndarray) -> Trajectory:
    """:func:`densify` then :func:`time_parameterise` (e.g. RuntimeConfig.path_tip_step,
    RuntimeConfig.joint_speed)."""
    q = densify(model, path, tip_step)
    return Trajectory(q, time_parameterise(q, joint_speed))

"""The recovery problem as plain data: where the robot is, where to go, which states are valid.

A slip is detected when the measured configuration c_current (joints from the servos,
roll and pitch from the IMU) is outside M_constr. Recovery plans a joint-space path from
c_current to a cached stable configuration c_stable (Algorithm 2, *findStablePath*). The
start is outside M_constr by definition, so "valid = inside M_constr" would reject the
start itself; the rule below admits it and only forbids getting worse.

Anchored orientation. Planning needs the body orientation of configurations that were
never measured, so it is predicted from the support plane (:meth:`ConstraintMap.predict`).
The prediction and the IMU disagree (slope, compliance, the slip itself), and only the
measurement is trusted at the start. The orientation used for a state q is therefore the
prediction *anchored* to the measurement::

    (roll, pitch)_f(q) = predicted_f(q) + orientation_offset   for every resting facet f,
    orientation_offset = measured(start) - predicted_f*(start)              [rad]

where f* is the start's facet nearest the measurement (the one the robot stands on), so the
start is evaluated on it exactly as the detector saw it; the foot tips in L are recomputed
with the anchored angles of each facet (:func:`~hexrun.model.constraints.predicted_state`).

Scalar violation w.r.t. M_constr (outer cuboids D and Theta) in the problem's mode::

    V(q) = sum_legs dist(tip_leg(q), outer cuboid)                 [m]   (modes tips, both)
         + angle_scale * (roll excess + pitch excess)               [m]   (modes orientation, both)

each distance and excess the worst over the state's facets, with ``angle_scale`` = mean |z|
of the cuboid centres in L (the nominal body height, ~0.35 m, so 1 deg of tilt weighs like
~6 mm of tip error). V = 0 exactly on M_constr.

VALIDITY RULE. A state q is valid iff
  (a) lower <= q <= upper (joint limits; NaN is never valid),
  (b) the model predicts a resting support with the stability margin on every resting facet
      (``support.stable``), unless the start itself has none (then (b) is dropped: the
      prediction is not usable there),
  (c) V(q) <= V(start) + 1e-9: the path never gets further from M_constr than the start.
The start is valid by construction (unless outside the joint limits or NaN); c_stable, in
M_stable under the prediction, is valid whenever the anchoring does not push it out.

GOAL. The planner connects to the state c_stable exactly. :func:`in_stable_anchored` says
whether a state is in M_stable (inner cuboids, Theta, support, on every facet) under the
anchored orientation -- what the detector is expected to see after executing the path.

Nothing here imports OMPL: tests can check a problem without running a planner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexrun.config import MODES
from hexrun.errors import RecoveryError
from hexrun.model.constraints import (
    ConstraintMap,
    TaskState,
    concat_states,
    predicted_state,
    rotate_to_local,
)
from hexrun.model.support import Support

_CHUNK = 1024  # configurations per vectorised pass (as ConstraintMap.predict)
VIOLATION_SLACK = 1e-9
"""[m] tolerance of rule (c): V(q) <= V(start) + VIOLATION_SLACK."""



@dataclass(frozen=True)
class RecoveryProblem:
    """One recovery query (see the module docstring for the validity rule).

    Attributes:
        start: (nq,) the measured configuration c_current [rad] (may be non-finite: a
            broken reading gives a problem whose start is invalid).
        goal: (nq,) c_stable [rad].
        lower, upper: (nq,) joint limits [rad].
        orientation_offset: (2,) measured minus predicted (roll, pitch) at the start [rad].
        start_violation: V(start) [m].
        start_supported: the model predicts a resting support at the start; when False,
            rule (b) is not applied.
        mode: "tips", "orientation" or "both".
        check_step: largest joint-space distance between checked states on an edge [rad].
        angle_scale: weight of the angle excess in V [m/rad].
    """

    start: np.ndarray
    goal: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    orientation_offset: np.ndarray
    start_violation: float
    start_supported: bool
    mode: str
    check_step: float
    angle_scale: float

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise RecoveryError(f"mode {self.mode!r}: expected one of {', '.join(MODES)}")
        nq = np.asarray(self.start).reshape(-1).shape[0]
        for name, shape in (("start", (nq,)), ("goal", (nq,)), ("lower", (nq,)),
                            ("upper", (nq,)), ("orientation_offset", (2,))):
            arr = np.array(getattr(self, name), dtype=np.float64)
            if arr.shape != shape:
                raise RecoveryError(f"{name} has shape {arr.shape}, expected {shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if not (np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper))
                and np.all(self.lower <= self.upper)):
            raise RecoveryError("joint limits must be finite with lower <= upper")
        for name in ("check_step", "angle_scale"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise RecoveryError(f"{name} = {v!r}: expected a finite value > 0")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "start_violation", float(self.start_violation))
        object.__setattr__(self, "start_supported", bool(self.start_supported))

    @property
    def nq(self) -> int:
        """Joints per configuration."""
        return int(self.start.shape[0])


def angle_scale_of(cmap: ConstraintMap) -> float:
    """Mean |z| of the cuboid centres in L: the nominal body height [m], used as [m/rad]."""
    return float(np.mean(np.abs(cmap.constraints.centres_in_local[:, 2])))


def build_recovery_problem(
    cmap: ConstraintMap,
    q_current: np.ndarray,
    roll_measured: float,
    pitch_measured: float,
    c_stable: np.ndarray,
    *,
    check_step: float,
    mode: str | None = None,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
) -> RecoveryProblem:
    """The recovery problem from a measurement to a stable configuration.

    Args:
        cmap: the constraint map (model, cuboids, Theta).
        q_current: (nq,) measured joints c_current [rad].
        roll_measured, pitch_measured: IMU orientation of B about L [rad].
        c_stable: (nq,) the target, normally a point of P [rad].
        check_step: edge-check spacing [rad]; use the artefact's ``build["check_step_rad"]``.
        mode: constraints of V (default: the cmap's mode).
        lower, upper: (nq,) joint limits [rad] (default: the model's).

    Raises:
        RecoveryError: wrong shapes or parameters. Non-finite measurements are accepted
            (the start is then invalid and the planner says so).
    """
    model = cmap.model
    q = np.asarray(q_current, dtype=np.float64).reshape(-1)
    goal = np.asarray(c_stable, dtype=np.float64).reshape(-1)
    if q.shape != (model.nq,) or goal.shape != (model.nq,):
        raise RecoveryError(f"q_current {q.shape} and c_stable {goal.shape} must both have "
                            f"shape ({model.nq},)")
    mode = cmap.constraints.mode if mode is None else mode
    angle_scale = angle_scale_of(cmap)
    tips_in_body, sup = _predict_body(cmap, q[None])  # the model's prediction, once
    measured = np.array([float(roll_measured), float(pitch_measured)])
    offset = measured - _nearest_facet(sup, measured)
    with np.errstate(invalid="ignore", over="ignore"):  # V(start), as violation_scalar
        v0 = float(_violation(cmap, tips_in_body, sup, offset, mode, angle_scale)[0])
    if not np.all(np.isfinite(q)):
        v0 = math.nan
    return RecoveryProblem(
        start=q, goal=goal,
        lower=model.lower if lower is None else lower,
        upper=model.upper if upper is None else upper,
        orientation_offset=offset, start_violation=v0,
        start_supported=bool(sup.stable[0]),
        mode=mode, check_step=check_step, angle_scale=angle_scale,
    )


def _nearest_facet(sup: Support, measured: np.ndarray) -> np.ndarray:
    """(roll, pitch) [rad] of the start's facet nearest the measurement (the one the robot
    stands on, as far as the IMU tells); NaN measurements give the primary facet."""
    angles = np.stack([sup.facet_roll, sup.facet_pitch], axis=1)  # (m, 2), one configuration
    with np.errstate(invalid="ignore"):
        gap = np.sum((angles - measured) ** 2, axis=1)
    k = int(np.argmin(gap)) if np.all(np.isfinite(gap)) else int(sup.primary[0])
    return angles[k]


def anchored_state(cmap: ConstraintMap, Q: np.ndarray, orientation_offset: np.ndarray
                   ) -> TaskState:
    """f_C^T of a batch with the anchored orientation: Q (n, nq) -> TaskState (n states).

    The support is the model's prediction, as in :meth:`ConstraintMap.predict` (every facet,
    its ``min_margin``); every facet's roll and pitch are the prediction plus
    ``orientation_offset`` (2,) [rad]; the tips are rotated into L once per facet.
    """
    Q = np.asarray(Q, dtype=np.float64).reshape(-1, cmap.model.nq)
    if Q.shape[0] > _CHUNK:
        return concat_states([anchored_state(cmap, Q[i:i + _CHUNK], orientation_offset)
                              for i in range(0, Q.shape[0], _CHUNK)])
    tips_in_body, sup = _predict_body(cmap, Q)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return predicted_state(tips_in_body, sup, orientation_offset)


def _predict_body(cmap: ConstraintMap, Q: np.ndarray) -> tuple[np.ndarray, Support]:
    """The model's prediction for Q (n, nq): tips in B (n, L, 3) [m] and the support (the
    same prediction as ConstraintMap.predict, before the rotation into L)."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        tips_in_body, com = cmap.model.tips_and_com(Q)
        return tips_in_body, cmap.support.predict(tips_in_body, com)


def violation_scalar(cmap: ConstraintMap, problem: RecoveryProblem, Q: np.ndarray
                     ) -> np.ndarray:
    """V(q) of a batch Q (n, nq) w.r.t. M_constr under the anchored orientation -> (n,) [m].

    NaN for non-finite configurations.
    """
    Q = np.asarray(Q, dtype=np.float64).reshape(-1, problem.nq)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        v = _violation_and_support(cmap, problem, Q)[0]
    v[~np.all(np.isfinite(Q), axis=1)] = np.nan
    return v


def validity(cmap: ConstraintMap, problem: RecoveryProblem, Q: np.ndarray) -> np.ndarray:
    """The validity rule (module docstring) for a batch Q (n, nq) -> (n,) bool."""
    Q = np.asarray(Q, dtype=np.float64).reshape(-1, problem.nq)
    ok = np.logical_and.reduce((problem.lower <= Q) & (problem.upper >= Q), axis=1)  # NaN: no
    n_inside = np.count_nonzero(ok)
    if not n_inside:
        return ok
    if n_inside < len(ok):  # the others are invalid: evaluate a finite stand-in in their rows
        Q = np.where(ok[:, None], Q, problem.lower)
    v, stable = _violation_and_support(cmap, problem, Q)
    ok &= v <= problem.start_violation + VIOLATION_SLACK  # NaN -> False
    if problem.start_supported:
        ok &= stable
    return ok


def _violation_and_support(cmap: ConstraintMap, problem: RecoveryProblem, Q: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """V [m] and ``support.stable`` (n,) of a batch Q (n, nq), without building the task
    state (:func:`validity` passes finite configurations within the joint limits, which raise
    no floating-point warning; :func:`violation_scalar` silences them)."""
    if Q.shape[0] > _CHUNK:
        parts = [_violation_and_support(cmap, problem, Q[i:i + _CHUNK])
                 for i in range(0, Q.shape[0], _CHUNK)]
        return np.concatenate([v for v, _ in parts]), np.concatenate([s for _, s in parts])
    tips_in_body, com = cmap.model.tips_and_com(Q)
    sup = cmap.support.predict(tips_in_body, com)
    offset = problem.orientation_offset
    if math.isfinite(offset[0]) and math.isfinite(offset[1]):
        v = _violation(cmap, tips_in_body, sup, offset, problem.mode, problem.angle_scale)
    else:  # a broken measurement: V is NaN
        with np.errstate(invalid="ignore"):
            v = _violation(cmap, tips_in_body, sup, offset, problem.mode, problem.angle_scale)
    return v, sup.stable


def _violation(cmap: ConstraintMap, tips_in_body: np.ndarray, sup: Support,
               orientation_offset: np.ndarray, mode: str, angle_scale: float) -> np.ndarray:
    """V (n,) [m] of a prediction (tips (n, L, 3) in B, its support) anchored by the offset
    (2,) [rad]: the tip distances and angle excesses of :meth:`Constraints.violation` (outer
    cuboids), masked by ``mode``, on every facet of
    :func:`~hexrun.model.constraints.predicted_state`, with the same arithmetic (the same bits)."""
    c = cmap.constraints
    n = len(sup.stable)
    starts = None if len(sup.facet_row) == n else np.searchsorted(sup.facet_row, np.arange(n))
    angles = np.concatenate([sup.facet_roll, sup.facet_pitch]).reshape(2, -1) \
        + orientation_offset[:, None]  # (2, m): roll, pitch on each facet [rad]
    v = 0.0  # the tip distances' sum, then the angle excesses
    if mode != "orientation":
        local = rotate_to_local(tips_in_body[sup.facet_row], angles[0], angles[1])
        excess = np.maximum(np.abs(local - c.centres_in_local) - c.outer_half, 0.0)
        tips = np.sqrt(np.add.reduce(excess * excess, axis=-1))  # np.linalg.norm's formula
        v = (tips if starts is None else np.maximum.reduceat(tips, starts)).sum(axis=1)
    if mode != "tips":
        excess = np.maximum(np.abs(angles) - np.array([[c.roll_limit], [c.pitch_limit]]), 0.0)
        if starts is not None:
            excess = np.maximum.reduceat(excess, starts, axis=1)
        v = v + angle_scale * (excess[0] + excess[1])
    return v


def in_stable_anchored(cmap: ConstraintMap, problem: RecoveryProblem, Q: np.ndarray
                       ) -> np.ndarray:
    """(n,) Q (n, nq) inside M_stable (inner cuboids, Theta, resting support, on every
    facet) in the problem's mode, under the anchored orientation."""
    Q = np.asarray(Q, dtype=np.float64).reshape(-1, problem.nq)
    state = anchored_state(cmap, Q, problem.orientation_offset)
    with np.errstate(invalid="ignore"):
        viol = cmap.constraints.violation(state, inner=True).masked(problem.mode)
    return np.all(np.isfinite(Q), axis=1) & ~viol.outside()


def edge_steps(a: np.ndarray, b: np.ndarray, check_step: float) -> int:
    """The steps n of the segment a -> b (nq,) at check_step [rad]: max(1, ceil(|b - a| /
    check_step)), 1 when the length is not finite."""
    d = float(np.linalg.norm(b - a))
    return max(1, math.ceil(d / check_step)) if math.isfinite(d) else 1


def edge_states(a: np.ndarray, b: np.ndarray, check_step: float) -> np.ndarray:
    """States on the segment a -> b (nq,) spaced <= check_step [rad], both ends included:
    (n + 1, nq) with n = :func:`edge_steps` (the compiled kernel,
    :func:`hexrun.kernels.recovery.recovery_edge_valid`, makes the same states)."""
    n = edge_steps(a, b, check_step)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    Q = a + t * (b - a)
    Q[0], Q[-1] = a, b  # exactly the ends (a + 1 * (b - a) may round; NaN must not spread)
    return Q


def path_states(path: np.ndarray, check_step: float) -> np.ndarray:
    """Every state checked on a path (m, nq) at check_step: the vertices and the edge states
    between them, in order -> (k, nq)."""
    path = np.asarray(path, dtype=np.float64)
    if len(path) == 1:
        return path.copy()
    parts = [edge_states(path[i], path[i + 1], check_step)[:-1] for i in range(len(path) - 1)]
    parts.append(path[-1:])
    return np.concatenate(parts)

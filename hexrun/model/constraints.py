"""The constraint map f_C^T and membership of M_constr and M_stable.

``f_C^T(q, R_local_body)`` gives the foot tips in the local frame L and the body's roll
and pitch about L. L shares B's origin and heading, with its x-y plane parallel to the
ground, so ``tips_in_local = R_local_body @ tips_in_body``. At run time R_local_body
comes from the IMU; for planning it is predicted from the model (:mod:`hexrun.model.support`).

T_constr = (outer cuboids D, Theta) and T_stable = (inner cuboids d, Theta); every
cuboid is axis-aligned in L and centred on the leg's nominal tip position. A mode
selects which constraints apply: ``tips``, ``orientation`` or ``both``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hexrun.config import MODES
from hexrun.errors import ConfigError
from hexrun.geometry import rotate_to_local
from hexrun.model.kinematics import HexapodModel
from hexrun.model.support import Support, SupportPredictor, concat_supports

_CHUNK = 1024  # configurations per vectorised pass: keeps the temporaries in cache


class FacetStates(NamedTuple):
    """f_C^T on every facet of a predicted batch (:mod:`hexrun.model.support`, rule 5).

    Attributes:
        row: (m,) configuration of each facet, non-decreasing; every configuration has one
            or more.
        tips_in_local: (m, L, 3) the tips rotated into L with the facet's orientation [m].
        roll, pitch: (m,) the body's orientation about L on the facet [rad].
    """

    row: np.ndarray
    tips_in_local: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray

    def starts(self, n: int) -> np.ndarray:
        """(n,) first facet of each of the n configurations (for ``ufunc.reduceat``)."""
        return np.searchsorted(self.row, np.arange(n))


class TaskState(NamedTuple):
    """f_C^T of a batch: what the constraints are evaluated on.

    Attributes:
        tips_in_local: (n, L, 3) [m] (with a prediction: on the primary facet).
        roll, pitch: (n,) [rad] (with a prediction: on the primary facet).
        support: the model's support prediction, or None when orientation was measured.
        facets: with a prediction, the same on every facet; the constraints hold only if
            they hold on every facet. None when orientation was measured.
    """

    tips_in_local: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    support: Support | None
    facets: FacetStates | None = None


def predicted_state(tips_in_body: np.ndarray, support: Support,
                    orientation_offset: np.ndarray | None = None) -> TaskState:
    """The task state of a support prediction on every facet: tips (n, L, 3) in B [m].

    With ``orientation_offset`` (2,) [rad] every facet's roll and pitch are shifted by it
    (the recovery's anchored orientation, :mod:`hexrun.recovery.problem`).
    """
    roll, pitch = support.facet_roll, support.facet_pitch
    if orientation_offset is not None:
        roll = roll + orientation_offset[0]
        pitch = pitch + orientation_offset[1]
    tips = rotate_to_local(tips_in_body[support.facet_row], roll, pitch)
    p = support.primary
    return TaskState(tips[p], roll[p], pitch[p], support,
                     FacetStates(support.facet_row, tips, roll, pitch))


def concat_states(parts: list[TaskState]) -> TaskState:
    """One predicted TaskState from those of consecutive batches."""
    support = concat_supports([s.support for s in parts])  # type: ignore[misc]
    facets = FacetStates(support.facet_row,
                         *(np.concatenate([getattr(s.facets, name) for s in parts])
                           for name in ("tips_in_local", "roll", "pitch")))
    return TaskState(*(np.concatenate([getattr(s, name) for s in parts])
                       for name in ("tips_in_local", "roll", "pitch")), support, facets)


class Violation(NamedTuple):
    """How far a batch is outside a constraint set (0 inside).

    With a prediction each value is the worst over the configuration's facets.

    Attributes:
        tips: (n, L) distance of each tip from its cuboid [m].
        angles: (n, 2) excess of |roll| and |pitch| over their limits [rad].
        unsupported: (n,) the model predicts no resting support (planning only).
    """

    tips: np.ndarray
    angles: np.ndarray
    unsupported: np.ndarray

    def masked(self, mode: str) -> Violation:
        """Only what ``mode`` constrains: tip distances zeroed in mode ``orientation``,
        angle excesses zeroed in mode ``tips`` (the one copy of the per-mode rule)."""
        tips = self.tips if mode != "orientation" else np.zeros_like(self.tips)
        angles = self.angles if mode != "tips" else np.zeros_like(self.angles)
        return Violation(tips, angles, self.unsupported)

    def outside(self) -> np.ndarray:
        """(n,) any violation (call on a masked Violation)."""
        return (self.tips.max(axis=1, initial=0.0) > 0) | (self.angles.max(axis=1) > 0) \
            | self.unsupported


@dataclass(frozen=True)
class Constraints:
    """Cuboids and orientation limits, in L (see module docstring).

    Attributes:
        centres_in_local: (L, 3) cuboid centres: the nominal tips [m].
        outer_half: (3,) half edges D/2 of the M_constr cuboids [m].
        inner_half: (3,) half edges d/2 of the M_stable cuboids [m].
        roll_limit, pitch_limit: Theta [rad].
        mode: "tips", "orientation" or "both".
    """

    centres_in_local: np.ndarray
    outer_half: np.ndarray
    inner_half: np.ndarray
    roll_limit: float
    pitch_limit: float
    mode: str

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ConfigError("mode", self.mode, f"one of {', '.join(MODES)}")
        c = np.asarray(self.centres_in_local, dtype=float)
        if c.ndim != 2 or c.shape[1] != 3 or not np.all(np.isfinite(c)):
            raise ConfigError("centres_in_local", c.shape, "a finite (L, 3) array")
        for name in ("outer_half", "inner_half"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.all(v > 0):
                raise ConfigError(name, v.tolist(), "three positive half edges [m]")
        if not np.all(np.asarray(self.inner_half) < np.asarray(self.outer_half)):
            raise ConfigError("inner_half", list(self.inner_half), "smaller than outer_half")
        if not (0 < self.roll_limit < np.pi / 2 and 0 < self.pitch_limit < np.pi / 2):
            raise ConfigError("roll_limit/pitch_limit", (self.roll_limit, self.pitch_limit),
                              "angles in (0, pi/2) [rad]")
        for name in ("centres_in_local", "outer_half", "inner_half"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def with_mode(self, mode: str) -> Constraints:
        """The same constraints in another mode."""
        return Constraints(self.centres_in_local, self.outer_half, self.inner_half,
                           self.roll_limit, self.pitch_limit, mode)

    def violation(self, state: TaskState, *, inner: bool) -> Violation:
        """Per-leg and per-angle violation of T_stable (inner) or T_constr (outer), all
        constraints (see :meth:`Violation.masked` for a mode's); with a prediction the
        worst over each configuration's facets."""
        half = self.inner_half if inner else self.outer_half
        f = state.facets if state.facets is not None else state
        excess = np.abs(f.tips_in_local - self.centres_in_local) - half
        tips = np.linalg.norm(np.maximum(excess, 0.0), axis=-1)
        angles = np.stack(
            [np.abs(f.roll) - self.roll_limit, np.abs(f.pitch) - self.pitch_limit], axis=-1
        )
        angles = np.maximum(angles, 0.0)
        n = len(state.roll)
        if state.facets is not None:
            starts = state.facets.starts(n)
            tips = np.maximum.reduceat(tips, starts, axis=0)
            angles = np.maximum.reduceat(angles, starts, axis=0)
        unsupported = (
            ~state.support.stable if state.support is not None else np.zeros(n, bool)
        )
        return Violation(tips, angles, unsupported)

    def contains(self, state: TaskState, *, inner: bool) -> np.ndarray:
        """(n,) membership of M_stable (inner) or M_constr (outer) under this mode: the
        masked :meth:`violation` is zero (computed with comparisons only)."""
        half = self.inner_half if inner else self.outer_half
        f = state.facets if state.facets is not None else state
        ok = np.ones(f.roll.shape, dtype=bool)
        if self.mode != "orientation":
            inside = np.abs(f.tips_in_local - self.centres_in_local) <= half
            ok &= np.all(inside, axis=(-1, -2))
        if self.mode != "tips":
            ok &= np.abs(f.roll) <= self.roll_limit
            ok &= np.abs(f.pitch) <= self.pitch_limit
        if state.facets is not None:
            ok = np.logical_and.reduceat(ok, state.facets.starts(len(state.roll)))
        if state.support is not None:
            ok &= state.support.stable
        return ok


class ConstraintMap:
    """f_C^T for one robot: joints (+ measured or predicted orientation) -> task space.

    Args:
        model: the kinematic model.
        constraints: cuboids, Theta and mode.
        contact_tol: contact tolerance for the support prediction [m].
        min_margin: required static stability margin on every resting facet [m].
        every_facet: the constraints must hold on every resting facet (schema 1.2 on);
            False: on the least tilted one only (how schema 1.0 and 1.1 caches were built).
    """

    def __init__(self, model: HexapodModel, constraints: Constraints, contact_tol: float,
                 min_margin: float = 0.0, *, every_facet: bool = True) -> None:
        if constraints.centres_in_local.shape[0] != model.n_legs:
            raise ConfigError("centres_in_local", constraints.centres_in_local.shape,
                              f"one cuboid per leg ({model.n_legs})")
        self.model = model
        self.constraints = constraints
        self.support = SupportPredictor(model.n_legs, contact_tol, min_margin, every_facet)
        self._scaled_box = {
            inner: (*(1.0 / h).tolist(), constraints.centres_in_local / h)
            for inner, h in ((False, constraints.outer_half), (True, constraints.inner_half))
        }

    @property
    def min_margin(self) -> float:
        """Required stability margin on every resting facet [m]."""
        return self.support.min_margin

    @property
    def every_facet(self) -> bool:
        """Whether the constraints must hold on every resting facet."""
        return self.support.every_facet

    def with_mode(self, mode: str) -> ConstraintMap:
        """The same map (model, cuboids, Theta, contact tolerance, margin, facet rule) in
        another mode."""
        return ConstraintMap(self.model, self.constraints.with_mode(mode),
                             self.support.contact_tol, self.min_margin,
                             every_facet=self.every_facet)

    def with_margin(self, min_margin: float) -> ConstraintMap:
        """The same map with another required stability margin [m]."""
        return ConstraintMap(self.model, self.constraints, self.support.contact_tol, min_margin,
                             every_facet=self.every_facet)

    def with_facet_rule(self, every_facet: bool) -> ConstraintMap:
        """The same map with the other facet rule (see the class docstring)."""
        return ConstraintMap(self.model, self.constraints, self.support.contact_tol,
                             self.min_margin, every_facet=every_facet)

    def explain_unstable(self, q: np.ndarray, *, mm_digits: int = 3,
                         deg_digits: int = 4) -> str:
        """Why one configuration (nq,) is outside M_stable under the predicted orientation,
        in words (the legs, angles and support that fail, in the map's mode, on the worst
        facet)."""
        with np.errstate(over="ignore", invalid="ignore"):  # absurd values: inf is fine
            state = self.predict(q)
            v = self.constraints.violation(state, inner=True).masked(self.constraints.mode)
        reasons = [f"leg {self.model.leg_names[leg]} tip {v.tips[0, leg] * 1000:.{mm_digits}f}"
                   " mm outside its inner cuboid" for leg in np.flatnonzero(v.tips[0] > 0)]
        reasons += [f"{name} {np.degrees(v.angles[0, i]):.{deg_digits}f} deg over its limit"
                    for i, name in enumerate(("roll", "pitch")) if v.angles[0, i] > 0]
        if v.unsupported[0]:
            reasons.append("no stable resting support predicted" if self.min_margin <= 0 else
                           f"no resting support with a stability margin of "
                           f"{self.min_margin * 1000:g} mm on every facet predicted")
        tilts = {(round(float(r), 9), round(float(p), 9))
                 for r, p in zip(state.facets.roll, state.facets.pitch, strict=True)}
        if reasons and len(tilts) > 1:
            reasons.append(f"the worst of {len(tilts)} resting facets")
        return "; ".join(reasons) or "outside M_stable"

    def predict(self, q: np.ndarray, *, with_margin: bool = False) -> TaskState:
        """f_C^T with the orientation predicted from the model (planning), on every facet:
        q (n, nq)."""
        q = np.asarray(q, dtype=float).reshape(-1, self.model.nq)
        if q.shape[0] <= _CHUNK:
            return self._predict_chunk(q, with_margin)
        return concat_states([self._predict_chunk(q[i:i + _CHUNK], with_margin)
                              for i in range(0, q.shape[0], _CHUNK)])

    def _predict_chunk(self, q: np.ndarray, with_margin: bool) -> TaskState:
        tips, com = self.model.tips_and_com(q)
        return predicted_state(tips, self.support.predict(tips, com, with_margin=with_margin))

    def measured(self, q: np.ndarray, roll: np.ndarray, pitch: np.ndarray) -> TaskState:
        """f_C^T with a measured orientation (run time): q (n, nq), roll/pitch (n,) [rad]."""
        q = np.asarray(q, dtype=float).reshape(-1, self.model.nq)
        roll = np.reshape(np.asarray(roll, dtype=float), -1)
        pitch = np.reshape(np.asarray(pitch, dtype=float), -1)
        return TaskState(rotate_to_local(self.model.tips_in_body(q), roll, pitch), roll, pitch,
                         None)

    def contains_measured(self, q: np.ndarray, roll: float, pitch: float, *,
                          inner: bool = False, tips_in_body: np.ndarray | None = None,
                          inverse_half: np.ndarray | None = None) -> bool:
        """One configuration (nq,) with a measured orientation [rad]: inside M_constr
        (or M_stable with ``inner``) under the mode? The run-time detector's fast path.
        ``tips_in_body``: q's foot tips (L, 3) in B [m], if already known;
        ``inverse_half``: (L, 3) the inverse half edges of each leg's own cuboid [1/m]
        (:meth:`inverse_half_widened`: the motion's allowance), instead of the map's.

        Non-finite angles or joints are never inside (NaN compares false throughout).
        """
        c = self.constraints
        if not (math.isfinite(roll) and math.isfinite(pitch)):
            return False  # a broken IMU reading is never "inside"
        if c.mode != "tips" and not (abs(roll) <= c.roll_limit and abs(pitch) <= c.pitch_limit):
            return False
        if c.mode == "orientation":
            return True
        # u = (R tip - centre) / half, row-wise; inside iff max |u| <= 1
        hx, hy, hz, cs = self._scaled_box[inner]
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        RT_scaled = np.array(((cp * hx, 0.0, -sp * hz), (sp * sr * hx, cr * hy, cp * sr * hz),
                              (sp * cr * hx, -sr * hy, cp * cr * hz)))
        tips = self.model.tips_single(q) if tips_in_body is None else tips_in_body
        if inverse_half is not None:  # per-leg cuboids: the same test, row-wise scales
            R_T = np.array(((cp, 0.0, -sp), (sp * sr, cr, cp * sr), (sp * cr, -sr, cp * cr)))
            u = tips @ R_T
            u -= self.constraints.centres_in_local
            u *= inverse_half
            return bool(np.abs(u, out=u).max() <= 1.0)
        u = tips @ RT_scaled
        u -= cs
        return bool(np.abs(u, out=u).max() <= 1.0)

    def inverse_half_widened(self, widening: np.ndarray, *, inner: bool = False) -> np.ndarray:
        """(L, 3) the inverse half edges [1/m] of each leg's cuboid widened by ``widening``
        (L, 2) along x and y, each side [m] (for :meth:`contains_measured`)."""
        hx, hy, hz = (self.constraints.inner_half if inner else self.constraints.outer_half
                      ).tolist()
        return np.array([(1.0 / (hx + wx), 1.0 / (hy + wy), 1.0 / hz)
                         for wx, wy in np.asarray(widening).tolist()])

    def tip_excess(self, tips_in_body: np.ndarray, roll: float, pitch: float,
                   widening: np.ndarray, *, inner: bool = False) -> np.ndarray:
        """(L, 3) how far each tip (L, 3) in B [m], rotated into L by the measured roll and
        pitch [rad], is outside its cuboid widened by ``widening`` (L, 2) along x and y [m]
        (<= 0: inside along that axis)."""
        c = self.constraints
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        R_T = np.array(((cp, 0.0, -sp), (sp * sr, cr, cp * sr), (sp * cr, -sr, cp * cr)))
        excess = tips_in_body @ R_T  # the tips in L
        excess -= c.centres_in_local
        np.abs(excess, out=excess)
        excess -= c.inner_half if inner else c.outer_half
        excess[:, :2] -= widening
        return excess

    def in_stable(self, q: np.ndarray) -> np.ndarray:
        """(n,) q in M_stable under the model's predicted orientation."""
        return self.constraints.contains(self.predict(q), inner=True)

    def in_constr(self, q: np.ndarray) -> np.ndarray:
        """(n,) q in M_constr under the model's predicted orientation."""
        return self.constraints.contains(self.predict(q), inner=False)

"""The compiled recovery validity rule (numba, optional): :func:`hexrun.recovery.problem.validity`
for one state and a whole edge. Per state it takes the joint limits, then the chain of
:mod:`hexrun.kernels.stable` (forward kinematics, every tip triple's plane, the facet rule, each
resting facet's margin when the start is supported and a margin is asked for), then the
violation V of the anchored orientation on every facet the numpy code uses (every resting
facet; with none, the triple nearest to holding, rule 5 of
:class:`hexrun.model.support.SupportPredictor`) and compares it with V(start) plus the slack.
The numpy code is the reference: tests/test_recovery_kernel.py checks that both decide alike.
Plain Python here (no numba import): :func:`hexrun.kernels.compiled` compiles it in place.
"""

from __future__ import annotations

import math

import numpy as np

from hexrun.kernels import stable as _st

KERNELS = ("nearest_to_holding", "violation", "recovery_state_valid", "recovery_states_valid",
           "recovery_edge_valid")
"""The functions :func:`hexrun.kernels.compiled` compiles."""


def nearest_to_holding(tri_data: np.ndarray) -> int:
    """Rule 5 without a resting facet: the triple with the largest ``tanh(inside)`` among
    those with every other tip on or above their plane (the first of equal scores; triple 0
    when none is)."""
    best, best_score = 0, -np.inf
    for t in range(tri_data.shape[0]):
        score = math.tanh(tri_data[t, _st._INSIDE]) if tri_data[t, _st._ABOVE] > 0.0 \
            else -np.inf
        if score > best_score:
            best, best_score = t, score
    return best


def violation(tips: np.ndarray, tri_data: np.ndarray, chosen: np.ndarray, count: int,
              centres: np.ndarray, outer_half: np.ndarray, limits: np.ndarray,
              check_tips: bool, check_angles: bool, offset: np.ndarray, angle_scale: float,
              worst: np.ndarray) -> float:
    """V [m] on the facets ``chosen[:count]`` with the anchored orientation (the facet's roll
    and pitch plus ``offset`` (2,) [rad]): each leg's tip distance to its outer cuboid and each
    angle's excess over Theta, the worst over the facets, summed in the mode (``worst`` (L,)
    is scratch). The arithmetic of :func:`hexrun.recovery.problem._violation`."""
    n_legs = tips.shape[0]
    for k in range(n_legs):
        worst[k] = 0.0
    ex_roll = ex_pitch = 0.0
    for i in range(count):
        t = chosen[i]
        norm = tri_data[t, _st._NORM]
        if norm > 1e-12:
            n0, n1, n2 = (tri_data[t, _st._NX] / norm, tri_data[t, _st._NY] / norm,
                          tri_data[t, _st._NZ] / norm)
        else:  # no plane: the numpy code's stand-in normal
            n0, n1, n2 = 0.0, 0.0, 1.0
        pitch = -math.asin(-1.0 if n0 < -1.0 else (1.0 if n0 > 1.0 else n0)) + offset[1]
        roll = math.atan2(n1, n2) + offset[0]
        if check_angles:
            ex_roll = max(ex_roll, abs(roll) - limits[0])
            ex_pitch = max(ex_pitch, abs(pitch) - limits[1])
        if check_tips:
            cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
            for k in range(n_legs):
                x, y, z = tips[k, 0], tips[k, 1], tips[k, 2]
                yz = sr * y + cr * z
                e0 = max(abs(cp * x + sp * yz - centres[k, 0]) - outer_half[0], 0.0)
                e1 = max(abs(cr * y - sr * z - centres[k, 1]) - outer_half[1], 0.0)
                e2 = max(abs(cp * yz - sp * x - centres[k, 2]) - outer_half[2], 0.0)
                d = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
                worst[k] = max(worst[k], d)
    v = 0.0
    if check_tips:
        for k in range(n_legs):
            v += worst[k]
    if check_angles:
        v = v + angle_scale * (ex_roll + ex_pitch)
    return v


def recovery_state_valid(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, W: np.ndarray,
                         com_base: np.ndarray, joints_per_leg: int, tri: np.ndarray,
                         others: np.ndarray, pairs: np.ndarray, centres: np.ndarray,
                         outer_half: np.ndarray, limits: np.ndarray, check_tips: bool,
                         check_angles: bool, contact_tol: float, min_margin: float,
                         every_facet: bool, need_support: bool, offset: np.ndarray,
                         angle_scale: float, v_limit: float, tips: np.ndarray,
                         com: np.ndarray, mono: np.ndarray, tri_data: np.ndarray,
                         chosen: np.ndarray, contact: np.ndarray, worst: np.ndarray) -> bool:
    """The validity rule for one configuration ``q`` (nq,) [rad]: within the limits (NaN
    never is), a resting support with the margin on every facet when ``need_support``, and
    V(q) <= ``v_limit`` [m]."""
    for i in range(q.shape[0]):
        if not (lower[i] <= q[i] and q[i] <= upper[i]):
            return False
    _st.forward(q, W, com_base, joints_per_leg, tips, com, mono)
    _st.support_planes(tips, com, tri, others, tri_data)
    count = _st.facets_to_check(tri_data, chosen, every_facet)
    if count == 0:
        if need_support:
            return False
        chosen[0] = nearest_to_holding(tri_data)
        count = 1
    elif need_support and min_margin > 0.0:
        for i in range(count):
            if not (_st.facet_margin(tips, com, tri, tri_data, chosen[i], contact_tol, pairs,
                                     contact) >= min_margin):
                return False
    return violation(tips, tri_data, chosen, count, centres, outer_half, limits, check_tips,
                     check_angles, offset, angle_scale, worst) <= v_limit


def recovery_states_valid(Q: np.ndarray, lower: np.ndarray, upper: np.ndarray, W: np.ndarray,
                          com_base: np.ndarray, joints_per_leg: int, tri: np.ndarray,
                          others: np.ndarray, pairs: np.ndarray, centres: np.ndarray,
                          outer_half: np.ndarray, limits: np.ndarray, check_tips: bool,
                          check_angles: bool, contact_tol: float, min_margin: float,
                          every_facet: bool, need_support: bool, offset: np.ndarray,
                          angle_scale: float, v_limit: float, tips: np.ndarray,
                          com: np.ndarray, mono: np.ndarray, tri_data: np.ndarray,
                          chosen: np.ndarray, contact: np.ndarray, worst: np.ndarray,
                          q: np.ndarray, out: np.ndarray, stop_at_invalid: bool) -> int:
    """The rule for the rows of ``Q`` (n, nq) into ``out`` (n,) int64 (1 valid), the last row
    first; with ``stop_at_invalid`` it stops at the first invalid row (the rows not reached
    are left as they were). Returns the number of rows evaluated."""
    done = 0
    for i in range(Q.shape[0] - 1, -1, -1):
        for k in range(Q.shape[1]):
            q[k] = Q[i, k]
        ok = recovery_state_valid(q, lower, upper, W, com_base, joints_per_leg, tri, others,
                                  pairs, centres, outer_half, limits, check_tips, check_angles,
                                  contact_tol, min_margin, every_facet, need_support, offset,
                                  angle_scale, v_limit, tips, com, mono, tri_data, chosen,
                                  contact, worst)
        out[i] = 1 if ok else 0
        done += 1
        if stop_at_invalid and not ok:
            break
    return done


def recovery_edge_valid(a: np.ndarray, b: np.ndarray, n: int, lower: np.ndarray,
                        upper: np.ndarray, W: np.ndarray, com_base: np.ndarray,
                        joints_per_leg: int, tri: np.ndarray, others: np.ndarray,
                        pairs: np.ndarray, centres: np.ndarray, outer_half: np.ndarray,
                        limits: np.ndarray, check_tips: bool, check_angles: bool,
                        contact_tol: float, min_margin: float, every_facet: bool,
                        need_support: bool, offset: np.ndarray, angle_scale: float,
                        v_limit: float, tips: np.ndarray, com: np.ndarray, mono: np.ndarray,
                        tri_data: np.ndarray, chosen: np.ndarray, contact: np.ndarray,
                        worst: np.ndarray, q: np.ndarray) -> bool:
    """Every state of :func:`hexrun.recovery.problem.edge_states` (a, b, both ends, ``n``
    steps: ``a + (i (1 / n)) (b - a)``, the ends exactly) valid; the end state first, stopping
    at the first invalid one."""
    step = 1.0 / n
    for i in range(n, -1, -1):
        if i == n:
            q[:] = b
        elif i == 0:
            q[:] = a
        else:
            t = i * step
            for k in range(a.shape[0]):
                q[k] = a[k] + t * (b[k] - a[k])
        if not recovery_state_valid(q, lower, upper, W, com_base, joints_per_leg, tri, others,
                                    pairs, centres, outer_half, limits, check_tips,
                                    check_angles, contact_tol, min_margin, every_facet,
                                    need_support, offset, angle_scale, v_limit, tips, com,
                                    mono, tri_data, chosen, contact, worst, ):
            return False
    return True

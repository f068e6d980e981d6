"""The compiled M_stable kernel (numba, optional): hexrun's M_stable test for one state and a
whole edge. It evaluates, for a configuration ``q`` (nq,) [rad], the same chain as
:meth:`hexrun.model.constraints.ConstraintMap.in_stable`: the tip and centre-of-mass forms of
:class:`hexrun.model.kinematics.HexapodModel`, every tip triple's plane of
:class:`hexrun.model.support.SupportPredictor`, the facet rule (which resting facets the
constraints must hold on: :func:`facets_to_check`), the orientation from each facet's normal,
the cuboids and Theta of the mode, and the stability margin of each facet when one is
required (:meth:`hexrun.model.support.SupportPredictor._facet_margins`). The arithmetic follows
the numpy code operation by operation; see docs/method.md (compiled validity kernel) for
what is and is not bit-equal. Like the numpy code it is a fast path of the support rule's
reference, :mod:`hexrun.model.support_reference` (tests/test_support_reference.py).
The functions are plain Python here (this module never imports numba):
:func:`hexrun.kernels.compiled` compiles them in place, cached on disk.
"""

from __future__ import annotations

import math

import numpy as np

from hexrun.model.support import PLANE_TOL as SUPPORT_TOL

MARGIN_SIDE_TOL = 1e-7
"""[m] "on one side of an edge" slack of hexrun's polygon margin."""

# columns of the per-triangle scratch ``tri_data`` (T, TRI_COLUMNS)
_NX, _NY, _NZ, _NORM, _OFFSET, _HOLDS, _SCORE, _INSIDE, _ABOVE = range(9)
TRI_COLUMNS = 9
KERNELS = ("forward", "support_planes", "facets_to_check", "polygon_margin", "facet_margin",
           "facet_meets_constraints", "valid_state", "states_valid", "edge_valid")
"""The functions :func:`hexrun.kernels.compiled` compiles (callees first)."""


def forward(q: np.ndarray, W: np.ndarray, com_base: np.ndarray, joints_per_leg: int,
            tips: np.ndarray, com: np.ndarray, mono: np.ndarray) -> None:
    """Tips (L, 3) and CoM (3,) in B [m] of one configuration, written into ``tips``/``com``.

    ``W`` (L, 3^J, 6) holds the model's coefficients of the monomials of every joint's
    ``(1, sin q_j, cos q_j)`` (row-major over the leg's joints): columns 0-2 the tip, 3-5
    the leg's share of the CoM. ``mono`` is (3^J,) scratch.
    """
    n_legs, n_mono = W.shape[0], W.shape[1]
    J = joints_per_leg
    s0 = s1 = s2 = 0.0  # the legs' shares of the CoM
    for leg in range(n_legs):
        mono[0] = 1.0
        size = 1
        for j in range(J):
            s = math.sin(q[leg * J + j])
            c = math.cos(q[leg * J + j])
            for m in range(size - 1, -1, -1):  # in place: entry m becomes entries 3m..3m+2
                v = mono[m]
                mono[3 * m] = v * 1.0
                mono[3 * m + 1] = v * s
                mono[3 * m + 2] = v * c
            size *= 3
        t0 = t1 = t2 = c0 = c1 = c2 = 0.0
        for m in range(n_mono):  # each sum in the order of the monomials
            v = mono[m]
            t0 += v * W[leg, m, 0]
            t1 += v * W[leg, m, 1]
            t2 += v * W[leg, m, 2]
            c0 += v * W[leg, m, 3]
            c1 += v * W[leg, m, 4]
            c2 += v * W[leg, m, 5]
        tips[leg, 0], tips[leg, 1], tips[leg, 2] = t0, t1, t2
        s0 += c0
        s1 += c1
        s2 += c2
    com[0], com[1], com[2] = s0 + com_base[0], s1 + com_base[1], s2 + com_base[2]


def support_planes(tips: np.ndarray, com: np.ndarray, tri: np.ndarray, others: np.ndarray,
                   tri_data: np.ndarray) -> None:
    """Every tip triple's plane: raw normal towards the CoM, its norm, offset, whether it
    holds (all other tips on or above, CoM projection inside: a resting facet), the selection
    score of hexrun's primary facet (``10 + cos tilt`` for a resting facet) and the CoM
    projection's least signed distance to the triangle's edges [m], into ``tri_data``."""
    cx, cy, cz = com[0], com[1], com[2]
    for t in range(tri.shape[0]):
        a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
        ax, ay, az = tips[a, 0], tips[a, 1], tips[a, 2]
        bx, by, bz = tips[b, 0], tips[b, 1], tips[b, 2]
        qx, qy, qz = tips[c, 0], tips[c, 1], tips[c, 2]
        ux, uy, uz = bx - ax, by - ay, bz - az
        vx, vy, vz = qx - ax, qy - ay, qz - az
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        wx, wy, wz = cx - ax, cy - ay, cz - az
        side = nx * wx + ny * wy + nz * wz
        sign = 1.0 if side >= 0.0 else -1.0
        nx, ny, nz = nx * sign, ny * sign, nz * sign
        norm = math.sqrt(nx * nx + ny * ny + nz * nz)
        offset = nx * ax + ny * ay + nz * az
        above = norm > 1e-12
        for k in range(others.shape[1]):
            if not above:
                break
            o = others[t, k]
            d_k = nx * tips[o, 0] + ny * tips[o, 1] + nz * tips[o, 2] - offset
            above = d_k >= -SUPPORT_TOL * norm
        tri_data[t, _NX], tri_data[t, _NY], tri_data[t, _NZ] = nx, ny, nz
        tri_data[t, _NORM], tri_data[t, _OFFSET] = norm, offset
        tri_data[t, _ABOVE] = 1.0 if above else 0.0
        if not above:  # never holds: the CoM test cannot change that
            tri_data[t, _HOLDS], tri_data[t, _SCORE] = 0.0, -np.inf
            tri_data[t, _INSIDE] = -np.inf
            continue
        inside = np.inf
        nan_seen = False
        for e in range(3):  # edges a->b, b->c, c->a
            p, r = tri[t, e], tri[t, (e + 1) % 3]
            ex, ey, ez = tips[r, 0] - tips[p, 0], tips[r, 1] - tips[p, 1], tips[r, 2] - tips[p, 2]
            hx, hy, hz = cx - tips[p, 0], cy - tips[p, 1], cz - tips[p, 2]
            det = (nx * (ey * hz - ez * hy) + ny * (ez * hx - ex * hz)
                   + nz * (ex * hy - ey * hx)) * sign
            d = det / (norm * math.sqrt(ex * ex + ey * ey + ez * ez))
            if math.isnan(d):
                nan_seen = True
            elif d < inside:
                inside = d
        if nan_seen or not math.isfinite(inside):
            inside = -np.inf
        holds = above and inside >= -SUPPORT_TOL
        tilt_cos = nz / norm if norm > 0 else -1.0
        tri_data[t, _HOLDS] = 1.0 if holds else 0.0
        tri_data[t, _SCORE] = 10.0 + tilt_cos if holds else -np.inf
        tri_data[t, _INSIDE] = inside


def facets_to_check(tri_data: np.ndarray, chosen: np.ndarray, every_facet: bool) -> int:
    """The facet rule: which triangles' planes the constraints must hold on, written to
    ``chosen``; returns how many (0: no resting support, the state is invalid).

    hexrun's rule (:class:`hexrun.model.support.SupportPredictor`, rules 4-5): every resting facet,
    in triple order; with ``every_facet`` False (the rule of schema 1.0/1.1 artefacts) only
    the least tilted one (the first of equal scores).
    """
    if every_facet:
        count = 0
        for t in range(tri_data.shape[0]):
            if tri_data[t, _HOLDS] > 0.0:
                chosen[count] = t
                count += 1
        return count
    best = -1
    best_score = -np.inf
    for t in range(tri_data.shape[0]):
        if tri_data[t, _HOLDS] > 0.0 and tri_data[t, _SCORE] > best_score:
            best, best_score = t, tri_data[t, _SCORE]
    if best < 0:
        return 0
    chosen[0] = best
    return 1


def polygon_margin(tips: np.ndarray, com: np.ndarray, n0: float, n1: float, n2: float,
                   contact: np.ndarray, pairs: np.ndarray) -> float:
    """hexrun's static stability margin [m]: signed distance of the CoM projection to the
    edge of the contact polygon (positive inside; -inf when there is no edge)."""
    n_legs = tips.shape[0]
    margin = np.inf
    for p in range(pairs.shape[0]):
        a, b = pairs[p, 0], pairs[p, 1]
        e0, e1, e2 = tips[b, 0] - tips[a, 0], tips[b, 1] - tips[a, 1], tips[b, 2] - tips[a, 2]
        p0, p1, p2 = n1 * e2 - n2 * e1, n2 * e0 - n0 * e2, n0 * e1 - n1 * e0
        plen = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
        p0, p1, p2 = p0 / plen, p1 / plen, p2 / plen
        left = True
        right = True
        for k in range(n_legs):
            side = 0.0
            if contact[k] != 0:
                side = (p0 * (tips[k, 0] - tips[a, 0]) + p1 * (tips[k, 1] - tips[a, 1])
                        + p2 * (tips[k, 2] - tips[a, 2]))
            left = left and side >= -MARGIN_SIDE_TOL
            right = right and side <= MARGIN_SIDE_TOL
        if not ((left or right) and contact[a] != 0 and contact[b] != 0):
            continue
        sgn = 1.0 if left else -1.0
        d_com = sgn * (p0 * (com[0] - tips[a, 0]) + p1 * (com[1] - tips[a, 1])
                       + p2 * (com[2] - tips[a, 2]))
        if left and right:
            d_com = -abs(d_com)
        if math.isfinite(d_com) and d_com < margin:
            margin = d_com
    return margin if math.isfinite(margin) else -np.inf


def facet_margin(tips: np.ndarray, com: np.ndarray, tri: np.ndarray, tri_data: np.ndarray,
                 t: int, contact_tol: float, pairs: np.ndarray, contact: np.ndarray) -> float:
    """hexrun's rule 3 on triangle ``t``'s plane [m]: the contacts are the tips within
    ``contact_tol`` of the plane and the triangle's own three; with exactly three, the
    triangle's own distance (``tri_data``'s inside), else the contact polygon's."""
    norm = tri_data[t, _NORM]
    n0, n1, n2 = tri_data[t, _NX] / norm, tri_data[t, _NY] / norm, tri_data[t, _NZ] / norm
    height = -tri_data[t, _OFFSET] / norm
    count = 0
    for k in range(tips.shape[0]):
        dist = tips[k, 0] * n0 + tips[k, 1] * n1 + tips[k, 2] * n2 + height
        own = k == tri[t, 0] or k == tri[t, 1] or k == tri[t, 2]
        contact[k] = 1 if own or abs(dist) <= contact_tol else 0
        count += contact[k]
    if count > 3:
        return polygon_margin(tips, com, n0, n1, n2, contact, pairs)
    return tri_data[t, _INSIDE]


def facet_meets_constraints(tips: np.ndarray, com: np.ndarray, tri: np.ndarray,
                            tri_data: np.ndarray, t: int,
                            centres: np.ndarray, half: np.ndarray, limits: np.ndarray,
                            check_tips: bool, check_angles: bool, contact_tol: float,
                            min_margin: float, pairs: np.ndarray, contact: np.ndarray) -> bool:
    """Resting on triangle ``t``'s plane: margin (when required, :func:`facet_margin`),
    Theta and the cuboids."""
    norm = tri_data[t, _NORM]
    n0, n1, n2 = tri_data[t, _NX] / norm, tri_data[t, _NY] / norm, tri_data[t, _NZ] / norm
    if min_margin > 0.0 and not (facet_margin(tips, com, tri, tri_data, t, contact_tol, pairs,
                                              contact) >= min_margin):
        return False
    pitch = -math.asin(-1.0 if n0 < -1.0 else (1.0 if n0 > 1.0 else n0))
    roll = math.atan2(n1, n2)
    if check_angles and not (abs(roll) <= limits[0] and abs(pitch) <= limits[1]):
        return False
    if check_tips:
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        for k in range(tips.shape[0]):
            x, y, z = tips[k, 0], tips[k, 1], tips[k, 2]
            yz = sr * y + cr * z
            if not (abs(cp * x + sp * yz - centres[k, 0]) <= half[0]
                    and abs(cr * y - sr * z - centres[k, 1]) <= half[1]
                    and abs(cp * yz - sp * x - centres[k, 2]) <= half[2]):
                return False
    return True


def valid_state(q: np.ndarray, W: np.ndarray, com_base: np.ndarray, joints_per_leg: int,
           tri: np.ndarray, others: np.ndarray, pairs: np.ndarray, centres: np.ndarray,
           half: np.ndarray, limits: np.ndarray, check_tips: bool, check_angles: bool,
           contact_tol: float, min_margin: float, every_facet: bool, tips: np.ndarray,
           com: np.ndarray, mono: np.ndarray, tri_data: np.ndarray, chosen: np.ndarray,
           contact: np.ndarray) -> bool:
    forward(q, W, com_base, joints_per_leg, tips, com, mono)
    support_planes(tips, com, tri, others, tri_data)
    count = facets_to_check(tri_data, chosen, every_facet)
    if count == 0:
        return False
    for i in range(count):
        if not facet_meets_constraints(tips, com, tri, tri_data, chosen[i], centres, half,
                                       limits, check_tips, check_angles, contact_tol,
                                       min_margin, pairs, contact):
            return False
    return True


# ------------------------------------------------------------------ entry points
def states_valid(Q: np.ndarray, W: np.ndarray, com_base: np.ndarray, joints_per_leg: int,
                 tri: np.ndarray, others: np.ndarray, pairs: np.ndarray, centres: np.ndarray,
                 half: np.ndarray, limits: np.ndarray, check_tips: bool, check_angles: bool,
                 contact_tol: float, min_margin: float, every_facet: bool, tips: np.ndarray,
                 com: np.ndarray, mono: np.ndarray, tri_data: np.ndarray, chosen: np.ndarray,
                 contact: np.ndarray, q: np.ndarray, out: np.ndarray) -> None:
    """Membership of M_stable of the configurations ``Q`` (n, nq) into ``out`` (n,) int64
    (1 inside); tables and scratch as :func:`edge_valid`."""
    for i in range(Q.shape[0]):
        for k in range(Q.shape[1]):
            q[k] = Q[i, k]
        out[i] = 1 if valid_state(q, W, com_base, joints_per_leg, tri, others, pairs, centres, half,
                             limits, check_tips, check_angles, contact_tol, min_margin,
                             every_facet, tips, com, mono, tri_data, chosen, contact) else 0


def edge_valid(ab: np.ndarray, check_step: float, W: np.ndarray, com_base: np.ndarray,
               joints_per_leg: int, tri: np.ndarray, others: np.ndarray, pairs: np.ndarray,
               centres: np.ndarray, half: np.ndarray, limits: np.ndarray, check_tips: bool,
               check_angles: bool, contact_tol: float, min_margin: float, every_facet: bool,
               tips: np.ndarray, com: np.ndarray, mono: np.ndarray, tri_data: np.ndarray,
               chosen: np.ndarray, contact: np.ndarray, q: np.ndarray) -> int:
    """Whether every state on the segment a -> b, ``ab`` = (a, b) (2 nq,), spaced <=
    ``check_step`` [rad], is in M_stable, checked from the end state back towards ``a`` (not
    checked) and stopping at the first invalid one: the number of states evaluated, negated
    when one is invalid. Scratch: ``tips`` (L, 3), ``com`` (3,), ``mono`` (3^J,),
    ``tri_data`` (T, TRI_COLUMNS), ``chosen`` (T,) int64, ``contact`` (L,) int64, ``q`` (nq,)."""
    nq = ab.shape[0] // 2
    sq = 0.0
    for i in range(nq):
        sq += (ab[nq + i] - ab[i]) * (ab[nq + i] - ab[i])
    n = math.ceil(math.sqrt(sq) / check_step)
    if n < 1:
        n = 1
    for k in range(n, 0, -1):
        t = k / n
        for i in range(nq):
            q[i] = ab[i] + t * (ab[nq + i] - ab[i])
        if not valid_state(q, W, com_base, joints_per_leg, tri, others, pairs, centres, half,
                      limits, check_tips, check_angles, contact_tol, min_margin, every_facet,
                      tips, com, mono, tri_data, chosen, contact):
            return -(n - k + 1)
    return n

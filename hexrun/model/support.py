"""How the robot can rest on planar ground: its resting facets, predicted from the foot tips.

This module is the fast path of the support rule (stated in :class:`SupportPredictor`, read
most plainly in :mod:`hexrun.model.support_reference`, the reference it is tested against;
the reasoning is in docs/method.md, section 4): every tip triple is tested as a plane the
robot could rest on, in the body frame B and vectorised over a batch, and a configuration is
supported only if it can rest somewhere and is stable enough on *every* facet it could rest
on. The ground normal of a facet, seen from B, gives the body's roll and pitch about L on
that facet (:func:`roll_pitch_from_normal`).
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations
from typing import NamedTuple

import numpy as np

from hexrun.errors import ModelError
from hexrun.geometry import roll_pitch_from_normal

PLANE_TOL = 1e-9
"""[m] slack of the "on or above the plane" and "inside the triangle" tests."""
_EDGE_TOL = 1e-7  # [m] slack of the hull-edge test of the contact polygon
_ROLLED = np.array([[1, 2, 0], [2, 0, 1]])  # a vector's components y z x and z x y
_YZXY = (1, 2, 0, 1)  # components y z x y: the rolled y z x and z x y are slices
_SIGN = np.array([-1.0, 1.0])  # indexed by "N . (c - p_a) >= 0"
_CHUNK = 256  # configurations per pass: keeps the triple table in cache


class Support(NamedTuple):
    """The predicted support of a batch of n configurations (L legs) and their m facets.

    Attributes:
        normal_in_body: (n, 3) unit ground normal in B (up) of the primary facet.
        roll, pitch: (n,) body orientation about L on the primary facet [rad].
        height: (n,) distance of B's origin above the primary facet's plane [m].
        contact: (n, L) tips within the contact tolerance of the primary facet's plane.
        margin: (n,) the least static stability margin over the configuration's facets [m]
            (positive inside). NaN unless requested or needed for ``min_margin``.
        stable: (n,) supported: a resting facet exists and each has margin >= min_margin.
        facet_row: (m,) configuration of each facet, non-decreasing; every row has >= 1.
        facet_normal: (m, 3) unit ground normal in B of each facet.
        facet_roll, facet_pitch: (m,) body orientation about L on each facet [rad].
        facet_margin: (m,) stability margin on each facet [m]; NaN when ``margin`` is.
        primary: (n,) index of each configuration's primary facet in the facet arrays.
    """

    normal_in_body: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    height: np.ndarray
    contact: np.ndarray
    margin: np.ndarray
    stable: np.ndarray
    facet_row: np.ndarray
    facet_normal: np.ndarray
    facet_roll: np.ndarray
    facet_pitch: np.ndarray
    facet_margin: np.ndarray
    primary: np.ndarray


def concat_supports(parts: Sequence[Support]) -> Support:
    """One Support from the supports of consecutive batches (facet rows renumbered)."""
    if len(parts) == 1:
        return parts[0]
    offsets = np.cumsum([0] + [len(p.stable) for p in parts[:-1]])
    facet_offsets = np.cumsum([0] + [len(p.facet_row) for p in parts[:-1]])
    fields = {name: np.concatenate([getattr(p, name) for p in parts]) for name in Support._fields
              if name not in ("facet_row", "primary")}
    rows = np.concatenate([p.facet_row + o for p, o in zip(parts, offsets, strict=True)])
    primary = np.concatenate([p.primary + o for p, o in zip(parts, facet_offsets, strict=True)])
    return Support(facet_row=rows, primary=primary, **fields)


class SupportPredictor:
    """Vectorised resting-facet prediction for robots with L >= 3 legs.

    **The rule** (tips p_k and centre of mass c in B [m]; a triple is a, b, c of the
    C(L, 3) tip triples in ``itertools.combinations`` order):

    1. *Plane.* ``N = (p_b - p_a) x (p_c - p_a)``, flipped so that ``N . (c - p_a) >= 0``
       (towards the body); a triple with ``|N| <= 1e-12`` m^2 spans no plane.
    2. *Resting facet.* The triple is a resting facet iff (i) every other tip lies on or
       above the plane: ``N . (p_k - p_a) >= -PLANE_TOL |N|``, and (ii) the projection of c
       along N lies in the triangle: for each edge (p_a, p_b), (p_b, p_c), (p_c, p_a) with
       edge vector e, the signed in-plane distance ``det[N, e, c - p_start] / (|N| |e|)``
       (oriented positive inside) is ``>= -PLANE_TOL``. Several triples of one plane (four or
       more coplanar tips) are the same facet seen several times, and give the same answer.
    3. *Margin* of a facet: its contacts are the tips within ``contact_tol`` of its plane;
       its margin is the least signed distance of c's projection to the edges of the
       contacts' convex hull (positive inside). With exactly three contacts this is the
       triangle's own distance of 2 (ii); with four or more the hull is computed.
    4. *Supported* iff at least one resting facet exists and, when ``min_margin > 0``, every
       resting facet has margin ``>= min_margin``.
    5. *Facets of a configuration:* all its resting facets (``every_facet``); with none, the
       one triple nearest to holding (largest ``tanh(distance of 2 (ii))`` among the triples
       meeting 2 (i)), for diagnostics only. With ``every_facet=False`` (the rule of schema
       1.0/1.1 artefacts) only the primary facet counts in 4 and 5.
    6. *Primary facet:* the least tilted resting facet (largest ``N_z / |N|``), else the one
       of 5; ties go to the first triple. It gives the single roll and pitch of a
       prediction (:class:`Support` ``roll``, ``pitch``).

    Membership of M_constr and M_stable (:class:`hexrun.model.constraints.Constraints`) requires
    a supported configuration whose tips and angles meet the constraints on *every* facet,
    each with its own roll and pitch (``facet_roll``, ``facet_pitch``).

    This class is the fast path tested against :mod:`hexrun.model.support_reference` (a
    loop per configuration, the rule's plainest form), as is the compiled kernel
    (``hexrun/kernels/stable.py``, which hexcache builds with): tests/test_support_reference.py
    fails when either disagrees with the reference, and tests/test_validity_kernel.py and
    tests/test_recovery_kernel.py when the kernels' decisions differ from the numpy code's.

    *Computation.* A call costs a fixed number of numpy calls whatever the batch (in passes
    of at most 256 configurations): the points of a batch (tips, CoM, zero) are the columns
    of one array, every distinct difference of two points is taken once, one ``take`` lays
    out every vector of every triple as rows (component, vector) by columns (triple,
    configuration), and each formula is then one ufunc call over all of them. The arithmetic
    is that of the rule, operation by operation, so the results do not depend on the batch.

    Args:
        n_legs: number of legs L.
        contact_tol: tips this close to a facet's plane are its contacts [m].
        min_margin: required stability margin on every resting facet [m] (0: none).
        every_facet: apply 4 and 5 to every resting facet (True) or to the primary only.
    """

    def __init__(self, n_legs: int, contact_tol: float, min_margin: float = 0.0,
                 every_facet: bool = True) -> None:
        if n_legs < 3:
            raise ModelError(f"a support plane needs at least three legs, got {n_legs}")
        self.n_legs = n_legs
        self.contact_tol = float(contact_tol)
        self.min_margin = float(min_margin)
        self.every_facet = bool(every_facet)
        self._tri = np.array(list(combinations(range(n_legs), 3)))  # (T, 3)
        self._others = np.array([[k for k in range(n_legs) if k not in t] for t in self._tri])
        self._pairs = np.array(list(combinations(range(n_legs), 2)))  # (E, 2)
        L, T = n_legs, len(self._tri)
        self._not_own = ~(self._tri[:, :, None] == np.arange(L)).any(axis=1).T  # (L, T)
        # The rows of the triple table (:meth:`_planes`), each one component of a vector of
        # every triple: head point minus tail point (tips 0 .. L-1, the CoM L, zero L + 1).
        a, b, c = self._tri.T
        com, zero = np.full(T, L), np.full(T, L + 1)
        # z (3, L + 3), by component: slots 0-3 receive the cross products lhs x rhs below:
        # edge x (CoM - start) for the edges a->b, b->c, c->a, then rule 1's raw normal; slots
        # 4 .. are CoM - p_a, p_a and the other tips. Their dot products with the raw normal
        # are the determinants of 2 (ii), |N|^2, N . (c - p_a), N . p_a and the N . p_k of 2 (i).
        slots = [(zero, zero)] * 4 + [(com, a), (a, zero)] + [(o, zero) for o in self._others.T]
        lhs = [(b, a), (c, b), (a, c), (b, a)]  # lhs[0:3]: the edges, for their lengths
        rhs = [(com, a), (com, b), (com, c), (c, a)]
        rows = [(h, t, k) for k in range(3) for h, t in slots]
        rows += [(h, t, k) for vectors in (lhs, rhs) for k in _YZXY for h, t in vectors]
        self._triple_rows = _vector_rows(rows, L)
        # the same for the contact polygon: each pair (a, b) sees every tip, the CoM and b
        pa, pb = self._pairs.T
        seen = [(p, pa) for p in np.broadcast_to(np.arange(L + 1)[:, None], (L + 1, len(pa)))]
        rows = [(pb, pa, k) for k in (0, 1, 2, 1, 2, 0, 2, 0, 1)]  # x y z, y z x, z x y
        self._pair_rows = _vector_rows(rows + [(h, t, k) for k in range(3) for h, t in seen], L)

    def predict(
        self, tips_in_body: np.ndarray, com_in_body: np.ndarray, *, with_margin: bool = False
    ) -> Support:
        """Support of each configuration (the rule of the class docstring).

        Args:
            tips_in_body: (n, L, 3) tip positions [m].
            com_in_body: (n, 3) centre of mass [m].
            with_margin: also report the margins (always computed when min_margin > 0).
        """
        tips = np.asarray(tips_in_body, dtype=float)
        com = np.asarray(com_in_body, dtype=float)
        n, L = tips.shape[0], self.n_legs
        if n > _CHUNK:
            return concat_supports([self.predict(tips[i:i + _CHUNK], com[i:i + _CHUNK],
                                                 with_margin=with_margin)
                                    for i in range(0, n, _CHUNK)])
        # component, point (tips, CoM, zero), configuration
        points = np.concatenate([tips.transpose(2, 1, 0), com.T[:, None], np.zeros((3, 1, n))],
                                axis=1).reshape(3 * (L + 2), n)
        return self._predict(points, with_margin)

    def _predict(self, points: np.ndarray, with_margin: bool) -> Support:
        """:meth:`predict` of the points (3 (L + 2), n) (component, point, configuration)."""
        L, T, n = self.n_legs, len(self._tri), points.shape[1]
        plane, inside, above, holds = self._planes(points)
        if n == 1:
            all_rest = np.count_nonzero(holds) > 0
            rests = np.array([all_rest])
        else:
            rests = np.logical_or.reduce(holds.reshape(T, n), axis=0)  # a resting facet exists
            all_rest = np.count_nonzero(rests) == n
        if not all_rest:  # 2 (ii)'s distance is -inf unless finite (it is where a triple holds)
            inside = np.where(np.isfinite(inside), inside, -np.inf)
        # 5: the facets of each configuration (row f_row, triple f_tri), in row order, and
        # 6: the primary one, best
        if self.every_facet and all_rest:
            f_row, f_tri = holds.reshape(T, n).T.nonzero()
            best = f_tri if len(f_row) == n else self._primary(plane, inside, above, holds,
                                                               all_rest)
        else:
            best = self._primary(plane, inside, above, holds, all_rest)
            if not self.every_facet:
                f_row, f_tri = np.arange(n), best
            else:  # no resting facet: the nearest to holding
                chosen = holds.reshape(T, n) | ((np.arange(T)[:, None] == best) & ~rests)
                f_row, f_tri = chosen.T.nonzero()
        one_each = len(f_row) == n  # one facet per configuration (f_row: 0 .. n-1): the primary
        at = f_tri if n == 1 else f_tri * n + f_row  # the facets' columns of the triples
        facet = plane.take(at, axis=1)  # (5, m): N, |N|, N . p_a
        if all_rest:  # every facet rests: |N| > 1e-12
            unit = facet / facet[3]
        else:
            ok = facet[3] > 1e-12
            unit = facet / np.where(ok, facet[3], 1.0)
            unit[0:3, ~ok] = np.array([[0.0], [0.0], [1.0]])
        f_normal = unit[0:3].T  # (m, 3) unit ground normal in B
        f_height = -unit[4]  # B's origin above the plane [m]
        f_roll, f_pitch = roll_pitch_from_normal(f_normal)
        # the tips near each facet's plane, (L, m) (the sum in the order numpy's einsum takes)
        tips = points.reshape(3, L + 2, n)[:, :L]
        prod = (tips if one_each else tips.take(f_row, axis=2)) * unit[0:3, None]
        near = np.abs((prod[0] + prod[2]) + prod[1] + f_height) <= self.contact_tol
        rows = np.arange(n)
        starts = rows if one_each else f_row.searchsorted(rows)  # each row has a facet
        if with_margin or self.min_margin > 0:
            f_margin = self._facet_margins(points, inside.take(at), f_row, f_tri, unit, near)
            margin = f_margin if one_each else np.minimum.reduceat(f_margin, starts)
        else:
            f_margin = margin = np.full(n, np.nan)
            if not one_each:
                f_margin = np.full(len(f_row), np.nan)
        stable = rests
        if self.min_margin > 0:
            stable = margin >= self.min_margin if all_rest else rests & (margin >= self.min_margin)
        if one_each:  # the per-configuration fields are the facets' own
            return Support(f_normal, f_roll, f_pitch, f_height, near.T, margin, stable, f_row,
                           f_normal, f_roll, f_pitch, f_margin, rows)
        primary = (f_row * T + f_tri).searchsorted(rows * T + best)  # best is chosen
        return Support(f_normal[primary], f_roll[primary], f_pitch[primary], f_height[primary],
                       near.T[primary], margin, stable, f_row, f_normal, f_roll, f_pitch,
                       f_margin, primary)

    def _primary(self, plane: np.ndarray, inside: np.ndarray, above: np.ndarray,
                 holds: np.ndarray, all_rest: bool) -> np.ndarray:
        """Rule 6: each configuration's primary triple, (n,) (a resting one, the least
        tilted; else the nearest to holding; ties to the first)."""
        if np.count_nonzero(plane[3]) == plane.shape[1]:
            tilt_cos = plane[2] / plane[3]  # N_z / |N|
        else:
            with np.errstate(invalid="ignore", divide="ignore"):  # degenerate (not holding)
                tilt_cos = plane[2] / plane[3]
        score = np.where(holds, tilt_cos + 10.0,
                         -np.inf if all_rest else np.where(above, np.tanh(inside), -np.inf))
        return score.reshape(len(self._tri), -1).argmax(axis=0)

    def _planes(self, points: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Rules 1 and 2 for every triple, columns ``t n + i`` (triple t, configuration i):
        the plane (5, T n) (N towards the CoM, |N|, N . p_a), the distance of 2 (ii) [m] (T n,)
        (finite where both hold, unless the coordinates overflow), whether 2 (i) holds and
        whether both do (T n,)."""
        L, T, n = self.n_legs, len(self._tri), points.shape[1]
        K = L + 3
        table = _vectors(points, *self._triple_rows).reshape(-1, T * n)  # the rows of __init__
        z = table[:3 * K].reshape(3, K, T * n)
        ops = table[3 * K:].reshape(2, 4, 4, T * n)  # lhs, rhs: components y z x y
        lhs, rhs = ops[0], ops[1]
        np.subtract(lhs[0:3] * rhs[1:4], lhs[1:4] * rhs[0:3], out=z[:, 0:4])
        prod = z * z[:, 3:4]
        dot = prod[0] + prod[1] + prod[2]  # (L + 3, T n): each slot . raw normal
        sign = _SIGN.take(dot[4] >= 0.0)  # 1: the raw normal points towards the CoM
        plane = np.empty((5, T * n))
        np.multiply(z[:, 3], sign, out=plane[0:3])
        norm = np.sqrt(dot[3], out=plane[3])
        offset = np.multiply(dot[5], sign, out=plane[4])
        # 2 (i): every other tip on or above the plane (N . p_k - N . p_a, times |N|)
        above = np.logical_and.reduce(dot[6:] * sign - offset >= norm * -PLANE_TOL, axis=0)
        above &= norm > 1e-12
        # 2 (ii): CoM projection inside the triangle: det[N, edge, start->CoM] over |N| |edge|
        # [m] for every edge (N towards the CoM: the raw normal's determinant is the same)
        sq = lhs[0:3, 0:3] * lhs[0:3, 0:3]  # the edges' y z x
        denominator = norm * np.sqrt((sq[2] + sq[0]) + sq[1])
        if np.count_nonzero(denominator) == denominator.size:
            ratio = dot[0:3] / denominator
        else:
            with np.errstate(invalid="ignore", divide="ignore"):  # degenerate triples: 0 / 0
                ratio = dot[0:3] / denominator
        inside = np.minimum(np.minimum(ratio[0], ratio[1]), ratio[2])
        return plane, inside, above, above & (inside >= -PLANE_TOL)

    def _facet_margins(self, points: np.ndarray, inside: np.ndarray, f_row: np.ndarray,
                       f_tri: np.ndarray, unit: np.ndarray, near: np.ndarray) -> np.ndarray:
        """Rule 3 for every facet: the triangle's distance with three contacts, the contact
        hull's otherwise [m]."""
        not_own = self._not_own.take(f_tri, axis=1)
        extra = near & not_own  # (L, m) contacts besides the triple's own
        if not np.count_nonzero(extra):
            return inside
        more = np.flatnonzero(np.logical_or.reduce(extra, axis=0))
        inside[more] = self._polygon_margin(points[:, f_row[more]], unit[_ROLLED[..., None], more],
                                            (near | ~not_own)[:, more])
        return inside

    def _polygon_margin(self, points: np.ndarray, normal: np.ndarray, contact: np.ndarray
                        ) -> np.ndarray:
        """Signed distance of the CoM projection to the edge of the contact polygon [m]:
        points (3 (L + 2), k) as in :meth:`predict`, unit normals (2, 3, k) (components
        y z x and z x y), contacts (L, k)."""
        L, E, k = self.n_legs, len(self._pairs), points.shape[1]
        rows = _vectors(points, *self._pair_rows)  # the rows of __init__
        edge = rows[0:9].reshape(3, 3, E, k)  # b - a, components x y z, y z x, z x y
        rel = rows[9:].reshape(3, L + 1, E, k)  # every tip and the CoM, seen from a
        perp = normal[0, :, None] * edge[2] - normal[1, :, None] * edge[1]  # normal x edge
        sq = perp * perp  # perp: in-plane normal of each candidate edge, made unit
        length = np.sqrt(sq[0] + sq[1] + sq[2])
        if np.count_nonzero(length) == length.size:
            perp /= length
        else:
            with np.errstate(invalid="ignore", divide="ignore"):  # two contacts in one point
                perp /= length
        prod = perp[:, None] * rel
        side = (prod[0] + prod[2]) + prod[1]  # (L + 1, E, k), in einsum's order
        tip_side = np.where(contact[:, None], side[0:L], 0.0)
        left = np.logical_and.reduce(tip_side >= -_EDGE_TOL, axis=0)  # (E, k)
        right = np.logical_and.reduce(tip_side <= _EDGE_TOL, axis=0)
        ends = contact[self._pairs.T]  # (2, E, k)
        d_com = np.where(left, side[L], -side[L])
        d_com = np.where(left & right, np.copysign(d_com, -1.0), d_com)  # collinear: a line
        # the least over the hull's edges (without overflow, a side is non-finite only where
        # every edge's is)
        margin = np.minimum.reduce(np.where((left | right) & ends[0] & ends[1], d_com, np.inf),
                                   axis=0)
        return np.where(np.isfinite(margin), margin, -np.inf)



def _vector_rows(rows: list[tuple[np.ndarray, np.ndarray, int]], n_legs: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Rows (head point, tail point, component) of a vector table, the points (...) arrays
    of one shape (a tip, the CoM n_legs, zero n_legs + 1): the distinct (head, tail) rows of
    :meth:`SupportPredictor.predict`'s ``points`` (2, D), and where each table row is among
    them (R, ...)."""
    p = n_legs + 2
    keys = np.array([[k * p + h, k * p + t] for h, t, k in rows])  # (R, 2, ...)
    flat = keys[:, 0] * 3 * p + keys[:, 1]
    distinct, where = np.unique(flat, return_inverse=True)
    return np.stack([distinct // (3 * p), distinct % (3 * p)]), where.reshape(flat.shape)


def _vectors(points: np.ndarray, distinct: np.ndarray, where: np.ndarray) -> np.ndarray:
    """The table (R, ..., n) of :func:`_vector_rows`: each distinct difference once, then
    gathered."""
    ends = _rows(points, distinct)
    return _rows(ends[0] - ends[1], where)


def _rows(points: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``points.take(rows, axis=0)`` (the same values; a flat take for one configuration,
    which costs a third)."""
    return points[:, 0].take(rows)[..., None] if points.shape[1] == 1 else points.take(rows, 0)

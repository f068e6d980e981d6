"""The reference of the support rule: how one configuration can rest on planar ground, stated
as plainly as the rule reads (a loop over its tip triples; docs/method.md, section 4).

:class:`hexrun.model.support.SupportPredictor` (vectorised numpy) and the compiled kernel
(numba, :mod:`hexrun.kernels.stable`) are fast paths of this rule and are tested against
it (tests/test_support_reference.py). Tips and the centre of mass are in the body frame B [m].
"""

from __future__ import annotations

from itertools import combinations
from typing import NamedTuple

import numpy as np

from hexrun.geometry import roll_pitch_from_normal

PLANE_TOL = 1e-9  # [m] slack of "on or above the plane" and "inside the triangle"
EDGE_TOL = 1e-7  # [m] slack of "every contact on one side" of a contact polygon's edge
NO_PLANE = 1e-12  # [m^2] a triple whose |N| is at most this spans no plane


class Facet(NamedTuple):
    """One plane the robot is checked on: the triple ``(a, b, c)`` spanning it, its unit up
    normal in B, B's origin's height above it [m], the body's roll and pitch on it [rad], its
    contacts (L,) (tips within the contact tolerance), the CoM projection's least signed
    distance to the triangle's edges (``inside``) and to the contact polygon's (``margin``),
    both positive inside [m]."""

    triple: tuple[int, int, int]
    normal: np.ndarray
    height: float
    roll: float
    pitch: float
    contact: np.ndarray
    inside: float
    margin: float


class Resting(NamedTuple):
    """The support of one configuration: its facets in triple order (every resting facet;
    with none, or with ``every_facet=False``, the primary one alone), which of them is the
    primary, whether any facet rests, the least margin over the facets and whether the
    configuration is supported (``stable``)."""

    facets: list[Facet]
    primary: int
    rests: bool
    margin: float
    stable: bool


def resting_facets_reference(tips_in_body: np.ndarray, com_in_body: np.ndarray,
                             contact_tol: float, min_margin: float = 0.0,
                             every_facet: bool = True, plane_tol: float = PLANE_TOL) -> Resting:
    """The support rule for one configuration (that of SupportPredictor's docstring).

    Args:
        tips_in_body: (L, 3) tip positions [m]. com_in_body: (3,) centre of mass [m].
        contact_tol: tips this close to a facet's plane are its contacts [m].
        min_margin: required stability margin on every facet checked [m] (0: none).
        every_facet: check every resting facet (True) or the primary one only.
        plane_tol: slack of the resting tests [m] (the rule's is PLANE_TOL; tests loosen it
            to find the facets near resting).
    """
    tips, com = np.asarray(tips_in_body, dtype=float), np.asarray(com_in_body, dtype=float)
    L = len(tips)
    triples = list(combinations(range(L), 3))
    planes, scores, holds = [], [], []
    for triple in triples:
        a, b, c = tips[list(triple)]
        raw = np.cross(b - a, c - a)  # a -> b -> c turns about it: the triangle's orientation
        normal = raw if raw @ (com - a) >= 0.0 else -raw  # up: towards the body
        norm = float(np.linalg.norm(normal))
        above = norm > NO_PLANE and all(normal @ (tips[k] - a) >= -plane_tol * norm
                                        for k in range(L) if k not in triple)
        inside = _triangle_distance(raw, norm, [a, b, c], com)
        holds.append(above and inside >= -plane_tol)  # a resting facet
        planes.append((normal, norm, inside))
        # primary facet: the least tilted resting one (10 + cos tilt); with none, the one
        # nearest to resting (tanh(inside) in (-1, 1)) among those with every tip above
        if holds[-1]:
            scores.append(10.0 + normal[2] / norm)
        else:
            scores.append(np.tanh(inside) if above else -np.inf)
    best = max(range(len(triples)), key=scores.__getitem__)  # the first of equal scores
    rests = any(holds)
    chosen = [t for t in range(len(triples)) if holds[t]] if every_facet and rests else [best]
    facets = [_facet(tips, com, triples[t], *planes[t], contact_tol) for t in chosen]
    margin = min(f.margin for f in facets)
    stable = rests and (min_margin <= 0.0 or margin >= min_margin)
    return Resting(facets, chosen.index(best), rests, margin, stable)


def _triangle_distance(raw: np.ndarray, norm: float, corners: list[np.ndarray],
                       com: np.ndarray) -> float:
    """Least signed distance [m] of the CoM's projection to the edges a->b, b->c, c->a,
    ``det[N, edge, CoM - start] / (|N| |edge|)`` with the raw normal (positive inside for the
    triangle's own orientation, whichever way is up); -inf for a degenerate triangle."""
    with np.errstate(invalid="ignore", divide="ignore"):
        d = [raw @ np.cross(q - p, com - p) / (norm * np.linalg.norm(q - p))
             for p, q in zip(corners, corners[1:] + corners[:1], strict=True)]
    return float(min(d)) if np.all(np.isfinite(d)) else -np.inf


def _facet(tips: np.ndarray, com: np.ndarray, triple: tuple[int, int, int], normal: np.ndarray,
           norm: float, inside: float, contact_tol: float) -> Facet:
    """The facet of one triple's plane: unit normal, height, angles, contacts, margin."""
    offset = float(normal @ tips[triple[0]])
    if norm > NO_PLANE:
        unit, height = normal / norm, -offset / norm
    else:  # no plane (only ever a facet when nothing rests): report level ground
        unit, height = np.array([0.0, 0.0, 1.0]), -offset
    roll, pitch = roll_pitch_from_normal(unit)
    contact = np.abs(tips @ unit + height) <= contact_tol
    on = contact.copy()
    on[list(triple)] = True  # the triple's own tips are on its plane by definition
    # three contacts: the triangle is the contact polygon; more: the polygon's own edges
    margin = _polygon_margin(tips, com, unit, on) if on.sum() > 3 else inside
    return Facet(triple, unit, height, float(roll), float(pitch), contact, inside, margin)


def _polygon_margin(tips: np.ndarray, com: np.ndarray, unit: np.ndarray,
                    on: np.ndarray) -> float:
    """Signed distance [m] of the CoM's projection to the edge of the convex hull of the
    contacts ``on`` (L,), positive inside; -inf when they have no edge."""
    points = np.flatnonzero(on)
    margin = np.inf
    for a, b in combinations(points, 2):
        across = np.cross(unit, tips[b] - tips[a])  # in the plane, perpendicular to the edge
        length = np.linalg.norm(across)
        if length == 0.0:  # two contacts in one point: no edge
            continue
        across /= length
        sides = [across @ (tips[k] - tips[a]) for k in points]
        left = all(s >= -EDGE_TOL for s in sides)
        right = all(s <= EDGE_TOL for s in sides)
        if not (left or right):  # contacts on both sides: a diagonal, not a hull edge
            continue
        d = across @ (com - tips[a]) * (1.0 if left else -1.0)  # positive on the contacts' side
        if left and right:  # all contacts on one line: the polygon has no inside
            d = -abs(d)
        margin = min(margin, d)
    return float(margin) if np.isfinite(margin) else -np.inf

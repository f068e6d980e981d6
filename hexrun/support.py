"""Predict how the robot rests on level ground: the supporting plane of its foot tips.

On planar ground a quasi-static robot rests on a plane through at least three tips
with every other tip on or above it (a facet of the tips' lower convex hull), and
that facet's support polygon must contain the projection of the centre of mass along
the plane's normal. Enumerating the C(L, 3) tip triples (20 for a hexapod) and testing
both conditions is exact and vectorises over a batch.

Everything is expressed in the body frame B. The plane normal ``normal_in_body``
points from the ground towards the body; it is the ground's "up" seen from B, which
gives the body's roll and pitch about L (see :func:`roll_pitch_from_normal`).
"""

from __future__ import annotations

from itertools import combinations
from typing import NamedTuple

import numpy as np

_TOL = 1e-9  # [m] numerical slack for "on or above" and "inside"


class Support(NamedTuple):
    """The predicted support of a batch of n configurations (L legs).

    Attributes:
        normal_in_body: (n, 3) unit ground normal in B (up).
        roll, pitch: (n,) body orientation about L [rad].
        height: (n,) distance of B's origin above the ground plane [m].
        contact: (n, L) tips within the contact tolerance of the plane.
        margin: (n,) static stability margin: signed distance of the CoM projection to
            the edge of the support polygon [m] (positive inside). NaN unless requested.
        stable: (n,) a resting facet containing the CoM projection exists.
    """

    normal_in_body: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    height: np.ndarray
    contact: np.ndarray
    margin: np.ndarray
    stable: np.ndarray


def roll_pitch_from_normal(normal_in_body: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch [rad] of B about L from the ground normal seen in B.

    With ``R_local_body = Ry(pitch) Rx(roll)`` the ground normal in B is
    ``(-sin p, sin r cos p, cos r cos p)``: positive pitch is nose down, positive roll
    is left side up.
    """
    n = normal_in_body
    pitch = -np.arcsin(np.clip(n[..., 0], -1.0, 1.0))
    roll = np.arctan2(n[..., 1], n[..., 2])
    return roll, pitch


class SupportPredictor:
    """Vectorised support-plane prediction for robots with L >= 3 legs.

    Args:
        n_legs: number of legs L.
        contact_tol: tips this close to the plane count as in contact [m].
    """

    def __init__(self, n_legs: int, contact_tol: float) -> None:
        if n_legs < 3:
            raise ValueError("a support plane needs at least three legs")
        self.n_legs = n_legs
        self.contact_tol = contact_tol
        self._tri = np.array(list(combinations(range(n_legs), 3)))  # (T, 3)
        self._pairs = np.array(list(combinations(range(n_legs), 2)))  # (E, 2)

    def predict(
        self, tips_in_body: np.ndarray, com_in_body: np.ndarray, *, with_margin: bool = False
    ) -> Support:
        """Support of each configuration.

        Args:
            tips_in_body: (n, L, 3) tip positions [m].
            com_in_body: (n, 3) centre of mass [m].
            with_margin: also compute the stability margin over the full contact polygon.
        """
        tips = np.asarray(tips_in_body, dtype=float)
        com = np.asarray(com_in_body, dtype=float)
        n = tips.shape[0]
        P = tips[:, self._tri]  # (n, T, 3, 3)
        P0 = P[:, :, 0]
        cross = np.cross(P[:, :, 1] - P0, P[:, :, 2] - P0)  # (n, T, 3)
        norm = np.linalg.norm(cross, axis=-1)
        to_com = com[:, None, :] - P0
        side = np.einsum("ntk,ntk->nt", cross, to_com)
        orient = np.where(side >= 0, 1.0, -1.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            normal = cross * (orient / norm)[..., None]  # (n, T, 3), body side positive
        # every tip on or above the plane
        dist = np.einsum("ntk,nlk->ntl", normal, tips) - np.einsum("ntk,ntk->nt", normal, P0)[
            ..., None
        ]  # (n, T, L)
        above = np.all(dist >= -_TOL, axis=-1) & (norm > 1e-12)
        # signed distance of the CoM to each triangle edge, inside positive
        edge_min = np.full((n, len(self._tri)), np.inf)
        for a, b in ((0, 1), (1, 2), (2, 0)):
            e = P[:, :, b] - P[:, :, a]
            inward = np.cross(normal, e) * orient[..., None]  # in-plane, towards the triangle
            with np.errstate(invalid="ignore", divide="ignore"):
                d = np.einsum("ntk,ntk->nt", inward, com[:, None, :] - P[:, :, a]) / np.linalg.norm(
                    e, axis=-1
                )
            edge_min = np.minimum(edge_min, d)
        edge_min = np.where(np.isfinite(edge_min), edge_min, -np.inf)
        holds = above & (edge_min >= -_TOL)
        # choose: a holding facet, the least tilted; otherwise the hull facet nearest to holding
        nz = np.where(np.isfinite(normal[..., 2]), normal[..., 2], -np.inf)
        score = np.where(holds, 10.0 + nz, np.where(above, np.tanh(edge_min), -np.inf))
        best = np.argmax(score, axis=1)
        rows = np.arange(n)
        stable = holds[rows, best]
        nrm = normal[rows, best]
        nrm = np.where(np.isfinite(nrm), nrm, np.array([0.0, 0.0, 1.0]))
        d_best = dist[rows, best]  # (n, L)
        contact = np.abs(d_best) <= self.contact_tol
        height = -np.einsum("nk,nk->n", nrm, P0[rows, best])
        roll, pitch = roll_pitch_from_normal(nrm)
        margin = (
            self._polygon_margin(tips, com, nrm, contact)
            if with_margin
            else np.full(n, np.nan)
        )
        return Support(nrm, roll, pitch, height, contact, margin, stable)

    def _polygon_margin(
        self, tips: np.ndarray, com: np.ndarray, normal: np.ndarray, contact: np.ndarray
    ) -> np.ndarray:
        """Signed distance of the CoM projection to the edge of the contact polygon [m]."""
        a, b = self._pairs[:, 0], self._pairs[:, 1]
        e = tips[:, b] - tips[:, a]  # (n, E, 3)
        perp = np.cross(normal[:, None, :], e)  # in-plane normal of each candidate edge
        with np.errstate(invalid="ignore", divide="ignore"):
            perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
        rel = tips[:, None, :, :] - tips[:, a][:, :, None, :]  # (n, E, L, 3)
        side = np.einsum("nek,nelk->nel", perp, rel)
        side = np.where(contact[:, None, :], side, 0.0)
        left = np.all(side >= -1e-7, axis=-1)
        right = np.all(side <= 1e-7, axis=-1)
        is_edge = (left | right) & contact[:, a] & contact[:, b]
        sgn = np.where(left, 1.0, -1.0)
        d_com = sgn * np.einsum("nek,nek->ne", perp, com[:, None, :] - tips[:, a])
        d_com = np.where(left & right, -np.abs(d_com), d_com)  # collinear contacts: a line
        d_com = np.where(is_edge & np.isfinite(d_com), d_com, np.inf)
        margin = d_com.min(axis=1)
        return np.where(np.isfinite(margin), margin, -np.inf)

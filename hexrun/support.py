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

from hexrun.errors import ModelError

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
            raise ModelError(f"a support plane needs at least three legs, got {n_legs}")
        self.n_legs = n_legs
        self.contact_tol = contact_tol
        self._tri = np.array(list(combinations(range(n_legs), 3)))  # (T, 3)
        self._others = np.array([[k for k in range(n_legs) if k not in t] for t in self._tri])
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
        # Structure of arrays: component planes (n, L) keep every operation a flat ufunc.
        X, Y, Z = tips[..., 0], tips[..., 1], tips[..., 2]
        cx, cy, cz = (com[:, k, None] for k in range(3))
        a, b, c = self._tri[:, 0], self._tri[:, 1], self._tri[:, 2]
        ax, ay, az = X[:, a], Y[:, a], Z[:, a]  # (n, T)
        bx, by, bz = X[:, b], Y[:, b], Z[:, b]
        qx, qy, qz = X[:, c], Y[:, c], Z[:, c]
        ux, uy, uz = bx - ax, by - ay, bz - az
        vx, vy, vz = qx - ax, qy - ay, qz - az
        # raw normal N = u x v, oriented towards the CoM (the body side)
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        wx, wy, wz = cx - ax, cy - ay, cz - az  # a -> CoM
        side = nx * wx + ny * wy + nz * wz
        sign = np.where(side >= 0.0, 1.0, -1.0)
        nx, ny, nz = nx * sign, ny * sign, nz * sign
        norm = np.sqrt(nx * nx + ny * ny + nz * nz)
        offset = nx * ax + ny * ay + nz * az
        # every other tip on or above the plane (tolerance scaled by |N|)
        above = norm > 1e-12
        for k in range(self._others.shape[1]):
            o = self._others[:, k]
            d_k = nx * X[:, o] + ny * Y[:, o] + nz * Z[:, o] - offset  # (n, T) times |N|
            above &= d_k >= -_TOL * norm
        # CoM projection inside the triangle: det[N, edge, a->CoM] >= 0 for every edge
        # (edges taken in the order a->b->c, whose orientation relative to N is `sign`).
        inside = np.full(side.shape, np.inf)
        for (px, py, pz), (ex, ey, ez) in (
            ((ax, ay, az), (ux, uy, uz)),
            ((bx, by, bz), (qx - bx, qy - by, qz - bz)),
            ((qx, qy, qz), (ax - qx, ay - qy, az - qz)),
        ):
            hx, hy, hz = cx - px, cy - py, cz - pz
            det = (nx * (ey * hz - ez * hy) + ny * (ez * hx - ex * hz)
                   + nz * (ex * hy - ey * hx)) * sign
            elen = np.sqrt(ex * ex + ey * ey + ez * ez)
            with np.errstate(invalid="ignore", divide="ignore"):
                inside = np.minimum(inside, det / (norm * elen))  # signed distance [m]
        inside = np.where(np.isfinite(inside), inside, -np.inf)
        holds = above & (inside >= -_TOL)
        # choose: a holding facet, the least tilted; otherwise the hull facet nearest to holding
        with np.errstate(invalid="ignore", divide="ignore"):
            tilt_cos = np.where(norm > 0, nz / norm, -1.0)
        score = np.where(holds, 10.0 + tilt_cos, np.where(above, np.tanh(inside), -np.inf))
        best = np.argmax(score, axis=1)
        rows = np.arange(n)
        stable = holds[rows, best]
        scale = norm[rows, best]
        ok = scale > 1e-12
        safe = np.where(ok, scale, 1.0)
        nrm = np.stack([nx[rows, best], ny[rows, best], nz[rows, best]], axis=-1) / safe[:, None]
        nrm[~ok] = (0.0, 0.0, 1.0)
        height = -offset[rows, best] / safe
        dist = np.einsum("nlk,nk->nl", tips, nrm) + height[:, None]  # (n, L) tips above plane
        contact = np.abs(dist) <= self.contact_tol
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

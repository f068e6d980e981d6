"""Batched forward kinematics of the foot tips, the centre of mass, and per-leg IK.

A leg is a chain of J revolute joints. The rotation of joint j's frame relative to
its parent is ``R_origin @ Rot(axis, q)``; with Rodrigues' formula this is
``A + sin(q) B + (1 - cos(q)) C`` where ``A = R_origin``, ``B = R_origin K`` and
``C = R_origin K^2`` (K the cross-product matrix of the axis) are fixed. They are
computed once, so a batch of configurations costs a handful of numpy operations.

Shapes: n configurations, L legs, J joints per leg, ``q`` is (n, L*J), leg-major.
All positions are in the body frame B [m]; angles in [rad].
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hexrun.errors import JointLimitError, ModelError, OutOfReachError
from hexrun.model.urdf import LegChainData, parse_urdf


def _skew(v: np.ndarray) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


class LegFrames(NamedTuple):
    """Joint frames along every leg for a batch (positions and rotations in B)."""

    p: np.ndarray  # (n, L, J, 3) joint positions [m]
    R: np.ndarray  # (n, L, J, 3, 3) child-frame rotations
    tips: np.ndarray  # (n, L, 3) foot tips [m]


class HexapodModel:
    """Kinematic and mass model of a legged robot, built from URDF text.

    Args:
        urdf_text: the robot description.
        base_link: body link name (frame B).
        leg_names: leg names in configuration order.
        foot_frames: the foot-tip link of each leg, same order.
    """

    def __init__(
        self, urdf_text: str, base_link: str, leg_names: list[str], foot_frames: list[str]
    ) -> None:
        if len(leg_names) != len(foot_frames) or not leg_names:
            raise ModelError("need one foot frame per leg and at least one leg")
        chains = parse_urdf(urdf_text, base_link, list(foot_frames))
        self.urdf_text = urdf_text
        self.base_link = base_link
        self.leg_names: tuple[str, ...] = tuple(leg_names)
        self.foot_frames: tuple[str, ...] = tuple(foot_frames)
        self.chains: LegChainData = chains
        L, J = chains.axis.shape[:2]
        self.n_legs, self.joints_per_leg, self.nq = L, J, L * J
        self.joint_names = chains.joint_names
        self.lower = _ro(chains.lower)
        self.upper = _ro(chains.upper)
        self.velocity_limit = _ro(chains.velocity)
        K = np.stack([np.stack([_skew(a) for a in leg]) for leg in chains.axis])  # (L,J,3,3)
        self._A = _ro(chains.origin_R)
        self._B = _ro(chains.origin_R @ K)
        self._C = _ro(chains.origin_R @ K @ K)
        self._o = _ro(chains.origin_xyz[..., None])  # (L,J,3,1)
        self._t = _ro(chains.tip_xyz[..., None])  # (L,3,1)
        self._axis = _ro(chains.axis[..., None])  # (L,J,3,1)
        self.total_mass = float(chains.base_mass + chains.link_mass.sum())
        self._m = _ro(chains.link_mass)
        self._com_local = _ro(chains.link_com[..., None])  # (L,J,3,1)
        # Exact multilinear expansion in beta_j = (1, sin q_j, 1 - cos q_j): see _expand.
        X = np.stack([self._A, self._B, self._C], axis=2)  # (L,J,3,3,3): [leg, joint, basis]
        W_tip = (np.stack([_expand(X[leg], chains.origin_xyz[leg], chains.tip_xyz[leg])
                                    for leg in range(L)]))  # (L, 3^J, 3)
        w_com = np.zeros((L, 3**J, 3))
        for leg in range(L):
            for j in range(J):
                w = _expand(X[leg, : j + 1], chains.origin_xyz[leg, : j + 1],
                            chains.link_com[leg, j])  # (3^(j+1), 3)
                pad = w.reshape((3,) * (j + 1) + (1,) * (J - j - 1) + (3,))
                full = np.zeros((3,) * J + (3,))
                full[(slice(None),) * (j + 1) + (0,) * (J - j - 1)] = pad[
                    (slice(None),) * (j + 1) + (0,) * (J - j - 1)]
                w_com[leg] += chains.link_mass[leg, j] * full.reshape(3**J, 3)
        self._com_base = _ro(chains.base_mass * chains.base_com / self.total_mass)
        # Change of basis (1, s, 1-c) -> (1, s, c) on every joint index, then order the
        # coefficients for a contraction that eats the last joint first (see _contract).
        T = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, -1.0]])
        W = np.concatenate([W_tip, w_com / self.total_mass], axis=-1)  # (L, 3^J, 6)
        W = W.reshape((L,) + (3,) * J + (6,))
        for j in range(J):
            W = np.moveaxis(np.tensordot(W, T, axes=([1 + j], [0])), -1, 1 + j)
        self._W_batch = _ro(W.reshape(L, 3**J, 6))  # monomials row-major over joints 0..J-1
        # Single-configuration fast path: one dense product over every leg's monomials.
        W_leg = np.moveaxis(W[..., :3], -1, 1).reshape(L, 3, 3**J)  # (L, 3, 3^J)
        dense = np.zeros((L * 3**J, L * 3))
        for leg in range(L):
            dense[leg * 3**J:(leg + 1) * 3**J, leg * 3:(leg + 1) * 3] = W_leg[leg].T
        self._dense_tip = _ro(dense)
        self._beta1 = np.zeros(L * J * 3)  # scratch: per joint (1, sin q, cos q), leg-major
        self._beta1[0::3] = 1.0
        self._beta1_views = (self._beta1[1::3].reshape(L, J), self._beta1[2::3].reshape(L, J))
        # monomial m of leg l multiplies beta entries 3*(l*J + j) + digit_j(m), j = 0..J-1
        digits = np.array(np.unravel_index(np.arange(3**J), (3,) * J))  # (J, 3^J)
        self._mono_idx = tuple(
            _ro(((np.arange(L)[:, None] * J + j) * 3 + digits[j][None, :]).reshape(-1)).astype(
                np.intp) for j in range(J))

    # ------------------------------------------------------------------ FK
    def _joint_rotations(self, q: np.ndarray) -> np.ndarray:
        qq = q.reshape(-1, self.n_legs, self.joints_per_leg)
        s = np.sin(qq)[..., None, None]
        c1 = (1.0 - np.cos(qq))[..., None, None]
        return self._A + s * self._B + c1 * self._C  # (n,L,J,3,3)

    def leg_frames(self, q: np.ndarray) -> LegFrames:
        """Joint positions, child-frame rotations and tips in B for a batch (n, L*J)."""
        q = np.asarray(q, dtype=float).reshape(-1, self.nq)
        M = self._joint_rotations(q)
        n, L, J = q.shape[0], self.n_legs, self.joints_per_leg
        p = np.empty((n, L, J, 3))
        R = np.empty((n, L, J, 3, 3))
        p[:, :, 0] = self._o[:, 0, :, 0]
        R[:, :, 0] = M[:, :, 0]
        for j in range(1, J):
            p[:, :, j] = p[:, :, j - 1] + (R[:, :, j - 1] @ self._o[:, j])[..., 0]
            R[:, :, j] = R[:, :, j - 1] @ M[:, :, j]
        tips = p[:, :, J - 1] + (R[:, :, J - 1] @ self._t)[..., 0]
        return LegFrames(p, R, tips)

    def _contract(self, q: np.ndarray) -> np.ndarray:
        """Evaluate the stacked tip/CoM forms: (n, L*J) -> (n, L, 6).

        Columns 0-2 are the leg's tip, 3-5 its links' mass-weighted share of the CoM. The
        monomials of every joint's ``(1, sin q_j, cos q_j)`` meet the coefficients in one
        matrix product per leg.
        """
        L, J = self.n_legs, self.joints_per_leg
        qq = q.reshape(-1, L, J)
        n = qq.shape[0]
        beta = np.empty((J, L, n, 3))  # joint-major so each factor is contiguous
        beta[..., 0] = 1.0
        np.sin(qq.transpose(2, 1, 0), out=beta[..., 1])
        np.cos(qq.transpose(2, 1, 0), out=beta[..., 2])
        mono = beta[0]
        for j in range(1, J):
            mono = (mono[..., :, None] * beta[j][..., None, :]).reshape(L, n, -1)
        return np.swapaxes(mono @ self._W_batch, 0, 1)  # (n, L, 6)

    def tips_in_body(self, q: np.ndarray) -> np.ndarray:
        """Foot-tip positions in B [m]: q (n, L*J) or (L*J,) -> (n, L, 3) or (L, 3)."""
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            return self.tips_single(q)
        return self._contract(q)[..., :3]

    def tips_single(self, q: np.ndarray) -> np.ndarray:
        """Tips (L, 3) in B [m] of one configuration (L*J,), with preallocated scratch.

        The fast path of the run-time detector; not thread-safe per model object.
        """
        qq = q.reshape(self.n_legs, self.joints_per_leg)
        np.sin(qq, out=self._beta1_views[0])
        np.cos(qq, out=self._beta1_views[1])
        beta = self._beta1
        mono = beta[self._mono_idx[0]]
        for idx in self._mono_idx[1:]:
            mono *= beta[idx]
        return np.dot(mono, self._dense_tip).reshape(self.n_legs, 3)

    def tips_and_com(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Foot tips (n, L, 3) and centre of mass (n, 3) in B [m] from one evaluation."""
        q = np.asarray(q, dtype=float).reshape(-1, self.nq)
        V = self._contract(q)
        return V[..., :3], V[..., 3:].sum(axis=1) + self._com_base

    def com_in_body(self, q: np.ndarray, frames: LegFrames | None = None) -> np.ndarray:
        """Centre of mass of the whole robot in B [m]: (n, L*J) -> (n, 3)."""
        if frames is None:
            return self.tips_and_com(q)[1]
        link_com = frames.p + (frames.R @ self._com_local)[..., 0]  # (n,L,J,3)
        moment = np.einsum("lj,nljk->nk", self._m, link_com)
        moment += self.chains.base_mass * self.chains.base_com
        return moment / self.total_mass

    def tip_jacobians(self, q: np.ndarray, frames: LegFrames | None = None) -> np.ndarray:
        """d tip / d q for each leg's own joints: (n, L*J) -> (n, L, 3, J) [m/rad]."""
        f = frames if frames is not None else self.leg_frames(q)
        axes = (f.R @ self._axis)[..., 0]  # (n,L,J,3) in B
        lever = f.tips[:, :, None, :] - f.p  # (n,L,J,3)
        return np.swapaxes(np.cross(axes, lever), -1, -2)

    # ------------------------------------------------------------------ IK
    def leg_slice(self, leg: int) -> slice:
        """Indices of one leg's joints in q."""
        return slice(leg * self.joints_per_leg, (leg + 1) * self.joints_per_leg)

    def solve_ik(
        self,
        tips_target: np.ndarray,
        q_guess: np.ndarray,
        *,
        tol: float = 1e-10,
        max_iter: int = 60,
        check_limits: bool = True,
    ) -> np.ndarray:
        """Joint angles that put every foot tip on its target (Newton per leg, batched).

        Args:
            tips_target: (n, L, 3) or (L, 3) tip targets in B [m].
            q_guess: (n, L*J) or (L*J,) initial guess; the branch found is the one
                nearest the guess (e.g. knee up for a guess with the knee up).
            tol: accepted tip error [m].
            max_iter: Newton iterations.
            check_limits: raise if the solution leaves the joint limits.

        Raises:
            OutOfReachError: a leg's target cannot be reached within ``tol``.
            JointLimitError: the solution violates a joint limit.
        """
        if self.joints_per_leg != 3:
            raise ModelError("solve_ik supports legs with exactly 3 joints (3-D tip targets)")
        target = np.asarray(tips_target, dtype=float)
        single = target.ndim == 2
        target = target.reshape(-1, self.n_legs, 3)
        q = np.array(q_guess, dtype=float).reshape(-1, self.nq)
        q = np.broadcast_to(q, (target.shape[0], self.nq)).copy()
        err = np.full(target.shape[:2], np.inf)
        for _ in range(max_iter):
            f = self.leg_frames(q)
            e = target - f.tips  # (n,L,3)
            err = np.linalg.norm(e, axis=-1)
            if np.all(err < tol):
                break
            Jac = self.tip_jacobians(q, f)  # (n,L,3,3)
            lam = 1e-9 + 1e-3 * np.minimum(err, 0.05)[..., None, None] ** 2
            JtJ = np.swapaxes(Jac, -1, -2) @ Jac + lam * np.eye(3)
            dq = np.linalg.solve(JtJ, (np.swapaxes(Jac, -1, -2) @ e[..., None]))[..., 0]
            step = np.linalg.norm(dq, axis=-1, keepdims=True)
            dq *= np.minimum(1.0, 0.5 / np.maximum(step, 1e-12))  # trust region 0.5 rad
            q += dq.reshape(q.shape)
        q = (q + np.pi) % (2 * np.pi) - np.pi
        bad = err >= tol * 10
        if np.any(bad):
            n_idx, leg = (int(v[0]) for v in np.nonzero(bad))
            raise OutOfReachError(self.leg_names[leg], np.round(target[n_idx, leg], 6).tolist(),
                                  float(err[n_idx, leg]))
        if check_limits:
            lo, hi = q < self.lower, q > self.upper
            if np.any(lo | hi):
                n_idx, j = (int(v[0]) for v in np.nonzero(lo | hi))
                raise JointLimitError(self.joint_names[j], float(q[n_idx, j]),
                                      float(self.lower[j]), float(self.upper[j]))
        return q[0] if single else q


def _expand(X: np.ndarray, origins: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Coefficients of a point fixed in the last frame of a chain, as a multilinear form.

    With ``M_j = X_j[0] + s_j X_j[1] + (1 - c_j) X_j[2]`` the point in the base frame is
    ``o_0 + M_0 (o_1 + M_1 (... (o_{k-1} + M_{k-1} point)))``, a polynomial that is
    linear in each ``beta_j``. Returns ``W`` (3^k, 3) with ``point_base = sum_m basis_m W_m``
    (basis index row-major over joints 0..k-1).

    Args:
        X: (k, 3, 3, 3) per-joint [basis, out, in] matrices.
        origins: (k, 3) joint origins [m].
        point: (3,) the point in the last joint's child frame [m].
    """
    V = np.asarray(point, dtype=float)  # (3,)*depth + (3,)
    for j in range(X.shape[0] - 1, -1, -1):
        V = np.einsum("aij,...j->a...i", X[j], V)
        V[(0,) * (V.ndim - 1)] += origins[j]
    return V.reshape(-1, 3)


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a

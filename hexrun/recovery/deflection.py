"""Compliant servos sag under the robot's weight: the command that ends where a plan ends.

A position servo with stiffness k holds its joint at ``q = q_command + tau_external / k``.
Standing on its grounded feet, the robot's weight loads every supporting leg: with the foot
forces ``f`` that carry it (the least-norm forces that balance gravity and its moment about
the centre of mass) a leg's joints feel ``tau = J^T f`` (``J`` the tip Jacobian in B). So to
*measure* a planned configuration ``q`` at the end of a recovery, the servos must be told
``q - J^T f / k`` (docs/runtime.md, "Deflection model"). The forces use the support-plane
prediction's contacts and ground normal; friction cones are ignored (the least-norm solution
is a model of a compliant robot's load sharing, not of its friction limits).
"""

from __future__ import annotations

import numpy as np

from hexrun.model.kinematics import HexapodModel
from hexrun.model.support import SupportPredictor

GRAVITY = 9.81
"""[m/s^2]"""


def static_deflection(model: HexapodModel, support: SupportPredictor, q: np.ndarray,
                      stiffness: float) -> np.ndarray:
    """How far the servos sag at each of the configurations Q (n, nq) standing on the
    predicted support: (n, nq) [rad], measured minus commanded (zeros where fewer than
    three feet are predicted on the ground)."""
    Q = np.asarray(q, dtype=float).reshape(-1, model.nq)
    tips, com = model.tips_and_com(Q)  # (n, L, 3), (n, 3) in B
    sup = support.predict(tips, com)
    jac = model.tip_jacobians(Q)  # (n, L, 3, J)
    out = np.zeros_like(Q)
    weight = model.total_mass * GRAVITY
    J = model.joints_per_leg
    for i in range(Q.shape[0]):
        legs = np.flatnonzero(sup.contact[i])
        if len(legs) < 3:
            continue
        up = sup.normal_in_body[i]  # the ground pushes along its normal, B's "up"
        r = tips[i, legs] - com[i]  # (k, 3) from the CoM
        # sum f = weight * up; sum r x f = 0 (about the CoM): A f = b, least norm
        A = np.zeros((6, 3 * len(legs)))
        for j, rj in enumerate(r):
            A[:3, 3 * j:3 * j + 3] = np.eye(3)
            A[3:, 3 * j:3 * j + 3] = np.array([[0.0, -rj[2], rj[1]], [rj[2], 0.0, -rj[0]],
                                               [-rj[1], rj[0], 0.0]])
        b = np.concatenate([weight * up, np.zeros(3)])
        # the elastic legs share the load at least complementary energy: minimise
        # sum f^T C f with C = J J^T / k each leg's tip compliance (Castigliano), A f = b:
        # f = C^-1 A^T (A C^-1 A^T)^-1 b, C^-1 the legs' tip stiffness
        W = np.zeros((3 * len(legs), 3 * len(legs)))
        for j, leg in enumerate(legs):
            Jl = jac[i, leg]
            W[3 * j:3 * j + 3, 3 * j:3 * j + 3] = stiffness * np.linalg.pinv(Jl @ Jl.T)
        WA = W @ A.T
        f = (WA @ np.linalg.solve(A @ WA, b)).reshape(-1, 3)  # (k, 3)
        for j, leg in enumerate(legs):
            tau = jac[i, leg].T @ f[j]  # (J,) torque the foot force puts on the joints
            out[i, leg * J:(leg + 1) * J] = tau / stiffness
    return out


def compensated(model: HexapodModel, support: SupportPredictor, path: np.ndarray,
                stiffness: float) -> np.ndarray:
    """The commands (m, nq) [rad] that put the compliant robot on ``path`` (m, nq): each
    state minus its sag, the sag predicted at the path's two ends and blended linearly along
    it (a recovery path is short and smooth; two predictions keep the call cheap)."""
    path = np.asarray(path, dtype=float)
    ends = static_deflection(model, support, path[[0, -1]], stiffness)  # (2, nq)
    s = np.linspace(0.0, 1.0, len(path))[:, None]
    return path - ((1.0 - s) * ends[0] + s * ends[1])

"""Rotations and quaternions, one copy each: hexrun's convention R_local_body = Ry(pitch) Rx(roll)
(yaw dropped), quaternions as (w, x, y, z), angles in [rad]. Each helper comes in the form its
callers need: plain floats for the per-sample runtime paths, arrays for batches (docs/frames.md).
"""

from __future__ import annotations

import math

import numpy as np


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw (3,) [rad] -> rotation matrix Rz(y) Ry(p) Rx(r) (3, 3)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation_local_body(roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """R_local_body = Ry(pitch) Rx(roll): (n,) [rad] -> (n, 3, 3)."""
    r, p = np.asarray(roll, dtype=float), np.asarray(pitch, dtype=float)
    cr, sr, cp, sp = np.cos(r), np.sin(r), np.cos(p), np.sin(p)
    R = np.empty((*r.shape, 3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = cp, sp * sr, sp * cr
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = 0.0, cr, -sr
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = -sp, cp * sr, cp * cr
    return R


def rotate_to_local(tips_in_body: np.ndarray, roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """tips_in_local = R_local_body(roll, pitch) @ tips_in_body: (n, L, 3), (n,), (n,) [m, rad]."""
    cr, sr = np.cos(roll)[:, None], np.sin(roll)[:, None]
    cp, sp = np.cos(pitch)[:, None], np.sin(pitch)[:, None]
    x, y, z = tips_in_body[..., 0], tips_in_body[..., 1], tips_in_body[..., 2]
    out = np.empty(tips_in_body.shape)
    yz = sr * y + cr * z  # Rx(roll) then Ry(pitch)
    out[..., 0] = cp * x + sp * yz
    out[..., 1] = cr * y - sr * z
    out[..., 2] = cp * yz - sp * x
    return out


def rotate_vector_to_local(roll: float, pitch: float, v: tuple[float, float, float]
                           ) -> tuple[float, float, float]:
    """R_local_body v for one vector (3,), in floats (the runtime's per-sample form)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    x, y, z = v
    yz = sr * y + cr * z
    return cp * x + sp * yz, cr * y - sr * z, cp * yz - sp * x


def rotate_vector_to_body(roll: float, pitch: float, v: tuple[float, float, float]
                          ) -> tuple[float, float, float]:
    """R_local_body^T v for one vector (3,), in floats."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    x, y, z = v
    xz = cp * x - sp * z
    zz = sp * x + cp * z
    return xz, cr * y + sr * zz, -sr * y + cr * zz


def roll_pitch_from_normal(normal_in_body: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch [rad] of B about L from the ground normal seen in B, (..., 3) -> (...,) x 2.

    With ``R_local_body = Ry(pitch) Rx(roll)`` the ground normal in B is
    ``(-sin p, sin r cos p, cos r cos p)``: positive pitch is nose down, positive roll
    is left side up.
    """
    n = normal_in_body
    pitch = -np.arcsin(np.minimum(np.maximum(n[..., 0], -1.0), 1.0))
    roll = np.arctan2(n[..., 1], n[..., 2])
    return roll, pitch


def roll_pitch_from_unit_normal(n: tuple[float, float, float]) -> tuple[float, float]:
    """:func:`roll_pitch_from_normal` for one unit normal in B, in floats [rad]."""
    return math.atan2(n[1], n[2]), -math.asin(max(-1.0, min(1.0, n[0])))


def roll_pitch_from_quaternion(w: float, x: float, y: float, z: float) -> tuple[float, float]:
    """Roll and pitch [rad] of the body from its unit orientation quaternion in a
    gravity-aligned world frame (Z-Y-X Euler angles, yaw dropped): R_local_body = Ry(pitch)
    Rx(roll). Floats, for one IMU sample."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(max(-1.0, min(1.0, s)))
    return roll, pitch


def roll_pitch_from_quaternions(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch [rad] of B about L from B's world orientation (w, x, y, z) of any norm:
    (..., 4) -> (...,) x 2 (the simulator's batches).

    With ``R_world_body = Rz(yaw) Ry(pitch) Rx(roll)`` (hexrun's ``R_local_body`` after the
    heading), the bottom row of R is ``(-sin pitch, cos pitch sin roll, cos pitch cos roll)``
    whatever the yaw.
    """
    q = np.asarray(quat, dtype=float)
    if q.shape == (4,):  # the common case, at a fraction of numpy's per-call cost
        w, x, y, z = (float(v) for v in q)
        n2 = w * w + x * x + y * y + z * z
        r20, r21 = 2.0 * (x * z - w * y) / n2, 2.0 * (y * z + w * x) / n2
        r22 = 1.0 - 2.0 * (x * x + y * y) / n2
        return np.float64(math.atan2(r21, r22)), np.float64(math.asin(min(1.0, max(-1.0, -r20))))
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r20 = 2.0 * (x * z - w * y)
    r21 = 2.0 * (y * z + w * x)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    return np.arctan2(r21, r22), np.arcsin(np.clip(-r20, -1.0, 1.0))


def quaternion_from_roll_pitch(roll: float, pitch: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of R = Ry(pitch) Rx(roll) [rad], in floats."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    return (cr * cp, sr * cp, cr * sp, -sr * sp)


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of (w, x, y, z) quaternions (b applied in a's body frame)."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])


def quaternion_from_rotation_vector(v: np.ndarray) -> np.ndarray:
    """Unit quaternion (4,) of the rotation vector ``v`` (3,) [rad]."""
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * v / angle])


def quaternion_about_x(angle: float) -> np.ndarray:
    """(4,) (w, x, y, z) of Rx(angle) [rad]."""
    return np.array([math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0])

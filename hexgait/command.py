"""The body-velocity command the gait engine follows: a planar twist of B (vx, vy [m/s] in
B, yaw rate [rad/s]), the envelope the robot walks in (derived from the recorded cycle unless
the config's ``[walk]`` says otherwise), the rate limit that makes a command change smoothly,
and the planar rigid motions a twist makes."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hexrun.config import GaitConfig, WalkConfig


class Twist(NamedTuple):
    """A planar body twist in B: ``vx``, ``vy`` [m/s], ``wz`` [rad/s] (yaw rate)."""

    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0

    def scaled(self, k: float) -> Twist:
        return Twist(self.vx * k, self.vy * k, self.wz * k)

    def is_zero(self) -> bool:
        return self.vx == 0.0 and self.vy == 0.0 and self.wz == 0.0


def rigid_motion(twist: Twist, dt: float) -> tuple[float, float, float]:
    """(dx, dy, dyaw): where B is after moving ``dt`` [s] at the constant ``twist``, in B's
    starting frame (the exponential of the twist: an arc, exact for any yaw rate)."""
    vx, vy, wz = twist
    a = wz * dt
    if abs(a) < 1e-9:  # sin(a)/a and (1 - cos(a))/a to within rounding
        s, c = 1.0 - a * a / 6.0, a / 2.0
    else:
        s, c = math.sin(a) / a, (1.0 - math.cos(a)) / a
    return (s * vx - c * vy) * dt, (c * vx + s * vy) * dt, a


def apply_motion(motion: tuple[float, float, float], xy: np.ndarray) -> np.ndarray:
    """Points (..., 2) in a frame moved by ``motion`` (dx, dy, dyaw), expressed in the frame
    before the motion: ``R(dyaw) xy + (dx, dy)``."""
    dx, dy, a = motion
    c, s = math.cos(a), math.sin(a)
    x, y = xy[..., 0], xy[..., 1]
    return np.stack([c * x - s * y + dx, s * x + c * y + dy], axis=-1)


def invert_motion(motion: tuple[float, float, float]) -> tuple[float, float, float]:
    """The motion that undoes ``motion``."""
    dx, dy, a = motion
    c, s = math.cos(a), math.sin(a)
    return -(c * dx + s * dy), -(-s * dx + c * dy), -a


@dataclass(frozen=True)
class Envelope:
    """The commands the robot walks: each axis's limit and the rate limits (SI).

    A command inside has ``|n| <= 1`` for the normalised command
    ``n = (vx / forward or backward, vy / sideways, wz / yaw_rate)``: each limit alone is
    reached on its axis (forward, backward, sideways, on the spot), and combined commands lie
    on the ellipsoid between them.

    Attributes:
        forward, backward, sideways: the largest speeds [m/s] (> 0).
        yaw_rate: the largest |yaw rate| [rad/s].
        linear_accel: the largest change of (vx, vy) per second, in norm [m/s^2].
        yaw_accel: the largest change of the yaw rate per second [rad/s^2].
        stance_s: every gait's stance time [s].
    """

    forward: float
    backward: float
    sideways: float
    yaw_rate: float
    linear_accel: float
    yaw_accel: float
    stance_s: float

    @classmethod
    def of(cls, walk: WalkConfig, gait: GaitConfig) -> Envelope:
        """The envelope the config gives, its unset values derived from the recorded
        cycle: speeds 1.5 x (forward, backward) and 1 x (sideways) the cycle's
        ``2 step / period``, rate limits of a limit per period, stance period / 2."""
        speed = 2.0 * gait.step_length / gait.period
        pick = (lambda v, d: d if v is None else v)  # noqa: E731
        return cls(forward=pick(walk.forward_speed, 1.5 * speed),
                   backward=pick(walk.backward_speed, 1.5 * speed),
                   sideways=pick(walk.sideways_speed, speed),
                   yaw_rate=walk.yaw_rate,
                   linear_accel=pick(walk.linear_accel, speed / gait.period),
                   yaw_accel=pick(walk.yaw_accel, walk.yaw_rate / gait.period),
                   stance_s=pick(walk.stance_s, gait.period / 2.0))

    def norm(self, cmd: Twist) -> float:
        """|n|: 1 on the envelope's boundary."""
        fx = self.forward if cmd.vx >= 0 else self.backward
        return math.sqrt((cmd.vx / fx) ** 2 + (cmd.vy / self.sideways) ** 2
                         + (cmd.wz / self.yaw_rate) ** 2)

    def clamp(self, cmd: Twist) -> Twist:
        """``cmd`` scaled onto the envelope when outside it (its direction kept)."""
        n = self.norm(cmd)
        return cmd if n <= 1.0 else cmd.scaled(1.0 / n)

    def corners(self) -> dict[str, Twist]:
        """The envelope's extremes: each limit alone (6) and every pair of axes at
        ``1 / sqrt 2`` of both limits (12), by name."""
        axes = {"forward": Twist(self.forward, 0, 0), "backward": Twist(-self.backward, 0, 0),
                "left": Twist(0, self.sideways, 0), "right": Twist(0, -self.sideways, 0),
                "yaw_left": Twist(0, 0, self.yaw_rate), "yaw_right": Twist(0, 0, -self.yaw_rate)}
        out = dict(axes)
        pairs = (("forward", "backward"), ("left", "right"), ("yaw_left", "yaw_right"))
        k = 1.0 / math.sqrt(2.0)
        for i, a in enumerate(pairs):
            for b in pairs[i + 1:]:
                for na in a:
                    for nb in b:
                        ta, tb = axes[na], axes[nb]
                        out[f"{na}+{nb}"] = Twist(*(k * (u + v) for u, v in zip(ta, tb,
                                                                                 strict=True)))
        return out


def rate_limited(current: Twist, target: Twist, env: Envelope, dt: float) -> Twist:
    """One step of ``dt`` [s] from ``current`` towards ``target`` (clamped to the envelope),
    along the straight line between them in (vx, vy, wz): (vx, vy) moves by at most
    ``linear_accel dt`` in norm and the yaw rate by at most ``yaw_accel dt`` (the envelope is
    convex, so a command inside stays inside)."""
    target = env.clamp(target)
    dv = math.hypot(target.vx - current.vx, target.vy - current.vy)
    dw = abs(target.wz - current.wz)
    k = min(1.0, env.linear_accel * dt / dv if dv > 0 else 1.0,
            env.yaw_accel * dt / dw if dw > 0 else 1.0)
    if k == 1.0:
        return target
    return Twist(*(c + k * (g - c) for c, g in zip(current, target, strict=True)))

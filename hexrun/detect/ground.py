"""The ground plane at run time: L's x-y plane, learnt from the tilt the stance legs explain.

The paper's local frame L is parallel to the ground. The IMU measures B's tilt against
gravity, which is B's tilt about L only on level ground. While the robot walks stably, the
support plane predicted from the joints (:mod:`hexrun.model.support`) says how B sits on the
ground, and the IMU says how B sits in the gravity-aligned heading frame H; together they
give the ground's normal in H. :class:`GroundPlane` follows that normal slowly (a time
constant and a rate limit), so a slope or a tilted IMU mount is learnt while a slip, which
tilts the body in a fraction of a second, still shows as a tilt about L. Details and
parameters: docs/runtime.md ("Ground plane").
"""

from __future__ import annotations

import math

import numpy as np

from hexrun.geometry import (
    roll_pitch_from_unit_normal,
    rotate_vector_to_body,
    rotate_vector_to_local,
)


class GroundPlane:
    """The ground's unit normal in the heading frame H, estimated from stable samples.

    Args:
        enabled: estimate the ground; False keeps L level (the ground normal is H's z).
        time_constant: low-pass time constant of the estimate [s] (> 0).
        rate_limit: largest rate at which the estimate turns [rad/s] (> 0).
        max_tilt: largest tilt of the ground from level the estimate takes [rad].
    """

    def __init__(self, *, enabled: bool = True, time_constant: float = 1.0,
                 rate_limit: float = math.radians(2.0), max_tilt: float = math.radians(15.0)
                 ) -> None:
        self.enabled = bool(enabled)
        self.time_constant = float(time_constant)
        self.rate_limit = float(rate_limit)
        self.max_tilt = float(max_tilt)
        self.normal_in_h: tuple[float, float, float] = (0.0, 0.0, 1.0)
        self.known = not self.enabled  # level ground is known from the start
        self._t = -math.inf
        self.updates = 0

    def reset(self) -> None:
        """Forget the estimate: the next :meth:`learn` sets it from its sample."""
        self.normal_in_h = (0.0, 0.0, 1.0)
        self.known = not self.enabled
        self._t = -math.inf

    def about_ground(self, roll: float, pitch: float) -> tuple[float, float]:
        """B's roll and pitch about L [rad] from the IMU's roll and pitch about H [rad]."""
        if not self.enabled:
            return roll, pitch
        n = rotate_vector_to_body(roll, pitch, self.normal_in_h)  # the ground's up, seen from B
        return roll_pitch_from_unit_normal(n)

    def ground_roll_pitch(self) -> tuple[float, float]:
        """The ground's tilt [rad]: the IMU roll and pitch of a body level on it."""
        x, y, z = self.normal_in_h
        return -math.asin(max(-1.0, min(1.0, y))), math.atan2(x, z)

    def learn(self, t: float, roll: float, pitch: float, facet_normals_in_body: np.ndarray
              ) -> None:
        """One stable sample: the IMU's roll and pitch about H at ``t`` [rad, s] and the
        predicted resting facets' normals in B (m, 3); the facet nearest the current
        estimate is the one the robot stands on."""
        if not self.enabled:
            return
        ref = rotate_vector_to_body(roll, pitch, self.normal_in_h)
        k = int(np.argmax(facet_normals_in_body @ np.asarray(ref)))
        n = facet_normals_in_body[k]
        sample = rotate_vector_to_local(roll, pitch, (float(n[0]), float(n[1]), float(n[2])))
        if not self.known:
            self.normal_in_h, self.known, self._t = self._clamp(sample), True, t
            self.updates += 1
            return
        dt = t - self._t
        if not dt > 0:
            return
        self._t = t
        g = self.normal_in_h
        c = max(-1.0, min(1.0, g[0] * sample[0] + g[1] * sample[1] + g[2] * sample[2]))
        angle = math.acos(c)
        if angle < 1e-12:
            return
        step = min(angle * (1.0 - math.exp(-dt / self.time_constant)), self.rate_limit * dt)
        w = tuple(s - c * gi for s, gi in zip(sample, g, strict=True))
        wn = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
        if not wn > 0.0:  # parallel to the estimate within rounding: nothing to follow
            return
        cs, sn = math.cos(step), math.sin(step) / wn
        self.normal_in_h = self._clamp(tuple(cs * gi + sn * wi for gi, wi in zip(g, w,
                                                                                 strict=True)))
        self.updates += 1

    def _clamp(self, v: tuple[float, ...]) -> tuple[float, float, float]:
        """Unit vector v, its tilt from H's z at most max_tilt."""
        norm = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        x, y, z = v[0] / norm, v[1] / norm, v[2] / norm
        tilt = math.acos(max(-1.0, min(1.0, z)))
        if tilt <= self.max_tilt:
            return x, y, z
        h = math.hypot(x, y)
        s = math.sin(self.max_tilt) / h
        return x * s, y * s, math.cos(self.max_tilt)

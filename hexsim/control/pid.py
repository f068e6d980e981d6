"""The peer baseline: an IMU levelling PID applied through body posing.

This is what a user of an open-source hexapod controller would switch on instead of
hexstab: OpenSHC's "IMU posing" runs a PID on the body's roll and pitch measured by the IMU
and rotates the commanded body pose to keep the body level. It has no slip detection and
no planning; it acts continuously.

The controller here, at the IMU rate (100 Hz):

- error ``e = (roll, pitch)`` measured by the IMU [rad] (target: level);
- posing angles ``c = Kp e + Ki integral(e) dt + Kd de/dt`` [rad], the derivative taken on the
  measurement through a first-order low-pass of time constant ``d_filter_s``;
- anti-windup: ``c`` is clamped to ``+-limit`` per axis, and when an axis saturates its
  integral is set back to the value that puts the output exactly on the limit (so a reversed
  error leaves the limit at once);
- posing: the gait's foot targets in B are rotated about B's origin,
  ``tips' = R_local_body(c_roll, c_pitch) @ tips`` (hexrun's ``Ry(pitch) Rx(roll)``). With
  ``c`` equal to the measured tilt this is exactly the pose that would level the body while the
  feet stay where they are on the ground (``tips_in_local = R tips_in_body``);
- the joint command comes from IK of the posed targets every servo tick, warm-started from
  the previous command; if the posed targets are unreachable the gait's unposed command is
  used for that tick.

Gains (``PidConfig`` defaults: kp 0.5, ki 8 1/s, kd 0) were tuned on plain floor, never on
the slip, by ``bench/pid_tuning.py``: the step response to a 3 deg roll and pitch posing
offset, the lowest IAE with a gain margin of 2 (see ``docs/experiments.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexrun.config.param import check_params, param, params_of, si_unit
from hexrun.errors import ConfigError, KinematicsError
from hexrun.geometry import rotation_local_body
from hexrun.model.kinematics import HexapodModel
from hexsim.units import DEG, S


@dataclass(frozen=True)
class PidConfig:
    """Gains and limits of the levelling PID (the same for roll and pitch; ``[baseline]``).

    Attributes:
        bias: a constant (roll, pitch) posing offset added to the output [rad]: a tilt
            disturbance for step-response tuning (``bench/pid_tuning.py``); 0 otherwise.
    """

    kp: float = param("kp", "proportional gain [rad of posing per rad of tilt]", lo=0, hi=10,
                      default=0.5)
    ki: float = param("ki_per_s", "integral gain", si_unit("1/s"), lo=0, hi=100, default=8.0)
    kd: float = param("kd_s", "derivative gain", S, lo=0, hi=1, default=0.0)
    limit: float = param("limit_deg", "largest posing angle per axis (anti-windup clamp)",
                         DEG, lo=0, lo_open=True, hi=30, default=math.radians(10.0))
    d_filter_s: float = param("d_filter_s", "time constant of the derivative's low-pass "
                              "filter", S, lo=0, hi=1, default=0.05)
    bias: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        check_params("pid", self, PID_PARAMS)
        bias = tuple(float(v) for v in self.bias)
        if len(bias) != 2 or not all(math.isfinite(v) and abs(v) < 0.5 for v in bias):
            raise ConfigError("pid.bias", self.bias, "two angles of magnitude < 0.5 [rad]")
        object.__setattr__(self, "bias", bias)


PID_PARAMS = params_of(PidConfig)
"""The ``[baseline]`` keys."""


class LevellingPid:
    """Roll/pitch PID through body posing (see the module docstring).

    Args:
        model: the robot's kinematics (IK of the posed tips).
        config: gains and limits.
    """

    def __init__(self, model: HexapodModel, config: PidConfig | None = None) -> None:
        self.model = model
        self.config = config or PidConfig()
        self.ik_failures = 0
        self.reset()

    def reset(self) -> None:
        """Forget the integral, the derivative filter and the last reading: no posing."""
        self._integral = np.zeros(2)  # [rad s]
        self._d_filtered = np.zeros(2)  # [rad/s]
        self._last_e: np.ndarray | None = None
        self._last_t = math.nan
        self.correction = np.zeros(2)  # (roll, pitch) posing angles [rad]

    def on_imu(self, t: float, roll: float, pitch: float) -> np.ndarray:
        """Update with one IMU reading at ``t`` [s] (roll, pitch [rad]); the new posing
        angles (2,) [rad]."""
        cfg = self.config
        e = np.array([roll, pitch], dtype=float)
        if not np.all(np.isfinite(e)):
            return self.correction.copy()  # a broken reading changes nothing
        dt = 0.0 if self._last_e is None else max(0.0, t - self._last_t)
        if dt > 0:
            rate = (e - self._last_e) / dt
            a = dt / (cfg.d_filter_s + dt)
            self._d_filtered += a * (rate - self._d_filtered)
        self._integral += e * dt
        rest = cfg.kp * e + cfg.kd * self._d_filtered
        c = rest + cfg.ki * self._integral
        if cfg.ki > 0:  # anti-windup: the integral stops where the output saturates
            over = np.abs(c) > cfg.limit
            edge = (np.sign(c) * cfg.limit - rest) / cfg.ki
            self._integral = np.where(over, edge, self._integral)
            c = rest + cfg.ki * self._integral
        self.correction = np.clip(c, -cfg.limit, cfg.limit)
        self._last_e, self._last_t = e, float(t)
        return self.correction.copy()

    def posed_tips(self, tips_in_body: np.ndarray) -> np.ndarray:
        """The gait's tip targets (L, 3) in B [m] rotated by the posing angles."""
        c = self.correction + np.asarray(self.config.bias)
        R = rotation_local_body(np.array(c[0]), np.array(c[1]))
        return np.asarray(tips_in_body, dtype=float) @ R.T

    def q(self, tips_in_body: np.ndarray, q_guess: np.ndarray,
          q_unposed: np.ndarray) -> np.ndarray:
        """Joint command (nq,) [rad] for the posed targets, IK warm-started at ``q_guess``;
        ``q_unposed`` (the gait's own command) if the posed targets are unreachable."""
        try:
            return self.model.solve_ik(self.posed_tips(tips_in_body), q_guess)
        except KinematicsError:
            self.ik_failures += 1
            return np.array(q_unposed, dtype=float)

"""The robot side of the control loop: what the servos are told at every bus tick.

:class:`GaitExecutor` turns the gait engine and hexrun's decisions into one joint command per
servo tick (35 Hz on the PhantomX). It is pure numpy: the runner feeds it decisions and asks
it for commands; it never sees the simulator.

Modes (``ExecutorMode``):

- ``walk``: the tripod gait; the phase clock advances with time, ``q = gait.q(phase)``.
- ``path``: a ``recover`` decision with a new ``plan_id`` starts a path. The phase clock is
  paused. The path's states are commanded at their times from the moment the path starts
  (linear interpolation between states, sampled at the ticks). The path is a path of
  *measured* configurations (it starts at c_current, the encoders' reading), while the
  servos are compliant: under load a servo sits ``command - measured`` (0.05-0.1 rad on the
  simulated AX-18A) away from its goal, enough to leave a planned stable configuration
  outside M_constr again; Algorithm 2 then plans again from where the robot is (the
  paper's "executing p doesn't result in ... c in M_stable"). By default the executor
  commands the path as given, the paper's ``execute(stablePath)``. With *tracking*
  (``track_gain_per_s > 0``) it closes the position loop the servos leave open: it commands
  ``path + e``, where the offset ``e`` integrates ``path - measured`` at
  ``track_gain_per_s`` and is clamped to ``track_limit_rad`` per joint; ``e`` is kept from
  one path to the next of the same recovery (the load is the same) and dropped on the
  blend back to the gait. A path is *done* once its last state has been commanded for
  ``settle_s`` and, with tracking, every measured joint is within ``settle_tol_rad`` of it
  (or ``settle_max_s`` has passed): :meth:`GaitExecutor.command` reports it once, and the
  runner calls ``Stabiliser.on_path_done``. With ``bumpless`` the offset of a recovery's
  first path starts at ``command - measured``. The measured comparison is in
  docs/experiments.md (section 3).
- ``hold``: ``hold`` and ``fault`` decisions keep the last command (a path being executed
  is abandoned on ``fault`` only).
- ``blend``: a ``resume`` decision blends from the last command to ``gait.q(phase)`` over
  ``blend_s`` with a minimum-jerk profile ``s(u) = 10u^3 - 15u^4 + 6u^5`` (zero velocity and
  acceleration at both ends), with the phase clock still paused; then ``walk`` continues from
  that phase.

Times are seconds on the controller's clock; joint arrays are (nq,) [rad] in hexrun order.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from hexgait.profiles import min_jerk
from hexgait.tripod import TripodGait
from hexrun.config import check_fields
from hexrun.errors import ConfigError, SimulationError
from hexrun.stabiliser import Decision, Kind


class ExecutorMode(enum.StrEnum):
    """What the executor is doing (see the module docstring)."""

    WALK = "walk"
    PATH = "path"
    HOLD = "hold"
    BLEND = "blend"


@dataclass(frozen=True)
class ExecutorConfig:
    """Timing of path execution and of the return to the gait.

    Attributes:
        blend_s: duration of the minimum-jerk blend back to the gait on ``resume`` [s].
        settle_s: how long the last state of a path is commanded at least before the path
            counts as executed [s] (a Dynamixel reports "moving" until it has arrived).
        track_gain_per_s: integral gain of the joint position loop closed around the
            compliant servos during a path [1/s]; 0 (default): no tracking, the path is
            commanded as given.
        track_limit_rad: largest tracking offset per joint [rad] (a leg pressing against
            something never gets more than this extra command).
        settle_tol_rad: a path is executed once every measured joint is this close to its
            last state [rad] (the encoders quantise to 0.005 rad).
        settle_max_s: longest wait for that after the last state [s]; then the path counts
            as executed anyway and the stabiliser judges the state it reached (with
            tracking only; it must then be >= ``settle_s``).
        bumpless: start the offset of a recovery's first path at ``command - measured``.
    """

    blend_s: float = 0.4
    settle_s: float = 0.1
    track_gain_per_s: float = 0.0
    track_limit_rad: float = 0.3
    settle_tol_rad: float = 0.012
    settle_max_s: float = 0.6
    bumpless: bool = False

    def __post_init__(self) -> None:
        seconds = tuple((k, 0 <= getattr(self, k) <= 5, "a value in [0, 5] [s]")
                        for k in ("blend_s", "settle_s", "settle_max_s"))
        angles = tuple((k, 0 < getattr(self, k) <= 1, "a value in (0, 1] [rad]")
                       for k in ("track_limit_rad", "settle_tol_rad"))
        check_fields("executor", self, (
            *seconds,
            ("track_gain_per_s", 0 <= self.track_gain_per_s <= 100, "a value in [0, 100] [1/s]"),
            *angles))
        if self.track_gain_per_s > 0 and self.settle_max_s < self.settle_s:
            raise ConfigError("executor.settle_max_s", self.settle_max_s,
                              f"a value >= settle_s ({self.settle_s}) [s]")


class GaitExecutor:
    """Gait, path execution, hold and blend: one joint command per servo tick.

    Args:
        gait: the tripod gait engine.
        config: blend and settle times.
        phase: gait phase at ``t0`` in [0, 1).
        t0: controller time at which the gait starts [s].
    """

    def __init__(self, gait: TripodGait, config: ExecutorConfig | None = None, *,
                 phase: float = 0.0, t0: float = 0.0) -> None:
        if not (math.isfinite(phase) and 0.0 <= phase < 1.0):
            raise SimulationError(f"the start phase must be in [0, 1), got {phase!r}")
        self.gait = gait
        self.config = config or ExecutorConfig()
        self.mode = ExecutorMode.WALK
        self._phase0 = float(phase)  # phase at _t_walk
        self._t_walk = float(t0)  # when the phase clock (re)started
        self._last: np.ndarray = gait.q(self._phase0)  # (nq,) last command
        self._plan_id = 0
        self._path: np.ndarray | None = None  # (m, nq) to be measured
        self._command: np.ndarray | None = None  # (m, nq) to command (the path, or less sag)
        self._times: np.ndarray | None = None  # (m,) [s] from the path's start
        self._t_path = math.nan  # when the current path started [s]
        self._path_done = False
        self._abandoned = False  # a path stopped by a fault, not yet reported done
        self._report_done = False
        self._blend_from: np.ndarray | None = None
        self._blend_to: np.ndarray | None = None
        self._t_blend = math.nan
        self.paused_s = 0.0  # total time the phase clock has been paused [s]
        self._t_pause = math.nan
        self._t_last = float(t0)
        self._measured: np.ndarray | None = None  # latest encoder reading (nq,)
        self._offset = np.zeros_like(self._last)  # tracking offset e (nq,) [rad]
        self._t_track = math.nan  # time of the last tracking update [s]

    # ------------------------------------------------------------------ decisions
    @property
    def phase(self) -> float:
        """The gait phase at the last command (frozen while not walking; during a blend,
        the phase the gait will resume from)."""
        return self._phase_at(self._t_last) if self.mode is ExecutorMode.WALK else self._phase0

    def on_joints(self, q: np.ndarray) -> None:
        """The latest encoder reading (nq,) [rad] (the robot knows its own servos)."""
        self._measured = np.asarray(q, dtype=float)

    def on_decision(self, d: Decision, t: float) -> None:
        """Act on one stabiliser decision that takes effect at ``t`` [s].

        ``continue`` changes nothing while walking, and ends a hold caused by a fault (the
        sensors are back: blend to the gait at the paused phase); ``recover`` with a new
        ``plan_id`` starts its path at ``t``; ``hold`` keeps the pose; ``fault`` abandons a
        path and holds, and when the same plan comes back (the sensors are back) the path
        is reported done where the servos stopped, as docs/runtime.md asks ("A fault in the
        middle of a path"); ``resume`` starts the blend back to the gait at ``d.phase``.
        """
        if d.kind is Kind.CONTINUE:
            if self.mode is ExecutorMode.HOLD:
                self._start_blend(self._phase0, t)
            return
        if d.kind is Kind.RECOVER:
            if d.plan_id == self._plan_id and self._abandoned:  # the sensors are back
                self._abandoned, self._report_done = False, True
                return
            if d.plan_id != self._plan_id and d.path is not None and d.times is not None:
                self._pause(t)
                self._plan_id = d.plan_id
                self._path = np.asarray(d.path, dtype=float)
                self._command = self._path if d.command is None else \
                    np.asarray(d.command, dtype=float)
                self._times = np.asarray(d.times, dtype=float)
                self._t_path = float(t)
                self._path_done = False
                if (self.config.bumpless and self._measured is not None
                        and not self._offset.any()):
                    self._offset = np.clip(self._last - self._measured,
                                           -self.config.track_limit_rad,
                                           self.config.track_limit_rad)
                self._t_track = float(t)
                self.mode = ExecutorMode.PATH
            return
        if d.kind is Kind.RESUME:
            self._pause(t)
            self._start_blend(0.0 if d.phase is None else float(d.phase) % 1.0, t)
            return
        # HOLD keeps a path that is being executed (the stabiliser re-sends its plan while
        # executing, so a hold only arrives between plans); FAULT stops everything.
        if d.kind is Kind.FAULT or self.mode is not ExecutorMode.PATH:
            if self.mode is ExecutorMode.PATH and not self._path_done:
                self._abandoned = True
            self._pause(t)
            self.mode = ExecutorMode.HOLD

    def command(self, t: float) -> tuple[np.ndarray, bool]:
        """The joint command (nq,) [rad] for the servo tick at ``t`` [s], and whether the
        current path has just been executed (True once per path: call ``on_path_done``)."""
        self._t_last = t
        done, self._report_done = self._report_done, False
        if self.mode is ExecutorMode.WALK:
            self._last = self._walk_q(t)
        elif self.mode is ExecutorMode.PATH:
            assert self._path is not None and self._times is not None
            s = t - self._t_path
            goal = _interpolate(self._path, self._times, s)
            settled = self._track(goal, t)
            self._last = _interpolate(self._command, self._times, s) + self._offset
            after = s - self._times[-1]
            if not self._path_done and after >= self.config.settle_s and (
                    settled or after >= self.config.settle_max_s):
                self._path_done = done = True
        elif self.mode is ExecutorMode.BLEND:
            assert self._blend_from is not None and self._blend_to is not None
            blend = self.config.blend_s
            u = 1.0 if blend <= 0 else (t - self._t_blend) / blend
            if u >= 1.0 - 1e-9:  # the tick that ends the blend (times are float sums)
                u = 1.0
            w = min_jerk(min(1.0, max(0.0, u)))
            self._last = (1.0 - w) * self._blend_from + w * self._blend_to
            if u >= 1.0:
                self._resume_walk(t)
        return self._last.copy(), done

    def _track(self, goal: np.ndarray, t: float) -> bool:
        """Integrate the tracking offset towards ``goal`` (the path's state at ``t``); True
        when the measured joints are within ``settle_tol_rad`` of it (always True without
        tracking or without an encoder reading)."""
        cfg = self.config
        dt = max(0.0, t - self._t_track)
        self._t_track = t  # also without a reading: the gap is never integrated at once
        if cfg.track_gain_per_s <= 0 or self._measured is None:
            return True
        err = goal - self._measured
        self._offset = np.clip(self._offset + (cfg.track_gain_per_s * dt) * err,
                               -cfg.track_limit_rad, cfg.track_limit_rad)
        return bool(np.max(np.abs(err)) <= cfg.settle_tol_rad)

    def _start_blend(self, phase: float, t: float) -> None:
        self._offset = np.zeros_like(self._offset)
        self._blend_from = self._last.copy()
        self._blend_to = self._resume_q(phase)
        self._phase0 = phase
        self._t_blend = float(t)
        self.mode = ExecutorMode.BLEND

    # ------------------------------------------------------------------ the walk
    @property
    def first_command(self) -> np.ndarray:
        """(nq,) [rad] the command before the first tick: where the walk starts."""
        return self._last.copy()

    def walk_tips_in_body(self) -> np.ndarray:
        """(L, 3) [m] the walk's foot-tip targets in B at the last command (what the
        levelling PID poses)."""
        return self.gait.tips_in_body(self.phase)

    def _walk_q(self, t: float) -> np.ndarray:
        """The walk's joints at tick ``t`` [s] (mode walk)."""
        return self.gait.q(self._phase_at(t), self._last)

    def _resume_q(self, phase: float) -> np.ndarray:
        """The joints the blend of a ``resume`` at ``phase`` ends on."""
        return self.gait.q(phase, self._last)

    # ------------------------------------------------------------------ the phase clock
    def _phase_at(self, t: float) -> float:
        return float(self.gait.phase_at(self._phase0 * self.gait.period + (t - self._t_walk)))

    def _pause(self, t: float) -> None:
        if self.mode is ExecutorMode.WALK:
            self._phase0 = self._phase_at(t)
            self._t_pause = float(t)

    def _resume_walk(self, t: float) -> None:
        self.paused_s += t - self._t_pause
        self._t_walk = float(t)
        self.mode = ExecutorMode.WALK


def _interpolate(path: np.ndarray, times: np.ndarray, s: float) -> np.ndarray:
    """The path (m, nq) at time ``s`` [s] from its start: linear between states, clamped."""
    if s <= times[0]:
        return path[0].copy()
    if s >= times[-1]:
        return path[-1].copy()
    j = int(np.searchsorted(times, s, side="right"))  # times[j-1] <= s < times[j]
    a = (s - times[j - 1]) / (times[j] - times[j - 1])
    return (1.0 - a) * path[j - 1] + a * path[j]

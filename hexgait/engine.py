"""A gait engine that walks as a robot's gait generator does: it follows a body-velocity
command (rate-limited within the config's envelope), keeps the stance feet fixed on the
ground while the body moves over them, puts each swing foot down at the foothold that centres
its next stance on its nominal tip, and walks the tripod, ripple or wave gait, switching
between them and stopping while walking (docs/gaits.md). Pure numpy; positions in B are
[m], the world frame W is the ground's (x, y) where the walk started."""

from __future__ import annotations

import enum
import math

import numpy as np

from hexgait.command import (
    Envelope,
    Twist,
    apply_motion,
    invert_motion,
    rate_limited,
    rigid_motion,
)
from hexgait.gaits import GaitPattern, gait_pattern
from hexgait.ik import solve_tips
from hexgait.profiles import bump, min_jerk
from hexrun.config import GaitConfig, WalkConfig
from hexrun.errors import ConfigError
from hexrun.model.robot import Robot

_EPS_S = 1e-9  # events this close in time [s] happen together
_AT_REST_M = 1e-9  # a foot this close to its foothold needs no step to stop [m]
_CANDIDATES = 720  # phases tried when a gait (re)starts


class WalkState(enum.Enum):
    """What the engine is doing."""

    STOPPED = "stopped"  ##< every foot down on its nominal tip; the gait's clock held
    WALKING = "walking"  ##< the legs step on the gait's schedule
    SWITCHING = "switching"  ##< a new gait asked for: no leg lifts off; it starts when none swings
    STOPPING = "stopping"  ##< no command: legs away from their nominal tip step once more


class GaitEngine:
    """One robot walking under a body-velocity command (see the module docstring).

    Args:
        robot: its nominal tips are the centres of the strides; ``q_nominal`` the IK guess.
        walk: the envelope and the gaits (the first is walked first).
        gait: the recorded cycle's table (lift height; the envelope's derived defaults).

    Raises:
        ConfigError: the robot does not fit the gaits, or a gait is unknown.
    """

    def __init__(self, robot: Robot, walk: WalkConfig, gait: GaitConfig) -> None:
        self.robot = robot
        self.envelope = Envelope.of(walk, gait)
        self.lift_height = float(gait.lift_height)
        tips = np.array(robot.tips_nominal_in_body, dtype=float)  # (L, 3)
        self.tips_nominal_in_body = tips
        self.patterns = {name: gait_pattern(name, tips) for name in walk.gaits}
        self.gait: GaitPattern = self.patterns[walk.gaits[0]]
        self.state = WalkState.STOPPED
        self.t = 0.0  # [s]
        self.phase = 0.0  # the gait's global phase [0, 1)
        self.command = Twist()  # the rate-limited command being walked
        self.target = Twist()  # the command asked for
        self._pending: GaitPattern | None = None
        self.pose = (0.0, 0.0, 0.0)  # B in W: x, y [m], yaw [rad]
        n = len(tips)
        self.swinging = np.zeros(n, dtype=bool)  # (L,)
        self.t_lift = np.zeros(n)  # (L,) [s] start of the current swing
        self.t_touch = np.zeros(n)  # (L,) [s] end of the current swing / last touchdown
        self.lift_xy = tips[:, :2].copy()  # (L, 2) in B, where the current swing began
        self.feet_xy_in_world = tips[:, :2].copy()  # (L, 2) stance feet in W
        self.t_touch[:] = -self.envelope.stance_s / 2  # at rest: as if at mid-stance

    # ------------------------------------------------------------------ set-up
    @classmethod
    def walking(cls, robot: Robot, walk: WalkConfig, gait: GaitConfig, command: Twist,
                phase: float = 0.0, gait_name: str | None = None) -> GaitEngine:
        """An engine already walking ``command`` steadily at global ``phase`` of
        ``gait_name`` (default the first gait): every foot where that walk puts it."""
        eng = cls(robot, walk, gait)
        if gait_name is not None:
            eng.gait = eng._pattern(gait_name)
        eng.command = eng.target = eng.envelope.clamp(command)
        eng.state, eng.phase = WalkState.WALKING, float(phase) % 1.0
        P, stance = eng.period(), eng.envelope.stance_s
        nominal_xy = eng.tips_nominal_in_body[:, :2]
        foothold = eng.footholds_in_body()
        psi = eng.gait.leg_phase(eng.phase)  # (L,)
        for i in range(len(psi)):
            if psi[i] < eng.gait.swing_fraction - _EPS_S / P:
                eng.swinging[i] = True
                eng.t_lift[i] = -psi[i] * P
                eng.t_touch[i] = (eng.gait.swing_fraction - psi[i]) * P
                eng.lift_xy[i] = apply_motion(rigid_motion(eng.command, -stance / 2),
                                              nominal_xy[i])
            else:
                tau = (psi[i] - eng.gait.swing_fraction) * P  # time on the ground so far
                eng.t_touch[i] = -tau
                eng.feet_xy_in_world[i] = apply_motion(
                    invert_motion(rigid_motion(eng.command, tau)), foothold[i])
        return eng

    def _pattern(self, name: str) -> GaitPattern:
        if name not in self.patterns:
            raise ConfigError("walk.gaits", name, f"one of the configured gaits "
                              f"({', '.join(self.patterns)})")
        return self.patterns[name]

    # ------------------------------------------------------------------ inputs
    def period(self, pattern: GaitPattern | None = None) -> float:
        """A gait's cycle [s]: the stance time over its duty factor."""
        return self.envelope.stance_s / (pattern or self.gait).duty

    def set_command(self, target: Twist) -> None:
        """The body velocity to walk (clamped to the envelope; reached at the rate limits)."""
        self.target = self.envelope.clamp(Twist(*(float(v) for v in target)))

    def switch_gait(self, name: str) -> None:
        """Walk ``name`` from the next moment no foot is in the air (at once when stopped).

        Raises:
            ConfigError: ``name`` is not a configured gait.
        """
        pattern = self._pattern(name)
        if pattern is self.gait and self._pending is None:
            return
        if self.state is WalkState.STOPPED:
            self.gait = pattern
            return
        self._pending = pattern
        self.state = WalkState.SWITCHING

    # ------------------------------------------------------------------ stepping
    def step(self, dt: float) -> None:
        """Advance ``dt`` [s] >= 0: the command moves towards the target at the rate limits
        and is held over the step; the body moves by its exact planar motion; lift-offs and
        touchdowns happen at their times within the step."""
        if not (math.isfinite(dt) and dt >= 0):
            raise ConfigError("dt", dt, "a finite time step >= 0 [s]")
        self.command = cmd = rate_limited(self.command, self.target, self.envelope, dt)
        if self.state is WalkState.STOPPED and not (self.target.is_zero() and cmd.is_zero()):
            self.state = WalkState.WALKING
            self._start(self.gait)
        elif self.state is WalkState.WALKING and self.target.is_zero():
            self.state = WalkState.STOPPING
        elif self.state is WalkState.STOPPING and not self.target.is_zero():
            self.state = WalkState.WALKING
        remaining = dt
        while remaining > 0 and self.state is not WalkState.STOPPED:
            P = self.period()
            to_touch = np.where(self.swinging, self.t_touch - self.t, np.inf)  # (L,)
            d = np.mod(self.gait.swing_start - self.phase, 1.0)
            d = np.where(d * P < _EPS_S, d + 1.0, d)  # an event at this instant is done
            to_lift = np.where(self.swinging, np.inf, d * P)
            h = min(remaining, float(to_touch.min()), float(to_lift.min()))
            h = max(h, 0.0)
            self._move(cmd, h)
            self.phase = (self.phase + h / P) % 1.0
            remaining -= h
            self._touchdowns(to_touch <= h + _EPS_S)
            if self.state is WalkState.SWITCHING and not self.swinging.any():
                self.state = WalkState.STOPPING if self.target.is_zero() else WalkState.WALKING
                self._start(self._pending or self.gait)
                self._pending = None
            else:
                self._lift_offs(to_lift <= h + _EPS_S)
            self._maybe_stopped()
            if h == 0.0 and remaining > 0 and not (to_touch <= _EPS_S).any() \
                    and not (to_lift <= _EPS_S).any():
                break  # nothing can happen (unreachable: a guard against a stuck loop)
        self.t += remaining  # a stopped robot's time passes too

    def _move(self, cmd: Twist, h: float) -> None:
        m = rigid_motion(cmd, h)
        x, y, yaw = self.pose
        dx, dy = apply_motion((0.0, 0.0, yaw), np.array([m[0], m[1]]))
        self.pose = (x + float(dx), y + float(dy), yaw + m[2])
        self.t += h

    def _touchdowns(self, landing: np.ndarray) -> None:
        landing = landing & self.swinging
        if not landing.any():
            return
        foothold = self.footholds_in_body()
        self.feet_xy_in_world[landing] = apply_motion(self.pose, foothold[landing])
        self.swinging[landing] = False
        self.t_touch[landing] = self.t

    def _lift_offs(self, due: np.ndarray) -> None:
        due = due & ~self.swinging
        if self.state is WalkState.SWITCHING or not due.any():
            return
        if self.state is WalkState.STOPPING and self.command.is_zero():
            due &= self._off_foothold()
        self._lift(due, self.gait.swing_fraction * self.period())

    def _lift(self, legs: np.ndarray, swing_s: np.ndarray | float) -> None:
        if not legs.any():
            return
        self.lift_xy[legs] = self.tips_in_body()[legs, :2]
        self.swinging[legs] = True
        self.t_lift[legs] = self.t
        self.t_touch[legs] = self.t + np.broadcast_to(swing_s, legs.shape)[legs]

    def _off_foothold(self) -> np.ndarray:
        xy = self.tips_in_body()[:, :2]
        return np.linalg.norm(xy - self.footholds_in_body(), axis=1) > _AT_REST_M

    def _maybe_stopped(self) -> None:
        if (self.state is WalkState.STOPPING and self.command.is_zero()
                and not self.swinging.any() and not self._off_foothold().any()):
            self.state = WalkState.STOPPED
            self.t_touch[:] = self.t - self.envelope.stance_s / 2

    def _start(self, pattern: GaitPattern) -> None:
        """Start ``pattern`` now (every foot down): at the phase whose schedule best
        continues each leg's stance; legs it has in the air lift off now and land when it
        says, none with less than half a swing (docs/gaits.md, "Switch and stop")."""
        P, stance = self.period(pattern), self.envelope.stance_s
        swing = pattern.swing_fraction * P
        wanted = np.maximum(stance - (self.t - self.t_touch), 0.0)  # (L,) stance time left
        phases = np.concatenate([np.arange(_CANDIDATES) / _CANDIDATES, pattern.swing_start])
        psi = np.mod(phases[:, None] - pattern.swing_start[None, :], 1.0)  # (K, L)
        psi = np.where((1.0 - psi) * P < _EPS_S, 0.0, psi)
        in_air = psi < pattern.swing_fraction
        left = np.where(in_air, (pattern.swing_fraction - psi) * P, (1.0 - psi) * P)
        cost = np.where(in_air, wanted**2 + (swing - left) ** 2, (left - wanted) ** 2).sum(1)
        # a swing at least half the gait's: at its lift-off instants there always is one
        cost[(in_air & (left < swing / 2 - _EPS_S)).any(1)] = np.inf
        k = int(np.argmin(cost))
        self.gait, self.phase = pattern, float(phases[k] % 1.0)
        self._lift(in_air[k], left[k])

    # ------------------------------------------------------------------ outputs
    def footholds_in_body(self) -> np.ndarray:
        """(L, 2) where each foot lands, in B at its touchdown: the point from which the
        current command carries it through its nominal tip at mid-stance."""
        half = rigid_motion(self.command, self.envelope.stance_s / 2)
        return apply_motion(half, self.tips_nominal_in_body[:, :2])

    def in_stance(self) -> np.ndarray:
        """(L,) True where a foot is on the ground."""
        return ~self.swinging

    def tips_in_body(self) -> np.ndarray:
        """(L, 3) the foot-tip targets in B [m]: stance feet where the ground holds them,
        swing feet on a minimum-jerk path from lift-off to the foothold, lifted by the
        polynomial bump (hexgait.profiles)."""
        tips = self.tips_nominal_in_body.copy()
        tips[:, :2] = apply_motion(invert_motion(self.pose), self.feet_xy_in_world)
        sw = self.swinging
        if sw.any():
            span = self.t_touch[sw] - self.t_lift[sw]
            h = np.clip((self.t - self.t_lift[sw]) / np.where(span > 0, span, 1.0), 0.0, 1.0)
            goal = self.footholds_in_body()[sw]
            tips[sw, :2] = self.lift_xy[sw] + (goal - self.lift_xy[sw]) * min_jerk(h)[:, None]
            tips[sw, 2] += self.lift_height * bump(h)
        return tips

    def tips_in_world(self) -> np.ndarray:
        """(L, 3) the foot tips in W (x, y on the ground plane; z of B's frame)."""
        tips = self.tips_in_body()
        tips[:, :2] = apply_motion(self.pose, tips[:, :2])
        return tips

    def slide(self, leg: int, shift_in_world: np.ndarray) -> None:
        """Move a stance foot along the ground by ``shift_in_world`` (2,) [m]: a slip the
        gait does not command (a swing foot is not on the ground: nothing happens)."""
        if not self.swinging[leg]:
            self.feet_xy_in_world[leg] += np.asarray(shift_in_world, dtype=float)

    def q(self, q_guess: np.ndarray | None = None) -> np.ndarray:
        """(nq,) joint angles [rad] that put the tips on :meth:`tips_in_body` (the IK of
        hexgait.ik from ``q_guess``, default the robot's nominal).

        Raises:
            CycleError: a target is out of reach or needs a joint beyond its limits.
        """
        guess = self.robot.q_nominal if q_guess is None else np.asarray(q_guess, dtype=float)
        cmd = self.command
        return solve_tips(self.robot.model, self.tips_in_body()[None], guess,
                          lambda _: f"t = {self.t:.3f} s ({self.gait.name}, command vx "
                          f"{cmd.vx:.3f} m/s, vy {cmd.vy:.3f} m/s, "
                          f"yaw {math.degrees(cmd.wz):.1f} deg/s)")[0]

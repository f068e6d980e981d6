"""The course the robot walks in ``--scenario course``, and where its feet land on it. The
course is :func:`hexsim.synthetic.walk_streams.course_schedule` (straight, turns both ways while
walking, a stop, turns on the spot both ways, sideways both ways, backwards, 1.5 x speed, speed
changes, a stop; a gait switch every 12 s), repeated to the length asked for. Its *segments* are
the spans between two targets, each named by its command (:func:`command_name`). A
:class:`CoursePlan` is a kinematic run of the gait engine on a part of the course (no physics):
every landing of every leg with its time, its foothold in the simulator's world, the body's
heading and the gait walked, which is where a slip's surface is placed (:mod:`.course_draws`).
The engine's world (where its walk started) is mapped onto the simulator's by the planar rigid
motion that best fits the standing feet of both. The simulated robot does not walk exactly as
the kinematic engine does (its feet and servos give: it covers less ground, and its heading
drifts over the turns), so a course's plans are *measured* as the recorded cycle's footholds
are: the landing times, gaits and headings are the kinematic run's, the footholds and the
standing feet those of a walk of condition ``none`` on the bare ground (``Course.measure``, set
by :func:`hexsim.experiment.run.course.with_course`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from hexgait.command import Envelope, Twist, apply_motion
from hexgait.engine import GaitEngine, WalkState
from hexrun.config import HexstabConfig
from hexrun.errors import ConfigError
from hexrun.model.robot import Robot
from hexsim.control.course_executor import advance
from hexsim.synthetic.walk_streams import Leg, course_schedule, course_seconds

COURSE = "course"
"""The scenario name of the course (``hexcache experiment --scenario course``)."""
COURSE_DT = 1.0 / 35.0
"""The kinematic run's step [s] (a servo tick of the default robot; landings are exact within
a step, the command is held over it as the executor holds it between ticks)."""


class Segment(NamedTuple):
    """One span of the course between two targets: ``name`` (:func:`command_name`), its
    start and end on the course clock [s], the target ``command``, and ``reached`` [s]: when
    the rate limits have brought the walked command to it from the previous target."""

    name: str
    t_start: float
    t_end: float
    command: Twist
    reached: float


def command_name(cmd: Twist, speed: float) -> str:
    """A command's class: stop, turn left/right (walking), spot turn left/right,
    sideways left/right, diagonal, backward, forward, forward fast (over 1.25 x ``speed``,
    the recorded cycle's) or forward slow (under 0.75 x)."""
    tol = 1e-9
    walks = abs(cmd.vx) > tol or abs(cmd.vy) > tol
    if cmd.is_zero():
        return "stop"
    if abs(cmd.wz) > tol:
        side = "left" if cmd.wz > 0 else "right"
        return f"turn {side}" if walks else f"spot turn {side}"
    if abs(cmd.vx) <= tol:
        return "sideways left" if cmd.vy > 0 else "sideways right"
    if abs(cmd.vy) > tol:
        return "diagonal"
    if cmd.vx < 0:
        return "backward"
    if cmd.vx > 1.25 * speed:
        return "forward fast"
    return "forward slow" if cmd.vx < 0.75 * speed else "forward"


class CoursePlan(NamedTuple):
    """Where the feet land on a walk of the course from course time ``t0`` (the robot
    starting from standing there). Leg index i, landing n; padded beyond a leg's landings.

    Attributes:
        robot: the robot. t0: where on the course the walk starts [s].
        times: (L, K) landing times from the walk's start [s] (inf: none).
        footholds: (L, K, 2) where each foot lands [m, the simulator's world] (nan: none).
        heading: (L, K) B's yaw in the simulator's world at the landing [rad].
        gait: (L, K) the gait walked at the landing ("" padding).
        steady: (L, K) the engine walked its gait (not switching, starting or stopping).
        start_xy: (L, 2) the feet when the walk starts [m, the simulator's world].
    """

    robot: Robot
    t0: float
    times: np.ndarray
    footholds: np.ndarray
    heading: np.ndarray
    gait: np.ndarray
    steady: np.ndarray
    start_xy: np.ndarray

    def landing_time(self, leg: str, n: int) -> float:
        """Leg ``leg``'s n-th landing from the walk's start [s] (inf: it has none)."""
        i = self.robot.model.leg_names.index(leg)
        return float(self.times[i, n]) if n < self.times.shape[1] else math.inf


@dataclass(frozen=True, eq=False)
class Course:
    """The course of one experiment (module docstring).

    Attributes:
        config: the robot's config (its ``[walk]`` and ``[gait]``). robot: the robot.
        schedule: targets and gait switches on the course clock [s].
        segments: the spans between targets, in order.
        world: (dx, dy, dyaw) [m, m, rad]: the engine's world in the simulator's.
        measure: turns a kinematic plan into the measured one (module docstring); None:
            the kinematic footholds.
    """

    config: HexstabConfig
    robot: Robot
    schedule: tuple[Leg, ...]
    segments: tuple[Segment, ...]
    world: tuple[float, float, float] = (0.0, 0.0, 0.0)
    measure: Callable[[CoursePlan, float], CoursePlan] | None = None
    _plans: dict[float, tuple[float, CoursePlan]] = field(default_factory=dict, repr=False)

    @property
    def seconds(self) -> float:
        """The course's length [s]."""
        return self.segments[-1].t_end if self.segments else 0.0

    def engine(self) -> GaitEngine:
        """A standing engine of the robot, its first gait the config's first."""
        return GaitEngine(self.robot, self.config.walk, self.config.gait)

    def segment_at(self, t: float) -> int:
        """The index of the segment walked at course time ``t`` [s] (the last past the end)."""
        starts = np.array([s.t_start for s in self.segments])
        return int(max(0, np.searchsorted(starts, t, side="right") - 1))

    def gait_at(self, t: float) -> str:
        """The gait the schedule has asked for by course time ``t`` [s]."""
        asked = [leg.gait for leg in self.schedule if leg.gait is not None and leg.t <= t]
        return asked[-1] if asked else self.config.walk.gaits[0]

    def from_time(self, t0: float) -> tuple[Leg, ...]:
        """The course from course time ``t0`` [s] on, its clock restarted there: the target
        and the gait walked at ``t0`` first."""
        seg = self.segments[self.segment_at(t0)]
        rest = tuple(leg._replace(t=leg.t - t0) for leg in self.schedule if leg.t > t0)
        return (Leg(0.0, seg.command, self.gait_at(t0)), *rest)

    def plan(self, t0: float, seconds: float) -> CoursePlan:
        """The kinematic run of ``seconds`` of the course from ``t0`` (cached per ``t0``;
        a longer run replaces a shorter one)."""
        old = self._plans.get(t0)
        if old is not None and old[0] >= seconds:
            return old[1]
        plan = plan_walk(self.engine(), self.from_time(t0), seconds, self.world, t0)
        if self.measure is not None:
            plan = self.measure(plan, seconds)
        self._plans[t0] = (seconds, plan)
        return plan


def build_course(config: HexstabConfig, robot: Robot, seconds: float,
                 world: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Course:
    """The course repeated until it lasts at least ``seconds`` [s], its engine world at
    ``world`` in the simulator's.

    Raises:
        ConfigError: ``seconds`` is not positive.
    """
    if not (math.isfinite(seconds) and seconds > 0):
        raise ConfigError("experiment.plain_walk_s", seconds, "a course length > 0 [s]")
    env = Envelope.of(config.walk, config.gait)
    repeats = max(1, math.ceil(seconds / course_seconds(env, config.gait)))
    schedule = course_schedule(env, config.gait, config.walk.gaits, repeats)
    speed = 2.0 * config.gait.step_length / config.gait.period
    targets = [leg for leg in schedule if leg.gait is None]
    end = course_seconds(env, config.gait, repeats)
    segments, before = [], Twist()
    for k, leg in enumerate(targets):
        t_end = targets[k + 1].t if k + 1 < len(targets) else end
        segments.append(Segment(command_name(leg.command, speed), leg.t, t_end, leg.command,
                                leg.t + _reach_s(before, leg.command, env)))
        before = leg.command
    return Course(config, robot, schedule, tuple(segments), world)


def _reach_s(a: Twist, b: Twist, env: Envelope) -> float:
    """How long the rate limits take from command ``a`` to ``b`` [s]."""
    dv = math.hypot(b.vx - a.vx, b.vy - a.vy)
    return max(dv / env.linear_accel, abs(b.wz - a.wz) / env.yaw_accel)


def plan_walk(engine: GaitEngine, schedule: tuple[Leg, ...], seconds: float,
              world: tuple[float, float, float], t0: float = 0.0,
              dt: float = COURSE_DT) -> CoursePlan:
    """Walk ``engine`` (standing) through ``schedule`` for ``seconds`` [s] in steps of ``dt``
    and record every landing (:class:`CoursePlan`), mapped by ``world`` into the
    simulator's world."""
    n_legs = len(engine.tips_nominal_in_body)
    due = advance(engine, schedule, 0, 0.0)
    start = apply_motion(world, engine.tips_in_world()[:, :2])
    rows: list[list[tuple[float, np.ndarray, float, str, bool]]] = [[] for _ in range(n_legs)]
    k = 0
    while engine.t < seconds - 1e-12:
        k += 1
        was = engine.swinging.copy()
        due = advance(engine, schedule, due, min(k * dt, seconds))
        steady = engine.state is WalkState.WALKING
        for i in np.nonzero(was & ~engine.swinging)[0]:
            rows[i].append((float(engine.t_touch[i]), engine.feet_xy_in_world[i].copy(),
                            float(engine.pose[2]) + world[2], engine.gait.name, steady))
    width = max((len(r) for r in rows), default=0)
    times = np.full((n_legs, width), np.inf)
    xy = np.full((n_legs, width, 2), np.nan)
    heading = np.zeros((n_legs, width))
    gait = np.full((n_legs, width), "", dtype=object)
    ok = np.zeros((n_legs, width), dtype=bool)
    for i, r in enumerate(rows):
        for n, (t, p, yaw, g, s) in enumerate(r):
            times[i, n], xy[i, n], heading[i, n], gait[i, n], ok[i, n] = t, p, yaw, g, s
    if width:
        xy = apply_motion(world, xy)
    return CoursePlan(engine.robot, t0, times, xy, heading, gait, ok, start)


def planar_fit(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """The planar rigid motion (dx, dy, dyaw) that best maps points ``a`` (n, 2) onto ``b``
    (n, 2) in least squares (:func:`hexgait.command.apply_motion` applies it)."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, v = a - ca, b - cb
    yaw = math.atan2(float(np.sum(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])),
                     float(np.sum(u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1])))
    d = cb - apply_motion((0.0, 0.0, yaw), ca)
    return float(d[0]), float(d[1]), yaw

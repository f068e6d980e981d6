"""Kinematic sensor streams of the gait engine (no physics): joints at 35 Hz and a level IMU at
100 Hz (the rates of :mod:`hexsim.synthetic.sensor_streams`) of a robot following a command
schedule -- one gait straight, each corner of the envelope, random smooth commands within
it, or a course mixing turns, spot turns, sideways, backwards, speed changes, stops and gait
switches -- optionally with a slip: a stance foot of a chosen leg sliding on the ground."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from hexgait.command import Envelope, Twist
from hexgait.engine import GaitEngine
from hexrun.config import GaitConfig, WalkConfig
from hexrun.model.robot import Robot
from hexsim.synthetic.sensor_streams import RATE

LEVEL = (1.0, 0.0, 0.0, 0.0)
"""The IMU's orientation of a level body (w, x, y, z)."""


class Leg(NamedTuple):
    """From ``t`` [s] on, walk ``command`` (the target; the engine rate-limits it), and
    switch to ``gait`` if it names one."""

    t: float
    command: Twist
    gait: str | None = None


class Slip(NamedTuple):
    """A stance foot of ``leg`` (index) sliding on the ground: from the first moment after
    ``t`` [s] the leg is down, at ``speed`` [m/s] along ``direction`` (radians in W: 0 is the
    leg's outward direction at the onset, ``math.pi`` inward) until it has slid ``distance``
    [m] or lifts off."""

    leg: int
    t: float
    speed: float = 0.25
    distance: float = 0.06
    direction: float = 0.0


class Sample(NamedTuple):
    """One sensor sample and the truth behind it.

    Attributes:
        stream: "joints" (``value`` the (nq,) angles [rad]) or "imu" (``value`` the
            quaternion (w, x, y, z)).
        t: [s]. gait: the gait walked. command: the rate-limited command [m/s, rad/s].
        slid: how far the slipping foot has slid so far [m] (0 without a slip).
        slipping: the slip is under way (started, not over).
    """

    stream: str
    t: float
    value: np.ndarray | tuple[float, float, float, float]
    gait: str
    command: Twist
    slid: float
    slipping: bool


def corner_schedule(envelope: Envelope, name: str) -> tuple[Leg, ...]:
    """Walk the envelope's corner ``name`` (:meth:`Envelope.corners`) from the start."""
    return (Leg(0.0, envelope.corners()[name]),)


def straight_schedule(gait: GaitConfig) -> tuple[Leg, ...]:
    """Walk straight ahead at the recorded cycle's speed (2 step / period)."""
    return (Leg(0.0, Twist(2.0 * gait.step_length / gait.period, 0.0, 0.0)),)


def random_schedule(envelope: Envelope, seconds: float, seed: int, *,
                    hold: tuple[float, float] = (2.0, 5.0), stops: float = 0.1
                    ) -> tuple[Leg, ...]:
    """A new target every ``hold`` s (uniform), drawn uniformly from the envelope's ball
    (a stop with probability ``stops``)."""
    rng = np.random.default_rng(seed)
    legs, t = [], 0.0
    while t < seconds:
        if rng.uniform() < stops:
            cmd = Twist()
        else:
            d = rng.normal(size=3)
            n = d / np.linalg.norm(d) * rng.uniform() ** (1 / 3)
            cmd = Twist(n[0] * (envelope.forward if n[0] >= 0 else envelope.backward),
                        n[1] * envelope.sideways, n[2] * envelope.yaw_rate)
        legs.append(Leg(t, cmd))
        t += float(rng.uniform(*hold))
    return tuple(legs)


def course_schedule(envelope: Envelope, gait: GaitConfig, gaits: tuple[str, ...],
                    repeats: int = 1) -> tuple[Leg, ...]:
    """A course: straight, turns both ways while walking, a stop, turns on the spot both
    ways, sideways both ways, backwards, 1.5 x speed, speed changes and a stop, the gait
    switched (in ``gaits``' order) while walking, every 12 s; ``repeats`` times."""
    legs, t = [], 0.0
    for _ in range(repeats):
        for seconds, cmd in _course_parts(envelope, gait):
            legs.append(Leg(t, cmd))
            t += seconds
    for k, ts in enumerate(np.arange(9.0, t, 12.0), start=1):  # the switches, while walking
        legs.append(Leg(float(ts), _command_at(legs, float(ts)), gaits[k % len(gaits)]))
    return tuple(sorted(legs, key=lambda leg: leg.t))


def course_seconds(envelope: Envelope, gait: GaitConfig, repeats: int = 1) -> float:
    """How long :func:`course_schedule` lasts [s] (its last target, a stop, held to the end)."""
    return repeats * sum(seconds for seconds, _ in _course_parts(envelope, gait))


def _course_parts(envelope: Envelope, gait: GaitConfig) -> list[tuple[float, Twist]]:
    """The course's targets, each with how long it is held [s]."""
    v = 2.0 * gait.step_length / gait.period
    e = envelope
    return [(6.0, Twist(v, 0, 0)), (6.0, Twist(0.6 * v, 0, 0.5 * e.yaw_rate)),
            (6.0, Twist(0.6 * v, 0, -0.5 * e.yaw_rate)), (3.0, Twist()),
            (6.0, Twist(0, 0, e.yaw_rate)), (6.0, Twist(0, 0, -e.yaw_rate)),
            (5.0, Twist(0, e.sideways, 0)), (5.0, Twist(0, -e.sideways, 0)),
            (6.0, Twist(-0.8 * e.backward, 0, 0)), (6.0, Twist(e.forward, 0, 0)),
            (4.0, Twist(0.5 * v, 0, 0)), (4.0, Twist(e.forward * 0.8, 0.3 * e.sideways, 0)),
            (3.0, Twist())]


def _command_at(legs: list[Leg], t: float) -> Twist:
    now = [leg for leg in legs if leg.t <= t]
    return now[-1].command if now else Twist()


def walk_stream(robot: Robot, walk: WalkConfig, gait: GaitConfig, schedule: tuple[Leg, ...],
                seconds: float, *, first_gait: str | None = None, slip: Slip | None = None,
                rates: dict[str, float] = RATE) -> Iterator[Sample]:
    """The samples of ``seconds`` of walking ``schedule``, in time order (at equal times the
    IMU first), the joints by IK warm-started from the previous sample.

    Raises:
        ConfigError: a gait of the schedule is not configured.
        CycleError: a foot target is out of the robot's reach.
    """
    eng = GaitEngine(robot, walk, gait)
    if first_gait is not None:
        eng.switch_gait(first_gait)
    legs = sorted(schedule, key=lambda leg: leg.t)
    n_j, n_i = int(seconds * rates["joints"]) + 1, int(seconds * rates["imu"]) + 1
    times = sorted([(k / rates["imu"], 0) for k in range(n_i)]
                   + [(k / rates["joints"], 1) for k in range(n_j)])
    q = robot.q_nominal
    slid, slipping, slip_done, slip_dir = 0.0, False, False, np.zeros(2)
    nxt = 0
    for t, kind in times:
        if t > seconds:
            break
        dt = t - eng.t
        if slipping and dt > 0:
            if not eng.in_stance()[slip.leg]:  # type: ignore[union-attr]
                slipping, slip_done = False, True
            else:
                d = min(slip.speed * dt, slip.distance - slid)  # type: ignore[union-attr]
                eng.slide(slip.leg, d * slip_dir)  # type: ignore[union-attr]
                slid += d
                slipping = slid < slip.distance - 1e-12  # type: ignore[union-attr]
                slip_done = not slipping
        while nxt < len(legs) and legs[nxt].t <= t:
            eng.set_command(legs[nxt].command)
            if legs[nxt].gait is not None:
                eng.switch_gait(legs[nxt].gait)
            nxt += 1
        eng.step(max(dt, 0.0))
        if (slip is not None and not slipping and not slip_done and t >= slip.t
                and eng.in_stance()[slip.leg]):
            slipping = True
            out = eng.tips_in_world()[slip.leg, :2] - np.array(eng.pose[:2])
            a = math.atan2(out[1], out[0]) + slip.direction
            slip_dir = np.array([math.cos(a), math.sin(a)])
        if kind == 0:
            yield Sample("imu", t, LEVEL, eng.gait.name, eng.command, slid, slipping)
        else:
            q = eng.q(q)
            yield Sample("joints", t, q, eng.gait.name, eng.command, slid, slipping)

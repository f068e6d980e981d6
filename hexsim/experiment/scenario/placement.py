"""Where a scenario's event lies for one trial, scaled to the robot from its own footholds. Events
are placed on *measured* footholds: :func:`~hexsim.experiment.run.runner.measure_footholds`
walks the robot once on the scenario's bare ground (no plate, no hole) and records where every
foot lands (:func:`footholds_from_walk`), so the foot meets the event whatever speed the
simulated robot really walks at. Sizes a scenario leaves unset come from :class:`RobotScale`:
the measured stride (one landing to the next of a leg), the reach (hip to nominal tip), the
swing lift, the mass and the height of the centre of mass. The rules (docs/experiments.md,
"The scenario library") keep the leg's previous landing off a plate or hole, leave the foot
room to slide outward, make a hole about as deep as the swing is high and a push a change of
speed in units of the robot's tipping speed."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexgait import TripodGait
from hexrun.model.robot import Robot
from hexsim.experiment.scenario.event import Scenario
from hexsim.experiment.scenario.trial import Trial
from hexsim.world.terrain import Hole, PlateConfig, Terrain

PLATE_LENGTH_STRIDES = 1.55
"""Plate (and patch) length along the walk, in strides: over the landing, under 2 strides so
the previous landing stays off it."""
PLATE_WIDTH_REACHES = 1.1
"""Plate width across the walk, in reaches (room for the foot to slide outward)."""
PLATE_OUTWARD_REACHES = 0.26
"""Plate centre outward of the foothold, in reaches (inner edge 0.29 reach inside it)."""
HOLE_LENGTH_STRIDES, HOLE_WIDTH_REACHES = 1.2, 0.5
"""A hole's edges: the landing foot drops in, the previous and next landings do not."""
HOLE_DEPTH_LIFTS = 0.75
"""A hole's depth, in swing lifts (the foot, reaching down, finds no ground)."""
PUSH_FROUDE = 0.554
"""The push's impulse, as the body's change of lateral speed in units of sqrt(g h), h the
height of the centre of mass above the feet in the nominal stance (impulse = mass x this x
sqrt(g h)): a lower robot tilts more under the same change of speed, and sqrt(g h) is the
speed scale of its tipping over the feet. On the default robot (h 332 mm) 1.0 m/s, chosen on
unstabilised runs so that a push tilts the body about as much as the plate does (peak 7.1 deg
against 8.2 deg; bench/severity.py --events)."""
GRAVITY = 9.81
"""[m/s^2], as the simulated world's."""


class RobotScale(NamedTuple):
    """The robot's sizes the scenarios are scaled by.

    Attributes:
        stride: mean distance between two landings of a leg along the walk [m].
        reach: mean horizontal distance from a hip to its nominal tip [m].
        lift: the gait's swing apex [m]. mass: the robot's mass [kg].
        hips: (L, 2) hip positions in B [m] (x forward, y left).
        com_height: the centre of mass's height above the nominal feet [m].
        foot_radius: the largest foot sphere's radius [m] (0: not measured).
    """

    stride: float
    reach: float
    lift: float
    mass: float
    hips: np.ndarray
    com_height: float
    foot_radius: float = 0.0

    @property
    def push_impulse(self) -> float:
        """The push's impulse when the scenario leaves it out [N s]: :data:`PUSH_FROUDE`."""
        return self.mass * PUSH_FROUDE * math.sqrt(GRAVITY * self.com_height)


class Push(NamedTuple):
    """A push on the body: from ``t_start`` for ``duration`` [s], ``force`` (3,) [N] in the
    world, applied at ``at_in_body`` (3,) [m] of B."""

    t_start: float
    duration: float
    force: np.ndarray
    at_in_body: np.ndarray


class Event(NamedTuple):
    """A trial's event.

    Attributes:
        terrain: the ground (plates, hole, slope).
        legs: the legs whose contact starts the window (plate, ice, hole, slope), first
            the trial's leg.
        push: the push, or None.
        t_expected: when the event should start by the gait's timing, from the walk's
            start [s].
    """

    terrain: Terrain
    legs: tuple[int, ...]
    push: Push | None
    t_expected: float


def robot_scale(robot: Robot, gait: TripodGait, footholds: np.ndarray,
                foot_radius: float = 0.0) -> RobotScale:
    """The sizes of ``robot`` walking ``gait``, with its measured ``footholds`` (L, k, 2)
    and its feet's ``foot_radius`` [m]."""
    frames = robot.model.leg_frames(robot.q_nominal[None])
    hips = frames.p[0, :, 0, :2]  # (L, 2) first joint of each leg
    tips = robot.model.tips_in_body(robot.q_nominal)[:, :2]
    reach = float(np.mean(np.linalg.norm(tips - hips, axis=1)))
    steps = np.diff(footholds[..., 0], axis=1)  # (L, k-1) along the walk
    stride = float(np.mean(steps)) if steps.size else 2 * gait.config.step_length
    com = robot.model.com_in_body(robot.q_nominal).reshape(-1)
    com_height = float(com[2] - np.mean(robot.tips_nominal_in_body[:, 2]))
    return RobotScale(stride, reach, float(gait.config.lift_height),
                      float(robot.model.total_mass), hips, com_height, float(foot_radius))


def footholds_from_walk(times: np.ndarray, tips_xy: np.ndarray, t_land: np.ndarray,
                        settle_s: float = 0.1) -> np.ndarray:
    """Where each foot stood shortly after each landing, from a logged walk.

    Args:
        times: (n,) log times [s].
        tips_xy: (n, L, 2) foot positions in the world [m].
        t_land: (L, k) landing times [s] of each leg.
        settle_s: how long after landing the position is read [s].

    Returns:
        (L, k, 2) footholds [m, world].
    """
    idx = np.searchsorted(times, t_land + settle_s).clip(0, len(times) - 1)  # (L, k)
    legs = np.arange(tips_xy.shape[1])[:, None]
    return tips_xy[idx, legs]


def place_event(scenario: Scenario, trial: Trial, gait: TripodGait, footholds: np.ndarray,
                scale: RobotScale) -> Event:
    """The event of ``trial`` (a trial with a leg) in ``scenario``.

    Args:
        footholds: (L, k, 2) measured footholds on the scenario's bare ground [m, world].
    """
    legs = gait.robot.model.leg_names
    i = legs.index(trial.leg)  # type: ignore[arg-type]
    n = scenario.touchdown if trial.touchdown is None else trial.touchdown
    fh = footholds[:, min(n, footholds.shape[1] - 1)]  # (L, 2)
    side = np.sign(fh[:, 1] - fh[:, 1].mean())  # +1: left of the robot's midline
    t_land = gait.landing_time(trial.leg, n)
    friction = scenario.friction if trial.friction is None else trial.friction
    slope = scenario.terrain_slope
    size = scenario.size
    kind = scenario.kind

    def plate(leg: int, offset: tuple[float, float]) -> PlateConfig:
        edges = size or (PLATE_LENGTH_STRIDES * scale.stride, PLATE_WIDTH_REACHES * scale.reach)
        out = scenario.outward if scenario.outward is not None else \
            PLATE_OUTWARD_REACHES * scale.reach
        xy = fh[leg] + np.asarray(offset) + (0.0, side[leg] * out)
        return PlateConfig((float(xy[0]), float(xy[1])), edges, scenario.thickness, friction)

    if kind in ("plate", "slope"):
        return Event(Terrain((plate(i, trial.offset),), slope=slope), (i,), None, t_land)
    if kind == "ice":
        partner = _partner(gait, i, fh)
        return Event(Terrain((plate(i, trial.offset), plate(partner, trial.offset))),
                     (i, partner), None, t_land)
    if kind == "hole":
        edges = size or (HOLE_LENGTH_STRIDES * scale.stride, HOLE_WIDTH_REACHES * scale.reach)
        depth = scenario.depth if scenario.depth is not None else HOLE_DEPTH_LIFTS * scale.lift
        xy = fh[i] + np.asarray(trial.offset)
        return Event(Terrain(hole=Hole((float(xy[0]), float(xy[1])), edges, depth)), (i,),
                     None, t_land)
    # push: mid-stance of the leg's tripod, towards the leg's side, level with B's origin at
    # the leg's hip along the body
    impulse = scenario.impulse if scenario.impulse is not None else scale.push_impulse
    t0 = t_land + gait.period / 4
    force = np.array([0.0, side[i] * impulse / scenario.push_s, 0.0])
    at = np.array([float(scale.hips[i, 0]), 0.0, 0.0])
    return Event(Terrain(slope=slope), (i,), Push(t0, scenario.push_s, force, at), t0)


def _partner(gait: TripodGait, leg: int, footholds: np.ndarray) -> int:
    """The other leg of ``leg``'s tripod whose foothold is nearest (ice: two feet)."""
    legs = gait.robot.model.leg_names
    tripod = gait.config.tripods[gait.tripod_of(legs[leg])]
    others = [legs.index(name) for name in tripod if legs.index(name) != leg]
    d = [float(np.linalg.norm(footholds[j] - footholds[leg])) for j in others]
    return others[int(np.argmin(d))]


def event_onset(kind: str, plate_contact: bool, tip_z: float, over_hole: bool,
                surface: float, radius: float, t: float, push: Push | None) -> bool:
    """Whether the event has started at tick ``t`` [s], by the kind's onset rule
    (:data:`~hexsim.experiment.scenario.event.ONSETS`).

    Args:
        plate_contact: an event leg touches its plate or patch.
        tip_z: the trial leg's foot centre height above the plane [m].
        over_hole: the trial leg's foot is over the hole. surface: the slab's height [m].
        radius: the foot's radius [m].
    """
    if kind == "push":
        return push is not None and t >= push.t_start
    if kind == "hole":
        return over_hole and tip_z <= surface + radius + 1e-3
    return plate_contact

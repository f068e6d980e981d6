"""Slips on the course: which landings a slip may be placed on, how a trial draws one, and where
its plate (or ice patches) lies (docs/experiments.md, "The course"). A slip *class* is where the
issue wants slips caught: during a walking ``turn``, a ``spot turn``, ``sideways`` walking, and
in the ``ripple`` and ``wave`` gaits. A landing is a candidate of its class when its whole
stance lies in one segment of the course after the rate limits have reached the segment's
command, the engine walks its gait steadily there (no switch, start or stop) and the segment
(or, for a gait class, the gait) is the class's. A slip's run starts, from standing, at the
start of the segment before the slip's (its lead-in), so that the robot walks into the slip's
segment as the course does; the landings are those of the plan of that part
(:class:`~.course.CoursePlan`). Trial k of class c draws from its own generator, key ``(seed,
COURSE_TAG, c, k)`` in the stream (``(..., attempt)`` for a redraw), one candidate uniformly and
then the offset and friction as every scenario's trials do
(:func:`~.draws.offset_and_friction`). The plate lies outward of the foothold along B's lateral
axis at the landing (the side of the leg), its edges axis-aligned in the world (the longer along
the world axis nearer the body's heading); ice adds the patch of the leg whose landing is
nearest in time (a tripod partner in the tripod gait). The placement rule of :mod:`.conflicts`
then cuts it back from, or refuses it for, every foot that would meet it before the intended
landing."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from hexsim.experiment.scenario.conflicts import event_conflicts, fit_event
from hexsim.experiment.scenario.course import Course, CoursePlan
from hexsim.experiment.scenario.draws import (
    Accept,
    Stream,
    offset_and_friction,
    redrawn,
    run_seed,
    stream_rng,
)
from hexsim.experiment.scenario.event import Scenario
from hexsim.experiment.scenario.placement import (
    PLATE_LENGTH_STRIDES,
    PLATE_OUTWARD_REACHES,
    PLATE_WIDTH_REACHES,
    Event,
    RobotScale,
)
from hexsim.experiment.scenario.trial import Trial
from hexsim.world.terrain import PlateConfig, Terrain

SLIP_CLASSES = ("turn", "spot turn", "sideways", "ripple", "wave")
"""Where the course's slips are placed (module docstring)."""
COURSE_EVENTS = ("plate", "ice")
"""The events a course's slips meet."""
COURSE_TAG = 0x636F7572  # "cour": the key word of every course draw after the seed
LEAD_AFTER_S = 3.0  # a slip run's kinematic plan reaches this far past its segment [s]


class Candidate(NamedTuple):
    """A landing a slip of ``cls`` may be placed on: leg ``leg``'s landing ``n`` of the walk
    from course time ``t0`` [s], at course time ``t`` [s], in segment ``segment``, gait
    ``gait``."""

    cls: str
    t0: float
    leg: str
    n: int
    t: float
    segment: int
    gait: str


def in_class(cls: str, segment: str, gait: str) -> bool:
    """Whether a landing in ``segment`` (its name) walking ``gait`` is of slip class ``cls``."""
    if segment == "stop":
        return False
    if cls in ("turn", "spot turn", "sideways"):
        return segment.startswith(f"{cls} ")
    return gait == cls


def lead_start(course: Course, segment: int) -> float:
    """Where a slip run in ``segment`` starts on the course [s]: the segment before's start."""
    return course.segments[max(0, segment - 1)].t_start


def plan_for(course: Course, t0: float) -> CoursePlan:
    """The kinematic plan a slip run from ``t0`` uses: through the segment after the one
    walked at ``t0`` and :data:`LEAD_AFTER_S` more."""
    s = min(course.segment_at(t0) + 1, len(course.segments) - 1)
    return course.plan(t0, min(course.seconds, course.segments[s].t_end + LEAD_AFTER_S) - t0)


def candidates(course: Course, cls: str, legs: tuple[str, ...]) -> list[Candidate]:
    """Every landing of ``legs`` a slip of ``cls`` may be placed on (module docstring)."""
    stance = course.engine().envelope.stance_s
    names = course.robot.model.leg_names
    out = []
    for s, seg in enumerate(course.segments):
        if seg.name == "stop" or (cls in ("turn", "spot turn", "sideways")
                                  and not in_class(cls, seg.name, "")):
            continue
        t0 = lead_start(course, s)
        plan = plan_for(course, t0)
        for leg in legs:
            i = names.index(leg)
            for n in range(plan.times.shape[1]):
                t = t0 + float(plan.times[i, n])
                if (seg.reached <= t and t + stance <= seg.t_end and plan.steady[i, n]
                        and in_class(cls, seg.name, str(plan.gait[i, n]))):
                    out.append(Candidate(cls, t0, leg, n, t, s, str(plan.gait[i, n])))
    return out


def course_trials(stream: Stream, seed: int, course: Course, legs: tuple[str, ...],
                  classes: tuple[str, ...], trials: int, conditions: tuple[str, ...],
                  stride: float, scenarios: tuple[Scenario, ...],
                  accept: dict[str, Accept]) -> list[tuple[str, Trial, Candidate]]:
    """Every slip run of a course protocol: for each event (scenario name), class and trial,
    one slip drawn (module docstring) and redrawn until the event's ``accept`` passes it,
    under every condition; each with its scenario's name and the landing it was drawn on.
    Trial numbers run over events and classes, so labels are unique."""
    out = []
    number = 0
    for scenario in scenarios:
        for ci, cls in enumerate(SLIP_CLASSES):
            if cls not in classes:
                continue
            pool = candidates(course, cls, legs)
            for k in range(trials):
                if not pool:
                    break
                picked: dict[int, Candidate] = {}

                def draw(a: int, ci: int = ci, k: int = k, number: int = number,
                         pool: list[Candidate] = pool, scenario: Scenario = scenario,
                         picked: dict[int, Candidate] = picked) -> Trial:
                    rng = stream_rng(stream, seed, COURSE_TAG, ci, k, *((a,) if a else ()))
                    c = pool[int(rng.integers(len(pool)))]
                    picked[a] = c
                    offset, friction = offset_and_friction(rng, stride, scenario)
                    return Trial(c.leg, conditions[0], trial=number, seed=run_seed(rng),
                                 offset=offset, touchdown=c.n, friction=friction,
                                 course_from_s=c.t0)

                slip = redrawn(draw, accept[scenario.name],
                               f"course {scenario.name} {cls} trial {k}")
                out += [(scenario.name, replace(slip, condition=cond), picked[slip.redraws])
                        for cond in conditions]
                number += 1
    return out


def _side(course: Course, leg: int) -> float:
    """+1 for a leg left of B's x-z plane (its nominal tip), -1 right of it."""
    return 1.0 if course.robot.tips_nominal_in_body[leg][1] >= 0 else -1.0


def _partner(plan: CoursePlan, leg: int, n: int) -> tuple[int, int]:
    """The (leg, landing) whose landing is nearest in time to leg ``leg``'s landing ``n``
    (ties: the nearer foothold): ice's second patch."""
    t, p = plan.times[leg, n], plan.footholds[leg, n]
    best: tuple[float, float, int, int] | None = None
    for j in range(plan.times.shape[0]):
        if j == leg:
            continue
        m = int(np.argmin(np.abs(plan.times[j] - t))) if plan.times.shape[1] else 0
        if not math.isfinite(plan.times[j, m]):
            continue
        key = (round(abs(float(plan.times[j, m] - t)), 9),
               float(np.linalg.norm(plan.footholds[j, m] - p)), j, m)
        best = key if best is None or key < best else best
    assert best is not None
    return best[2], best[3]


def place_course_event(scenario: Scenario, trial: Trial, course: Course,
                       scale: RobotScale) -> tuple[Event, CoursePlan, dict[int, int]]:
    """The event of a course ``trial`` before the placement rule's cut-back, the plan it is
    placed on, and each event leg's intended landing."""
    names = course.robot.model.leg_names
    i = names.index(trial.leg)  # type: ignore[arg-type]
    n = int(trial.touchdown or 0)
    plan = plan_for(course, float(trial.course_from_s or 0.0))
    friction = scenario.friction if trial.friction is None else trial.friction
    along, across = scenario.size or (PLATE_LENGTH_STRIDES * scale.stride,
                                      PLATE_WIDTH_REACHES * scale.reach)
    out = scenario.outward if scenario.outward is not None else \
        PLATE_OUTWARD_REACHES * scale.reach

    def plate(j: int, m: int) -> PlateConfig:
        h = float(plan.heading[j, m])
        lateral = _side(course, j) * np.array([-math.sin(h), math.cos(h)])
        edges = (across, along) if abs(lateral[0]) > abs(lateral[1]) else (along, across)
        xy = plan.footholds[j, m] + np.asarray(trial.offset) + out * lateral
        return PlateConfig((float(xy[0]), float(xy[1])), edges, scenario.thickness, friction)

    t_land = float(plan.times[i, n])
    if scenario.kind == "ice":
        j, m = _partner(plan, i, n)
        return (Event(Terrain((plate(i, n), plate(j, m))), (i, j), None, t_land), plan,
                {i: n, j: m})
    return Event(Terrain((plate(i, n),)), (i,), None, t_land), plan, {i: n}


def course_event(scenario: Scenario, trial: Trial, course: Course, scale: RobotScale
                 ) -> Event:
    """The event of a course ``trial``, cut back by the placement rule (:func:`fit_event`)."""
    event, plan, intended = place_course_event(scenario, trial, course, scale)
    return fit_event(event, trial, int(trial.touchdown or 0), plan, plan.footholds,
                     scale.foot_radius, plan.start_xy, intended)


def course_event_problem(scenario: Scenario, trial: Trial, course: Course,
                         scale: RobotScale) -> str | None:
    """Why a course ``trial``'s event is not a clean test, or None (:func:`event_conflicts`)."""
    _, plan, intended = place_course_event(scenario, trial, course, scale)
    return event_conflicts(course_event(scenario, trial, course, scale), trial,
                           int(trial.touchdown or 0), plan, plan.footholds,
                           scale.foot_radius, plan.start_xy, intended)

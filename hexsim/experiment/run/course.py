"""The course protocol (``hexcache experiment --scenario course``): the robot walks the course
with the gait engine (:class:`~hexsim.control.course_executor.CourseExecutor`); slips meet it
during turns, spot turns, sideways walking and in the ripple and wave gaits
(:mod:`~hexsim.experiment.scenario.course_draws`), on each of the course's events (plate,
ice), each slip under every condition; then one plain walk of the whole course per
stabiliser condition. Runs go to forked processes as every protocol's do
(:func:`~hexsim.experiment.run.protocol.run_trials`)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from hexrun.errors import ConfigError
from hexsim.control.controller import CONDITIONS, STABILISER_CONDITIONS
from hexsim.experiment.run.protocol import MapRuns, Outcome, check_conditions, run_trials
from hexsim.experiment.run.runner import Setup, run_episode
from hexsim.experiment.scenario.course import CoursePlan, build_course, planar_fit
from hexsim.experiment.scenario.course_draws import COURSE_EVENTS, SLIP_CLASSES, course_trials
from hexsim.experiment.scenario.draws import STREAMS, Stream, plain_seed
from hexsim.experiment.scenario.event import Scenario, Timing
from hexsim.experiment.scenario.placement import footholds_from_walk
from hexsim.experiment.scenario.trial import Trial


@dataclass(frozen=True)
class CourseProtocol:
    """Which runs make up a course experiment.

    Attributes:
        legs: the legs slips may be placed on.
        events: the slip events (scenarios of kind plate or ice).
        classes: where slips are placed (of :data:`SLIP_CLASSES`).
        trials: slips per event and class, each under every condition.
        conditions: the conditions run.
        plain_walk: also walk the course without a slip per stabiliser condition, for
            ``timing.plain_walk_s`` (the course repeated to that length).
        jobs: worker processes. timing: the experiment's clock.
        stream, seed: the seed stream and the protocol's seed in it.
    """

    legs: tuple[str, ...]
    events: tuple[Scenario, ...]
    classes: tuple[str, ...] = SLIP_CLASSES
    trials: int = 1
    conditions: tuple[str, ...] = CONDITIONS
    plain_walk: bool = True
    jobs: int = 2
    timing: Timing = field(default_factory=Timing)
    stream: Stream = "reported"
    seed: int = 1

    def __post_init__(self) -> None:
        check_conditions(self.conditions)
        if not self.classes or any(c not in SLIP_CLASSES for c in self.classes):
            raise ConfigError("experiment.course_slips", list(self.classes),
                              f"a non-empty list of {', '.join(SLIP_CLASSES)}")
        if not self.events or any(e.kind not in COURSE_EVENTS for e in self.events):
            raise ConfigError("experiment.course_events", [e.name for e in self.events],
                              f"scenarios of kind {' or '.join(COURSE_EVENTS)}")
        if not (isinstance(self.trials, int) and self.trials >= 1):
            raise ConfigError("experiment.trials", self.trials, "an integer >= 1")
        if self.stream not in STREAMS:
            raise ConfigError("experiment.stream", self.stream, f"one of {', '.join(STREAMS)}")


@dataclass
class CourseResult:
    """A course experiment's runs.

    Attributes:
        protocol: what was run. outcomes: one per run (slips, then plain walks); a slip
            row also names its ``slip_class`` and ``scenario``.
        setup: the setup of the first event (its course: segments, gaits).
        wall_s: wall time of the runs [s].
    """

    protocol: CourseProtocol
    outcomes: list[Outcome]
    setup: Setup
    wall_s: float

    @property
    def slip_rows(self) -> list[dict]:
        return [o.row for o in self.outcomes if o.trial.leg is not None]

    @property
    def plain_rows(self) -> list[dict]:
        return [o.row for o in self.outcomes if o.trial.leg is None]


def with_course(setup: Setup, seconds: float) -> Setup:
    """``setup`` walking the course (repeated to at least ``seconds`` [s]) with the gait
    engine, its world mapped onto the simulator's by the standing feet of both, its plans
    measured (:func:`measured_plan`)."""
    course = build_course(setup.config, setup.robot, seconds)
    engine = course.engine()
    sim = setup.build_sim()
    sim.reset(engine.q())
    world = planar_fit(engine.tips_in_world()[:, :2], sim.tips_in_world()[:, :2])
    kinematic = replace(setup, course=replace(course, world=world, _plans={}))
    return replace(setup, course=replace(course, world=world, _plans={},
                                         measure=partial(measured_plan, kinematic)))


def measured_plan(setup: Setup, plan: CoursePlan, seconds: float) -> CoursePlan:
    """``plan`` (a kinematic run of the course from its ``t0``) with the footholds and the
    standing feet where the simulated robot puts them: one walk of condition ``none`` (seed
    0) on the scenario's bare ground from ``t0``, each foothold the foot's position 0.1 s
    after its landing time (:func:`footholds_from_walk`; a landing past the walk: nan)."""
    ep = run_episode(setup, Trial(None, "none", seed=0, course_from_s=plan.t0),
                     duration_s=seconds + 0.2)
    start = ep.tips_xy[min(int(np.searchsorted(ep.tick_t, ep.t_walk)), len(ep.tick_t) - 1)]
    t_land = ep.t_walk + np.where(np.isfinite(plan.times), plan.times, 0.0)
    footholds = footholds_from_walk(ep.tick_t, ep.tips_xy, t_land)
    footholds[~np.isfinite(plan.times)] = np.nan
    return plan._replace(footholds=footholds, start_xy=np.asarray(start))


def course_setups(base: Setup, protocol: CourseProtocol) -> list[Setup]:
    """One setup per event, all walking one course (measured once: the same bare ground)
    repeated to the plain walk's length, with the protocol's timing."""
    walking = replace(base, scenario=protocol.events[0], timing=protocol.timing)
    if walking.footholds is None or walking.scale is None or walking.bare != base.bare:
        walking = walking.with_footholds()  # the robot's sizes, on this ground
    walking = with_course(walking, protocol.timing.plain_walk_s)
    return [replace(walking, scenario=e) for e in protocol.events]


def run_course_protocol(base: Setup, protocol: CourseProtocol, *,
                        progress: Callable[[int, int, Outcome], None] | None = None,
                        map_runs: MapRuns | None = None) -> CourseResult:
    """Draw the slips (on the placement rule of each event), run every run, and return the
    outcomes with each slip's class and event in its row.

    Raises:
        ConfigError: a leg is not the robot's, or a stabiliser condition without a cache.
        SimulationError: a run failed, or no placement keeps a slip to its own foot.
    """
    legs = base.robot.model.leg_names
    if not protocol.legs or any(leg not in legs for leg in protocol.legs):
        raise ConfigError("experiment.legs", list(protocol.legs),
                          f"a non-empty list of {', '.join(legs)}")
    if base.cache is None and any(c in STABILISER_CONDITIONS for c in protocol.conditions):
        raise ConfigError("experiment.artefact", None,
                          "a cache artefact for the conditions orientation, tips, both")
    setups = course_setups(base, protocol)
    index = {s.scenario.name: k for k, s in enumerate(setups)}
    assert setups[0].course is not None and setups[0].scale is not None
    drawn = course_trials(protocol.stream, protocol.seed, setups[0].course, protocol.legs,
                          protocol.classes, protocol.trials, protocol.conditions,
                          setups[0].scale.stride, protocol.events,
                          {s.scenario.name: s.placement_problem for s in setups})
    runs = [(index[name], trial) for name, trial, _ in drawn]
    if protocol.plain_walk:
        seed = plain_seed(protocol.stream, protocol.seed)
        runs += [(0, Trial(None, c, seed=seed)) for c in protocol.conditions
                 if c in STABILISER_CONDITIONS]
    t0 = time.perf_counter()
    outcomes, _ = run_trials(setups, runs, protocol.jobs, progress=progress,
                             map_runs=map_runs)
    for out, (name, _, cand) in zip(outcomes, drawn, strict=False):
        out.row.update({"scenario": name, "slip_class": cand.cls})
    return CourseResult(protocol, outcomes, setups[0], time.perf_counter() - t0)

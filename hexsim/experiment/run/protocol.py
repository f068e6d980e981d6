"""The experiment protocol of the paper (section 3.5), run in parallel processes: for each
chosen leg, trial and condition one slip run, then one plain-floor walk per stabiliser
condition (false detections), spread over forked workers (one fresh process per run, so OMPL
is seeded per run as hexrun expects). Each run returns its row and traces
(:mod:`hexsim.experiment.run.rows`)."""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.config import HexstabConfig, load_config
from hexrun.errors import ConfigError, HexstabError, SimulationError
from hexrun.model.robot import Robot, build_robot
from hexsim.control.controller import CONDITIONS, STABILISER_CONDITIONS
from hexsim.control.executor import ExecutorConfig
from hexsim.experiment.run.course_rows import course_columns
from hexsim.experiment.run.rows import plain_row, slip_row, traces_of
from hexsim.experiment.run.runner import Setup, run_episode
from hexsim.experiment.scenario.draws import (
    STREAMS,
    Accept,
    Stream,
    plain_seed,
    protocol_trials,
)
from hexsim.experiment.scenario.event import Scenario, Timing
from hexsim.experiment.scenario.legs import leg_positions
from hexsim.experiment.scenario.trial import Trial
from hexsim.experiment.settings import world_from_config

FRAME_CONDITIONS = ("none", "both")
"""The conditions whose trial-0 run of the protocol's first leg records frames for rendering."""


def check_conditions(conditions: tuple[str, ...]) -> None:
    """A protocol's conditions: a non-empty list of :data:`CONDITIONS` (ConfigError)."""
    bad = [c for c in conditions if c not in CONDITIONS]
    if bad or not conditions:
        raise ConfigError("experiment.conditions", list(conditions),
                          f"a non-empty list of {', '.join(CONDITIONS)}")


@dataclass(frozen=True)
class Protocol:
    """Which runs make up an experiment.

    Attributes:
        legs: slipping legs, in table order.
        trials: trials per leg and condition: each a slip of its own, drawn from
            ``stream`` (:mod:`~hexsim.experiment.scenario.draws`).
        conditions: conditions (subset of :data:`~hexsim.control.controller.CONDITIONS`).
        plain_walk: also walk on plain floor per stabiliser condition (false detections).
        jobs: worker processes.
        scenario: the event. timing: the experiment's clock.
        stream: ``reported`` for results, ``tuning`` for choosing parameters.
        seed: the protocol's seed within its stream.
    """

    legs: tuple[str, ...]
    trials: int = 3
    conditions: tuple[str, ...] = CONDITIONS
    plain_walk: bool = True
    jobs: int = 2
    scenario: Scenario = field(default_factory=Scenario)
    timing: Timing = field(default_factory=Timing)
    stream: Stream = "reported"
    seed: int = 1

    def __post_init__(self) -> None:
        check_conditions(self.conditions)
        if not (isinstance(self.trials, int) and self.trials >= 1):
            raise ConfigError("experiment.trials", self.trials, "an integer >= 1")
        if not (isinstance(self.jobs, int) and self.jobs >= 1):
            raise ConfigError("experiment.jobs", self.jobs, "an integer >= 1")
        if self.stream not in STREAMS:
            raise ConfigError("experiment.stream", self.stream, f"one of {', '.join(STREAMS)}")
        if not (isinstance(self.seed, int) and 0 <= self.seed < 2**31):
            raise ConfigError("experiment.seed", self.seed, "an integer in [0, 2^31)")

    def runs(self, stride: float, all_legs: Sequence[str] | None = None,
             accept: Accept | None = None) -> list[Trial]:
        """Every run: slip runs (leg-major; trial k of a leg is the same slip under every
        condition, drawn for a robot whose landings are ``stride`` [m] apart and whose legs,
        in order, are ``all_legs`` (default: this protocol's), drawn again until ``accept``
        passes it), then the plain-floor walks. The first leg's first trial records frames
        under :data:`FRAME_CONDITIONS`."""
        out = [replace(t, record_frames=(t.leg == self.legs[0] and t.trial == 0
                                         and t.condition in FRAME_CONDITIONS))
               for t in protocol_trials(self.stream, self.seed, self.legs,
                                        all_legs or self.legs, self.trials, self.conditions,
                                        stride, self.scenario, accept)]
        if self.plain_walk:
            seed = plain_seed(self.stream, self.seed)
            out += [Trial(None, cond, seed=seed) for cond in self.conditions
                    if cond in STABILISER_CONDITIONS]
        return out


@dataclass
class Outcome:
    """What one run returns to the parent: its CSV row and its traces."""

    trial: Trial
    row: dict[str, Any]
    traces: dict[str, np.ndarray]


@dataclass
class ExperimentResult:
    """Everything an experiment produced.

    Attributes:
        protocol: what was run. outcomes: one per run, in :meth:`Protocol.runs` order.
        footholds: (L, k, 2) measured plain-floor footholds [m, world].
        wall_s: total wall time [s]. leg_names: the robot's legs.
        frames: {trial label: (n, nqpos) qpos frames} for the rendered runs.
        leg_positions: {leg: the paper's leg position} when the robot's legs map onto the
            paper's (:func:`~hexsim.experiment.scenario.legs.leg_positions`), else {}.
    """

    protocol: Protocol
    outcomes: list[Outcome]
    footholds: np.ndarray
    wall_s: float
    leg_names: tuple[str, ...]
    frames: dict[str, np.ndarray] = field(default_factory=dict)
    leg_positions: dict[str, str] = field(default_factory=dict)

    @property
    def paper(self) -> bool:
        """Show the paper's numbers beside ours: the config says this is the paper's robot
        (``[experiment] paper_tables``) and its legs have the paper's positions."""
        return bool(self.leg_positions) and self.protocol.timing.paper_tables

    @property
    def slip_rows(self) -> list[dict[str, Any]]:
        """CSV rows of the slip runs."""
        return [o.row for o in self.outcomes if o.trial.leg is not None]

    @property
    def plain_rows(self) -> list[dict[str, Any]]:
        """CSV rows of the plain-floor walks."""
        return [o.row for o in self.outcomes if o.trial.leg is None]


# --------------------------------------------------------------------------- parallel runs
RunResult = tuple[int, Outcome | str, np.ndarray | None]
"""(index of the run, its outcome or the error's message, its recorded frames or None)."""
MapRuns = Callable[[list[Setup], list[tuple[int, Trial]], list[int]], Iterator[RunResult]]
"""Runs ``order`` (indices into ``runs``, (index into the setups, trial) pairs) elsewhere,
e.g. on a cluster, each in a fresh process (:func:`run_one`), yielding :data:`RunResult` as
they finish."""

_JOB: dict[str, Any] = {}  # set in the parent before forking; read by the workers


def run_one(setup: Setup, trial: Trial, bags: tuple[Path, str] | None = None
            ) -> tuple[Outcome | str, np.ndarray | None]:
    """One run, in a fresh process (OMPL is seeded per run): its outcome, or the error's
    message naming the run; and its recorded frames (None unless it records them). With
    ``bags`` = (folder, format), its sensor streams are also written as a bag there."""
    try:
        ep = run_episode(setup, trial, record_streams=bags is not None)
        if bags is not None:
            from hexsim.io.bag import bag_name, write_run_bag
            stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in trial.label)
            write_run_bag(bags[0] / bag_name(stem, bags[1]), bags[1], ep.streams or [],
                          setup.robot.model.joint_names)
        row = slip_row(setup, ep) if trial.leg is not None else plain_row(ep)
        if setup.course is not None:
            row.update(course_columns(setup, ep))
        return Outcome(trial, row, traces_of(ep)), ep.frames
    except HexstabError as exc:  # reported in the parent, with the run's name
        return f"{trial.label}: {exc}", None


def _work(index: int) -> RunResult:
    which, trial = _JOB["runs"][index]
    return (index, *run_one(_JOB["setups"][which], trial, _JOB.get("bags")))


def _local_runs(setups: list[Setup], runs: list[tuple[int, Trial]], order: list[int],
                jobs: int, bags: tuple[Path, str] | None) -> Iterator[RunResult]:
    _JOB.update(setups=setups, runs=runs, bags=bags)
    try:
        with mp.get_context("fork").Pool(processes=jobs, maxtasksperchild=1) as pool:
            yield from pool.imap_unordered(_work, order)
    finally:
        _JOB.clear()


def make_setup(config_path: str | Path, artefact_path: str | Path | None,
               scenario: Scenario | None = None, timing: Timing | None = None) -> Setup:
    """Load the config (with its world: physics, sensors, timing, baseline), the robot and
    (if given) the artefact; measure the footholds on the scenario's bare ground.

    Args:
        scenario, timing: override the config's (default: its ``plate`` scenario and its
            ``[experiment]`` timing).
    """
    config = load_config(config_path)
    cache = load(artefact_path) if artefact_path is not None else None
    return setup_for(config, build_robot(config), cache, scenario=scenario,
                     timing=timing).with_footholds()


def setup_for(config: HexstabConfig, robot: Robot, cache: StableCache | None, *,
              scenario: Scenario | None = None, timing: Timing | None = None) -> Setup:
    """The setup of ``config``'s world (its physics, sensors, timing and baseline; the
    executor blends back to the gait in the runtime's ``resume_blend_s``), without
    footholds (:meth:`Setup.with_footholds` measures them).

    Args:
        scenario, timing: override the config's (default: its ``plate`` scenario and its
            ``[experiment]`` timing).
    """
    world = world_from_config(config)
    return Setup(config, robot, cache, scenario=scenario or world.scenario("plate"),
                 timing=timing or world.timing, sim=world.sim, sensors=world.sensors,
                 pid=world.baseline,
                 executor=ExecutorConfig(blend_s=config.runtime.resume_blend))


def run_protocol(setup: Setup, protocol: Protocol, *,
                 progress: Callable[[int, int, Outcome], None] | None = None,
                 bags: tuple[Path, str] | None = None,
                 map_runs: MapRuns | None = None) -> ExperimentResult:
    """Run every run of ``protocol`` on ``jobs`` forked processes, or through ``map_runs``
    (hexcache's Dask executor: ``hexcache experiment --scheduler``).

    ``bags`` = (folder, format): also write each run's sensor streams as a bag there
    (:mod:`hexsim.io.bag`), named after the run (local runs only).

    Raises:
        ConfigError: a leg is not the robot's, or a stabiliser condition without a cache.
        SimulationError: a run failed (the message names it).
    """
    legs = setup.robot.model.leg_names
    bad = [leg for leg in protocol.legs if leg not in legs]
    if bad or not protocol.legs:
        raise ConfigError("experiment.legs", list(protocol.legs),
                          f"a non-empty list of {', '.join(legs)}")
    if setup.cache is None and any(c in STABILISER_CONDITIONS for c in protocol.conditions):
        raise ConfigError("experiment.artefact", None,
                          "a cache artefact for the conditions orientation, tips, both")
    if setup.scenario != protocol.scenario or setup.footholds is None:
        bare = setup.bare
        setup = replace(setup, scenario=protocol.scenario)
        if setup.bare != bare or setup.footholds is None:  # another ground: measure again
            setup = setup.with_footholds()
    setup = replace(setup, timing=protocol.timing)
    if setup.scale is None:  # footholds given without the robot's sizes
        setup = setup.with_footholds()
    runs = protocol.runs(setup.scale.stride, legs,  # type: ignore[union-attr]
                         accept=setup.placement_problem)
    t0 = time.perf_counter()
    outcomes, frames = run_trials([setup], [(0, r) for r in runs], protocol.jobs,
                                  progress=progress, bags=bags, map_runs=map_runs)
    return ExperimentResult(protocol, outcomes, np.asarray(setup.footholds),
                            time.perf_counter() - t0, legs, frames, leg_positions(setup.robot))


def run_trials(setups: list[Setup], runs: list[tuple[int, Trial]], jobs: int, *,
               progress: Callable[[int, int, Outcome], None] | None = None,
               bags: tuple[Path, str] | None = None, map_runs: MapRuns | None = None
               ) -> tuple[list[Outcome], dict[str, np.ndarray]]:
    """Run ``runs`` ((index into ``setups``, trial) pairs) on ``jobs`` forked processes, one
    fresh process per run, or through ``map_runs`` (a cluster); the outcomes in ``runs``
    order and the recorded frames by label.

    Raises:
        ConfigError: bags asked of runs on a cluster.
        SimulationError: a run failed (the message names it).
    """
    if bags is not None and map_runs is not None:
        raise ConfigError("--bag", bags[1], "bags from local runs only (not with --scheduler)")
    outcomes: list[Outcome | None] = [None] * len(runs)
    frames: dict[str, np.ndarray] = {}
    jobs = max(1, min(jobs, len(runs), os.cpu_count() or 1))
    # longest runs (plain-floor walks) first, so they do not finish last
    order = sorted(range(len(runs)), key=lambda i: runs[i][1].leg is not None)
    stream = (map_runs(setups, runs, order) if map_runs is not None
              else _local_runs(setups, runs, order, jobs, bags))
    with contextlib.closing(stream):  # type: ignore[type-var]
        for done, (i, out, fr) in enumerate(stream, 1):
            if isinstance(out, str):
                raise SimulationError(f"run {out}")
            outcomes[i] = out
            if fr is not None:
                frames[out.trial.label] = fr
            if progress is not None:
                progress(done, len(runs), out)
    return [o for o in outcomes if o is not None], frames

"""One closed-loop episode: the simulated robot, its sensor streams and the controller under test.

Timeline of an episode (times on the simulation clock, which restarts after settling):

1. the robot settles under its servos at ``gait.q(0)`` (``Sim.reset``; on a course the gait
   engine's standing pose), then stands for ``Timing.stand_s`` while the controller already
   receives the sensor streams;
2. it walks straight with the tripod gait (:class:`~hexsim.control.executor.GaitExecutor`),
   or on a course the gait engine under the course's commands
   (:class:`~hexsim.control.course_executor.CourseExecutor`);
3. a run with an event ends ``window_s + tail_s`` after the event's onset (the scenario's
   rule: first contact with the plate, the foot reaching into the hole, the push; or when
   the gait says it should have happened, on a course plus the time the walk paused),
   extended by up to ``max_recovery_s`` while a recovery is still going on; a plain-floor
   walk ends after ``plain_walk_s``; any run ends at a topple.

The control loop runs at the servo bus ticks (the joint rate, 35 Hz on the PhantomX). Between
ticks, every sensor sample is handed to the controller in arrival order. What the controller
gets depends on the condition:

- ``none``: nothing (the gait runs open loop);
- ``orientation``, ``tips``, ``both``: hexrun's :class:`~hexrun.stabiliser.Stabiliser` in that
  mode gets the joint samples (``on_joints``) and the IMU quaternions (``on_imu``), and its
  decisions drive the executor; it never sees the simulator's state;
- ``pid``: :class:`~hexsim.control.pid.LevellingPid` gets the IMU's roll and pitch and poses
  the gait's foot targets; ``both+pid``: both, the PID only while the gait walks.

Computing takes time on a robot: each stabiliser call is timed and its decision takes
effect at the first servo tick after the call has finished (:mod:`hexsim.control.controller`),
so a 300 ms planning attempt really lets the robot slip for 300 ms.

Recorded for the metrics, from the simulator (never given to the controller): B's true
roll and pitch about the ground at every IMU instant (100 Hz), topples, the event leg's
foot position and whether it is on its plate (or in the hole) at every tick.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from hexgait.tripod import TripodGait
from hexrun.artefact.cache import StableCache
from hexrun.config import HexstabConfig
from hexrun.errors import ConfigError
from hexrun.model.robot import Robot
from hexsim.control.controller import Controller, Recovery
from hexsim.control.course_executor import CourseExecutor
from hexsim.control.executor import ExecutorConfig, ExecutorMode, GaitExecutor
from hexsim.control.pid import PidConfig
from hexsim.experiment.scenario.conflicts import event_conflicts, fit_event
from hexsim.experiment.scenario.course import Course
from hexsim.experiment.scenario.course_draws import course_event, course_event_problem
from hexsim.experiment.scenario.event import Scenario, Timing
from hexsim.experiment.scenario.placement import (
    Event,
    RobotScale,
    event_onset,
    footholds_from_walk,
    place_event,
    robot_scale,
)
from hexsim.experiment.scenario.trial import Trial
from hexsim.world.config import SimConfig
from hexsim.world.model import build_sim
from hexsim.world.sensors import SensorConfig, SensorStreams
from hexsim.world.sim import Sim
from hexsim.world.terrain import Terrain

MODE_CODES = {m: i for i, m in enumerate(ExecutorMode)}
"""Executor mode -> integer code in :attr:`Episode.tick_mode` (walk 0, path 1, hold 2, blend 3)."""


@dataclass(frozen=True, eq=False)
class Setup:
    """What every episode of one scenario shares (built once per process).

    Attributes:
        config: the hexstab config (robot, gait, runtime parameters).
        robot: the robot built from it.
        cache: the stable-configuration artefact (None when no stabiliser condition runs).
        scenario: the event. timing: the experiment's clock.
        sim: the simulated world's physics (its terrain is set per trial).
        sensors: the sensor streams (their seed and noise scale are set per trial).
        pid: the baseline's gains.
        executor: blend and settle times.
        footholds: (L, k, 2) measured footholds on the scenario's bare ground [m, world],
            or None. scale: the robot's sizes (with the footholds). start_xy: (L, 2) where
            the feet stand when the walk starts [m, world] (with the footholds).
        course: the course walked (``--scenario course``;
            :func:`hexsim.experiment.run.course.with_course`), or None: the recorded cycle,
            straight ahead.
    """

    config: HexstabConfig
    robot: Robot
    cache: StableCache | None
    scenario: Scenario = field(default_factory=Scenario)
    timing: Timing = field(default_factory=Timing)
    sim: SimConfig = field(default_factory=SimConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    pid: PidConfig = field(default_factory=PidConfig)
    executor: ExecutorConfig = field(default_factory=ExecutorConfig)
    footholds: np.ndarray | None = None
    scale: RobotScale | None = None
    start_xy: np.ndarray | None = None
    course: Course | None = None

    def __post_init__(self) -> None:
        """Refuse a cache built for another robot (its joint names) or another gait: the
        stabiliser would compare the walk with a cycle the robot does not walk (its list,
        and the phase it resumes at, would be wrong). Checked for the gait: the period and
        the cycle's first configuration."""
        if self.cache is None:
            return
        if tuple(self.cache.joint_names) != tuple(self.robot.model.joint_names):
            raise ConfigError("experiment.artefact", str(self.cache.path),
                              "an artefact built for this config's robot")
        gait = self.gait
        period = self.cache.cycle_period
        if period is not None and not math.isclose(period, gait.period, rel_tol=1e-9):
            raise ConfigError("gait.period_s", gait.period,
                              f"the artefact's cycle period ({period:.12g} s): rebuild the "
                              f"cache from this config ({self.cache.path})")
        gap = float(np.max(np.abs(self.cache.cycle_q[0] - gait.q(0.0))))
        if gap > 1e-6:
            raise ConfigError("gait", self.config.source,
                              f"the gait the artefact was built for (its cycle starts "
                              f"{gap:.3g} rad away): rebuild the cache from this config "
                              f"({self.cache.path})")

    def with_footholds(self, landings: int | None = None) -> Setup:
        """This setup with the footholds measured on the scenario's bare ground
        (:func:`measure_footholds`, ``landings`` per leg) and the robot's sizes: what runs
        with an event need."""
        footholds, start = walk_footholds(self, landings)
        radius = float(np.max(self.build_sim().foot_radius))
        return replace(self, footholds=footholds, start_xy=start,
                       scale=robot_scale(self.robot, self.gait, footholds, radius))

    @property
    def gait(self) -> TripodGait:
        """The config's tripod gait."""
        return TripodGait(self.robot, self.config.gait)

    @property
    def bare(self) -> Terrain:
        """The scenario's ground without its event (the slope, if any)."""
        return Terrain(slope=self.scenario.terrain_slope)

    def build_sim(self, terrain: Terrain | None = None) -> Sim:
        """The world on ``terrain`` (default: the scenario's bare ground), compiled and reset
        to the nominal stance.

        Raises:
            SimulationError: the model cannot be built.
        """
        return build_sim(self.config, replace(self.sim, terrain=terrain or self.bare),
                         robot=self.robot)

    def event_for(self, trial: Trial) -> Event:
        """The event of ``trial``: bare ground for a plain-floor walk, else placed on the
        leg's measured foothold (:func:`~hexsim.experiment.scenario.placement.place_event`)
        and cut back from the feet that would meet it first
        (:func:`~hexsim.experiment.scenario.conflicts.fit_event`)."""
        if trial.leg is None:
            return Event(self.bare, (), None, math.nan)
        if self.footholds is None or self.scale is None:
            raise ValueError("Setup.footholds is needed for runs with an event "
                             "(Setup.with_footholds)")
        if self.course is not None:
            return course_event(self.scenario, trial, self.course, self.scale)
        n = self.scenario.touchdown if trial.touchdown is None else trial.touchdown
        return fit_event(place_event(self.scenario, trial, self.gait, self.footholds,
                                     self.scale), trial, n, self.gait, self.footholds,
                         self.scale.foot_radius, self.start_xy)

    def placement_problem(self, trial: Trial) -> str | None:
        """Why ``trial``'s event would meet a foot other than the one meant, or meet it
        only partly; None when it is a clean test
        (:func:`~hexsim.experiment.scenario.conflicts.event_conflicts`)."""
        if trial.leg is None:
            return None
        n = self.scenario.touchdown if trial.touchdown is None else trial.touchdown
        assert self.footholds is not None and self.scale is not None
        if self.course is not None:
            return course_event_problem(self.scenario, trial, self.course, self.scale)
        return event_conflicts(self.event_for(trial), trial, n, self.gait, self.footholds,
                               self.scale.foot_radius, self.start_xy)


@dataclass
class Episode:
    """What one run produced (simulator truth for the metrics, and the controller's log).

    Attributes:
        trial: the run. event: its event (terrain, legs, push).
        t_walk: when the gait started [s].
        t_expected: when the event should start (gait timing) [s].
        t_onset: when it started by the scenario's onset rule (nan: never) [s].
        truth: (n, 3) true (t [s], roll [rad], pitch [rad]) about the ground at 100 Hz.
        tick_t, tick_mode, tick_phase: per servo tick: time [s], executor mode code
            (:data:`MODE_CODES`), gait phase.
        tips_xy: (n_ticks, 2) the event leg's foot in the world [m] (plain floor: (n, L, 2),
            all).
        on_event: (n_ticks,) an event leg's foot is on its plate, or the trial leg's is in
            the hole.
        events: the stabiliser's event log (dicts), plus the runner's "continued" events.
        recoveries: one :class:`~hexsim.control.controller.Recovery` each; t_continue is nan if
            the gait never continued.
        toppled: whether it toppled; t_topple its time [s] (nan otherwise).
        monitor_t: first joint sample outside M_constr in mode both (any condition) [s].
        monitor_peak: the most of M_constr (mode both) the measured state used while walking
            (1: on its boundary).
        pid_ik_failures: PID ticks whose posed targets were unreachable.
        compute_s: total controller computing time [s, wall].
        wall_s: wall time of the episode [s].
        frames: (n_frames, 1 + nqpos) rows (t [s], MuJoCo qpos) at ~17 Hz when
            ``trial.record_frames``.
        streams: with ``record_streams``: the samples and path-done reports the controller
            got, in order (:func:`hexsim.io.bag.write_run_bag`).
        leg_on_plate: (n_ticks,) the trial leg's foot touches a plate (MuJoCo's contacts).
        tick_course: (n_ticks, 2) a course run's course time [s] and the index of the gait
            walked (in ``[walk] gaits``) per tick; (0, 2) otherwise.
    """

    trial: Trial
    event: Event
    t_walk: float
    t_expected: float
    t_onset: float = math.nan
    truth: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    tick_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tick_mode: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))
    tick_phase: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tips_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    on_event: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    events: list[dict[str, Any]] = field(default_factory=list)
    recoveries: list[Recovery] = field(default_factory=list)
    toppled: bool = False
    t_topple: float = math.nan
    monitor_t: float = math.nan
    monitor_peak: float = 0.0
    pid_ik_failures: int = 0
    compute_s: float = 0.0
    wall_s: float = 0.0
    frames: np.ndarray | None = None
    streams: list[Any] | None = None
    leg_on_plate: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    tick_course: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


def _sensors(setup: Setup, trial: Trial) -> SensorConfig:
    """The trial's sensor streams: the setup's, with the trial's seed and noise scale."""
    c, k = setup.sensors, trial.noise
    return replace(c, seed=trial.seed, joint_noise=c.joint_noise * k,
                   imu_noise=c.imu_noise * k, gyro_noise=c.gyro_noise * k)


def _executor(setup: Setup, trial: Trial, t_walk: float) -> GaitExecutor:
    """The run's executor: the recorded cycle from phase 0, or on a course the gait engine
    walking it (a slip run from its ``course_from_s``, a plain walk from the start)."""
    if setup.course is None:
        return GaitExecutor(setup.gait, setup.executor, phase=0.0, t0=t_walk)
    c = setup.course
    schedule = c.schedule if trial.course_from_s is None else c.from_time(trial.course_from_s)
    return CourseExecutor(c.engine(), schedule, setup.gait, setup.executor, t0=t_walk)


def run_episode(setup: Setup, trial: Trial, *, duration_s: float | None = None,
                record_streams: bool = False,
                make_stabiliser: Callable[..., Any] | None = None) -> Episode:
    """Run one closed-loop episode (see the module docstring).

    Args:
        setup: shared config, robot, cache, scenario, timing and footholds.
        trial: leg (None: plain floor), condition, seed and event offset.
        duration_s: walking time of a plain-floor run [s] (default ``plain_walk_s``).
        record_streams: keep what the controller received, in order, in ``Episode.streams``
            (the sensor samples and ``("path_done", t)``; hexsim.io writes it as a bag).
        make_stabiliser: makes the stabiliser from the cache, the runtime and the keyword
            ``clock`` (default: hexrun's, in process; see
            :class:`~hexsim.control.controller.Controller`).

    Raises:
        SimulationError: the model cannot be built or the simulation diverged.
        ConfigError: a stabiliser condition without a cache.
    """
    wall0 = time.perf_counter()
    tm = setup.timing
    event = setup.event_for(trial)
    sim = setup.build_sim(event.terrain)
    t_walk = tm.stand_s
    executor = _executor(setup, trial, t_walk)
    q_stand = executor.first_command
    sim.reset(q_stand)
    streams = SensorStreams(sim, _sensors(setup, trial), record_truth=True)
    loop = Controller(setup.robot, setup.cache, setup.config.runtime, trial.condition,
                      trial.seed, pid=setup.pid, compute=tm.compute,
                      q_stand=q_stand, **({} if make_stabiliser is None else
                                          {"make_stabiliser": make_stabiliser}))
    leg = None if trial.leg is None else setup.robot.model.leg_names.index(trial.leg)
    t_expected = t_walk + event.t_expected
    ep = Episode(trial, event, t_walk, t_expected)
    t_end = t_walk + (tm.plain_walk_s if duration_s is None else duration_s) \
        if trial.leg is None else t_expected + tm.window_s + tm.tail_s
    t_cap = t_end + (0.0 if trial.leg is None else tm.max_recovery_s)
    loop.executor = executor
    ticks: list[tuple[float, int, float]] = []
    course_ticks: list[tuple[float, int]] = []  # course runs: course time [s], gait index
    gaits = setup.config.walk.gaits
    own_plate: list[bool] = []
    tips: list[np.ndarray] = []
    on_event: list[bool] = []
    frames: list[np.ndarray] = []
    streamed: list[Any] = []
    lim = math.radians(tm.topple_deg)
    push, pushing = event.push, False
    hole, surface = event.terrain.hole, event.terrain.surface
    kind = setup.scenario.kind
    rate = setup.sensors.joint_rate  # the servo bus: one command per joint sample
    k = 0
    while True:
        samples = streams.advance_to((k + 1) / rate)
        for s in samples:
            loop.on_sample(s)
        if record_streams:
            streamed.extend(samples)
        t = streams.next_joint_time  # the tick this command is written at
        k += 1
        if t < t_walk:
            loop.apply_due(t, walking=False)
            cmd = q_stand
        else:
            loop.apply_due(t, walking=True)
            cmd, done = executor.command(t)
            if loop.pid is not None and executor.mode is ExecutorMode.WALK:
                cmd = loop.pid.q(executor.walk_tips_in_body(), loop.last_cmd, cmd)
            if done:
                loop.path_done(t)
                if record_streams:
                    streamed.append(("path_done", t))
        loop.last_cmd = cmd
        streams.command(cmd)
        if push is not None:  # held from one tick to the next: the push's resolution
            on = t_walk + push.t_start <= t < t_walk + push.t_start + push.duration
            if on != pushing:
                sim.set_base_force(push.force if on else np.zeros(3), push.at_in_body)
                pushing = on
        ticks.append((t, MODE_CODES[executor.mode], executor.phase))
        if isinstance(executor, CourseExecutor):
            course_ticks.append((executor.course_t, gaits.index(executor.gait_name)))
        if leg is None:
            tips.append(sim.tips_in_world()[:, :2])
        else:
            tip = sim.tips_in_world()[leg]
            tips.append(tip[:2])
            contacts = sim.foot_contacts().plate
            plate = bool(np.any(contacts[list(event.legs)]))
            own_plate.append(bool(contacts[leg]))
            in_hole = hole is not None and bool(hole.contains(tip[:2]))
            on_event.append(plate or (in_hole and tip[2] < surface))
            if math.isnan(ep.t_onset) and event_onset(
                    kind, plate, float(tip[2]), in_hole, surface,
                    float(sim.foot_radius[leg]), t - t_walk, push):
                ep.t_onset = t
                t_end = t + tm.window_s + tm.tail_s
                t_cap = t_end + tm.max_recovery_s
        if trial.record_frames and k % 2 == 0:  # ~17 Hz
            frames.append(np.concatenate([[t], sim.data.qpos]))
        roll, pitch = sim.roll_pitch()
        if sim.body_touches_floor() or abs(roll) > lim or abs(pitch) > lim:
            ep.toppled, ep.t_topple = True, t
            break
        # a course's slip comes as much later as the walk paused before it
        late = executor.paused_s if (setup.course is not None and trial.leg is not None
                                     and math.isnan(ep.t_onset)) else 0.0
        if t >= t_cap + late or (t >= t_end + late and not loop.recovering):
            break
    ep.truth = streams.truth()
    ep.tick_t = np.array([x[0] for x in ticks])
    ep.tick_mode = np.array([x[1] for x in ticks], dtype=np.int8)
    ep.tick_phase = np.array([x[2] for x in ticks])
    ep.tips_xy = np.array(tips)
    ep.on_event = np.array(on_event, dtype=bool)
    ep.leg_on_plate = np.array(own_plate, dtype=bool)
    ep.tick_course = np.array(course_ticks, dtype=float).reshape(-1, 2)
    ep.events = loop.events()
    ep.recoveries = loop.recoveries
    ep.monitor_t = loop.monitor_t
    ep.monitor_peak = loop.monitor_peak
    ep.pid_ik_failures = 0 if loop.pid is None else loop.pid.ik_failures
    ep.compute_s = loop.compute_s
    ep.frames = np.array(frames) if trial.record_frames else None
    ep.streams = streamed if record_streams else None
    loop.close()
    ep.wall_s = time.perf_counter() - wall0
    return ep


def measure_footholds(setup: Setup, landings: int | None = None) -> np.ndarray:
    """Where every foot lands on plain floor without stabilisation: (L, k, 2) [m, world]
    (:func:`walk_footholds`)."""
    return walk_footholds(setup, landings)[0]


def walk_footholds(setup: Setup, landings: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Where every foot lands on plain floor without stabilisation, (L, k, 2) [m, world],
    and where the feet stand when the walk starts, (L, 2).

    One walk of condition ``none`` (seed 0) on the scenario's bare ground, long enough for
    ``landings`` landings per leg (default ``scenario.touchdown + 3``); each foothold is the
    foot's position 0.1 s after its landing time.
    """
    gait = setup.gait
    k = setup.scenario.touchdown + 3 if landings is None else landings
    ep = run_episode(setup, Trial(None, "none", seed=0), duration_s=gait.period * (k + 1))
    legs = setup.robot.model.leg_names
    t_land = np.array([[ep.t_walk + gait.landing_time(leg, n) for n in range(k)]
                       for leg in legs])
    start = ep.tips_xy[min(int(np.searchsorted(ep.tick_t, ep.t_walk)), len(ep.tick_t) - 1)]
    return footholds_from_walk(ep.tick_t, ep.tips_xy, t_land), np.asarray(start)

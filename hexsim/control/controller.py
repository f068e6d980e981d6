"""The controller side of an episode: what runs on the robot's computer, and how long it takes.

A :class:`Controller` holds the controller under test -- hexrun's
:class:`~hexrun.stabiliser.Stabiliser` (conditions ``orientation``, ``tips``, ``both``), the
PID baseline (``pid``), both together (``both+pid``: the PID levels the body while the gait
walks, hexstab takes over on a detection and hands back when the gait walks again) or
nothing (``none``) -- and feeds it the sensor samples. Stabiliser decisions go to the
:class:`~hexsim.control.executor.GaitExecutor`.

Compute-time model (:mod:`hexsim.control.compute`): the robot's computer handles one call
after another. A call starts when its sample has arrived and the previous call has finished;
it lasts its modelled cost (``work``: by the work the call did, each call's factor drawn
from the measured spread, seeded; or its measured wall time); its decision takes effect at
the first servo tick after it ends. Under ``work`` the stabiliser plans by the modelled
board's clock (:class:`~hexsim.control.compute.BoardTime`), so its planning cap fires where
the board's would, and a run gives the same bits whatever the machine's load.

It also keeps, for the metrics only, the recoveries (a "detected" event the executor acted
on, to the tick at which the gait continued) and a passive monitor: the first joint sample,
while walking, whose measured state is outside M_constr in mode ``both`` (what a detector
would have flagged, whatever the condition).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np

from hexrun.artefact.cache import StableCache
from hexrun.config import RuntimeConfig
from hexrun.errors import ConfigError
from hexrun.model.robot import Robot
from hexrun.stabiliser import Decision, Kind, Mode, Stabiliser
from hexsim.control.compute import COMPUTE_MODELS as COMPUTE_MODELS
from hexsim.control.compute import COMPUTE_PARAMS as COMPUTE_PARAMS
from hexsim.control.compute import BoardTime, ComputeModel
from hexsim.control.executor import ExecutorMode, GaitExecutor
from hexsim.control.pid import LevellingPid, PidConfig
from hexsim.world.sensors import ImuSample, JointSample

CONDITIONS = ("none", "orientation", "tips", "both", "pid", "both+pid")
"""Every condition: no stabilisation, hexstab in each constraint mode, the PID baseline, and
hexstab (mode both) with the PID levelling while it walks."""
STABILISER_MODES = {"orientation": "orientation", "tips": "tips", "both": "both",
                    "both+pid": "both"}
"""Conditions run by hexrun's stabiliser -> its ``RuntimeConfig.mode``."""
STABILISER_CONDITIONS = tuple(STABILISER_MODES)
PID_CONDITIONS = ("pid", "both+pid")
"""Conditions in which the levelling PID poses the body while the gait walks."""

class Recovery(NamedTuple):
    """One recovery: from the detection the executor acted on to the gait continuing.

    Attributes:
        t_detect: measurement time of the sample that was detected [s].
        t_continue: servo tick at which the gait continued [s] (nan: it never did).
        planning_calls: planning attempts (Algorithm 2's loop, solved or not).
        executed_paths: recovery paths handed to the executor and executed (the paper's
            "stabilisation attempts").
    """

    t_detect: float
    t_continue: float
    planning_calls: int
    executed_paths: int


class Controller:
    """The controller under test in one episode, with the compute-time model.

    Args:
        robot: the robot (the detector monitor uses its constraint map, mode ``both``).
        cache: the artefact (needed for the stabiliser conditions).
        runtime: hexrun's run-time parameters; ``mode`` and ``seed`` are replaced.
        condition: one of :data:`CONDITIONS`.
        seed: the stabiliser's seed.
        pid: the baseline's gains (condition ``pid``).
        compute: the compute-time model.
        q_stand: the standing command before the walk.
        make_stabiliser: makes the stabiliser from the cache, the runtime and (keyword
            ``clock``) the clock to plan by: None for wall time, the modelled board's under
            ``work`` (default hexrun's stabiliser, in process;
            :class:`hexsim.ros2.remote.RemoteFactory`: the node over ROS 2, which plans by
            its own wall clock).

    Attributes:
        executor: the gait executor the decisions drive (set by the runner).
        last_cmd: the last joint command sent (nq,) [rad].
        compute_s: total computing time [s]. recoveries: :class:`Recovery` list.
        board: the modelled board's time and clock (None under ``measured``).
        monitor_t: first joint sample outside M_constr (mode both) while walking [s].
        monitor_peak: the most of M_constr the measured state used while walking (1: on
            its boundary; see :meth:`_monitor`).
    """

    def __init__(self, robot: Robot, cache: StableCache | None, runtime: RuntimeConfig,
                 condition: str, seed: int, *, pid: PidConfig, compute: ComputeModel,
                 q_stand: np.ndarray,
                 make_stabiliser: Callable[..., Any] = Stabiliser) -> None:
        self.robot = robot
        self.compute = compute
        self.board = BoardTime(compute, seed) if compute.kind == "work" else None
        self.stab: Stabiliser | None = None
        self.pid: LevellingPid | None = None
        if condition in STABILISER_MODES:
            if cache is None:
                raise ConfigError("experiment.artefact", None,
                                  "a cache artefact for the stabiliser conditions")
            self.stab = make_stabiliser(cache, replace(
                runtime, mode=STABILISER_MODES[condition], seed=seed), clock=self.board)
        if condition in PID_CONDITIONS:
            self.pid = LevellingPid(robot.model, pid)
        self.executor: GaitExecutor | None = None
        self.last_cmd = np.array(q_stand, dtype=float)
        self.busy_until = 0.0  # the simulated controller CPU is busy until then [s]
        self.pending: list[tuple[float, Decision]] = []  # (effective time, decision)
        self.compute_s = 0.0
        self.recoveries: list[Recovery] = []
        self._open: float | None = None  # t_detect of the recovery going on
        self._detections: list[float] = []  # when the stabiliser detected a slip [s]
        self._opened = 0  # detections a recovery has been opened for
        self._attempts: list[float] = []  # when it made a planning attempt [s]
        self._executed: list[float] = []  # when it counted a path as executed [s]
        self._runner_events: list[dict[str, Any]] = []
        self._rp: tuple[float, float] | None = None
        self.monitor_t = math.nan
        self.monitor_peak = 0.0
        self._walking = False

    @property
    def recovering(self) -> bool:
        """A recovery has been detected and the gait has not continued yet."""
        return self._open is not None or (self.stab is not None and self.stab.recovering)

    def _call(self, t_arrival: float, fn: Any, kind: str, *args: Any) -> None:
        """Call the stabiliser (``fn(*args)``, a call of ``kind``: "joint" or "imu") on the
        simulated computer."""
        assert self.stab is not None
        start = max(self.busy_until, t_arrival)
        board = self.board
        if board is not None:
            board.begin()
        w0 = time.perf_counter()
        d = fn(*args)
        if d.detected:
            self._detections.append(d.t)
        if d.attempt is not None:
            self._attempts.append(d.t)
        if board is None:
            spent = (time.perf_counter() - w0) * self.compute.scale
        else:  # the work's modelled time, the states of a planning attempt included
            spent = board.cost(kind, None if d.attempt is None
                               else int(d.attempt.states_checked))
        self.compute_s += spent
        self.busy_until = start + spent
        self.pending.append((self.busy_until, d))

    def on_sample(self, s: JointSample | ImuSample) -> None:
        if isinstance(s, JointSample):
            if self.executor is not None:
                self.executor.on_joints(s.q)
            if self._walking and self._rp is not None:
                self._monitor(s.t, s.q, *self._rp)
            if self.stab is not None:
                self._call(s.t_arrival, self.stab.on_joints, "joint", s.t, s.q)
        else:
            self._rp = (s.roll, s.pitch)
            if self.stab is not None:
                self._call(s.t_arrival, self.stab.on_imu, "imu", s.t, s.quat)
            if self.pid is not None and self._walking:
                if self.executor is None or self.executor.mode is ExecutorMode.WALK:
                    self.pid.on_imu(s.t, *self._pid_error(s.roll, s.pitch))
                else:  # hexstab has the robot: the PID starts afresh when the gait walks
                    self.pid.reset()

    def _pid_error(self, roll: float, pitch: float) -> tuple[float, float]:
        """The tilt the PID levels [rad]: about gravity alone (``pid``, as OpenSHC's IMU
        posing), about hexrun's ground estimate together with the stabiliser
        (``both+pid``): levelling to gravity on a slope would tilt the body out of M_constr,
        whose tilt is about the ground, and hexrun would take the robot over at once."""
        if self.stab is None or not self.stab.ground.known:
            return roll, pitch
        return self.stab.ground.about_ground(roll, pitch)

    def _monitor(self, t: float, q: np.ndarray, roll: float, pitch: float) -> None:
        """Track how much of M_constr (mode both) the measured state uses: the largest of
        |tip - centre| / (D / 2) over legs and axes, |roll| / limit and |pitch| / limit
        (1 = on the boundary)."""
        c = self.robot.cmap.constraints
        tips = self.robot.cmap.measured(q, roll, pitch).tips_in_local[0]
        usage = max(float(np.max(np.abs(tips - c.centres_in_local) / c.outer_half)),
                    abs(roll) / c.roll_limit, abs(pitch) / c.pitch_limit)
        self.monitor_peak = max(self.monitor_peak, usage)
        if usage > 1.0 and math.isnan(self.monitor_t):
            self.monitor_t = t

    def apply_due(self, t: float, *, walking: bool) -> None:
        """Hand the decisions that are ready by tick ``t`` to the executor."""
        self._walking = walking
        due = [d for te, d in self.pending if te <= t]
        self.pending = [(te, d) for te, d in self.pending if te > t]
        if not walking or self.executor is None:
            return  # standing: the stabiliser only learns the sensors
        for d in due:
            before = self.executor.mode
            self.executor.on_decision(d, t)
            self._open_recovery()
            if d.kind is Kind.RESUME and before is not ExecutorMode.BLEND:
                self._close_recovery(t)
        self._open_recovery()

    def path_done(self, t: float) -> None:
        if self.stab is not None:
            if self.stab.mode is Mode.EXECUTING:  # the stabiliser counts the path executed
                self._executed.append(t)
            self._call(t, self.stab.on_path_done, "imu", t)

    def _open_recovery(self) -> None:
        """Open a recovery at a new "detected" event (one the executor has acted upon)."""
        if len(self._detections) > self._opened:
            self._opened = len(self._detections)
            if self._open is None:
                self._open = float(self._detections[-1])

    def _recovery(self, t_detect: float, t_continue: float) -> Recovery:
        """The recovery detected at ``t_detect``, with the planning calls and executed paths
        the stabiliser's decisions reported since."""
        return Recovery(t_detect, t_continue, sum(1 for t in self._attempts if t >= t_detect),
                        sum(1 for t in self._executed if t >= t_detect))

    def _close_recovery(self, t: float) -> None:
        if self._open is None or self.stab is None:
            return
        rec = self._recovery(self._open, t)
        self.recoveries.append(rec)
        self._runner_events.append({"t": t, "event": "continued", "t_detect": rec.t_detect,
                                    "t_rec_s": t - rec.t_detect,
                                    "attempts": rec.planning_calls,
                                    "executed_paths": rec.executed_paths})
        self._open = None

    def events(self) -> list[dict[str, Any]]:
        """The stabiliser's log and the runner's "continued" events, in time order; a
        recovery still open at the end is recorded with t_continue = nan."""
        if self._open is not None and self.stab is not None:
            self.recoveries.append(self._recovery(self._open, math.nan))
            self._open = None
        own = list(self.stab.log.events) if self.stab is not None else []
        return sorted(own + self._runner_events, key=lambda e: float(e["t"]))

    def close(self) -> None:
        if self.stab is not None:
            self.stab.close()

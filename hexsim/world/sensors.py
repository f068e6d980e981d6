"""The robot's data streams, as the real one delivers them (paper, section 3.1).

- Joint encoders: the Dynamixel bus is read at 35 Hz; each reading is the true angle plus a
  little Gaussian noise, quantised to the AX-18A's 0.29 deg resolution.
- IMU (SBG IG-500N): orientation at 100 Hz as a quaternion (w, x, y, z) of B in the world and
  the roll and pitch derived from it, plus the gyro, with small noise and an optional latency.
- Servo commands: the goal positions are written on the same 35 Hz bus cycle, so a command
  takes effect at the next bus tick after it is given and is held until the next one
  (zero-order hold).

:class:`SensorStreams` owns the clock: :meth:`SensorStreams.advance` steps the simulation in
chunks that end exactly on the sample instants and returns the samples that became available,
oldest first. Every sample carries its measurement time ``t`` and its arrival time
``t_arrival`` (later than ``t`` by the latency) [s, simulation clock].

For the experiment's metrics the streams can also record the simulator's *true* roll and
pitch at every IMU instant (``record_truth``): a log for the evaluation, never a sensor
sample (the controller under test only ever gets the samples).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from hexrun.config.param import check_params, param, params_of, si_unit
from hexrun.errors import SimulationError
from hexrun.geometry import (
    quaternion_from_rotation_vector,
    quaternion_multiply,
    roll_pitch_from_quaternions,
)
from hexsim.units import DEG, HZ, S

if TYPE_CHECKING:
    from hexsim.world.sim import Sim


@dataclass(frozen=True)
class SensorConfig:
    """Rates, resolution, noise and latency of the robot's streams (defaults: ideal sensors
    at generic rates; the robot's TOML gives its own, ``[sim]``).

    Attributes:
        seed: seed of the noise generator (set per trial, not by a key).
    """

    joint_rate: float = param("joint_rate_hz", "encoder reads and servo writes per second "
                              "(the bus cycle)", HZ, lo=0, lo_open=True, default=50.0)
    joint_resolution: float = param("joint_resolution_deg", "encoder quantisation step "
                                    "(0: none)", DEG, lo=0, default=0.0)
    joint_noise: float = param("joint_noise_deg", "standard deviation of the encoder noise "
                               "before quantisation", DEG, lo=0, default=0.0)
    imu_rate: float = param("imu_rate_hz", "IMU samples per second", HZ, lo=0, lo_open=True,
                            default=100.0)
    imu_noise: float = param(
        "imu_noise_deg", "standard deviation of each axis of a small random rotation applied "
        "to the true orientation", DEG, lo=0, default=0.0)
    gyro_noise: float = param("gyro_noise_rad_s", "standard deviation of the gyro noise per "
                              "axis", si_unit("rad/s"), lo=0, default=0.0)
    imu_latency: float = param("imu_latency_s", "delay between an IMU measurement and its "
                               "arrival", S, lo=0, default=0.0)
    seed: int = 0

    def __post_init__(self) -> None:
        check_params("sensors", self, SENSOR_PARAMS)


SENSOR_PARAMS = params_of(SensorConfig)
"""The ``[sim]`` keys of the sensor streams."""


class JointSample(NamedTuple):
    """One encoder reading of every joint.

    Attributes:
        t: measurement time [s]. t_arrival: when it became available [s].
        q: (nq,) measured joint angles [rad], hexrun joint order, quantised.
    """

    t: float
    t_arrival: float
    q: np.ndarray


class ImuSample(NamedTuple):
    """One IMU reading.

    Attributes:
        t: measurement time [s]. t_arrival: when it became available [s].
        quat: (4,) measured orientation of B in the world, (w, x, y, z).
        roll, pitch: B about L from ``quat`` [rad] (hexrun's convention).
        gyro: (3,) measured angular velocity of B in B [rad/s].
    """

    t: float
    t_arrival: float
    quat: np.ndarray
    roll: float
    pitch: float
    gyro: np.ndarray


Sample = JointSample | ImuSample


class SensorStreams:
    """Sample-and-hold sensor streams and the zero-order-hold servo bus of one simulation.

    The schedule starts at the simulation's current step: the first joint and IMU samples
    are taken at once, then every ``1 / rate`` seconds, each on the first physics step at or
    after its instant (so over 2 s there are 70 joint and 200 IMU samples).

    Times are on the simulation clock, which :meth:`Sim.reset` restarts: make new streams
    after every reset. Joint samples arrive when taken; IMU samples after ``imu_latency``.

    Args:
        sim: the simulation (already reset).
        config: rates, noise and latency.
        record_truth: keep the true (t, roll, pitch) of every IMU instant (:meth:`truth`).
    """

    def __init__(self, sim: Sim, config: SensorConfig | None = None, *,
                 record_truth: bool = False) -> None:
        self.sim = sim
        self.config = SensorConfig() if config is None else config
        self._rng = np.random.default_rng(self.config.seed)
        self._start = sim.steps
        self._joint_k = 0
        self._imu_k = 0
        self._latency_steps = math.ceil(self.config.imu_latency / sim.dt - 1e-9)
        self._pending_command: np.ndarray | None = None
        self._in_flight: list[tuple[int, int, ImuSample]] = []  # (arrival step, seq, sample)
        self._seq = 0
        self._truth: list[tuple[float, float, float]] | None = [] if record_truth else None

    def truth(self) -> np.ndarray:
        """(n, 3) true (t [s], roll [rad], pitch [rad]) of B at every IMU instant so far
        (empty unless the streams were made with ``record_truth``)."""
        return np.array(self._truth or [], dtype=float).reshape(-1, 3)

    # ------------------------------------------------------------------ commands
    def command(self, q: np.ndarray) -> None:
        """Servo goal positions (nq,) [rad]: written at the next bus tick, then held."""
        q = np.array(q, dtype=float)
        if q.shape != (len(self.sim.joint_names),) or not np.all(np.isfinite(q)):
            raise SimulationError(f"a command must be {len(self.sim.joint_names)} finite "
                                  f"angles [rad], got shape {q.shape}")
        self._pending_command = q

    # ------------------------------------------------------------------ running
    def advance(self, n_steps: int) -> list[Sample]:
        """Step the simulation ``n_steps`` physics steps; the samples that arrived, oldest first.

        Events due at the current step are handled first (a command given before the call
        is written if a bus tick is due now); events due at the step reached at the end are
        left for the next call.
        """
        end = self.sim.steps + max(0, int(n_steps))
        out: list[Sample] = []
        while (now := self.sim.steps) < end:
            self._events_at(now, out)
            nxt = min(self._joint_step(self._joint_k), self._imu_step(self._imu_k), end)
            if self._in_flight:
                nxt = min(nxt, self._in_flight[0][0])
            self.sim.step(max(nxt, now + 1) - now)
        return out

    def advance_to(self, t: float) -> list[Sample]:
        """Step until the simulation clock reaches ``t`` [s] (rounded up to a step); events
        due exactly at ``t`` are left for the next call."""
        target = math.ceil(t / self.sim.dt - 1e-9)
        return self.advance(target - self.sim.steps)

    @property
    def next_joint_time(self) -> float:
        """When the next joint sample (and servo write) happens [s]."""
        return self._joint_step(self._joint_k) * self.sim.dt

    # ------------------------------------------------------------------ internals
    def _joint_step(self, k: int) -> int:
        return self._start + math.ceil(k / (self.config.joint_rate * self.sim.dt) - 1e-9)

    def _imu_step(self, k: int) -> int:
        return self._start + math.ceil(k / (self.config.imu_rate * self.sim.dt) - 1e-9)

    def _events_at(self, step: int, out: list[Sample]) -> None:
        t = self.sim.time
        if self._joint_step(self._joint_k) <= step:
            out.append(self._read_joints(t))
            if self._pending_command is not None:  # the bus writes after it reads
                self.sim.set_targets(self._pending_command)
                self._pending_command = None
            self._joint_k += 1
        if self._imu_step(self._imu_k) <= step:
            sample = self._read_imu(t)
            heapq.heappush(self._in_flight, (step + self._latency_steps, self._seq, sample))
            self._seq += 1
            self._imu_k += 1
        while self._in_flight and self._in_flight[0][0] <= step:
            _, _, sample = heapq.heappop(self._in_flight)
            out.append(sample._replace(t_arrival=t))

    def _read_joints(self, t: float) -> JointSample:
        cfg = self.config
        q = self.sim.q() + self._rng.normal(0.0, cfg.joint_noise, len(self.sim.joint_names))
        if cfg.joint_resolution > 0:
            q = np.round(q / cfg.joint_resolution) * cfg.joint_resolution
        q.setflags(write=False)
        return JointSample(t, t, q)

    def _read_imu(self, t: float) -> ImuSample:
        cfg = self.config
        true = self.sim.imu()
        if self._truth is not None:  # about L, the ground (the IMU reads against gravity)
            self._truth.append((t, *self.sim.roll_pitch()))
        noise = quaternion_from_rotation_vector(self._rng.normal(0.0, cfg.imu_noise, 3))
        quat = quaternion_multiply(true.quat, noise)
        gyro = true.gyro + self._rng.normal(0.0, cfg.gyro_noise, 3)
        roll, pitch = roll_pitch_from_quaternions(quat)
        quat.setflags(write=False)
        gyro.setflags(write=False)
        return ImuSample(t, t, quat, float(roll), float(pitch), gyro)



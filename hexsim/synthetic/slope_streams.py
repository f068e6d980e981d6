"""Synthetic sensor streams on tilted ground (issue 12, item 2), for the tests and benchmarks.

The joints come from the gait cycle (or a slip, or a recovery path being executed); the IMU
sees the body standing on ground tilted by a given rotation: R (world <- B) = the slope
(world <- ground) times the body's tilt on the ground predicted from the joints (ground <- B),
or any other rotation a case asks for (a tilt no leg motion changes). :class:`Stream` feeds
joints at 35 Hz and the IMU at 100 Hz in time order and plays the executor: a recovery path
is followed state by state at its times, reported done, and its last state held until the
gait resumes.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from hexrun.artefact.cache import StableCache
from hexrun.stabiliser import Decision, Kind, Stabiliser

Joints = Callable[[float], np.ndarray]
Imu = Callable[[float, np.ndarray], np.ndarray]


def tilt(roll_deg: float = 0.0, pitch_deg: float = 0.0) -> np.ndarray:
    """R = Ry(pitch) Rx(roll) (hexrun's convention) [deg in]."""
    return Rotation.from_euler("YX", [pitch_deg, roll_deg], degrees=True).as_matrix()


def quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation matrix."""
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return (float(w), float(x), float(y), float(z))


def body_in_world(cache: StableCache, q: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """R (world <- B) of a body standing in q on ground tilted by ``slope``."""
    st = cache.cmap.predict(q[None])
    return slope @ tilt(np.degrees(st.roll[0]), np.degrees(st.pitch[0]))


def on(cache: StableCache, slope: Callable[[float], np.ndarray]) -> Imu:
    """The IMU of a body standing on ground tilted by ``slope(t)``."""
    return lambda t, q: body_in_world(cache, q, slope(t))


def gait(cache: StableCache) -> Joints:
    """The gait cycle's joints at time t [s]."""
    n, period = len(cache.cycle_q), cache.cycle_period or 1.5
    return lambda t: cache.cycle_q[int((t % period) / period * n) % n]


class Stream:
    """Joints at 35 Hz and the IMU at 100 Hz, in time order, with an executor.

    Args:
        stab: the stabiliser fed. cache: its artefact.
        imu_noise: standard deviation of the IMU's roll and pitch noise [rad].
        seed: of the noise.
    """

    def __init__(self, stab: Stabiliser, cache: StableCache, *, imu_noise: float = 0.0,
                 seed: int = 0) -> None:
        self.stab, self.cache, self.t = stab, cache, 0.0
        self.q = cache.cycle_q[0]
        self.next_j, self.next_i = 1 / 35, 0.01
        self.plan: tuple[int, float, np.ndarray, np.ndarray] | None = None
        self.held: np.ndarray | None = None  # joints held instead of the gait's
        self.execute = True  # False: an executor that never moves
        self.noise = imu_noise
        self._rng = np.random.default_rng(seed)
        self.call_times: list[float] = []  # [s] of every stabiliser call

    def _joints(self, t: float, walk: Joints) -> np.ndarray:
        if self.plan is not None:
            _, t0, path, times = self.plan
            k = int(np.searchsorted(times, t - t0, side="right")) - 1
            return path[min(k, len(path) - 1)]
        return self.held if self.held is not None else walk(t)

    def _act(self, d: Decision) -> None:
        if not self.execute:
            return
        if d.kind is Kind.RECOVER and (self.plan is None or d.plan_id != self.plan[0]):
            self.plan = (d.plan_id, self.t, d.path, d.times)  # type: ignore[assignment]
        elif d.kind is Kind.RESUME:
            self.plan = self.held = None

    def run(self, seconds: float, joints: Joints, imu: Imu) -> list[Decision]:
        """``joints(t)`` while walking and ``imu(t, q)`` (world <- B) for ``seconds``."""
        out: list[Decision] = []
        end = self.t + seconds
        while min(self.next_j, self.next_i) <= end:
            t_next = min(self.next_j, self.next_i)
            if self.plan is not None and t_next >= self.plan[1] + self.plan[3][-1]:
                t_done = self.plan[1] + float(self.plan[3][-1])
                self.held, self.plan = self.plan[2][-1], None
                out.append(self.stab.on_path_done(t_done))
            if self.next_j <= self.next_i:
                self.t = self.next_j
                self.q = self._joints(self.t, joints)
                t0 = time.perf_counter()
                d = self.stab.on_joints(self.t, self.q)
                self.call_times.append(time.perf_counter() - t0)
                self.next_j += 1 / 35
            else:
                self.t = self.next_i
                R = imu(self.t, self.q)
                if self.noise:
                    R = R @ tilt(*np.degrees(self._rng.normal(0.0, self.noise, 2)))
                w = quat(R)
                t0 = time.perf_counter()
                d = self.stab.on_imu(self.t, w)
                self.call_times.append(time.perf_counter() - t0)
                self.next_i += 0.01
            self._act(d)
            out.append(d)
        return out


def count(decisions: list[Decision], kind: Kind) -> int:
    """How many decisions are of ``kind``."""
    return sum(d.kind is kind for d in decisions)


def summary(stab: Stabiliser) -> dict[str, Any]:
    """The event counts that matter here."""
    c = stab.log.counts
    return {k: int(c[k]) for k in ("detected", "attempt", "executed", "resumed", "gave_up")}

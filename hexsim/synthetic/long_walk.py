"""A long walk for the stabiliser (issue 6, §3): :func:`long_walk` walks the gait cycle for a
given simulated time -- joints at 35 Hz, the predicted IMU orientation at 100 Hz -- with a
slip every ~20 s (a stance tip displaced 50-70 mm along the ground, by IK), "executes" each
recovery by replaying the returned path on the joint stream, reports the end with
``on_path_done``, resumes the gait at the phase returned, and records call times, decisions,
the stable list's length and VmRSS."""

from __future__ import annotations

import sys
import time
from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from hexrun.artefact.cache import StableCache
from hexrun.config import RuntimeConfig
from hexrun.geometry import quaternion_from_roll_pitch
from hexrun.stabiliser import Decision, Kind, Stabiliser
from hexsim.synthetic.sensor_streams import RATE, slip, vm_rss_kib


@dataclass
class _Gait:
    """The nominal gait cycle as a function of time, resumable at any phase."""

    cache: StableCache
    period: float
    offset: float = 0.0  # phase at t = 0

    def phase(self, t: float) -> float:
        return (self.offset + t / self.period) % 1.0

    def __post_init__(self) -> None:
        st = self.cache.cmap.predict(self.cache.cycle_q)  # the body's orientation [rad]
        self._rp = np.stack([st.roll, st.pitch], axis=1)

    def _at(self, t: float, table: np.ndarray) -> np.ndarray:
        """Linear interpolation of a per-cycle-sample table at time t."""
        phase, ph = self.phase(t), self.cache.cycle_phase
        k = int(np.searchsorted(ph, phase, side="right")) - 1
        k1 = (k + 1) % len(ph)
        span = (ph[k1] - ph[k]) % 1.0 or 1.0
        a = ((phase - ph[k]) % 1.0) / span
        return (1 - a) * table[k] + a * table[k1]

    def q(self, t: float) -> np.ndarray:
        return self._at(t, self.cache.cycle_q)

    def roll_pitch(self, t: float) -> tuple[float, float]:
        roll, pitch = self._at(t, self._rp)
        return float(roll), float(pitch)

    def resume_at(self, t: float, phase: float) -> None:
        self.offset = (phase - t / self.period) % 1.0


def long_walk(cache: StableCache, seconds: float, *, config: RuntimeConfig | None = None,
              slip_every: float = 20.0, seed: int = 0, rss_every: float = 60.0,
              give_up_after: float = 10.0) -> dict[str, Any]:
    """Walk for ``seconds`` of simulated time with a slip every ~``slip_every`` s."""
    rng = np.random.default_rng(seed)
    stab = Stabiliser(cache, config or RuntimeConfig(seed=seed))
    gait = _Gait(cache, cache.cycle_period or 1.0)
    cmap = cache.cmap
    times = np.full(int(seconds * sum(RATE.values())) + 16, np.nan)  # resident up front
    n_calls = 0
    kinds: Counter[str] = Counter()
    faults: Counter[str] = Counter()
    rss: list[tuple[float, int]] = []
    blocks: list[tuple[float, int]] = []  # Python's allocated memory blocks (pymalloc)
    t_rec: list[float] = []
    counts = Counter()
    list_max = 0
    mode, held, plan = "walk", None, None  # plan: (plan_id, t0, path, times)
    t_slip = t_next_slip = slip_every * rng.uniform(0.8, 1.2)
    next_t = {"joints": 1.0 / RATE["joints"], "imu": 1.0 / RATE["imu"]}
    next_rss = 0.0
    last_plan_id = 0
    imu = (1.0, 0.0, 0.0, 0.0)

    def q_now(t: float) -> np.ndarray:
        if mode == "walk":
            return gait.q(t)
        if mode == "executing":
            _, t0, path, ptimes = plan  # type: ignore[misc]
            k = int(np.searchsorted(ptimes, t - t0, side="right")) - 1
            return path[min(max(k, 0), len(path) - 1)]
        return held  # type: ignore[return-value]

    def handle(d: Decision, t: float) -> None:
        nonlocal mode, plan, held, last_plan_id
        kinds[d.kind.value] += 1
        if d.kind is Kind.FAULT:
            faults[d.reason.split(" (")[0]] += 1
        elif d.kind is Kind.RECOVER and d.plan_id != last_plan_id:
            last_plan_id = d.plan_id
            plan, mode = (d.plan_id, t, d.path, d.times), "executing"
            counts["plans"] += 1
        elif d.kind is Kind.RESUME:
            gait.resume_at(t, float(d.phase))  # type: ignore[arg-type]
            if mode != "walk":
                t_rec.append(t - t_slip)
                counts["recovered"] += 1
            mode = "walk"

    def timed(fn: Any, *args: Any) -> Decision:
        nonlocal n_calls
        t0 = time.perf_counter()
        d = fn(*args)
        times[min(n_calls, len(times) - 1)] = time.perf_counter() - t0
        n_calls += 1
        return d

    wall0 = time.perf_counter()
    while True:
        stream = min(next_t, key=next_t.__getitem__)
        t = next_t[stream]
        if t > seconds:
            break
        next_t[stream] += 1.0 / RATE[stream]
        if t >= next_rss:
            rss.append((t, vm_rss_kib()))
            blocks.append((t, sys.getallocatedblocks()))
            next_rss += rss_every
        if mode == "executing":
            _, t0, path, ptimes = plan  # type: ignore[misc]
            if t >= t0 + ptimes[-1]:
                handle(timed(stab.on_path_done, t0 + float(ptimes[-1])), t)
                mode, held = "settling", path[-1]
        elif mode == "walk" and t >= t_next_slip:
            q_slip = slip(cache, gait.q(t), rng)
            t_next_slip = t + slip_every * rng.uniform(0.8, 1.2)
            if q_slip is not None:
                mode, held, t_slip = "slipped", q_slip, t
                counts["slips"] += 1
        elif mode in ("slipped", "settling") and t - t_slip > give_up_after:
            counts["not_recovered"] += 1  # the operator steps in: back to the gait
            mode = "walk"
        if stream == "joints":
            q = q_now(t)
            if mode == "walk":  # the body's orientation until the next joint sample
                imu = quaternion_from_roll_pitch(*gait.roll_pitch(t))
            else:
                st = cmap.predict(q[None])
                imu = quaternion_from_roll_pitch(float(st.roll[0]), float(st.pitch[0]))
            d = timed(stab.on_joints, t, q)
        else:
            d = timed(stab.on_imu, t, imu)
        handle(d, t)
        list_max = max(list_max, len(stab.stable_list))
    rss.append((seconds, vm_rss_kib()))
    blocks.append((seconds, sys.getallocatedblocks()))
    wall = time.perf_counter() - wall0
    stab.close()
    arr = times[:n_calls]
    return {
        "simulated_s": seconds, "wall_s": wall, "calls": n_calls,
        "call_ms": {"median": float(np.median(arr) * 1e3),
                    "p99": float(np.percentile(arr, 99) * 1e3),
                    "p999": float(np.percentile(arr, 99.9) * 1e3),
                    "max": float(arr.max() * 1e3)},
        "decisions": dict(kinds.most_common()), "faults": dict(faults.most_common()),
        "slips": counts["slips"], "plans": counts["plans"], "recovered": counts["recovered"],
        "not_recovered": counts["not_recovered"],
        "t_rec_s": {"median": float(np.median(t_rec)) if t_rec else None,
                    "max": max(t_rec) if t_rec else None},
        "stable_list_max": list_max, "stable_list_bound": stab.config.list_length,
        "events_in_memory": len(stab.log.events),
        "rss_kib": {"start": rss[0][1], "end": rss[-1][1],
                    "min": min(v for _, v in rss), "max": max(v for _, v in rss)},
        "rss_trace_kib": rss, "blocks_trace": blocks,
    }

"""Sensor streams for the stabiliser (issue 6, §3): bad tick sequences checked against the spec.

:func:`tick_sequence` draws a random sequence of calls (``on_joints``, ``on_imu``,
``on_imu_roll_pitch``, ``on_path_done``) from a :class:`.draw.Draw`: good samples of the gait
cycle, slipped configurations, NaN and inf, wrong lengths, joint angles beyond the limits,
non-unit and malformed quaternions, non-numeric values, timestamps that repeat, go
backwards, jump ahead (a stream goes stale) or are not numbers, bursts, any interleaving.
:class:`Checker` feeds one to a Stabiliser and checks every decision against the spec
(``docs/runtime.md``), independently of the implementation's state machine:

- no call raises, each returns a Decision within ``budget`` seconds;
- a call with a bad sample (value or timestamp) returns FAULT, and so does a good one
  while the other stream is missing or stale;
- CONTINUE only when the latest accepted joints and IMU, both fresh, are inside M_constr
  (judged by :meth:`Checker.inside`, an implementation of its own, on level ground: run the
  stabiliser with ``estimate_ground=False``);
- a RECOVER path is finite, within the joint limits and timed strictly increasing.
"""

from __future__ import annotations

import gc
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hexrun.artefact.cache import StableCache
from hexrun.geometry import quaternion_from_roll_pitch, roll_pitch_from_quaternion
from hexrun.stabiliser import Decision, Kind, Stabiliser
from hexsim.synthetic.draw import Draw, pick, uniform
from hexsim.synthetic.slips import detected_slip

RATE = {"joints": 35.0, "imu": 100.0}
SLACK = 0.05  # [rad] readings this far beyond the joint limits are accepted (Stabiliser)
QUAT_TOL = 0.1  # quaternion norm tolerance (hexrun.sensing.check_quaternion)


def vm_rss_kib() -> int:
    """Resident memory of this process [KiB] (``VmRSS`` of /proc/self/status)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return -1


def slip(cache: StableCache, q: np.ndarray, rng: np.random.Generator, *, lo: float = 0.050,
         hi: float = 0.070, tries: int = 40) -> np.ndarray | None:
    """``q`` with one stance tip displaced lo..hi [m] along the ground in L (IK), outside
    M_constr (detected); None if no such slip is found in ``tries``."""
    found = detected_slip(cache, q, rng, lo=lo, hi=hi, tries=tries)
    return None if found is None else found.q


# --------------------------------------------------------------------------- bad ticks
@dataclass(frozen=True)
class World:
    """What tick sequences are made of: the cycle, slips, limits."""

    cycle: np.ndarray  # (n, nq)
    slips: np.ndarray  # (m, nq) slipped configurations (detected)
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def of(cls, cache: StableCache, n_slips: int = 16, seed: int = 0) -> World:
        rng = np.random.default_rng(seed)
        slips = []
        while len(slips) < n_slips:
            q = slip(cache, cache.cycle_q[rng.integers(len(cache.cycle_q))], rng)
            if q is not None:
                slips.append(q)
        return cls(np.asarray(cache.cycle_q), np.array(slips), np.asarray(cache.model.lower),
                   np.asarray(cache.model.upper))


@dataclass(frozen=True)
class Tick:
    """One call: ``stream`` ("joints", "imu", "imu_rp", "done"), the timestamp and value
    passed, whether the value alone is invalid, and a description."""

    stream: str
    t: Any
    value: Any
    bad_value: bool
    what: str


def _joints(draw: Draw, w: World) -> tuple[Any, bool, str]:
    nq = len(w.lower)
    kind = pick(draw, ("cycle", "cycle", "cycle", "noisy", "slip", "slip", "plan", "random",
                       "nan", "inf", "beyond", "huge", "short", "long", "text", "none",
                       "complex", "ragged", "float32"))
    j = draw.integer(0, nq - 1)
    if kind in ("cycle", "noisy", "nan", "inf", "beyond", "huge", "float32"):
        q = w.cycle[draw.integer(0, len(w.cycle) - 1)].copy()
        if kind == "noisy":
            q[j] += uniform(draw, -0.02, 0.02)
        elif kind == "nan":
            q[j] = math.nan
        elif kind == "inf":
            q[j] = pick(draw, (math.inf, -math.inf))
        elif kind == "beyond":  # clearly past the accepted slack
            q[j] = (w.upper[j] + SLACK + uniform(draw, 0.01, 5.0) if draw.integer(0, 1)
                    else w.lower[j] - SLACK - uniform(draw, 0.01, 5.0))
        elif kind == "huge":
            q[j] = pick(draw, (1e300, -1e300, 1e20))
        elif kind == "float32":
            return q.astype(np.float32), False, kind
        return q, kind in ("nan", "inf", "beyond", "huge"), kind
    if kind == "slip":
        return w.slips[draw.integer(0, len(w.slips) - 1)].copy(), False, kind
    if kind == "plan":
        return ("plan", uniform(draw, 0.0, 1.0)), False, kind  # along the last RECOVER path
    if kind == "random":  # anywhere within the limits: mostly far from the cloud
        f = np.array([uniform(draw, 0.0, 1.0, 1000) for _ in range(nq)])
        return w.lower + f * (w.upper - w.lower), False, kind
    if kind == "short":
        return w.cycle[0][:draw.integer(0, nq - 1)].copy(), True, kind
    if kind == "long":
        return np.concatenate([w.cycle[0], np.zeros(draw.integer(1, 20))]), True, kind
    bad = {"text": "x" * nq, "none": None, "complex": [1 + 1j] * nq,
           "ragged": [[0.0, 0.0]] * (nq - 1) + [[0.0]]}[kind]
    return bad, True, kind


def _imu(draw: Draw) -> tuple[Any, bool, str]:
    kind = pick(draw, ("level", "level", "tilt", "tilt", "big_tilt", "near_unit", "scaled",
                       "zero", "nan", "inf", "short", "long", "text", "none", "digits"))
    roll, pitch = uniform(draw, -0.05, 0.05), uniform(draw, -0.05, 0.05)
    if kind == "level":
        return (1.0, 0.0, 0.0, 0.0), False, kind
    if kind == "big_tilt":
        roll, pitch = uniform(draw, -1.4, 1.4), uniform(draw, -1.4, 1.4)
    q = np.array(quaternion_from_roll_pitch(roll, pitch))
    if kind in ("tilt", "big_tilt"):
        return tuple(q), False, kind
    if kind == "near_unit":
        return tuple(q * uniform(draw, 0.97, 1.03)), False, kind
    if kind == "scaled":  # clearly outside the tolerance
        s = (uniform(draw, 0.0, 1.0 - QUAT_TOL - 0.05) if draw.integer(0, 1)
             else uniform(draw, 1.0 + QUAT_TOL + 0.05, 1e6))
        return tuple(q * s), True, kind
    if kind in ("nan", "inf"):
        q[draw.integer(0, 3)] = math.nan if kind == "nan" else pick(draw, (math.inf, -math.inf))
        return tuple(q), True, kind
    bad = {"zero": (0.0, 0.0, 0.0, 0.0), "short": tuple(q[:draw.integer(0, 3)]),
           "long": (*q, 0.0), "text": "abcd", "none": None, "digits": "1000"}[kind]
    return bad, True, kind


def _roll_pitch(draw: Draw) -> tuple[Any, bool, str]:
    kind = pick(draw, ("small", "small", "big", "nan", "inf", "text", "none"))
    if kind == "small":
        return (uniform(draw, -0.05, 0.05), uniform(draw, -0.05, 0.05)), False, kind
    if kind == "big":
        return (uniform(draw, -1.4, 1.4), uniform(draw, -1.4, 1.4)), False, kind
    bad = {"nan": math.nan, "inf": pick(draw, (math.inf, -math.inf)), "text": "x",
           "none": None}[kind]
    good = uniform(draw, -0.05, 0.05)
    return ((bad, good) if draw.integer(0, 1) else (good, bad)), True, kind


def tick_sequence(draw: Draw, world: World, max_ticks: int = 60) -> list[Tick]:
    """A random sequence of sensor calls (see the module docstring)."""
    clock = 0.0
    ticks = []
    for _ in range(draw.integer(1, max_ticks)):
        stream = pick(draw, ("joints", "joints", "imu", "imu", "imu", "imu_rp", "done"))
        period = 1.0 / RATE["joints" if stream == "joints" else "imu"]
        timing = pick(draw, ("normal",) * 10 + ("same", "near", "back", "gap", "bad"))
        if timing == "normal":
            clock += period * uniform(draw, 0.5, 1.5)
            t: Any = clock
        elif timing == "same":
            t = clock  # a burst: the same timestamp again
        elif timing == "near":
            clock += 1e-9 * draw.integer(1, 1000)
            t = clock
        elif timing == "back":
            t = clock - uniform(draw, 1e-6, 2.0)
        elif timing == "gap":  # the other stream (or both) goes stale
            clock += uniform(draw, 0.06, 3.0)
            t = clock
        else:
            t = pick(draw, (math.nan, math.inf, -math.inf, "soon", None, 1 + 2j))
        if stream == "joints":
            value, bad, what = _joints(draw, world)
        elif stream == "imu":
            value, bad, what = _imu(draw)
        elif stream == "imu_rp":
            value, bad, what = _roll_pitch(draw)
        else:
            value, bad, what = None, False, "done"
        ticks.append(Tick(stream, t, value, bad, f"{stream} {what} t={timing}"))
    return ticks


def _number(t: Any) -> float | None:
    if isinstance(t, bool):
        return None
    try:
        tf = float(t)
    except (TypeError, ValueError):
        return None
    return tf if math.isfinite(tf) else None


@dataclass
class Checker:
    """Feeds ticks to a Stabiliser and checks the decisions against the spec."""

    stab: Stabiliser
    budget: float
    call_times: list[float] = field(default_factory=list)
    kinds: Counter[str] = field(default_factory=Counter)
    violations: list[str] = field(default_factory=list)
    slowest: tuple[float, str] = (0.0, "")  # the largest call time [s] and what it was

    def __post_init__(self) -> None:
        cfg = self.stab.config
        self.timeout = {"joints": cfg.joint_timeout, "imu": cfg.imu_timeout}
        self.last = {"joints": -math.inf, "imu": -math.inf}
        self.q: np.ndarray | None = None
        self.rp: tuple[float, float] | None = None
        self.plan: np.ndarray | None = None
        self.lower = np.asarray(self.stab.cache.model.lower)
        self.upper = np.asarray(self.stab.cache.model.upper)

    def _call(self, tick: Tick, value: Any) -> Decision | None:
        s = self.stab
        t0 = time.perf_counter()
        try:
            if tick.stream == "joints":
                d = s.on_joints(tick.t, value)
            elif tick.stream == "imu":
                d = s.on_imu(tick.t, value)
            elif tick.stream == "imu_rp":
                d = s.on_imu_roll_pitch(tick.t, *value)
            else:
                d = s.on_path_done(tick.t)
        except BaseException as exc:  # the property under test: nothing escapes
            self.violations.append(f"{tick.what}: raised {type(exc).__name__}: {exc}")
            return None
        dt = time.perf_counter() - t0
        self.call_times.append(dt)
        if dt > self.slowest[0]:
            self.slowest = (dt, f"{tick.what} -> {getattr(d, 'kind', d)} "
                                f"{getattr(d, 'reason', '')}")
        if dt > self.budget:
            self.violations.append(f"{tick.what}: took {dt * 1e3:.1f} ms > "
                                   f"{self.budget * 1e3:.0f} ms")
        if not isinstance(d, Decision) or not isinstance(d.kind, Kind):
            self.violations.append(f"{tick.what}: returned {d!r}")
            return None
        self.kinds[d.kind.value] += 1
        return d

    def _fresh(self, t: float, streams: tuple[str, ...]) -> bool | None:
        """Both streams present and fresh at t (None: too close to a timeout to say)."""
        for name in streams:
            age = t - self.last[name]
            if abs(age - self.timeout[name]) < 1e-9:
                return None
            if age > self.timeout[name]:
                return False
        return True

    def feed(self, tick: Tick) -> Decision | None:
        value = tick.value
        if isinstance(value, tuple) and value and value[0] == "plan":
            plan = self.plan if self.plan is not None else self.stab.cache.cycle_q[:2]
            value = plan[min(len(plan) - 1, int(value[1] * len(plan)))].copy()
        t = _number(tick.t)
        stream = "imu" if tick.stream == "imu_rp" else tick.stream
        if tick.stream == "done":
            accepted = t is not None
        else:
            accepted = t is not None and t > self.last[stream] and not tick.bad_value
        q, rp = self.q, self.rp
        if accepted and tick.stream == "joints":
            q = np.asarray(value, dtype=float).reshape(-1)
        elif accepted and tick.stream == "imu":
            w, x, y, z = (float(v) for v in value)
            n = math.sqrt(w * w + x * x + y * y + z * z)
            rp = roll_pitch_from_quaternion(w / n, x / n, y / n, z / n)
        elif accepted and tick.stream == "imu_rp":
            rp = roll_pitch_from_quaternion(*quaternion_from_roll_pitch(*value))
        d = self._call(tick, value)
        if d is None:
            return None
        if accepted and tick.stream != "done":
            self.last[stream] = t  # type: ignore[assignment]
            self.q, self.rp = q, rp
        fresh = (self._fresh(t, ("joints", "imu")) if accepted and q is not None
                 and rp is not None else False)
        if d.kind is Kind.FAULT and d.reason.startswith("internal error"):
            self.violations.append(f"{tick.what}: {d.reason}")
        if fresh is False and d.kind is not Kind.FAULT:
            why = "bad sample" if not accepted else "stale or missing stream"
            self.violations.append(f"{tick.what}: {d.kind.value} on a {why} ({d.reason})")
        if d.kind is Kind.CONTINUE and fresh and self.inside(self.q, *self.rp) is False:  # type: ignore[arg-type, misc]
            self.violations.append(f"{tick.what}: continue outside M_constr")
        if d.kind is Kind.RECOVER:
            path, times = d.path, d.times
            ok = (path is not None and times is not None and np.all(np.isfinite(path))
                  and np.all(path >= self.lower) and np.all(path <= self.upper)
                  and times[0] == 0.0 and np.all(np.diff(times) > 0))
            if not ok:
                self.violations.append(f"{tick.what}: malformed recovery path")
            self.plan = path
        return d

    def inside(self, q: np.ndarray, roll: float, pitch: float) -> bool | None:
        """q (nq,) with the IMU's roll and pitch [rad] inside M_constr in the stabiliser's
        mode, on level ground: the tips rotated by a rotation built here, each coordinate
        against its outer cuboid (widened by the stabiliser's motion allowance), the angles
        against Theta (not the detector's code). None within 1e-9 of a boundary."""
        c = self.stab.cmap.constraints
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        rot_x = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
        rot_y = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        tips = self.stab.cache.model.tips_in_body(q[None])[0] @ (rot_y @ rot_x).T
        half = np.tile(c.outer_half, (len(tips), 1))
        widening = self.stab.cuboid_widening  # the motion's allowance, while walking
        if widening is not None:
            half[:, :2] += widening
        use = []
        if c.mode != "orientation":
            use.append(float(np.max(np.abs(tips - c.centres_in_local) / half)))
        if c.mode != "tips":
            use += [abs(roll) / c.roll_limit, abs(pitch) / c.pitch_limit]
        worst = max(use)
        return None if abs(worst - 1.0) < 1e-9 else worst <= 1.0

    def run(self, ticks: list[Tick]) -> None:
        """Feed every tick. Python's cyclic garbage collector is held off meanwhile: in a
        process full of the harness's objects (Hypothesis keeps every example's data) a
        full collection takes ~0.5 s and would be billed to whichever call it lands in. A
        robot process is small (the long walk: collections of ~1 ms, GC on) and should
        collect off the control path too (``gc.freeze()`` after loading, for example)."""
        enabled = gc.isenabled()
        gc.disable()
        try:
            for tick in ticks:
                self.feed(tick)
        finally:
            if enabled:
                gc.enable()

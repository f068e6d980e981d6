"""The steady gait cycle in a logged joint stream (``hexcache record-cycle --from-bag``). Steps
(details and limits in docs/bags.md): the stream is resampled onto a uniform grid; the period is
the first lag whose autocorrelation is near the best, refined by least squares on the raw
samples; the steady part is the longest stretch that both moves and repeats itself one period
later; the phase origin is where tripod 0 touches down, found from the first harmonic of the
tripods' tip-height difference in B; the cycles of the steady part are averaged at the output
phases ``k / n`` (linear interpolation of the raw samples)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

from hexcache.bags.reader import DEFAULT_JOINT_TOPIC, Progress, open_bag
from hexrun.cycle import Cycle
from hexrun.errors import CycleError
from hexrun.model.kinematics import HexapodModel

MIN_CYCLES = 3
"""Fewest whole steady cycles a stream must hold."""


@dataclass(frozen=True)
class CycleFit:
    """How the cycle was found.

    Attributes:
        period: the gait period [s].
        cycles: steady cycles averaged.
        t_start, t_end: the steady stretch used [s, the stream's clock].
        spread: RMS deviation of the steady samples from the fitted cycle [rad].
    """

    period: float
    cycles: int
    t_start: float
    t_end: float
    spread: float


def extract_cycle(t: np.ndarray, q: np.ndarray, model: HexapodModel,
                  tripods: tuple[tuple[str, ...], tuple[str, ...]], samples: int,
                  *, min_period: float = 0.2) -> tuple[Cycle, CycleFit]:
    """The steady cycle of a joint stream.

    Args:
        t: (m,) strictly increasing sample times [s]. q: (m, nq) joint angles [rad], the
            model's joint order.
        model: the robot model (tip heights for the phase origin).
        tripods: the gait's two leg groups; phase 0 is where ``tripods[0]`` touches down.
        samples: samples n of the cycle written.
        min_period: shortest period considered [s].

    Raises:
        CycleError: too short a stream, no repeating motion, fewer than MIN_CYCLES steady
            cycles, or tripods whose tips do not alternate.
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if len(t) < 16 or q.shape != (len(t), model.nq):
        raise CycleError(f"a joint stream of at least 16 samples of {model.nq} joints is "
                         f"needed, got {q.shape}")
    dt = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1], dt)
    qg = _resample(t, q, grid)  # (g, nq)
    period = _period_guess(qg, dt, min_period)
    lo, hi = _steady(grid, qg, t, q, period)
    period = _refine(t, q, period, lo, hi - period, dt)
    lo, hi = _steady(grid, qg, t, q, period)
    n_cycles = int((hi - lo) / period + 1e-9)
    if n_cycles < MIN_CYCLES:
        raise CycleError(f"the joint stream repeats steadily for {hi - lo:.1f} s only "
                         f"({n_cycles} cycles of {period:.3f} s); {MIN_CYCLES} are needed")
    inside = (t >= lo) & (t <= lo + n_cycles * period)
    ts, qs = t[inside], q[inside]
    period = float(minimize_scalar(lambda p: _fourier_fit((ts - lo) / p % 1.0, qs)[1],
                                   bounds=(period - dt / 2, period + dt / 2),
                                   method="bounded", options={"xatol": 1e-7}).x)
    coef, spread = _fourier_fit((ts - lo) / period % 1.0, qs)
    phase = np.arange(samples) / samples
    shift = _phase_origin(_evaluate(coef, phase), model, tripods)
    mean = _evaluate(coef, (phase + shift) % 1.0)
    cycle = Cycle(phase=phase, time=phase * period, q=mean,
                  joint_names=tuple(model.joint_names), period=period)
    return cycle, CycleFit(period, n_cycles, lo, lo + n_cycles * period, spread)


def _resample(t: np.ndarray, q: np.ndarray, at: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(at, t, q[:, j]) for j in range(q.shape[1])], axis=1)


def _period_guess(qg: np.ndarray, dt: float, min_period: float) -> float:
    """The first autocorrelation peak near the best one (FFT, normalised per lag)."""
    x = qg - qg.mean(axis=0)
    g = len(x)
    size = 1 << math.ceil(math.log2(2 * g))
    spec = np.fft.rfft(x, size, axis=0)
    acf = np.fft.irfft((spec * spec.conj()).real.sum(axis=1), size)[:g]
    energy = np.cumsum((x * x).sum(axis=1))
    lags = np.arange(g)
    head = energy[g - 1 - lags]  # sum over the first g - k samples
    tail = energy[-1] - np.concatenate([[0.0], energy[:-1]])[lags]  # the last g - k
    with np.errstate(divide="ignore", invalid="ignore"):
        r = acf / np.sqrt(head * tail)
    k_lo, k_hi = max(1, int(min_period / dt)), g // 2
    if k_hi <= k_lo or not np.isfinite(r[k_lo:k_hi]).any():
        raise CycleError(f"the joint stream ({g * dt:.1f} s) is too short to find a period")
    seg = np.nan_to_num(r[k_lo:k_hi], nan=-1.0)
    # the first lag past the first dip whose correlation is within 10 % of the best
    dip = int(np.argmax(seg < 0.5 * seg.max())) if (seg < 0.5 * seg.max()).any() else 0
    best = seg[dip:].max()
    if best < 0.5:
        raise CycleError(f"no repeating motion in the joint stream (best autocorrelation "
                         f"{best:.2f} at periods {k_lo * dt:.2f}-{k_hi * dt:.1f} s)")
    k = dip + int(np.argmax(seg[dip:] >= 0.9 * best))
    while k + 1 < len(seg) and seg[k + 1] > seg[k]:  # climb to the local peak
        k += 1
    return (k_lo + k) * dt


def _mismatch(t: np.ndarray, q: np.ndarray, period: float, a: float, b: float) -> float:
    """Mean squared difference of the stream and itself one period later over [a, b]."""
    at = t[(t >= a) & (t <= b)]
    if len(at) < 4:
        return math.inf
    return float(np.mean((_resample(t, q, at + period) - _resample(t, q, at)) ** 2))


def _refine(t: np.ndarray, q: np.ndarray, guess: float, a: float, b: float,
            dt: float) -> float:
    """Least-squares period near ``guess`` (a grid over +-dt, then a parabola)."""
    cands = guess + np.linspace(-dt, dt, 41)
    err = np.array([_mismatch(t, q, p, a, b) for p in cands])
    i = int(np.clip(np.argmin(err), 1, len(cands) - 2))
    y0, y1, y2 = err[i - 1:i + 2]
    denom = y0 - 2 * y1 + y2
    step = cands[1] - cands[0]
    offset = 0.5 * (y0 - y2) / denom if denom > 0 else 0.0
    return float(cands[i] + np.clip(offset, -1.0, 1.0) * step)


def _steady(grid: np.ndarray, qg: np.ndarray, t: np.ndarray, q: np.ndarray,
            period: float) -> tuple[float, float]:
    """The longest stretch [lo, hi] that moves and repeats one period later."""
    ahead = _resample(t, q, grid + period)
    inside = grid + period <= t[-1]
    err = np.sqrt(((ahead - qg) ** 2).sum(axis=1))
    k = max(1, round(period / (grid[1] - grid[0])))
    span = _window_range(qg, k)  # (g,) joint range over the next period
    moving = span > 0.2 * np.percentile(span[inside], 95)
    ref = err[inside & moving]
    if ref.size == 0:
        raise CycleError("no moving stretch in the joint stream")
    steady = inside & moving & (err <= 3.0 * np.median(ref) + 1e-12)
    best, run, start, best_start = 0, 0, 0, 0
    for i, s in enumerate(steady):
        run = run + 1 if s else 0
        if run == 1:
            start = i
        if run > best:
            best, best_start = run, start
    if best == 0:
        raise CycleError("no steady stretch in the joint stream")
    lo = float(grid[best_start])
    return lo, float(grid[best_start + best - 1] + period)


def _window_range(x: np.ndarray, k: int) -> np.ndarray:
    """Largest joint range (max - min) over the window [i, i + k) for every i."""
    g = len(x)
    out = np.zeros(g)
    for j in range(x.shape[1]):
        col = x[:, j]
        pad = np.concatenate([col, np.full(k, col[-1])])
        view = np.lib.stride_tricks.sliding_window_view(pad, k)[:g]
        out = np.maximum(out, view.max(axis=1) - view.min(axis=1))
    return out


HARMONICS = 20
"""Most harmonics of the cycle's Fourier fit (the gait's joint paths are smooth but for the
velocity steps at lift-off and touch-down; 15-20 fit the default gait best)."""


def _basis(phase: np.ndarray, k: int) -> np.ndarray:
    """(n, 2k + 1): 1, cos(2 pi j phase), sin(2 pi j phase) for j = 1..k."""
    arg = 2 * np.pi * phase[:, None] * np.arange(1, k + 1)[None, :]
    return np.concatenate([np.ones((len(phase), 1)), np.cos(arg), np.sin(arg)], axis=1)


def _fourier_fit(phase: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares periodic fit q(phase) of every joint, and the RMS residual [rad].

    The samples of all cycles together cover the phase densely (a sensor rate that is not
    a multiple of the gait frequency shifts them from cycle to cycle), so the fit averages
    the cycles and removes quantisation noise without the chord error of interpolating."""
    distinct = len(np.unique(np.round(phase, 6)))
    k = max(1, min(HARMONICS, distinct // 3))
    basis = _basis(phase, k)
    coef = np.linalg.lstsq(basis, q, rcond=None)[0]  # (2k + 1, nq)
    residual = q - basis @ coef
    return coef, float(np.sqrt(np.mean(residual ** 2)))


def _evaluate(coef: np.ndarray, phase: np.ndarray) -> np.ndarray:
    return _basis(phase, (coef.shape[0] - 1) // 2) @ coef


def _phase_origin(cycle_q: np.ndarray, model: HexapodModel,
                  tripods: tuple[tuple[str, ...], tuple[str, ...]]) -> float:
    """Phase (in the cycle's own phase) where tripod 0 touches down: tripod 1's tips are
    up (in B) while tripod 0 stands, s = z_1 - z_0 ~ A sin(2 pi (phase - origin))."""
    legs = list(model.leg_names)
    z = model.tips_in_body(cycle_q)[:, :, 2]  # (n, L)
    groups = [[legs.index(leg) for leg in g] for g in tripods]
    s = z[:, groups[1]].mean(axis=1) - z[:, groups[0]].mean(axis=1)
    n = len(s)
    c1 = np.sum(s * np.exp(-2j * np.pi * np.arange(n) / n))
    if abs(c1) / n < 1e-4:  # [m]: under 0.2 mm of alternating lift
        raise CycleError("the tripods' tips do not alternate up and down: cannot find "
                         "where tripod 0 touches down")
    return float((-0.5 * np.pi - np.angle(c1)) / (2 * np.pi) % 1.0)


def cycle_from_bag(path: Path, model: HexapodModel,
                   tripods: tuple[tuple[str, ...], tuple[str, ...]], samples: int, *,
                   joint_topic: str = DEFAULT_JOINT_TOPIC, allow_extra: bool = False,
                   progress: Progress | None = None) -> tuple[Cycle, CycleFit]:
    """The steady cycle of a bag's joint topic (see :func:`extract_cycle`).

    Raises:
        BagError: the bag or its joint topic cannot be used.
        CycleError: no steady cycle in it.
    """
    with open_bag(path, model.joint_names, joint_topic=joint_topic, imu_topic=None,
                  allow_extra=allow_extra) as streams:
        got = [(s.t, s.value) for s in streams.samples(progress)]
    t = np.array([g[0] for g in got])
    q = np.array([g[1] for g in got]).reshape(len(got), model.nq)
    try:
        return extract_cycle(t, q, model, tripods, samples)
    except CycleError as exc:
        raise CycleError(f"{path}: {joint_topic}: {exc}") from exc

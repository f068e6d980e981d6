"""The compiled step of the tracker's pair monitor (numba, optional): one joint sample of
:meth:`hexrun.detect.pairs.PairMonitor.update` up to its travel and speed, in one call instead
of about thirty small numpy calls. The arithmetic is the numpy code's, operation by operation
and in its order (a distance's squares summed x, y, z; the rate fit's sums over the ring in
slot order, as numpy's sums and products of fewer than 8 terms take them), so the results are
the same bits (tests/test_pair_kernel.py); the blame, rare, stays numpy. Plain Python here
(no numba import): :func:`hexrun.kernels.compiled` compiles it in place.
"""

from __future__ import annotations

import math

import numpy as np

KERNELS = ("pair_step",)
"""The functions :func:`hexrun.kernels.compiled` compiles."""


def pair_step(t: float, tips: np.ndarray, down: np.ndarray, cycle_tips: np.ndarray,
              started: bool, slot: int, full: bool, ref: np.ndarray, since: np.ndarray,
              judged: np.ndarray, times: np.ndarray, changes: np.ndarray, dist: np.ndarray,
              both: np.ndarray, was_down: np.ndarray, touchdown_error: np.ndarray,
              speed_pair: np.ndarray, travel: np.ndarray, speed: np.ndarray) -> bool:
    """One sample at ``t`` [s] of tips (L, 3) [m] with the feet judged down (L,) and the
    cycle's tips (L, 3); ``started`` as the monitor holds it after ``and locked``; ``slot`` the
    ring slot; ``full`` the ring holds ``rate_samples`` samples after this one. Updates the
    monitor's arrays in place, writes the pair speeds, travel and speed; returns ``started``
    after the sample."""
    n_legs = tips.shape[0]
    for i in range(n_legs):
        for j in range(n_legs):
            d0 = tips[i, 0] - tips[j, 0]
            d1 = tips[i, 1] - tips[j, 1]
            d2 = tips[i, 2] - tips[j, 2]
            dist[i, j] = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            both[i, j] = down[i] and down[j]
    any_down = False
    for i in range(n_legs):
        if down[i] and not was_down[i]:  # put down
            for k in range(3):
                touchdown_error[i, k] = tips[i, k] - cycle_tips[i, k]
        was_down[i] = down[i]
        any_down = any_down or down[i]
    for i in range(n_legs):
        for j in range(n_legs):
            if both[i, j] and since[i, j] == 0:  # a new pair: its reference
                ref[i, j] = dist[i, j]
                judged[i, j] = started
            since[i, j] = (since[i, j] + 1) * (1 if both[i, j] else 0)
    started = started or any_down
    times[slot] = t
    for i in range(n_legs):
        for j in range(n_legs):
            change = dist[i, j] - ref[i, j]
            changes[slot, i, j] = change if both[i, j] and judged[i, j] else 0.0
    n = times.shape[0]
    den = 0.0
    if full:
        mean = times[0]
        for k in range(1, n):
            mean += times[k]
        mean = mean / n
        for k in range(n):
            c = times[k] - mean
            den += c * c
    for i in range(n_legs):
        for j in range(n_legs):
            v = 0.0
            if full and den > 0.0 and since[i, j] >= n:  # a pair down for the whole fit
                for k in range(n):
                    v += (times[k] - mean) * changes[k, i, j]
                v = v / den
            speed_pair[i, j] = v
    for i in range(n_legs):
        a = b = 0.0
        for j in range(n_legs):
            a = max(a, abs(changes[slot, i, j]))
            b = max(b, abs(speed_pair[i, j]))
        travel[i], speed[i] = a, b
    return started

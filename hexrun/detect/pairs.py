"""The supporting feet against each other: pair references, the rate fit and the blame.

Feet on the ground do not move against each other, so the distance between two supporting
tips (in B, from the joints alone) stays what it was when the later of the two was put down.
A foot whose distance to another supporting foot has changed by more than the travel limit,
or changes faster than the speed limit, is *over*; the slipped foot is the one whose motion
explains the changed distances (:meth:`PairMonitor.blame`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class PairStep(NamedTuple):
    """One joint sample's pairs.

    Attributes:
        legs: the legs judged to have slipped, the likeliest first (empty: none over).
        travel: (L,) for each supporting foot, the largest change of its distance to another
            supporting foot since both were down [m] (0: not supporting, or alone).
        speed: (L,) the largest rate of such a change, over the last samples [m/s].
    """

    legs: tuple[int, ...]
    travel: np.ndarray
    speed: np.ndarray


class PairMonitor:
    """The distances between the supporting feet, remembered when the later foot of each
    pair went down, and their rate of change (least-squares slope over the last
    ``rate_samples`` samples).

    Args:
        n_legs: L. rate_samples: samples in the rate fit (>= 2).
        travel_limit: [m]. speed_limit: [m/s].
        compiled: take each sample's step with the compiled kernel
            (:mod:`hexrun.kernels.pairs`, the same bits) instead of the numpy code (the
            reference); construction then compiles it, or loads it from numba's cache.
    """

    def __init__(self, n_legs: int, rate_samples: int, travel_limit: float,
                 speed_limit: float, *, compiled: bool = False) -> None:
        self.rate_samples = int(rate_samples)
        self.travel_limit, self.speed_limit = float(travel_limit), float(speed_limit)
        self._ref = np.zeros((n_legs, n_legs))  # pair distances when both went down [m]
        self._since = np.zeros((n_legs, n_legs), dtype=np.int64)  # samples both down
        self._judged = np.zeros((n_legs, n_legs), dtype=bool)  # referenced at a touchdown
        self._started = False  # some foot was down since the last reset
        self._times = np.zeros(self.rate_samples)  # ring buffers of the rate fit
        self._changes = np.zeros((self.rate_samples, n_legs, n_legs))
        self._diff = np.zeros((n_legs, n_legs, 3))  # scratch of update()
        self._dist = np.zeros((n_legs, n_legs))
        self._both = np.zeros((n_legs, n_legs), dtype=bool)
        self._was_down = np.zeros(n_legs, dtype=bool)
        self._touchdown_error = np.zeros((n_legs, 3))  # tip - cycle tip when put down [m]
        self._step = None
        self.reset()
        if compiled:
            from hexrun.kernels import compiled as kernels

            self._step = kernels()[2].pair_step
            self._down = np.zeros(n_legs, dtype=bool)  # the kernel's copy of ``down``
            self._speed_pair = np.zeros((n_legs, n_legs))
            self.update(0.0, np.zeros((n_legs, 3)), self._down, np.zeros((n_legs, 3)), False)
        self.reset()  # (after the compiling call: no foot was down, nothing else is kept)

    def set_limits(self, travel_limit: float, speed_limit: float) -> None:
        """Judge from the next sample on with these limits [m], [m/s] (``math.inf``: none
        is over); both paths compare with them alike (:meth:`_step_of`)."""
        self.travel_limit, self.speed_limit = float(travel_limit), float(speed_limit)

    def judging(self) -> bool:
        """The latest sample judged some pair (both feet down, referenced at a touchdown)."""
        judged = np.logical_and(self._both, self._judged)
        return int(judged.sum()) > int(np.trace(judged))  # a foot with itself is no pair

    def reset(self) -> None:
        """Forget the distances (the robot left its cycle)."""
        self._count = 0
        self._since[:] = 0
        self._judged[:] = False
        self._started = False
        self._was_down[:] = False  # its own buffer: ``down`` may be the schedule's row

    def update(self, t: float, tips: np.ndarray, down: np.ndarray, cycle_tips: np.ndarray,
               locked: bool) -> PairStep:
        """The pairs at joint sample time ``t`` [s]: its foot tips (L, 3) in B [m], the feet
        judged as supporting ``down`` (L,), the cycle's tips at its sample (L, 3) [m], and
        whether the phase is locked (a new lock starts afresh)."""
        if self._step is not None:
            return self._compiled_update(t, tips, down, cycle_tips, locked)
        self._started = self._started and locked
        diff = np.subtract(tips[:, None, :], tips[None, :, :], out=self._diff)
        np.multiply(diff, diff, out=diff)
        dist = np.sqrt(np.add.reduce(diff, axis=2, out=self._dist), out=self._dist)  # (L, L)
        both = np.logical_and(down[:, None], down[None, :], out=self._both)
        put_down = down > self._was_down
        if put_down.any():
            self._touchdown_error[put_down] = (tips - cycle_tips)[put_down]
        np.copyto(self._was_down, down)  # a copy: reset() must not write into ``down``
        since = self._since
        new = np.logical_and(both, since == 0)
        if new.any():
            self._ref[new] = dist[new]
            # a pair first seen down together at the lock (or at a resume) was not
            # referenced at a touchdown: the load on its feet has changed since, and it is
            # judged only from the next touchdown of either foot on
            self._judged[new] = self._started
        self._started = self._started or bool(down.any())
        since += 1
        since *= both  # samples both down, 0 when not
        slot = self._count % self.rate_samples
        self._times[slot] = t
        change = np.subtract(dist, self._ref, out=self._changes[slot])  # (L, L) [m]
        np.copyto(change, 0.0, where=~np.logical_and(both, self._judged))
        self._count += 1
        if self._count >= self.rate_samples:
            speed_pair = self._rate()
            speed_pair[since < self.rate_samples] = 0.0  # a pair down for the whole fit
        else:
            speed_pair = np.zeros_like(dist)
        travel = np.abs(change).max(axis=1)
        speed = np.abs(speed_pair).max(axis=1)
        return self._step_of(tips, cycle_tips, change, speed_pair, travel, speed)

    def _compiled_update(self, t: float, tips: np.ndarray, down: np.ndarray,
                         cycle_tips: np.ndarray, locked: bool) -> PairStep:
        """:meth:`update` by the compiled kernel (one call; the same arrays and bits)."""
        self._down[:] = down  # one writable bool array type for the kernel
        slot = self._count % self.rate_samples
        self._count += 1
        travel, speed = np.empty(len(self._down)), np.empty(len(self._down))
        self._started = self._step(  # type: ignore[misc]
            float(t), np.ascontiguousarray(tips, dtype=np.float64), self._down,
            np.ascontiguousarray(cycle_tips, dtype=np.float64), self._started and locked, slot,
            self._count >= self.rate_samples, self._ref, self._since, self._judged,
            self._times, self._changes, self._dist, self._both, self._was_down,
            self._touchdown_error, self._speed_pair, travel, speed)
        return self._step_of(tips, cycle_tips, self._changes[slot], self._speed_pair, travel,
                             speed)

    def _step_of(self, tips: np.ndarray, cycle_tips: np.ndarray, change: np.ndarray,
                 speed_pair: np.ndarray, travel: np.ndarray, speed: np.ndarray) -> PairStep:
        legs: tuple[int, ...] = ()
        if travel.max() > self.travel_limit or speed.max() > self.speed_limit:
            drift = tips - cycle_tips - self._touchdown_error  # (L, 3) in B
            legs = self.blame(change, speed_pair, travel, speed,
                              np.sqrt((drift * drift).sum(axis=1)))  # rare: which legs
        return PairStep(legs, travel, speed)

    def blame(self, change: np.ndarray, speed_pair: np.ndarray, travel: np.ndarray,
              speed: np.ndarray, drift: np.ndarray) -> tuple[int, ...]:
        """The over legs that explain the over pairs, the likeliest first: a slipped foot
        changes its distances to the others and leaves theirs among themselves alone. Each
        over leg is scored by the largest change (relative to the limits) among the pairs
        it is *not* in; a leg scoring under half its own largest change explains the rest,
        and the best explainers lead. With three feet down one changed distance is explained
        by either of its feet: the one that has drifted from the cycle's tip (in B, since it
        was put down; ``drift`` (L,) [m]) leads. Legs that all fail to explain (two feet
        slipping) are returned by their own change."""
        size = np.maximum(np.abs(change) / self.travel_limit, np.abs(speed_pair) / self.speed_limit)
        own = size.max(axis=1)  # (L,) relative to the limits
        over = np.flatnonzero((travel > self.travel_limit) | (speed > self.speed_limit))
        scores = []
        for i in over:
            rest = np.delete(np.delete(size, i, axis=0), i, axis=1)
            scores.append(float(rest.max()) if rest.size else 0.0)
        order = sorted(range(len(over)), key=lambda k: (
            round(scores[k] - own[over[k]], 6), -drift[over[k]]))
        explain = [int(over[k]) for k in order if scores[k] < own[over[k]] / 2]
        return tuple(explain) if explain else tuple(int(over[k]) for k in order)

    def _rate(self) -> np.ndarray:
        """(L, L) least-squares slope of each pair's distance change over the ring [m/s].

        Every sum is taken in slot order, one term after the other (what numpy's sum, dot
        and matmul do for the default 3 samples; spelt out so that longer fits do not depend
        on a BLAS's order, and the compiled kernel gives the same bits)."""
        times = self._times.tolist()
        mean = times[0]
        for v in times[1:]:
            mean += v
        t = [v - mean / len(times) for v in times]
        den = 0.0
        for v in t:
            den += v * v
        n_legs = self._changes.shape[1]
        if den <= 0.0:
            return np.zeros((n_legs, n_legs))
        # the mean of the changes cancels (sum t = 0): slope = sum_k t_k c_k / sum t^2
        slope = t[0] * self._changes[0]
        for k in range(1, len(t)):
            slope = slope + t[k] * self._changes[k]
        return slope / den

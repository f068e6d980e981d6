"""Algorithm 1's neighbourhood query at a cost that does not grow with the cloud P.

For every sample c_i of the gait cycle the artefact was built around, a *pool* holds the
KD-tree leaves that meet the ball of radius R around c_i (R = ``scale`` x r), found once,
when the stabiliser starts. While the robot walks, c_current lies near its cycle: when its
nearest cycle sample c_i is within R - r of it, every point within r of c_current lies in
c_i's pool (triangle inequality), and the KD query searches only the pool's leaves, so the
answer is the same. Farther from the cycle, the caller asks the whole KD-tree. A pool
holds at most ``leaves`` leaves: a bigger neighbourhood (a denser cache) keeps a uniform
random subset of them (seeded), so the tick's cost is bounded whatever the number of
points, and the list is drawn from the points of that subset (docs/runtime.md, "The
list's query").
"""

from __future__ import annotations

import math

import numpy as np

from hexrun.config.runtime import RuntimeConfig
from hexrun.cycle.search import CycleSearch
from hexrun.errors import ConfigError
from hexrun.index import KDIndex

_ROUND = 1e-9
"""[-] relative slack of the coverage test against rounding in the distances."""


class PhasePools:
    """Pools of P around each cycle sample (see the module docstring).

    Args:
        index: KD-tree over P. cycle_q: (n, nq) the gait cycle [rad].
        radius: r [rad]. scale: R / r (> 1). leaves: most KD-tree leaves per pool (>= 1).
        seed: seed of the subsets of oversized pools.
    """

    def __init__(self, index: KDIndex, cycle_q: np.ndarray, radius: float, scale: float,
                 leaves: int, seed: int = 0) -> None:
        if not (scale > 1 and leaves >= 1 and radius > 0):
            raise ConfigError("runtime.list_pool_scale", (scale, leaves), "a scale > 1 and "
                              "at least one leaf")
        self._index = index
        self._search = CycleSearch(cycle_q)
        self.radius = float(radius)
        self.pool_radius = float(radius) * float(scale)  # R [rad]
        # c_current within `reach` of c_i: its r-ball lies inside c_i's R-ball
        self.reach = (self.pool_radius - self.radius) * (1.0 - _ROUND)  # [rad]
        rng = np.random.default_rng(seed)
        self._regions = []
        self.subsampled = 0  # pools cut to `leaves`
        for c in self._search.cycle_q:
            region = index.region(c, self.pool_radius)
            if len(region.leaves) > leaves:  # a uniform subset of the leaves
                region = region.subset(np.sort(rng.permutation(len(region.leaves))[:leaves]))
                self.subsampled += 1
            self._regions.append(region)
        self._last = -1  # the cycle sample of the last query answered
        self.answered = 0  # queries answered from a pool
        self.missed = 0  # queries left to the whole KD-tree (too far from the cycle)

    @classmethod
    def configured(cls, index: KDIndex, cycle_q: np.ndarray, config: RuntimeConfig
                   ) -> PhasePools | None:
        """The pools a runtime config asks for (``list_pool_scale``, ``list_pool_leaves``,
        ``radius``, ``seed``); None when it turns them off or there is no cycle."""
        if not (config.list_pool_scale > 0 and len(cycle_q)):
            return None
        return cls(index, cycle_q, config.radius, config.list_pool_scale,
                   config.list_pool_leaves, config.seed)

    @property
    def exact(self) -> bool:
        """Every pool holds its whole neighbourhood: answers equal the KD query's."""
        return self.subsampled == 0

    @property
    def last_sample(self) -> int:
        """The cycle sample whose pool answered the last query (-1: none yet)."""
        return self._last

    def leaf_counts(self) -> np.ndarray:
        """(n,) KD-tree leaves per pool."""
        return np.array([len(g.leaves) for g in self._regions])

    def query(self, x: np.ndarray, r: float, hint: int | None = None) -> np.ndarray | None:
        """The indices (sorted int64) of the pool's points within ``r`` [rad] of ``x``
        (nq,) [rad]; None when ``x`` is too far from the cycle for its pool to cover its
        r-ball, or ``r`` exceeds the pools' r (the caller asks the whole KD-tree).
        ``hint``: a cycle sample likely to cover ``x`` (the tracker's phase), tried first."""
        if not r <= self.radius:
            self.missed += 1
            return None
        i = -1
        if hint is not None and 0 <= hint < self._search.n:
            d = self._search.cycle_q[hint] - x
            i = self._covered(int(hint), float(d @ d))
        if i < 0:
            i = self._covering(x)
        if i < 0:
            self.missed += 1
            return None
        self.answered += 1
        return self._index.query_radius(x, r, self._regions[i])

    def _covering(self, x: np.ndarray) -> int:
        """A cycle sample within ``reach`` of ``x``: the nearest within a window around the
        last one found, else the nearest of the whole cycle; -1 if that is too far."""
        if self._last >= 0 and self._search.windowed:
            i = self._covered(*self._search.window(x, self._last)[:2])
            if i >= 0:
                return i
        return self._covered(*self._search.whole(x))

    def _covered(self, sample: int, d2: float) -> int:
        """``sample`` (remembered as the last one) if its squared distance ``d2`` [rad^2]
        from the query is within ``reach``, else -1 (also for NaN)."""
        if not math.sqrt(d2) <= self.reach:
            return -1
        self._last = sample
        return sample

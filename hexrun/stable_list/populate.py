"""The list A of stable-configuration sets (paper, Algorithm 1) and its Algorithm 2 order.

While the robot is stable, every new configuration c_current adds one set to A: up to k
points of P drawn at random from those within radius r of c_current (``samplePointcloud``
and ``randomSelect``), followed by c_current itself (``P^k.append(c_current)``). A keeps
only the newest ``max_sets`` sets in a preallocated ring buffer, so memory is constant
however long the robot walks.

Recovery (Algorithm 2) walks the sets newest first and, within a set, the members in
order. Note: the paper's Algorithm 2 moves to the previous set when ``setIndex = k``,
which never reaches the appended c_current (index k of a set of k + 1): it only ever
recovers to points of P, which lie in M_stable. We keep that order for the points of P of
every set, and try the appended c_currents (newest first) only after all of them, as a last
resort: a c_current is a configuration the robot actually held, but only inside M_constr,
often close to its boundary (the last one before a detection is usually the slip already
under way), which is what the paper's M_stable is there to avoid. Measured in the slip
experiment (docs/experiments.md, section 3): trying each set's c_current right after its
points made the robot return to the slipping configuration and re-detect, 2.7 attempts per
recovery against 1.9.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from hexrun.index import KDIndex
from hexrun.stable_list.pools import PhasePools


class Candidate(NamedTuple):
    """A configuration to recover to: ``q`` (nq,) [rad], which set (0 = newest when the
    walk started) and which member of it; ``from_cloud`` is False for an appended
    c_current."""

    q: np.ndarray
    set_age: int
    member: int
    from_cloud: bool


class StableList:
    """Bounded list A of stable sets.

    Args:
        index: KD-tree over the point cloud P.
        points: (N, nq) the point cloud P [rad].
        radius: r [rad]. k: points drawn per set. max_sets: sets kept.
        rng: random generator for randomSelect.
        pools: answer the radius query from the pools around the cycle when they cover
            c_current (the KD-tree otherwise); None: the KD-tree always.
    """

    def __init__(self, index: KDIndex, points: np.ndarray, radius: float, k: int,
                 max_sets: int, rng: np.random.Generator, pools: PhasePools | None = None
                 ) -> None:
        self._index, self._points, self.pools = index, points, pools
        self.radius, self.k, self.max_sets = float(radius), int(k), int(max_sets)
        self._rng = rng
        nq = points.shape[1]
        self._sets = np.zeros((self.max_sets, self.k + 1, nq))  # ring buffer of sets
        self._sizes = np.zeros(self.max_sets, dtype=np.int64)  # members, c_current included
        self._head = 0  # slot of the next set
        self._count = 0  # sets held
        self.appended = 0  # sets ever appended

    def __len__(self) -> int:
        return self._count

    def populate(self, q_current: np.ndarray, hint: int | None = None) -> int:
        """One step of Algorithm 1 for c_current; returns how many points of P were drawn.
        ``hint``: the cycle sample c_current is likely nearest (for the pools)."""
        near = self.pools.query(q_current, self.radius, hint) if self.pools is not None \
            else None
        if near is None:
            near = self._index.query_radius(q_current, self.radius)  # P^i
        if len(near) > self.k:  # randomSelect(P^i, k): the k smallest of uniform random keys
            near = near[np.argpartition(self._rng.random(len(near)), self.k - 1)[: self.k]]
        m = len(near)
        slot = self._sets[self._head]
        slot[:m] = self._points[near]
        slot[m] = q_current  # P^k.append(c_current)
        self._sizes[self._head] = m + 1
        self._head = (self._head + 1) % self.max_sets
        self._count = min(self._count + 1, self.max_sets)
        self.appended += 1
        return m

    def newest(self, age: int = 0) -> np.ndarray:
        """The set ``age`` steps back (0 = newest): (members, nq), a copy."""
        if not 0 <= age < self._count:
            raise IndexError(f"set age {age} out of range (list holds {self._count})")
        slot = (self._head - 1 - age) % self.max_sets
        return self._sets[slot, : self._sizes[slot]].copy()

    def candidates(self) -> Iterator[Candidate]:
        """Algorithm 2's order: the points of P of the newest set first, in order, then
        those of older sets; then the appended c_currents, newest first.

        A snapshot: populating the list while iterating does not change the walk.
        """
        snapshot = [self.newest(age) for age in range(self._count)]
        for age, members in enumerate(snapshot):
            for j in range(len(members) - 1):
                yield Candidate(members[j], age, j, True)
        for age, members in enumerate(snapshot):
            yield Candidate(members[-1], age, len(members) - 1, False)

"""Algorithm 2's walk over the candidates c_stable, with hexrun's order and fall-back.

A walk starts at each detection: the candidates of the list A in the configured order
(``candidate_order``: the paper's, or its points of P ranked by centrality with the slipped
foot raised, :mod:`hexrun.recovery.preference`), then the appended c_currents; when A is
exhausted, the points of P nearest c_current (k of them within r, 2r, 4r or 8r, or what 8r
holds) and A again, round after round (docs/runtime.md, "What it does").
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from hexrun.config import RuntimeConfig
from hexrun.events import EventLog
from hexrun.index import KDIndex
from hexrun.model.constraints import Constraints
from hexrun.model.kinematics import HexapodModel
from hexrun.recovery.preference import central_order, target_tips
from hexrun.stable_list.populate import Candidate, StableList

_SCALES = (1.0, 2.0, 4.0, 8.0)  # fall-back radii, in units of r


class CandidateWalk:
    """The candidates of one recovery, one at a time.

    Args:
        stable_list: the list A.
        points: (N, nq) the points of P the runtime may use [rad]; ``index`` their KD-tree.
        model: the kinematics (for the candidate order). constraints: the runtime's.
        config: r, k and the candidate order.
    """

    def __init__(self, stable_list: StableList, points: np.ndarray, index: KDIndex,
                 model: HexapodModel, constraints: Constraints, config: RuntimeConfig) -> None:
        self.stable_list, self.points, self.index = stable_list, points, index
        self.model, self.constraints, self.config = model, constraints, config
        self._slip_legs: tuple[int, ...] = ()
        self._candidates: Iterator[Candidate] | None = None

    def start(self, slip_legs: tuple[int, ...]) -> None:
        """A new walk for a detection of these slipped legs (most slipped first)."""
        self._slip_legs = slip_legs
        self._candidates = self._ordered()

    def stop(self) -> None:
        """No walk (the recovery is over)."""
        self._candidates = None

    def next(self, t: float, q: np.ndarray, log: EventLog) -> Candidate | None:
        """The next candidate for c_current ``q`` (nq,) [rad], or None if there is none."""
        candidate = next(self._candidates, None) if self._candidates is not None else None
        if candidate is None:  # A exhausted (or empty): fall back to P around c_current
            log.emit(t, "list_exhausted", sets_in_list=len(self.stable_list))
            self._candidates = self._fallback(q)
            candidate = next(self._candidates, None)
        return candidate

    def _ordered(self) -> Iterator[Candidate]:
        """The list's candidates in the configured order (see RuntimeConfig.candidate_order):
        the paper's, or its points of P by centrality, then the appended c_currents."""
        if self.config.candidate_order == "paper":
            return self.stable_list.candidates()
        every = list(self.stable_list.candidates())
        cloud = [c for c in every if c.from_cloud]
        if cloud:
            cons = self.constraints
            lift = self.config.recovery_lift * float(cons.inner_half[2])
            aim = target_tips(cons, self._slip_legs[:1], lift)
            order = central_order(self.model, cons, np.array([c.q for c in cloud]), aim)
            cloud = [cloud[i] for i in order]
        return iter(cloud + [c for c in every if not c.from_cloud])

    def _fallback(self, q: np.ndarray) -> Iterator[Candidate]:
        """Points of P nearest c_current (radius doubling: k of them, or what the widest
        radius holds), then the walk of A again; round after round, while any of these
        exists (empty when none does)."""
        while True:
            found = False
            for scale in _SCALES:
                near = self.index.query_radius(q, self.config.radius * scale)
                if len(near) >= self.config.k or (scale == _SCALES[-1] and len(near)):
                    d = np.linalg.norm(self.points[near] - q, axis=1)
                    for j, i in enumerate(near[np.argsort(d)][: self.config.k]):
                        found = True
                        yield Candidate(self.points[i], -1, j, True)
                    break
            for candidate in self._ordered():
                found = True
                yield candidate
            if not found:
                return

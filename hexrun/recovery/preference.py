"""Which stable configuration to recover to first: the candidates ranked by centrality.

A deviation from the paper's Algorithm 2, which takes the newest set's points in order
(docs/runtime.md, "Candidate order"). Sets drawn just before a detection sit near the slip
already under way, so their points leave the slipped foot out and the body tilted. Ranking
every point of P in the list by how close its foot tips are to the nominal stance recovers
to a configuration with the feet near their nominal places in B: the swing feet put down,
the body level on them, and the slipped foot drawn back under the body and raised off the
ground, so that it carries no load and stops sliding.
"""

from __future__ import annotations

import numpy as np

from hexrun.model.constraints import Constraints
from hexrun.model.kinematics import HexapodModel


def target_tips(constraints: Constraints, lifted: tuple[int, ...] = (), lift: float = 0.0
                ) -> np.ndarray:
    """(L, 3) tips to aim for in B [m]: the cuboid centres (the nominal stance, every foot
    down and the body level on them), with the ``lifted`` legs raised by ``lift`` [m] (a
    slipped foot off the ground: unloaded, it stops sliding)."""
    tips = np.array(constraints.centres_in_local, dtype=float)
    tips[list(lifted), 2] += lift
    return tips


def centrality(model: HexapodModel, constraints: Constraints, Q: np.ndarray,
               targets: np.ndarray | None = None) -> np.ndarray:
    """Sum over legs and axes of ((tip - target) / inner half-edge)^2 for a batch Q (n, nq)
    -> (n,) [-]; tips in B, targets (L, 3) by default the cuboid centres (0: the nominal
    stance)."""
    Q = np.asarray(Q, dtype=float).reshape(-1, model.nq)
    aim = constraints.centres_in_local if targets is None else targets
    u = (model.tips_in_body(Q) - aim) / constraints.inner_half
    return np.einsum("nlk,nlk->n", u, u)


def central_order(model: HexapodModel, constraints: Constraints, Q: np.ndarray,
                  targets: np.ndarray | None = None) -> np.ndarray:
    """Indices that sort Q (n, nq) by :func:`centrality`, most central first (stable: ties
    keep the paper's order)."""
    return np.argsort(centrality(model, constraints, Q, targets), kind="stable")

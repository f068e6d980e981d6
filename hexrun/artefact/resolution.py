"""How finely an edge must be checked: joint-space step for a bounded foot-tip displacement.

Motion checking tests states along an edge every ``step`` [rad] of joint-space distance.
The step is chosen so that between two checked states no foot tip moves more than
``tip_resolution`` [m] in the local frame L, including the effect of the body orientation
predicted from the support plane. The map q -> tips_in_local is smooth almost everywhere
(the support facet can switch), so its local Lipschitz constant is measured empirically
on configurations near the cycle, and a safety factor is applied.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hexrun.model.constraints import ConstraintMap


class Resolution(NamedTuple):
    """Edge-check resolution.

    Attributes:
        step: largest joint-space distance between checked states [rad].
        lipschitz: measured max tip speed per unit joint-space distance [m/rad].
        safety: factor applied to ``lipschitz``.
        tip_resolution: the tip displacement bound it guarantees (empirically) [m].
    """

    step: float
    lipschitz: float
    safety: float
    tip_resolution: float


def edge_resolution(
    cmap: ConstraintMap,
    q_near: np.ndarray,
    tip_resolution: float,
    *,
    samples: int = 4000,
    spread: float = 0.05,
    delta: float = 1e-4,
    safety: float = 1.5,
    seed: int = 0,
) -> Resolution:
    """Measure the tip Lipschitz constant near ``q_near`` (m, nq) and derive the step.

    Configurations are the given ones plus Gaussian noise of ``spread`` [rad]; for each, a
    random unit direction is followed by ``delta`` [rad] and the largest tip displacement in
    L (orientation predicted, support unchanged) is divided by ``delta``.
    """
    rng = np.random.default_rng(seed)
    base = q_near[rng.integers(0, len(q_near), samples)]
    q0 = base + rng.normal(0.0, spread, base.shape)
    u = rng.normal(size=q0.shape)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    s0, s1 = cmap.predict(q0), cmap.predict(q0 + delta * u)
    same = np.all(s0.support.contact == s1.support.contact, axis=1)
    moved = np.linalg.norm(s1.tips_in_local - s0.tips_in_local, axis=-1).max(axis=1) / delta
    lipschitz = float(np.max(moved[same])) if np.any(same) else float(np.max(moved))
    step = tip_resolution / (safety * lipschitz)
    return Resolution(step=step, lipschitz=lipschitz, safety=safety,
                      tip_resolution=tip_resolution)

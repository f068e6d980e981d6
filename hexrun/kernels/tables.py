"""The arrays the compiled kernels read, from a constraint map (no numba here): hexrun's own
numpy tables (the model's coefficient table, the support predictor's tip triples and pairs,
the cuboids and Theta), so that both paths evaluate the same forms and enumerate the tip
triples in the same order, and the per-call scratch."""

from __future__ import annotations

import numpy as np

from hexrun.kernels.stable import TRI_COLUMNS
from hexrun.model.constraints import ConstraintMap


def model_tables(cmap: ConstraintMap) -> tuple:
    """(W (L, 3^J, 6), CoM base (3,), joints per leg, triples (T, 3), the other tips of each
    triple (T, L - 3), pairs (E, 2)), contiguous, integers as int64."""
    model, sup = cmap.model, cmap.support
    c = np.ascontiguousarray
    return (c(model._W_batch), c(model._com_base), int(model.joints_per_leg),
            c(sup._tri, dtype=np.int64),
            c(sup._others, dtype=np.int64).reshape(len(sup._tri), model.n_legs - 3),
            c(sup._pairs, dtype=np.int64))


def mode_flags(mode: str) -> tuple[bool, bool]:
    """(check the tips, check the angles) of a mode."""
    return mode != "orientation", mode != "tips"


def scratch(cmap: ConstraintMap) -> tuple:
    """Per-call scratch: tips (L, 3), CoM (3,), monomials (3^J,), per-triple planes
    (T, TRI_COLUMNS), chosen facets (T,) int64, contacts (L,) int64."""
    L, T = cmap.model.n_legs, len(cmap.support._tri)
    return (np.empty((L, 3)), np.empty(3), np.empty(cmap.model._W_batch.shape[1]),
            np.empty((T, TRI_COLUMNS)), np.empty(T, np.int64), np.zeros(L, np.int64))

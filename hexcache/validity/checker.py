"""Validity checks for growing the forest: the compiled kernel when numba is installed,
hexrun's numpy code otherwise, behind one interface (a state batch, a whole edge)."""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from hexrun.model.constraints import ConstraintMap

SLOWER_NOTE = ("note: numba is not installed, so states are checked with hexrun's numpy code "
               "(much slower: docs/measurements.md has the measured ratio); "
               "pip install 'hexstab[fast]' for the compiled kernel")
"""The one line a build prints when it falls back to the numpy checks."""


class EdgeCheck(NamedTuple):
    """Whether an edge is valid, and how many states were evaluated to decide."""

    valid: bool
    states: int


class Validity(Protocol):
    """M_stable membership of states and edges (see :func:`validity_for`)."""

    name: str

    def state_valid(self, q: np.ndarray) -> bool:
        """Membership of M_stable of one configuration ``q`` (nq,) [rad]."""
        ...

    def states_valid(self, q: np.ndarray) -> np.ndarray:
        """(n,) membership of M_stable of ``q`` (n, nq) [rad]."""
        ...

    def edge_valid(self, a: np.ndarray, b: np.ndarray, check_step: float) -> EdgeCheck:
        """Every state on a -> b (nq,) spaced <= ``check_step`` [rad], ``a`` excepted, valid?"""
        ...

    def edge_states(self, ab: np.ndarray, check_step: float) -> int:
        """:meth:`edge_valid` for ``ab`` = (a, b) (2 nq,) as one int: the states evaluated,
        negated when the edge is invalid (the cheapest form, for the motion validator)."""
        ...


def edge_steps(a: np.ndarray, b: np.ndarray, check_step: float) -> int:
    """How many states an edge a -> b is checked at: ceil(|b - a| / check_step), at least 1."""
    return max(1, int(np.ceil(np.linalg.norm(b - a) / check_step)))


class NumpyValidity:
    """hexrun's numpy reference: :meth:`ConstraintMap.in_stable`, one call per edge."""

    name = "numpy"

    def __init__(self, cmap: ConstraintMap) -> None:
        self.cmap = cmap

    def state_valid(self, q: np.ndarray) -> bool:
        return bool(self.cmap.in_stable(q)[0])

    def states_valid(self, q: np.ndarray) -> np.ndarray:
        return self.cmap.in_stable(q)

    def edge_valid(self, a: np.ndarray, b: np.ndarray, check_step: float) -> EdgeCheck:
        # every state from the first step to the end state, in one vectorised call
        # (per-call overhead dominates: one call per motion is cheapest)
        n = edge_steps(a, b, check_step)
        t = np.arange(n, 0, -1)[:, None] / n  # end state first
        return EdgeCheck(bool(np.all(self.cmap.in_stable(a + t * (b - a)))), n)

    def edge_states(self, ab: np.ndarray, check_step: float) -> int:
        nq = len(ab) // 2
        check = self.edge_valid(ab[:nq], ab[nq:], check_step)
        return check.states if check.valid else -check.states


class CompiledValidity:
    """hexrun's compiled M_stable kernel (:mod:`hexrun.kernels.stable`, the robot's copy) on a
    constraint map's tables (:mod:`hexrun.kernels.tables`).

    Construction compiles the edge kernel (which also checks single states), or loads it from
    numba's on-disk cache, so that forked workers inherit compiled code; the batch kernel
    (:meth:`states_valid`, for tests and benchmarks) compiles on first use.
    """

    name = "numba"

    def __init__(self, cmap: ConstraintMap) -> None:
        from hexrun.kernels import compiled
        from hexrun.kernels.tables import mode_flags, model_tables, scratch

        kernel = compiled()[0]
        self.cmap = cmap
        self.nq = cmap.model.nq
        cons, sup = cmap.constraints, cmap.support
        self._edge = kernel.edge_valid
        self._states = kernel.states_valid
        self._tables = (
            *model_tables(cmap), np.ascontiguousarray(cons.centres_in_local),
            np.ascontiguousarray(cons.inner_half),
            np.array([cons.roll_limit, cons.pitch_limit]), *mode_flags(cons.mode),
            float(sup.contact_tol), float(cmap.min_margin), bool(sup.every_facet),
            *scratch(cmap), np.empty(self.nq))
        self.edge_states(np.zeros(2 * self.nq), 1.0)  # compile (or load) now

    def edge_states(self, ab: np.ndarray, check_step: float) -> int:
        """The kernel's raw answer for the edge ``ab`` = (a, b) (2 nq,): states evaluated,
        negated when the edge is invalid (the forest's motion validator calls this)."""
        return self._edge(ab, check_step, *self._tables)

    def state_valid(self, q: np.ndarray) -> bool:
        q = np.asarray(q, dtype=float)
        return self._edge(np.concatenate([q, q]), 1.0, *self._tables) > 0  # q itself

    def states_valid(self, q: np.ndarray) -> np.ndarray:
        Q = np.ascontiguousarray(q, dtype=float).reshape(-1, self.nq)
        out = np.empty(len(Q), np.int64)
        self._states(Q, *self._tables, out)
        return out.astype(bool)

    def edge_valid(self, a: np.ndarray, b: np.ndarray, check_step: float) -> EdgeCheck:
        states = self.edge_states(np.concatenate([a, b]).astype(float), float(check_step))
        return EdgeCheck(states > 0, abs(states))


def validity_for(cmap: ConstraintMap, *, compiled: bool | None = None) -> Validity:
    """The checks for growing trees in ``cmap``'s M_stable.

    Args:
        compiled: True: the numba kernel (ImportError without a working numba); False:
            hexrun's numpy code; None: the kernel when numba imports, else the numpy code
            (its ``name`` says which: "numba" or "numpy").
    """
    if compiled is False:
        return NumpyValidity(cmap)
    try:
        return CompiledValidity(cmap)
    except ImportError:  # not installed, or an install that does not import
        if compiled:
            raise
        return NumpyValidity(cmap)

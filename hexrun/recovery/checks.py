"""The validity rule as the planner calls it, on one of two paths with the same decisions: the
numpy code of :mod:`hexrun.recovery.problem` (the reference) or the compiled kernel of
:mod:`hexrun.kernels.recovery` (numba, the extra ``fast``). Both check a batch of states,
all of a batch, and an edge (every state of :func:`~hexrun.recovery.problem.edge_states`);
the compiled edge check makes the states itself and stops at the first invalid one.
:func:`checks_for` picks the path from the runtime key ``kernels`` (docs/runtime.md, "Two
paths: numpy and compiled").
"""

from __future__ import annotations

import math

import numpy as np

from hexrun.kernels import use_compiled
from hexrun.model.constraints import ConstraintMap
from hexrun.recovery.problem import (
    VIOLATION_SLACK,
    RecoveryProblem,
    build_recovery_problem,
    edge_states,
    edge_steps,
    validity,
)


class NumpyChecks:
    """The validity rule by hexrun's numpy code (the reference)."""

    name = "numpy"

    def __init__(self, cmap: ConstraintMap) -> None:
        self.cmap = cmap

    def states(self, problem: RecoveryProblem, Q: np.ndarray) -> np.ndarray:
        """(n,) the rule for Q (n, nq) [rad]."""
        return validity(self.cmap, problem, Q)

    def all_states(self, problem: RecoveryProblem, Q: np.ndarray) -> bool:
        """Every row of Q (n, nq) valid."""
        return bool(np.all(validity(self.cmap, problem, Q)))

    def edge(self, problem: RecoveryProblem, a: np.ndarray, b: np.ndarray, n: int) -> bool:
        """Every state of the edge a -> b (nq,) in ``n`` steps (:func:`edge_steps`) valid."""
        return self.all_states(problem, edge_states(a, b, problem.check_step))


class CompiledChecks:
    """The validity rule by the compiled kernel, on the cmap's own tables (see
    :mod:`hexrun.kernels.tables`). Construction compiles the kernels, or loads them from
    numba's disk cache, so that no control-loop call pays for it."""

    name = "compiled"

    def __init__(self, cmap: ConstraintMap) -> None:
        from hexrun.kernels import compiled
        from hexrun.kernels.tables import model_tables, scratch

        kernel = compiled()[1]
        self.cmap = cmap
        self._states_kernel = kernel.recovery_states_valid
        self._edge_kernel = kernel.recovery_edge_valid
        c = cmap.constraints
        self._model = model_tables(cmap)
        self._box = (np.ascontiguousarray(c.centres_in_local), np.ascontiguousarray(c.outer_half),
                     np.array([c.roll_limit, c.pitch_limit]))
        self._support = (float(cmap.support.contact_tol), float(cmap.min_margin),
                         bool(cmap.support.every_facet))
        self._scratch = (*scratch(cmap), np.zeros(cmap.model.n_legs))
        self._q = np.empty(cmap.model.nq)
        self._problem: RecoveryProblem | None = None
        self._args: tuple = ()
        self._possible = False
        q = (cmap.model.lower + cmap.model.upper) / 2  # compile (or load) every entry point now
        warm = build_recovery_problem(cmap, q, 0.0, 0.0, q, check_step=1.0)
        self.states(warm, np.stack([q, q]))
        self.edge(warm, q, q, 1)

    def _bind(self, problem: RecoveryProblem) -> tuple:
        """The kernel's arguments for ``problem`` (made once per problem)."""
        if problem is not self._problem:
            offset = np.array(problem.orientation_offset)
            # a non-finite offset or V(start) makes V NaN: nothing is valid (as in numpy)
            self._possible = bool(np.all(np.isfinite(offset))) \
                and not math.isnan(problem.start_violation)
            tips, angles = problem.mode != "orientation", problem.mode != "tips"
            self._args = (np.array(problem.lower), np.array(problem.upper), *self._model,
                          *self._box, tips, angles, *self._support, problem.start_supported,
                          offset, problem.angle_scale,
                          problem.start_violation + VIOLATION_SLACK, *self._scratch)
            self._problem = problem
        return self._args

    def _run(self, problem: RecoveryProblem, Q: np.ndarray, stop: bool) -> np.ndarray:
        args = self._bind(problem)
        Q = np.ascontiguousarray(Q, dtype=np.float64).reshape(-1, problem.nq)
        out = np.zeros(len(Q), np.int64)
        if self._possible:
            self._states_kernel(Q, *args, self._q, out, stop)
        return out

    def states(self, problem: RecoveryProblem, Q: np.ndarray) -> np.ndarray:
        return self._run(problem, Q, False).astype(bool)

    def all_states(self, problem: RecoveryProblem, Q: np.ndarray) -> bool:
        return bool(np.all(self._run(problem, Q, True)))

    def edge(self, problem: RecoveryProblem, a: np.ndarray, b: np.ndarray, n: int) -> bool:
        args = self._bind(problem)
        return self._possible and bool(self._edge_kernel(
            np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64),
            int(n), *args, self._q))


Checks = NumpyChecks | CompiledChecks


def checks_for(cmap: ConstraintMap, kernels: str = "auto") -> Checks:
    """The planner's checks for ``kernels`` ("auto": compiled when numba imports; "numpy";
    "compiled": ConfigError without numba)."""
    return CompiledChecks(cmap) if use_compiled(kernels) else NumpyChecks(cmap)


__all__ = ["Checks", "CompiledChecks", "NumpyChecks", "checks_for", "edge_steps"]

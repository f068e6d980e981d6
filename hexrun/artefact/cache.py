"""The loaded stable-configuration cache: what :func:`hexrun.artefact.reader.load` returns."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexrun.errors import ArtefactValueError
from hexrun.index import KDIndex
from hexrun.model.constraints import ConstraintMap, Constraints
from hexrun.model.kinematics import HexapodModel

_STRUCTURE = ("tree", "parent", "depth")  # None in the robot's load
_ARRAYS = ("cycle_phase", "cycle_time", "cycle_q", "seed_index", "seed_phase", "points",
           *_STRUCTURE)


@dataclass(frozen=True, eq=False)
class StableCache:
    """A verified artefact in memory: the robot it was built for and the point cloud P.

    All arrays are read-only (a writable array passed in is copied first). Equality is not
    defined (compare the arrays).

    Attributes:
        path: the file it was loaded from.
        schema_version: the file's "major.minor" schema version.
        creator: the program that wrote it. created_utc: when, ISO-8601 UTC.
        config: the resolved build configuration (SI units), as stored.
        build: build provenance (parameters, statistics), as stored.
        urdf_text: the robot description the cache was built with.
        model: kinematics built from ``urdf_text``.
        constraints: T_constr / T_stable and the mode. cmap: f_C^T with them.
        joint_names: (nq,) names of the columns of every q array.
        cycle_phase: (n_cycle,) phases in [0, 1). cycle_time: (n_cycle,) [s].
        cycle_q: (n_cycle, nq) the gait cycle [rad]. cycle_period: [s] or None.
        seed_index: (n_trees,) cycle sample each tree was grown from. seed_phase: its phase.
        points: (N, nq) the point cloud P, every point in M_stable [rad].
        tree: (N,) tree id. parent: (N,) parent index, -1 at the roots.
        depth: (N,) edges from the root. All three None when loaded without the forest's
            structure (``load(..., forest=False)``, the robot's load).
        index: the KD-tree over ``points``.
        check_step: the recovery's edge-check step [rad] (checked, see the reader).
        notes: what the reader has to say about an older file (one line each; e.g. the
            facet rule it was built under).
    """

    path: Path
    schema_version: str
    creator: str
    created_utc: str
    config: dict[str, Any]
    build: dict[str, Any]
    urdf_text: str
    model: HexapodModel
    constraints: Constraints
    cmap: ConstraintMap
    joint_names: tuple[str, ...]
    cycle_phase: np.ndarray
    cycle_time: np.ndarray
    cycle_q: np.ndarray
    cycle_period: float | None
    seed_index: np.ndarray
    seed_phase: np.ndarray
    points: np.ndarray
    tree: np.ndarray | None
    parent: np.ndarray | None
    depth: np.ndarray | None
    index: KDIndex
    check_step: float
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        structure = [getattr(self, name) is None for name in _STRUCTURE]
        if any(structure) and not all(structure):
            raise ArtefactValueError("tree, parent and depth are all given or all None",
                                     file=str(self.path))
        for name in _ARRAYS:
            if getattr(self, name) is None:
                continue
            arr = np.asarray(getattr(self, name))
            if arr.flags.writeable:
                arr = arr.copy()
                arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "path", Path(self.path))
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        object.__setattr__(self, "notes", tuple(self.notes))
        n, nq, n_cycle, n_trees = (self.points.shape[0], len(self.joint_names),
                                   self.cycle_phase.shape[0], self.seed_index.shape[0])
        expected = {"cycle_phase": (n_cycle,), "cycle_time": (n_cycle,),
                    "cycle_q": (n_cycle, nq), "seed_index": (n_trees,),
                    "seed_phase": (n_trees,), "points": (n, nq), "tree": (n,),
                    "parent": (n,), "depth": (n,)}
        for name, shape in expected.items():
            if getattr(self, name) is not None and getattr(self, name).shape != shape:
                raise ArtefactValueError(
                    f"{name} has shape {getattr(self, name).shape}, expected {shape}",
                    file=str(self.path))

    @property
    def has_forest(self) -> bool:
        """The forest's structure (tree, parent, depth) was loaded."""
        return self.tree is not None

    @property
    def n_points(self) -> int:
        """Number of points N in P."""
        return int(self.points.shape[0])

    @property
    def n_trees(self) -> int:
        """Number of trees (seeds)."""
        return int(self.seed_index.shape[0])

    @property
    def nq(self) -> int:
        """Joints per configuration."""
        return len(self.joint_names)

    def __repr__(self) -> str:
        return (f"StableCache({str(self.path)!r}, schema {self.schema_version}, "
                f"{self.n_points} points in {self.n_trees} trees, nq={self.nq}, "
                f"mode {self.constraints.mode!r})")

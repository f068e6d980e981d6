"""The forest: every tree grown (local processes or a Dask cluster) and put together. Trees
are grown in groups (:func:`~hexcache.forest.tree.tree_groups`), each in a fresh process: forked
here (``jobs`` at a time, :class:`~hexcache.execute.forked.ForkedExecutor`) or on the workers of
a Dask cluster (:mod:`hexcache.execute.forest_tasks`). Either way the forest is the same, tree
for tree. A worker that dies fails a local build with a :class:`BuildError` instead of leaving
it waiting; on a cluster its task is retried elsewhere. On any exit of :func:`grow_forest` (an
error, ``KeyboardInterrupt``) the running local workers are terminated and reaped."""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Callable, Iterator
from typing import NamedTuple

import numpy as np

from hexcache.execute.forked import ForkedExecutor, WorkerFailedError
from hexcache.forest.tree import (
    BuildError,
    ForestParams,
    GroupTask,
    Tree,
    describe_group,
    grow_group,
    tree_groups,
)
from hexcache.validity import Validity, validity_for
from hexrun.errors import HexstabError
from hexrun.model.constraints import ConstraintMap


class Forest(NamedTuple):
    """The forest: all trees' nodes form the point cloud P.

    Attributes:
        points: (N, nq) [rad]. tree: (N,) tree id. parent: (N,) global parent index, -1 at
        roots. depth: (N,) edges from the root. roots: (n,) index of each tree's root.
        stats: per-tree (motions checked, states checked, seconds) as an (n, 3) array.
    """

    points: np.ndarray
    tree: np.ndarray
    parent: np.ndarray
    depth: np.ndarray
    roots: np.ndarray
    stats: np.ndarray


def _local(validity: Validity, tasks: list[GroupTask], jobs: int) -> Iterator[tuple[int, Tree]]:
    stream = ForkedExecutor(jobs).map_unordered(
        grow_group, [(validity, task) for task in tasks],
        names=[describe_group(task.group) for task in tasks])
    try:
        with contextlib.closing(stream):  # closing this generator stops the workers at once
            for _, tree in stream:
                yield tree
    except WorkerFailedError as exc:
        raise BuildError(f"{exc}; nothing was written") from None


def grow_forest(
    cmap: ConstraintMap,
    roots: np.ndarray,
    params: ForestParams,
    *,
    jobs: int | None = None,
    progress: Callable[[int, int, int, float], None] | None = None,
    validity: Validity | None = None,
    scheduler: str | None = None,
) -> Forest:
    """Grow one tree per root configuration, in fresh worker processes.

    Args:
        cmap: the constraint map (M_stable in its mode is the valid set).
        roots: (n, nq) seed configurations, each inside M_stable.
        params: tree size, seeds, steps and bounds.
        jobs: local worker processes (default: all cores); ignored with ``scheduler``.
        progress: called as ``progress(trees_done, trees_total, nodes_done, seconds)``.
        validity: the state and edge checks (default: :func:`hexcache.validity.validity_for`
            on ``cmap``, the compiled kernel when numba is installed).
        scheduler: a Dask scheduler's address: grow the trees on its workers instead.

    Raises:
        BuildError: a root is outside M_stable or the bounds, a local worker failed, or the
            cluster cannot be used.
    """
    roots = np.asarray(roots, dtype=float)
    ok = cmap.in_stable(roots)
    if not np.all(ok):
        bad = int(np.flatnonzero(~ok)[0])
        raise BuildError(f"seed {bad} of the cycle is outside M_stable (mode "
                         f"'{cmap.constraints.mode}'): the cycle does not fit the constraints")
    if np.any(roots < params.lower) or np.any(roots > params.upper):
        raise BuildError("a seed lies outside the sampling bounds")
    groups = tree_groups(len(roots), params.nodes_per_tree)
    tasks = [GroupTask(g, roots[g.start:g.stop], params) for g in groups]
    trees: list[Tree | None] = [None] * len(roots)
    t0 = time.perf_counter()
    nodes = 0
    try:
        if scheduler is not None:
            from hexcache.execute.forest_tasks import grow_on_cluster

            finished = grow_on_cluster(scheduler, cmap, tasks)
        else:
            if validity is None:
                validity = validity_for(cmap)  # compiled (or loaded) before the workers fork
            jobs = max(1, min(jobs or os.cpu_count() or 1, len(tasks)))
            finished = _local(validity, tasks, jobs)
        with contextlib.closing(finished) as stream:
            for done, (index, tree) in enumerate(stream, 1):
                trees[index] = tree
                nodes += len(tree.points)
                if progress is not None:
                    progress(done, len(roots), nodes, time.perf_counter() - t0)
    except HexstabError:
        raise
    except Exception as exc:  # e.g. no process could be started: nothing partial survives
        raise BuildError(f"a forest worker failed: {type(exc).__name__}: {exc}") from exc
    return _assemble(trees)  # type: ignore[arg-type]


def _assemble(trees: list[Tree]) -> Forest:
    sizes = np.array([len(t.points) for t in trees])
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    points = np.concatenate([t.points for t in trees])
    tree_id = np.repeat(np.arange(len(trees), dtype=np.int32), sizes)
    parent = np.concatenate([np.where(t.parent >= 0, t.parent + o, -1)
                             for t, o in zip(trees, offsets, strict=True)])
    depth = np.concatenate([t.depth for t in trees]).astype(np.int32)
    stats = np.array([[t.motions_checked, t.states_checked, t.seconds] for t in trees],
                     dtype=float)
    return Forest(points, tree_id, parent.astype(np.int64), depth, offsets.astype(np.int64),
                  stats)


def terminal_progress(stream: object = None) -> Callable[[int, int, int, float], None] | None:
    """A one-line progress display on a terminal (None when not a terminal)."""
    out = stream if stream is not None else sys.stderr
    if not getattr(out, "isatty", lambda: False)():
        return None

    def show(done: int, total: int, nodes: int, seconds: float) -> None:
        rate = nodes / seconds if seconds > 0 else 0.0
        eta = seconds / done * (total - done) if done else float("nan")
        end = "\n" if done == total else ""
        out.write(f"\rtrees {done}/{total}  nodes {nodes:,}  {rate:,.0f} nodes/s  "  # type: ignore[attr-defined]
                  f"ETA {eta:4.0f} s {end}")
        out.flush()  # type: ignore[attr-defined]

    return show

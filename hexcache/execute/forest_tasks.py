"""The forest's tree groups on a Dask cluster (:class:`~hexcache.execute.cluster.ClusterExecutor`):
each task is one :class:`~hexcache.forest.tree.GroupTask` plus the constraint map (plain,
picklable data); the worker builds its own validity checks (numba's kernel, compiled once per
worker process, or numpy) and grows the group in a fresh forked process, as a local build does,
and sends back plain arrays. A task whose worker dies is retried elsewhere."""

from __future__ import annotations

from collections.abc import Iterator

from hexcache import __version__
from hexcache.execute.forked import ForkedExecutor
from hexcache.forest.tree import BuildError, GroupTask, Tree, describe_group, grow_group
from hexcache.validity import validity_for
from hexrun.model.constraints import ConstraintMap


def grow_group_task(cmap: ConstraintMap, task: GroupTask, version: str) -> list[tuple[int, Tree]]:
    """On a worker: the trees of one group, grown in a fresh forked process."""
    if version != __version__:
        raise BuildError(f"this worker runs hexcache {__version__}, the build {version}: "
                         "install the same version on every machine")
    validity = validity_for(cmap)  # in this worker process: compiled (or loaded) once
    return [item for _, item in ForkedExecutor(1).map_unordered(
        grow_group, [(validity, task)], names=[describe_group(task.group)])]


def grow_on_cluster(address: str, cmap: ConstraintMap,
                    tasks: list[GroupTask]) -> Iterator[tuple[int, Tree]]:
    """Every group of ``tasks`` on the cluster at ``address``: ``(index, tree)`` as groups
    finish. Raises :class:`BuildError` when the cluster cannot be used or a task fails."""
    from hexcache.execute.cluster import ClusterError, ClusterExecutor

    try:
        with ClusterExecutor(address) as cluster:
            cmap_ref = cluster.scatter(cmap)  # sent to each worker once, not per task
            for _, tree in cluster.map_unordered(grow_group_task, [
                    (cmap_ref, task, __version__) for task in tasks],
                    names=[describe_group(t.group) for t in tasks]):
                yield tree
    except ClusterError as exc:
        raise BuildError(f"{exc}; nothing was written") from None

"""The one interface of hexcache's executors: :class:`Executor` runs independent tasks, each
in a fresh process (OMPL's random generator can be seeded only once per process), and streams
their results back as they come, tagged with the task's index; what a task computes and the
order the caller combines the results in do not depend on the executor."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, Protocol


class Executor(Protocol):
    """Local forked processes (:class:`~hexcache.execute.forked.ForkedExecutor`) or a Dask
    cluster (:class:`~hexcache.execute.cluster.ClusterExecutor`)."""

    def map_unordered(self, fn: Callable[..., Iterable[Any]],
                      args: Sequence[tuple[Any, ...]], *,
                      names: Sequence[str]) -> Iterator[tuple[int, Any]]:
        """``fn(*args[i])`` for every task i, each in a fresh process; yields ``(i, item)``
        for every item of the iterable it returns, in no fixed order across tasks.

        ``names[i]`` names task i in errors. Leaving the iteration early stops the tasks
        still running.
        """
        ...

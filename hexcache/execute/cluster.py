"""The Dask executor: independent tasks on a Dask cluster, results as they finish. A Dask scheduler
(``dask scheduler``) and worker processes (``dask worker ADDRESS``) on any machines with hexstab
installed run the tasks; :class:`ClusterExecutor` connects to the scheduler, sends the tasks (a
function of an installed module and its plain arguments), and yields each task's results when it
finishes (:class:`~hexcache.execute.base.Executor`). A task whose worker dies is rescheduled on
another worker by Dask; a task that raises is retried ``retries`` times. Work that plans with
OMPL must run in a fresh process on the worker
(:class:`~hexcache.execute.forked.ForkedExecutor`), as locally. Any failure (no ``distributed``,
no scheduler, no worker, a task that keeps failing) is a :class:`ClusterError` with one line of
explanation. See docs/cluster.md."""

from __future__ import annotations

import contextlib
import uuid
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from types import TracebackType
from typing import Any

from hexrun.errors import HexstabError

INSTALL_HINT = "pip install 'hexstab[cluster]'"


class ClusterError(HexstabError):
    """The cluster cannot be used, or a task failed on it."""


class ClusterExecutor:
    """The :class:`~hexcache.execute.base.Executor` of a Dask cluster: a connection to its
    scheduler for one job (use it as a context manager).

    Args:
        address: the scheduler, e.g. ``tcp://10.0.0.5:8786`` (``dask scheduler`` prints it).
        timeout: seconds to wait for the scheduler and for a first worker [s].
        retries: extra attempts for a task that raises (a dead worker's tasks are
            rescheduled by Dask regardless, up to its ``allowed-failures``).
    """

    def __init__(self, address: str, *, timeout: float = 10.0, retries: int = 2) -> None:
        self.address = address
        self.timeout = timeout
        self.retries = retries
        self._client: Any = None
        self._job = f"hexcache-{uuid.uuid4().hex[:12]}"

    def __enter__(self) -> ClusterExecutor:
        try:
            from distributed import Client
        except ImportError:
            raise ClusterError(f"--scheduler needs Dask distributed: {INSTALL_HINT}") from None
        try:
            with warnings.catch_warnings():  # hexcache checks its own version per task; a
                warnings.simplefilter("ignore")  # package Dask finds differing is not fatal
                self._client = Client(self.address, timeout=self.timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise ClusterError(f"cannot reach the Dask scheduler at {self.address!r} "
                               f"({type(exc).__name__}: {exc})") from None
        try:
            self._client.wait_for_workers(1, timeout=self.timeout)
        except (OSError, TimeoutError) as exc:
            self.close()
            raise ClusterError(f"no Dask worker joined the scheduler at {self.address!r} "
                               f"within {self.timeout:g} s ({type(exc).__name__})") from None
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Cancel what is left of this job and disconnect."""
        if self._client is not None:
            client, self._client = self._client, None
            with contextlib.suppress(Exception):  # a broken connection: nothing more to do
                client.close()

    @property
    def n_workers(self) -> int:
        """Workers connected now."""
        return len(self._client.scheduler_info(n_workers=-1)["workers"])

    def scatter(self, value: object) -> Any:
        """Send ``value`` to every worker once; pass the returned future as a task argument
        instead of the value itself (it is not sent again with every task)."""
        return self._client.scatter(value, broadcast=True, hash=False)

    def map_unordered(self, fn: Callable[..., Iterable[Any]], args: Sequence[tuple[Any, ...]],
                      *, names: Sequence[str]) -> Iterator[tuple[int, Any]]:
        """``fn(*args[i])`` for every i on the cluster; yields ``(i, item)`` for every item of
        the list task i returns, task by task as they finish.

        ``fn`` must be importable on the workers (a module-level function of an installed
        package) and return a list (it is pickled back whole); ``names[i]`` names task i in
        errors. Leaving the iteration early cancels the tasks still queued or running.
        """
        from distributed import as_completed

        futures = [self._client.submit(fn, *a, key=f"{self._job}-{i}", pure=False,
                                       retries=self.retries) for i, a in enumerate(args)]
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for future in as_completed(futures, loop=self._client.loop):
                i = index[future.key]
                if future.status != "finished":
                    raise ClusterError(f"the task {names[i]} failed on the cluster: "
                                       f"{_reason(future.exception())}")
                for item in future.result():
                    yield i, item
        finally:
            self._client.cancel(futures)


def _reason(exc: BaseException | None) -> str:
    text = f"{type(exc).__name__}: {exc}" if exc is not None else "cancelled"
    if type(exc).__name__ == "KilledWorker":
        text += " (its workers kept dying: out of memory? see the worker logs)"
    return text.splitlines()[0] if text else text

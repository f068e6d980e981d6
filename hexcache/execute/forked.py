"""The local executor: tasks each in a fresh forked process, a few at a time, their results
streamed back (OMPL's random generator can be seeded only once per process, before any planner
exists, so every unit of work that plans gets a process of its own). Each worker sends its
results through its own pipe, whose write end only that worker holds: the pipe reports end-of-
file when the worker dies before it is done, so a dead worker is noticed at once (a
``multiprocessing.Pool`` would wait for its task forever). Closing the stream (an error,
``KeyboardInterrupt``) terminates and reaps the running workers. Workers ignore SIGINT (a
terminal's Ctrl-C reaches the whole process group; the parent decides), die on SIGTERM, and die
with their parent (Linux)."""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing as mp
import os
import signal
import sys
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

from hexrun.errors import HexstabError

T = TypeVar("T")
R = TypeVar("R")

_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}
_PR_SET_PDEATHSIG = 1


class WorkerFailedError(HexstabError):
    """A forked worker raised, or died before it was done.

    Attributes:
        task: the task's description, e.g. ``"growing tree 3"``.
        died: True when the process died (killed, out of memory) rather than raised.
    """

    def __init__(self, task: str, reason: str, *, died: bool) -> None:
        self.task = task
        self.died = died
        what = f"died ({reason})" if died else f"failed: {reason}"
        super().__init__(f"the worker {task} {what}")


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM wait (they are delivered on leaving): an interrupt raised inside
    ``Process.start`` leaves multiprocessing's bookkeeping half-made (an error printed at
    exit). The forked worker inherits the mask and unblocks them itself."""
    signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)


def _die_with_parent() -> None:
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


def _worker_main(work: Callable[[Any], Iterable[Any]], task: Any, conn: Connection) -> None:
    """A forked worker: send ``("item", x)`` for every result of ``work(task)``, then
    ``("done", None)``; ``("error", message)`` if it raises."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what Ctrl-C means
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # terminate() ends a worker at once
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)  # blocked by the parent
    _die_with_parent()
    try:
        for item in work(task):
            conn.send(("item", item))
        message: tuple[str, Any] = ("done", None)
    except OSError:  # the parent is gone: nobody to tell
        return
    except Exception as exc:
        message = ("error", f"{type(exc).__name__}: {exc}")
    with contextlib.suppress(OSError):
        conn.send(message)
    conn.close()


def _fork(work: Callable[[Any], Iterable[Any]], task: Any) -> tuple[int, Connection]:
    """Fork one worker; returns its pid and the read end of its pipe. ``os.fork`` rather
    than ``multiprocessing.Process``, which refuses to start children from a daemonic
    process (a Dask worker is one)."""
    receive, send = mp.Pipe(duplex=False)
    with _signals_held(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # fork with threads: see below
        pid = os.fork()
    if pid == 0:  # the worker: never returns into the caller's code
        code = 1
        try:
            receive.close()
            _worker_main(work, task, send)
            code = 0
        finally:
            os._exit(code)
    send.close()  # the worker's end: EOF here once the worker is gone
    return pid, receive


def _exit_reason(status: int) -> str:
    if os.WIFSIGNALED(status):
        with contextlib.suppress(ValueError):
            return f"killed by {signal.Signals(os.WTERMSIG(status)).name}"
        return f"killed by signal {os.WTERMSIG(status)}"
    return f"exit code {os.waitstatus_to_exitcode(status)}"


def run_forked(tasks: list[T], jobs: int, work: Callable[[T], Iterable[R]],
               describe: Callable[[T], str]) -> Iterator[R]:
    """``work(task)`` for every task, each in a fresh forked process, at most ``jobs`` at a
    time, yielding each result as its worker sends it (in no fixed order across tasks).

    ``work`` and its task are inherited through the fork, not pickled; the results are
    pickled through a pipe (plain data only). Forking from a process with other threads
    (a Dask worker) is fine for this: the worker only runs ``work`` and exits.

    Raises:
        WorkerFailedError: a worker raised, or died before it was done (named by
            ``describe``).
    """
    todo = list(reversed(tasks))
    running: dict[Connection, tuple[T, int]] = {}
    try:
        while todo or running:
            while todo and len(running) < jobs:
                task = todo.pop()
                pid, conn = _fork(work, task)
                running[conn] = (task, pid)
            for conn in wait(list(running)):
                task, pid = running[conn]
                try:
                    status, payload = conn.recv()
                except Exception:  # EOF or a torn message: the worker died
                    status, payload = "died", None
                if status == "item":
                    yield payload
                    continue
                running.pop(conn)
                conn.close()
                _, code = os.waitpid(pid, 0)
                if status == "died":
                    raise WorkerFailedError(describe(task), _exit_reason(code), died=True)
                if status == "error":
                    raise WorkerFailedError(describe(task), payload, died=False)
    finally:
        for _, pid in running.values():
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)
        for conn, (_, pid) in running.items():
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
            conn.close()


class ForkedExecutor:
    """The :class:`~hexcache.execute.base.Executor` of local processes: every task in a
    fresh forked process (:func:`run_forked`), at most ``jobs`` at a time.

    ``fn`` and its arguments are inherited through the fork, not pickled (a closure or an
    object built in the parent, e.g. compiled validity checks, is fine); each item a task
    yields is pickled back through its pipe as soon as the task yields it.

    Raises:
        WorkerFailedError: a worker raised, or died before it was done.
    """

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs

    def map_unordered(self, fn: Callable[..., Iterable[R]], args: Sequence[tuple[Any, ...]],
                      *, names: Sequence[str]) -> Iterator[tuple[int, R]]:
        """``fn(*args[i])`` for every i; yields ``(i, item)`` for each item as it comes."""

        def work(i: int) -> Iterator[tuple[int, R]]:
            for item in fn(*args[i]):
                yield i, item

        return run_forked(list(range(len(args))), self.jobs, work, names.__getitem__)

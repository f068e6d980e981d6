"""hexcache.execute: the local executor streams each task's items tagged with the task's
index, names a failed task, and both executors have the one interface."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

import hexcache.execute as execute
from hexcache.execute import ClusterExecutor, Executor, ForkedExecutor, WorkerFailedError


def _items(n: int, scale: int) -> Iterator[tuple[int, int]]:
    for k in range(n):
        yield os.getpid(), k * scale


def test_every_item_comes_back_tagged_with_its_task_each_task_in_a_fresh_process() -> None:
    args = [(3, 1), (0, 5), (2, 10)]
    out = list(ForkedExecutor(2).map_unordered(_items, args, names=["a", "b", "c"]))
    by_task = {i: [v for j, (_, v) in out if j == i] for i in range(len(args))}
    assert by_task == {0: [0, 1, 2], 1: [], 2: [0, 10]}  # in order within a task
    pids = {pid for _, (pid, _) in out}
    assert os.getpid() not in pids and len(pids) == 2


def _fails(x: int) -> list[int]:
    raise ValueError(f"bad {x}")


def test_a_failed_task_is_named() -> None:
    with pytest.raises(WorkerFailedError, match=r"the worker task two failed: ValueError: bad 2"):
        list(ForkedExecutor(1).map_unordered(_fails, [(2,)], names=["task two"]))


def test_both_executors_have_the_interface_and_every_exported_name_resolves() -> None:
    for cls in (ForkedExecutor, ClusterExecutor):
        assert callable(getattr(cls, "map_unordered", None))
    local: Executor = ForkedExecutor(1)  # type-checks as the protocol
    assert local.jobs == 1
    for name in ("Executor", "ForkedExecutor", "ClusterExecutor", "ClusterError",
                 "WorkerFailedError", "run_forked"):
        assert getattr(execute, name) is not None

"""Grow the RRT forest inside M_stable with OMPL: one tree per seed on the gait cycle.

Each tree is a plain OMPL RRT (goal bias 0, a goal that can never be reached) grown from
a seed configuration of the cycle inside M_stable (orientation predicted from the support
plane), stopping at exactly ``nodes_per_tree`` vertices: a counting motion validator
accepts edges, and RRT adds one vertex per accepted edge.

Every edge is checked at states spaced at most ``check_step`` [rad] apart (see
:mod:`hexcache.resolution`), all in one vectorised call after the end state alone passed.

Determinism: OMPL's random generator can be seeded once per process, before any planner
exists. Every tree is therefore grown in a fresh forked worker process seeded from
(master seed, tree index), so the forest does not depend on the number of jobs.

Interruption: a worker that dies (killed, out of memory) fails the build with a
:class:`BuildError` instead of leaving it waiting for a tree that never comes; on any exit
of :func:`grow_forest` (an error, ``KeyboardInterrupt``) the running workers are
terminated and reaped. Workers ignore SIGINT (a terminal's Ctrl-C reaches the whole process
group; the parent decides) and die on SIGTERM.
"""

from __future__ import annotations

import contextlib
import hashlib
import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any, NamedTuple

import numpy as np

from hexrun.constraints import ConstraintMap
from hexrun.errors import HexstabError


class BuildError(HexstabError):
    """The forest cannot be built (bad inputs, a worker failed)."""


@dataclass(frozen=True)
class ForestParams:
    """What to grow.

    Attributes:
        nodes_per_tree: vertices per tree, the seed included.
        seed: master random seed.
        step: RRT range (maximum edge length) [rad].
        check_step: largest joint-space distance between motion-checked states [rad].
        lower, upper: (nq,) bounds of the sampling box [rad].
    """

    nodes_per_tree: int
    seed: int
    step: float
    check_step: float
    lower: np.ndarray
    upper: np.ndarray


class Tree(NamedTuple):
    """One grown tree: ``points`` (m, nq) [rad], ``parent`` (m,) local index (-1 at the root,
    which is row 0), ``depth`` (m,) edges from the root, and statistics."""

    points: np.ndarray
    parent: np.ndarray
    depth: np.ndarray
    motions_checked: int
    states_checked: int
    seconds: float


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


def tree_seed(master: int, index: int) -> int:
    """Per-tree OMPL seed derived from the master seed and the tree index (stable hash)."""
    digest = hashlib.sha256(f"hexstab-forest:{master}:{index}".encode()).digest()
    return int.from_bytes(digest[:4], "little") % (2**31 - 1) + 1


def cycle_box(q_cycle: np.ndarray, margin: float, lower: np.ndarray,
              upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tightest joint box around the cycle, widened by ``margin`` [rad], within the limits."""
    lo = np.maximum(q_cycle.min(axis=0) - margin, lower)
    hi = np.minimum(q_cycle.max(axis=0) + margin, upper)
    return lo, hi


def grow_tree(cmap: ConstraintMap, root: np.ndarray, params: ForestParams, ompl_seed: int) -> Tree:
    """Grow one RRT from ``root`` inside M_stable (call in a fresh process: seeds OMPL)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    ou.RNG.setSeed(int(ompl_seed))
    nq = cmap.model.nq
    t0 = time.perf_counter()
    space = ob.RealVectorStateSpace(nq)
    bounds = ob.RealVectorBounds(nq)
    for i in range(nq):
        bounds.setLow(i, float(params.lower[i]))
        bounds.setHigh(i, float(params.upper[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    counts = {"accepted": 0, "motions": 0, "states": 0}
    target = params.nodes_per_tree - 1
    check_step = params.check_step

    def state_valid(s: object) -> bool:
        q = np.array(s[0:nq])  # type: ignore[index]
        counts["states"] += 1
        return bool(cmap.in_stable(q)[0])

    class CountingValidator(ob.MotionValidator):
        """Accepts an edge when every state on it, spaced <= check_step, is in M_stable."""

        def checkMotion(self, s1: object, s2: object) -> bool:  # noqa: N802 - OMPL's name
            if counts["accepted"] >= target:
                return False  # exactly nodes_per_tree vertices, even if solve runs on
            counts["motions"] += 1
            a = np.array(s1[0:nq])  # type: ignore[index]
            b = np.array(s2[0:nq])  # type: ignore[index]
            # every state from the first step to the end state, in one vectorised call
            # (per-call overhead dominates: one call per motion is cheapest)
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / check_step)))
            t = np.arange(n, 0, -1)[:, None] / n  # end state first
            counts["states"] += n
            if not np.all(cmap.in_stable(a + t * (b - a))):
                return False
            counts["accepted"] += 1
            return True

    si.setStateValidityChecker(state_valid)
    validator = CountingValidator(si)
    si.setMotionValidator(validator)
    si.setup()
    planner = og.RRT(si)
    planner.setGoalBias(0.0)
    planner.setRange(float(params.step))
    pdef = ob.ProblemDefinition(si)
    start = si.allocState()
    start[0:nq] = [float(v) for v in root]
    unreachable = si.allocState()  # outside the bounds: never reached, never sampled
    unreachable[0:nq] = [float(v) + 10.0 for v in params.upper]
    pdef.setStartAndGoalStates(start, unreachable)
    planner.setProblemDefinition(pdef)
    planner.setup()
    planner.solve(ob.PlannerTerminationCondition(lambda: counts["accepted"] >= target))
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    n_vertices = data.numVertices()
    root_v = data.getStartIndex(0)
    pts = np.array([data.getVertex(i).getState()[0:nq] for i in range(n_vertices)])
    parent_v = np.full(n_vertices, -1, dtype=np.int64)
    for i in range(n_vertices):
        incoming = data.getIncomingEdges(i)
        if len(incoming):
            parent_v[i] = int(incoming[0])
    # reorder: root first, then in order of depth (parents before children)
    depth_v = np.full(n_vertices, -1, dtype=np.int64)
    depth_v[root_v] = 0
    order = [root_v]
    children: dict[int, list[int]] = {}
    for i, p in enumerate(parent_v):
        if p >= 0:
            children.setdefault(int(p), []).append(i)
    k = 0
    while k < len(order):
        v = order[k]
        for c in children.get(v, ()):
            depth_v[c] = depth_v[v] + 1
            order.append(c)
        k += 1
    if len(order) != n_vertices:
        raise BuildError(
            f"RRT data has {n_vertices - len(order)} vertices not connected to the root")
    new_index = np.empty(n_vertices, dtype=np.int64)
    new_index[order] = np.arange(n_vertices)
    perm = np.array(order)
    parent = np.where(parent_v[perm] >= 0, new_index[np.maximum(parent_v[perm], 0)], -1)
    return Tree(pts[perm], parent, depth_v[perm], counts["motions"], counts["states"],
                time.perf_counter() - t0)


# ------------------------------------------------------------------------- parallel build
_JOB: dict[str, object] = {}  # set in the parent before forking; read by the workers


def _work(index: int) -> tuple[int, Tree]:
    cmap = _JOB["cmap"]
    roots = _JOB["roots"]
    params = _JOB["params"]
    tree = grow_tree(cmap, roots[index], params, tree_seed(params.seed, index))  # type: ignore[index,arg-type,attr-defined]
    return index, tree


def _worker_main(index: int, conn: Connection) -> None:
    """A forked worker: grow tree ``index`` and send ``("ok", (index, tree))`` or
    ``("error", message)`` back."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what Ctrl-C means
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # terminate() ends a worker at once
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)  # blocked by the parent
    try:
        result: tuple[str, Any] = ("ok", _work(index))
    except Exception as exc:
        result = ("error", f"{type(exc).__name__}: {exc}")
    with contextlib.suppress(OSError):  # the parent is gone: nobody to tell
        conn.send(result)
    conn.close()


_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}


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


def _exit_reason(code: int | None) -> str:
    if code is not None and code < 0:
        with contextlib.suppress(ValueError):
            return f"killed by {signal.Signals(-code).name}"
    return f"exit code {code}"


def _run_workers(n: int, jobs: int) -> Iterator[tuple[int, Tree]]:
    """Grow trees 0..n-1, each in a fresh forked process, at most ``jobs`` at a time, and
    yield ``(index, tree)`` as they finish.

    Each worker sends its tree through its own pipe, whose write end only that worker holds:
    the pipe reports end-of-file when the worker dies before sending, so a dead worker is
    noticed at once (a ``multiprocessing.Pool`` would wait for its task forever). Closing the
    generator (an error, ``KeyboardInterrupt``) terminates and reaps the running workers.

    Raises:
        BuildError: a worker raised or died without sending its tree.
    """
    ctx = mp.get_context("fork")
    todo = list(range(n - 1, -1, -1))
    running: dict[Connection, tuple[int, Any]] = {}
    try:
        while todo or running:
            while todo and len(running) < jobs:
                index = todo.pop()
                with _signals_held():
                    receive, send = ctx.Pipe(duplex=False)
                    proc = ctx.Process(target=_worker_main, args=(index, send),
                                       name=f"hexcache-tree-{index}", daemon=True)
                    running[receive] = (index, proc)
                    try:
                        proc.start()
                    finally:
                        send.close()  # the worker's end: EOF here once the worker is gone
            for conn in wait(list(running)):
                index, proc = running.pop(conn)
                try:
                    status, payload = conn.recv()
                except Exception:  # EOF or a torn message: the worker died while sending
                    status, payload = "died", None
                finally:
                    conn.close()
                proc.join()
                if status == "died":
                    raise BuildError(f"the worker growing tree {index} died "
                                     f"({_exit_reason(proc.exitcode)}); nothing was written")
                if status != "ok":
                    raise BuildError(f"the worker growing tree {index} failed: {payload}")
                yield payload
    finally:
        for _, proc in running.values():
            if proc.pid is not None:
                proc.terminate()
        for conn, (_, proc) in running.items():
            if proc.pid is not None:
                proc.join()
            conn.close()


def grow_forest(
    cmap: ConstraintMap,
    roots: np.ndarray,
    params: ForestParams,
    *,
    jobs: int | None = None,
    progress: Callable[[int, int, int, float], None] | None = None,
) -> Forest:
    """Grow one tree per root configuration, in parallel worker processes.

    Args:
        cmap: the constraint map (M_stable in its mode is the valid set).
        roots: (n, nq) seed configurations, each inside M_stable.
        params: tree size, seeds, steps and bounds.
        jobs: worker processes (default: all cores).
        progress: called as ``progress(trees_done, trees_total, nodes_done, seconds)``.

    Raises:
        BuildError: a root is outside M_stable or the bounds, or a worker failed.
    """
    roots = np.asarray(roots, dtype=float)
    ok = cmap.in_stable(roots)
    if not np.all(ok):
        bad = int(np.flatnonzero(~ok)[0])
        raise BuildError(f"seed {bad} of the cycle is outside M_stable (mode "
                         f"'{cmap.constraints.mode}'): the cycle does not fit the constraints")
    if np.any(roots < params.lower) or np.any(roots > params.upper):
        raise BuildError("a seed lies outside the sampling bounds")
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(roots)))
    _JOB.update(cmap=cmap, roots=roots, params=params)
    trees: list[Tree | None] = [None] * len(roots)
    t0 = time.perf_counter()
    nodes = 0
    try:
        with contextlib.closing(_run_workers(len(roots), jobs)) as finished:
            for done, (index, tree) in enumerate(finished, 1):
                trees[index] = tree
                nodes += len(tree.points)
                if progress is not None:
                    progress(done, len(roots), nodes, time.perf_counter() - t0)
    except HexstabError:
        raise
    except Exception as exc:  # e.g. no process could be started: nothing partial survives
        raise BuildError(f"a forest worker failed: {type(exc).__name__}: {exc}") from exc
    finally:
        _JOB.clear()
    sizes = np.array([len(t.points) for t in trees])  # type: ignore[union-attr]
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    points = np.concatenate([t.points for t in trees])  # type: ignore[union-attr]
    tree_id = np.repeat(np.arange(len(trees), dtype=np.int32), sizes)
    parent = np.concatenate([np.where(t.parent >= 0, t.parent + o, -1)  # type: ignore[union-attr]
                             for t, o in zip(trees, offsets, strict=True)])
    depth = np.concatenate([t.depth for t in trees]).astype(np.int32)  # type: ignore[union-attr]
    stats = np.array([[t.motions_checked, t.states_checked, t.seconds]  # type: ignore[union-attr]
                      for t in trees], dtype=float)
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

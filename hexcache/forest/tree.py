"""One RRT inside M_stable with OMPL, and a group of trees grown in one fresh process. A tree is a
plain OMPL RRT (goal bias 0, a goal that can never be reached) grown from a seed configuration
of the cycle inside M_stable, stopping at exactly ``nodes_per_tree`` vertices: a counting motion
validator accepts edges, and RRT adds one vertex per accepted edge. Every edge is checked at
states spaced at most ``check_step`` [rad] apart (see :mod:`hexrun.artefact.resolution`), end
state first, in one call of a :class:`~hexcache.validity.Validity` (the compiled kernel, or
hexrun's numpy code: the same decisions). Determinism: OMPL's random generator can be seeded
only once per process, before any planner exists. Trees are therefore grown in groups of
:func:`trees_per_process` consecutive trees (a number that depends on the tree size only), each
group in a fresh process seeded from (master seed, group index): the forest does not depend on
the number of jobs or on the executor (local processes, a Dask cluster)."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hexcache.validity import Validity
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


NODES_PER_PROCESS = 4000
"""About this many nodes are grown per fresh process (a fork costs ~10-25 ms here)."""
MAX_TREES_PER_PROCESS = 16


def trees_per_process(nodes_per_tree: int) -> int:
    """Consecutive trees grown in one process: about :data:`NODES_PER_PROCESS` nodes, 1 to
    :data:`MAX_TREES_PER_PROCESS` trees. Depends on the tree size only (determinism)."""
    return max(1, min(MAX_TREES_PER_PROCESS, round(NODES_PER_PROCESS / max(1, nodes_per_tree))))


def tree_groups(n_trees: int, nodes_per_tree: int) -> list[range]:
    """The trees of each process: consecutive ranges of :func:`trees_per_process` trees."""
    per = trees_per_process(nodes_per_tree)
    return [range(g, min(g + per, n_trees)) for g in range(0, n_trees, per)]


def group_seed(master: int, group: range) -> int:
    """OMPL seed of the process growing the trees ``group``, from the master seed (a stable
    hash of the seed and the group's first and last tree)."""
    key = f"hexstab-forest:{master}:{group.start}-{group.stop - 1}"
    digest = hashlib.sha256(key.encode()).digest()
    return int.from_bytes(digest[:4], "little") % (2**31 - 1) + 1


def describe_group(group: range) -> str:
    """``"growing tree 3"`` or ``"growing trees 4-7"`` (for messages)."""
    if len(group) == 1:
        return f"growing tree {group.start}"
    return f"growing trees {group.start}-{group.stop - 1}"


class GroupTask(NamedTuple):
    """Everything a fresh process needs to grow one group of trees (plain, picklable data
    but for ``validity``, which a local fork inherits and a cluster task rebuilds)."""

    group: range
    roots: np.ndarray
    params: ForestParams


def grow_group(validity: Validity, task: GroupTask) -> Iterator[tuple[int, Tree]]:
    """Seed OMPL and grow the trees of ``task.group`` in order, yielding ``(index, tree)``.

    Call in a fresh process (it seeds OMPL's generator, which works once per process).
    """
    from ompl import util as ou

    ou.RNG.setSeed(group_seed(task.params.seed, task.group))
    for k, index in enumerate(task.group):
        yield index, grow_tree(validity, task.roots[k], task.params)


def cycle_box(q_cycle: np.ndarray, margin: float, lower: np.ndarray,
              upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tightest joint box around the cycle, widened by ``margin`` [rad], within the limits."""
    lo = np.maximum(q_cycle.min(axis=0) - margin, lower)
    hi = np.minimum(q_cycle.max(axis=0) + margin, upper)
    return lo, hi


def grow_tree(validity: Validity, root: np.ndarray, params: ForestParams) -> Tree:
    """Grow one RRT from ``root`` inside M_stable, with OMPL's generator as it is (see
    :func:`grow_group` for a seeded one)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    nq = len(root)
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
    edge_states = validity.edge_states

    def state_valid(s: object) -> bool:
        q = np.array(s[0:nq])  # type: ignore[index]
        counts["states"] += 1
        return validity.state_valid(q)

    class CountingValidator(ob.MotionValidator):
        """Accepts an edge when every state on it, spaced <= check_step, is in M_stable."""

        def checkMotion(self, s1: object, s2: object) -> bool:  # noqa: N802 - OMPL's name
            if counts["accepted"] >= target:
                return False  # exactly nodes_per_tree vertices, even if solve runs on
            counts["motions"] += 1
            # one call per motion, as few conversions as can be: the cost is per call
            states = edge_states(np.array(s1[0:nq] + s2[0:nq]), check_step)  # type: ignore[index]
            counts["states"] += abs(states)
            if states < 0:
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

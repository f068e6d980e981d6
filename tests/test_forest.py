"""The forest's tree groups: one fresh process per group, the same forest for any jobs."""

from __future__ import annotations

import numpy as np
import pytest

from hexcache.forest import ForestParams, cycle_box, grow_forest, tree_groups
from hexcache.forest.tree import describe_group, group_seed, trees_per_process
from hexgait import TripodGait
from hexrun.config import HexstabConfig
from hexrun.model.robot import Robot


def test_groups_depend_on_the_tree_size_only() -> None:
    assert trees_per_process(500) == 8 and trees_per_process(25) == 16
    assert trees_per_process(2500) == 2 and trees_per_process(20_000) == 1
    groups = tree_groups(48, 500)
    assert [len(g) for g in groups] == [8] * 6
    assert [i for g in groups for i in g] == list(range(48))
    assert [len(g) for g in tree_groups(5, 1000)] == [4, 1]
    assert describe_group(range(3, 4)) == "growing tree 3"
    assert describe_group(range(4, 8)) == "growing trees 4-7"
    assert len({group_seed(1, g) for g in groups}) == 6
    assert group_seed(1, groups[0]) != group_seed(2, groups[0])


@pytest.fixture(scope="module")
def small(robot: Robot, default_config: HexstabConfig) -> tuple[np.ndarray, ForestParams]:
    cycle = TripodGait(robot, default_config.gait).cycle()
    lo, hi = cycle_box(cycle.q, 0.25, robot.model.lower, robot.model.upper)
    params = ForestParams(nodes_per_tree=1000, seed=3, step=0.05, check_step=0.0032,
                          lower=lo, upper=hi)
    return cycle.q[[0, 80, 160, 240, 320]], params  # two groups: trees 0-3 and 4


def test_the_forest_is_the_same_for_any_number_of_jobs(robot: Robot,
                                                       small: tuple[np.ndarray, ForestParams]
                                                       ) -> None:
    roots, params = small
    seen: list[int] = []
    one = grow_forest(robot.cmap, roots, params, jobs=1)
    two = grow_forest(robot.cmap, roots, params, jobs=2,
                      progress=lambda done, total, nodes, s: seen.append(done))
    assert seen == [1, 2, 3, 4, 5]  # per tree, as the groups send them
    for name in ("points", "parent", "tree", "depth", "roots"):
        assert getattr(one, name).tobytes() == getattr(two, name).tobytes(), name
    np.testing.assert_array_equal(one.stats[:, :2], two.stats[:, :2])
    assert np.bincount(one.tree).tolist() == [1000] * 5
    assert robot.cmap.in_stable(one.points).all()
    # trees of different groups come from differently seeded generators
    first = [one.points[one.tree == t][1:50] for t in range(5)]
    assert all(not np.array_equal(first[0], f) for f in first[1:])

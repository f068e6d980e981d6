"""Algorithm 1's list A: populated as the paper says, consumed in Algorithm 2's order, bounded."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hexrun.geometry import roll_pitch_from_quaternion
from hexrun.index import KDIndex
from hexrun.sensing import check_joints, check_quaternion, check_time
from hexrun.stable_list.populate import StableList


@pytest.fixture
def cloud() -> tuple[KDIndex, np.ndarray]:
    rng = np.random.default_rng(3)
    points = rng.normal(0.0, 0.2, (500, 4))
    return KDIndex.build(points, leaf_size=8), points


def test_each_set_is_k_points_within_r_then_c_current(cloud: tuple[KDIndex, np.ndarray]) -> None:
    index, points = cloud
    sl = StableList(index, points, radius=0.3, k=5, max_sets=10, rng=np.random.default_rng(0))
    q = np.zeros(4)
    drawn = sl.populate(q)
    members = sl.newest()
    assert drawn == 5 and members.shape == (6, 4)
    assert np.array_equal(members[-1], q)  # P^k.append(c_current)
    within = np.linalg.norm(points - q, axis=1) <= 0.3
    for p in members[:-1]:  # each drawn point is a point of P within r
        hit = np.flatnonzero(np.all(points == p, axis=1))
        assert len(hit) == 1 and within[hit[0]]
    assert len({tuple(p) for p in members[:-1]}) == 5  # without replacement


def test_random_select_is_uniform_over_the_neighbourhood(
        cloud: tuple[KDIndex, np.ndarray]) -> None:
    index, points = cloud
    sl = StableList(index, points, radius=0.25, k=3, max_sets=2, rng=np.random.default_rng(1))
    q = np.zeros(4)
    near = set(index.query_radius(q, 0.25).tolist())
    seen: dict[int, int] = {}
    for _ in range(3000):
        sl.populate(q)
        for p in sl.newest()[:-1]:
            i = int(np.flatnonzero(np.all(points == p, axis=1))[0])
            seen[i] = seen.get(i, 0) + 1
    assert set(seen) == near  # every neighbour gets drawn, nothing else
    counts = np.array(list(seen.values()))
    expected = 3000 * 3 / len(near)
    assert np.all(np.abs(counts - expected) < 5 * math.sqrt(expected))


def test_fewer_neighbours_than_k_takes_them_all_and_none_gives_c_current_only(
        cloud: tuple[KDIndex, np.ndarray]) -> None:
    index, points = cloud
    sl = StableList(index, points, radius=1e-9, k=5, max_sets=4, rng=np.random.default_rng(0))
    assert sl.populate(points[7]) == 1  # only the point itself is within r
    assert sl.newest().shape == (2, 4)
    far = np.full(4, 50.0)
    assert sl.populate(far) == 0
    assert np.array_equal(sl.newest(), far[None])


def test_candidates_walk_cloud_points_newest_set_first_then_the_currents(
        cloud: tuple[KDIndex, np.ndarray]) -> None:
    index, points = cloud
    sl = StableList(index, points, radius=0.3, k=2, max_sets=3, rng=np.random.default_rng(0))
    currents = [np.full(4, v) for v in (0.0, 0.01, 0.02, 0.03)]
    for q in currents:
        sl.populate(q)
    assert len(sl) == 3  # bounded: the oldest set was dropped
    walk = list(sl.candidates())
    sets = [sl.newest(age) for age in range(3)]
    cloud_first = [(age, j) for age in range(3) for j in range(len(sets[age]) - 1)]
    currents_last = [(age, len(sets[age]) - 1) for age in range(3)]
    assert [(c.set_age, c.member) for c in walk] == cloud_first + currents_last
    assert all(c.from_cloud for c in walk[: len(cloud_first)])
    for c in walk:
        assert np.array_equal(c.q, sets[c.set_age][c.member])
    lasts = [c for c in walk if not c.from_cloud]
    assert [c.q[0] for c in lasts] == [0.03, 0.02, 0.01]  # c_current of each set, newest first


def test_list_stays_bounded_over_a_long_run(cloud: tuple[KDIndex, np.ndarray]) -> None:
    index, points = cloud
    sl = StableList(index, points, radius=0.3, k=4, max_sets=7, rng=np.random.default_rng(0))
    buffer_id = id(sl._sets)
    for i in range(5000):
        sl.populate(points[i % 500])
    assert len(sl) == 7 and sl.appended == 5000
    assert id(sl._sets) == buffer_id and sl._sets.shape == (7, 5, 4)  # no growth


def test_only_the_sets_held_can_be_read(cloud: tuple[KDIndex, np.ndarray]) -> None:
    """A fresh list holds nothing; after three sets, ages 0 to 2 are readable (newest first)
    and every other age is refused, also once the ring buffer has wrapped."""
    index, points = cloud
    sl = StableList(index, points, radius=0.3, k=2, max_sets=4, rng=np.random.default_rng(1))
    assert len(sl) == 0 and list(sl.candidates()) == []
    with pytest.raises(IndexError):
        sl.newest(0)
    for i in range(3):
        sl.populate(points[i])
    assert len(sl) == 3
    assert [np.array_equal(sl.newest(a)[-1], points[2 - a]) for a in range(3)] == [True] * 3
    for age in (-1, 3, 4, 5):
        with pytest.raises(IndexError, match="out of range"):
            sl.newest(age)
    for i in range(3, 9):  # wrapped: the newest four are held
        sl.populate(points[i])
    assert len(sl) == 4 and np.array_equal(sl.newest(3)[-1], points[5])
    for age in (-1, 4):
        with pytest.raises(IndexError):
            sl.newest(age)


def test_quaternion_roll_pitch_convention() -> None:
    # R = Ry(p) Rx(r) as a quaternion qy * qx
    r, p = 0.1, -0.07
    q = (math.cos(r / 2) * math.cos(p / 2), math.sin(r / 2) * math.cos(p / 2),
         math.cos(r / 2) * math.sin(p / 2), -math.sin(r / 2) * math.sin(p / 2))
    assert roll_pitch_from_quaternion(*q) == pytest.approx((r, p), abs=1e-12)
    # a yaw in front does not change roll and pitch
    yaw = 0.8
    qz = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    w1, x1, y1, z1 = qz
    w2, x2, y2, z2 = q
    composed = (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)
    assert roll_pitch_from_quaternion(*composed) == pytest.approx((r, p), abs=1e-12)


@pytest.mark.parametrize("quat, ok", [((1, 0, 0, 0), True), ((1.05, 0, 0, 0), True),
                                      ((2, 0, 0, 0), False), ((math.nan, 0, 0, 0), False),
                                      ((1, 0, 0), False), ("abcd", False), (None, False)])
def test_quaternion_validation(quat: object, ok: bool) -> None:
    assert (check_quaternion(quat).reason == "") is ok


def test_joint_and_time_validation() -> None:
    lo, hi = -np.ones(3), np.ones(3)
    assert check_joints([0, 0.5, -0.5], lo, hi, 0.05).reason == ""
    assert "2 values, expected 3" in check_joints([0, 0.5], lo, hi, 0.05).reason
    assert "NaN" in check_joints([0, math.nan, 0], lo, hi, 0.05).reason
    assert "beyond" in check_joints([0, 1.2, 0], lo, hi, 0.05).reason
    assert check_time(1.0, 0.5)[1] == ""
    assert "not after" in check_time(0.5, 0.5)[1]
    assert "not finite" in check_time(math.inf, 0.0)[1]
    assert "not a number" in check_time("x", 0.0)[1]

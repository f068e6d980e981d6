"""Algorithm 2's walk when the list A is exhausted (hexrun.recovery.walk): the points of P
nearest c_current, nearest first, from the smallest of r, 2r, 4r, 8r that holds k of them
(or what 8r holds), then A again, round after round; nothing at all when nothing is near."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexrun import RuntimeConfig, load
from hexrun.artefact.cache import StableCache
from hexrun.events import EventLog
from hexrun.index import KDIndex
from hexrun.recovery.walk import CandidateWalk
from hexrun.stable_list.populate import StableList

R, K = 0.1, 5  # [rad] the list's radius, points per set


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


def _cloud(q: np.ndarray, distances: list[float], seed: int = 0) -> np.ndarray:
    """Points at the given distances [rad] from ``q``, each in its own random direction."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(len(distances), len(q)))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return q + u * np.asarray(distances)[:, None]


def _walk(cache: StableCache, points: np.ndarray, sets: list[np.ndarray] = ()) -> tuple[
        CandidateWalk, EventLog]:
    index = KDIndex.build(points, leaf_size=4)
    stable = StableList(index, points, R, K, 8, np.random.default_rng(0))
    for q in sets:
        stable.populate(q)
    walk = CandidateWalk(stable, points, index, cache.model, cache.cmap.constraints,
                         RuntimeConfig(radius=R, k=K, candidate_order="paper"))
    walk.start((0,))
    return walk, EventLog()


def _take(walk: CandidateWalk, log: EventLog, q: np.ndarray, n: int) -> list:
    return [walk.next(0.0, q, log) for _ in range(n)]


def _rows(points: np.ndarray, candidates: list) -> list[int]:
    return [int(np.flatnonzero(np.all(points == c.q, axis=1))[0]) for c in candidates]


def test_the_nearest_k_come_nearest_first_from_the_first_radius_holding_k(
        cache: StableCache) -> None:
    q = cache.cycle_q[0]
    distances = [0.5 * R, 1.5 * R, 1.55 * R, 1.6 * R, 1.7 * R, 1.8 * R, 1.9 * R, 3 * R]
    points = _cloud(q, distances)
    walk, log = _walk(cache, points)
    got = _take(walk, log, q, K)
    assert _rows(points, got) == [0, 1, 2, 3, 4]  # within 2 r, the first radius holding k
    d = np.linalg.norm(points[_rows(points, got)] - q, axis=1)
    assert np.all(np.diff(d) >= 0) and d[0] == pytest.approx(0.5 * R)  # nearest first
    assert [(c.set_age, c.member, c.from_cloud) for c in got] == [(-1, j, True)
                                                                for j in range(K)]
    assert len(log.of("list_exhausted")) == 1


def test_fewer_than_k_near_are_not_taken_while_a_wider_radius_holds_k(
        cache: StableCache) -> None:
    """One point within r (and within 2r), six more within 4r: the five nearest of those,
    not the one alone."""
    q = cache.cycle_q[0]
    points = _cloud(q, [1.5 * R] + [3.0 * R + 0.05 * R * i for i in range(6)], seed=1)
    walk, log = _walk(cache, points)
    got = _take(walk, log, q, K)
    assert _rows(points, got) == [0, 1, 2, 3, 4]


def test_what_the_widest_radius_holds_is_taken_when_it_holds_fewer_than_k(
        cache: StableCache) -> None:
    q = cache.cycle_q[0]
    points = _cloud(q, [7.5 * R, 7.8 * R, 20 * R], seed=2)
    walk, log = _walk(cache, points)
    got = _take(walk, log, q, 4)
    assert _rows(points, got[:2]) == [0, 1]  # within 8 r, nearest first
    assert _rows(points, got[2:]) == [0, 1]  # the next round: the same again
    assert len(log.of("list_exhausted")) == 1  # rounds go on without a new exhaustion
    far = _cloud(q, [8.5 * R, 20 * R], seed=3)
    walk, log = _walk(cache, far)
    assert walk.next(0.0, q, log) is None  # nothing within 8 r: nothing to try


def test_after_the_nearest_points_the_list_is_walked_again(cache: StableCache) -> None:
    """A exhausted: P's points near c_current, then A's candidates again (not the nearest
    points once more), round after round."""
    q = cache.cycle_q[0]
    points = _cloud(q, [0.5 * R + 0.01 * R * i for i in range(12)], seed=4)
    walk, log = _walk(cache, points, sets=[points[0]])
    first = _take(walk, log, q, K + 1)  # the set: K points of P within r, then its c_current
    assert [c.set_age for c in first] == [0] * (K + 1)
    fallback = _take(walk, log, q, K)
    assert [c.set_age for c in fallback] == [-1] * K
    again = _take(walk, log, q, K + 1)
    assert [(c.set_age, c.member) for c in again] == [(c.set_age, c.member) for c in first]
    assert all(np.array_equal(a.q, b.q) for a, b in zip(again, first, strict=True))

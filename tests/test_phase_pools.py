"""The list's pools around the cycle: the same answers as the whole KD-tree where they cover
c_current, the tree's answer elsewhere, a random subset only when a pool is cut."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from hexrun import RuntimeConfig, Stabiliser, load
from hexrun.artefact.cache import StableCache
from hexrun.config.runtime import runtime_from_dict
from hexrun.errors import ConfigError
from hexrun.index import KDIndex
from hexrun.stable_list.pools import PhasePools


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


def _near_cycle(cache: StableCache, n: int, sigma: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rows = rng.integers(0, len(cache.cycle_q), n)
    return cache.cycle_q[rows] + rng.normal(0.0, sigma, (n, cache.nq))


def test_a_region_holds_every_point_within_its_reach() -> None:
    rng = np.random.default_rng(4)
    points = rng.normal(0.0, 0.3, (3000, 6))
    index = KDIndex.build(points, leaf_size=16)
    for centre in rng.normal(0.0, 0.3, (20, 6)):
        region = index.region(centre, 0.4)
        inside = np.flatnonzero(np.linalg.norm(points - centre, axis=1) <= 0.4)
        got = index.query_radius(centre, 0.4, region)
        assert np.array_equal(got, inside)
        assert region.n_points >= len(inside)
        assert len(region.leaves) < index.stats()["n_leaves"]  # it does leave leaves out


def test_pools_answer_as_the_whole_tree_where_they_cover(cache: StableCache) -> None:
    pools = PhasePools(cache.index, cache.cycle_q, 0.15, 3.0, 10_000)
    assert pools.exact
    answered = 0
    for sigma in (0.01, 0.04, 0.1):
        for q in _near_cycle(cache, 300, sigma, 1):
            got = pools.query(q, 0.15)
            if got is None:  # too far from the cycle: the caller asks the tree
                assert np.min(np.linalg.norm(cache.cycle_q - q, axis=1)) > pools.reach
                continue
            answered += 1
            want = cache.index.query_radius(q, 0.15)
            assert got.dtype == want.dtype and np.array_equal(got, want)
    assert answered > 300 and pools.missed > 0  # both branches taken
    assert pools.answered == answered


def test_a_hint_is_only_a_hint(cache: StableCache) -> None:
    pools = PhasePools(cache.index, cache.cycle_q, 0.15, 3.0, 10_000)
    q = cache.cycle_q[10] + 0.01
    far = (10 + len(cache.cycle_q) // 2) % len(cache.cycle_q)  # half a cycle away
    for hint in (10, far, -3, 10**9, None):
        assert np.array_equal(pools.query(q, 0.15, hint), cache.index.query_radius(q, 0.15))
    assert pools.query(q, 0.2) is None  # a larger r than the pools were made for
    assert pools.query(np.full(cache.nq, np.nan), 0.15) is None


def test_the_list_is_the_same_with_and_without_pools(cache: StableCache) -> None:
    """A walk along the cycle fills the list with the same sets either way (the pools
    change the cost of the query, not its answer)."""
    sets = []
    for scale in (3.0, 0.0):
        stab = Stabiliser(cache, RuntimeConfig(list_pool_scale=scale, track_detection=False))
        assert (stab.stable_list.pools is None) == (scale == 0)
        rng = np.random.default_rng(5)
        n = len(cache.cycle_q)
        for i in range(200):
            t = (i + 1) / 35
            stab.on_imu(t - 0.001, (1.0, 0.0, 0.0, 0.0))
            stab.on_joints(t, cache.cycle_q[int(t / cache.cycle_period * n) % n]
                           + rng.normal(0.0, 0.002, cache.nq))
        assert stab.stable_list.appended > 100
        sets.append([stab.stable_list.newest(a) for a in range(len(stab.stable_list))])
        if scale:
            assert stab.stable_list.pools.answered > 100  # type: ignore[union-attr]
        stab.close()
    assert len(sets[0]) == len(sets[1])
    assert all(np.array_equal(a, b) for a, b in zip(*sets, strict=True))


def test_a_cut_pool_gives_a_seeded_subset(cache: StableCache) -> None:
    answers = []
    for _ in range(2):
        pools = PhasePools(cache.index, cache.cycle_q, 0.15, 3.0, 2, seed=7)
        assert not pools.exact and pools.subsampled > 0
        assert pools.leaf_counts().max() == 2
        got = [pools.query(q, 0.15) for q in _near_cycle(cache, 100, 0.01, 2)]
        answers.append(got)
        for q, a in zip(_near_cycle(cache, 100, 0.01, 2), got, strict=True):
            assert a is not None
            assert np.isin(a, cache.index.query_radius(q, 0.15)).all()
    assert all(np.array_equal(a, b) for a, b in zip(*answers, strict=True))  # deterministic


@pytest.mark.parametrize("scale", [0.5, 1.0, -1.0])
def test_a_pool_scale_must_be_off_or_above_one(scale: float) -> None:
    with pytest.raises(ConfigError, match="list_pool_scale"):
        runtime_from_dict({"list_pool_scale": scale})
    assert runtime_from_dict({"list_pool_scale": 0}).list_pool_scale == 0
    assert dataclasses.replace(RuntimeConfig(), list_pool_leaves=8).list_pool_leaves == 8


def test_the_pools_check_their_arguments(cache: StableCache) -> None:
    for radius, scale, leaves in ((0.15, 3.0, 0), (0.15, 1.0, 8), (0.0, 3.0, 8),
                                  (-0.1, 3.0, 8)):
        with pytest.raises(ConfigError, match="list_pool_scale"):
            PhasePools(cache.index, cache.cycle_q, radius, scale, leaves)
    pools = PhasePools(cache.index, cache.cycle_q, 0.15, 1.001, 1)  # the smallest allowed
    assert pools.leaf_counts().max() == 1
    assert (pools.answered, pools.missed, pools.last_sample) == (0, 0, -1)  # a fresh start


def test_a_pool_at_the_leaf_limit_is_whole(cache: StableCache) -> None:
    most = int(PhasePools(cache.index, cache.cycle_q, 0.15, 3.0, 10_000).leaf_counts().max())
    whole = PhasePools(cache.index, cache.cycle_q, 0.15, 3.0, most)
    assert whole.exact and whole.subsampled == 0
    cut = PhasePools(cache.index, cache.cycle_q, 0.15, 3.0, most - 1)
    whole_counts = whole.leaf_counts()
    assert not cut.exact and cut.subsampled == int((whole_counts > most - 1).sum()) >= 1
    assert np.array_equal(cut.leaf_counts(), np.minimum(whole_counts, most - 1))


def test_a_covering_hint_answers_from_its_own_pool(cache: StableCache) -> None:
    """The tracker's phase is tried first, also at the cycle's first and last samples: with
    cut pools (each a different subset) the hint's pool answers, not the nearest sample's."""
    n = len(cache.cycle_q)
    for h in (0, 1, n // 2, n - 1):
        pools = PhasePools(cache.index, cache.cycle_q, 0.15, 3.0, 2, seed=3)
        x = cache.cycle_q[h] + 0.55 * (cache.cycle_q[(h + 1) % n] - cache.cycle_q[h])
        assert pools.query(x, 0.15, hint=h) is not None
        assert pools.last_sample == h
        assert pools.query(x, 0.15) is not None  # no hint: the nearest (h + 1) answers
        assert pools.last_sample == (h + 1) % n
    pools.query(np.full(cache.nq, 9.0), 0.15)
    assert pools.missed == 1


def test_pools_on_a_dense_cloud_answer_exactly_up_to_their_reach() -> None:
    """Many points near a synthetic cycle, queries placed just inside the pools' reach of a
    cycle sample: every answer equals brute force (a reach too long, or a pool too short,
    misses points at the pool's edge)."""
    rng = np.random.default_rng(11)
    phase = np.linspace(0.0, 2 * np.pi, 90, endpoint=False)
    cycle = np.stack([np.cos(phase), np.sin(phase), 0.3 * np.cos(2 * phase),
                      0.3 * np.sin(2 * phase), 0.2 * np.cos(3 * phase), np.zeros(90)], axis=1)
    points = cycle[rng.integers(0, 90, 40_000)] + rng.normal(0.0, 0.08, (40_000, 6))
    index = KDIndex.build(points, leaf_size=8)
    r = 0.1
    pools = PhasePools(index, cycle, r, 2.0, 10**6)
    assert pools.exact
    wrong = answered = 0
    for i in rng.integers(0, 90, 400):
        u = rng.normal(size=6)
        x = cycle[i] + u / np.linalg.norm(u) * pools.reach * rng.uniform(0.95, 1.0)
        got = pools.query(x, r, hint=int(i))
        if got is None:
            continue
        answered += 1
        want = np.flatnonzero(np.linalg.norm(points - x, axis=1) <= r)
        wrong += not np.array_equal(got, want)
    assert answered > 350 and wrong == 0


def test_a_smaller_radius_is_answered_from_the_pools_too(cache: StableCache) -> None:
    pools = PhasePools(cache.index, cache.cycle_q, 0.15, 3.0, 10_000)
    q = cache.cycle_q[7] + 0.005
    for r in (0.15, 0.1, 0.01):
        got = pools.query(q, r)
        assert got is not None and np.array_equal(got, cache.index.query_radius(q, r))
    assert (pools.answered, pools.missed) == (3, 0)

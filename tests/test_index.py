"""The KD-tree index: exact radius queries, stored layout, load-time verification."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexrun.errors import ArtefactValueError, HexstabError, IndexCorruptError
from hexrun.index import KDIndex

DIM = 18


def brute(P: np.ndarray, x: np.ndarray, r: float) -> np.ndarray:
    """The reference definition of a radius query."""
    return np.flatnonzero(np.sum((P - x) ** 2, axis=1) <= r * r)


def tube(n: int, seed: int, noise: float = 0.05) -> np.ndarray:
    """Points around a closed curve in 18-D, like a cloud grown around a gait cycle."""
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2.0 * np.pi, n)
    k = np.arange(1, DIM + 1)
    curve = 0.4 * np.sin(np.outer(phase, k % 3 + 1) + k)  # (n, 18)
    return curve + rng.normal(0.0, noise, (n, DIM))


@pytest.fixture(scope="module")
def cloud() -> np.ndarray:
    return tube(3000, seed=1)


@pytest.fixture(scope="module")
def index(cloud: np.ndarray) -> KDIndex:
    return KDIndex.build(cloud, leaf_size=16)


def near_queries(P: np.ndarray, n: int, seed: int, noise: float = 0.02) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return P[rng.integers(0, len(P), n)] + rng.normal(0.0, noise, (n, P.shape[1]))


# ---------------------------------------------------------------------- exactness


@pytest.mark.parametrize("r", [0.0, 0.05, 0.15, 0.25, 1.0, 1e6])
def test_matches_brute_force_on_a_tube(cloud: np.ndarray, index: KDIndex, r: float) -> None:
    Q = near_queries(cloud, 40, seed=2)
    for x in Q:
        got = index.query_radius(x, r)
        assert got.dtype == np.int64
        np.testing.assert_array_equal(got, brute(cloud, x, r))
        assert index.count_radius(x, r) == got.size
    assert index.verify_against_brute_force(Q, r) == []


@pytest.mark.parametrize(("n", "d", "leaf_size"),
                         [(1, 18, 32), (2, 18, 32), (31, 18, 32), (32, 18, 32), (33, 18, 32),
                          (500, 3, 2), (700, 1, 4), (1000, 18, 7)])
def test_matches_brute_force_on_uniform_data(n: int, d: int, leaf_size: int) -> None:
    rng = np.random.default_rng(n * 100 + d)
    P = rng.uniform(-1.0, 1.0, (n, d))
    ix = KDIndex.build(P, leaf_size=leaf_size)
    Q = np.vstack([P[: min(n, 5)], rng.uniform(-1.2, 1.2, (10, d))])
    for r in (0.0, 0.1, 0.5, 1.5, 100.0):
        for x in Q:
            np.testing.assert_array_equal(ix.query_radius(x, r), brute(P, x, r))
        assert ix.verify_against_brute_force(Q, r) == []


def test_radius_zero_finds_exactly_the_equal_points(cloud: np.ndarray, index: KDIndex) -> None:
    x = cloud[123]
    got = index.query_radius(x, 0.0)
    assert 123 in got
    assert all((cloud[i] == x).all() for i in got)


def test_points_on_the_sphere_are_included() -> None:
    r = 0.25  # dyadic and x = 0, so r*r is exact and ||+-r e_k||^2 == r*r exactly
    x = np.zeros(DIM)
    eye = np.vstack([np.eye(DIM), -np.eye(DIM)])  # (36, 18)
    on = r * eye
    outside = np.nextafter(r, np.inf) * eye  # one ulp further out
    inside = np.nextafter(r, 0.0) * eye
    P = np.vstack([on, outside, inside, tube(300, seed=3)])
    ix = KDIndex.build(P, leaf_size=4)
    got = set(ix.query_radius(x, r).tolist())
    np.testing.assert_array_equal(ix.query_radius(x, r), brute(P, x, r))
    assert set(range(36)) <= got
    assert not set(range(36, 72)) & got
    assert set(range(72, 108)) <= got


@pytest.mark.parametrize("r", [0.15, 0.1 + 1e-9, 0.2])
def test_points_within_rounding_of_the_sphere(r: float) -> None:
    """Points a few ulps either side of the sphere in all directions stress the pruning."""
    rng = np.random.default_rng(8)
    x = rng.normal(0.0, 0.5, DIM)
    u = rng.normal(0.0, 1.0, (400, DIM))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    P = np.vstack([x + r * u, x + r * (1 + 1e-15) * u, x + r * (1 - 1e-15) * u,
                   x + rng.normal(0.0, 0.1, (600, DIM))])
    for leaf_size in (2, 8, 32):
        ix = KDIndex.build(P, leaf_size=leaf_size)
        np.testing.assert_array_equal(ix.query_radius(x, r), brute(P, x, r))
        assert ix.verify_against_brute_force(x, r) == []


@pytest.mark.parametrize("r", [1e-9, 0.05, 0.15, 0.3])
def test_points_within_float32_rounding_of_the_sphere(r: float) -> None:
    """Rows inside the fast path's float32 error band must be settled by the definition."""
    rng = np.random.default_rng(9)
    x = rng.normal(0.0, 0.3, DIM)
    u = rng.normal(0.0, 1.0, (300, DIM))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    scale = 1.0 + np.repeat(np.arange(-15, 15) * 1e-7, 10)[:, None]  # (300, 1)
    P = np.vstack([x + r * scale * u, x + rng.normal(0.0, 0.2, (700, DIM))])
    ix = KDIndex.build(P, leaf_size=16)
    np.testing.assert_array_equal(ix.query_radius(x, r), brute(P, x, r))
    assert ix.count_radius(x, r) == brute(P, x, r).size


def test_typical_queries_take_the_fast_path(cloud: np.ndarray, index: KDIndex) -> None:
    """A guard against a bound so loose that every query falls back to float64."""
    Q = near_queries(cloud, 50, seed=10)
    final = [index._hits(x, 0.3)[1] for x in Q]  # (indices, answered by the definition)
    assert sum(final) <= 10


@pytest.mark.parametrize("scale", [2.0**-130, 2.0**-70, 1e-12, 1e6, 1e20, 1e150])
def test_extreme_magnitudes_stay_exact(scale: float) -> None:
    """float32 underflow (tiny scales) and overflow (huge ones) must not cost exactness."""
    rng = np.random.default_rng(11)
    P = rng.normal(0.0, 1.0, (400, 5)) * scale
    ix = KDIndex.build(P, leaf_size=8)
    Q = np.vstack([P[:3], rng.normal(0.0, scale, (3, 5))])
    for r in (0.0, 0.5 * scale, 2.0 * scale):
        assert ix.verify_against_brute_force(Q, r) == []


def test_far_queries_and_huge_radii(index: KDIndex, cloud: np.ndarray) -> None:
    far = np.full(DIM, 1e200)
    assert index.query_radius(far, 1.0).size == 0  # warnings are errors here, too
    with np.errstate(all="raise"):
        assert index.query_radius(far, 1.0).size == 0
        want = brute(cloud, cloud[1], 0.2)
        np.testing.assert_array_equal(index.query_radius(cloud[1], 0.2), want)
        s = 2.0**-70  # float32 underflows in the fast path; exact scaling in float64
        tiny = KDIndex.build(cloud * s)
        np.testing.assert_array_equal(tiny.query_radius(cloud[1] * s, 0.2 * s), want)
    np.testing.assert_array_equal(index.query_radius(cloud[0], 1e20), np.arange(len(cloud)))
    np.testing.assert_array_equal(index.query_radius(cloud[0], 1e300), np.arange(len(cloud)))


def test_concurrent_queries_agree(index: KDIndex, cloud: np.ndarray) -> None:
    Q = near_queries(cloud, 200, seed=12)
    want = [brute(cloud, x, 0.2) for x in Q]

    def run(_: int) -> bool:
        pairs = zip(Q, want, strict=True)
        return all(np.array_equal(index.query_radius(x, 0.2), w) for x, w in pairs)

    with ThreadPoolExecutor(max_workers=4) as pool:
        assert all(pool.map(run, range(4)))


def test_verifier_reports_wrong_answers(cloud: np.ndarray, index: KDIndex) -> None:
    class Dropping(KDIndex):
        def query_radius(self, x: np.ndarray, r: float) -> np.ndarray:
            return super().query_radius(x, r)[1:]

    broken = Dropping.from_arrays(cloud, index.to_arrays(), index.attrs())
    problems = broken.verify_against_brute_force(cloud[:3], 0.2)
    assert len(problems) == 3
    assert "missing" in problems[0]


def test_duplicate_points() -> None:
    rng = np.random.default_rng(4)
    base = rng.normal(0.0, 0.1, (20, DIM))
    P = np.vstack([np.repeat(base[:1], 100, axis=0), np.repeat(base, 7, axis=0)])
    ix = KDIndex.build(P, leaf_size=8)
    for x in (base[0], base[5], base[5] + 0.01):
        for r in (0.0, 0.03, 0.3):
            np.testing.assert_array_equal(ix.query_radius(x, r), brute(P, x, r))
    assert ix.query_radius(base[0], 0.0).size == 107


def test_single_point_and_fewer_points_than_a_leaf() -> None:
    P = np.zeros((1, DIM))
    ix = KDIndex.build(P)
    assert ix.stats()["n_leaves"] == 1
    np.testing.assert_array_equal(ix.query_radius(np.zeros(DIM), 0.0), [0])
    assert ix.query_radius(np.full(DIM, 1.0), 1.0).size == 0
    P = tube(10, seed=5)
    ix = KDIndex.build(P, leaf_size=32)
    assert ix.stats()["depth"] == 0
    np.testing.assert_array_equal(ix.query_radius(P[0], 10.0), np.arange(10))


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 200), d=st.integers(1, 6), leaf_size=st.integers(2, 20),
       seed=st.integers(0, 2**16), r=st.floats(0.0, 3.0))
def test_property_matches_brute_force(n: int, d: int, leaf_size: int, seed: int,
                                      r: float) -> None:
    rng = np.random.default_rng(seed)
    P = np.round(rng.normal(0.0, 1.0, (n, d)), 1)  # rounding makes ties and duplicates
    ix = KDIndex.build(P, leaf_size=leaf_size)
    Q = np.vstack([P[:3], np.round(rng.normal(0.0, 1.0, (3, d)), 1)])
    assert ix.verify_against_brute_force(Q, r) == []


# ---------------------------------------------------------------------- bad queries


@pytest.mark.parametrize("r", [0.1, float("inf"), float("nan"), -0.1])
def test_bad_values_give_an_empty_answer(index: KDIndex, cloud: np.ndarray, r: float) -> None:
    x = cloud[0].copy()
    x[3] = np.nan
    for q, rr in ((x, 0.1), (cloud[0], r if r != 0.1 else float("nan"))):
        got = index.query_radius(q, rr)
        assert got.size == 0 and got.dtype == np.int64
        assert index.count_radius(q, rr) == 0
    x[3] = np.inf
    assert index.query_radius(x, 0.2).size == 0


@pytest.mark.parametrize("shape", [(DIM - 1,), (1, DIM), (), (DIM, 2)])
def test_wrong_query_shape_raises_a_hexstab_error(index: KDIndex, shape: tuple) -> None:
    with pytest.raises(HexstabError, match="shape") as info:
        index.query_radius(np.zeros(shape), 0.1)
    assert not isinstance(info.value, ValueError)


@pytest.mark.parametrize(("x", "r"), [([[0.0] * 3, [0.0]], 0.1), (np.zeros(DIM), "wide"),
                                      (np.zeros(DIM), None), ("x", 0.1)])
def test_malformed_queries_raise_a_hexstab_error(index: KDIndex, x: object, r: object) -> None:
    with pytest.raises(HexstabError):
        index.query_radius(x, r)  # type: ignore[arg-type]


def test_query_accepts_lists_and_ints(index: KDIndex, cloud: np.ndarray) -> None:
    np.testing.assert_array_equal(index.query_radius(cloud[7].tolist(), 1),
                                  brute(cloud, cloud[7], 1.0))


# ---------------------------------------------------------------------- build


def test_build_is_deterministic(cloud: np.ndarray) -> None:
    P = np.vstack([cloud, np.round(cloud[:500], 1)])  # ties on split coordinates
    a = KDIndex.build(P, leaf_size=16)
    b = KDIndex.build(P.copy(), leaf_size=16)
    assert a.attrs() == b.attrs()
    for name, arr in a.to_arrays().items():
        other = b.to_arrays()[name]
        assert arr.dtype == other.dtype and arr.shape == other.shape
        np.testing.assert_array_equal(arr, other)


def test_fortran_ordered_points() -> None:
    P = np.asfortranarray(tube(500, seed=14))
    ix = KDIndex.build(P, leaf_size=8)
    loaded = KDIndex.from_arrays(P, ix.to_arrays(), ix.attrs())
    assert loaded.verify_against_brute_force(near_queries(P, 20, seed=15), 0.2) == []


def test_build_keeps_its_own_copy_of_the_points() -> None:
    P = tube(200, seed=13)
    ix = KDIndex.build(P, leaf_size=8)
    x = P[0].copy()
    want = brute(P, x, 0.2)
    P += 10.0
    np.testing.assert_array_equal(ix.query_radius(x, 0.2), want)


def test_stats(index: KDIndex, cloud: np.ndarray) -> None:
    stats = index.stats()
    assert stats["n_points"] == len(cloud) and stats["dim"] == DIM
    assert stats["n_leaves"] == 2 ** stats["depth"]
    assert stats["leaf_points_min"] * stats["n_leaves"] <= len(cloud)
    assert 0.0 < stats["leaf_radius_min"] <= stats["leaf_radius_mean"] <= stats["leaf_radius_max"]
    assert stats["stored_bytes"] > 0 and stats["runtime_bytes"] > 0


def test_layout_dtypes_shapes_and_balance(index: KDIndex, cloud: np.ndarray) -> None:
    arrays, attrs = index.to_arrays(), index.attrs()
    n, d, depth = len(cloud), DIM, attrs["depth"]
    n_nodes = 2 ** (depth + 1) - 1
    want = {"perm": (np.int64, (n,)), "node_start": (np.int64, (n_nodes,)),
            "node_stop": (np.int64, (n_nodes,)), "node_lo": (np.float64, (n_nodes, d)),
            "node_hi": (np.float64, (n_nodes, d)), "split_dim": (np.int32, (n_nodes,)),
            "split_value": (np.float64, (n_nodes,)),
            "leaf_center": (np.float64, (2**depth, d))}
    assert {k: (v.dtype.type, v.shape) for k, v in arrays.items()} == want
    assert attrs == {"kind": KDIndex.KIND, "leaf_size": 16, "n_points": n, "dim": d,
                     "depth": depth, "n_nodes": n_nodes, "n_leaves": 2**depth}
    np.testing.assert_array_equal(np.sort(arrays["perm"]), np.arange(n))
    stats = index.stats()
    assert stats["leaf_points_max"] <= 16
    assert stats["leaf_points_max"] - stats["leaf_points_min"] <= 1
    assert all(not a.flags.writeable for a in arrays.values())


@pytest.mark.parametrize("bad", [np.zeros((0, DIM)), np.zeros(DIM),
                                 np.array([[0.0, np.nan]]), np.array([[np.inf, 0.0]])])
def test_build_rejects_bad_points(bad: np.ndarray) -> None:
    with pytest.raises(ArtefactValueError):
        KDIndex.build(bad)


@pytest.mark.parametrize("leaf_size", [0, 1, -3, 2.5, True])
def test_build_rejects_bad_leaf_size(leaf_size: object) -> None:
    with pytest.raises(ArtefactValueError, match="leaf_size"):
        KDIndex.build(np.zeros((4, 2)), leaf_size=leaf_size)  # type: ignore[arg-type]


# ---------------------------------------------------------------------- storage round trip


def test_round_trip_gives_identical_answers(cloud: np.ndarray, index: KDIndex) -> None:
    arrays = {k: v.copy() for k, v in index.to_arrays().items()}
    loaded = KDIndex.from_arrays(cloud.copy(), arrays, dict(index.attrs()))
    for x in near_queries(cloud, 30, seed=6):
        for r in (0.1, 0.2):
            np.testing.assert_array_equal(loaded.query_radius(x, r), index.query_radius(x, r))
    assert loaded.stats() == index.stats()


def test_index_without_leaf_centres_loads(cloud: np.ndarray, index: KDIndex) -> None:
    """Files written before leaf_center existed (schema 1.0 golden file) still load."""
    arrays = {k: v for k, v in index.to_arrays().items() if k != "leaf_center"}
    loaded = KDIndex.from_arrays(cloud, arrays, index.attrs())
    assert set(loaded.to_arrays()) == set(arrays)
    assert loaded.verify_against_brute_force(near_queries(cloud, 30, seed=16), 0.2) == []


def test_round_trip_through_big_endian_arrays(cloud: np.ndarray, index: KDIndex) -> None:
    """Another platform's byte order (as h5py may hand it back) loads the same index."""
    arrays = {k: v.astype(v.dtype.newbyteorder(">")) for k, v in index.to_arrays().items()}
    loaded = KDIndex.from_arrays(cloud.astype(">f8"), arrays, index.attrs())
    x = cloud[9]
    np.testing.assert_array_equal(loaded.query_radius(x, 0.2), brute(cloud, x, 0.2))


def test_round_trip_through_hdf5(cloud: np.ndarray, index: KDIndex, tmp_path: Path) -> None:
    """The layout survives h5py as plain datasets and attributes (what the artefact does)."""
    h5py = pytest.importorskip("h5py")
    path = tmp_path / "index.h5"
    with h5py.File(path, "w") as f:
        group = f.create_group("index")
        for name, arr in index.to_arrays().items():
            group.create_dataset(name, data=arr)
        group.attrs.update(index.attrs())
    with h5py.File(path, "r") as f:
        arrays = {name: ds[()] for name, ds in f["index"].items()}
        attrs = dict(f["index"].attrs)
    loaded = KDIndex.from_arrays(cloud, arrays, attrs, file=str(path))
    x = cloud[11]
    np.testing.assert_array_equal(loaded.query_radius(x, 0.2), brute(cloud, x, 0.2))


Mutation = Callable[[dict[str, np.ndarray], int], None]


def _dup_perm(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["perm"][1] = a["perm"][0]


def _leaf_gap(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["node_start"][first_leaf + 3] += 1


def _last_leaf_short(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["node_stop"][-1] -= 1


def _lo_excludes_points(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["node_lo"][first_leaf + 2] += 1e-9


def _hi_excludes_points(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["node_hi"][first_leaf + 5, 4] -= 1e-9


def _parent_box_too_small(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["node_hi"][1, :] -= 0.01


def _nan_bound(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["node_lo"][7, 3] = np.nan


def _inf_bound(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["node_hi"][0, 0] = np.inf


def _bad_split_value(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["split_value"][0] = a["node_hi"][0, a["split_dim"][0]] + 1.0


def _bad_split_dim(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["split_dim"][0] = DIM


def _leaf_split_dim(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["split_dim"][-1] = 0


def _perm_int32(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["perm"] = a["perm"].astype(np.int32)


def _lo_float32(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["node_lo"] = a["node_lo"].astype(np.float32)


def _hi_short(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["node_hi"] = a["node_hi"][:-1]


def _perm_2d(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["perm"] = a["perm"][:, None]


def _perm_out_of_range(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["perm"][5] = len(a["perm"])


def _missing_stop(a: dict[str, np.ndarray], first_leaf: int) -> None:
    del a["node_stop"]


def _centre_outside(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["leaf_center"][4] = a["node_hi"][first_leaf + 4] + 0.5


def _centre_nan(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["leaf_center"][0, 0] = np.nan


def _centre_shape(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["leaf_center"] = a["leaf_center"][:, :-1]


def _not_an_array(a: dict[str, np.ndarray], first_leaf: int) -> None:
    a["split_value"] = a["split_value"].tolist()  # type: ignore[assignment]


@pytest.mark.parametrize(("mutate", "name"), [
    (_dup_perm, "perm"), (_perm_out_of_range, "perm"), (_perm_int32, "perm"),
    (_perm_2d, "perm"), (_leaf_gap, "node_start"), (_last_leaf_short, "node_stop"),
    (_missing_stop, "node_stop"), (_lo_excludes_points, "node_lo"),
    (_hi_excludes_points, "node_hi"), (_parent_box_too_small, "node_hi"),
    (_nan_bound, "node_lo"), (_inf_bound, "node_hi"), (_lo_float32, "node_lo"),
    (_hi_short, "node_hi"), (_bad_split_value, "split_value"), (_bad_split_dim, "split_dim"),
    (_leaf_split_dim, "split_dim"), (_not_an_array, "split_value"),
    (_centre_outside, "leaf_center"), (_centre_nan, "leaf_center"),
    (_centre_shape, "leaf_center"),
])
def test_from_arrays_rejects_corruption(cloud: np.ndarray, index: KDIndex, mutate: Mutation,
                                        name: str) -> None:
    arrays = {k: v.copy() for k, v in index.to_arrays().items()}
    mutate(arrays, index.attrs()["n_leaves"] - 1)
    with pytest.raises(IndexCorruptError) as info:
        KDIndex.from_arrays(cloud, arrays, index.attrs(), file="cache.h5")
    assert info.value.hdf5_path == f"/index/{name}"
    assert f"cache.h5:/index/{name}" in str(info.value)


@pytest.mark.parametrize(("key", "value"), [("kind", "hexstab-kdtree-v0"), ("n_points", 5),
                                            ("dim", 17), ("depth", 3), ("leaf_size", 8),
                                            ("leaf_size", "16"), ("n_leaves", 3)])
def test_from_arrays_rejects_bad_attributes(cloud: np.ndarray, index: KDIndex, key: str,
                                            value: object) -> None:
    attrs = {**index.attrs(), key: value}
    with pytest.raises(IndexCorruptError, match=key) as info:
        KDIndex.from_arrays(cloud, index.to_arrays(), attrs)
    assert info.value.hdf5_path == "/index"


def test_from_arrays_rejects_other_points(cloud: np.ndarray, index: KDIndex) -> None:
    moved = cloud.copy()
    moved[10] += 1.0  # leaves the box of its leaf
    with pytest.raises(IndexCorruptError, match="contain its points"):
        KDIndex.from_arrays(moved, index.to_arrays(), index.attrs())
    moved[10] = np.nan
    with pytest.raises(IndexCorruptError) as info:
        KDIndex.from_arrays(moved, index.to_arrays(), index.attrs())
    assert info.value.hdf5_path == "/forest/points"
    with pytest.raises(IndexCorruptError) as info:
        KDIndex.from_arrays(cloud.astype(np.float32), index.to_arrays(), index.attrs())
    assert info.value.hdf5_path == "/forest/points"


def test_from_arrays_leaves_its_inputs_alone(cloud: np.ndarray, index: KDIndex) -> None:
    arrays = {k: v.copy() for k, v in index.to_arrays().items()}
    before = {k: v.copy() for k, v in arrays.items()}
    P = cloud.copy()
    KDIndex.from_arrays(P, arrays, index.attrs())
    np.testing.assert_array_equal(P, cloud)
    for k, v in before.items():
        np.testing.assert_array_equal(arrays[k], v)

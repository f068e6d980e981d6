"""The cache artefact: golden files load, write -> load is exact, every bad file is refused
with its own error class naming the HDF5 path, and writes are atomic."""

from __future__ import annotations

import dataclasses
import errno
import importlib.util
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest

import hexcache.build.writer as writer
from hexcache.build.writer import write_artefact
from hexcache.forest import Forest
from hexrun.artefact import schema
from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.artefact.rules import sample_indices, sha256_hex, tree_roots
from hexrun.errors import (
    ArtefactError,
    ArtefactIntegrityError,
    ArtefactStructureError,
    ArtefactValueError,
    ArtefactWriteError,
    ConfigError,
    IndexCorruptError,
    ModelMismatchError,
    NotAnArtefactError,
    SchemaVersionError,
    UnsafeArtefactError,
)
from hexrun.index import KDIndex

DATA = Path(__file__).resolve().parent / "data"
GOLDEN = sorted(DATA.glob("golden_v*.h5"))


def _make_golden_module() -> Any:
    spec = importlib.util.spec_from_file_location("make_golden", DATA / "make_golden.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


@pytest.fixture(scope="session")
def inputs() -> dict[str, Any]:
    """write_artefact's keyword arguments for the small real cache (four trees of 20)."""
    return _make_golden_module().small_artefact_inputs()


@pytest.fixture(scope="session")
def artefact(inputs: dict[str, Any], tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_artefact(tmp_path_factory.mktemp("artefact") / "cache.h5", **inputs)


@pytest.fixture
def copy(artefact: Path, tmp_path: Path) -> Path:
    """A private copy of the small artefact, to damage."""
    return Path(shutil.copy(artefact, tmp_path / "bad.h5"))


def _raises(cls: type[ArtefactError], path: Path, hdf5_path: str, **kw: Any) -> ArtefactError:
    with pytest.raises(ArtefactError) as info:
        load(path, **kw)
    exc = info.value
    assert type(exc) is cls, f"{type(exc).__name__}: {exc}"
    assert exc.hdf5_path == hdf5_path, str(exc)
    where = f"{path}:{hdf5_path}" if hdf5_path != "/" else f"{path}"  # no ":/" suffix
    assert f"{where}: " in str(exc)
    return exc


def _rewrite(path: Path, name: str, data: np.ndarray, *, keep_sha: bool = False) -> None:
    """Replace a dataset; its sha256 is recomputed (so only the intended check fails) unless
    ``keep_sha``."""
    with h5py.File(path, "r+") as f:
        old = f[name].attrs[schema.A_SHA256]
        del f[name]
        ds = f.create_dataset(name, data=data)
        ds.attrs[schema.A_SHA256] = old if keep_sha else sha256_hex(np.asarray(data))


def _edit(path: Path, fn: Callable[[h5py.File], None]) -> None:
    with h5py.File(path, "r+") as f:
        fn(f)


# --------------------------------------------------------------------------- golden files
def test_a_golden_file_exists_for_the_current_schema() -> None:
    assert DATA / f"golden_v{schema.SCHEMA_VERSION}.h5" in GOLDEN


@pytest.mark.parametrize("path", GOLDEN, ids=lambda p: p.name)
def test_golden_file_loads(path: Path) -> None:
    cache = load(path, check_points="all")
    assert path.name == f"golden_v{cache.schema_version}.h5"
    assert (cache.nq, cache.n_trees, cache.n_points) == (18, 4, 80)
    assert cache.config["constraints"]["mode"] == cache.constraints.mode == "both"
    assert cache.creator.startswith("hexcache")
    np.testing.assert_array_equal(cache.points[tree_roots(cache.tree, cache.parent, 4)],
                                  cache.cycle_q[cache.seed_index])
    assert np.all(cache.cmap.in_stable(cache.points))
    assert cache.index.verify_against_brute_force(cache.points[::7] + 0.01, 0.2) == []
    assert path.stat().st_size < 200_000


# --------------------------------------------------------------------------- round trip
def test_write_then_load_gives_back_the_inputs_exactly(artefact: Path,
                                                       inputs: dict[str, Any]) -> None:
    cache = load(artefact, check_points="all")
    robot, cycle, forest = inputs["robot"], inputs["cycle"], inputs["forest"]
    seeds = inputs["seed_index"]
    assert isinstance(cache, StableCache)
    assert cache.path == artefact and cache.schema_version == schema.SCHEMA_VERSION
    assert cache.creator == inputs["creator"]
    assert cache.created_utc.endswith("Z")
    assert cache.config == json.loads(json.dumps(inputs["config"].to_dict()))
    assert cache.build == inputs["build_info"]
    assert cache.urdf_text == robot.model.urdf_text
    assert cache.joint_names == tuple(robot.model.joint_names) == cycle.joint_names
    for got, want in ((cache.cycle_phase, cycle.phase), (cache.cycle_time, cycle.time),
                      (cache.cycle_q, cycle.q), (cache.seed_index, seeds),
                      (cache.seed_phase, cycle.phase[seeds]), (cache.points, forest.points),
                      (cache.tree, forest.tree), (cache.parent, forest.parent),
                      (cache.depth, forest.depth)):
        np.testing.assert_array_equal(got, want, strict=True)
        assert not got.flags.writeable
    assert cache.cycle_period == cycle.period
    want_c, got_c = robot.cmap.constraints, cache.constraints
    for name in ("centres_in_local", "outer_half", "inner_half"):
        np.testing.assert_array_equal(getattr(got_c, name), getattr(want_c, name), strict=True)
    assert (got_c.roll_limit, got_c.pitch_limit, got_c.mode) == (
        want_c.roll_limit, want_c.pitch_limit, want_c.mode)
    assert cache.cmap.min_margin == robot.cmap.min_margin
    assert cache.cmap.support.contact_tol == robot.cmap.support.contact_tol
    q = forest.points[:10]
    np.testing.assert_array_equal(cache.model.tips_in_body(q), robot.model.tips_in_body(q))
    assert cache.index.attrs() == inputs["index"].attrs()
    for name, arr in inputs["index"].to_arrays().items():
        np.testing.assert_array_equal(cache.index.to_arrays()[name], arr, strict=True)
    with pytest.raises(ValueError, match="read-only"):
        cache.points[0, 0] = 0.0


def test_every_dataset_is_little_endian_checksummed_and_fletcher32(artefact: Path) -> None:
    with h5py.File(artefact, "r") as f:
        datasets: list[h5py.Dataset] = []
        f.visititems(lambda _, obj: datasets.append(obj) if isinstance(obj, h5py.Dataset)
                     else None)
        assert {ds.name[1:] for ds in datasets} >= set(schema.DATASETS)
        for ds in datasets:
            if ds.dtype.itemsize > 1:
                assert ds.id.get_type().get_order() == h5py.h5t.ORDER_LE, ds.name
            assert ds.fletcher32, ds.name
            assert ds.attrs[schema.A_SHA256] == sha256_hex(ds[()]), ds.name
        for name, (dtype, _) in schema.DATASETS.items():
            assert f[name].dtype == np.dtype(dtype), name
        assert f.attrs[schema.A_FORMAT] == schema.FORMAT


def test_a_period_of_none_round_trips(inputs: dict[str, Any], tmp_path: Path) -> None:
    cycle = dataclasses.replace(inputs["cycle"], period=None)
    path = write_artefact(tmp_path / "c.h5", **{**inputs, "cycle": cycle})
    assert load(path).cycle_period is None


# --------------------------------------------------------------------------- refused files
def test_random_bytes_are_not_an_artefact(tmp_path: Path) -> None:
    path = tmp_path / "noise.h5"
    path.write_bytes(np.random.default_rng(0).bytes(4096))
    _raises(NotAnArtefactError, path, "/")


def test_a_missing_file_is_not_an_artefact(tmp_path: Path) -> None:
    _raises(NotAnArtefactError, tmp_path / "absent.h5", "/")


def test_a_truncated_file_is_refused(copy: Path) -> None:
    data = copy.read_bytes()
    copy.write_bytes(data[: len(data) // 2])
    _raises(NotAnArtefactError, copy, "/")


def test_a_flipped_byte_in_the_points_fails_fletcher32(copy: Path) -> None:
    with h5py.File(copy, "r") as f:
        ds = f[schema.D_POINTS]
        offset = ds.id.get_offset()  # None when chunked: use the first chunk
        if offset is None:
            offset = ds.id.get_chunk_info(0).byte_offset
    with copy.open("r+b") as fh:
        fh.seek(offset + 100)
        byte = fh.read(1)
        fh.seek(offset + 100)
        fh.write(bytes([byte[0] ^ 0x10]))
    exc = _raises(ArtefactIntegrityError, copy, "/" + schema.D_POINTS)
    assert "fletcher32" in str(exc)


def test_data_edited_without_its_sha256_is_refused(copy: Path, inputs: dict[str, Any]) -> None:
    depth = inputs["forest"].depth.copy()
    depth[5] += 1
    _rewrite(copy, schema.D_DEPTH, depth, keep_sha=True)
    exc = _raises(ArtefactIntegrityError, copy, "/" + schema.D_DEPTH)
    assert "sha256" in str(exc)


def test_a_wrong_format_name_is_not_an_artefact(copy: Path) -> None:
    _edit(copy, lambda f: f.attrs.__setitem__(schema.A_FORMAT, "anndata"))
    exc = _raises(NotAnArtefactError, copy, "/")
    assert "'anndata'" in str(exc)


def test_a_newer_major_asks_to_upgrade(copy: Path) -> None:
    _edit(copy, lambda f: f.attrs.__setitem__(schema.A_SCHEMA, "2.0"))
    exc = _raises(SchemaVersionError, copy, "/")
    assert "newer hexstab (schema 2.0); upgrade hexrun" in str(exc)


def test_an_older_major_names_the_rebuild_command(copy: Path) -> None:
    _edit(copy, lambda f: f.attrs.__setitem__(schema.A_SCHEMA, "0.9"))
    exc = _raises(SchemaVersionError, copy, "/")
    assert schema.REBUILD_HINT in str(exc)


def test_a_garbled_version_is_refused(copy: Path) -> None:
    _edit(copy, lambda f: f.attrs.__setitem__(schema.A_SCHEMA, "1"))
    _raises(SchemaVersionError, copy, "/")


def test_a_newer_minor_with_unknown_extras_loads(copy: Path) -> None:
    def newer(f: h5py.File) -> None:
        f.attrs[schema.A_SCHEMA] = "1.7"
        f.attrs["added_in_1_7"] = "ignored"
        f.create_group("extras").create_dataset("x", data=np.arange(3.0))
        f[schema.G_INDEX].create_group("future")

    _edit(copy, newer)
    cache = load(copy)
    assert cache.schema_version == "1.7"


def test_an_older_minor_loads(copy: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(schema, "SCHEMA_MINOR", schema.SCHEMA_MINOR + 3)  # a later hexrun
    monkeypatch.setattr(schema, "SCHEMA_VERSION", f"{schema.SCHEMA_MAJOR}.{schema.SCHEMA_MINOR}")
    _edit(copy, lambda f: f.attrs.__setitem__(schema.A_SCHEMA, f"{schema.SCHEMA_MAJOR}.0"))
    assert load(copy).schema_version == f"{schema.SCHEMA_MAJOR}.0"


def test_a_missing_dataset_is_a_structure_error(copy: Path) -> None:
    _edit(copy, lambda f: f.__delitem__(schema.D_DEPTH))
    _raises(ArtefactStructureError, copy, "/" + schema.D_DEPTH)


def test_a_missing_attribute_is_a_structure_error(copy: Path) -> None:
    _edit(copy, lambda f: f[schema.G_CONSTRAINTS].attrs.__delitem__(schema.A_MODE))
    exc = _raises(ArtefactStructureError, copy, "/" + schema.G_CONSTRAINTS)
    assert repr(schema.A_MODE) in str(exc)


def test_a_wrong_dtype_is_a_structure_error(copy: Path, inputs: dict[str, Any]) -> None:
    _rewrite(copy, schema.D_POINTS, inputs["forest"].points.astype(np.float32))
    exc = _raises(ArtefactStructureError, copy, "/" + schema.D_POINTS)
    assert "float32" in str(exc)


def test_a_wrong_shape_is_a_structure_error(copy: Path, inputs: dict[str, Any]) -> None:
    _rewrite(copy, schema.D_TREE, inputs["forest"].tree[:-1])
    exc = _raises(ArtefactStructureError, copy, "/" + schema.D_TREE)
    assert "(79,)" in str(exc) and "(80,)" in str(exc)


def test_counts_that_disagree_with_the_shapes_are_refused(copy: Path) -> None:
    _edit(copy, lambda f: f.attrs.__setitem__(schema.A_NPOINTS, np.int64(81)))
    _raises(ArtefactStructureError, copy, "/" + schema.D_POINTS)


def test_absurd_counts_are_refused_before_reading(copy: Path) -> None:
    _edit(copy, lambda f: f.attrs.__setitem__(schema.A_NPOINTS, np.int64(10**12)))
    exc = _raises(ArtefactStructureError, copy, "/")
    assert "absurd" in str(exc)


@pytest.mark.parametrize("size", [2 * 10**9, 10**8], ids=["over-the-limit", "not-stored"])
def test_absurd_declared_sizes_are_refused_without_allocating(copy: Path, size: int) -> None:
    # the dataset is declared but never written: reading it would allocate size * 8 bytes
    _edit(copy, lambda f: f[schema.G_INDEX].create_dataset(
        "huge", shape=(size,), dtype="<f8", chunks=(1 << 16,)).attrs.__setitem__(
        schema.A_SHA256, "0" * 64))
    _raises(ArtefactStructureError, copy, f"/{schema.G_INDEX}/huge")


def test_nan_in_the_points_is_a_value_error(copy: Path, inputs: dict[str, Any]) -> None:
    points = inputs["forest"].points.copy()
    points[7, 3] = np.nan
    _rewrite(copy, schema.D_POINTS, points)
    exc = _raises(ArtefactValueError, copy, "/" + schema.D_POINTS)
    assert "(7, 3)" in str(exc)


@pytest.mark.parametrize(("name", "node", "value"), [
    (schema.D_PARENT, 5, 9),  # a later node: could form a cycle
    (schema.D_PARENT, 22, -1),  # a second root in tree 1
    (schema.D_PARENT, 21, 3),  # a parent in another tree
    (schema.D_DEPTH, 6, 9),
    (schema.D_TREE, 3, 4),  # tree id out of range
])
def test_an_inconsistent_forest_is_a_value_error(copy: Path, inputs: dict[str, Any], name: str,
                                                 node: int, value: int) -> None:
    arr = np.array(getattr(inputs["forest"], name.split("/")[1]))
    arr[node] = value
    _rewrite(copy, name, arr)
    _raises(ArtefactValueError, copy, "/" + name)


def test_a_seed_that_is_not_its_trees_root_is_a_value_error(copy: Path,
                                                            inputs: dict[str, Any]) -> None:
    seeds = inputs["seed_index"].copy()
    seeds[1] += 1
    _rewrite(copy, schema.D_SEED_INDEX, seeds)
    _rewrite(copy, schema.D_SEED_PHASE, inputs["cycle"].phase[seeds])
    _raises(ArtefactValueError, copy, "/" + schema.D_POINTS)


def test_a_point_outside_m_stable_is_a_model_mismatch(inputs: dict[str, Any],
                                                      tmp_path: Path) -> None:
    forest: Forest = inputs["forest"]
    k = 33  # not a root
    assert forest.parent[k] != -1 and k in sample_indices(len(forest.points), forest.roots)
    points = forest.points.copy()
    points[k, 1] += 0.6  # lf femur: the tip leaves its inner cuboid
    assert not inputs["robot"].cmap.in_stable(points[k])[0]
    path = write_artefact(tmp_path / "moved.h5", **{
        **inputs, "forest": forest._replace(points=points),
        "index": KDIndex.build(points, leaf_size=8)})
    exc = _raises(ModelMismatchError, path, "/" + schema.D_POINTS)
    assert "point 33" in str(exc)
    _raises(ModelMismatchError, path, "/" + schema.D_POINTS, check_points="all")
    assert load(path, check_points="none").n_points == 80


def test_a_corrupt_index_array_is_an_index_error(copy: Path, inputs: dict[str, Any]) -> None:
    perm = inputs["index"].to_arrays()["perm"].copy()
    perm[1] = perm[0]
    _rewrite(copy, f"{schema.G_INDEX}/perm", perm)
    _raises(IndexCorruptError, copy, f"/{schema.G_INDEX}/perm")


def test_a_missing_index_array_is_an_index_error(copy: Path) -> None:
    _edit(copy, lambda f: f.__delitem__(f"{schema.G_INDEX}/node_lo"))
    _raises(IndexCorruptError, copy, f"/{schema.G_INDEX}/node_lo")


def test_an_external_link_is_unsafe(copy: Path, tmp_path: Path) -> None:
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = np.arange(3.0)
    _edit(copy, lambda f: f["forest"].__setitem__("extra", h5py.ExternalLink("other.h5", "/x")))
    _raises(UnsafeArtefactError, copy, "/forest/extra")


def test_a_soft_link_is_unsafe(copy: Path) -> None:
    _edit(copy, lambda f: f.__setitem__("alias", h5py.SoftLink("/" + schema.D_POINTS)))
    _raises(UnsafeArtefactError, copy, "/alias")


def test_a_virtual_dataset_is_unsafe(copy: Path, tmp_path: Path) -> None:
    with h5py.File(tmp_path / "source.h5", "w") as f:
        f["x"] = np.arange(4.0)
    layout = h5py.VirtualLayout(shape=(4,), dtype="<f8")
    layout[:] = h5py.VirtualSource(str(tmp_path / "source.h5"), "x", shape=(4,))
    _edit(copy, lambda f: f[schema.G_INDEX].create_virtual_dataset("virtual", layout))
    _raises(UnsafeArtefactError, copy, f"/{schema.G_INDEX}/virtual")


def test_an_unknown_check_points_lists_the_choices(artefact: Path) -> None:
    with pytest.raises(ConfigError, match="one of none, sample, all"):
        load(artefact, check_points="some")


# --------------------------------------------------------------------------- writing
def _folder_state(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def test_inconsistent_inputs_leave_the_existing_file_untouched(inputs: dict[str, Any],
                                                              tmp_path: Path) -> None:
    path = write_artefact(tmp_path / "cache.h5", **inputs)
    before = _folder_state(tmp_path)
    forest = inputs["forest"]._replace(tree=inputs["forest"].tree[:-1])
    with pytest.raises(ArtefactWriteError) as info:
        write_artefact(path, **{**inputs, "forest": forest})
    assert info.value.hdf5_path == "/" + schema.D_TREE
    assert _folder_state(tmp_path) == before


@pytest.mark.parametrize("error", [OSError(errno.ENOSPC, "No space left on device"),
                                   ValueError("a bug mid-write")], ids=["disk-full", "bug"])
def test_a_failure_mid_write_leaves_no_trace(inputs: dict[str, Any], tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch,
                                             error: Exception) -> None:
    path = write_artefact(tmp_path / "cache.h5", **inputs)
    before = _folder_state(tmp_path)
    real, calls = writer._dataset, [0]

    def failing(f: h5py.File, name: str, arr: np.ndarray) -> None:
        calls[0] += 1
        if calls[0] == 7:
            raise error
        real(f, name, arr)

    monkeypatch.setattr(writer, "_dataset", failing)
    with pytest.raises(ArtefactWriteError if isinstance(error, OSError) else ValueError) as info:
        write_artefact(path, **inputs)
    if isinstance(error, OSError):
        assert "No space left on device" in str(info.value)
        assert info.value.hdf5_path == "/" + schema.D_POINTS  # the 7th dataset
    assert _folder_state(tmp_path) == before
    load(path)


def test_an_unwritable_folder_is_one_clear_error(inputs: dict[str, Any], tmp_path: Path) -> None:
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    with pytest.raises(ArtefactWriteError, match="cannot write the artefact"):
        write_artefact(blocker / "cache.h5", **inputs)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["not_a_folder"]


def test_a_new_file_gets_ordinary_permissions(inputs: dict[str, Any], tmp_path: Path) -> None:
    path = write_artefact(tmp_path / "sub" / "cache.h5", **inputs)
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def test_an_empty_dataset_is_stored_contiguous_with_its_checksum(tmp_path: Path) -> None:
    empty = np.zeros((0, 18), dtype="<f8")
    with h5py.File(tmp_path / "e.h5", "w") as f:
        writer._dataset(f, "empty", empty)  # HDF5 cannot chunk (or filter) zero elements
        ds = f["empty"]
        assert (ds.shape, ds.chunks, ds.fletcher32) == ((0, 18), None, False)
        assert ds.attrs[schema.A_SHA256] == sha256_hex(empty)


def test_a_stable_cache_copies_writable_arrays(artefact: Path) -> None:
    cache = load(artefact)
    points = np.array(cache.points)  # writable
    other = dataclasses.replace(cache, points=points)
    assert not other.points.flags.writeable and points.flags.writeable
    assert other.points is not points and cache.points is not points
    with pytest.raises(ArtefactValueError, match="has shape"):
        dataclasses.replace(cache, points=points[:-1])


# --------------------------------------------------------------------------- load time
@pytest.mark.slow
def test_an_artefact_of_1e5_points_loads_and_answers(inputs: dict[str, Any],
                                                     tmp_path: Path) -> None:
    """10^5 points round-trip and the loaded index answers like brute force. The load-time
    figure (target <= 100 ms) is measured by bench/runtime.py, not asserted here."""
    f: Forest = inputs["forest"]
    n0, copies = len(f.points), -(-100_000 // len(f.points))
    rng = np.random.default_rng(0)
    points, parent, depth, tree = [], [], [], []
    for k in range(copies):  # copy k of each tree hangs below copy k - 1's root
        p = f.points.copy()
        if k:
            p += rng.normal(scale=1e-7, size=p.shape)
        par = np.where(f.parent >= 0, f.parent + k * n0, -1)
        if k:
            par[f.roots] = f.roots + (k - 1) * n0
        points.append(p)
        parent.append(par)
        depth.append(f.depth + k)
        tree.append(f.tree)
    n = 100_000
    P = np.concatenate(points)[:n]
    ok = inputs["robot"].cmap.in_stable(P)
    P[~ok] = np.concatenate([f.points] * copies)[:n][~ok]
    big = f._replace(points=P, parent=np.concatenate(parent)[:n],
                     depth=np.concatenate(depth)[:n].astype(np.int32),
                     tree=np.concatenate(tree)[:n])
    path = write_artefact(tmp_path / "big.h5", **{**inputs, "forest": big,
                                                  "index": KDIndex.build(P, leaf_size=32)})
    cache = load(path)
    assert cache.n_points == n
    assert np.array_equal(cache.points, P)
    assert cache.index.verify_against_brute_force(P[::5000] + 1e-3, 0.1) == []

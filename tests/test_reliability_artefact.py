"""Bad artefacts (issue 6, §1): each damage is refused with its own error class, a one-line
message naming the file and the HDF5 path, nothing absurd is allocated, and ``hexcache
inspect`` exits 1 with that one line and no traceback.

tests/test_artefact.py covers the basic cases on the library; this file adds the ones it
does not (inf, a flipped byte in every dataset, truncation anywhere, external raw storage,
exotic attribute types, memory bombs, a damaged global heap, hostile URDF and JSON) and
runs the whole list through the command line.
"""

from __future__ import annotations

import contextlib
import shutil
import struct
import subprocess
import sys
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from hexcache.cli import app
from hexrun.artefact import container, reader, schema
from hexrun.artefact.reader import load
from hexrun.artefact.rules import sha256_hex
from hexrun.errors import (
    ArtefactError,
    ArtefactIntegrityError,
    ArtefactStructureError,
    ArtefactValueError,
    IndexCorruptError,
    ModelMismatchError,
    NotAnArtefactError,
    SchemaVersionError,
    UnsafeArtefactError,
)
from hexrun.index import KDIndex

GOLDEN = Path(__file__).resolve().parent / "data" / f"golden_v{schema.SCHEMA_VERSION}.h5"
Damage = Callable[[Path], None]


# --------------------------------------------------------------------------- damage
def _edit(fn: Callable[[h5py.File], object]) -> Damage:
    def damage(path: Path) -> None:
        with h5py.File(path, "r+") as f:
            fn(f)

    return damage


def _replace(f: h5py.File, name: str, data: np.ndarray | None, *, sha: bool = True,
             **create: object) -> None:
    """Replace a dataset (its sha256 recomputed, so only the intended check fails)."""
    del f[name]
    ds = f.create_dataset(name, data=data, **create)
    ds.attrs[schema.A_SHA256] = sha256_hex(np.asarray(data)) if sha else "0" * 64


def _values(name: str, fn: Callable[[np.ndarray], None]) -> Damage:
    def edit(f: h5py.File) -> None:
        arr = f[name][()]
        fn(arr)
        _replace(f, name, arr)

    return _edit(edit)


def _set(index: tuple[int, ...], value: float) -> Callable[[np.ndarray], None]:
    def fn(arr: np.ndarray) -> None:
        arr[index] = value

    return fn


def _bytes(fn: Callable[[bytes], bytes]) -> Damage:
    def damage(path: Path) -> None:
        path.write_bytes(fn(path.read_bytes()))

    return damage


def _chunk(name: str) -> tuple[int, int]:
    """(byte offset, stored size) of a golden dataset's first chunk."""
    with h5py.File(GOLDEN, "r") as f:
        info = f[name].id.get_chunk_info(0)
        return info.byte_offset, info.size


def _flip_in(name: str) -> Damage:
    offset, size = _chunk(name)

    def flip(data: bytes) -> bytes:
        b = bytearray(data)
        b[offset + size // 3] ^= 0x04
        return bytes(b)

    return _bytes(flip)


def _move_point_out_of_m_stable(f: h5py.File) -> None:
    points = f[schema.D_POINTS][()]
    points[33, 1] += 0.6  # lf femur: the tip leaves its inner cuboid (not a root)
    _replace(f, schema.D_POINTS, points)
    leaf_size = int(f[schema.G_INDEX].attrs["leaf_size"])
    for name, arr in KDIndex.build(points, leaf_size=leaf_size).to_arrays().items():
        _replace(f, f"{schema.G_INDEX}/{name}", arr)


def _shrink_a_box(f: h5py.File) -> None:
    lo, hi = f[f"{schema.G_INDEX}/node_lo"][()], f[f"{schema.G_INDEX}/node_hi"][()]
    d = int(np.argmax(hi[-1] - lo[-1]))
    hi[-1, d] -= (hi[-1, d] - lo[-1, d]) / 4  # the last leaf's box misses some of its points
    _replace(f, f"{schema.G_INDEX}/node_hi", hi)


def _external_link(f: h5py.File) -> None:
    with h5py.File(Path(f.filename).with_name("other.h5"), "w") as g:
        g["x"] = np.arange(3.0)
    f["forest"]["extra"] = h5py.ExternalLink("other.h5", "/x")


def _virtual(f: h5py.File) -> None:
    layout = h5py.VirtualLayout(shape=(4,), dtype="<f8")
    layout[:] = h5py.VirtualSource(str(Path(f.filename).with_name("source.h5")), "x",
                                   shape=(4,))
    f[schema.G_INDEX].create_virtual_dataset("virtual", layout)


def _external_storage(f: h5py.File) -> None:
    raw = Path(f.filename).with_name("raw.bin")
    raw.write_bytes(bytes(64))
    f[schema.G_INDEX].create_dataset("raw", shape=(8,), dtype="<f8",
                                     external=[(str(raw), 0, 64)])


def _declared_rows(rows: int) -> Callable[[h5py.File], None]:
    """/forest/points declares ``rows`` rows that are never written, counts to match."""
    def edit(f: h5py.File) -> None:
        del f[schema.D_POINTS]
        ds = f.create_dataset(schema.D_POINTS, shape=(rows, 18), dtype="<f8",
                              chunks=(1024, 18), fletcher32=True)
        ds.attrs[schema.A_SHA256] = "0" * 64
        f.attrs[schema.A_NPOINTS] = np.int64(rows)

    return edit


def _zip_bomb(f: h5py.File) -> None:
    """An index array of 4 x 10^6 zeros (32 MB) stored gzip-compressed in ~30 kB."""
    zeros = np.zeros(4 * 10**6)
    ds = f[schema.G_INDEX].create_dataset("bomb", data=zeros, chunks=(1 << 20,),
                                          compression="gzip")
    ds.attrs[schema.A_SHA256] = sha256_hex(zeros)


def _vlen_sha(f: h5py.File) -> None:
    """A sha256 attribute stored as a variable-length integer sequence (h5py segfaulted
    decoding a damaged one)."""
    value = np.empty((), dtype=object)
    value[()] = np.arange(3, dtype="<i8")
    f[schema.D_TREE].attrs.create(schema.A_SHA256, value, dtype=h5py.vlen_dtype("<i8"))


def _xml_bomb(f: h5py.File) -> None:
    """A "billion laughs" URDF (10^9 "lol"s if expanded), its sha256 recomputed."""
    entities = ['<!ENTITY l0 "lol">'] + [
        f'<!ENTITY l{i} "{("&l" + str(i - 1) + ";") * 10}">' for i in range(1, 10)]
    text = (f'<?xml version="1.0"?><!DOCTYPE robot [{"".join(entities)}]>'
            '<robot name="&l9;"/>')
    _replace(f, schema.D_URDF, np.frombuffer(text.encode(), dtype=np.uint8))


def _retype(name: str, dtype: str) -> Damage:
    return _edit(lambda f: _replace(f, name, f[name][()].astype(dtype)))


# name -> (damage, error class, HDF5 path in the message)
CASES: dict[str, tuple[Damage, type[ArtefactError], str]] = {
    "not_hdf5": (_bytes(lambda b: np.random.default_rng(1).bytes(len(b))),
                 NotAnArtefactError, "/"),
    "empty_file": (_bytes(lambda b: b""), NotAnArtefactError, "/"),
    "hdf5_signature_only": (_bytes(lambda b: b[:8] + bytes(1000)), NotAnArtefactError, "/"),
    "truncated_in_the_superblock": (_bytes(lambda b: b[:40]), NotAnArtefactError, "/"),
    "truncated_in_the_metadata": (_bytes(lambda b: b[:5000]), NotAnArtefactError, "/"),
    "truncated_by_one_byte": (_bytes(lambda b: b[:-1]), NotAnArtefactError, "/"),
    "flipped_byte_in_points": (_flip_in(schema.D_POINTS), ArtefactIntegrityError,
                               "/" + schema.D_POINTS),
    "wrong_format_name": (_edit(lambda f: f.attrs.__setitem__(schema.A_FORMAT, "anndata")),
                          NotAnArtefactError, "/"),
    "format_of_the_wrong_type": (_edit(lambda f: f.attrs.__setitem__(schema.A_FORMAT,
                                                                      np.int64(1))),
                                 NotAnArtefactError, "/"),
    "newer_major": (_edit(lambda f: f.attrs.__setitem__(schema.A_SCHEMA, "2.0")),
                    SchemaVersionError, "/"),
    "older_major": (_edit(lambda f: f.attrs.__setitem__(schema.A_SCHEMA, "0.9")),
                    SchemaVersionError, "/"),
    "missing_group": (_edit(lambda f: f.__delitem__("seeds")), ArtefactStructureError,
                      "/seeds"),
    "missing_dataset": (_edit(lambda f: f.__delitem__(schema.D_PARENT)),
                        ArtefactStructureError, "/" + schema.D_PARENT),
    "missing_root_attribute": (_edit(lambda f: f.attrs.__delitem__(schema.A_NTREES)),
                               ArtefactStructureError, "/"),
    "missing_sha256": (_edit(lambda f: f[schema.D_DEPTH].attrs.__delitem__(schema.A_SHA256)),
                       ArtefactStructureError, "/" + schema.D_DEPTH),
    "wrong_dtype": (_retype(schema.D_CYCLE_TIME, "<f4"), ArtefactStructureError,
                    "/" + schema.D_CYCLE_TIME),
    "wrong_shape": (_edit(lambda f: _replace(f, schema.D_CENTRES, f[schema.D_CENTRES][:5])),
                    ArtefactStructureError, "/" + schema.D_CENTRES),
    "nan": (_values(schema.D_CYCLE_Q, _set((3, 4), np.nan)), ArtefactValueError,
            "/" + schema.D_CYCLE_Q),
    "inf": (_values(schema.D_POINTS, _set((40, 2), np.inf)), ArtefactValueError,
            "/" + schema.D_POINTS),
    "minus_inf_in_the_constraints": (_values(schema.D_OUTER, _set((1,), -np.inf)),
                                     ArtefactValueError, "/" + schema.D_OUTER),
    "inf_in_the_index": (_values(f"{schema.G_INDEX}/node_lo", _set((0, 0), -np.inf)),
                         ArtefactValueError, f"/{schema.G_INDEX}/node_lo"),
    "point_outside_m_stable": (_edit(_move_point_out_of_m_stable), ModelMismatchError,
                               "/" + schema.D_POINTS),
    "huge_but_finite_constraint": (_values(schema.D_CENTRES, _set((5, 1), 1e300)),
                                   ModelMismatchError, "/" + schema.D_POINTS),
    "index_inconsistent_with_the_points": (_edit(_shrink_a_box), IndexCorruptError,
                                           f"/{schema.G_INDEX}/node_hi"),
    "external_link": (_edit(_external_link), UnsafeArtefactError, "/forest/extra"),
    "soft_link": (_edit(lambda f: f.__setitem__("alias", h5py.SoftLink("/forest"))),
                  UnsafeArtefactError, "/alias"),
    "virtual_dataset": (_edit(_virtual), UnsafeArtefactError, f"/{schema.G_INDEX}/virtual"),
    "external_raw_storage": (_edit(_external_storage), UnsafeArtefactError,
                             f"/{schema.G_INDEX}/raw"),
    "count_of_1e12_points": (_edit(lambda f: f.attrs.__setitem__(schema.A_NPOINTS,
                                                                  np.int64(10**12))),
                             ArtefactStructureError, "/"),
    "dataset_declaring_1e12_rows": (_edit(_declared_rows(10**12)), ArtefactStructureError,
                                    "/"),
    "dataset_declaring_1e7_unwritten_rows": (_edit(_declared_rows(10**7)),
                                             ArtefactStructureError, "/" + schema.D_POINTS),
    "compressed_bomb": (_edit(_zip_bomb), ArtefactStructureError, f"/{schema.G_INDEX}/bomb"),
    "array_where_a_scalar_belongs": (_edit(lambda f: f.attrs.__setitem__(
        schema.A_NQ, np.arange(4000))), ArtefactStructureError, "/"),
    "vlen_sequence_attribute": (_edit(_vlen_sha), ArtefactStructureError,
                                "/" + schema.D_TREE),
    "bool_attribute": (_edit(lambda f: f[schema.G_CYCLE].attrs.__setitem__(
        schema.A_PERIOD, np.bool_(True))), ArtefactStructureError, "/" + schema.G_CYCLE),
    "xml_bomb_urdf": (_edit(_xml_bomb), ArtefactValueError, "/" + schema.D_URDF),
    "deeply_nested_json": (_edit(lambda f: f.attrs.__setitem__(schema.A_CONFIG, "[" * 100_000)),
                           ArtefactValueError, "/"),
    "line_breaks_in_a_quoted_value": (_edit(lambda f: f[schema.G_ROBOT].attrs.__setitem__(
        schema.A_LEGS, '[\n"lf",\n"rf"\n]')), ArtefactValueError, "/" + schema.G_ROBOT),
}


@pytest.fixture
def copy(tmp_path: Path) -> Path:
    return Path(shutil.copy(GOLDEN, tmp_path / "bad.h5"))


def _refused(path: Path, cls: type[ArtefactError], hdf5_path: str, *,
             forest: bool = True) -> ArtefactError:
    with pytest.raises(ArtefactError) as info:
        load(path, forest=forest)
    exc = info.value
    assert type(exc) is cls, f"{type(exc).__name__}: {exc}"
    assert exc.hdf5_path == hdf5_path, str(exc)
    where = f"{path}:{hdf5_path}" if hdf5_path != "/" else f"{path}"  # no ":/" suffix
    assert str(exc).startswith(f"{where}: ")
    assert "\n" not in str(exc)
    return exc


@pytest.mark.parametrize("case", list(CASES))
def test_each_damage_is_refused_with_its_class_and_path(case: str, copy: Path) -> None:
    damage, cls, hdf5_path = CASES[case]
    damage(copy)
    _refused(copy, cls, hdf5_path)


@pytest.mark.parametrize("case", list(CASES))
def test_the_robot_load_refuses_each_damage_alike(case: str, copy: Path) -> None:
    """The robot's load (forest=False) reads less, but refuses every case the full load
    does, with the same class, path and one line: the structure's headers (a missing
    dataset, its sha256 attribute) are checked; only damage to its data is left to the full
    load, and no case here damages that."""
    damage, cls, hdf5_path = CASES[case]
    damage(copy)
    _refused(copy, cls, hdf5_path, forest=False)


@pytest.mark.parametrize("fraction", [0.001, 0.3, 0.9, 0.999])
def test_the_robot_load_refuses_a_truncated_file_in_one_line(fraction: float,
                                                             copy: Path) -> None:
    data = copy.read_bytes()
    copy.write_bytes(data[: int(len(data) * fraction)])
    _refused(copy, NotAnArtefactError, "/", forest=False)


@pytest.mark.parametrize("name", [n for n in schema.DATASETS if n not in reader.STRUCTURE]
                         + [f"{schema.G_INDEX}/{n}" for n in ("perm", "node_lo", "split_dim")])
def test_the_robot_load_refuses_a_flipped_byte_in_what_it_reads(name: str,
                                                                copy: Path) -> None:
    _flip_in(name)(copy)
    exc = _refused(copy, ArtefactIntegrityError, "/" + name, forest=False)
    assert "fletcher32" in str(exc)


@pytest.mark.parametrize("case", list(CASES))
def test_inspect_prints_one_line_and_exits_1(case: str, copy: Path) -> None:
    damage, _, hdf5_path = CASES[case]
    damage(copy)
    result = CliRunner().invoke(app, ["inspect", str(copy)])
    assert result.exit_code == 1
    assert isinstance(result.exception, SystemExit), result.exception  # nothing escaped
    where = f"{copy}:{hdf5_path}" if hdf5_path != "/" else f"{copy}"
    assert result.output.startswith(f"error: {where}: ")
    assert result.output.count("\n") == 1, result.output


@pytest.mark.parametrize("case", ["not_hdf5", "vlen_sequence_attribute"])
def test_inspect_in_a_real_process_has_no_traceback(case: str, copy: Path) -> None:
    CASES[case][0](copy)
    hexcache = Path(sys.executable).with_name("hexcache")
    run = subprocess.run([str(hexcache), "inspect", str(copy)], capture_output=True,
                         text=True, timeout=60, check=False)
    assert run.returncode == 1
    assert run.stdout == ""
    assert run.stderr.startswith("error: ") and run.stderr.count("\n") == 1, run.stderr
    assert "Traceback" not in run.stderr


@pytest.mark.parametrize("name", list(schema.DATASETS)
                         + [f"{schema.G_INDEX}/{n}" for n in ("perm", "node_lo", "split_dim")])
def test_a_flipped_byte_in_any_dataset_fails_its_checksum(name: str, copy: Path) -> None:
    _flip_in(name)(copy)
    exc = _refused(copy, ArtefactIntegrityError, "/" + name)
    assert "fletcher32" in str(exc)


@pytest.mark.parametrize("fraction", [0.001, 0.05, 0.3, 0.6, 0.9, 0.999])
def test_a_file_truncated_anywhere_is_not_an_artefact(fraction: float, copy: Path) -> None:
    data = copy.read_bytes()
    copy.write_bytes(data[: int(len(data) * fraction)])
    _refused(copy, NotAnArtefactError, "/")


# --------------------------------------------------------------------------- before reading
@pytest.mark.parametrize("case", ["count_of_1e12_points", "dataset_declaring_1e12_rows",
                                  "dataset_declaring_1e7_unwritten_rows", "compressed_bomb",
                                  "array_where_a_scalar_belongs"])
def test_absurd_sizes_are_refused_before_any_data_is_read(case: str, copy: Path,
                                                          monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    CASES[case][0](copy)
    reads: list[str] = []
    real = reader._Loader.read

    def spy(self: object, name: str, ds: h5py.Dataset) -> np.ndarray:
        reads.append(name)
        return real(self, name, ds)  # type: ignore[arg-type]

    monkeypatch.setattr(reader._Loader, "read", spy)
    with pytest.raises(ArtefactStructureError):
        load(copy)
    assert reads == []


def _peak_allocated(fn: Callable[[], object]) -> int:
    """The most memory Python and numpy (h5py reads into numpy arrays) held above the start
    while ``fn`` ran [bytes]: tracemalloc counts what the code allocated, the same on every
    run, where the peak RSS moves with the allocator and the machine."""
    tracing = tracemalloc.is_tracing()
    if not tracing:
        tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        with contextlib.suppress(ArtefactError):
            fn()
        return tracemalloc.get_traced_memory()[1] - base
    finally:
        if not tracing:
            tracemalloc.stop()


@pytest.mark.parametrize("case", ["count_of_1e12_points", "dataset_declaring_1e12_rows",
                                  "dataset_declaring_1e7_unwritten_rows", "compressed_bomb"])
def test_absurd_sizes_do_not_raise_peak_memory(case: str, copy: Path) -> None:
    CASES[case][0](copy)
    _refused(copy, ArtefactStructureError, CASES[case][2])
    peak = _peak_allocated(lambda: load(copy))
    assert peak < 2**20, f"the refused load allocated {peak / 2**20:.1f} MiB at its peak"


def test_the_peak_memory_check_sees_a_bomb_read_in_full(copy: Path) -> None:
    """Negative control: reading the compressed bomb (32 MB of zeros) is seen in full."""
    CASES["compressed_bomb"][0](copy)
    with h5py.File(copy, "r") as f:
        bomb = f[f"{schema.G_INDEX}/bomb"]
        assert _peak_allocated(lambda: bomb[()]) >= bomb.nbytes == 32 * 10**6


# --------------------------------------------------------------------------- HDF5 hazards
def _heap_object_size(path: Path, size: int) -> None:
    """Set the size of the first object of the first global heap collection."""
    data = bytearray(path.read_bytes())
    at = data.find(b"GCOL\x01\0\0\0")
    assert at > 0
    data[at + 24:at + 32] = struct.pack("<Q", size)
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("size", [2**64 - 16, 2**64 - 20, 0, 2**63, 5000])
def test_a_damaged_global_heap_is_refused_not_looped_on(size: int, copy: Path) -> None:
    """HDF5 2.0 loops forever on a heap object whose rounded size wraps its step to 0: run
    in a child so that a regression fails the test instead of hanging the suite."""
    _heap_object_size(copy, size)
    script = ("import sys\nfrom hexrun.artefact.reader import load\nfrom hexrun.errors import "
              "ArtefactError\ntry:\n    load(sys.argv[1])\nexcept ArtefactError as exc:\n"
              "    print(type(exc).__name__, exc.hdf5_path)\n")
    run = subprocess.run([sys.executable, "-c", script, str(copy)], capture_output=True,
                         text=True, timeout=60, check=True)
    assert run.stdout.split() == ["NotAnArtefactError", "/"], run.stdout + run.stderr


def test_the_heap_check_accepts_every_golden_file() -> None:
    for path in sorted(GOLDEN.parent.glob("golden_v*.h5")):
        assert container.global_heap_problem(path) is None, path

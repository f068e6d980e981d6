"""Schema 1.3 (issue 12, item 6): the v110 file format, the checked edge-check step, and
what older files fall back to."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest

from hexcache.build.writer import write_artefact
from hexrun.artefact import schema
from hexrun.artefact.reader import load
from hexrun.artefact.resolution import edge_resolution
from hexrun.config import RuntimeConfig
from hexrun.errors import (
    ArtefactError,
    ArtefactStructureError,
    ArtefactValueError,
    ArtefactWriteError,
    NotAnArtefactError,
)
from hexrun.stabiliser import Stabiliser

DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="module")
def inputs() -> dict[str, Any]:
    spec = importlib.util.spec_from_file_location("make_golden", DATA / "make_golden.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module.small_artefact_inputs()


@pytest.fixture
def written(inputs: dict[str, Any], tmp_path: Path) -> Path:
    return write_artefact(tmp_path / "cache.h5", **inputs)


def test_the_writer_uses_the_v110_format_and_stores_the_check_step(
        written: Path, inputs: dict[str, Any]) -> None:
    with h5py.File(written, "r") as f:
        assert f.id.get_create_plist().get_version()[0] >= schema.MIN_SUPERBLOCK_V110
        assert f.attrs[schema.A_SCHEMA] == schema.SCHEMA_VERSION == "1.3"
        assert f[schema.G_FOREST].attrs[schema.A_CHECK_STEP] == inputs["check_step"]
    cache = load(written)
    assert cache.check_step == inputs["check_step"] and cache.notes == ()


def test_a_13_file_in_the_old_format_is_refused(written: Path, tmp_path: Path) -> None:
    old = tmp_path / "earliest.h5"
    with h5py.File(written, "r") as src, h5py.File(old, "w", libver="earliest") as dst:
        for key, value in src.attrs.items():
            dst.attrs[key] = value
        for name in src:
            src.copy(src[name], dst, name=name)
    with pytest.raises(ArtefactStructureError, match="v110 file format"):
        load(old)


def test_damaged_metadata_of_a_13_file_is_caught_by_its_checksum(written: Path) -> None:
    """Object headers are checksummed in the v110 format: a damaged attribute (a string's
    length, say) is refused instead of read."""
    data = bytearray(written.read_bytes())
    at = data.find(b"config_json")
    assert at > 0
    data[at + 16: at + 20] = b"\xff\xff\xff\x7f"
    written.write_bytes(bytes(data))
    with pytest.raises(ArtefactError) as info:
        load(written)
    assert isinstance(info.value, NotAnArtefactError | ArtefactStructureError), info.value


@pytest.mark.parametrize("value", [0.5, -1.0, 0.0, float("nan"), "0.003"])
def test_a_bad_check_step_is_refused(written: Path, value: object) -> None:
    with h5py.File(written, "r+") as f:
        del f[schema.G_FOREST].attrs[schema.A_CHECK_STEP]
        f[schema.G_FOREST].attrs[schema.A_CHECK_STEP] = value
    cls = ArtefactStructureError if isinstance(value, str) else ArtefactValueError
    with pytest.raises(cls, match="check_step") as info:
        load(written)
    assert info.value.hdf5_path == "/forest"


def _as_12(path: Path, build: dict[str, Any] | None) -> None:
    """The file as schema 1.2 wrote it: no /forest check_step, build_json as given."""
    with h5py.File(path, "r+") as f:
        f.attrs[schema.A_SCHEMA] = "1.2"
        if schema.A_CHECK_STEP in f[schema.G_FOREST].attrs:
            del f[schema.G_FOREST].attrs[schema.A_CHECK_STEP]
        if build is not None:
            f.attrs[schema.A_BUILD] = json.dumps(build)


@pytest.mark.parametrize("value", [0.5, -1.0, "x", None, True])
def test_an_older_file_s_build_json_step_is_checked_before_use(written: Path,
                                                               value: object) -> None:
    """Before 1.3 the step came from build_json unchecked: 0.5 and -1.0 were used, a string
    made Stabiliser(...) raise ValueError. Now the reader refuses them."""
    _as_12(written, {"check_step_rad": value})
    with pytest.raises(ArtefactValueError, match="check_step_rad"):
        load(written)


def test_an_older_file_without_a_step_derives_it(written: Path, inputs: dict[str, Any]
                                                 ) -> None:
    _as_12(written, {"seeds": 4})
    cache = load(written)
    want = edge_resolution(cache.cmap, cache.cycle_q, 0.003).step
    assert cache.check_step == want and "derived from the model" in cache.notes[-1]
    assert 0 < cache.check_step <= schema.MAX_CHECK_STEP
    _as_12(written, {"check_step_rad": 0.0025})
    assert load(written).check_step == 0.0025
    stab = Stabiliser(load(written), RuntimeConfig())
    assert stab._attempts.check_step == 0.0025  # what recovery problems are checked at
    stab.close()


def test_the_writer_refuses_a_bad_check_step(inputs: dict[str, Any], tmp_path: Path) -> None:
    for bad in (0.5, -1.0, float("nan")):
        with pytest.raises(ArtefactWriteError, match="check_step"):
            write_artefact(tmp_path / "c.h5", **{**inputs, "check_step": bad})
    assert not (tmp_path / "c.h5").exists()


def test_every_golden_file_keeps_loading() -> None:
    for path in sorted(DATA.glob("golden_v*.h5")):
        cache = load(path, check_points="all")
        assert 0 < cache.check_step <= schema.MAX_CHECK_STEP
        assert np.all(cache.cmap.in_stable(cache.points))

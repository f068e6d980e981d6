"""The fuzzer's h5py edits of the golden artefact (:mod:`.artefact_fuzz`): attributes set to
values of the wrong type, size or content, or deleted; count attributes set to absurd
values; datasets resized, reshaped, declared but never written, compressed, retyped, or with
NaN / inf / out-of-range values (with a recomputed sha256 or a stale one); objects deleted,
replaced, linked, virtual or external. Each writes one damaged copy and describes it."""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from hexrun.artefact.rules import sha256_hex
from hexsim.synthetic.draw import Draw, pick
from hexsim.synthetic.golden import Golden


def _text(draw: Draw, n: int) -> str:
    return "".join(chr(draw.integer(32, 0x2FF)) for _ in range(draw.integer(0, n)))


def attribute_value(draw: Draw) -> tuple[str, Any]:
    """A value to store in an attribute: wrong types, sizes and contents."""
    kind = draw.integer(0, 17)
    if kind == 0:
        return "a version", pick(draw, ("2.0", "0.9", "1.0", "1.99", "1", "x.y", "01.0", "1.0.0"))
    if kind == 1:
        return "a format", pick(draw, ("", "hexstab-cache", "anndata", "hexstab-cache\n"))
    if kind == 2:
        return "text", _text(draw, 64)
    if kind == 3:
        return "bytes", np.bytes_(draw.raw(draw.integer(1, 32)).replace(b"\0", b"x"))
    if kind == 4:
        return "int64", np.int64(draw.integer(-2**63, 2**63 - 1))
    if kind == 5:
        return "count", np.int64(pick(draw, (0, -1, 1, 2, 3, 6, 17, 18, 19, 79, 80, 81,
                                             10**9, 10**12, 2**62)))
    if kind == 6:
        return "float64", np.float64(pick(draw, (math.nan, math.inf, -math.inf, 0.0, -1.0,
                                                 1e-300, 1e300, 0.5, 1.6, 3.2)))
    if kind == 7:
        return "array", np.arange(draw.integer(0, 5), dtype=pick(draw, ("<i8", "<f8")))
    if kind == 8:
        return "bool", np.bool_(draw.integer(0, 1))
    if kind == 9:
        return "long text", "x" * draw.integer(1000, 200_000)
    if kind == 10:
        return "deep JSON", pick(draw, ("[", "{\"a\":")) * draw.integer(1000, 100_000)
    if kind == 11:
        return "JSON", pick(draw, ('{"a":', "[]", "{}", "null", '["x","x"]', "[1,2,3]",
                                   '"s"', "NaN", "1e999", '["a\\nb"]', "[\n1\n]"))
    if kind == 12:
        return "small type", pick(draw, (np.float32(1.5), np.int8(3), np.uint64(2**64 - 1),
                                         np.int32(18)))
    if kind == 13:
        return "complex", np.complex128(1 + 2j)
    if kind == 14:
        return "time", pick(draw, ("2025-03-01T12:00:00Z", "2025-03-01T12:00:00+01:00",
                                   "yesterday", "2025-13-45T99:00:00Z", "2025-03-01"))
    if kind == 15:
        return "empty", h5py.Empty(pick(draw, ("<f8", "<i8")))
    if kind == 16:
        names = [_text(draw, 6) for _ in range(draw.integer(0, 20))]
        return "names", json.dumps(names)
    return "vlen ints", np.array([np.arange(draw.integer(0, 3))], dtype=h5py.vlen_dtype("<i8"))


def _edit(g: Golden, out: Path, fn: Callable[[h5py.File], str]) -> str:
    out.write_bytes(g.data)
    try:
        with h5py.File(out, "r+") as f:
            return fn(f)
    except (TypeError, ValueError, OSError, RuntimeError, KeyError, AttributeError) as exc:
        out.write_bytes(g.data)  # h5py would not store it: the golden file, unchanged
        return f"(not storable: {type(exc).__name__}) -> golden"


def _replace(f: h5py.File, name: str, data: np.ndarray | None, *, sha: str | None,
             **create: Any) -> None:
    del f[name]
    ds = f.create_dataset(name, data=data, **create)
    if sha is not None:
        ds.attrs["sha256"] = sha


def set_attribute(draw: Draw, g: Golden, out: Path) -> str:
    obj, name = pick(draw, g.attributes)
    if draw.integer(0, 9) == 0:  # an unknown attribute on any object
        obj, name = pick(draw, ("/", *g.groups, *g.datasets)), pick(draw, ("extra", "sha256"))
    what, value = attribute_value(draw)

    def fn(f: h5py.File) -> str:
        f[obj].attrs[name] = value
        return f"attribute {obj}@{name} = {what}"

    return _edit(g, out, fn)


def delete_attribute(draw: Draw, g: Golden, out: Path) -> str:
    obj, name = pick(draw, g.attributes)

    def fn(f: h5py.File) -> str:
        del f[obj].attrs[name]
        return f"delete attribute {obj}@{name}"

    return _edit(g, out, fn)


def counts(draw: Draw, g: Golden, out: Path) -> str:
    name = pick(draw, ("nq", "n_legs", "n_points", "n_trees"))
    value = pick(draw, (0, -1, 1, 2, 3, 5, 6, 17, 18, 36, 79, 81, 10**9, 10**12, 2**63 - 1))

    def fn(f: h5py.File) -> str:
        f.attrs[name] = np.int64(value)
        return f"count {name} = {value}"

    return _edit(g, out, fn)


def resize(draw: Draw, g: Golden, out: Path) -> str:
    name = pick(draw, g.datasets)
    how = pick(draw, ("shorter", "longer", "empty", "reshape", "scalar", "compressed",
                      "unwritten", "huge"))
    fix_sha, fix_count = draw.integer(0, 3) > 0, draw.integer(0, 1)
    pad = pick(draw, ("zeros", "copies", "nan", "junk"))

    def fn(f: h5py.File) -> str:
        arr = f[name][()]
        old_sha = f[name].attrs.get("sha256")
        n = arr.shape[0] if arr.ndim else 1
        create: dict[str, Any] = {}
        data: np.ndarray | None
        if how == "shorter":
            data = arr[:draw.integer(0, max(0, n - 1))]
        elif how == "longer":
            extra = arr[:draw.integer(1, n)].copy()
            if pad == "zeros":
                extra[...] = 0
            elif pad == "nan" and extra.dtype.kind == "f":
                extra[...] = np.nan
            elif pad == "junk":
                extra = np.frombuffer(draw.raw(extra.nbytes), dtype=arr.dtype).reshape(
                    extra.shape).copy()
            data = np.concatenate([arr, extra])
        elif how == "empty":
            data = arr[:0]
        elif how == "reshape":
            data = arr.reshape(-1) if arr.ndim > 1 else arr[:, None]
        elif how == "scalar":
            data = arr.reshape(-1)[:1].reshape(())
        elif how == "compressed":
            data = np.zeros_like(arr)
            create = {"compression": "gzip", "chunks": True}
        else:  # declared but never written: reading would allocate it from nothing
            rows = n if how == "unwritten" else 10 ** draw.integer(6, 12)
            shape = (rows, *arr.shape[1:])
            data = None
            create = {"shape": shape, "dtype": arr.dtype,
                      "chunks": (min(rows, 1024), *arr.shape[1:])}
        sha = (sha256_hex(data) if data is not None and fix_sha
               else (old_sha if draw.integer(0, 1) else "0" * 64))
        _replace(f, name, data, sha=sha, **create)
        if fix_count:  # let the shape check pass, to reach the later ones
            rows = f[name].shape[0] if f[name].shape else 0
            for count, table in (("n_points", ("forest/", "index/perm")), ("n_trees", ("seeds/",))):
                if name.startswith(table):
                    f.attrs[count] = np.int64(rows)
        return f"resize /{name}: {how} ({pad}), sha {'fixed' if fix_sha else 'stale'}"

    return _edit(g, out, fn)


def retype(draw: Draw, g: Golden, out: Path) -> str:
    name = pick(draw, g.datasets)
    dtype = pick(draw, ("<f4", ">f8", "<i2", "<u8", "<i8", "<f8", ">i4", "|b1", "S8", "<c16"))
    fix_sha = draw.integer(0, 3) > 0

    def fn(f: h5py.File) -> str:
        arr = f[name][()]
        with np.errstate(all="ignore"):
            data = arr.astype(dtype)
        _replace(f, name, data, sha=sha256_hex(data) if fix_sha else f[name].attrs["sha256"])
        return f"retype /{name} to {dtype}"

    return _edit(g, out, fn)


def values(draw: Draw, g: Golden, out: Path) -> str:
    name = pick(draw, g.datasets)
    special = pick(draw, ("nan", "inf", "-inf", "-1", "0", "huge", "big", "junk", "swap"))
    fix_sha = draw.integer(0, 4) > 0

    def fn(f: h5py.File) -> str:
        arr = f[name][()].copy()
        if arr.size == 0:
            return f"values of empty /{name}: unchanged"
        flat = arr.reshape(-1)
        idx = [draw.integer(0, flat.size - 1) for _ in range(draw.integer(1, 4))]
        for i in idx:
            with np.errstate(all="ignore"), contextlib.suppress(ValueError, OverflowError):
                if special == "swap":
                    j = draw.integer(0, flat.size - 1)
                    flat[i], flat[j] = flat[j], flat[i]
                elif special == "junk":
                    flat[i] = np.frombuffer(draw.raw(flat.itemsize), dtype=flat.dtype)[0]
                else:
                    value = {"nan": np.nan, "inf": np.inf, "-inf": -np.inf, "-1": -1, "0": 0,
                             "huge": 1e300, "big": 2**31 - 1}[special]
                    flat[i] = np.array(value).astype(flat.dtype)
        f[name][...] = arr
        if fix_sha:
            f[name].attrs["sha256"] = sha256_hex(arr)
        return f"values /{name}{idx} = {special}, sha {'fixed' if fix_sha else 'stale'}"

    return _edit(g, out, fn)


def structure(draw: Draw, g: Golden, out: Path) -> str:
    how = pick(draw, ("delete", "dataset_to_group", "group_to_dataset", "soft", "external",
                      "hard", "virtual", "external_storage", "move"))
    target = pick(draw, (*g.datasets, *g.groups))

    def fn(f: h5py.File) -> str:
        if how == "delete":
            del f[target]
        elif how == "dataset_to_group":
            del f[target]
            f.create_group(target)
        elif how == "group_to_dataset":
            group = pick(draw, g.groups)
            del f[group]
            f[group] = np.arange(3.0)
            return f"{how} /{group}"
        elif how == "soft":
            f[f"{pick(draw, g.groups)}/alias"] = h5py.SoftLink("/" + target)
        elif how == "external":
            f[f"{pick(draw, g.groups)}/ext"] = h5py.ExternalLink(out.name + ".other", "/x")
        elif how == "hard":
            f[f"{pick(draw, g.groups)}/alias"] = f[target]  # allowed: a second name
        elif how == "virtual":
            layout = h5py.VirtualLayout(shape=(4,), dtype="<f8")
            layout[:] = h5py.VirtualSource(out.name + ".other", "x", shape=(4,))
            f[pick(draw, g.groups)].create_virtual_dataset("virtual", layout)
        elif how == "external_storage":
            f[pick(draw, g.groups)].create_dataset(
                "raw", shape=(8,), dtype="<f8", external=[(out.name + ".raw", 0, 64)])
        else:  # moving a group into itself fails: the golden file then
            f.move(target, f"{pick(draw, g.groups)}/moved")
        return f"{how} /{target}"

    return _edit(g, out, fn)

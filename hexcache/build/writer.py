"""Write the stable-configuration cache artefact (HDF5, ``docs/artefact-format.md``). Every name
comes from :mod:`hexrun.artefact.schema`, which the reader shares. The inputs are checked first
with the reader's own consistency rules, so the writer never produces a file that
:func:`hexrun.artefact.reader.load` refuses for its structure or values. The file is written to
a temporary file in the destination folder, synced, and moved into place with ``os.replace``: a
reader sees the old file or the complete new one, never a partial one."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from hexcache.forest import Forest
from hexrun.artefact import schema as S  # noqa: N812 - the shared name table
from hexrun.artefact.rules import forest_problem, seeds_problem, sha256_hex, tree_roots
from hexrun.atomic import atomic_path
from hexrun.config import HexstabConfig
from hexrun.cycle import Cycle
from hexrun.errors import ArtefactWriteError, IndexCorruptError
from hexrun.index import KDIndex
from hexrun.model.robot import Robot

CHUNK_BYTES = 1 << 20
"""Target size of one HDF5 chunk [bytes] (chunks are whole rows along the first axis)."""


@dataclass
class _Plan:
    """Everything to write, checked and converted to the stored dtypes."""

    root_attrs: dict[str, Any]
    group_attrs: dict[str, dict[str, Any]]
    datasets: dict[str, np.ndarray] = field(default_factory=dict)  # hdf5 path -> stored array


def write_artefact(
    path: str | Path,
    *,
    config: HexstabConfig,
    robot: Robot,
    cycle: Cycle,
    seed_index: np.ndarray,
    forest: Forest,
    index: KDIndex,
    check_step: float,
    build_info: dict[str, Any],
    creator: str,
) -> Path:
    """Write a cache artefact atomically; missing parent folders are created.

    Args:
        path: destination file (replaced if it exists).
        config: the resolved config (stored as ``config_json``; ``contact_tol`` and
            ``min_margin`` of its constraints are stored on ``/constraints``).
        robot: the robot the forest was grown for (its URDF text, model and constraint map).
        cycle: the gait cycle the seeds were taken from.
        seed_index: (n_trees,) the cycle sample each tree's root is.
        forest: the grown forest (``forest.roots[k]`` is tree k's root).
        index: the KD-tree built over ``forest.points``.
        check_step: the edge-check step the forest was grown with, which the runtime's
            recovery uses too [rad] (stored on ``/forest``).
        build_info: JSON-able provenance (parameters, statistics) stored as ``build_json``.
        creator: program and version that wrote the file, e.g. ``"hexcache 0.1.0"``.

    Returns:
        The path written.

    Raises:
        ArtefactWriteError: inconsistent inputs (the message names the HDF5 path concerned),
            or the file cannot be written (unwritable folder, full disk). Any existing file
            at ``path`` is left untouched and no temporary file is left behind.
    """
    path = Path(path)
    plan = _plan(str(path), config, robot, cycle, seed_index, forest, index, check_step,
                 build_info, creator)
    _write_atomically(path, plan)
    return path


# --------------------------------------------------------------------------- checking
def _plan(file: str, config: HexstabConfig, robot: Robot, cycle: Cycle, seed_index: np.ndarray,
          forest: Forest, index: KDIndex, check_step: float, build_info: dict[str, Any],
          creator: str) -> _Plan:
    def fail(message: str, hdf5_path: str = "/") -> ArtefactWriteError:
        return ArtefactWriteError(message, file=file, hdf5_path=hdf5_path)

    model, cons = robot.model, robot.cmap.constraints
    nq, n_legs = model.nq, model.n_legs
    if not isinstance(creator, str) or not creator.strip():
        raise fail(f"creator must be a non-empty string, got {creator!r}")
    if not (isinstance(check_step, float | int) and not isinstance(check_step, bool)
            and math.isfinite(check_step) and 0 < check_step <= S.MAX_CHECK_STEP):
        raise fail(f"check_step = {check_step!r}: expected a number in "
                   f"(0, {S.MAX_CHECK_STEP:g}] [rad]", "/" + S.G_FOREST)
    if tuple(cycle.joint_names) != tuple(model.joint_names):
        raise fail(f"cycle joints ({', '.join(cycle.joint_names)}) are not the robot's "
                   f"({', '.join(model.joint_names)})", "/" + S.D_CYCLE_Q)
    cc = config.constraints
    if (cc.contact_tol != robot.cmap.support.contact_tol
            or cc.min_margin != robot.cmap.min_margin):
        raise fail("config.constraints contact_tol/min_margin differ from the robot's constraint "
                   "map: the robot was built from another config", "/" + S.G_CONSTRAINTS)

    points = _array(forest.points, "float", 2, "/" + S.D_POINTS, fail)
    n = points.shape[0]
    if points.shape[1] != nq or n < 1:
        raise fail(f"forest points have shape {points.shape}, expected (N >= 1, {nq})",
                   "/" + S.D_POINTS)
    if not np.all(np.isfinite(points)):
        raise fail("forest points contain NaN or inf", "/" + S.D_POINTS)
    columns = {}
    for name, value in ((S.D_TREE, forest.tree), (S.D_PARENT, forest.parent),
                        (S.D_DEPTH, forest.depth)):
        arr = _array(value, "int", 1, "/" + name, fail)
        if arr.shape != (n,):
            raise fail(f"shape {arr.shape} does not match the {n} forest points", "/" + name)
        columns[name] = arr
    seeds = _array(seed_index, "int", 1, "/" + S.D_SEED_INDEX, fail)
    roots = _array(forest.roots, "int", 1, "/forest", fail)
    n_trees = seeds.shape[0]
    if n_trees < 1 or roots.shape != (n_trees,):
        raise fail(f"{n_trees} seeds but {roots.shape[0]} tree roots in the forest",
                   "/" + S.D_SEED_INDEX)
    problem = seeds_problem(seeds, cycle.phase.shape[0]) or forest_problem(
        points, columns[S.D_TREE], columns[S.D_PARENT], columns[S.D_DEPTH], n_trees,
        cycle.q, seeds)
    if problem is not None:
        raise fail(problem[1], problem[0])
    if not np.array_equal(roots, tree_roots(columns[S.D_TREE], columns[S.D_PARENT], n_trees)):
        raise fail("forest.roots are not the nodes without a parent, in tree order", "/forest")
    index_arrays = _index_arrays(file, points, index, fail)

    period = np.nan if cycle.period is None else float(cycle.period)
    plan = _Plan(
        root_attrs={
            S.A_FORMAT: S.FORMAT, S.A_SCHEMA: S.SCHEMA_VERSION, S.A_CREATOR: creator,
            S.A_CREATED: datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            S.A_CONFIG: _json(config.to_dict(), "config", fail),
            S.A_BUILD: _json(build_info, "build_info", fail),
            S.A_NQ: np.int64(nq), S.A_NLEGS: np.int64(n_legs), S.A_NPOINTS: np.int64(n),
            S.A_NTREES: np.int64(n_trees),
        },
        group_attrs={
            S.G_ROBOT: {S.A_BASE_LINK: model.base_link,
                        S.A_LEGS: json.dumps(list(model.leg_names)),
                        S.A_FOOT_FRAMES: json.dumps(list(model.foot_frames)),
                        S.A_JOINT_NAMES: json.dumps(list(model.joint_names))},
            S.G_CYCLE: {S.A_PERIOD: np.float64(period)},
            S.G_FOREST: {S.A_CHECK_STEP: np.float64(check_step)},
            S.G_CONSTRAINTS: {S.A_MODE: cons.mode, S.A_ROLL: np.float64(cons.roll_limit),
                              S.A_PITCH: np.float64(cons.pitch_limit),
                              S.A_CONTACT_TOL: np.float64(cc.contact_tol),
                              S.A_MIN_MARGIN: np.float64(cc.min_margin)},
            S.G_INDEX: {k: _attr_value(k, v, fail) for k, v in index.attrs().items()},
        },
    )
    values = {
        S.D_URDF: np.frombuffer(model.urdf_text.encode("utf-8"), dtype=np.uint8),
        S.D_CYCLE_PHASE: cycle.phase, S.D_CYCLE_TIME: cycle.time, S.D_CYCLE_Q: cycle.q,
        S.D_SEED_INDEX: seeds, S.D_SEED_PHASE: cycle.phase[seeds],
        S.D_POINTS: points, **columns,
        S.D_CENTRES: cons.centres_in_local, S.D_OUTER: cons.outer_half,
        S.D_INNER: cons.inner_half,
    }
    for name, (dtype, _shape) in S.DATASETS.items():
        plan.datasets[name] = np.ascontiguousarray(values[name], dtype=dtype)
    for name, arr in index_arrays.items():
        plan.datasets[f"{S.G_INDEX}/{name}"] = arr
    return plan


def _array(value: Any, kind: str, ndim: int, where: str, fail: Any) -> np.ndarray:
    arr = np.asarray(value)
    ok = arr.dtype.kind in ("f", "i", "u") if kind == "float" else arr.dtype.kind in ("i", "u")
    if not ok or arr.ndim != ndim:
        raise fail(f"expected a {ndim}-D {kind} array, got dtype {arr.dtype} shape {arr.shape}",
                   where)
    return arr


def _index_arrays(file: str, points: np.ndarray, index: KDIndex,
                  fail: Any) -> dict[str, np.ndarray]:
    """The index arrays in their stored (little-endian) dtypes, verified against the points."""
    out = {}
    for name, value in index.to_arrays().items():
        arr = np.asarray(value)
        if not name or "/" in name or name.startswith(".") or arr.dtype.kind not in "fiu":
            raise fail(f"index array {name!r} of dtype {arr.dtype} cannot be stored "
                       "(a plain name and a numeric dtype are required)", "/" + S.G_INDEX)
        out[name] = np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder("<"))
    attrs = index.attrs()
    if attrs.get(S.A_INDEX_KIND) is None:
        raise fail("the index attributes have no 'kind'", "/" + S.G_INDEX)
    try:  # the reader's check, so a file is never written that it would refuse
        KDIndex.from_arrays(points, out, attrs, file=file)
    except IndexCorruptError as exc:
        raise fail(f"the index does not match the forest points: {exc}", exc.hdf5_path) from exc
    return out


def _attr_value(name: str, value: Any, fail: Any) -> Any:
    if isinstance(value, str):
        return value
    if isinstance(value, bool | np.bool_):
        raise fail(f"index attribute {name!r} is a boolean; store 0/1", "/" + S.G_INDEX)
    if isinstance(value, int | np.integer):
        return np.int64(value)
    if isinstance(value, float | np.floating):
        return np.float64(value)
    raise fail(f"index attribute {name!r} = {value!r} is not a string or number",
               "/" + S.G_INDEX)


def _json(data: Any, what: str, fail: Any) -> str:
    def plain(obj: Any) -> Any:
        if isinstance(obj, np.ndarray | np.generic):
            return obj.tolist()
        if isinstance(obj, Path):
            return str(obj)
        raise TypeError(f"{type(obj).__name__} is not JSON serialisable")

    try:
        return json.dumps(data, sort_keys=True, allow_nan=False, default=plain)
    except (TypeError, ValueError) as exc:
        raise fail(f"{what} cannot be stored as JSON: {exc}") from exc


# --------------------------------------------------------------------------- writing
def dataset_sha256(data: np.ndarray, dtype: np.dtype | str) -> str:
    """The ``sha256`` attribute of a dataset holding ``data`` stored as ``dtype``: the hex
    SHA-256 of its C-ordered little-endian bytes."""
    return sha256_hex(np.ascontiguousarray(data, dtype=np.dtype(dtype).newbyteorder("<")))


def _dataset(f: h5py.File, name: str, arr: np.ndarray) -> None:
    """One dataset with its checksum; fletcher32 on chunks of whole rows (HDF5 cannot chunk
    a dataset with no elements, so an empty one is stored contiguous, unfiltered)."""
    if arr.size:
        row_bytes = max(1, arr.itemsize * (arr.size // arr.shape[0]))
        rows = max(1, min(arr.shape[0], CHUNK_BYTES // row_bytes))
        ds = f.create_dataset(name, data=arr, dtype=arr.dtype, chunks=(rows, *arr.shape[1:]),
                              fletcher32=True)
    else:
        ds = f.create_dataset(name, data=arr, dtype=arr.dtype)
    ds.attrs[S.A_SHA256] = sha256_hex(arr)


def _write_file(tmp: str, plan: _Plan, where: list[str]) -> None:
    """Build the HDF5 file in memory, then write its bytes to ``tmp`` with plain file I/O.

    HDF5 defers its writes and reports a failing one (a full disk, a file size limit) only
    as ignored errors while objects are released, then crashes closing the file (HDF5
    2.0.0: a segmentation fault). ``write`` raises at once; the file holds the same bytes.
    """
    with h5py.File(tmp, "w", driver="core", backing_store=False, libver=S.LIBVER) as f:
        where[0] = "/"
        for key, value in plan.root_attrs.items():
            f.attrs[key] = value
        for group in S.GROUPS:
            where[0] = "/" + group
            g = f.create_group(group)
            for key, value in plan.group_attrs.get(group, {}).items():
                g.attrs[key] = value
        for name, arr in plan.datasets.items():
            where[0] = "/" + name
            _dataset(f, name, arr)
        where[0] = "/"
        f.flush()
        image = f.id.get_file_image()
    with Path(tmp).open("wb") as fh:
        fh.write(image)
        fh.flush()
        os.fsync(fh.fileno())


def _write_atomically(path: Path, plan: _Plan) -> None:
    where = ["/"]
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            _write_file(str(tmp), plan, where)
    except (OSError, RuntimeError) as exc:  # h5py reports I/O failures as either
        reason = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
        raise ArtefactWriteError(f"cannot write the artefact ({reason})", file=str(path),
                                 hdf5_path=where[0]) from exc

"""Load a stable-configuration cache artefact, checking everything before trusting anything.

The checks run in the order of ``docs/artefact-format.md`` ("Reader checks"): the file opens
as HDF5; nothing in it reaches outside (links, virtual or external datasets); the format
name; the schema version; every required group, attribute and dataset exists with the
right type and a shape consistent with the count attributes (from metadata only, before any
data is read or memory allocated); the data reads (fletcher32) and matches its sha256; the
values are finite and consistent; the stored URDF gives the stored model; the index matches
the points; and (optionally) the points lie in M_stable.

Only numbers and strings are read: attributes are parsed with ``json.loads`` at most, the
URDF with an XML parser that runs no code. Nothing is unpickled or evaluated.
"""

from __future__ import annotations

import json
import math
from concurrent.futures import Future, ThreadPoolExecutor
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from hexrun.artefact import schema as S  # noqa: N812 - the shared name table
from hexrun.artefact.cache import StableCache
from hexrun.artefact.container import HDF5_ERRORS, global_heap_problem, open_file
from hexrun.artefact.metadata import ATTR_CLASSES, FileChecks
from hexrun.artefact.resolution import edge_resolution
from hexrun.artefact.rules import (
    cycle_problem,
    forest_problem,
    sample_indices,
    seeds_problem,
    sha256_hex,
    tree_roots,
)
from hexrun.errors import (
    ArtefactError,
    ArtefactIntegrityError,
    ArtefactValueError,
    ConfigError,
    HexstabError,
    IndexCorruptError,
    ModelMismatchError,
    NotAnArtefactError,
)
from hexrun.index import KDIndex
from hexrun.model.constraints import ConstraintMap, Constraints
from hexrun.model.kinematics import HexapodModel

CHECK_POINTS = ("none", "sample", "all")
DERIVED_TIP_RESOLUTION = 0.003
"""[m] tip motion between checked states the edge-check step of an older file without one
is derived for (the build's ``tip_resolution_mm`` default)."""
_THREAD_BYTES = 1 << 16  # hash arrays at least this large on the worker thread


def load(path: str | Path, *, check_points: str = "sample", forest: bool = True) -> StableCache:
    """Load and verify a cache artefact.

    Args:
        path: the HDF5 file.
        check_points: which stored points to re-check against M_stable under the stored
            model and constraints: ``"none"``, ``"sample"`` (every root plus a fixed sample
            of :data:`~hexrun.artefact.rules.SAMPLE_SIZE` points) or ``"all"``.
        forest: also read the forest's structure (``/forest/tree``, ``parent``, ``depth``)
            and check it against the points. False is the robot's load: the runtime never
            reads the structure, so it is neither read nor hashed (its headers are still
            checked), the cache's ``tree``, ``parent`` and ``depth`` are None, and the
            checks that need it (the trees' roots are the seeds' cycle samples; the sample
            of checked points includes the roots) are left to ``hexcache inspect``; the
            index, checked as in the full load, keeps only what its queries read (its
            ``to_arrays()`` then raises).

    Returns:
        The verified cache; all its arrays are read-only.

    Raises:
        ConfigError: ``check_points`` is not one of the choices.
        ArtefactError: a subclass per failure kind (see ``docs/artefact-format.md``); the
            message and the ``file`` / ``hdf5_path`` attributes say where.
    """
    if check_points not in CHECK_POINTS:
        raise ConfigError("check_points", check_points, f"one of {', '.join(CHECK_POINTS)}")
    path = Path(path)
    with open_file(path) as f:
        problem = global_heap_problem(path)  # before HDF5 reads any string
        if problem is not None:
            raise NotAnArtefactError(f"damaged global heap: {problem}", file=str(path))
        cache = _Loader(f, str(path)).load(path, check_points, forest)
    release_freed_heap()
    return cache


def release_freed_heap() -> None:
    """Give the C heap's free pages back to the system (glibc's ``malloc_trim``; nothing
    elsewhere). A load frees tens of megabytes (the index checks' temporaries, the stored
    index arrays the robot's load lets go) that glibc keeps mapped between live blocks: on
    a 10^6-point artefact about 60 MB of the process's resident memory until this returns
    them."""
    global _MALLOC_TRIM
    if _MALLOC_TRIM is None:
        import ctypes  # on the first load, not at import

        try:  # the symbols the process has loaded already: libc's, on Linux
            _MALLOC_TRIM = getattr(ctypes.CDLL(None), "malloc_trim", False)
        except (OSError, TypeError):  # no such loader (Windows: CDLL needs a name)
            _MALLOC_TRIM = False
    if _MALLOC_TRIM:
        _MALLOC_TRIM(0)


_MALLOC_TRIM: Any = None  # libc's malloc_trim, False where there is none; found on first use


def _all_finite(arr: np.ndarray) -> bool:
    """No NaN or inf in ``arr``: its sum first (a NaN or inf element makes it non-finite; a
    quarter of the time of the element test on P), the element test only when the sum is
    not finite (a NaN, an inf, or finite values whose sum overflows)."""
    with np.errstate(all="ignore"):
        if math.isfinite(float(arr.sum())):
            return True
    return bool(np.isfinite(arr).all())


STRUCTURE = (S.D_TREE, S.D_PARENT, S.D_DEPTH)
"""The forest's structure: what ``load(..., forest=False)`` leaves in the file."""


def is_artefact(path: str | Path) -> bool:
    """Whether the file at ``path`` says it is a hexstab cache artefact (its format name;
    any version, damaged data or not): what a build may replace. Never raises."""
    path = Path(path)
    try:
        with open_file(path) as f:
            if global_heap_problem(path) is not None:
                return False
            checks = FileChecks(f, str(path))
            checks.refuse_unsafe()
            checks.check_format()
    except (HexstabError, *HDF5_ERRORS):
        return False
    return True


class _Loader(FileChecks):
    """One load of one open file, after :class:`FileChecks`: the data, its values, the
    model, the constraints, the index and the point check."""

    def load(self, path: Path, check_points: str, forest: bool) -> StableCache:
        self.refuse_unsafe()
        self.check_format()
        version = self.check_version()
        attrs = self.check_attributes(version)
        datasets = self.check_datasets(attrs)
        if not forest:  # the robot's load: the structure stays in the file
            for name in STRUCTURE:
                datasets.pop(name)
        with ThreadPoolExecutor(max_workers=1) as pool:
            data, pending = self.read_all(datasets, pool)
            try:
                cache = self.build(path, version, attrs, data, check_points, forest)
            except ArtefactError:
                self.verify(pending)  # a damaged file is reported as such first
                raise
            self.verify(pending)
        return cache

    # ------------------------------------------------------------------ data
    def read_all(self, datasets: dict[str, h5py.Dataset],
                 pool: ThreadPoolExecutor) -> tuple[dict[str, np.ndarray], dict[str, Future[str]]]:
        """Read every dataset and compare its sha256; large arrays are hashed on the worker
        thread (hashlib releases the GIL) while loading goes on, and their digests are
        compared by :meth:`verify` before the load returns or reports any other error."""
        data: dict[str, np.ndarray] = {}
        pending: dict[str, Future[str]] = {}
        for name, ds in datasets.items():
            arr = data[name] = self.read(name, ds)
            if arr.nbytes >= _THREAD_BYTES:
                pending[name] = pool.submit(sha256_hex, arr)
            elif sha256_hex(arr) != self.digests[name]:
                raise self.integrity(pending, name)
        return data, pending

    def integrity(self, pending: dict[str, Future[str]], name: str) -> ArtefactError:
        self.verify(pending)  # report the first damaged dataset in layout order
        return self.err(ArtefactIntegrityError,
                        "data does not match its sha256 attribute (damaged or edited)", "/" + name)

    def verify(self, pending: dict[str, Future[str]]) -> None:
        for name, digest in pending.items():
            if digest.result() != self.digests[name]:
                raise self.err(ArtefactIntegrityError,
                               "data does not match its sha256 attribute (damaged or edited)",
                               "/" + name)

    def read(self, name: str, ds: h5py.Dataset) -> np.ndarray:
        """One dataset into a new read-only array of native byte order."""
        arr = np.empty(ds.shape, dtype=ds.dtype.newbyteorder("="))
        try:
            if arr.size:
                ds.id.read(h5py.h5s.ALL, h5py.h5s.ALL, arr)
        except HDF5_ERRORS as exc:
            raise self.err(ArtefactIntegrityError,
                           f"data cannot be read: damaged (fletcher32 checksum failed) or "
                           f"truncated ({exc})", "/" + name) from exc
        arr.setflags(write=False)
        return arr

    def value_error(self, problem: tuple[str, str] | None) -> None:
        if problem is not None:
            raise self.err(ArtefactValueError, problem[1], problem[0])

    def names(self, attrs: dict[str, Any], key: str, n: int) -> tuple[str, ...]:
        group, name = key.split("/")
        try:
            value = json.loads(attrs[key])
        except (ValueError, RecursionError) as exc:  # JSONDecodeError; nesting too deep
            raise self.err(ArtefactValueError, f"attribute {name!r} is not JSON ({exc})",
                           "/" + group) from exc
        if (not isinstance(value, list) or not all(isinstance(s, str) and s for s in value)
                or len(value) != n or len(set(value)) != n):
            raise self.err(ArtefactValueError,
                           f"attribute {name!r} must be a JSON list of {n} distinct non-empty "
                           f"names, got {attrs[key]:.120}", "/" + group)
        return tuple(value)

    def json_object(self, attrs: dict[str, Any], name: str) -> dict[str, Any]:
        try:
            value = json.loads(attrs[name])
        except (ValueError, RecursionError) as exc:  # JSONDecodeError; nesting too deep
            raise self.err(ArtefactValueError, f"attribute {name!r} is not JSON ({exc})") from exc
        if not isinstance(value, dict):
            raise self.err(ArtefactValueError, f"attribute {name!r} must be a JSON object")
        return value

    def build(self, path: Path, version: str, attrs: dict[str, Any],
              data: dict[str, np.ndarray], check_points: str, forest: bool) -> StableCache:
        nq, n_legs, n_trees = attrs[S.A_NQ], attrs[S.A_NLEGS], attrs[S.A_NTREES]
        for name, arr in data.items():
            if arr.dtype.kind == "f" and not _all_finite(arr):
                k = np.unravel_index(int(np.flatnonzero(~np.isfinite(arr))[0]), arr.shape)
                raise self.err(ArtefactValueError,
                               f"contains NaN or inf (first at {tuple(map(int, k))})", "/" + name)
        created = attrs[S.A_CREATED]
        try:
            stamp = datetime.fromisoformat(created)
        except ValueError:
            stamp = None
        if stamp is None or stamp.utcoffset() != timedelta(0):
            raise self.err(ArtefactValueError,
                           f"attribute {S.A_CREATED!r} = {created!r} is not an ISO-8601 UTC time")
        config = self.json_object(attrs, S.A_CONFIG)
        build = self.json_object(attrs, S.A_BUILD)

        phase, time, q = data[S.D_CYCLE_PHASE], data[S.D_CYCLE_TIME], data[S.D_CYCLE_Q]
        period = attrs[f"{S.G_CYCLE}/{S.A_PERIOD}"]
        self.value_error(cycle_problem(phase, time, period))
        seed_index = data[S.D_SEED_INDEX]
        self.value_error(seeds_problem(seed_index, phase.shape[0]))
        seed_phase = data[S.D_SEED_PHASE]
        if not np.array_equal(seed_phase, phase[seed_index]):
            raise self.err(ArtefactValueError, f"seed phases are not the phases of the cycle "
                           f"samples named by /{S.D_SEED_INDEX}", "/" + S.D_SEED_PHASE)
        points = data[S.D_POINTS]
        tree, parent, depth = (data.get(name) for name in STRUCTURE)
        if tree is not None:
            self.value_error(forest_problem(points, tree, parent, depth, n_trees, q, seed_index))

        model = self.model(attrs, data[S.D_URDF], nq, n_legs)
        every_facet = S.every_facet_rule(S.parse_version(version))
        cmap = self.constraint_map(attrs, data, model, every_facet)
        notes = () if every_facet else (S.legacy_facet_note(version),)
        step, note = self.check_step(version, attrs, build, cmap, q)
        index = self.index(points, data, keep_stored=forest)
        if check_points != "none":
            self.check_stable(cmap, points, tree, parent, depth, n_trees, check_points)
        return StableCache(
            path=path, schema_version=version, creator=attrs[S.A_CREATOR], created_utc=created,
            config=config, build=build, urdf_text=model.urdf_text, model=model,
            constraints=cmap.constraints, cmap=cmap, joint_names=tuple(model.joint_names),
            cycle_phase=phase, cycle_time=time, cycle_q=q,
            cycle_period=None if np.isnan(period) else period, seed_index=seed_index,
            seed_phase=seed_phase, points=points, tree=tree, parent=parent, depth=depth,
            index=index, check_step=step, notes=notes + ((note,) if note else ()))

    def model(self, attrs: dict[str, Any], urdf: np.ndarray, nq: int,
              n_legs: int) -> HexapodModel:
        where = "/" + S.D_URDF
        try:
            text = urdf.tobytes().decode("utf-8")
        except UnicodeDecodeError as exc:
            raise self.err(ArtefactValueError, f"the URDF is not UTF-8 text ({exc})",
                           where) from exc
        legs = self.names(attrs, f"{S.G_ROBOT}/{S.A_LEGS}", n_legs)
        feet = self.names(attrs, f"{S.G_ROBOT}/{S.A_FOOT_FRAMES}", n_legs)
        joints = self.names(attrs, f"{S.G_ROBOT}/{S.A_JOINT_NAMES}", nq)
        try:
            model = HexapodModel(text, attrs[f"{S.G_ROBOT}/{S.A_BASE_LINK}"], list(legs),
                                 list(feet))
        except HexstabError as exc:
            raise self.err(ArtefactValueError, f"the stored URDF does not give the stored "
                           f"robot: {exc}", where) from exc
        if tuple(model.joint_names) != joints:
            raise self.err(ArtefactValueError,
                           f"the URDF's joints ({', '.join(model.joint_names)}) are not "
                           f"{S.A_JOINT_NAMES} ({', '.join(joints)})", "/" + S.G_ROBOT)
        return model

    def check_step(self, version: str, attrs: dict[str, Any], build: dict[str, Any],
                   cmap: ConstraintMap, cycle_q: np.ndarray) -> tuple[float, str]:
        """The recovery's edge-check step [rad] and a note on where it came from: the
        ``/forest`` attribute since 1.3; before, ``build_json["check_step_rad"]`` when
        present (checked like the attribute), else derived from the model as the build does
        (3 mm of tip motion between checked states)."""
        if S.parse_version(version) >= S.CHECK_STEP_SINCE:
            value, where = attrs[f"{S.G_FOREST}/{S.A_CHECK_STEP}"], "/" + S.G_FOREST
            what = f"attribute {S.A_CHECK_STEP!r}"
        elif "check_step_rad" in build:
            value, where, what = build["check_step_rad"], "/", "build_json's check_step_rad"
        else:
            step = edge_resolution(cmap, cycle_q, DERIVED_TIP_RESOLUTION).step
            return step, (f"schema {version}: no edge-check step stored; derived from the "
                          f"model: {step:.4g} rad")
        ok = isinstance(value, float | int) and not isinstance(value, bool) \
            and math.isfinite(value) and 0 < value <= S.MAX_CHECK_STEP
        if not ok:
            raise self.err(ArtefactValueError, f"{what} = {value!r:.60}: expected a number in "
                           f"(0, {S.MAX_CHECK_STEP:g}] [rad]", where)
        return float(value), ""

    def constraint_map(self, attrs: dict[str, Any], data: dict[str, np.ndarray],
                       model: HexapodModel, every_facet: bool) -> ConstraintMap:
        g = S.G_CONSTRAINTS
        tol, margin = attrs[f"{g}/{S.A_CONTACT_TOL}"], attrs[f"{g}/{S.A_MIN_MARGIN}"]
        if not (np.isfinite(tol) and tol > 0 and np.isfinite(margin) and margin >= 0):
            raise self.err(ArtefactValueError, f"{S.A_CONTACT_TOL} = {tol!r} must be > 0 and "
                           f"{S.A_MIN_MARGIN} = {margin!r} >= 0 [m]", "/" + g)
        try:
            constraints = Constraints(
                centres_in_local=data[S.D_CENTRES], outer_half=data[S.D_OUTER],
                inner_half=data[S.D_INNER], roll_limit=attrs[f"{g}/{S.A_ROLL}"],
                pitch_limit=attrs[f"{g}/{S.A_PITCH}"], mode=attrs[f"{g}/{S.A_MODE}"])
            return ConstraintMap(model, constraints, tol, margin, every_facet=every_facet)
        except HexstabError as exc:
            raise self.err(ArtefactValueError, f"invalid constraints: {exc}", "/" + g) from exc

    def index(self, points: np.ndarray, data: dict[str, np.ndarray], *,
              keep_stored: bool) -> KDIndex:
        prefix = S.G_INDEX + "/"
        arrays = {name[len(prefix):]: arr for name, arr in data.items()
                  if name.startswith(prefix)}
        attrs: dict[str, Any] = {}
        with self.hdf5("/" + S.G_INDEX, "the index attributes"):
            group = self.f[S.G_INDEX]
            for name in group.attrs:
                shape, type_class = self.attr_header(group, name)
                if shape != () or type_class not in ATTR_CLASSES["index"]:
                    raise self.err(IndexCorruptError, f"attribute {name!r} must be a scalar "
                                   "number or string", "/" + S.G_INDEX)
                value = group.attrs[name]
                attrs[name] = value.item() if isinstance(value, np.generic) else value
        try:
            return KDIndex.from_arrays(points, arrays, attrs, file=self.file,
                                       keep_stored=keep_stored)
        except IndexCorruptError:
            raise
        except (HexstabError, ValueError, TypeError, KeyError, IndexError) as exc:
            raise self.err(IndexCorruptError, f"the index cannot be used: "
                           f"{type(exc).__name__}: {exc}", "/" + S.G_INDEX) from exc

    def check_stable(self, cmap: ConstraintMap, points: np.ndarray, tree: np.ndarray | None,
                     parent: np.ndarray | None, depth: np.ndarray | None, n_trees: int,
                     which: str) -> None:
        roots = np.zeros(0, np.int64) if tree is None else tree_roots(tree, parent, n_trees)
        idx = np.arange(len(points)) if which == "all" else sample_indices(len(points), roots)
        ok = cmap.in_stable(points[idx])
        if ok.all():
            return
        bad = idx[~ok]
        k = int(bad[0])
        where = "" if tree is None or depth is None else \
            f" (tree {int(tree[k])}, depth {int(depth[k])})"
        raise self.err(ModelMismatchError,
                       f"{bad.size} of {idx.size} checked points are not in M_stable (mode "
                       f"{cmap.constraints.mode!r}) under the stored robot model and "
                       f"constraints; first: point {k}{where}: "
                       f"{cmap.explain_unstable(points[k])}", "/" + S.D_POINTS)

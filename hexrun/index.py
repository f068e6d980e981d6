"""A KD-tree over the point cloud P for the radius queries of Algorithm 1 (samplePointcloud).

The tree is built offline (:meth:`KDIndex.build`), stored as plain numeric arrays under
``/index`` in the artefact (:meth:`KDIndex.to_arrays`, :meth:`KDIndex.attrs`) and used on the
robot without rebuilding (:meth:`KDIndex.from_arrays`, which verifies it in O(N d)).

Tree: perfectly balanced, in heap order. Node ``i`` has children ``2i+1`` and ``2i+2``; all
leaves are at depth ``D``, the smallest depth with ``ceil(N / 2**D) <= leaf_size``; leaf ``j`` is
node ``2**D - 1 + j``. Each internal node sorts its points (stable) along the dimension of
largest extent and gives the first ``ceil(n/2)`` to its left child (a median split), so leaves
hold ``floor(N / 2**D)`` or ``ceil(N / 2**D)`` points. The points are numbered in leaf order:
position ``j`` is original point ``perm[j]`` and every node owns a contiguous slice of positions.

Stored arrays (``/index/<name>``; n_nodes = 2**(D+1) - 1, d = dimension of P):

=============  ================  =========  ================================================
name           shape             dtype      meaning
=============  ================  =========  ================================================
perm           (N,)              int64      leaf-order position -> original index in P
node_start     (n_nodes,)        int64      first leaf-order position of the node
node_stop      (n_nodes,)        int64      one past its last position (> node_start)
node_lo        (n_nodes, d)      float64    lower corner of the node's bounding box
node_hi        (n_nodes, d)      float64    upper corner (every point of the node inside)
split_dim      (n_nodes,)        int32      split dimension; -1 for leaves
split_value    (n_nodes,)        float64    left points <= value <= right points on
                                            split_dim (first right point's coordinate);
                                            0.0 for leaves
=============  ================  =========  ================================================

Attributes: ``kind`` ("hexstab-kdtree-v1"), ``leaf_size``, ``n_points`` (N), ``dim`` (d),
``depth`` (D), ``n_nodes``, ``n_leaves`` (all int64 except ``kind``).

A query returns every p with ``sum((p - x)**2) <= r*r``, evaluated in float64 exactly as
``np.sum((P - x) ** 2, axis=1) <= r * r`` (the definition used by the tests and by
:meth:`KDIndex.verify_against_brute_force`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hexrun.errors import ArtefactValueError, HexstabError, IndexCorruptError

_EMPTY = np.zeros(0, dtype=np.int64)
_EMPTY.setflags(write=False)

# (name, dtype, shape as a function of (N, n_nodes, d))
_LAYOUT: tuple[tuple[str, type, Any], ...] = (
    ("perm", np.int64, lambda n, nn, d: (n,)),
    ("node_start", np.int64, lambda n, nn, d: (nn,)),
    ("node_stop", np.int64, lambda n, nn, d: (nn,)),
    ("node_lo", np.float64, lambda n, nn, d: (nn, d)),
    ("node_hi", np.float64, lambda n, nn, d: (nn, d)),
    ("split_dim", np.int32, lambda n, nn, d: (nn,)),
    ("split_value", np.float64, lambda n, nn, d: (nn,)),
)


def _depth_for(n_points: int, leaf_size: int) -> int:
    """Smallest D with ceil(N / 2**D) <= leaf_size."""
    depth = 0
    while -(-n_points // (1 << depth)) > leaf_size:
        depth += 1
    return depth


def _corrupt(name: str, message: str, file: str) -> IndexCorruptError:
    path = "/index" if name == "" else f"/index/{name}"
    return IndexCorruptError(message, file=file, hdf5_path=path)


class KDIndex:
    """Exact Euclidean radius search over P (N x d, float64) with a stored KD-tree.

    Use :meth:`build` offline, :meth:`from_arrays` at run time. Instances are immutable.
    """

    KIND = "hexstab-kdtree-v1"

    def __init__(self, points: np.ndarray, arrays: dict[str, np.ndarray], leaf_size: int,
                 depth: int, *, file: str = "") -> None:
        """Internal: use :meth:`build` or :meth:`from_arrays`. ``arrays`` must be structurally
        valid (see :func:`_check_structure`); the bounds are checked here against the points."""
        self._points = points  # (N, d) original order, read-only
        self._arrays = arrays
        self._leaf_size = leaf_size
        self._depth = depth
        self._n, self._d = points.shape
        first_leaf = (1 << depth) - 1
        start = arrays["node_start"][first_leaf:]  # (L,)
        size = arrays["node_stop"][first_leaf:] - start  # (L,)
        m = int(size.max())
        slot = np.arange(m, dtype=np.int64)
        valid = slot[None, :] < size[:, None]  # (L, m)
        pos = start[:, None] + np.where(valid, slot[None, :], 0)
        perm_pad = arrays["perm"][pos]  # (L, m); pad slots repeat the leaf's first point
        block = np.take(points, perm_pad, axis=0)  # (L, m, d)
        leaf_lo = np.ascontiguousarray(arrays["node_lo"][first_leaf:])  # (L, d)
        leaf_hi = np.ascontiguousarray(arrays["node_hi"][first_leaf:])  # (L, d)
        _check_leaf_bounds(block, leaf_lo, leaf_hi, file)
        if not valid.all():
            block[~valid] = np.nan  # padding never matches: NaN <= r*r is False
        self._leaf_lo = leaf_lo
        self._leaf_hi = leaf_hi
        self._block = block  # (L, m, d) points in leaf order, NaN padding
        self._perm_pad = np.where(valid, perm_pad, -1)  # (L, m) original index, -1 padding
        self._leaf_count = size
        for arr in (self._block, self._perm_pad, self._leaf_lo, self._leaf_hi, size):
            arr.setflags(write=False)

    # ------------------------------------------------------------------ offline build

    @classmethod
    def build(cls, points: np.ndarray, leaf_size: int = 32) -> KDIndex:
        """Build the tree over ``points`` (N x d, float64, finite). Deterministic.

        Raises:
            ArtefactValueError: empty, non-2-D or non-finite points, or leaf_size < 2
                (with 1, a tree of N != 2**D points would need empty leaves).
        """
        P = np.asarray(points, dtype=np.float64)
        if P.ndim != 2 or P.shape[0] < 1 or P.shape[1] < 1:
            raise ArtefactValueError(f"points must be (N, d) with N, d >= 1; got shape {P.shape}",
                                     hdf5_path="/forest/points")
        if not np.isfinite(P).all():
            raise ArtefactValueError("points contain NaN or inf", hdf5_path="/forest/points")
        if isinstance(leaf_size, bool) or not isinstance(leaf_size, int | np.integer) \
                or leaf_size < 2:
            raise ArtefactValueError(f"leaf_size must be an integer >= 2; got {leaf_size!r}",
                                     hdf5_path="/index")
        leaf_size = int(leaf_size)
        n, d = P.shape
        depth = _depth_for(n, leaf_size)
        n_nodes = (2 << depth) - 1
        perm = np.arange(n, dtype=np.int64)
        start = np.zeros(n_nodes, dtype=np.int64)
        stop = np.zeros(n_nodes, dtype=np.int64)
        lo = np.zeros((n_nodes, d), dtype=np.float64)
        hi = np.zeros((n_nodes, d), dtype=np.float64)
        split_dim = np.full(n_nodes, -1, dtype=np.int32)
        split_value = np.zeros(n_nodes, dtype=np.float64)
        start[0], stop[0] = 0, n
        first_leaf = (1 << depth) - 1
        for i in range(n_nodes):  # heap order: parents before children
            s, e = int(start[i]), int(stop[i])
            pts = P[perm[s:e]]
            lo[i] = pts.min(axis=0)
            hi[i] = pts.max(axis=0)
            if i >= first_leaf:
                continue
            dim = int(np.argmax(hi[i] - lo[i]))
            order = np.argsort(pts[:, dim], kind="stable")
            perm[s:e] = perm[s:e][order]
            mid = s + (e - s + 1) // 2
            split_dim[i] = dim
            split_value[i] = P[perm[mid], dim]
            start[2 * i + 1], stop[2 * i + 1] = s, mid
            start[2 * i + 2], stop[2 * i + 2] = mid, e
        arrays = {"perm": perm, "node_start": start, "node_stop": stop, "node_lo": lo,
                  "node_hi": hi, "split_dim": split_dim, "split_value": split_value}
        for arr in arrays.values():
            arr.setflags(write=False)
        if P is points and P.flags.writeable:
            P = P.copy()
        P.setflags(write=False)
        return cls(P, arrays, leaf_size, depth)

    # ------------------------------------------------------------------ storage

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The stored arrays, name -> array, to be written under ``/index/<name>``."""
        return dict(self._arrays)

    def attrs(self) -> dict[str, int | float | str]:
        """The scalar attributes of ``/index``."""
        return {"kind": self.KIND, "leaf_size": self._leaf_size, "n_points": self._n,
                "dim": self._d, "depth": self._depth, "n_nodes": (2 << self._depth) - 1,
                "n_leaves": 1 << self._depth}

    @classmethod
    def from_arrays(cls, points: np.ndarray, arrays: dict[str, np.ndarray], attrs: dict,
                    *, file: str = "") -> KDIndex:
        """Rebuild the run-time index from stored arrays, verifying them in O(N d).

        Args:
            points: P in its original order (N x d, float64), as stored in ``/forest/points``.
            arrays: the datasets of ``/index`` (see the module docstring).
            attrs: the attributes of ``/index``.
            file: the file name, for error messages.

        Raises:
            IndexCorruptError: any inconsistency; ``hdf5_path`` names the array at fault.
        """
        leaf_size, depth = _check_attrs(points, attrs, file)
        checked = _check_arrays(arrays, points.shape[0], depth, points.shape[1], file)
        _check_structure(checked, points.shape[0], leaf_size, depth, points.shape[1], file)
        for arr in checked.values():
            arr.setflags(write=False)
        return cls(points, checked, leaf_size, depth, file=file)

    # ------------------------------------------------------------------ queries

    def query_radius(self, x: np.ndarray, r: float) -> np.ndarray:
        """Indices (int64, original order, ascending) of all p in P with ||p - x||_2 <= r.

        Args:
            x: query configuration (d,) [rad].
            r: radius [rad].

        Returns NaN/inf in x, a non-finite or negative r: an empty array (never raises into
        the control loop for bad values). Raises HexstabError for a wrong shape of x.
        """
        hit = self._search(x, r)
        if hit is None:
            return _EMPTY
        leaves, mask = hit
        return np.sort(self._perm_pad[leaves][mask])

    def count_radius(self, x: np.ndarray, r: float) -> int:
        """Number of p in P with ||p - x||_2 <= r (0 for bad values, as :meth:`query_radius`)."""
        hit = self._search(x, r)
        return 0 if hit is None else int(np.count_nonzero(hit[1]))

    def verify_against_brute_force(self, queries: np.ndarray, r: float) -> list[str]:
        """Compare :meth:`query_radius` and :meth:`count_radius` with a linear scan.

        Args:
            queries: (n, d) or (d,) query configurations [rad].
            r: radius [rad].

        Returns:
            One line per problem found; an empty list means every query agreed exactly.
        """
        Q = np.atleast_2d(np.asarray(queries, dtype=np.float64))
        problems: list[str] = []
        r = float(r)
        for i, x in enumerate(Q):
            if math.isfinite(r) and r >= 0.0 and np.isfinite(x).all():
                want = np.flatnonzero(np.sum((self._points - x) ** 2, axis=1) <= r * r)
            else:
                want = _EMPTY
            got = self.query_radius(x, r)
            if got.dtype != np.int64:
                problems.append(f"query {i}: result dtype {got.dtype}, expected int64")
            if not np.array_equal(got, want):
                missing = np.setdiff1d(want, got)[:5].tolist()
                extra = np.setdiff1d(got, want)[:5].tolist()
                problems.append(f"query {i}: {got.size} found, {want.size} expected; "
                                f"missing {missing}, extra {extra} (first five)")
            count = self.count_radius(x, r)
            if count != want.size:
                problems.append(f"query {i}: count_radius {count}, expected {want.size}")
        return problems

    def stats(self) -> dict[str, Any]:
        """Shape of the tree, for ``hexcache inspect``."""
        size = self._leaf_count
        return {"kind": self.KIND, "n_points": self._n, "dim": self._d,
                "leaf_size": self._leaf_size, "depth": self._depth,
                "n_nodes": (2 << self._depth) - 1, "n_leaves": int(size.size),
                "leaf_points_min": int(size.min()), "leaf_points_mean": float(size.mean()),
                "leaf_points_max": int(size.max()),
                "stored_bytes": int(sum(a.nbytes for a in self._arrays.values()))}

    def _search(self, x: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray] | None:
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self._d,):
            raise HexstabError(f"query point must have shape ({self._d},); got {x.shape}")
        r = float(r)
        if not (r >= 0.0 and math.isfinite(r)) or not math.isfinite(float(x @ x)):
            return None
        gap = np.maximum(self._leaf_lo - x, x - self._leaf_hi)  # (L, d)
        np.maximum(gap, 0.0, out=gap)
        r2 = r * r
        leaves = np.flatnonzero(np.einsum("ij,ij->i", gap, gap) <= r2 * (1 + 1e-12))
        diff = self._block[leaves] - x  # (k, m, d)
        diff *= diff
        mask = diff.sum(axis=2) <= r2  # (k, m)
        return leaves, mask


# ---------------------------------------------------------------------- load-time checks


def _as_int(attrs: dict, key: str, file: str) -> int:
    value = attrs.get(key)
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise _corrupt("", f"attribute '{key}' must be an integer; got {value!r}", file)
    return int(value)


def _check_attrs(points: np.ndarray, attrs: dict, file: str) -> tuple[int, int]:
    """Kind, counts and depth; returns (leaf_size, depth)."""
    kind = attrs.get("kind")
    if isinstance(kind, bytes):
        kind = kind.decode("utf-8", "replace")
    if kind != KDIndex.KIND:
        raise _corrupt("", f"attribute 'kind' is {kind!r}; this hexrun reads {KDIndex.KIND!r}",
                       file)
    leaf_size = _as_int(attrs, "leaf_size", file)
    n_points = _as_int(attrs, "n_points", file)
    dim = _as_int(attrs, "dim", file)
    depth = _as_int(attrs, "depth", file)
    if not isinstance(points, np.ndarray) or points.dtype != np.float64 or points.ndim != 2:
        raise IndexCorruptError("points must be a 2-D float64 array", file=file,
                                hdf5_path="/forest/points")
    if points.shape != (n_points, dim) or n_points < 1 or dim < 1:
        raise _corrupt("", f"attributes n_points={n_points}, dim={dim} do not match the "
                       f"points, shape {points.shape}", file)
    if leaf_size < 2 or not 0 <= depth <= 62 or depth != _depth_for(n_points, leaf_size):
        raise _corrupt("", f"attribute depth={depth} is not the depth of a tree of "
                       f"{n_points} points with leaf_size={leaf_size}", file)
    for key, want in (("n_nodes", (2 << depth) - 1), ("n_leaves", 1 << depth)):
        if key in attrs and _as_int(attrs, key, file) != want:
            raise _corrupt("", f"attribute {key}={attrs[key]!r}; expected {want}", file)
    return leaf_size, depth


def _check_arrays(arrays: dict[str, np.ndarray], n: int, depth: int, d: int,
                  file: str) -> dict[str, np.ndarray]:
    """Presence, dtype and shape of every stored array (native byte order on return)."""
    n_nodes = (2 << depth) - 1
    out = {}
    for name, dtype, shape_of in _LAYOUT:
        if name not in arrays:
            raise _corrupt(name, "missing", file)
        arr = arrays[name]
        want = np.dtype(dtype)
        if not isinstance(arr, np.ndarray) or arr.dtype.newbyteorder("=") != want:
            got = arr.dtype if isinstance(arr, np.ndarray) else type(arr).__name__
            raise _corrupt(name, f"dtype {got}; expected {want}", file)
        shape = shape_of(n, n_nodes, d)
        if arr.shape != shape:
            raise _corrupt(name, f"shape {arr.shape}; expected {shape}", file)
        out[name] = np.ascontiguousarray(arr, dtype=want)
    return out


def _first(bad: np.ndarray) -> int:
    return int(np.flatnonzero(bad)[0])


def _check_structure(a: dict[str, np.ndarray], n: int, leaf_size: int, depth: int, d: int,
                     file: str) -> None:
    """Permutation, node ranges, split planes and nested boxes (leaf boxes: in __init__)."""
    perm = a["perm"]
    if perm.min() < 0 or perm.max() >= n:
        raise _corrupt("perm", f"values must lie in [0, {n}); found "
                       f"[{perm.min()}, {perm.max()}]", file)
    counts = np.bincount(perm, minlength=n)
    if counts.max() != 1:
        raise _corrupt("perm", f"not a permutation of range({n}): index "
                       f"{int(np.argmax(counts))} appears {int(counts.max())} times", file)
    start, stop = a["node_start"], a["node_stop"]
    first_leaf = (1 << depth) - 1
    ls, le = start[first_leaf:], stop[first_leaf:]
    if ls[0] != 0:
        raise _corrupt("node_start", f"the first leaf starts at {ls[0]}, not 0", file)
    if le[-1] != n:
        raise _corrupt("node_stop", f"the last leaf stops at {le[-1]}, not N = {n}", file)
    if (ls[1:] != le[:-1]).any():
        j = _first(ls[1:] != le[:-1])
        raise _corrupt("node_start", f"leaf {j + 1} starts at {ls[j + 1]} but leaf {j} "
                       f"stops at {le[j]} (a gap or an overlap)", file)
    size = le - ls
    if size.min() < 1 or size.max() > leaf_size:
        raise _corrupt("node_stop", f"leaf sizes must lie in [1, {leaf_size}]; found "
                       f"[{size.min()}, {size.max()}]", file)
    lo, hi = a["node_lo"], a["node_hi"]
    for name, arr in (("node_lo", lo), ("node_hi", hi), ("split_value", a["split_value"])):
        if not np.isfinite(arr).all():
            raise _corrupt(name, "contains NaN or inf", file)
    if (lo > hi).any():
        raise _corrupt("node_lo", f"node {_first((lo > hi).any(axis=1))} has lo > hi", file)
    if first_leaf == 0:
        if a["split_dim"][0] != -1:
            raise _corrupt("split_dim", "leaves must have split_dim -1", file)
        return
    inner = np.arange(first_leaf)
    left, right = 2 * inner + 1, 2 * inner + 2
    for name, bad in (("node_start", start[inner] != start[left]),
                      ("node_stop", stop[inner] != stop[right]),
                      ("node_start", start[right] != stop[left])):
        if bad.any():
            raise _corrupt(name, f"node {_first(bad)}: its range is not the union of its "
                           "children's ranges", file)
    for name, bad in (("node_lo", (lo[inner] > np.minimum(lo[left], lo[right])).any(axis=1)),
                      ("node_hi", (hi[inner] < np.maximum(hi[left], hi[right])).any(axis=1))):
        if bad.any():
            raise _corrupt(name, f"node {_first(bad)}: its box does not contain its "
                           "children's boxes", file)
    dim = a["split_dim"]
    if (dim[first_leaf:] != -1).any():
        raise _corrupt("split_dim", "leaves must have split_dim -1", file)
    if dim[:first_leaf].min() < 0 or dim[:first_leaf].max() >= d:
        raise _corrupt("split_dim", f"internal nodes must split a dimension in [0, {d})", file)
    value = a["split_value"][inner]
    k = dim[inner].astype(np.int64)
    bad = (hi[left, k] > value) | (lo[right, k] < value)
    if bad.any():
        raise _corrupt("split_value", f"node {_first(bad)}: the split plane does not separate "
                       "its children's boxes", file)


def _check_leaf_bounds(block: np.ndarray, leaf_lo: np.ndarray, leaf_hi: np.ndarray,
                       file: str) -> None:
    """Every point inside its leaf's box; ``block`` (L, m, d) pads with real points."""
    pmin = block.min(axis=1)  # (L, d)
    pmax = block.max(axis=1)
    if not (np.isfinite(pmin).all() and np.isfinite(pmax).all()):
        raise IndexCorruptError("points contain NaN or inf", file=file,
                                hdf5_path="/forest/points")
    first_leaf = leaf_lo.shape[0] - 1
    for name, bad in (("node_lo", (pmin < leaf_lo).any(axis=1)),
                      ("node_hi", (pmax > leaf_hi).any(axis=1))):
        if bad.any():
            j = _first(bad)
            raise _corrupt(name, f"leaf {j} (node {first_leaf + j}): its box does not "
                           "contain its points", file)

"""The stored layout of the KD-tree under ``/index`` and its load-time verification.

The tree is balanced and stored in heap order (docs/artefact-format.md, ``/index``): node
``i`` has children ``2i+1`` and ``2i+2``; all leaves are at depth ``D``, the smallest depth
with ``ceil(N / 2**D) <= leaf_size``; leaf ``j`` is node ``2**D - 1 + j``; every node owns a
contiguous slice of leaf-order positions. The checks below are O(N d) and never rebuild.

Stored arrays (``/index/<name>``; n_nodes = 2**(D+1) - 1, L = n_leaves = 2**D, d = dim):

===========  ============  =======  ===========================================================
name         shape         dtype    meaning
===========  ============  =======  ===========================================================
perm         (N,)          int64    leaf-order position -> original index in P (a permutation)
node_start   (n_nodes,)    int64    first leaf-order position of the node
node_stop    (n_nodes,)    int64    one past its last position (leaves: 1 <= size <= leaf_size)
node_lo      (n_nodes, d)  float64  lower corner of the node's bounding box [rad]
node_hi      (n_nodes, d)  float64  upper corner; every point of the node lies in [lo, hi]
split_dim    (n_nodes,)    int32    split dimension of an internal node; -1 for leaves
split_value  (n_nodes,)    float64  internal: left points <= value <= right points on
                                    split_dim (the first right point's coordinate); leaves 0.0
leaf_center  (L, d)        float64  OPTIONAL: centre of a small ball around each leaf's points
                                    (approx. minimum enclosing ball), inside the leaf's box;
                                    without it the box centres are used (slower queries) [rad]
===========  ============  =======  ===========================================================

Attributes: ``kind`` = "hexstab-kdtree-v1", ``leaf_size``, ``n_points`` (N), ``dim`` (d),
``depth`` (D), ``n_nodes``, ``n_leaves`` (integers). N is at most 2**24. Readers ignore arrays
they do not know (room for minor additions).

Load-time verification (:meth:`KDIndex.from_arrays`, O(N d), no rebuild): attributes against
the points; presence, dtype (any byte order) and shape of every array; ``perm`` a permutation;
leaf ranges contiguous, covering [0, N), sizes in [1, leaf_size]; every internal range the
union of its children's; bounds finite, lo <= hi, parents' boxes containing their children's,
split planes between the children's boxes; every point inside its leaf's box (exactly, in
float64); leaf centres finite and inside their boxes. Balance and the choice of split
dimension are build properties, not needed for exact queries, and not checked.

"""

from __future__ import annotations

from typing import Any

import numpy as np

from hexrun.errors import IndexCorruptError

KIND = "hexstab-kdtree-v1"
"""The one tree kind this hexrun reads and writes."""
MAX_POINTS = 2**24
"""Most points an index holds (original indices are carried exactly as float32)."""
_F64 = np.dtype(np.float64)

# name -> (dtype, shape as a function of (N, n_nodes, n_leaves, d)); all required but
# leaf_center (files written before it existed use the leaves' box centres)
OPTIONAL = frozenset({"leaf_center"})
LAYOUT: dict[str, tuple[type, Any]] = {
    "perm": (np.int64, lambda n, nn, nl, d: (n,)),
    "node_start": (np.int64, lambda n, nn, nl, d: (nn,)),
    "node_stop": (np.int64, lambda n, nn, nl, d: (nn,)),
    "node_lo": (np.float64, lambda n, nn, nl, d: (nn, d)),
    "node_hi": (np.float64, lambda n, nn, nl, d: (nn, d)),
    "split_dim": (np.int32, lambda n, nn, nl, d: (nn,)),
    "split_value": (np.float64, lambda n, nn, nl, d: (nn,)),
    "leaf_center": (np.float64, lambda n, nn, nl, d: (nl, d)),
}


def depth_for(n_points: int, leaf_size: int) -> int:
    """Smallest D with ceil(N / 2**D) <= leaf_size."""
    depth = 0
    while -(-n_points // (1 << depth)) > leaf_size:
        depth += 1
    return depth


def corrupt(name: str, message: str, file: str) -> IndexCorruptError:
    """The error for array ``name`` of ``/index`` ("" for the group's attributes)."""
    return IndexCorruptError(message, file=file, hdf5_path=f"/index/{name}" if name else "/index")


def as_int(attrs: dict, key: str, file: str) -> int:
    value = attrs.get(key)
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise corrupt("", f"attribute '{key}' must be an integer; got {value!r}", file)
    return int(value)


def check_attrs(points: np.ndarray, attrs: dict, file: str) -> tuple[int, int]:
    """Kind, counts and depth; returns (leaf_size, depth)."""
    kind = attrs.get("kind")
    if isinstance(kind, bytes):
        kind = kind.decode("utf-8", "replace")
    if kind != KIND:
        raise corrupt("", f"attribute 'kind' is {kind!r}; this hexrun reads {KIND!r}",
                       file)
    leaf_size = as_int(attrs, "leaf_size", file)
    n_points = as_int(attrs, "n_points", file)
    dim = as_int(attrs, "dim", file)
    depth = as_int(attrs, "depth", file)
    if not isinstance(points, np.ndarray) or points.dtype.newbyteorder("=") != _F64 \
            or points.ndim != 2:
        raise IndexCorruptError("points must be a 2-D float64 array", file=file,
                                hdf5_path="/forest/points")
    if points.shape != (n_points, dim) or not 1 <= n_points <= MAX_POINTS or dim < 1:
        raise corrupt("", f"attributes n_points={n_points}, dim={dim} do not match the "
                       f"points, shape {points.shape} (at most {MAX_POINTS} points)", file)
    if leaf_size < 2 or depth != depth_for(n_points, leaf_size):
        raise corrupt("", f"attribute depth={depth} is not the depth of a tree of "
                       f"{n_points} points with leaf_size={leaf_size} (>= 2)", file)
    for key, want in (("n_nodes", (2 << depth) - 1), ("n_leaves", 1 << depth)):
        if key in attrs and as_int(attrs, key, file) != want:
            raise corrupt("", f"attribute {key}={attrs[key]!r}; expected {want}", file)
    return leaf_size, depth


def check_arrays(arrays: dict[str, np.ndarray], n: int, depth: int, d: int,
                  file: str) -> dict[str, np.ndarray]:
    """Presence, dtype and shape of every stored array (native byte order on return)."""
    sizes = (n, (2 << depth) - 1, 1 << depth, d)
    out = {}
    for name, (dtype, shape_of) in LAYOUT.items():
        if name not in arrays:
            if name in OPTIONAL:
                continue
            raise corrupt(name, f"missing; /index must hold {sorted(set(LAYOUT) - OPTIONAL)}",
                           file)
        arr = arrays[name]
        want = np.dtype(dtype)
        if not isinstance(arr, np.ndarray):
            raise corrupt(name, f"must be a numpy array (read the dataset with ds[()]); got "
                           f"{type(arr).__name__}", file)
        if arr.dtype.newbyteorder("=") != want:
            raise corrupt(name, f"dtype {arr.dtype}; expected {want}", file)
        shape = shape_of(*sizes)
        if arr.shape != shape:
            raise corrupt(name, f"shape {arr.shape}; expected {shape}", file)
        out[name] = np.ascontiguousarray(arr, dtype=want)
    return out


def first_index(bad: np.ndarray) -> int:
    return int(np.flatnonzero(bad)[0])


def check_structure(a: dict[str, np.ndarray], n: int, leaf_size: int, depth: int, d: int,
                     file: str) -> None:
    """Permutation, node ranges, finite nested boxes, split planes, leaf centres."""
    perm = a["perm"]
    if perm.min() < 0 or perm.max() >= n:
        raise corrupt("perm", f"values must lie in [0, {n}); found "
                       f"[{perm.min()}, {perm.max()}]", file)
    counts = np.bincount(perm, minlength=n)
    if counts.max() != 1:
        raise corrupt("perm", f"not a permutation of range({n}): index "
                       f"{int(np.argmax(counts))} appears {int(counts.max())} times", file)
    start, stop = a["node_start"], a["node_stop"]
    first = (1 << depth) - 1
    ls, le = start[first:], stop[first:]
    if ls[0] != 0:
        raise corrupt("node_start", f"the first leaf starts at {ls[0]}, not 0", file)
    if le[-1] != n:
        raise corrupt("node_stop", f"the last leaf stops at {le[-1]}, not N = {n}", file)
    if (ls[1:] != le[:-1]).any():
        j = first_index(ls[1:] != le[:-1])
        raise corrupt("node_start", f"leaf {j + 1} starts at {ls[j + 1]} but leaf {j} "
                       f"stops at {le[j]} (a gap or an overlap)", file)
    size = le - ls
    if size.min() < 1 or size.max() > leaf_size:
        raise corrupt("node_stop", f"leaf sizes must lie in [1, {leaf_size}]; found "
                       f"[{size.min()}, {size.max()}]", file)
    lo, hi = a["node_lo"], a["node_hi"]
    centre = a.get("leaf_center", lo[first:])
    for name in ("node_lo", "node_hi", "split_value", "leaf_center"):
        if name in a and not np.isfinite(a[name]).all():
            raise corrupt(name, "contains NaN or inf", file)
    if (lo > hi).any():
        raise corrupt("node_lo", f"node {first_index((lo > hi).any(axis=1))} has lo > hi", file)
    outside = (centre < lo[first:]) | (centre > hi[first:])
    if outside.any():
        raise corrupt("leaf_center", f"the centre of leaf {first_index(outside.any(axis=1))} lies "
                       "outside its box", file)
    dim = a["split_dim"]
    if (dim[first:] != -1).any():
        raise corrupt("split_dim", "leaves must have split_dim -1", file)
    if first == 0:
        return
    # heap order: the children of the internal nodes 0..first-1 are 1, 3, 5, ... and 2, 4, ...
    for name, bad in (("node_start", start[:first] != start[1::2]),
                      ("node_stop", stop[:first] != stop[2::2]),
                      ("node_start", start[2::2] != stop[1::2])):
        if bad.any():
            raise corrupt(name, f"node {first_index(bad)}: its range is not the union of its "
                           "children's ranges", file)
    for name, bad in (("node_lo", lo[:first] > np.minimum(lo[1::2], lo[2::2])),
                      ("node_hi", hi[:first] < np.maximum(hi[1::2], hi[2::2]))):
        if bad.any():
            raise corrupt(name, f"node {first_index(bad.any(axis=1))}: its box does not contain "
                           "its children's boxes", file)
    k = dim[:first].astype(np.int64)
    if k.min() < 0 or k.max() >= d:
        raise corrupt("split_dim", f"internal nodes must split a dimension in [0, {d})", file)
    node = np.arange(first)
    value = a["split_value"][:first]
    bad = (hi[2 * node + 1, k] > value) | (lo[2 * node + 2, k] < value)
    if bad.any():
        raise corrupt("split_value", f"node {first_index(bad)}: the split plane does not separate "
                       "its children's boxes", file)


def check_leaf_boxes(pmin: np.ndarray, pmax: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                     file: str) -> None:
    """Every point inside its leaf's box, given each leaf's smallest and largest
    coordinates ``pmin``, ``pmax`` (L, d) [rad]."""
    if not (np.isfinite(pmin).all() and np.isfinite(pmax).all()):
        raise IndexCorruptError("points contain NaN or inf", file=file,
                                hdf5_path="/forest/points")
    first = lo.shape[0] - 1
    for name, bad in (("node_lo", (pmin < lo).any(axis=1)), ("node_hi", (pmax > hi).any(axis=1))):
        if bad.any():
            j = first_index(bad)
            raise corrupt(name, f"leaf {j} (node {first + j}): its box does not contain its "
                           "points", file)

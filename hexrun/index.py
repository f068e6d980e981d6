"""A KD-tree over the point cloud P for the radius queries of Algorithm 1 (samplePointcloud).

Built offline (:meth:`KDIndex.build`), stored as plain numeric arrays under ``/index``
(:meth:`KDIndex.to_arrays`, :meth:`KDIndex.attrs`), used on the robot without rebuilding
(:meth:`KDIndex.from_arrays` verifies it in O(N d)).

Tree: balanced, heap order. Node ``i`` has children ``2i+1`` and ``2i+2``; all leaves are at
depth ``D``, the smallest depth with ``ceil(N / 2**D) <= leaf_size``; leaf ``j`` is node
``2**D - 1 + j``. An internal node sorts its points (stable) along its dimension of largest
extent and gives the first ``ceil(n/2)`` to its left child (a median split), so leaves hold
``floor(N / 2**D)`` or ``ceil(N / 2**D)`` points. Points are numbered in leaf order (position
``j`` is original point ``perm[j]``) and every node owns a contiguous slice of positions.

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

Query (exact): ``p`` matches iff ``np.sum((p - x) ** 2) <= r * r`` in float64, i.e. exactly
``np.sum((P - x) ** 2, axis=1) <= r * r`` for P in C order. At load the leaf balls (radii
recomputed from the points, so no stored centre can make them wrong) become one float32
matrix, and the points, in leaf order, centred on ``mu`` and padded to equal leaf sizes, one
float32 block of rows ``[p - mu, -||p - mu||^2/2, original index]``. A query is then two
matrix-vector products: the ball test of all leaves, then ``v = a.y - ||a||^2/2 >=
(||y||^2 - r^2)/2`` (``a = p - mu``, ``y = x - mu``) for the rows of the surviving leaves.
Rounding is bounded: when a candidate lies within the float32 error band of the sphere, the
candidates are re-checked with the float64 definition, so the answer is exact.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from hexrun.errors import ArtefactValueError, HexstabError, IndexCorruptError

_U32 = 2.0**-24  # unit roundoff of float32
_F64 = np.dtype(np.float64)
_sqrt = math.sqrt
_MAX_POINTS = 2**24  # original indices are carried exactly as float32
_EMPTY = np.zeros(0, dtype=np.int64)
_EMPTY.setflags(write=False)

# name -> (dtype, shape as a function of (N, n_nodes, n_leaves, d)); all required but
# leaf_center (files written before it existed use the leaves' box centres)
_OPTIONAL = frozenset({"leaf_center"})
_LAYOUT: dict[str, tuple[type, Any]] = {
    "perm": (np.int64, lambda n, nn, nl, d: (n,)),
    "node_start": (np.int64, lambda n, nn, nl, d: (nn,)),
    "node_stop": (np.int64, lambda n, nn, nl, d: (nn,)),
    "node_lo": (np.float64, lambda n, nn, nl, d: (nn, d)),
    "node_hi": (np.float64, lambda n, nn, nl, d: (nn, d)),
    "split_dim": (np.int32, lambda n, nn, nl, d: (nn,)),
    "split_value": (np.float64, lambda n, nn, nl, d: (nn,)),
    "leaf_center": (np.float64, lambda n, nn, nl, d: (nl, d)),
}


def _gamma(n: int) -> float:
    """Bound on the relative rounding error of an n-term float32 dot product."""
    return n * _U32 / (1.0 - n * _U32)


def _depth_for(n_points: int, leaf_size: int) -> int:
    """Smallest D with ceil(N / 2**D) <= leaf_size."""
    depth = 0
    while -(-n_points // (1 << depth)) > leaf_size:
        depth += 1
    return depth


def _corrupt(name: str, message: str, file: str) -> IndexCorruptError:
    return IndexCorruptError(message, file=file, hdf5_path=f"/index/{name}" if name else "/index")


class KDIndex:
    """Exact Euclidean radius search over P (N x d, float64) with a stored KD-tree.

    Use :meth:`build` offline and :meth:`from_arrays` at run time. Instances are immutable
    and safe to query from several threads.
    """

    KIND = "hexstab-kdtree-v1"

    def __init__(self, points: np.ndarray, arrays: dict[str, np.ndarray], leaf_size: int,
                 depth: int, *, file: str = "") -> None:
        """Internal: use :meth:`build` or :meth:`from_arrays`. ``arrays`` must have passed
        :func:`_check_structure`; the leaf boxes are checked here against the points."""
        self._points = points  # (N, d) original order, read-only
        self._arrays = arrays
        self._leaf_size = leaf_size
        self._depth = depth
        self._n, d = points.shape
        self._d = d
        with np.errstate(all="ignore"):  # absurd magnitudes just disable the fast path
            rt = _runtime_arrays(points, arrays, depth, file)
        self._rt = rt
        scratch = np.zeros(d + 3, dtype=np.float32)  # query vector [r, y (d), 1, 0]
        scratch[d + 1] = 1.0
        scratch.setflags(write=False)
        self._scratch = scratch
        # error bound of v in query step 2: k0 ||y|| + k1 + k2 ||y||^2 (+ threshold rounding)
        # from the product (gamma_{d+2} (||a|| ||y|| + |h|)), h = -||a||^2/2 (gamma_{d+1})
        # and ||y||^2 (gamma_d); the factor 1.01 covers second-order terms, 1e-42 underflow
        k_err = (1.01 * _gamma(d + 2) * rt.a_max,
                 1.01 * 0.5 * (_gamma(d + 2) + _gamma(d + 1)) * rt.a_max**2 + 1e-42,
                 1.01 * 0.5 * _gamma(d))
        scale = rt.a_max + rt.ball_scale
        fast = math.isfinite(scale) and scale < 1e15
        # everything a query reads, in one attribute
        self._q = (d, rt.mu, rt.balls, rt.block, k_err, 1.01 * _U32 + 1e-15, rt.a_max,
                   rt.ball_scale, 1 + 2 * _gamma(d), fast)

    # ------------------------------------------------------------------ offline build

    @classmethod
    def build(cls, points: np.ndarray, leaf_size: int = 32) -> KDIndex:
        """Build the tree over ``points`` (N x d [rad], finite). Deterministic.

        Raises:
            ArtefactValueError: empty, non-2-D or non-finite points, N > 2**24, or a
                leaf_size that is not an integer >= 2 (with 1, N != 2**D would need empty
                leaves).
        """
        P = np.array(points, dtype=np.float64, order="C")  # a private copy
        if P.ndim != 2 or P.shape[0] < 1 or P.shape[1] < 1 or P.shape[0] > _MAX_POINTS:
            raise ArtefactValueError(f"points must be (N, d) with 1 <= N <= {_MAX_POINTS} and "
                                     f"d >= 1; got shape {P.shape}", hdf5_path="/forest/points")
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
        first = (1 << depth) - 1
        perm = np.arange(n, dtype=np.int64)
        start = np.zeros(n_nodes, dtype=np.int64)
        stop = np.zeros(n_nodes, dtype=np.int64)
        lo = np.zeros((n_nodes, d))
        hi = np.zeros((n_nodes, d))
        split_dim = np.full(n_nodes, -1, dtype=np.int32)
        split_value = np.zeros(n_nodes)
        stop[0] = n
        for i in range(n_nodes):  # heap order: a parent before its children
            s, e = int(start[i]), int(stop[i])
            pts = P[perm[s:e]]
            lo[i], hi[i] = pts.min(axis=0), pts.max(axis=0)
            if i >= first:
                continue
            dim = int(np.argmax(hi[i] - lo[i]))
            perm[s:e] = perm[s:e][np.argsort(pts[:, dim], kind="stable")]
            mid = s + (e - s + 1) // 2
            split_dim[i], split_value[i] = dim, P[perm[mid], dim]
            start[2 * i + 1], stop[2 * i + 1] = s, mid
            start[2 * i + 2], stop[2 * i + 2] = mid, e
        arrays = {"perm": perm, "node_start": start, "node_stop": stop, "node_lo": lo,
                  "node_hi": hi, "split_dim": split_dim, "split_value": split_value,
                  "leaf_center": _leaf_centres(P, perm, start[first:], stop[first:],
                                               lo[first:], hi[first:])}
        for arr in (P, *arrays.values()):
            arr.setflags(write=False)
        return cls(P, arrays, leaf_size, depth)

    # ------------------------------------------------------------------ storage

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The stored arrays (read-only), name -> array, to be written under ``/index/<name>``."""
        return dict(self._arrays)

    def attrs(self) -> dict[str, int | float | str]:
        """The scalar attributes of ``/index``."""
        return {"kind": self.KIND, "leaf_size": self._leaf_size, "n_points": self._n,
                "dim": self._d, "depth": self._depth, "n_nodes": (2 << self._depth) - 1,
                "n_leaves": 1 << self._depth}

    @classmethod
    def from_arrays(cls, points: np.ndarray, arrays: dict[str, np.ndarray], attrs: dict,
                    *, file: str = "") -> KDIndex:
        """The run-time index from stored arrays, verified in O(N d) (no rebuild).

        Args:
            points: P in its original order (N x d, float64), as in ``/forest/points``.
            arrays: the datasets of ``/index`` (see the module docstring). Any byte order.
            attrs: the attributes of ``/index``.
            file: the file name, for messages.

        Raises:
            IndexCorruptError: any inconsistency; ``hdf5_path`` names the array at fault
                (``/index`` for the attributes, ``/forest/points`` for non-finite points).
        """
        leaf_size, depth = _check_attrs(points, attrs, file)
        n, d = points.shape
        checked = _check_arrays(arrays, n, depth, d, file)
        _check_structure(checked, n, leaf_size, depth, d, file)
        for arr in checked.values():
            arr.setflags(write=False)
        points = np.ascontiguousarray(points, dtype=np.float64)  # native, C order (no copy)
        points = points.view()  # the caller must not modify P afterwards
        points.setflags(write=False)
        return cls(points, checked, leaf_size, depth, file=file)

    # ------------------------------------------------------------------ queries

    def query_radius(self, x: np.ndarray, r: float) -> np.ndarray:
        """Indices into P (int64, original order, ascending) of all p with ||p - x||_2 <= r.

        Args:
            x: query configuration (d,) [rad].
            r: radius [rad].

        Returns an empty array for NaN or inf in x and for a negative, NaN or infinite r
        (bad values never raise into the control loop).

        Raises:
            HexstabError: x does not have shape (d,), or r is not a number.
        """
        try:
            hits, final = self._hits(x, r)
        except (FloatingPointError, RuntimeWarning):  # a caller's np.errstate or -W error
            return self._brute(np.asarray(x, dtype=np.float64), float(r))
        if final:
            return hits
        hits = hits.astype(np.int64)
        hits.sort()
        return hits

    def count_radius(self, x: np.ndarray, r: float) -> int:
        """Number of p in P with ||p - x||_2 <= r (0 for bad values, as :meth:`query_radius`)."""
        try:
            return int(self._hits(x, r)[0].size)
        except (FloatingPointError, RuntimeWarning):  # a caller's np.errstate or -W error
            return int(self._brute(np.asarray(x, dtype=np.float64), float(r)).size)

    def _hits(self, x: np.ndarray, r: float) -> tuple[np.ndarray, bool]:
        """The matching original indices, and whether they are final (sorted int64) rather
        than the fast path's unsorted float32 (exact below 2**24)."""
        d, mu, balls, block, k_err, k_e1, a_max, ball_scale, k_norm, fast = self._q
        try:
            if type(x) is not np.ndarray or x.dtype is not _F64:
                x = np.asarray(x, dtype=np.float64)
            r = float(r)
        except (TypeError, ValueError) as exc:
            raise HexstabError(f"query needs an array of shape ({d},) and a number r: "
                               f"{exc}") from exc
        if x.shape != (d,):
            raise HexstabError(f"query point must have shape ({d},); got {x.shape}")
        if not 0.0 <= r < math.inf:
            return _EMPTY, True
        dx = x - mu
        try:  # ||y||^2 up to 2.02 u32 ||y||^2, within the bound below
            yy = float(np.dot(dx, dx))
        except (RuntimeWarning, FloatingPointError):  # overflow under -W error or errstate
            yy = math.inf
        if not (yy < 1e30 and r < 1e15 and fast):  # NaN, inf or absurd magnitudes
            return self._brute(x, r), True
        u = self._scratch.copy()  # [r, y, 1, 0] float32, y = fl32(x - mu)
        u[1:d + 1] = dx
        u[0] = r
        half = 0.5 * (yy - r * r)
        b = _sqrt(yy) * k_norm  # >= ||y||
        # 1. ball test of every leaf; it only prunes, so the margin is generous (>= 3x)
        margin = 1e-5 * (1.0 + (b + ball_scale + r) ** 2)
        leaves = (np.dot(u[:d + 2], balls) >= half - margin).nonzero()[0]
        # 2. the points of those leaves: v = a.y - ||a||^2/2 = (||y||^2 - ||a - y||^2)/2
        rows = block.take(leaves, axis=0).reshape(-1, d + 2)  # (k*m, d+2)
        v = np.dot(rows, u[1:])
        # |v - exact| <= err (float32 rounding, see __init__); a and y are off by <= e1 [rad]
        err = k_err[0] * b + k_err[1] + k_err[2] * yy + 2.02 * _U32 * (abs(half) + r * r)
        e1 = k_e1 * (a_max + b) + 1e-15 * r + 1e-44  # (+ float32 underflow)
        r_out = r * (1 + 1e-14) + e1  # beyond r_out: certainly outside
        near = v >= 0.5 * (yy - r_out * r_out) - err
        found = rows[:, d + 1][near]  # original indices, float32 (exact below 2**24)
        if found.size == 0:
            return _EMPTY, True
        r_in = r * (1 - 1e-14) - e1  # within r_in: certainly inside
        if r_in > 0.0 and float(np.minimum.reduce(v[near])) >= 0.5 * (yy - r_in * r_in) + err:
            return found, False
        index = found.astype(np.int64)  # some rows lie in the band: apply the definition
        keep = np.sum((self._points[index] - x) ** 2, axis=1) <= r * r
        return np.sort(index[keep]), True

    def _brute(self, x: np.ndarray, r: float) -> np.ndarray:
        """The definition, by a linear scan (only for absurd magnitudes)."""
        if not (np.isfinite(x).all() and 0.0 <= r < math.inf):
            return _EMPTY
        with np.errstate(all="ignore"):  # overflow to inf is the defined answer here
            return np.flatnonzero(np.sum((self._points - x) ** 2, axis=1) <= r * r)

    # ------------------------------------------------------------------ diagnostics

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
            want = self._brute(x, r)  # the definition, by a linear scan
            got = self.query_radius(x, r)
            if got.dtype != np.int64:
                problems.append(f"query {i}: result dtype {got.dtype}, expected int64")
            if not np.array_equal(got, want):
                missing = np.setdiff1d(want, got)[:5].tolist()
                extra = np.setdiff1d(got, want)[:5].tolist()
                problems.append(f"query {i}: {got.size} found, {want.size} expected; missing "
                                f"{missing}, extra {extra} (at most five shown)")
            count = self.count_radius(x, r)
            if count != want.size:
                problems.append(f"query {i}: count_radius {count}, expected {want.size}")
        return problems

    def stats(self) -> dict[str, Any]:
        """Shape of the tree, for ``hexcache inspect``."""
        size, radius = self._rt.leaf_count, self._rt.radius
        return {"kind": self.KIND, "n_points": self._n, "dim": self._d,
                "leaf_size": self._leaf_size, "depth": self._depth,
                "n_nodes": (2 << self._depth) - 1, "n_leaves": int(size.size),
                "leaf_points_min": int(size.min()), "leaf_points_mean": float(size.mean()),
                "leaf_points_max": int(size.max()),
                "leaf_radius_min": float(radius.min()), "leaf_radius_mean": float(radius.mean()),
                "leaf_radius_max": float(radius.max()),
                "stored_bytes": int(sum(a.nbytes for a in self._arrays.values())),
                "runtime_bytes": int(self._rt.block.nbytes + self._rt.balls.nbytes)}


class _Runtime(NamedTuple):
    """Arrays derived at load for the query (not stored)."""

    mu: np.ndarray  # (d,) centre of the cloud (of the root box) [rad]
    balls: np.ndarray  # (d+2, L) float32 rows [R, c - mu, -(||c - mu||^2 - R^2)/2] per leaf
    block: np.ndarray  # (L, m, d+2) float32 rows [p - mu, -||p - mu||^2/2, original index]
    a_max: float  # >= max ||p - mu|| as stored [rad]
    ball_scale: float  # >= max ||c - mu|| + max R [rad]
    radius: np.ndarray  # (L,) float64 R >= distance of the leaf's points from its centre
    leaf_count: np.ndarray  # (L,) int64 points per leaf


def _runtime_arrays(points: np.ndarray, arrays: dict[str, np.ndarray], depth: int,
                    file: str) -> _Runtime:
    """Leaf balls and the padded float32 point block; checks the leaf boxes on the way."""
    d = points.shape[1]
    first = (1 << depth) - 1
    start = arrays["node_start"][first:]  # (L,)
    size = arrays["node_stop"][first:] - start  # (L,)
    m, n_leaves = int(size.max()), int(size.size)
    slot = np.arange(m, dtype=np.int64)
    valid = slot < size[:, None]  # (L, m)
    index = arrays["perm"][start[:, None] + np.where(valid, slot, 0)]  # (L, m)
    # slot-major (m, L, d) so that reductions and the centring run over long rows; padding
    # slots repeat the leaf's first point
    pts = np.take(points, np.ascontiguousarray(index.T), axis=0)
    _check_leaf_boxes(pts, arrays["node_lo"][first:], arrays["node_hi"][first:], file)
    mu = 0.5 * (arrays["node_lo"][0] + arrays["node_hi"][0])
    flat = pts.reshape(m, n_leaves * d)
    np.subtract(flat, np.tile(mu, n_leaves), out=flat)  # centred, still float64
    block = np.empty((n_leaves, m, d + 2), dtype=np.float32)
    block[..., :d] = pts.transpose(1, 0, 2)  # one rounding of p - mu to float32
    del pts, flat
    a = block[..., :d]
    sq = np.einsum("lmd,lmd->lm", a, a)  # (L, m) ||a||^2, error <= gamma_d ||a||^2
    np.multiply(sq, -0.5, out=block[..., d])
    block[..., d + 1] = index
    if not valid.all():
        pad = ~valid
        np.copyto(block[..., d], -np.inf, where=pad)  # padding never matches a query
        np.copyto(block[..., d + 1], -1.0, where=pad)
    if "leaf_center" in arrays:
        centre = arrays["leaf_center"]
    else:  # an index written before leaf_center existed: the box centres (wider balls)
        centre = 0.5 * (arrays["node_lo"][first:] + arrays["node_hi"][first:])
    c = (centre - mu).astype(np.float32)  # (L, d)
    cc = np.einsum("ld,ld->l", c, c)  # (L,)
    a_max = math.sqrt(float(sq.max()) * (1 + 2 * _gamma(d)))
    c_max = math.sqrt(float(cc.max()) * (1 + 2 * _gamma(d)))
    far2 = np.einsum("lmd,ld->lm", a, c)  # (L, m), then max ||a - c||^2 per leaf
    far2 *= -2.0
    far2 += sq
    far2 = far2.max(axis=1) + cc  # (L,)
    # true radius <= computed + the float32 rounding (and underflow) of the expansion and of
    # a and c
    ac = a_max + c_max
    radius = (np.sqrt(np.maximum(far2.astype(np.float64), 0.0) + 4 * _gamma(d + 2) * ac**2
                      + 1e-43) + 2.02 * _U32 * ac) * (1 + 1e-6) + 1e-30
    balls = np.empty((d + 2, n_leaves), dtype=np.float32)
    balls[0] = radius
    balls[1:d + 1] = c.T
    balls[d + 1] = -0.5 * (cc.astype(np.float64) - radius**2)
    for arr in (mu, balls, block, radius, size):
        arr.setflags(write=False)
    return _Runtime(mu, balls, block, a_max, c_max + float(radius.max()), radius, size)


def _leaf_centres(P: np.ndarray, perm: np.ndarray, start: np.ndarray, stop: np.ndarray,
                  lo: np.ndarray, hi: np.ndarray, iterations: int = 64) -> np.ndarray:
    """Approximate minimum enclosing ball centres (L, d): Badoiu-Clarkson steps towards the
    farthest point, all leaves at once, from the box centres. Deterministic."""
    size = stop - start
    slot = np.arange(int(size.max()))
    pts = P[perm[start[:, None] + np.minimum(slot, size[:, None] - 1)]]  # (L, m, d)
    centre = 0.5 * (lo + hi)
    rows = np.arange(len(size))
    with np.errstate(all="ignore"):  # absurd magnitudes: any centre is still valid
        for k in range(1, iterations + 1):
            far = np.argmax(np.sum((pts - centre[:, None, :]) ** 2, axis=2), axis=1)  # (L,)
            centre = centre + (pts[rows, far] - centre) / (k + 1)
    return np.clip(centre, lo, hi)  # already inside in exact arithmetic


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
    if not isinstance(points, np.ndarray) or points.dtype.newbyteorder("=") != _F64 \
            or points.ndim != 2:
        raise IndexCorruptError("points must be a 2-D float64 array", file=file,
                                hdf5_path="/forest/points")
    if points.shape != (n_points, dim) or not 1 <= n_points <= _MAX_POINTS or dim < 1:
        raise _corrupt("", f"attributes n_points={n_points}, dim={dim} do not match the "
                       f"points, shape {points.shape} (at most {_MAX_POINTS} points)", file)
    if leaf_size < 2 or depth != _depth_for(n_points, leaf_size):
        raise _corrupt("", f"attribute depth={depth} is not the depth of a tree of "
                       f"{n_points} points with leaf_size={leaf_size} (>= 2)", file)
    for key, want in (("n_nodes", (2 << depth) - 1), ("n_leaves", 1 << depth)):
        if key in attrs and _as_int(attrs, key, file) != want:
            raise _corrupt("", f"attribute {key}={attrs[key]!r}; expected {want}", file)
    return leaf_size, depth


def _check_arrays(arrays: dict[str, np.ndarray], n: int, depth: int, d: int,
                  file: str) -> dict[str, np.ndarray]:
    """Presence, dtype and shape of every stored array (native byte order on return)."""
    sizes = (n, (2 << depth) - 1, 1 << depth, d)
    out = {}
    for name, (dtype, shape_of) in _LAYOUT.items():
        if name not in arrays:
            if name in _OPTIONAL:
                continue
            raise _corrupt(name, f"missing; /index must hold {sorted(set(_LAYOUT) - _OPTIONAL)}",
                           file)
        arr = arrays[name]
        want = np.dtype(dtype)
        if not isinstance(arr, np.ndarray):
            raise _corrupt(name, f"must be a numpy array (read the dataset with ds[()]); got "
                           f"{type(arr).__name__}", file)
        if arr.dtype.newbyteorder("=") != want:
            raise _corrupt(name, f"dtype {arr.dtype}; expected {want}", file)
        shape = shape_of(*sizes)
        if arr.shape != shape:
            raise _corrupt(name, f"shape {arr.shape}; expected {shape}", file)
        out[name] = np.ascontiguousarray(arr, dtype=want)
    return out


def _first(bad: np.ndarray) -> int:
    return int(np.flatnonzero(bad)[0])


def _check_structure(a: dict[str, np.ndarray], n: int, leaf_size: int, depth: int, d: int,
                     file: str) -> None:
    """Permutation, node ranges, finite nested boxes, split planes, leaf centres."""
    perm = a["perm"]
    if perm.min() < 0 or perm.max() >= n:
        raise _corrupt("perm", f"values must lie in [0, {n}); found "
                       f"[{perm.min()}, {perm.max()}]", file)
    counts = np.bincount(perm, minlength=n)
    if counts.max() != 1:
        raise _corrupt("perm", f"not a permutation of range({n}): index "
                       f"{int(np.argmax(counts))} appears {int(counts.max())} times", file)
    start, stop = a["node_start"], a["node_stop"]
    first = (1 << depth) - 1
    ls, le = start[first:], stop[first:]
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
    centre = a.get("leaf_center", lo[first:])
    for name in ("node_lo", "node_hi", "split_value", "leaf_center"):
        if name in a and not np.isfinite(a[name]).all():
            raise _corrupt(name, "contains NaN or inf", file)
    if (lo > hi).any():
        raise _corrupt("node_lo", f"node {_first((lo > hi).any(axis=1))} has lo > hi", file)
    outside = (centre < lo[first:]) | (centre > hi[first:])
    if outside.any():
        raise _corrupt("leaf_center", f"the centre of leaf {_first(outside.any(axis=1))} lies "
                       "outside its box", file)
    dim = a["split_dim"]
    if (dim[first:] != -1).any():
        raise _corrupt("split_dim", "leaves must have split_dim -1", file)
    if first == 0:
        return
    # heap order: the children of the internal nodes 0..first-1 are 1, 3, 5, ... and 2, 4, ...
    for name, bad in (("node_start", start[:first] != start[1::2]),
                      ("node_stop", stop[:first] != stop[2::2]),
                      ("node_start", start[2::2] != stop[1::2])):
        if bad.any():
            raise _corrupt(name, f"node {_first(bad)}: its range is not the union of its "
                           "children's ranges", file)
    for name, bad in (("node_lo", lo[:first] > np.minimum(lo[1::2], lo[2::2])),
                      ("node_hi", hi[:first] < np.maximum(hi[1::2], hi[2::2]))):
        if bad.any():
            raise _corrupt(name, f"node {_first(bad.any(axis=1))}: its box does not contain "
                           "its children's boxes", file)
    k = dim[:first].astype(np.int64)
    if k.min() < 0 or k.max() >= d:
        raise _corrupt("split_dim", f"internal nodes must split a dimension in [0, {d})", file)
    node = np.arange(first)
    value = a["split_value"][:first]
    bad = (hi[2 * node + 1, k] > value) | (lo[2 * node + 2, k] < value)
    if bad.any():
        raise _corrupt("split_value", f"node {_first(bad)}: the split plane does not separate "
                       "its children's boxes", file)


def _check_leaf_boxes(pts: np.ndarray, lo: np.ndarray, hi: np.ndarray, file: str) -> None:
    """Every point inside its leaf's box; ``pts`` (m, L, d) pads with real points."""
    pmin = pts.min(axis=0)  # (L, d)
    pmax = pts.max(axis=0)
    if not (np.isfinite(pmin).all() and np.isfinite(pmax).all()):
        raise IndexCorruptError("points contain NaN or inf", file=file,
                                hdf5_path="/forest/points")
    first = lo.shape[0] - 1
    for name, bad in (("node_lo", (pmin < lo).any(axis=1)), ("node_hi", (pmax > hi).any(axis=1))):
        if bad.any():
            j = _first(bad)
            raise _corrupt(name, f"leaf {j} (node {first + j}): its box does not contain its "
                           "points", file)

"""Exact radius queries over P with the stored KD-tree: a float32 fast path, checked.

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
from typing import NamedTuple

import numpy as np

from hexrun.errors import HexstabError, IndexCorruptError
from hexrun.index.layout import check_leaf_boxes

_U32 = 2.0**-24  # unit roundoff of float32
_LOAD_CHUNK = 512  # leaves per step when the query block is made at load (a cached buffer)
_F64 = np.dtype(np.float64)
_sqrt = math.sqrt
EMPTY = np.zeros(0, dtype=np.int64)
EMPTY.setflags(write=False)


def _gamma(n: int) -> float:
    """Bound on the relative rounding error of an n-term float32 dot product."""
    return n * _U32 / (1.0 - n * _U32)


class RadiusSearch:
    """The run-time query engine of one index (immutable but for the cache :meth:`region`
    fills; safe from several threads).

    Args:
        points: (N, d) P in original order, float64, read-only [rad].
        arrays: the verified stored arrays (:mod:`hexrun.index.layout`).
        depth: the tree's depth D.
        file: the file name, for messages.
    """

    def __init__(self, points: np.ndarray, arrays: dict[str, np.ndarray], depth: int,
                 file: str = "") -> None:
        self._points = points
        d = points.shape[1]
        with np.errstate(all="ignore"):  # absurd magnitudes just disable the fast path
            rt = runtime_arrays(points, arrays, depth, file)
        self.rt = rt
        self._centres: np.ndarray | None = None  # for region(), made on first use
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

    def region(self, centre: np.ndarray, reach: float) -> Region:
        """The leaves whose balls meet the ball of radius ``reach`` [rad] around ``centre``
        (d,) [rad]: every point of P within ``reach`` of ``centre`` lies in one of them."""
        rt = self.rt
        if self._centres is None:  # the leaves' centres - mu, float64, made once (L, d)
            self._centres = np.ascontiguousarray(rt.balls[1:-1].T, dtype=np.float64)
        c = np.asarray(centre, dtype=np.float64) - rt.mu
        diff = self._centres - c
        dist = np.sqrt(np.einsum("ld,ld->l", diff, diff))
        slack = 1e-9 * (1.0 + reach + float(np.sqrt(c @ c)) + rt.ball_scale)  # rounding
        leaves = np.flatnonzero(dist <= reach + rt.radius + slack)
        return Region(leaves, np.ascontiguousarray(rt.balls[:, leaves]), rt.leaf_count[leaves])

    def hits(self, x: np.ndarray, r: float, region: Region | None = None
             ) -> tuple[np.ndarray, bool]:
        """The matching original indices, and whether they are final (sorted int64) rather
        than the fast path's unsorted float32 (exact below 2**24). With ``region``, only
        its leaves are searched (exact when the r-ball of x lies inside the region's)."""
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
            return EMPTY, True
        dx = x - mu
        try:  # ||y||^2 up to 2.02 u32 ||y||^2, within the bound below
            yy = float(np.dot(dx, dx))
        except (RuntimeWarning, FloatingPointError):  # overflow under -W error or errstate
            yy = math.inf
        if not (yy < 1e30 and r < 1e15 and fast):  # NaN, inf or absurd magnitudes
            return self.brute(x, r), True
        u = self._scratch.copy()  # [r, y, 1, 0] float32, y = fl32(x - mu)
        u[1:d + 1] = dx
        u[0] = r
        half = 0.5 * (yy - r * r)
        b = _sqrt(yy) * k_norm  # >= ||y||
        # 1. ball test of every leaf; it only prunes, so the margin is generous (>= 3x)
        margin = 1e-5 * (1.0 + (b + ball_scale + r) ** 2)
        if region is None:
            leaves = (np.dot(u[:d + 2], balls) >= half - margin).nonzero()[0]
        else:
            leaves = region.leaves[(np.dot(u[:d + 2], region.balls) >= half - margin)]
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
            return EMPTY, True
        r_in = r * (1 - 1e-14) - e1  # within r_in: certainly inside
        if r_in > 0.0 and float(np.minimum.reduce(v[near])) >= 0.5 * (yy - r_in * r_in) + err:
            return found, False
        index = found.astype(np.int64)  # some rows lie in the band: apply the definition
        keep = np.sum((self._points[index] - x) ** 2, axis=1) <= r * r
        return np.sort(index[keep]), True

    def brute(self, x: np.ndarray, r: float) -> np.ndarray:
        """The definition, by a linear scan (only for absurd magnitudes)."""
        if not (np.isfinite(x).all() and 0.0 <= r < math.inf):
            return EMPTY
        with np.errstate(all="ignore"):  # overflow to inf is the defined answer here
            return np.flatnonzero(np.sum((self._points - x) ** 2, axis=1) <= r * r)


class Region(NamedTuple):
    """A subset of the leaves (:meth:`RadiusSearch.region`)."""

    leaves: np.ndarray  # (k,) int64 leaf numbers, ascending
    balls: np.ndarray  # (d+2, k) float32 their columns of Runtime.balls
    counts: np.ndarray  # (k,) int64 points in each of them

    @property
    def n_points(self) -> int:
        """Points in the region's leaves."""
        return int(self.counts.sum())

    def subset(self, keep: np.ndarray) -> Region:
        """The region of the leaves at positions ``keep`` (ascending) of this one."""
        return Region(self.leaves[keep], np.ascontiguousarray(self.balls[:, keep]),
                      self.counts[keep])


class Runtime(NamedTuple):
    """Arrays derived at load for the query (not stored)."""

    mu: np.ndarray  # (d,) centre of the cloud (of the root box) [rad]
    balls: np.ndarray  # (d+2, L) float32 rows [R, c - mu, -(||c - mu||^2 - R^2)/2] per leaf
    block: np.ndarray  # (L, m, d+2) float32 rows [p - mu, -||p - mu||^2/2, original index]
    a_max: float  # >= max ||p - mu|| as stored [rad]
    ball_scale: float  # >= max ||c - mu|| + max R [rad]
    radius: np.ndarray  # (L,) float64 R >= distance of the leaf's points from its centre
    leaf_count: np.ndarray  # (L,) int64 points per leaf


def runtime_arrays(points: np.ndarray, arrays: dict[str, np.ndarray], depth: int,
                   file: str) -> Runtime:
    """Leaf balls and the padded float32 point block; checks the leaf boxes on the way."""
    d = points.shape[1]
    first = (1 << depth) - 1
    start = arrays["node_start"][first:]  # (L,)
    size = arrays["node_stop"][first:] - start  # (L,)
    m, n_leaves = int(size.max()), int(size.size)
    slot = np.arange(m, dtype=np.int64)
    valid = slot < size[:, None]  # (L, m)
    index = arrays["perm"][start[:, None] + np.where(valid, slot, 0)]  # (L, m)
    # padding slots repeat the leaf's first point; leaves in chunks through one small
    # float64 buffer, so that no float64 copy of the whole cloud is ever made (``index``
    # holds only checked positions of P: perm is a permutation)
    mu = 0.5 * (arrays["node_lo"][0] + arrays["node_hi"][0])
    block = np.empty((n_leaves, m, d + 2), dtype=np.float32)
    lo, hi = arrays["node_lo"][first:, None, :], arrays["node_hi"][first:, None, :]
    inside = True  # every point in its leaf's box (a NaN is in none)
    buffer = np.empty((min(_LOAD_CHUNK, n_leaves), m, d))
    for s in range(0, n_leaves, _LOAD_CHUNK):
        e = min(s + _LOAD_CHUNK, n_leaves)
        pts = buffer[:e - s]  # (k, m, d) float64
        np.take(points, index[s:e], axis=0, out=pts, mode="clip")  # unbuffered
        inside = inside and bool((pts >= lo[s:e]).all()) and bool((pts <= hi[s:e]).all())
        np.subtract(pts, mu, out=pts)
        block[s:e, :, :d] = pts  # one rounding of p - mu to float32
    if not inside:  # say which leaf and why
        pts = np.take(points, index, axis=0)
        check_leaf_boxes(pts.min(axis=1), pts.max(axis=1), lo[:, 0], hi[:, 0], file)
        raise IndexCorruptError("a point lies outside its leaf's box", file=file,
                                hdf5_path="/index/node_lo")  # not reached: the check says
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
    return Runtime(mu, balls, block, a_max, c_max + float(radius.max()), radius, size)



"""The KD-tree over the point cloud P for the radius queries of Algorithm 1 (samplePointcloud).

:class:`KDIndex` is built offline (:meth:`KDIndex.build`, :mod:`hexrun.index.build`), stored
as plain numeric arrays under ``/index`` (:meth:`KDIndex.to_arrays`, :meth:`KDIndex.attrs`;
layout and checks in :mod:`hexrun.index.layout`) and used on the robot without rebuilding
(:meth:`KDIndex.from_arrays` verifies it in O(N d); queries in :mod:`hexrun.index.search`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hexrun.errors import HexstabError
from hexrun.index.build import build_arrays
from hexrun.index.layout import KIND, check_arrays, check_attrs, check_structure
from hexrun.index.search import RadiusSearch, Region


class KDIndex:
    """Exact Euclidean radius search over P (N x d, float64) with a stored KD-tree.

    Use :meth:`build` offline and :meth:`from_arrays` at run time. Instances are immutable
    and safe to query from several threads.
    """

    KIND = KIND

    def __init__(self, points: np.ndarray, arrays: dict[str, np.ndarray], leaf_size: int,
                 depth: int, *, file: str = "", keep_stored: bool = True) -> None:
        """Internal: use :meth:`build` or :meth:`from_arrays`. ``arrays`` must have passed
        :func:`~hexrun.index.layout.check_structure`; the leaf boxes are checked here against
        the points. ``keep_stored`` False drops ``arrays`` once the query's own arrays are
        made (the robot's load: no query reads them)."""
        self._points = points  # (N, d) original order, read-only
        self._stored_bytes = int(sum(a.nbytes for a in arrays.values()))
        self._leaf_size = leaf_size
        self._depth = depth
        self._n, self._d = points.shape
        self._search = RadiusSearch(points, arrays, depth, file)
        self._hits = self._search.hits
        self._brute = self._search.brute
        self._arrays: dict[str, np.ndarray] | None = arrays if keep_stored else None

    # ------------------------------------------------------------------ offline build

    @classmethod
    def build(cls, points: np.ndarray, leaf_size: int = 32) -> KDIndex:
        """Build the tree over ``points`` (N x d [rad], finite). Deterministic.

        Raises:
            ArtefactValueError: empty, non-2-D or non-finite points, N > 2**24, or a
                leaf_size that is not an integer >= 2 (with 1, N != 2**D would need empty
                leaves).
        """
        return cls(*build_arrays(points, leaf_size))

    # ------------------------------------------------------------------ storage

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The stored arrays (read-only), name -> array, to be written under ``/index/<name>``.

        Raises:
            HexstabError: the index was made without them (``keep_stored=False``).
        """
        if self._arrays is None:
            raise HexstabError("this index holds only what its queries read (the robot's "
                               "load, load(..., forest=False)): load the artefact in full "
                               "for its stored arrays")
        return dict(self._arrays)

    def attrs(self) -> dict[str, int | float | str]:
        """The scalar attributes of ``/index``."""
        return {"kind": self.KIND, "leaf_size": self._leaf_size, "n_points": self._n,
                "dim": self._d, "depth": self._depth, "n_nodes": (2 << self._depth) - 1,
                "n_leaves": 1 << self._depth}

    @classmethod
    def from_arrays(cls, points: np.ndarray, arrays: dict[str, np.ndarray], attrs: dict,
                    *, file: str = "", keep_stored: bool = True) -> KDIndex:
        """The run-time index from stored arrays, verified in O(N d) (no rebuild).

        Args:
            points: P in its original order (N x d, float64), as in ``/forest/points``.
            arrays: the datasets of ``/index`` (see the module docstring). Any byte order.
            attrs: the attributes of ``/index``.
            file: the file name, for messages.
            keep_stored: keep ``arrays`` for :meth:`to_arrays`; False (the robot's load)
                holds only what the queries read: the float32 block and the leaf balls.

        Raises:
            IndexCorruptError: any inconsistency; ``hdf5_path`` names the array at fault
                (``/index`` for the attributes, ``/forest/points`` for non-finite points).
        """
        leaf_size, depth = check_attrs(points, attrs, file)
        n, d = points.shape
        checked = check_arrays(arrays, n, depth, d, file)
        check_structure(checked, n, leaf_size, depth, d, file)
        for arr in checked.values():
            arr.setflags(write=False)
        points = np.ascontiguousarray(points, dtype=np.float64)  # native, C order (no copy)
        points = points.view()  # the caller must not modify P afterwards
        points.setflags(write=False)
        return cls(points, checked, leaf_size, depth, file=file, keep_stored=keep_stored)

    # ------------------------------------------------------------------ queries

    def region(self, centre: np.ndarray, reach: float) -> Region:
        """The leaves that hold every point of P within ``reach`` [rad] of ``centre`` (d,)
        [rad], for :meth:`query_radius` around points near ``centre``."""
        return self._search.region(centre, reach)

    def query_radius(self, x: np.ndarray, r: float, region: Region | None = None
                     ) -> np.ndarray:
        """Indices into P (int64, original order, ascending) of all p with ||p - x||_2 <= r.

        Args:
            x: query configuration (d,) [rad].
            r: radius [rad].
            region: search only these leaves (:meth:`region`); the answer is the same when
                the ball of radius r around x lies inside the region's ball.

        Returns an empty array for NaN or inf in x and for a negative, NaN or infinite r
        (bad values never raise into the control loop).

        Raises:
            HexstabError: x does not have shape (d,), or r is not a number.
        """
        try:
            hits, final = self._hits(x, r, region)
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
        size, radius = self._search.rt.leaf_count, self._search.rt.radius
        return {"kind": self.KIND, "n_points": self._n, "dim": self._d,
                "leaf_size": self._leaf_size, "depth": self._depth,
                "n_nodes": (2 << self._depth) - 1, "n_leaves": int(size.size),
                "leaf_points_min": int(size.min()), "leaf_points_mean": float(size.mean()),
                "leaf_points_max": int(size.max()),
                "leaf_radius_min": float(radius.min()), "leaf_radius_mean": float(radius.mean()),
                "leaf_radius_max": float(radius.max()),
                "stored_bytes": self._stored_bytes,
                "runtime_bytes": int(self._search.rt.block.nbytes + self._search.rt.balls.nbytes)}

"""Land/water mask of the operating area (paper Sec. II-A, ``MAP``).

A :class:`LandMask` is a regular raster over ``bounds = (xmin, ymin, xmax,
ymax)`` in local metres (x east, y north); ``water[row, col]`` is True for
water, row 0 at ``ymin`` (south), column 0 at ``xmin`` (west).  Every query is
vectorised over many points; points outside the area count as land (the
vehicle must stay inside its operating area).

Path queries (:meth:`LandMask.path_touches_land`, :meth:`LandMask.segment_is_clear`)
are exact on the raster: every cell a straight segment passes through is
tested (half-cell sampling plus an explicit check of the cell cut at a
diagonal corner), so no land cell can be jumped over.  Water-only routing
(:meth:`LandMask.water_distances`, :meth:`LandMask.water_path`) lives in
:mod:`uuvplan.env.waterways`.

**Connected water** has one meaning everywhere: two water cells are joined
when they share an edge (4-connectivity, :data:`WATER_CONNECTIVITY`).  A
corner where two land cells meet diagonally is closed: the segment test
counts a segment through that corner as touching land, so no path, water
graph edge or flown segment can pass there, and :meth:`LandMask.water_bodies`
(the scenario check, the placement of random stations) does not join the
water on its two sides either.  A one-cell diagonal line of land therefore
cuts the water in two for the check, the water graph, the planners and the
flight recorder alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.errors import InfeasibleProblemError

BoolArray = NDArray[np.bool_]
FloatArray = NDArray[np.float64]

#: Neighbours through which water is connected: 4 (cells sharing an edge).  A diagonal
#: corner between two land cells is closed, as in the segment test (module notes).
WATER_CONNECTIVITY = 4
#: The :func:`scipy.ndimage.label` structure of :data:`WATER_CONNECTIVITY`.
_WATER_STRUCTURE = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)


@dataclass(frozen=True, eq=False)
class LandMask:
    """Rasterised land/water mask.

    Parameters
    ----------
    water : ndarray of bool, shape (ny, nx)
        True where the cell is water; row 0 is the southern edge.
    bounds : tuple of float
        ``(xmin, ymin, xmax, ymax)`` of the raster [m].
    """

    water: BoolArray
    bounds: tuple[float, float, float, float]
    _cell: tuple[float, float] = field(init=False, repr=False)
    _all_water: bool = field(init=False, repr=False)
    # Lazily built derived data (distance transform, routing graphs); the mask is
    # immutable, so a per-instance cache is always valid.
    _cache: dict[Any, Any] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        water = np.asarray(self.water, dtype=bool)
        if water.ndim != 2 or min(water.shape) < 1:
            raise ValueError("land mask must be a non-empty 2-D array")
        xmin, ymin, xmax, ymax = map(float, self.bounds)
        if not (xmax > xmin and ymax > ymin):
            raise ValueError(f"land mask bounds must have xmax > xmin and ymax > ymin, got {self.bounds}")
        water.setflags(write=False)
        object.__setattr__(self, "water", water)
        object.__setattr__(self, "bounds", (xmin, ymin, xmax, ymax))
        ny, nx = water.shape
        object.__setattr__(self, "_cell", ((xmax - xmin) / nx, (ymax - ymin) / ny))
        object.__setattr__(self, "_all_water", bool(water.all()))

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def all_water(cls, bounds: Sequence[float], shape: tuple[int, int] = (1000, 1000)) -> LandMask:
        """An open-sea mask of ``shape = (ny, nx)`` cells over ``bounds`` [m]."""
        return cls(np.ones(shape, dtype=bool), tuple(bounds))  # type: ignore[arg-type]

    @classmethod
    def from_polygons(
        cls,
        polygons: Sequence[ArrayLike],
        bounds: Sequence[float],
        shape: tuple[int, int] = (1000, 1000),
    ) -> LandMask:
        """Rasterise land polygons (each an ``(n, 2)`` array of x, y [m]).

        A cell is land when its centre lies inside any polygon or when a
        polygon edge passes through it, so thin spits and small islets are
        never lost to rasterisation.
        """
        import shapely
        from shapely.geometry import Polygon

        xmin, ymin, xmax, ymax = map(float, bounds)
        ny, nx = shape
        cx = (xmax - xmin) / nx
        cy = (ymax - ymin) / ny
        land = np.zeros(shape, dtype=bool)
        for poly in polygons:
            ring = np.asarray(poly, dtype=float)
            if ring.ndim != 2 or ring.shape[0] < 3 or ring.shape[1] != 2:
                raise ValueError("a land polygon needs at least 3 [x, y] vertices")
            geom = Polygon(ring)
            if not geom.is_valid:
                geom = geom.buffer(0)
            # Test only the cell centres inside the polygon's bounding box (speed).
            c0 = max(0, int(np.floor((ring[:, 0].min() - xmin) / cx)))
            c1 = min(nx, int(np.ceil((ring[:, 0].max() - xmin) / cx)) + 1)
            r0 = max(0, int(np.floor((ring[:, 1].min() - ymin) / cy)))
            r1 = min(ny, int(np.ceil((ring[:, 1].max() - ymin) / cy)) + 1)
            if c1 > c0 and r1 > r0:
                gx, gy = np.meshgrid(
                    xmin + (np.arange(c0, c1) + 0.5) * cx, ymin + (np.arange(r0, r1) + 0.5) * cy
                )
                land[r0:r1, c0:c1] |= shapely.contains_xy(geom, gx, gy)
            # Cells crossed by the boundary: densify the ring to half a cell.
            closed = np.vstack([ring, ring[:1]])
            seg = np.diff(closed, axis=0)
            n_sub = np.maximum(1, np.ceil(np.hypot(seg[:, 0] / cx, seg[:, 1] / cy) * 2).astype(int))
            which = np.repeat(np.arange(len(seg)), n_sub)
            frac = (np.arange(which.size) - np.repeat(np.cumsum(n_sub) - n_sub, n_sub)) / n_sub[which]
            pts = closed[which] + frac[:, None] * seg[which]
            col = np.floor((pts[:, 0] - xmin) / cx).astype(int)
            row = np.floor((pts[:, 1] - ymin) / cy).astype(int)
            ok = (col >= 0) & (col < nx) & (row >= 0) & (row < ny)
            land[row[ok], col[ok]] = True
        return cls(~land, (xmin, ymin, xmax, ymax))

    # -- geometry -----------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """Raster shape ``(ny, nx)``."""
        return self.water.shape

    @property
    def cell_size(self) -> tuple[float, float]:
        """Cell size ``(dx, dy)`` [m]."""
        return self._cell

    def cell_index(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.intp], BoolArray]:
        """Row, column and inside-area flag of points ``(x, y)`` [m]."""
        xmin, ymin, _, _ = self.bounds
        xa = np.asarray(x, dtype=float)
        ya = np.asarray(y, dtype=float)
        col = np.floor((xa - xmin) / self._cell[0])
        row = np.floor((ya - ymin) / self._cell[1])
        ny, nx = self.water.shape
        inside = (col >= 0) & (col < nx) & (row >= 0) & (row < ny)
        col = np.where(inside, col, 0).astype(np.intp)
        row = np.where(inside, row, 0).astype(np.intp)
        return row, col, inside

    def is_water(self, x: ArrayLike, y: ArrayLike) -> BoolArray:
        """True where ``(x, y)`` [m] lies in water inside the area (vectorised; NaN is land)."""
        row, col, inside = self.cell_index(x, y)
        return inside & self.water[row, col]

    def water_bodies(self) -> tuple[NDArray[np.int32], int]:
        """Label of every cell's body of water (0 on land) and how many bodies there are (cached).

        Cells sharing an edge are one body (:data:`WATER_CONNECTIVITY`); cells
        that touch only at a corner are not, because the corner lies on the two
        land cells' boundary and every path query (:meth:`segment_is_clear`, the
        water graph, the flight recorder) refuses it.  Two points in different
        bodies have no water route at all; two points in one body are joined by
        a route through the centres of edge-sharing water cells, which every
        path query accepts.
        """
        hit = self._cache.get("bodies")
        if hit is None:
            from scipy import ndimage

            labels, n = ndimage.label(self.water, structure=_WATER_STRUCTURE)
            labels.setflags(write=False)
            hit = self._cache.setdefault("bodies", (labels, int(n)))
        return hit

    def in_main_water(self, x: ArrayLike, y: ArrayLike) -> BoolArray:
        """True where ``(x, y)`` [m] lies in the largest body of water (:meth:`water_bodies`).

        Random stations go there: a lagoon or a pocket between rocks that no
        water route joins to the rest can never be visited.
        """
        if self._all_water:
            return self.is_water(x, y)
        labels, n = self.water_bodies()
        if n <= 1:
            return self.is_water(x, y)
        main = self._cache.get("main_body")
        if main is None:  # the label of the largest body, counted once per mask
            main = self._cache.setdefault("main_body", int(np.argmax(np.bincount(labels.ravel())[1:])) + 1)
        row, col, inside = self.cell_index(x, y)
        return inside & (labels[row, col] == main)

    @property
    def open_sea(self) -> bool:
        """True when every cell is water (the area itself is then the only bound)."""
        return self._all_water

    @property
    def water_fraction(self) -> float:
        """Fraction of the area covered by water, in [0, 1]."""
        return float(self.water.mean())

    # -- path queries -------------------------------------------------------------------------
    def _segments_touch_land(
        self, x0: FloatArray, y0: FloatArray, x1: FloatArray, y1: FloatArray
    ) -> BoolArray:
        """True for each flat segment ``(x0, y0) -> (x1, y1)`` [m] that touches land."""
        m = x0.size
        out = np.zeros(m, dtype=bool)
        if m == 0:
            return out
        if self.open_sea:
            # Open sea: the area is convex, so a segment between two points inside it stays
            # inside (the sampled test below would walk every cell of it to find that out).
            _, _, in0 = self.cell_index(x0, y0)
            _, _, in1 = self.cell_index(x1, y1)
            return ~(in0 & in1)
        step = 0.5 * min(self._cell)
        length = np.hypot(x1 - x0, y1 - y0)
        # Cheap exact pre-test: with d_a, d_b lower bounds of the distance from the end
        # points to land, every point p of the segment has |p-a| < d_a or |p-b| < d_b
        # whenever d_a + d_b > length, so the segment is clear without sampling it.
        d0 = self._clearance_lower_bound(x0, y0)
        d1 = self._clearance_lower_bound(x1, y1)
        todo = np.flatnonzero(~((d0 > 0) & (d1 > 0) & (d0 + d1 > length)))
        if todo.size < m:
            if todo.size:
                out[todo] = self._segments_touch_land(x0[todo], y0[todo], x1[todo], y1[todo])
            return out
        finite = np.isfinite(length)
        n_sub = np.ones(m, dtype=np.int64)
        n_sub[finite] = np.maximum(1, np.ceil(length[finite] / step)).astype(np.int64)
        from ._kernels import segments_touch_land

        xmin, ymin, _, _ = self.bounds
        f = np.ascontiguousarray
        return segments_touch_land(f(x0, dtype=float), f(y0, dtype=float), f(x1, dtype=float),
                                   f(y1, dtype=float), n_sub, f(self.water, dtype=bool), float(xmin),
                                   float(ymin), float(self._cell[0]), float(self._cell[1]))

    def _clearance_lower_bound(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """A lower bound [m] of the distance from each point to land or the area edge.

        Non-positive (or NaN) for points on land or outside; the bound subtracts a
        cell diagonal from the centre-to-centre distance transform.
        """
        if "land_dist" not in self._cache:
            dx, dy = self._cell
            dist = np.full(self.shape, np.inf) if self.water.all() else self.distance_to_land()
            self._cache["land_dist"] = np.asarray(dist, dtype=float) - float(np.hypot(dx, dy))
        row, col, inside = self.cell_index(x, y)
        xmin, ymin, xmax, ymax = self.bounds
        edge = np.minimum(np.minimum(x - xmin, xmax - x), np.minimum(y - ymin, ymax - y))
        d = np.minimum(self._cache["land_dist"][row, col], edge)
        return np.where(inside, d, -1.0)

    def path_touches_land(self, x: ArrayLike, y: ArrayLike) -> BoolArray:
        """Whether each polyline touches land or leaves the area.

        Parameters
        ----------
        x, y : array_like, shape (..., n)
            Vertex coordinates [m]; the last axis runs along each polyline, the
            leading axes index many polylines (e.g. a whole DE population).

        Returns
        -------
        ndarray of bool, shape (...)
            True where any vertex, or any cell crossed by a straight segment
            between consecutive vertices, is land or outside the area.  Segments
            are densified internally to half a cell, and diagonal corner cuts are
            checked explicitly, so no land cell is jumped over.  NaN is land.
        """
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        if xa.ndim == 0:
            return ~self.is_water(xa, ya)
        lead = xa.shape[:-1]
        n = xa.shape[-1]
        if n == 0:
            return np.zeros(lead, dtype=bool)
        xf = xa.reshape(-1, n)
        yf = ya.reshape(-1, n)
        if n == 1:
            return ~self.is_water(xf[:, 0], yf[:, 0]).reshape(lead)
        hit = self._segments_touch_land(
            xf[:, :-1].ravel(), yf[:, :-1].ravel(), xf[:, 1:].ravel(), yf[:, 1:].ravel()
        )
        return np.asarray(hit.reshape(xf.shape[0], n - 1).any(axis=1).reshape(lead), dtype=bool)

    def segment_is_clear(self, p: ArrayLike, q: ArrayLike) -> BoolArray:
        """True where the straight segment ``p -> q`` stays in water.

        ``p`` and ``q`` are ``(..., 2)`` arrays of ``[x, y]`` [m] (broadcast);
        the result has shape ``(...)``.
        """
        pa, qa = np.broadcast_arrays(np.asarray(p, dtype=float), np.asarray(q, dtype=float))
        if pa.shape[-1] != 2:
            raise ValueError("segment_is_clear expects points with a last axis of [x, y]")
        x = np.stack([pa[..., 0], qa[..., 0]], axis=-1)
        y = np.stack([pa[..., 1], qa[..., 1]], axis=-1)
        return ~self.path_touches_land(x, y)

    def distance_to_land(self, outside_is_land: bool = False) -> FloatArray:
        """Distance [m] from each cell centre to the nearest land cell centre, shape ``(ny, nx)``.

        The Euclidean distance transform of :attr:`water` with the cell size as
        sampling (0 on land), computed once per mask and returned read-only.
        With ``outside_is_land`` the ring of cells just outside the area counts
        as land too.  The same array as
        ``scipy.ndimage.distance_transform_edt(water, sampling=(dy, dx))``
        (of ``water`` padded by one land cell, cropped back, with
        ``outside_is_land``), so callers may share it instead of recomputing it.
        """
        key = ("distance_to_land", bool(outside_is_land))
        dist = self._cache.get(key)
        if dist is None:
            from scipy import ndimage

            dx, dy = self._cell
            if outside_is_land:
                water = np.pad(self.water, 1, constant_values=False)
                dist = ndimage.distance_transform_edt(water, sampling=(dy, dx))[1:-1, 1:-1]
            else:
                dist = ndimage.distance_transform_edt(self.water, sampling=(dy, dx))
            dist = np.ascontiguousarray(dist, dtype=float)
            dist.setflags(write=False)
            dist = self._cache.setdefault(key, dist)
        return dist

    # -- nearest water ------------------------------------------------------------------------
    def _nearest_water_index(self) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        if "edt" not in self._cache:
            from scipy import ndimage

            if not self.water.any():
                raise InfeasibleProblemError("the land mask has no water cell; choose another area")
            dx, dy = self._cell
            _, idx = ndimage.distance_transform_edt(
                ~self.water, sampling=(dy, dx), return_indices=True
            )
            self._cache["edt"] = (idx[0], idx[1])
        return self._cache["edt"]

    def nearest_water(self, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Nearest water position to each point ``(x, y)`` [m].

        Points already in water are returned unchanged; others (land, outside
        the area) move to the centre of the nearest water cell.  Raises
        :class:`InfeasibleProblemError` when the mask has no water and
        ``ValueError`` for non-finite coordinates.
        """
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        if not (np.isfinite(xa).all() and np.isfinite(ya).all()):
            raise ValueError("nearest_water needs finite coordinates")
        wet = self.is_water(xa, ya)
        if wet.all():
            return xa.copy(), ya.copy()
        rows, cols = self._nearest_water_index()
        xmin, ymin, xmax, ymax = self.bounds
        ny, nx = self.shape
        # Clip outside points onto the area first (the nearest cell of the area).
        col = np.clip(np.floor((np.clip(xa, xmin, xmax) - xmin) / self._cell[0]), 0, nx - 1)
        row = np.clip(np.floor((np.clip(ya, ymin, ymax) - ymin) / self._cell[1]), 0, ny - 1)
        col = col.astype(np.intp)
        row = row.astype(np.intp)
        wr = rows[row, col]
        wc = cols[row, col]
        cx = xmin + (wc + 0.5) * self._cell[0]
        cy = ymin + (wr + 0.5) * self._cell[1]
        return np.where(wet, xa, cx), np.where(wet, ya, cy)

    # -- resampling ---------------------------------------------------------------------------
    def coarsen(self, factor: int, rule: str = "all") -> LandMask:
        """A coarser mask of ``factor x factor`` blocks over the same bounds.

        Parameters
        ----------
        factor : int
            Block size in cells; must divide both raster dimensions.
        rule : {"all", "any", "majority"}
            A coarse cell is water when all (conservative: coarse water is
            guaranteed water), any, or at least half of its cells are water.
        """
        factor = int(factor)
        ny, nx = self.shape
        if factor < 1 or ny % factor or nx % factor:
            raise ValueError(f"coarsen factor must be >= 1 and divide the shape {self.shape}, got {factor}")
        blocks = self.water.reshape(ny // factor, factor, nx // factor, factor)
        if rule == "all":
            water = blocks.all(axis=(1, 3))
        elif rule == "any":
            water = blocks.any(axis=(1, 3))
        elif rule == "majority":
            water = blocks.mean(axis=(1, 3)) >= 0.5
        else:
            raise ValueError(f"coarsen rule must be 'all', 'any' or 'majority', got {rule!r}")
        return LandMask(np.asarray(water, dtype=bool), self.bounds)

    def resample(self, shape: tuple[int, int]) -> LandMask:
        """Nearest-neighbour resampling to ``shape = (ny, nx)`` over the same bounds."""
        ny, nx = (int(v) for v in shape)
        if ny < 1 or nx < 1:
            raise ValueError(f"resample shape must be positive, got {shape}")
        oy, ox = self.shape
        rows = np.minimum(((np.arange(ny) + 0.5) * oy / ny).astype(np.intp), oy - 1)
        cols = np.minimum(((np.arange(nx) + 0.5) * ox / nx).astype(np.intp), ox - 1)
        return LandMask(self.water[np.ix_(rows, cols)], self.bounds)

    # -- water-only routing (see uuvplan.env.waterways) -----------------------------------------
    def water_distances(
        self, points_xy: ArrayLike, resolution: float = 100.0, cache: bool | None = None
    ) -> FloatArray:
        """Shortest water-only distances between points [m], shape ``(n, n)``.

        Exact straight-line distance where the straight segment is clear, else
        the shortest route on a 16-connected water graph of ``resolution`` [m]
        spacing whose edges are all clear on this mask; ``inf`` if unreachable.
        Per-point distance fields are cached on the mask (``cache``; see
        :func:`uuvplan.env.waterways.water_distances`).
        """
        from uuvplan.env.waterways import water_distances

        return water_distances(self, points_xy, resolution, cache=cache)

    def water_path(self, p: ArrayLike, q: ArrayLike, resolution: float = 100.0) -> FloatArray:
        """A short water-only polyline ``(m, 2)`` [m] from ``p`` to ``q``.

        See :func:`uuvplan.env.waterways.water_path`.
        """
        from uuvplan.env.waterways import water_path

        return water_path(self, p, q, resolution)

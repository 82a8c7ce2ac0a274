"""Land/water mask of the operating area (paper Sec. II-A, ``MAP``).

A :class:`LandMask` is a regular raster over ``bounds = (xmin, ymin, xmax,
ymax)`` in local metres (x east, y north); ``water[row, col]`` is True for
water, row 0 at ``ymin`` (south), column 0 at ``xmin`` (west).  Every query is
vectorised over many points; points outside the area count as land (the
vehicle must stay inside its operating area).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

BoolArray = NDArray[np.bool_]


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
        xs = xmin + (np.arange(nx) + 0.5) * (xmax - xmin) / nx
        ys = ymin + (np.arange(ny) + 0.5) * (ymax - ymin) / ny
        gx, gy = np.meshgrid(xs, ys)
        land = np.zeros(shape, dtype=bool)
        cx = (xmax - xmin) / nx
        cy = (ymax - ymin) / ny
        for poly in polygons:
            ring = np.asarray(poly, dtype=float)
            if ring.ndim != 2 or ring.shape[0] < 3 or ring.shape[1] != 2:
                raise ValueError("a land polygon needs at least 3 [x, y] vertices")
            geom = Polygon(ring)
            if not geom.is_valid:
                geom = geom.buffer(0)
            land |= shapely.contains_xy(geom, gx, gy)
            # Cells crossed by the boundary: densify the ring to half a cell.
            closed = np.vstack([ring, ring[:1]])
            seg = np.diff(closed, axis=0)
            n_sub = np.maximum(1, np.ceil(np.hypot(seg[:, 0] / cx, seg[:, 1] / cy) * 2).astype(int))
            pts = np.concatenate(
                [closed[i] + np.linspace(0, 1, k, endpoint=False)[:, None] * seg[i] for i, k in enumerate(n_sub)]
            )
            col = np.floor((pts[:, 0] - xmin) / cx).astype(int)
            row = np.floor((pts[:, 1] - ymin) / cy).astype(int)
            ok = (col >= 0) & (col < nx) & (row >= 0) & (row < ny)
            land[row[ok], col[ok]] = True
        return cls(~land, (xmin, ymin, xmax, ymax))

    # -- geometry -----------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """Raster shape ``(ny, nx)``."""
        return self.water.shape  # type: ignore[return-value]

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

    @property
    def water_fraction(self) -> float:
        """Fraction of the area covered by water, in [0, 1]."""
        return float(self.water.mean())

"""Bathymetry: the seabed under the operating area, and the depth limit it sets.

Depths are metres, positive down (the package's z); ``depth_at(x, y)`` is
vectorised over local metres (x east, y north).  The vehicle keeps a
``clearance`` [m] above the seabed: the deepest it may fly at ``(x, y)`` is
``max(0, depth_at(x, y) - clearance)`` (:class:`DepthLimit`).  Where the water
is shallower than the clearance the limit is the surface, z = 0.

Seabed models
-------------
:class:`FlatSeabed`
    The same depth everywhere.
:class:`ShelfSeabed`
    An analytic coastal shelf (our choice, a first-order idealisation of a
    coastal profile, not from the paper): the depth grows linearly with the
    distance ``d`` to the nearest land, from ``shore_depth`` at the shore to
    ``max_depth`` at ``shelf_width`` offshore, and stays there::

        depth(d) = shore_depth + (max_depth - shore_depth) * min(1, d / shelf_width)

    ``d`` is the Euclidean distance transform of the land mask
    (:meth:`uuvplan.env.landmask.LandMask.distance_to_land`, cell centres),
    interpolated bilinearly between cell centres; with no land at all the
    seabed is flat at ``max_depth``.
:class:`GriddedSeabed`
    Depths on a regular grid, bilinear between the nodes
    (``scipy.interpolate.RegularGridInterpolator``).  :func:`load_seabed`
    reads a GEBCO-style NetCDF file: an ``elevation`` variable in metres,
    negative below sea level (GEBCO's convention; ``z`` and GDAL's ``Band1``
    are read the same way), or a ``depth`` / CF ``sea_floor_depth_below_sea_level``
    variable, positive down; 1-D ``lon``/``lat`` coordinates in degrees
    (interpolated in the file's own lon/lat, the local point projected back with
    :class:`uuvplan.geo.LocalProjection`) or ``x``/``y`` in metres of the local
    frame.  Strict: the file must cover the whole area, hold no NaN or fill
    value inside it and state metres; every breach is a one-line
    :class:`~uuvplan.errors.DataFormatError` naming the file.  Land in the
    file (elevation >= 0) is depth <= 0, so its limit is the surface.

:func:`seabed_contact` tests flown segments against the seabed (the flight
recorder counts a contact like a land contact).
"""

from __future__ import annotations

import abc
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.env.landmask import LandMask
from uuvplan.errors import DataFormatError, ScenarioError, UuvplanError
from uuvplan.geo import GeoAnchor

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Deepest ocean (Challenger Deep) ~ 11 km: a deeper value in a file is corrupt.
MAX_DEPTH = 11_000.0
#: Highest land (Everest) ~ 8.9 km: a higher elevation in a file is corrupt.
MAX_ELEVATION = 9_000.0
#: Largest depth grid read into memory (nodes).
MAX_NODES = 25_000_000
_METRES = ("m", "meter", "meters", "metre", "metres")
_ELEVATION_NAMES = ("elevation", "z", "Band1", "topo", "bathymetry")
_DEPTH_NAMES = ("depth", "sea_floor_depth", "deptho")
_ELEVATION_STANDARD = ("height_above_mean_sea_level", "height_above_reference_ellipsoid",
                       "height_above_geopotential_datum", "surface_altitude")
_DEPTH_STANDARD = ("sea_floor_depth_below_sea_level", "sea_floor_depth_below_geoid",
                   "sea_floor_depth_below_mean_sea_level")
_LON = ("lon", "longitude", "x_lon")
_LAT = ("lat", "latitude", "y_lat")


class Seabed(abc.ABC):
    """A seabed: depth [m, positive down] at local points (x, y) [m]."""

    @abc.abstractmethod
    def depth_at(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Seabed depth [m, positive down] at ``(x, y)`` [m] (vectorised, broadcast)."""

    @abc.abstractmethod
    def describe(self) -> str:
        """One line for summaries."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters (enough to say what the seabed is)."""
        return {"kind": type(self).__name__}


@dataclass(frozen=True)
class FlatSeabed(Seabed):
    """The same ``depth`` [m] everywhere."""

    depth: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.depth) and 0.0 < self.depth <= MAX_DEPTH):
            raise ScenarioError(f"bathymetry depth must be in (0, {MAX_DEPTH:g}] m, got {self.depth!r}")

    def depth_at(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        xa, _ = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        return np.full(xa.shape, float(self.depth))

    def describe(self) -> str:
        return f"flat, {self.depth:g} m"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "flat", "depth": float(self.depth)}


@dataclass(frozen=True, eq=False)
class GriddedSeabed(Seabed):
    """Depths ``depth[i, j]`` [m, positive down] at nodes ``(x[j], y[i])``, bilinear in between.

    Parameters
    ----------
    x, y : array (nx,), (ny,)
        Strictly increasing node coordinates: local metres, or degrees of
        longitude / latitude when ``anchor`` is given (then a local point is
        projected to lon/lat with the anchor's :class:`~uuvplan.geo.LocalProjection`).
    depth : array (ny, nx)
        Finite depths [m]; negative values are land above sea level.
    anchor : GeoAnchor or None
        Geographic origin of the local frame when the nodes are lon/lat.
    source : str
        Where the grid came from (a file name, or ``"shelf"``).
    """

    x: FloatArray
    y: FloatArray
    depth: FloatArray
    anchor: GeoAnchor | None = None
    source: str = "grid"
    _interp: Any = field(init=False, repr=False)
    _projection: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        from scipy.interpolate import RegularGridInterpolator

        x = np.asarray(self.x, dtype=float).reshape(-1)
        y = np.asarray(self.y, dtype=float).reshape(-1)
        d = np.asarray(self.depth, dtype=float)
        if d.shape != (y.size, x.size) or x.size < 2 or y.size < 2:
            raise ValueError(f"depth grid must be (ny, nx) with at least 2 x 2 nodes, got {d.shape}")
        if np.any(np.diff(x) <= 0) or np.any(np.diff(y) <= 0):
            raise ValueError("seabed grid coordinates must be strictly increasing")
        if not np.all(np.isfinite(d)):
            raise ValueError("seabed depths must be finite")
        for name, arr in (("x", x), ("y", y), ("depth", d)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        # Bilinear (method="linear" on a 2-D regular grid); points outside the nodes take
        # the nearest edge value (clamped below): the grid covers the area by construction.
        object.__setattr__(self, "_interp", RegularGridInterpolator((y, x), d, method="linear"))
        # One projection (its pyproj transformer is built once) for every query.
        object.__setattr__(self, "_projection", None if self.anchor is None else self.anchor.projection())

    def depth_at(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        if self._projection is not None:
            xa, ya = self._projection.to_lonlat(xa, ya)
        u = np.clip(xa, self.x[0], self.x[-1])
        v = np.clip(ya, self.y[0], self.y[-1])
        out: FloatArray = self._interp(np.stack([v.ravel(), u.ravel()], axis=-1)).reshape(xa.shape)
        return out

    def describe(self) -> str:
        return f"{self.source}: {self.y.size} x {self.x.size} nodes, {float(self.depth.min()):.0f}-" \
               f"{float(self.depth.max()):.0f} m"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "grid", "source": self.source, "shape": [int(self.y.size), int(self.x.size)]}


class ShelfSeabed(GriddedSeabed):
    """The analytic coastal shelf of the module docs, on the cell centres of ``land``."""

    def __init__(self, land: LandMask, shore_depth: float, max_depth: float, shelf_width: float) -> None:
        if not (0.0 <= shore_depth < max_depth <= MAX_DEPTH):
            raise ScenarioError(f"shelf: need 0 <= shore_depth < max_depth <= {MAX_DEPTH:g} m, "
                                f"got {shore_depth!r}, {max_depth!r}")
        if not (math.isfinite(shelf_width) and shelf_width > 0):
            raise ScenarioError(f"shelf: shelf_width must be > 0 m, got {shelf_width!r}")
        ny, nx = land.shape
        x0, y0, x1, y1 = land.bounds
        xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
        ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
        if land.water.all():
            dist = np.full(land.shape, np.inf)  # no shore anywhere: the shelf's outer depth
        else:
            dist = np.asarray(land.distance_to_land(), dtype=float)
        depth = shore_depth + (max_depth - shore_depth) * np.minimum(1.0, dist / shelf_width)
        if nx < 2 or ny < 2:
            raise ValueError("shelf needs a land mask of at least 2 x 2 cells")
        super().__init__(xs, ys, depth, None, "shelf")
        object.__setattr__(self, "shore_depth", float(shore_depth))
        object.__setattr__(self, "max_depth", float(max_depth))
        object.__setattr__(self, "shelf_width", float(shelf_width))

    shore_depth: float
    max_depth: float
    shelf_width: float

    def describe(self) -> str:
        return (f"shelf, {self.shore_depth:g} m at the shore to {self.max_depth:g} m "
                f"at {self.shelf_width:g} m offshore")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "shelf", "shore_depth": self.shore_depth, "max_depth": self.max_depth,
                "shelf_width": self.shelf_width}


@dataclass(frozen=True)
class DepthLimit:
    """The deepest a vehicle may be: ``max(0, seabed.depth_at(x, y) - clearance)`` [m]."""

    seabed: Seabed
    clearance: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.clearance) and self.clearance >= 0):
            raise ScenarioError(f"bathymetry.clearance: must be >= 0 m, got {self.clearance!r}")

    def __call__(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Depth limit [m] at ``(x, y)`` [m] (vectorised)."""
        return np.maximum(0.0, self.seabed.depth_at(x, y) - self.clearance)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready ``{"seabed": ..., "clearance": ...}``."""
        return {"seabed": self.seabed.to_dict(), "clearance": float(self.clearance)}


def seabed_contact(points: ArrayLike, seabed: Seabed, clearance: float = 0.0, spacing: float = 5.0) -> BoolArray:
    """Per segment of the polyline ``points (n, 3)`` [m]: does it go deeper than
    ``seabed - clearance`` anywhere?

    Each segment is sampled every ``spacing`` metres at most (ends included) and the
    depth, linear along the segment, is compared with the seabed there; clearance 0
    tests actual contact.  Returns ``n - 1`` booleans.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[0] < 2:
        return np.zeros(max(0, p.shape[0] - 1 if p.ndim == 2 else 0), dtype=bool)
    seg = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)
    n_sub = np.maximum(1, np.ceil(seg / spacing)).astype(int)
    idx = np.repeat(np.arange(seg.size), n_sub + 1)
    first = np.cumsum(n_sub + 1) - (n_sub + 1)
    f = (np.arange(idx.size) - np.repeat(first, n_sub + 1)) / n_sub[idx]
    q = p[idx] + f[:, None] * (p[idx + 1] - p[idx])
    deep = q[:, 2] > seabed.depth_at(q[:, 0], q[:, 1]) - clearance
    return np.asarray(np.bincount(idx, weights=deep, minlength=seg.size) > 0, dtype=bool)


# -- GEBCO-style NetCDF ------------------------------------------------------------------------
def _xarray() -> Any:
    try:
        import xarray
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise UuvplanError("a NetCDF seabed needs xarray and netCDF4: pip install 'uuvplan[netcdf]'") from exc
    return xarray


def _coord(ds: Any, names: tuple[str, ...], units: tuple[str, ...], std: str) -> str | None:
    for name in ds.variables:
        attrs = ds[name].attrs
        if (name in names or attrs.get("standard_name") == std
                or str(attrs.get("units", "")).lower() in units) and ds[name].ndim == 1:
            return str(name)
    return None


def _depth_variable(ds: Any, path: str) -> tuple[Any, float]:
    """The seabed variable and its sign (+1: depth positive down, -1: elevation positive up)."""
    for name in ds.data_vars:
        std = ds[name].attrs.get("standard_name")
        if std in _ELEVATION_STANDARD or name in _ELEVATION_NAMES:
            return ds[name], -1.0
        if std in _DEPTH_STANDARD or name in _DEPTH_NAMES:
            return ds[name], 1.0
    raise DataFormatError(f"{path}: no seabed variable (an 'elevation' in m, negative below sea level, "
                          f"as GEBCO writes, or a 'depth' positive down); found {', '.join(map(str, ds.data_vars))}")


#: Share of the land mask's water cells that may lie at or above sea level in a seabed file
#: (drying banks, a coarse grid at the shore); more means the sign is the wrong way round.
MAX_DRY_WATER_FRACTION = 0.5


def _water_points(land: LandMask, max_points: int = 40_000) -> tuple[FloatArray, FloatArray]:
    """Centres [m] of the water cells of ``land``, on a regular subsample of at most ``max_points`` cells."""
    ny, nx = land.shape
    step = max(1, math.ceil(math.sqrt(ny * nx / max_points)))
    rows, cols = np.arange(step // 2, ny, step), np.arange(step // 2, nx, step)
    dx, dy = land.cell_size
    xmin, ymin = land.bounds[0], land.bounds[1]
    gx, gy = np.meshgrid(xmin + (cols + 0.5) * dx, ymin + (rows + 0.5) * dy)
    wet = land.water[np.ix_(rows, cols)]
    return gx[wet], gy[wet]


def check_seabed_sign(seabed: Seabed, land: LandMask, name: str, variable: str, sign: float) -> None:
    """Water cells of the land mask must lie below sea level (depth > 0) in the file's seabed.

    A file whose sign is the other way round (an ``elevation`` positive down, a ``depth``
    negative below sea level) puts the whole sea above the surface; the message says which
    convention the values seem to follow, from how they were read (``sign``: +1 depth,
    -1 elevation).

    Raises
    ------
    DataFormatError
        When more than :data:`MAX_DRY_WATER_FRACTION` of the water cells are at or above sea level.
    """
    x, y = _water_points(land)
    if x.size == 0:
        return
    depth = seabed.depth_at(x, y)
    dry = float(np.mean(depth <= 0.0))
    if dry <= MAX_DRY_WATER_FRACTION:
        return
    values = depth * sign  # the file's own values at the water cells
    median = float(np.median(values))
    if sign < 0:
        seems = (f"its '{variable}' is read as elevation (negative below sea level, as GEBCO writes), but over "
                 f"the water it is {median:+.4g} m (median): the file seems to give depth positive down; "
                 "name the variable 'depth' (or set standard_name = 'sea_floor_depth_below_sea_level') or negate it")
    else:
        seems = (f"its '{variable}' is read as depth (positive down), but over the water it is {median:+.4g} m "
                 "(median): the file seems to give elevation, negative below sea level; name the variable "
                 "'elevation' or negate it")
    raise DataFormatError(f"{name}: the seabed is at or above sea level under {100 * dry:.0f} % of the water of "
                          f"the land mask; {seems}")


def load_seabed(path: str | os.PathLike[str], *, bounds: tuple[float, float, float, float],
                anchor: GeoAnchor | None = None, land: LandMask | None = None) -> GriddedSeabed:
    """Read a GEBCO-style NetCDF seabed covering ``bounds`` (module docs); ``anchor`` for lon/lat files.

    Only the nodes around the area are kept (one node of margin).  Raises
    :class:`~uuvplan.errors.DataFormatError` (one line naming the file) for an
    unreadable file, a missing variable or coordinate, units other than metres,
    longitudes / latitudes outside -180..360 / -90..90 degrees, a grid that does not
    cover the area, NaN / fill values inside it, or (with the area's ``land`` mask) a
    seabed above sea level under the water (:func:`check_seabed_sign`).
    """
    xr = _xarray()
    name = os.fspath(path)
    try:
        ds = xr.open_dataset(name, mask_and_scale=True, decode_times=False)
    except FileNotFoundError:
        raise DataFormatError(f"{name}: bathymetry file not found") from None
    except Exception as exc:  # netCDF4/h5py raise many types for a file that is not NetCDF
        raise DataFormatError(f"{name}: not a readable NetCDF file ({type(exc).__name__})") from None
    with ds:
        var, sign = _depth_variable(ds, name)
        units = var.attrs.get("units")
        if units is None or str(units).strip().lower() not in _METRES:
            raise DataFormatError(f"{name}: variable {var.name!r} has units {units!r}; a seabed must be in metres "
                                  "(units = 'm')")
        if var.ndim != 2:
            raise DataFormatError(f"{name}: variable {var.name!r} must be 2-D (lat, lon) or (y, x), "
                                  f"got dims {var.dims}")
        lon = _coord(ds, _LON, ("degrees_east", "degree_east"), "longitude")
        lat = _coord(ds, _LAT, ("degrees_north", "degree_north"), "latitude")
        geo = lon in var.dims and lat in var.dims
        if geo:
            if anchor is None:
                raise ScenarioError(f"bathymetry.netcdf.file: {name} is in lon/lat; it needs the area's geographic "
                                    "anchor (a shipped coast or coast.anchor_lon / coast.anchor_lat)")
            xdim, ydim = str(lon), str(lat)
        elif "x" in var.dims and "y" in var.dims:
            xdim, ydim = "x", "y"
            for dim in (xdim, ydim):
                u = str(ds[dim].attrs.get("units", "m")).strip().lower()
                if u not in _METRES:
                    raise DataFormatError(f"{name}: coordinate {dim!r} has units {u!r}; projected x/y must be in m")
        else:
            raise DataFormatError(f"{name}: variable {var.name!r} needs lon/lat (degrees) or x/y (m) "
                                  f"dimensions, got {var.dims}")
        var = var.transpose(ydim, xdim)
        xs = np.asarray(ds[xdim].values, dtype=float)
        ys = np.asarray(ds[ydim].values, dtype=float)
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))):
            raise DataFormatError(f"{name}: coordinate {xdim!r} or {ydim!r} holds NaN")
        if geo:
            for coords, dim, lo, hi in ((xs, xdim, -180.0, 360.0), (ys, ydim, -90.0, 90.0)):
                if coords.size and (coords.min() < lo or coords.max() > hi):
                    raise DataFormatError(f"{name}: coordinate {dim!r} spans {coords.min():g}..{coords.max():g} "
                                          f"degrees, outside {lo:g}..{hi:g}")
        # Area corners (and edge midpoints: the projection bends the area's edges) in the file's frame.
        x0, y0, x1, y1 = bounds
        cx = np.array([x0, x1, x1, x0, (x0 + x1) / 2, (x0 + x1) / 2, x0, x1])
        cy = np.array([y0, y0, y1, y1, y0, y1, (y0 + y1) / 2, (y0 + y1) / 2])
        if geo:
            assert anchor is not None
            cx, cy = anchor.projection().to_lonlat(cx, cy)
        need = (float(cx.min()), float(cy.min()), float(cx.max()), float(cy.max()))
        for coords, dim in ((xs, xdim), (ys, ydim)):
            if coords.size < 2 or not (np.all(np.diff(coords) > 0) or np.all(np.diff(coords) < 0)):
                raise DataFormatError(f"{name}: coordinate {dim!r} must be monotonic with at least 2 values")
        tol = 1e-9 * max(1.0, float(np.abs(xs).max()), float(np.abs(ys).max()))
        have = (float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max()))
        if not (have[0] <= need[0] + tol and have[1] <= need[1] + tol
                and have[2] >= need[2] - tol and have[3] >= need[3] - tol):
            unit = "deg" if geo else "m"
            raise DataFormatError(
                f"{name}: the seabed grid covers {xdim} {have[0]:.6g}..{have[2]:.6g}, {ydim} {have[1]:.6g}..{have[3]:.6g} "
                f"{unit}, not the area ({xdim} {need[0]:.6g}..{need[2]:.6g}, {ydim} {need[1]:.6g}..{need[3]:.6g} {unit})"
            )
        # Keep the nodes around the area, one node of margin (bilinear needs the neighbours).
        order_x = np.argsort(xs)
        order_y = np.argsort(ys)
        xs_sorted, ys_sorted = xs[order_x], ys[order_y]
        ix0 = max(0, int(np.searchsorted(xs_sorted, need[0], side="right")) - 1)
        ix1 = min(xs.size, int(np.searchsorted(xs_sorted, need[2], side="left")) + 1)
        iy0 = max(0, int(np.searchsorted(ys_sorted, need[1], side="right")) - 1)
        iy1 = min(ys.size, int(np.searchsorted(ys_sorted, need[3], side="left")) + 1)
        ix1, iy1 = max(ix1, ix0 + 2), max(iy1, iy0 + 2)
        if (ix1 - ix0) * (iy1 - iy0) > MAX_NODES:
            raise DataFormatError(f"{name}: {(ix1 - ix0) * (iy1 - iy0)} seabed nodes over the area is too many "
                                  f"(at most {MAX_NODES}); cut the file to the area or coarsen it")
        sel_x, sel_y = order_x[ix0:ix1], order_y[iy0:iy1]
        values = np.asarray(var.isel({xdim: sel_x, ydim: sel_y}).values, dtype=float)
    bad = ~np.isfinite(values)
    if bad.any():
        raise DataFormatError(f"{name}: {int(bad.sum())} missing (NaN or fill) seabed values over the area; "
                              "fill them (e.g. from a coarser grid) or choose another file")
    depth = sign * values
    if float(depth.max()) > MAX_DEPTH or float(-depth.min()) > MAX_ELEVATION:
        raise DataFormatError(f"{name}: seabed values {float(depth.min()):.6g}..{float(depth.max()):.6g} m are not "
                              f"depths of this planet (deepest ocean {MAX_DEPTH:g} m); check the units and sign")
    seabed = GriddedSeabed(xs[sel_x], ys[sel_y], depth, anchor if geo else None, os.path.basename(name))
    if land is not None:
        check_seabed_sign(seabed, land, name, str(var.name), sign)
    return seabed

"""Ocean-model currents from CF-conventions NetCDF files (HYCOM, ROMS, CMEMS).

:func:`load_currents` reads the horizontal velocity once and converts it to
the package's canonical :class:`~uuvplan.env.gridded.GriddedCurrent` on a
regular grid of local metres over the operating area; :func:`write_currents`
writes any current field to such a file (tests, examples, exchange).

What is understood (see docs/currents.md):

* velocity variables by CF ``standard_name`` (``eastward_sea_water_velocity``
  / ``northward_sea_water_velocity``, also the ``surface_`` and
  ``baroclinic_`` variants) or by name (``u``/``v``, ``uo``/``vo``,
  ``water_u``/``water_v``);
* units ``m/s`` (``m s-1``, ``m.s-1``, ``meter second-1`` ...) or ``cm/s``
  (converted); anything else, or none, is an error;
* dims: optional time, optional depth, and either 1-D ``lat``/``lon``
  (degrees; projected to local metres with :class:`uuvplan.geo.LocalProjection`
  of the ``anchor``) or 1-D projected ``y``/``x`` in metres (or km), taken to
  be the package's local frame already;
* land: NaN / ``_FillValue`` cells are land (kept as NaN in the grid).

Needs the optional extra ``netcdf`` (xarray + netCDF4), imported lazily.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.env.currents import CurrentField, FloatArray
from uuvplan.env.gridded import GriddedCurrent
from uuvplan.errors import DataFormatError, UuvplanError
from uuvplan.geo import GeoAnchor, LocalProjection

log = logging.getLogger(__name__)

#: Fastest ocean currents (tidal races such as Saltstraumen) ~10 m/s: a larger value is corrupt.
MAX_SPEED = 10.0
#: Largest velocity grid read into memory (times x lat x lon values per component).
MAX_VALUES = 50_000_000
#: Smallest share of the operating area's nodes with data (the rest is land).
MIN_WATER_FRACTION = 0.01
_TIME_UNITS_PLAIN = ("s", "sec", "second", "seconds")

U_STANDARD = ("eastward_sea_water_velocity", "surface_eastward_sea_water_velocity", "baroclinic_eastward_sea_water_velocity")
V_STANDARD = ("northward_sea_water_velocity", "surface_northward_sea_water_velocity", "baroclinic_northward_sea_water_velocity")
NAME_PAIRS = (("u", "v"), ("uo", "vo"), ("water_u", "water_v"), ("U", "V"), ("ucur", "vcur"))

_UNITS = {
    "m/s": 1.0, "m s-1": 1.0, "m s^-1": 1.0, "m s**-1": 1.0, "m.s-1": 1.0, "m.s**-1": 1.0, "ms-1": 1.0,
    "meter second-1": 1.0, "meters second-1": 1.0, "meter/second": 1.0, "meters/second": 1.0,
    "metre/second": 1.0, "metres/second": 1.0, "metre second-1": 1.0, "metres second-1": 1.0,
    "m/sec": 1.0, "mps": 1.0,
    "cm/s": 0.01, "cm s-1": 0.01, "cm s^-1": 0.01, "cm s**-1": 0.01, "cm.s-1": 0.01, "cms-1": 0.01,
    "centimeter second-1": 0.01, "centimeters second-1": 0.01, "centimeter/second": 0.01,
    "centimeters/second": 0.01, "cm/sec": 0.01,
}

_LON = ("lon", "longitude", "nav_lon", "x_lon", "lon_rho")
_LAT = ("lat", "latitude", "nav_lat", "y_lat", "lat_rho")
_TIME = ("time", "t", "ocean_time", "mt", "time_counter")
_DEPTH = ("depth", "z", "lev", "level", "deptht", "depthu", "s_rho", "zlev")
_X = ("x", "xc", "easting", "projection_x_coordinate")
_Y = ("y", "yc", "northing", "projection_y_coordinate")


def _gist(exc: BaseException, limit: int = 200) -> str:
    """The first sentence of a library's error message, at most ``limit`` characters, cut
    at a word (xarray's "no backend" message runs on for several sentences)."""
    text = str(exc).strip()
    if not text:
        return type(exc).__name__
    first = text.splitlines()[0]
    end = first.find(". ")
    if end > 0:
        first = first[:end]
    if len(first) > limit:
        first = first[:limit].rsplit(" ", 1)[0] + " ..."
    return first


def _xarray() -> Any:
    try:
        import xarray
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise UuvplanError("NetCDF currents need xarray and netCDF4: pip install 'uuvplan[netcdf]'") from exc
    return xarray


def _as_anchor(anchor: Any) -> GeoAnchor:
    if isinstance(anchor, GeoAnchor):
        return anchor
    if isinstance(anchor, dict):
        return GeoAnchor.from_dict(anchor)
    lon, lat = anchor
    return GeoAnchor(float(lon), float(lat))


def _unit_factor(var: Any, path: str) -> float:
    units = var.attrs.get("units")
    if units is None:
        raise DataFormatError(f"{path}: variable {var.name!r} has no 'units' attribute; set it to 'm s-1' or 'cm s-1'")
    key = " ".join(str(units).strip().lower().replace("sec-1", "s-1").split())
    if key not in _UNITS:
        raise DataFormatError(f"{path}: variable {var.name!r} has unknown units {units!r}; expected m/s or cm/s")
    return _UNITS[key]


def _find_velocity(ds: Any, path: str) -> tuple[Any, Any]:
    by_std: dict[str, Any] = {}
    for name, var in ds.data_vars.items():
        std = str(var.attrs.get("standard_name", "")).strip()
        if std:
            by_std.setdefault(std, name)
    for su, sv in zip(U_STANDARD, V_STANDARD, strict=True):
        if su in by_std and sv in by_std:
            return ds[by_std[su]], ds[by_std[sv]]
    for nu, nv in NAME_PAIRS:
        if nu in ds.data_vars and nv in ds.data_vars:
            return ds[nu], ds[nv]
    raise DataFormatError(
        f"{path}: no usable velocity variables; expected standard_name eastward_/northward_sea_water_velocity "
        f"or a pair among {', '.join('/'.join(p) for p in NAME_PAIRS)} (found: {', '.join(map(str, ds.data_vars)) or 'none'})"
    )


def _classify(ds: Any, dim: str) -> str | None:
    """'time', 'depth', 'lon', 'lat', 'x', 'y' or None for a dimension name."""
    name = dim.lower()
    coord = ds[dim] if dim in ds.variables else None
    attrs = coord.attrs if coord is not None else {}
    std = str(attrs.get("standard_name", "")).lower()
    axis = str(attrs.get("axis", "")).upper()
    units = str(attrs.get("units", "")).lower()
    if std == "time" or axis == "T" or name in _TIME or (coord is not None and np.issubdtype(coord.dtype, np.datetime64)):
        return "time"
    if std == "longitude" or units in ("degrees_east", "degree_east", "degrees_e") or name in _LON:
        return "lon"
    if std == "latitude" or units in ("degrees_north", "degree_north", "degrees_n") or name in _LAT:
        return "lat"
    if std in ("depth", "height", "altitude") or axis == "Z" or name in _DEPTH or "positive" in attrs:
        return "depth"
    if std == "projection_x_coordinate" or axis == "X" or name in _X:
        return "x"
    if std == "projection_y_coordinate" or axis == "Y" or name in _Y:
        return "y"
    return None


def _coord(ds: Any, dim: str, path: str) -> FloatArray:
    if dim not in ds.variables:
        raise DataFormatError(f"{path}: dimension {dim!r} has no coordinate variable")
    return np.asarray(ds[dim].values)


def _space_coord(ds: Any, dim: str, path: str) -> FloatArray:
    """A spatial coordinate as finite floats (strings, NaN and inf are errors)."""
    vals = _coord(ds, dim, path)
    if not np.issubdtype(vals.dtype, np.number) or np.issubdtype(vals.dtype, np.complexfloating):
        raise DataFormatError(f"{path}: coordinate {dim!r} must be numbers, got {vals.dtype} values")
    vals = vals.astype(float)
    if not np.all(np.isfinite(vals)):
        raise DataFormatError(f"{path}: coordinate {dim!r} has NaN or infinite values; every node needs a position")
    return vals


def _metres(ds: Any, dim: str, path: str) -> FloatArray:
    vals = _space_coord(ds, dim, path)
    units = str(ds[dim].attrs.get("units", "m")).strip().lower()
    if units in ("m", "meter", "meters", "metre", "metres"):
        return vals
    if units in ("km", "kilometer", "kilometers", "kilometre", "kilometres"):
        return vals * 1000.0
    raise DataFormatError(f"{path}: coordinate {dim!r} has units {units!r}; projected x/y must be in m or km")


def _interp_axis(src: FloatArray, q: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
    """Fractional index of ``q`` in the increasing axis ``src`` (lower index, weight)."""
    n = src.size
    if n == 1:
        return np.zeros(q.shape, dtype=np.intp), np.zeros(q.shape)
    i = np.clip(np.searchsorted(src, q, side="right") - 1, 0, n - 2)
    f = np.clip((q - src[i]) / (src[i + 1] - src[i]), 0.0, 1.0)
    return i, f


def _resample(values: FloatArray, sy: FloatArray, sx: FloatArray, qy: FloatArray, qx: FloatArray) -> FloatArray:
    """Bilinear resampling of ``values (nt, ny, nx)`` from axes ``sy, sx`` at points ``qy, qx``.

    NaN (land) neighbours have zero weight's value; a point whose nearest
    source node is NaN is NaN (land stays land).
    """
    i, fy = _interp_axis(sy, qy)
    j, fx = _interp_axis(sx, qx)
    i1 = np.minimum(i + 1, sy.size - 1)
    j1 = np.minimum(j + 1, sx.size - 1)
    filled = np.where(np.isnan(values), 0.0, values)
    out = (
        filled[:, i, j] * ((1 - fy) * (1 - fx))
        + filled[:, i, j1] * ((1 - fy) * fx)
        + filled[:, i1, j] * (fy * (1 - fx))
        + filled[:, i1, j1] * (fy * fx)
    )
    ni = np.where(fy >= 0.5, i1, i)
    nj = np.where(fx >= 0.5, j1, j)
    return np.where(np.isnan(values[:, ni, nj]), np.nan, out)


def _seconds(times: FloatArray, origin: Any, path: str, units: Any = None) -> FloatArray:
    """Times [s since mission start] from decoded datetimes or plain seconds."""
    if np.issubdtype(times.dtype, np.datetime64):
        t = times.astype("datetime64[ns]")
        if np.any(np.isnat(t)):
            raise DataFormatError(f"{path}: the time coordinate has missing (NaT) values; every step needs a time")
        try:
            t0 = t.min() if origin is None else np.datetime64(origin, "ns")  # the earliest, in any order
        except (ValueError, TypeError, OverflowError):
            raise DataFormatError(f"current.time_origin: {str(origin)[:40]!r} is not an ISO date-time; "
                                  "write e.g. '2024-01-01T00:00:00'") from None
        if np.isnat(t0):
            raise DataFormatError("current.time_origin: NaT is not a date-time; write e.g. '2024-01-01T00:00:00'")
        return (t - t0) / np.timedelta64(1, "s")
    if not np.issubdtype(times.dtype, np.number) or np.issubdtype(times.dtype, np.complexfloating):
        raise DataFormatError(f"{path}: the time coordinate must be numbers or CF date-times, got {times.dtype} values")
    if units is None:
        # Seconds, hours or days? A guess would shift the whole current in time.
        raise DataFormatError(f"{path}: the time coordinate has no 'units' attribute; use CF units such as "
                              "'seconds since 2024-01-01 00:00:00' (or 's' for seconds since mission start)")
    if str(units).strip().lower() not in _TIME_UNITS_PLAIN:
        # xarray decodes CF units ('seconds since 2024-01-01'); anything left over is not understood.
        raise DataFormatError(f"{path}: time units {str(units)[:40]!r} are not understood; "
                              "use CF units such as 'seconds since 2024-01-01 00:00:00'")
    if origin is not None:
        raise DataFormatError(f"{path}: time has no CF calendar units ('seconds since ...'), so time_origin cannot be used")
    out = times.astype(float)
    if not np.all(np.isfinite(out)):
        raise DataFormatError(f"{path}: the time coordinate has NaN or infinite values")
    return out


def load_currents(
    path: str | os.PathLike[str],
    *,
    anchor: GeoAnchor | Sequence[float],
    bounds: Sequence[float],
    depth: float | None = None,
    depth_average: bool = False,
    time_origin: Any = None,
    mission_time: float | None = None,
    shape: tuple[int, int] | None = None,
) -> GriddedCurrent:
    """Load a CF NetCDF current and convert it to a :class:`GriddedCurrent`.

    Parameters
    ----------
    path : path-like
        The NetCDF file.
    anchor : GeoAnchor or (lon, lat)
        Geographic position [degrees] of the local origin (x = y = 0).
    bounds : (xmin, ymin, xmax, ymax)
        Operating area [m]; the file must cover it, else DataFormatError.
    depth : float, optional
        Depth [m, positive down] of the level to use (the nearest level is
        taken); ``None`` takes the shallowest level.  Ignored when the file
        has no depth dimension.
    depth_average : bool
        Average over all levels instead (thickness-weighted, NaN levels
        skipped; a column that is NaN at every level is land).
    time_origin : datetime-like, optional
        The calendar time of mission start (t = 0); default: the first time
        in the file.  A file with a single time is steady.
    mission_time : float, optional
        Mission duration [s]; when given, the file's times must cover
        ``[0, mission_time]`` (within one time step), else DataFormatError.
    shape : (ny, nx), optional
        Nodes of the local grid over ``bounds``; default: about the file's own
        resolution (2..400 nodes per axis).

    Returns
    -------
    GriddedCurrent
        Velocity [m/s] on a regular local grid, times [s since mission start],
        NaN nodes = land, zero outside the grid.
    """
    xr = _xarray()
    path_s = os.fspath(path)
    try:
        ds = xr.open_dataset(path_s, decode_times=True)
    except FileNotFoundError as exc:
        raise DataFormatError(f"{path_s}: no such file") from exc
    except Exception as exc:
        raise DataFormatError(f"{path_s}: not a readable NetCDF file ({_gist(exc)})") from exc
    with ds:
        return _load(ds, path_s, _as_anchor(anchor), bounds, depth, depth_average, time_origin, mission_time, shape)


def _load(
    ds: Any,
    path: str,
    anchor: GeoAnchor,
    bounds: Sequence[float],
    depth: float | None,
    depth_average: bool,
    time_origin: Any,
    mission_time: float | None,
    shape: tuple[int, int] | None,
) -> GriddedCurrent:
    uvar, vvar = _find_velocity(ds, path)
    fu, fv = _unit_factor(uvar, path), _unit_factor(vvar, path)
    if uvar.dims != vvar.dims:
        raise DataFormatError(f"{path}: {uvar.name!r} and {vvar.name!r} have different dimensions (staggered grid?); regrid both to one grid")
    roles: dict[str, str] = {}
    for dim in uvar.dims:
        role = _classify(ds, str(dim))
        if role is None:
            if uvar.sizes[dim] == 1:
                continue
            raise DataFormatError(f"{path}: cannot interpret dimension {dim!r} of {uvar.name!r}; expected time, depth, lat/lon or y/x")
        if role in roles:
            raise DataFormatError(f"{path}: two {role} dimensions in {uvar.name!r} ({roles[role]!r}, {dim!r})")
        roles[role] = str(dim)
    geographic = "lon" in roles and "lat" in roles
    projected = "x" in roles and "y" in roles
    if not (geographic or projected):
        raise DataFormatError(
            f"{path}: {uvar.name!r} needs 1-D lat/lon (degrees) or projected y/x (m) dimensions, has {tuple(map(str, uvar.dims))}"
        )
    ydim, xdim = (roles["lat"], roles["lon"]) if geographic else (roles["y"], roles["x"])
    u = uvar.astype(float) * fu
    v = vvar.astype(float) * fv

    # -- depth ---------------------------------------------------------------------------------
    if "depth" in roles:
        zdim = roles["depth"]
        z = np.abs(_space_coord(ds, zdim, path)) if zdim in ds.variables else np.arange(u.sizes[zdim], dtype=float)
        if depth_average and z.size > 1:
            zs = np.sort(z)
            # Layer boundaries at level mid-points; the top one never above the surface.
            edges = np.concatenate([[max(zs[0] - (zs[1] - zs[0]) / 2, 0.0)], (zs[1:] + zs[:-1]) / 2, [zs[-1] + (zs[-1] - zs[-2]) / 2]])
            thick = np.diff(edges)[np.argsort(np.argsort(z))]
            w = _xarray().DataArray(thick, dims=(zdim,))
            u = (u * w).sum(zdim, skipna=True) / w.where(u.notnull()).sum(zdim)
            v = (v * w).sum(zdim, skipna=True) / w.where(v.notnull()).sum(zdim)
        else:
            k = int(np.argmin(z)) if depth is None else int(np.argmin(np.abs(z - abs(float(depth)))))
            if depth is not None and z.size > 1 and abs(z[k] - abs(depth)) > np.max(np.abs(np.diff(z))):
                raise DataFormatError(f"{path}: no level near depth {depth} m (levels {z.min():g}..{z.max():g} m)")
            u = u.isel({zdim: k})
            v = v.isel({zdim: k})

    # -- time ----------------------------------------------------------------------------------
    if "time" in roles:
        tdim = roles["time"]
        times = _seconds(_coord(ds, tdim, path), time_origin, path, ds[tdim].attrs.get("units"))
    else:
        tdim = None
        times = np.zeros(1)
    order = ["_time", ydim, xdim]
    u = u.rename({tdim: "_time"}) if tdim else u.expand_dims("_time")
    v = v.rename({tdim: "_time"}) if tdim else v.expand_dims("_time")
    # Size-1 dimensions we could not classify are squeezed away.
    extra = [d for d in u.dims if d not in order]
    u, v = u.isel({d: 0 for d in extra}), v.isel({d: 0 for d in extra})
    if u.size > MAX_VALUES:
        raise DataFormatError(f"{path}: {u.size} velocity values per component is too many (at most {MAX_VALUES}); "
                              "cut the file to the area and mission time (e.g. with ncks or xarray)")
    uu = np.asarray(u.transpose(*order).values, dtype=float)
    vv = np.asarray(v.transpose(*order).values, dtype=float)
    if times.size > 1:
        times, uu, vv = _time_order(path, times, uu, vv)
    if times.size > 1:
        step = float(np.max(np.diff(times)))
        if times[0] > 1e-6:
            raise DataFormatError(f"{path}: data start {times[0]:g} s after mission start; set time_origin within the file's time range")
        if mission_time is not None and times[-1] < float(mission_time) - step:
            raise DataFormatError(
                f"{path}: data end {times[-1]:g} s after mission start, before the mission end {float(mission_time):g} s"
            )
        # Keep only the steps that matter (one before 0, one after the mission).
        lo = max(int(np.searchsorted(times, 0.0, side="right")) - 1, 0)
        hi = times.size if mission_time is None else min(int(np.searchsorted(times, float(mission_time))) + 1, times.size)
        times, uu, vv = times[lo:hi], uu[lo:hi], vv[lo:hi]

    # -- space ---------------------------------------------------------------------------------
    sy = _space_coord(ds, ydim, path)
    sx = _space_coord(ds, xdim, path)
    if not geographic:
        sy, sx = _metres(ds, ydim, path), _metres(ds, xdim, path)
    if sy.size > 1 and sy[0] > sy[-1]:
        sy, uu, vv = sy[::-1], uu[:, ::-1], vv[:, ::-1]
    if sx.size > 1 and sx[0] > sx[-1]:
        sx, uu, vv = sx[::-1], uu[:, :, ::-1], vv[:, :, ::-1]
    if (sx.size > 1 and np.any(np.diff(sx) <= 0)) or (sy.size > 1 and np.any(np.diff(sy) <= 0)):
        raise DataFormatError(f"{path}: coordinates {xdim!r}/{ydim!r} must be monotonic")
    xmin, ymin, xmax, ymax = map(float, bounds)
    if shape is None:
        shape = _default_shape(sx, sy, geographic, anchor, (xmin, ymin, xmax, ymax))
    ny, nx = shape
    gx, gy = np.meshgrid(np.linspace(xmin, xmax, nx), np.linspace(ymin, ymax, ny))
    if geographic:
        _check_degrees(path, xdim, sx, -180.0, 360.0)
        _check_degrees(path, ydim, sy, -90.0, 90.0)
        qx, qy = LocalProjection(anchor).to_lonlat(gx, gy)
        # The area's longitudes in the file's convention (0..360 when it goes past 180 E,
        # else -180..180), so that a coverage message names longitudes that exist.
        qx = np.mod(qx, 360.0) if sx[-1] > 180.0 else np.mod(qx + 180.0, 360.0) - 180.0
    else:
        qx, qy = gx, gy
    tol_x = 1e-6 * max(1.0, float(np.abs(sx).max()))
    tol_y = 1e-6 * max(1.0, float(np.abs(sy).max()))
    if qx.min() < sx[0] - tol_x or qx.max() > sx[-1] + tol_x or qy.min() < sy[0] - tol_y or qy.max() > sy[-1] + tol_y:
        what = "lon/lat" if geographic else "x/y"
        raise DataFormatError(
            f"{path}: the grid ({what} {sx[0]:g}..{sx[-1]:g}, {sy[0]:g}..{sy[-1]:g}) does not cover the operating area "
            f"({what} {qx.min():g}..{qx.max():g}, {qy.min():g}..{qy.max():g}); check anchor and bounds"
        )
    for name, arr in ((uvar.name, uu), (vvar.name, vv)):
        if np.any(np.isinf(arr)):
            raise DataFormatError(f"{path}: variable {name!r} has infinite values; mark land with NaN or _FillValue")
    ug = _resample(uu, sy, sx, qy, qx)
    vg = _resample(vv, sy, sx, qy, qx)
    if np.all(np.isnan(ug)):
        raise DataFormatError(f"{path}: every velocity value over the operating area is missing (all land?)")
    water = np.isfinite(ug) & np.isfinite(vg)
    if water.mean() < MIN_WATER_FRACTION:
        raise DataFormatError(f"{path}: only {100 * water.mean():.2g} % of the operating area has velocity data "
                              f"(at least {100 * MIN_WATER_FRACTION:g} %); check the file's coverage and fill values")
    speed = float(np.hypot(ug[water], vg[water]).max())
    if speed > MAX_SPEED:
        raise DataFormatError(f"{path}: current speed reaches {speed:.3g} m/s over the area (more than "
                              f"{MAX_SPEED:g} m/s, faster than any ocean current); check the units and fill values")
    log.info("loaded currents from %s: %d times, grid %d x %d", path, times.size, ny, nx)
    _say_land(path, water)
    return GriddedCurrent(times, gx[0], gy[:, 0], ug, vg)


def _say_land(path: str | os.PathLike[str], water: NDArray[np.bool_]) -> None:
    """Say at load that the nodes without data are land (issue 23, item 3).

    ``water`` ``(nt, ny, nx)`` is True where the file has a current.  A node that
    is NaN / ``_FillValue`` at any time is land of the mission's land mask
    (:meth:`GriddedCurrent.land_mask`, merged by the scenario builder), and the
    scenario check and the planners see it as land.
    """
    dry = ~np.asarray(water, dtype=bool).reshape(-1, *water.shape[-2:]).all(axis=0)
    if dry.any():
        log.warning("%s: %d of %d nodes over the operating area have no current (NaN or _FillValue): "
                    "they are land, %.3g %% of the area", path, int(dry.sum()), dry.size, 100.0 * dry.mean())


def _check_degrees(path: str, dim: str, vals: FloatArray, lo: float, hi: float) -> None:
    """Longitudes in -180..360 (either CF convention), latitudes in -90..90 [degrees]."""
    if vals.size and (vals.min() < lo or vals.max() > hi):
        what = "longitude" if hi > 90.0 else "latitude"
        raise DataFormatError(f"{path}: {what} coordinate {dim!r} spans {vals.min():g}..{vals.max():g} degrees, "
                              f"outside {lo:g}..{hi:g}; write {what}s in degrees (e.g. 148.8 for 148.8 E)")


def _time_order(path: str, times: FloatArray, uu: FloatArray, vv: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The steps in increasing time: a CF time axis is monotonic (a descending one is reversed);
    a repeated time is an error unless its fields are the same (an overlap of joined files)."""
    d = np.diff(times)
    if np.all(d <= 0) and np.any(d < 0):
        times, uu, vv = times[::-1], uu[::-1], vv[::-1]
        d = np.diff(times)
    if np.any(d < 0):
        k = int(np.flatnonzero(d < 0)[0]) + 1
        raise DataFormatError(f"{path}: the time coordinate is not monotonic (step {k} at {times[k]:g} s comes after "
                              f"{times[k - 1]:g} s); sort the file by time")
    same = np.flatnonzero(d == 0)
    if same.size:
        for k in same.tolist():
            if not (np.array_equal(uu[k], uu[k + 1], equal_nan=True)
                    and np.array_equal(vv[k], vv[k + 1], equal_nan=True)):
                raise DataFormatError(f"{path}: time {times[k]:g} s appears twice (steps {k} and {k + 1}) with "
                                      "different currents; keep one of them")
        keep = np.concatenate([[True], d > 0])
        log.info("%s: %d repeated time step(s) with the same current dropped", path, int(same.size))
        times, uu, vv = times[keep], uu[keep], vv[keep]
    return times, uu, vv


def _default_shape(
    sx: FloatArray, sy: FloatArray, geographic: bool, anchor: GeoAnchor, bounds: tuple[float, float, float, float]
) -> tuple[int, int]:
    xmin, ymin, xmax, ymax = bounds
    if geographic:
        # Node spacing in metres near the anchor (projection, not a flat-earth shortcut).
        proj = LocalProjection(anchor)
        dlon = float(np.median(np.diff(sx))) if sx.size > 1 else 1.0
        dlat = float(np.median(np.diff(sy))) if sy.size > 1 else 1.0
        lon0, lat0 = proj.to_lonlat((xmin + xmax) / 2, (ymin + ymax) / 2)
        ex, _ = proj.to_local(lon0 + dlon, lat0)
        _, ey = proj.to_local(lon0, lat0 + dlat)
        cx, cy = proj.to_local(lon0, lat0)
        hx, hy = abs(float(ex - cx)), abs(float(ey - cy))
    else:
        hx = float(np.median(np.diff(sx))) if sx.size > 1 else xmax - xmin
        hy = float(np.median(np.diff(sy))) if sy.size > 1 else ymax - ymin
    nx = int(np.clip(np.ceil((xmax - xmin) / max(hx, 1e-9)) + 1, 2, 400))
    ny = int(np.clip(np.ceil((ymax - ymin) / max(hy, 1e-9)) + 1, 2, 400))
    return ny, nx


def write_currents(
    field: CurrentField,
    path: str | os.PathLike[str],
    *,
    anchor: GeoAnchor | Sequence[float],
    bounds: Sequence[float],
    shape: tuple[int, int] = (101, 101),
    times: ArrayLike = (0.0,),
    time_origin: str = "2024-01-01T00:00:00",
    land: Any = None,
    names: tuple[str, str] = ("uo", "vo"),
    depth: float | None = None,
) -> None:
    """Write ``field`` to a CF-1.8 NetCDF file on a regular lon/lat grid.

    The lon/lat grid of ``shape = (nlat, nlon)`` nodes spans the operating
    area ``bounds`` [m] around ``anchor`` plus one node spacing on every
    side (so :func:`load_currents` finds it covering).  Velocities are
    ``field`` at the local position of each node, in m s-1, with CF standard
    names; nodes on land of ``land`` (a LandMask, optional) are NaN (written
    as ``_FillValue``).  ``times`` [s since mission start] are written as
    ``seconds since time_origin``.  ``depth`` [m] adds a one-level depth
    dimension.
    """
    xr = _xarray()
    anc = _as_anchor(anchor)
    proj = LocalProjection(anc)
    xmin, ymin, xmax, ymax = map(float, bounds)
    bx = np.array([xmin, xmax, xmax, xmin, (xmin + xmax) / 2, (xmin + xmax) / 2, xmin, xmax])
    by = np.array([ymin, ymin, ymax, ymax, ymin, ymax, (ymin + ymax) / 2, (ymin + ymax) / 2])
    blon, blat = proj.to_lonlat(bx, by)
    nlat, nlon = shape
    if nlat < 2 or nlon < 2:
        raise ValueError(f"write_currents shape must be at least (2, 2), got {shape}")
    dlon = (blon.max() - blon.min()) / (nlon - 3) if nlon > 3 else (blon.max() - blon.min())
    dlat = (blat.max() - blat.min()) / (nlat - 3) if nlat > 3 else (blat.max() - blat.min())
    lon = np.linspace(blon.min() - dlon, blon.max() + dlon, nlon)
    lat = np.linspace(blat.min() - dlat, blat.max() + dlat, nlat)
    glon, glat = np.meshgrid(lon, lat)
    gx, gy = proj.to_local(glon, glat)
    ts = np.atleast_1d(np.asarray(times, dtype=float))
    u, v = field.velocity(ts[:, None, None], gx[None], gy[None])
    if land is not None:
        dry = ~land.is_water(gx, gy) & (gx >= land.bounds[0]) & (gx <= land.bounds[2]) & (gy >= land.bounds[1]) & (gy <= land.bounds[3])
        u = np.where(dry, np.nan, u)
        v = np.where(dry, np.nan, v)
    dims: tuple[str, ...] = ("time", "lat", "lon")
    if depth is not None:
        u, v = u[:, None], v[:, None]
        dims = ("time", "depth", "lat", "lon")
    attrs_u = {"standard_name": "eastward_sea_water_velocity", "units": "m s-1", "long_name": "eastward current"}
    attrs_v = {"standard_name": "northward_sea_water_velocity", "units": "m s-1", "long_name": "northward current"}
    coords: dict[str, Any] = {
        "time": ("time", np.datetime64(time_origin, "ns") + np.round(ts * 1e9).astype("timedelta64[ns]"), {"standard_name": "time", "axis": "T"}),
        "lat": ("lat", lat, {"standard_name": "latitude", "units": "degrees_north", "axis": "Y"}),
        "lon": ("lon", lon, {"standard_name": "longitude", "units": "degrees_east", "axis": "X"}),
    }
    if depth is not None:
        coords["depth"] = ("depth", [float(depth)], {"standard_name": "depth", "units": "m", "positive": "down", "axis": "Z"})
    ds = xr.Dataset(
        {names[0]: (dims, u.astype(np.float32), attrs_u), names[1]: (dims, v.astype(np.float32), attrs_v)},
        coords=coords,
        attrs={"Conventions": "CF-1.8", "title": "uuvplan current field", "source": "uuvplan.env.netcdf.write_currents"},
    )
    encoding = {
        names[0]: {"_FillValue": np.float32(-9999.0)},
        names[1]: {"_FillValue": np.float32(-9999.0)},
        "time": {"units": f"seconds since {time_origin}", "dtype": "float64"},
    }
    ds.to_netcdf(os.fspath(path), encoding=encoding)

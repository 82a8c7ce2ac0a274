"""NetCDF time and longitude axes (issue 23, item 13): nothing is silently guessed or dropped."""

from __future__ import annotations

import re

import numpy as np
import pytest

xr = pytest.importorskip("xarray")
pytest.importorskip("netCDF4")

from uuvplan.env.netcdf import load_currents  # noqa: E402
from uuvplan.errors import DataFormatError  # noqa: E402
from uuvplan.geo import GeoAnchor  # noqa: E402

BOUNDS = (0.0, 0.0, 5000.0, 5000.0)
ANCHOR = GeoAnchor(148.78, -20.2)  # an area at 148.78 E (the Whitsundays)
LON = np.linspace(148.77, 148.84, 8)
LAT = np.linspace(-20.21, -20.15, 7)


def _write(tmp_path, *, times, u=None, time_attrs=None, lon=LON, name="c.nc"):
    nt = len(times)
    uu = np.full((nt, LAT.size, lon.size), 0.2) if u is None else np.asarray(u, dtype=float)
    ds = xr.Dataset(
        {"u": (("time", "lat", "lon"), uu, {"units": "m/s"}),
         "v": (("time", "lat", "lon"), np.zeros_like(uu), {"units": "m/s"})},
        coords={"time": ("time", np.asarray(times), {} if time_attrs is None else time_attrs),
                "lat": ("lat", LAT, {"units": "degrees_north"}),
                "lon": ("lon", np.asarray(lon, dtype=float), {"units": "degrees_east"})},
    )
    path = tmp_path / name
    ds.to_netcdf(path)
    return path


def _load(path, **kw):
    return load_currents(path, anchor=ANCHOR, bounds=BOUNDS, **kw)


def test_duplicate_times_with_different_currents_are_an_error(tmp_path):
    u = np.full((3, LAT.size, LON.size), 0.2)
    u[2] = 0.5  # the second 3600 s step says something else
    path = _write(tmp_path, times=[0.0, 3600.0, 3600.0], u=u, time_attrs={"units": "s"})
    with pytest.raises(DataFormatError, match=r"time 3600 s appears twice \(steps 1 and 2\) with different currents"):
        _load(path)


def test_duplicate_times_with_the_same_current_are_one_step(tmp_path):
    path = _write(tmp_path, times=[0.0, 3600.0, 3600.0, 7200.0], time_attrs={"units": "s"})
    grid = _load(path, mission_time=7200.0)
    assert grid.times.tolist() == [0.0, 3600.0, 7200.0]


def test_time_without_units_is_not_taken_for_seconds(tmp_path):
    path = _write(tmp_path, times=[0.0, 1.0, 2.0])  # hours? days? not said
    with pytest.raises(DataFormatError, match="the time coordinate has no 'units' attribute"):
        _load(path)


def test_a_descending_time_axis_is_read_in_time_order(tmp_path):
    times = np.array(["2024-05-01T12:00", "2024-05-01T06:00", "2024-05-01T00:00"], dtype="datetime64[ns]")
    u = np.stack([np.full((LAT.size, LON.size), s) for s in (0.3, 0.2, 0.1)])
    path = _write(tmp_path, times=times, u=u)
    grid = _load(path, mission_time=12 * 3600.0)
    assert grid.times.tolist() == [0.0, 6 * 3600.0, 12 * 3600.0]  # origin: the earliest time
    assert grid.velocity(0.0, 2500.0, 2500.0)[0] == pytest.approx(0.1)
    assert grid.velocity(12 * 3600.0, 2500.0, 2500.0)[0] == pytest.approx(0.3)


def test_a_shuffled_time_axis_is_an_error(tmp_path):
    path = _write(tmp_path, times=[0.0, 7200.0, 3600.0], time_attrs={"units": "s"})
    with pytest.raises(DataFormatError, match="not monotonic"):
        _load(path)


def test_longitudes_above_360_are_an_error(tmp_path):
    path = _write(tmp_path, times=[0.0], lon=LON + 360.0, time_attrs={"units": "s"})
    with pytest.raises(DataFormatError, match=r"longitude coordinate 'lon' spans 508\.77\.\.508\.84 degrees, "
                                              r"outside -180\.\.360"):
        _load(path)


def test_latitudes_beyond_the_poles_are_an_error(tmp_path):
    ds = xr.Dataset(
        {"u": (("lat", "lon"), np.full((LAT.size, LON.size), 0.1), {"units": "m/s"}),
         "v": (("lat", "lon"), np.zeros((LAT.size, LON.size)), {"units": "m/s"})},
        coords={"lat": ("lat", LAT * 10.0, {"units": "degrees_north"}),
                "lon": ("lon", LON, {"units": "degrees_east"})},
    )
    path = tmp_path / "lat.nc"
    ds.to_netcdf(path)
    with pytest.raises(DataFormatError, match="latitude coordinate 'lat' spans"):
        _load(path)


def test_0_to_360_longitudes_still_read(tmp_path):
    """A file in the 0..360 convention over an area west of Greenwich (lon -10 = 350)."""
    anchor = GeoAnchor(-10.0, 54.0)
    lon = np.linspace(349.99, 350.1, 8)
    lat = np.linspace(53.99, 54.06, 7)
    ds = xr.Dataset(
        {"u": (("lat", "lon"), np.full((7, 8), 0.25), {"units": "m/s"}),
         "v": (("lat", "lon"), np.zeros((7, 8)), {"units": "m/s"})},
        coords={"lat": ("lat", lat, {"units": "degrees_north"}), "lon": ("lon", lon, {"units": "degrees_east"})},
    )
    path = tmp_path / "w.nc"
    ds.to_netcdf(path)
    grid = load_currents(path, anchor=anchor, bounds=BOUNDS)
    assert grid.velocity(0.0, 2500.0, 2500.0)[0] == pytest.approx(0.25)


def test_the_coverage_error_names_longitudes_that_exist(tmp_path):
    """A grid at 151 W (a valid file, the wrong place): the message gives the area at 148.78 E,
    not a longitude shifted to -211.22."""
    path = _write(tmp_path, times=[0.0], lon=LON - 300.0, time_attrs={"units": "s"})
    with pytest.raises(DataFormatError) as info:
        _load(path)
    msg = str(info.value)
    assert "does not cover the operating area" in msg
    area = re.search(r"operating area \(lon/lat (-?[\d.]+)\.\.(-?[\d.]+),", msg)
    assert area is not None, msg
    lo, hi = float(area.group(1)), float(area.group(2))
    assert 148.7 < lo < hi < 148.9, msg

"""NetCDF currents (issue 7): round trip, land, units, depth, errors."""

import numpy as np
import pytest

xr = pytest.importorskip("xarray")
pytest.importorskip("netCDF4")

from uuvplan.env.currents import UniformCurrent, VortexField  # noqa: E402
from uuvplan.env.gridded import GriddedCurrent  # noqa: E402
from uuvplan.env.landmask import LandMask  # noqa: E402
from uuvplan.env.netcdf import load_currents, write_currents  # noqa: E402
from uuvplan.errors import DataFormatError  # noqa: E402
from uuvplan.geo import GeoAnchor  # noqa: E402

BOUNDS = (0.0, 0.0, 10_000.0, 10_000.0)
ANCHOR = GeoAnchor(10.0, 54.0)
SQUARE = np.array([[4000.0, 4000.0], [6000.0, 4000.0], [6000.0, 6000.0], [4000.0, 6000.0]])


def test_roundtrip_matches_analytic(tmp_path):
    field = VortexField.random(np.random.default_rng(3), BOUNDS)
    times = np.arange(0.0, 3601.0, 300.0)
    path = tmp_path / "c.nc"
    write_currents(field, path, anchor=ANCHOR, bounds=BOUNDS, shape=(121, 121), times=times)
    grid = load_currents(path, anchor=ANCHOR, bounds=BOUNDS, mission_time=3600.0)
    assert isinstance(grid, GriddedCurrent)
    assert grid.times[0] == 0.0 and grid.times[-1] == 3600.0
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 10_000, 3000), rng.uniform(0, 10_000, 3000)
    t = rng.choice(times, 3000)  # at the file's times: spatial interpolation error only
    err = np.hypot(*np.subtract(grid.velocity(t, x, y), field.velocity(t, x, y)))
    assert err.max() < 0.05
    assert grid.land_mask() is None


def test_land_cell_is_land(tmp_path):
    land = LandMask.from_polygons([SQUARE], BOUNDS, (200, 200))
    path = tmp_path / "land.nc"
    write_currents(UniformCurrent(0.3, -0.1), path, anchor=ANCHOR, bounds=BOUNDS, shape=(81, 81), land=land)
    grid = load_currents(path, anchor=ANCHOR, bounds=BOUNDS)
    mask = grid.land_mask()
    assert mask is not None
    assert not mask.is_water(5000.0, 5000.0)
    assert mask.is_water(1000.0, 1000.0)
    u, v = grid.velocity(0.0, [5000.0, 1000.0], [5000.0, 1000.0])
    assert (u[0], v[0]) == (0.0, 0.0)
    assert u[1] == pytest.approx(0.3, abs=1e-6) and v[1] == pytest.approx(-0.1, abs=1e-6)


def _dataset(u, v, *, names=("u", "v"), units="m/s", lon=None, lat=None, depth=None, std=False):
    lon = np.linspace(9.99, 10.16, 12) if lon is None else lon
    lat = np.linspace(53.99, 54.1, 10) if lat is None else lat
    dims = ("time", "lat", "lon") if depth is None else ("time", "depth", "lat", "lon")
    shape = (2, len(lat), len(lon)) if depth is None else (2, len(depth), len(lat), len(lon))
    attrs_u = {"units": units} if units else {}
    attrs_v = dict(attrs_u)
    if std:
        attrs_u["standard_name"] = "eastward_sea_water_velocity"
        attrs_v["standard_name"] = "northward_sea_water_velocity"
    coords = {
        "time": np.array(["2024-05-01T00:00", "2024-05-01T06:00"], dtype="datetime64[ns]"),
        "lat": ("lat", lat, {"units": "degrees_north"}),
        "lon": ("lon", lon, {"units": "degrees_east"}),
    }
    if depth is not None:
        coords["depth"] = ("depth", np.asarray(depth, float), {"units": "m", "positive": "down"})
    return xr.Dataset(
        {names[0]: (dims, np.broadcast_to(u, shape).copy(), attrs_u), names[1]: (dims, np.broadcast_to(v, shape).copy(), attrs_v)},
        coords=coords,
    )


@pytest.mark.parametrize("names", [("u", "v"), ("uo", "vo"), ("water_u", "water_v"), ("east", "north")])
def test_variable_discovery_and_cm_per_s(tmp_path, names):
    path = tmp_path / "d.nc"
    _dataset(50.0, -20.0, names=names, units="cm s-1", std=names == ("east", "north")).to_netcdf(path)
    grid = load_currents(path, anchor=ANCHOR, bounds=BOUNDS, mission_time=6 * 3600.0)
    u, v = grid.velocity(1000.0, 5000.0, 5000.0)
    assert u == pytest.approx(0.5) and v == pytest.approx(-0.2)
    assert grid.times[-1] == 6 * 3600.0


def test_depth_level_and_average(tmp_path):
    path = tmp_path / "z.nc"
    u = np.array([1.0, 2.0, 4.0])[None, :, None, None]
    _dataset(u, 0 * u, depth=[0.0, 10.0, 30.0]).to_netcdf(path)
    assert load_currents(path, anchor=ANCHOR, bounds=BOUNDS).velocity(0, 10, 10)[0] == pytest.approx(1.0)
    assert load_currents(path, anchor=ANCHOR, bounds=BOUNDS, depth=12.0).velocity(0, 10, 10)[0] == pytest.approx(2.0)
    # Thickness weights from level mid-points: 5, 15, 20 m.
    avg = load_currents(path, anchor=ANCHOR, bounds=BOUNDS, depth_average=True).velocity(0, 10, 10)[0]
    assert avg == pytest.approx((5 * 1 + 15 * 2 + 20 * 4) / 40)


def test_projected_xy_in_metres(tmp_path):
    xs = np.linspace(-100.0, 10_100.0, 21)
    gx, gy = np.meshgrid(xs, xs)
    ds = xr.Dataset(
        {"u": (("y", "x"), 1e-4 * gx, {"units": "m/s"}), "v": (("y", "x"), 1e-4 * gy, {"units": "m/s"})},
        coords={"x": ("x", xs, {"units": "m"}), "y": ("y", xs, {"units": "m"})},
    )
    path = tmp_path / "xy.nc"
    ds.to_netcdf(path)
    grid = load_currents(path, anchor=ANCHOR, bounds=BOUNDS)
    u, v = grid.velocity(123.0, 2500.0, 7500.0)
    assert u == pytest.approx(0.25) and v == pytest.approx(0.75)


def test_error_no_velocity_variables(tmp_path):
    path = tmp_path / "bad.nc"
    _dataset(1.0, 1.0, names=("temp", "salt")).to_netcdf(path)
    with pytest.raises(DataFormatError, match="no usable velocity"):
        load_currents(path, anchor=ANCHOR, bounds=BOUNDS)


def test_error_grid_not_covering_area(tmp_path):
    path = tmp_path / "small.nc"
    _dataset(1.0, 1.0, lon=np.linspace(10.0, 10.05, 5), lat=np.linspace(54.0, 54.05, 5)).to_netcdf(path)
    with pytest.raises(DataFormatError, match="does not cover"):
        load_currents(path, anchor=ANCHOR, bounds=BOUNDS)


def test_error_mission_time_not_covered(tmp_path):
    path = tmp_path / "short.nc"
    _dataset(1.0, 1.0).to_netcdf(path)
    with pytest.raises(DataFormatError, match="mission end"):
        load_currents(path, anchor=ANCHOR, bounds=BOUNDS, mission_time=14 * 3600.0)
    with pytest.raises(DataFormatError, match="after mission start"):
        load_currents(path, anchor=ANCHOR, bounds=BOUNDS, time_origin="2024-04-30T00:00")


@pytest.mark.parametrize("units", ["knots", "furlongs", None])
def test_error_unknown_units(tmp_path, units):
    path = tmp_path / "units.nc"
    _dataset(1.0, 1.0, units=units).to_netcdf(path)
    with pytest.raises(DataFormatError, match="units"):
        load_currents(path, anchor=ANCHOR, bounds=BOUNDS)


def test_error_missing_file(tmp_path):
    with pytest.raises(DataFormatError):
        load_currents(tmp_path / "nope.nc", anchor=ANCHOR, bounds=BOUNDS)

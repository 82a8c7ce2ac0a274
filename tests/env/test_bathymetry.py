"""Bathymetry (issue 12): seabed models against hand-computed values, the scenario's
[bathymetry] section, depth-limited stations, paths, flights and exports, bad input."""

from __future__ import annotations

import csv
import logging
import math
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from uuvplan.cli import main
from uuvplan.env.bathymetry import DepthLimit, FlatSeabed, ShelfSeabed, load_seabed, seabed_contact
from uuvplan.env.landmask import LandMask
from uuvplan.errors import DataFormatError, ScenarioError
from uuvplan.geo import GeoAnchor
from uuvplan.path.depth import limit_depth
from uuvplan.scenario import build_world, default_scenario

netCDF4 = pytest.importorskip("netCDF4")
xr = pytest.importorskip("xarray")

ANCHOR = GeoAnchor(148.71, -20.39)
LON = np.array([148.7, 148.8, 148.9])
LAT = np.array([-20.4, -20.3, -20.2])
#: elevation[lat, lon] [m], negative below sea level (GEBCO's convention).
ELEVATION = -np.array([[10.0, 20.0, 30.0], [40.0, 50.0, 60.0], [70.0, 80.0, 90.0]])
AREA = (0.0, 0.0, 15_000.0, 15_000.0)  # ~0.14 deg square north-east of the anchor: inside the grid


def write_gebco(path: Path, elevation=ELEVATION, *, lon=LON, lat=LAT, units="m", name="elevation",
                xy: bool = False) -> Path:
    """A tiny GEBCO-style file written with netCDF4 directly (not with the code under test)."""
    with netCDF4.Dataset(path, "w") as ds:
        xdim, ydim = ("x", "y") if xy else ("lon", "lat")
        ds.createDimension(ydim, len(lat))
        ds.createDimension(xdim, len(lon))
        vx = ds.createVariable(xdim, "f8", (xdim,))
        vy = ds.createVariable(ydim, "f8", (ydim,))
        vx[:], vy[:] = lon, lat
        if xy:
            vx.units = vy.units = "m"
        else:
            vx.units, vy.units = "degrees_east", "degrees_north"
            vx.standard_name, vy.standard_name = "longitude", "latitude"
        var = ds.createVariable(name, "f4", (ydim, xdim), fill_value=-32767.0)
        if units is not None:
            var.units = units
        var.long_name = "Elevation relative to sea level"
        var[:] = np.ma.masked_invalid(np.asarray(elevation, dtype=float))
    return path


def local(lon, lat):
    return ANCHOR.projection().to_local(lon, lat)


# -- GEBCO-style NetCDF: hand-computed bilinear values -------------------------------------------
@pytest.mark.parametrize(("lon", "lat", "depth"), [
    (148.75, -20.35, 30.0),                   # centre of the SW cell: mean of 10, 20, 40, 50
    (148.8, -20.25, 65.0),                    # on a node column, half-way between 50 and 80
    (148.825, -20.3, 52.5),                   # on a node row, a quarter of the way from 50 to 60
    (148.73, -20.34, 31.0),                   # fx 0.3, fy 0.6: .28*10 + .12*20 + .42*40 + .18*50
    (148.8, -20.3, 50.0),                     # a node
])
def test_gebco_file_is_bilinear_in_lon_lat(tmp_path, lon, lat, depth):
    seabed = load_seabed(write_gebco(tmp_path / "g.nc"), bounds=AREA, anchor=ANCHOR)
    x, y = local(lon, lat)
    assert float(seabed.depth_at(x, y)) == pytest.approx(depth, abs=1e-6)


def test_gebco_file_agrees_with_xarray_interp(tmp_path):
    path = write_gebco(tmp_path / "g.nc")
    seabed = load_seabed(path, bounds=AREA, anchor=ANCHOR)
    rng = np.random.default_rng(5)
    x, y = rng.uniform(0, 15_000, 200), rng.uniform(0, 15_000, 200)
    lon, lat = ANCHOR.projection().to_lonlat(x, y)
    with xr.open_dataset(path) as ds:
        ref = -ds["elevation"].interp(lon=xr.DataArray(lon), lat=xr.DataArray(lat)).values
    np.testing.assert_allclose(seabed.depth_at(x, y), ref, atol=1e-6)


def test_projected_xy_file_and_positive_depth_variable(tmp_path):
    xs, ys = np.array([-100.0, 8000.0, 16000.0]), np.array([-100.0, 16000.0])
    depth = np.array([[10.0, 20.0, 30.0], [50.0, 60.0, 70.0]])
    path = write_gebco(tmp_path / "xy.nc", depth, lon=xs, lat=ys, name="depth", xy=True)
    seabed = load_seabed(path, bounds=AREA)
    # x = 4000: 4100/8100 of the way from -100 to 8000; y = 7950: half-way
    fx, fy = 4100.0 / 8100.0, 0.5
    want = (1 - fx) * (1 - fy) * 10 + fx * (1 - fy) * 20 + (1 - fx) * fy * 50 + fx * fy * 60
    assert float(seabed.depth_at(4000.0, 7950.0)) == pytest.approx(want, abs=1e-9)


@pytest.mark.parametrize(("kind", "match"), [
    ("nan", "2 missing"),
    ("small", "covers lon"),
    ("feet", "units 'feet'"),
    ("no-units", "units None"),
    ("no-variable", "no seabed variable"),
    ("not-netcdf", "not a readable NetCDF"),
])
def test_bad_seabed_files_are_one_line_errors(tmp_path, kind, match):
    path = tmp_path / f"{kind}.nc"
    if kind == "nan":
        elev = ELEVATION.copy()
        elev[0, 0] = elev[1, 1] = np.nan
        write_gebco(path, elev)
    elif kind == "small":
        write_gebco(path, lon=np.array([148.7, 148.75, 148.78]))
    elif kind == "feet":
        write_gebco(path, units="feet")
    elif kind == "no-units":
        write_gebco(path, units=None)
    elif kind == "no-variable":
        write_gebco(path, name="temperature")
    else:
        path.write_text("not netcdf")
    with pytest.raises(DataFormatError, match=match) as info:
        load_seabed(path, bounds=AREA, anchor=ANCHOR)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


# -- the analytic models ------------------------------------------------------------------------
def test_flat_and_depth_limit():
    limit = DepthLimit(FlatSeabed(40.0), clearance=5.0)
    assert np.all(limit([0.0, 1.0], [2.0, 3.0]) == 35.0)
    assert float(DepthLimit(FlatSeabed(3.0), clearance=5.0)(0.0, 0.0)) == 0.0  # shallower than the clearance
    with pytest.raises(ScenarioError, match="clearance"):
        DepthLimit(FlatSeabed(40.0), clearance=-1.0)


def test_shelf_follows_the_distance_to_land():
    water = np.ones((20, 40), dtype=bool)
    water[:, :4] = False  # a straight coast along the west edge
    water[15:, 30:] = False  # and a block in the north-east
    land = LandMask(water, (0.0, 0.0, 4000.0, 2000.0))
    shelf = ShelfSeabed(land, shore_depth=5.0, max_depth=65.0, shelf_width=1500.0)
    # Reference: brute-force distance from each water cell centre to every land cell centre.
    xs = (np.arange(40) + 0.5) * 100.0
    ys = (np.arange(20) + 0.5) * 100.0
    gx, gy = np.meshgrid(xs, ys)
    lx, ly = gx[~water], gy[~water]
    for r, c in [(10, 4), (10, 10), (2, 25), (14, 29), (5, 39)]:
        d = np.hypot(lx - gx[r, c], ly - gy[r, c]).min()
        want = 5.0 + 60.0 * min(1.0, d / 1500.0)
        assert float(shelf.depth_at(gx[r, c], gy[r, c])) == pytest.approx(want, abs=1e-9)
    # bilinear between cell centres (x = 1000 m: 650 m from the nearest land cell centre at 350 m)
    assert float(shelf.depth_at(1000.0, 1050.0)) == pytest.approx(5.0 + 60.0 * 650.0 / 1500.0, abs=1e-9)
    open_sea = ShelfSeabed(LandMask.all_water((0, 0, 1000, 1000), (10, 10)), 5.0, 65.0, 1500.0)
    assert np.all(open_sea.depth_at([1.0, 999.0], [500.0, 3.0]) == 65.0)


def test_limit_depth_and_seabed_contact():
    limit = DepthLimit(FlatSeabed(20.0), clearance=5.0)
    pts = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 30.0], [20.0, 0.0, 12.0]])
    assert limit_depth(pts, None) is pts
    out = limit_depth(pts, limit)
    np.testing.assert_array_equal(out[:, 2], [10.0, 15.0, 12.0])
    np.testing.assert_array_equal(pts[:, 2], [10.0, 30.0, 12.0])  # the input is not changed
    seabed = FlatSeabed(20.0)
    # segment 0 goes from 10 m to 30 m (touches 20 m half-way), segment 1 from 30 m up to 12 m
    np.testing.assert_array_equal(seabed_contact(pts, seabed), [True, True])
    np.testing.assert_array_equal(seabed_contact(out, seabed), [False, False])
    np.testing.assert_array_equal(seabed_contact(out, seabed, clearance=6.0), [True, True])


# -- scenario ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small():
    return default_scenario().replace(area={"nx": 200, "ny": 200})


def test_no_bathymetry_is_todays_world(small):
    a, b = build_world(small), build_world(small.replace(bathymetry={"kind": "none", "clearance": 7.0}))
    assert b.seabed is None and b.depth_limit is None
    np.testing.assert_array_equal(a.network.anchors, b.network.anchors)
    assert small.to_dict()["bathymetry"] == {"kind": "none", "clearance": 5.0}


def test_random_stations_are_above_the_seabed(small):
    s = small.replace(bathymetry={"kind": "shelf"})
    plain, w = build_world(small), build_world(s)
    a = w.network.anchors
    np.testing.assert_array_equal(a[:, :2], plain.network.anchors[:, :2])  # only the depths change
    # z ~ U(0, depth) rescaled to the limit: the same fraction of the water column
    seabed = 10.0 + 50.0 * np.minimum(1.0, w.land.distance_to_land()[
        (a[:, 1] // 50).astype(int), (a[:, 0] // 50).astype(int)] / 2000.0)
    assert np.all(a[:, 2] <= seabed - 5.0 + 1.0)  # cell value vs bilinear: within a metre here
    at_anchor = w.depth_limit(a[:, 0], a[:, 1])
    assert np.all(a[:, 2] <= at_anchor + 1e-9)
    # the same fraction of the water column as z ~ U(0, area.depth); a drifting station's
    # limit is the least over its reach, so its fraction of the anchor's limit can only be lower
    fraction, old = a[:, 2] / at_anchor, plain.network.anchors[:, 2] / 1000.0
    fixed = w.network.bounds == 0
    assert fixed.sum() >= 5
    np.testing.assert_allclose(fraction[fixed], old[fixed], rtol=1e-12)
    assert np.all(fraction[~fixed] <= old[~fixed] + 1e-12)


def test_explicit_station_below_the_seabed_is_an_error(small):
    s = small.replace(coast={"source": "open"}, network={
        "n_stations": 3, "goal": 3, "stations": [[1000, 1000, 10, 0], [5000, 5000, 48, 5], [9000, 9000, 5, 0]]})
    build_world(s)  # no bathymetry: any depth in the volume
    with pytest.raises(ScenarioError, match=r"network\.stations\[1\]: station 2 at depth 48 m is below the seabed "
                                            r"less the clearance .* allowed 0\.\.45 m \(seabed 50 m"):
        build_world(s.replace(bathymetry={"kind": "flat", "flat": {"depth": 50.0}}))


def _cli(capsys, argv):
    capsys.readouterr()
    rc = main(argv)
    return rc, capsys.readouterr().err


def _scenario_file(tmp_path: Path, **changes) -> Path:
    data = default_scenario().replace(area={"nx": 100, "ny": 100}, coast={"source": "open"}).to_dict()
    for dotted, value in changes.items():
        *parents, key = dotted.split(".")
        node = data
        for p in parents:
            node = node.setdefault(p, {})
        node[key] = value
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(data))
    return path


@pytest.mark.parametrize(("changes", "field"), [
    ({"bathymetry.clearance": -1.0}, "bathymetry.clearance: must be in 0..11000 m, got -1"),
    ({"bathymetry.kind": "lava"}, "bathymetry.kind"),
    ({"bathymetry.kind": "flat", "bathymetry.flat.depth": 3.0}, "bathymetry.flat.depth"),
    ({"bathymetry.kind": "flat", "bathymetry.flat.depth": math.nan}, "bathymetry.flat.depth"),
    ({"bathymetry.kind": "netcdf"}, "bathymetry.netcdf.file"),
    ({"bathymetry.kind": "netcdf", "bathymetry.netcdf.file": "missing.nc"}, "missing.nc"),
    ({"bathymetry.kind": "shelf", "bathymetry.shelf.max_depth": 5.0}, "bathymetry.shelf.max_depth"),
    ({"bathymetry.depth": 5.0}, "bathymetry.depth: unknown key"),
    ({"bathymetry.kind": "flat", "bathymetry.flat.depth": 50.0,
      "network.n_stations": 2, "network.goal": 2,
      "network.stations": [[100.0, 100.0, 10.0, 0.0], [900.0, 900.0, 46.0, 0.0]]}, "station 2 at depth 46 m"),
])
def test_bad_bathymetry_is_a_one_line_error_exit_2(tmp_path, capsys, changes, field):
    rc, err = _cli(capsys, ["scenario", "check", str(_scenario_file(tmp_path, **changes))])
    assert rc == 2 and err.startswith("error: ") and err.count("\n") == 1, err
    assert field in err


def test_netcdf_seabed_file_relative_to_the_scenario(tmp_path, capsys):
    write_gebco(tmp_path / "gebco.nc")
    path = _scenario_file(tmp_path, **{
        "area.width": 15_000.0, "area.height": 15_000.0, "coast.anchor_lon": ANCHOR.lon,
        "coast.anchor_lat": ANCHOR.lat, "bathymetry.kind": "netcdf", "bathymetry.netcdf.file": "gebco.nc"})
    rc = main(["scenario", "check", str(path)])
    out = capsys.readouterr().out
    assert rc == 0 and "seabed    gebco.nc: 3 x 3 nodes" in out
    bad = _scenario_file(tmp_path, **{
        "area.width": 40_000.0, "area.height": 40_000.0, "coast.anchor_lon": ANCHOR.lon,
        "coast.anchor_lat": ANCHOR.lat, "bathymetry.kind": "netcdf", "bathymetry.netcdf.file": "gebco.nc"})
    rc, err = _cli(capsys, ["scenario", "check", str(bad)])
    assert rc == 2 and "covers lon" in err and err.count("\n") == 1


# -- a real mission: stations, flown and exported points above seabed - clearance -------------------
def _independent_shelf(world, shore=10.0, deep=60.0, width=2000.0):
    """The shelf model re-implemented: scipy's EDT of the water mask, xarray's bilinear interp."""
    from scipy import ndimage

    land = world.land
    dy, dx = land.cell_size[1], land.cell_size[0]
    dist = ndimage.distance_transform_edt(land.water, sampling=(dy, dx))
    ny, nx = land.shape
    da = xr.DataArray(shore + (deep - shore) * np.minimum(1.0, dist / width), dims=("y", "x"),
                      coords={"x": (np.arange(nx) + 0.5) * dx, "y": (np.arange(ny) + 0.5) * dy})

    def depth(x, y):
        x = np.clip(x, float(da.x[0]), float(da.x[-1]))
        y = np.clip(y, float(da.y[0]), float(da.y[-1]))
        return da.interp(x=xr.DataArray(x), y=xr.DataArray(y)).values

    return depth


def test_shelf_mission_respects_the_seabed(tmp_path, caplog):
    from uuvplan.export.formats import export_many
    from uuvplan.mission import MissionOptions, run_mission

    scenario = default_scenario().replace(
        area={"nx": 300, "ny": 300}, bathymetry={"kind": "shelf", "clearance": 5.0},
        mission={"time_budget": 4000.0}, obstacles={"moving_count": 0})
    options = MissionOptions(global_params={"pop_size": 12, "max_generations": 20},
                             local_params={"pop_size": 12, "max_generations": 15})
    result = run_mission(scenario, seed=1, options=options)
    world = build_world(scenario)
    depth = _independent_shelf(world)
    tol = 1e-6
    a = world.network.anchors
    assert np.all(a[:, 2] <= np.maximum(0.0, depth(a[:, 0], a[:, 1]) - 5.0) + tol)
    traj = np.asarray(result.trajectory)
    assert len(traj) > 100 and len(result.visits) >= 2
    assert np.all(traj[:, 3] <= np.maximum(0.0, depth(traj[:, 1], traj[:, 2]) - 5.0) + tol)
    assert not [c for c in result.collisions if c.kind == "seabed"]
    with caplog.at_level(logging.WARNING, logger="uuvplan.export"):
        files = export_many(result, "csv-local", tmp_path / "wp.csv", depth_limit=world.depth_limit)
    assert "synthetic" not in caplog.text
    rows = list(csv.DictReader(files[0].open()))
    z = np.array([float(r["z"]) for r in rows])
    x, y = np.array([float(r["x"]) for r in rows]), np.array([float(r["y"]) for r in rows])
    lim = np.maximum(0.0, depth(x, y) - 5.0)
    assert np.all(z <= lim + 1e-3)  # CSV carries 3 decimals
    np.testing.assert_allclose([float(r["depth_limit"]) for r in rows], lim, atol=1e-3)
    # the straight runs between waypoints stay above the limit too (checked every metre)
    for p, q in zip(np.column_stack([x, y, z])[:-1], np.column_stack([x, y, z])[1:], strict=True):
        f = np.linspace(0.0, 1.0, max(2, int(np.hypot(*(q - p)[:2])) + 1))[:, None]
        run = p + f * (q - p)
        assert np.all(run[:, 2] <= np.maximum(0.0, depth(run[:, 0], run[:, 1]) - 5.0) + 2e-3)
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="uuvplan.export"):
        plain = export_many(result, "csv-local", tmp_path / "plain.csv")  # no depth_limit: the recorded seabed
    assert "synthetic" not in caplog.text  # issue 23, item 1: the library rebuilds the seabed, as the CLI does
    assert plain[0].read_text() == files[0].read_text()


def test_flight_recorder_counts_seabed_contact(small):
    from uuvplan.mission.flight import FlightRecorder
    from uuvplan.path.problem import VehicleLimits

    world = build_world(small.replace(coast={"source": "open"}, obstacles={"static_count": 0, "moving_count": 0},
                                      bathymetry={"kind": "flat", "flat": {"depth": 30.0}}))
    rec = FlightRecorder(VehicleLimits(), 2.82)
    pts = np.array([[1000.0, 1000.0, 10.0], [1100.0, 1000.0, 29.0], [1200.0, 1000.0, 31.0], [1300.0, 1000.0, 20.0]])
    hits = rec.contacts(world, pts, np.array([0.0, 40.0, 80.0, 120.0]))
    # segment 1 reaches 31 m (below the 30 m seabed) and segment 2 starts there; segment 0 stays above
    assert [(c.kind, c.t) for c in hits] == [("seabed", 80.0), ("seabed", 120.0)]
    assert not rec.contacts(build_world(small.replace(coast={"source": "open"}, obstacles={
        "static_count": 0, "moving_count": 0})), pts, np.array([0.0, 40.0, 80.0, 120.0]))


def test_table_ii_trials_keep_stations_above_the_seabed(small):
    from uuvplan.scenario import perturb_network

    s = small.replace(bathymetry={"kind": "shelf", "shelf": {"max_depth": 30.0}})
    trial = perturb_network(s, np.random.default_rng(4), sigma=400.0, sigma_z=50.0)
    world = build_world(trial)  # explicit stations: each checked against the seabed at its anchor
    a = world.network.anchors
    assert np.all(a[:, 2] <= world.depth_limit(a[:, 0], a[:, 1]) + 1e-9)

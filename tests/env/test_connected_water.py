"""One notion of connected water (issue 23, item 3): the land mask's bodies of water, the
water graph, the planners and the flight recorder agree on which water is joined, and land
the scenario check did not see (a diagonal line, NaN cells of a NetCDF current) is refused."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from uuvplan.cli import main
from uuvplan.env.landmask import WATER_CONNECTIVITY, LandMask
from uuvplan.errors import InfeasibleProblemError, ScenarioError

BOUNDS = (0.0, 0.0, 400.0, 400.0)


def _diagonal_mask(n: int = 40, offset: int = 6) -> LandMask:
    """Water cut by a one-cell diagonal line of land (``col = row + offset``)."""
    water = np.ones((n, n), dtype=bool)
    for r in range(n - offset):
        water[r, r + offset] = False
    return LandMask(water, BOUNDS)


def _cell_centre(mask: LandMask, row: int, col: int) -> tuple[float, float]:
    dx, dy = mask.cell_size
    return mask.bounds[0] + (col + 0.5) * dx, mask.bounds[1] + (row + 0.5) * dy


def test_water_joined_only_at_a_corner_is_two_bodies():
    assert WATER_CONNECTIVITY == 4
    mask = _diagonal_mask()
    _, n = mask.water_bodies()
    assert n == 2
    # the two cells touching at the corner between land cells (5, 11) and (6, 12)
    a = _cell_centre(mask, 5, 12)
    b = _cell_centre(mask, 6, 11)
    labels, _ = mask.water_bodies()
    ra, ca, _ = mask.cell_index(*a)
    rb, cb, _ = mask.cell_index(*b)
    assert labels[ra, ca] != labels[rb, cb]
    # the segment test refuses that corner: the same notion
    corner = (mask.bounds[0] + 12 * mask.cell_size[0], mask.bounds[1] + 6 * mask.cell_size[1])
    assert not mask.segment_is_clear(np.array(a), np.array(corner))  # touches the corner: land
    assert not mask.segment_is_clear(np.array(a), np.array(b))


def test_random_stations_avoid_the_small_side_of_a_diagonal_line():
    mask = _diagonal_mask()
    big = _cell_centre(mask, 30, 2)
    small = _cell_centre(mask, 2, 30)
    assert mask.in_main_water(*big)
    assert not mask.in_main_water(*small)


@pytest.mark.parametrize("seed", range(6))
def test_water_graph_and_bodies_agree_on_random_masks(seed):
    # Salt-and-pepper land with many diagonal-only contacts; at the cell's resolution the
    # water graph joins two points exactly when the bodies of water say they are joined.
    rng = np.random.default_rng(seed)
    n = 24
    water = rng.random((n, n)) > 0.42
    mask = LandMask(water, (0.0, 0.0, float(n), float(n)))
    labels, _ = mask.water_bodies()
    rows, cols = np.nonzero(water)
    pick = rng.choice(rows.size, size=min(14, rows.size), replace=False)
    pts = np.column_stack([cols[pick] + 0.5, rows[pick] + 0.5])
    dist = mask.water_distances(pts, resolution=1.0, cache=False)
    body = labels[rows[pick], cols[pick]]
    same = body[:, None] == body[None, :]
    assert np.array_equal(np.isfinite(dist), same)


def test_flight_recorder_counts_the_corner_as_land():
    from uuvplan.mission.flight import FlightRecorder

    mask = _diagonal_mask()
    a = _cell_centre(mask, 5, 12)
    b = _cell_centre(mask, 6, 11)

    class _World:
        land = mask

        class obstacles:  # a stand-in namespace
            count = 0

        @staticmethod
        def seabed_contact(pts):
            return np.zeros(len(pts) - 1, dtype=bool)

    pts = np.array([[*a, 5.0], [*b, 5.0]])
    rec = FlightRecorder.__new__(FlightRecorder)
    hits = rec.contacts(_World, pts, np.array([0.0, 10.0]))
    assert [h.kind for h in hits] == ["land"]


def test_graph_planner_finds_no_way_across_a_diagonal_line():
    from uuvplan.path import LegProblem, plan_path

    mask = _diagonal_mask()
    start = np.array([*_cell_centre(mask, 30, 2), 0.0])
    goal = np.array([*_cell_centre(mask, 2, 30), 0.0])
    problem = LegProblem(start=start, goal=goal, land=mask)
    with pytest.raises(InfeasibleProblemError, match="no water route") as err:
        plan_path(problem, method="graph")
    assert "different bodies of water" in str(err.value)


def test_graph_planner_says_when_the_way_is_narrower_than_its_lattice():
    from uuvplan.path import LegProblem, plan_path
    from uuvplan.path.graph_planner import GraphParams

    mask = _narrows_mask()
    problem = LegProblem(start=np.array([500.0, 500.0, 0.0]), goal=np.array([1500.0, 1500.0, 0.0]), land=mask)
    with pytest.raises(InfeasibleProblemError) as err:
        plan_path(problem, method="graph", params=GraphParams(spacing=40.0))
    assert "share one body of water" in str(err.value) and "lattice spacing h = " in str(err.value)


# -- the scenario check -----------------------------------------------------------------------
def _run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def _one_line_error(rc: int, err: str, field: str) -> None:
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {field}"), err


def test_goal_beyond_a_one_pixel_diagonal_land_line_fails_the_check(tmp_path, capsys):
    from PIL import Image

    img = np.zeros((200, 200, 3), dtype=np.uint8)
    img[:] = (20, 60, 200)
    for k in range(200):
        img[k, k] = (200, 180, 90)  # image row 0 is north
    Image.fromarray(img).save(tmp_path / "diagonal.png")
    path = tmp_path / "s.toml"
    path.write_text("""
[coast]
source = "diagonal.png"
[area]
nx = 200
ny = 200
[network]
n_stations = 2
goal = 2
stations = [[2000.0, 2000.0, 10.0, 0.0], [8000.0, 8000.0, 10.0, 5.0]]
""", encoding="utf-8")  # the line is x + y = 10 km: the stations lie on its two sides
    rc, out, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, "network.goal")
    assert "ok" not in out


def _nan_wall_current(tmp_path, bounds):
    """A NetCDF current whose NaN (land) nodes form a wall over the full height at x ~ 5 km."""
    from uuvplan.env.currents import UniformCurrent
    from uuvplan.env.netcdf import write_currents
    from uuvplan.geo import GeoAnchor

    water = np.ones((140, 140), dtype=bool)
    water[:, 65:75] = False  # x = 4.5..5.5 km; the mask reaches past the file's edge nodes
    x0, y0, x1, y1 = bounds
    wall = LandMask(water, (x0 - 2000.0, y0 - 2000.0, x1 + 2000.0, y1 + 2000.0))
    path = tmp_path / "wall.nc"
    write_currents(UniformCurrent(0.1, 0.0), path, anchor=GeoAnchor(148.8, -20.3), bounds=bounds,
                   shape=(41, 41), times=np.array([0.0, 20000.0]), land=wall)
    return path


NAN_WALL_SCENARIO = """
[coast]
source = "open"
anchor_lon = 148.8
anchor_lat = -20.3
[area]
nx = 200
ny = 200
[current]
kind = "netcdf"
[current.netcdf]
file = "wall.nc"
[network]
n_stations = 2
goal = 2
stations = [[2000.0, 5000.0, 10.0, 0.0], [8500.0, 5000.0, 10.0, 5.0]]
"""


def test_goal_beyond_nan_current_cells_fails_the_check(tmp_path, capsys):
    pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    _nan_wall_current(tmp_path, (0.0, 0.0, 10_000.0, 10_000.0))
    path = tmp_path / "s.toml"
    path.write_text(NAN_WALL_SCENARIO, encoding="utf-8")
    rc, out, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, "network.goal")
    assert "ok" not in out


def test_goal_beyond_nan_current_cells_refuses_the_world(tmp_path):
    pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    from uuvplan.scenario import build_world, load_scenario

    _nan_wall_current(tmp_path, (0.0, 0.0, 10_000.0, 10_000.0))
    path = tmp_path / "s.toml"
    path.write_text(NAN_WALL_SCENARIO, encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"network\.goal"):
        build_world(load_scenario(path))


def test_nan_current_cells_are_said_to_be_land_at_load(tmp_path, caplog):
    pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    from uuvplan.env.netcdf import load_currents
    from uuvplan.geo import GeoAnchor

    bounds = (0.0, 0.0, 10_000.0, 10_000.0)
    path = _nan_wall_current(tmp_path, bounds)
    with caplog.at_level(logging.INFO, logger="uuvplan.env.netcdf"):
        grid = load_currents(path, anchor=GeoAnchor(148.8, -20.3), bounds=bounds)
    land = grid.land_mask()
    assert land is not None and 0.0 < land.water_fraction < 1.0
    said = [r.getMessage() for r in caplog.records if "land" in r.getMessage()]
    assert said, caplog.text
    assert "NaN" in said[0] and "%" in said[0]


# -- a channel narrower than the water graph's spacing ------------------------------------------
def _narrows_mask() -> LandMask:
    """Two basins of a 2 km square (10 m cells) joined by a straight channel one cell wide."""
    water = np.zeros((200, 200), dtype=bool)
    water[20:180, 10:90] = True
    water[20:180, 110:190] = True
    water[103, 90:110] = True  # y = 1030..1040 m: off every node row of a 100 m graph
    return LandMask(water, (0.0, 0.0, 2000.0, 2000.0))


def test_water_graph_finds_a_channel_narrower_than_its_spacing():
    mask = _narrows_mask()
    assert mask.water_bodies()[1] == 1
    pts = np.array([[500.0, 500.0], [1500.0, 1500.0], [1500.0, 600.0]])
    for cache in (False, True):
        d = mask.water_distances(pts, resolution=100.0, cache=cache)
        assert np.all(np.isfinite(d)), d
        # the route goes through the channel: longer than the straight line
        assert d[0, 1] > np.hypot(1000.0, 1000.0)
    route = mask.water_path(pts[0], pts[1], resolution=100.0)
    assert not mask.path_touches_land(route[:, 0], route[:, 1])
    assert np.allclose(route[0], pts[0]) and np.allclose(route[-1], pts[1])


def test_water_graph_still_refuses_water_the_bodies_cut_off():
    mask = _narrows_mask()
    water = np.array(mask.water)
    water[103, 100] = False  # close the channel
    closed = LandMask(water, mask.bounds)
    d = closed.water_distances(np.array([[500.0, 500.0], [1500.0, 1500.0]]), resolution=100.0, cache=False)
    assert not np.isfinite(d[0, 1])
    with pytest.raises(InfeasibleProblemError):
        closed.water_path(np.array([500.0, 500.0]), np.array([1500.0, 1500.0]), resolution=100.0)


def test_gridded_current_land_is_the_cells_of_its_nan_nodes():
    # The current is zero exactly where its land mask says land: the nearest node is NaN.
    from uuvplan.env.gridded import GriddedCurrent

    rng = np.random.default_rng(4)
    xs, ys = np.linspace(0.0, 1000.0, 21), np.linspace(0.0, 800.0, 17)
    u = np.full((1, ys.size, xs.size), 0.5)
    u[0][rng.random(u[0].shape) < 0.3] = np.nan
    grid = GriddedCurrent(np.array([0.0]), xs, ys, u, np.full_like(u, 0.25))
    land = grid.land_mask()
    assert land is not None
    px, py = rng.uniform(0.0, 1000.0, 4000), rng.uniform(0.0, 800.0, 4000)
    cu, _ = grid.velocity(0.0, px, py)
    assert np.array_equal(cu == 0.0, ~land.is_water(px, py))

"""The ``exit`` penalty: a leg to a station the vehicle leaves again must arrive with room to turn round."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from uuvplan.env.landmask import LandMask
from uuvplan.errors import ScenarioError
from uuvplan.path import LegProblem, evaluate_path
from uuvplan.path.cost import exit_binds, exit_penalty
from uuvplan.path.maneuvers import turn_round_radius
from uuvplan.path.problem import VehicleLimits

SHORE_Y = 500.0  # land south of this line (and a cove, below)
BOUNDS = (0.0, 0.0, 2000.0, 2000.0)


def _polygons() -> list[np.ndarray]:
    shore = np.array([[-10.0, -10.0], [2010.0, -10.0], [2010.0, SHORE_Y], [-10.0, SHORE_Y]])
    # A cove 40 m wide and 300 m deep into the sea: nowhere inside it is there room for a 25 m turn.
    cove_w = np.array([[1000.0, SHORE_Y - 1.0], [1280.0, SHORE_Y - 1.0], [1280.0, 900.0], [1000.0, 900.0]])
    cove_e = np.array([[1320.0, SHORE_Y - 1.0], [1600.0, SHORE_Y - 1.0], [1600.0, 900.0], [1320.0, 900.0]])
    return [shore, cove_w, cove_e]


@pytest.fixture(scope="module")
def land() -> LandMask:
    return LandMask.from_polygons(_polygons(), BOUNDS, (400, 400))  # 5 m cells


def _problem(land: LandMask, goal: tuple[float, float], radius: float | None) -> LegProblem:
    return LegProblem(start=np.array([500.0, 1500.0, 0.0]), goal=np.array([*goal, 0.0]), land=land,
                      exit_radius=radius)


def _arrival(goal: tuple[float, float], heading_deg: float, n: int = 20) -> np.ndarray:
    """A straight polyline arriving at ``goal`` along ``heading_deg`` (0 = east)."""
    h = np.radians(heading_deg)
    s = np.linspace(-200.0, 0.0, n)
    return np.column_stack([goal[0] + s * np.cos(h), goal[1] + s * np.sin(h), np.zeros(n)])


def _room_exact(land_polys: list[np.ndarray], goal: tuple[float, float], heading_deg: float, r: float) -> float:
    """Largest clearance [m] of the two turning circles from the land polygons and the area edge (shapely)."""
    land_geom = shapely.union_all([shapely.Polygon(p) for p in land_polys])
    area = shapely.box(*BOUNDS)
    h = np.radians(heading_deg)
    best = -np.inf
    for side in (1.0, -1.0):
        c = shapely.Point(goal[0] - side * r * np.sin(h), goal[1] + side * r * np.cos(h))
        circle = c.buffer(r, 256)
        if circle.intersects(land_geom) or not area.contains(circle):
            gap = -1.0
        else:
            gap = min(circle.distance(land_geom), circle.exterior.distance(area.exterior))
        best = max(best, gap)
    return best


@pytest.mark.parametrize(
    ("goal", "heading", "trapped"),
    [
        ((700.0, SHORE_Y + 10.0), 270.0, True),   # 10 m off the shore, heading straight into it
        ((700.0, SHORE_Y + 10.0), 240.0, True),   # into it at a slant
        ((700.0, SHORE_Y + 20.0), 0.0, False),    # along it: the seaward circle is free
        ((700.0, SHORE_Y + 20.0), 180.0, False),
        ((700.0, SHORE_Y + 20.0), 45.0, False),   # leaving the shore at a slant
        ((700.0, SHORE_Y + 80.0), 270.0, False),  # 80 m off: room on either side
        ((1300.0, 800.0), 90.0, True),             # deep in the 40 m cove: no room whichever way
        ((1300.0, 800.0), 270.0, True),
    ],
)
def test_exit_penalty_agrees_with_exact_turning_circles(land, goal, heading, trapped) -> None:
    r = turn_round_radius(VehicleLimits())
    assert r is not None and 20.0 < r < 40.0
    room = _room_exact(_polygons(), goal, heading, r)
    assert (room < 0.0) == trapped  # the independent geometry agrees with the case's label
    problem = _problem(land, goal, r)
    pen = float(exit_penalty(problem, _arrival(goal, heading)))
    if trapped:
        assert pen > 0.0
    else:
        # The cost's clearance is conservative by a cell diagonal (7 m here): cases with that much
        # room to spare must be free.
        assert room > float(np.hypot(*land.cell_size)) and pen == 0.0


def test_population_shape_and_no_requirement_without_radius(land) -> None:
    goal = (700.0, SHORE_Y + 20.0)
    headings = (270.0, 45.0, 240.0, 0.0)
    pop = np.stack([_arrival(goal, h) for h in headings])
    r = turn_round_radius(VehicleLimits())
    pen = exit_penalty(_problem(land, goal, r), pop)
    assert pen.shape == (4,) and pen[0] > 0 and pen[1] == 0 and pen[3] == 0
    for h, p in zip(headings, pen, strict=True):
        assert float(exit_penalty(_problem(land, goal, r), _arrival(goal, h))) == p
    np.testing.assert_array_equal(exit_penalty(_problem(land, goal, None), pop), 0.0)
    # Far from land and the edge the requirement cannot bind and is skipped.
    assert not exit_binds(_problem(land, (700.0, 1500.0), r))
    assert exit_binds(_problem(land, goal, r))


def test_a_plan_into_the_shore_is_not_feasible(land) -> None:
    goal = (700.0, SHORE_Y + 20.0)
    r = turn_round_radius(VehicleLimits())
    into = evaluate_path(_problem(land, goal, r), _arrival(goal, 270.0), method="check")
    along = evaluate_path(_problem(land, goal, r), _arrival(goal, 0.0), method="check")
    assert into.penalties["exit"] > 0 and not into.feasible
    assert along.penalties["exit"] == 0 and along.penalties["land"] == 0
    free = evaluate_path(_problem(land, goal, None), _arrival(goal, 270.0), method="check")
    assert free.penalties["exit"] == 0


def test_exit_radius_is_validated() -> None:
    with pytest.raises(ScenarioError, match="exit_radius"):
        LegProblem(start=np.zeros(3), goal=np.ones(3), exit_radius=-1.0)
    with pytest.raises(ScenarioError, match="exit_radius"):
        LegProblem(start=np.zeros(3), goal=np.ones(3), exit_radius=float("nan"))


def test_leg_file_key() -> None:
    from uuvplan.errors import DataFormatError
    from uuvplan.path.legfile import leg_from_dict

    base = {"start": [100, 100], "goal": [900, 900], "bounds": [[0, 0], [1000, 1000]]}
    assert leg_from_dict(base).exit_radius is None
    assert leg_from_dict({**base, "exit_radius": 25}).exit_radius == 25.0
    for bad in (-1, 0, "25", float("inf"), 1e9):
        with pytest.raises(DataFormatError, match="exit_radius"):
            leg_from_dict({**base, "exit_radius": bad})


def test_a_charted_no_go_zone_ahead_leaves_no_room_to_turn_like_a_shore():
    # A station 3 m in front of a static no-go zone, reached heading straight at it (Monte Carlo
    # run 73 of issue 22: every departure from there was blocked).  Arriving alongside the zone
    # leaves room; the exact test is shapely's: the turning circles against the zone's disc.
    from uuvplan.env.obstacles import StaticCircles, UncertainStaticObstacles

    r = turn_round_radius(VehicleLimits())
    zone_x, zone_y, zone_r = 1000.0, 1000.0, 150.0
    goal = (zone_x - zone_r - 3.0, zone_y)
    disc = shapely.Point(zone_x, zone_y).buffer(zone_r, 256)
    for field in (StaticCircles([zone_x], [zone_y], [zone_r]),
                  UncertainStaticObstacles([zone_x], [zone_y], [zone_r], [0.0], [[1e-3]], [[0.0]])):
        problem = LegProblem(start=np.array([200.0, 1000.0, 0.0]), goal=np.array([*goal, 0.0]),
                             bounds=BOUNDS, obstacles=field, exit_radius=r)
        assert exit_binds(problem)
        for heading, blocked in ((0.0, True), (90.0, False), (-90.0, False)):
            h = np.radians(heading)
            exact = max(shapely.Point(goal[0] - s * r * np.sin(h), goal[1] + s * r * np.cos(h)).buffer(r, 256)
                        .distance(disc) for s in (1.0, -1.0))
            assert (exact <= 0.0) == blocked
            assert (float(exit_penalty(problem, _arrival(goal, heading))) > 0.0) == blocked


def test_the_compiled_exit_penalty_of_a_population_is_the_numpy_formula_bit_for_bit(land) -> None:
    # Arrivals all over the shore, the cove and the area's edges, from every direction, some
    # with a repeated last sample or a NaN (no direction: no requirement); the same numbers as
    # the numpy formula on each path alone (a 2-D path takes the numpy branch).
    from uuvplan.env.obstacles import StaticCircles

    rng = np.random.default_rng(4)
    ends = np.column_stack([rng.uniform(-50.0, 2050.0, 400), rng.uniform(300.0, 2050.0, 400)])
    ends[:40] = [1300.0, 800.0]
    ends[40:80, 0] = rng.uniform(1990.0, 2000.0, 40)
    heads = rng.uniform(0.0, 2.0 * np.pi, 400)
    pts = np.zeros((400, 6, 3))
    back = np.linspace(-100.0, 0.0, 6)
    pts[..., 0] = ends[:, :1] + back * np.cos(heads)[:, None]
    pts[..., 1] = ends[:, 1:] + back * np.sin(heads)[:, None]
    pts[80:90, -2] = pts[80:90, -1]
    pts[90:95, -1, 0] = np.nan
    circles = StaticCircles(np.array([600.0, 1500.0]), np.array([1200.0, 1700.0]), np.array([30.0, 80.0]))
    for obstacles in (None, circles):
        problem = _problem(land, (700.0, SHORE_Y + 10.0), 25.0)
        if obstacles is not None:
            problem = LegProblem(start=problem.start, goal=problem.goal, land=land, exit_radius=25.0,
                                 obstacles=obstacles)
        assert exit_binds(problem)
        fast = exit_penalty(problem, pts)
        plain = np.array([exit_penalty(problem, p) for p in pts])
        assert fast.tobytes() == plain.tobytes()
        assert (fast[80:95] == 0.0).all() and 0.0 < fast.max() <= 1.0 and (fast > 0.0).sum() > 40

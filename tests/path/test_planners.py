"""Local planners: analytic optimum, land detour, vortex gain, limits, moving obstacles, refinement."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from uuvplan.env.currents import LambOseenVortex, UniformCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import ObstacleField
from uuvplan.optim.de import DEParams
from uuvplan.path import (
    DEPathParams,
    GraphParams,
    LegProblem,
    PathResult,
    VehicleLimits,
    path_planners,
    plan_path,
    refine_path,
    traverse,
)
from uuvplan.path.evaluate import evaluate_path
from uuvplan.path.testflows import uniform_time

FAST = DEPathParams(de=DEParams(pop_size=24, max_generations=80, stall_generations=25, tol=1e-3))
COARSE = GraphParams(spacing=60.0, radius=2)


def straight(problem: LegProblem, n: int = 200) -> PathResult:
    f = np.linspace(0, 1, n)[:, None]
    return evaluate_path(problem, problem.start + f * (problem.goal - problem.start), method="line")


def test_planner_names():
    assert set(path_planners()) == {"de", "graph"}


def test_uniform_current_matches_closed_form():
    p = LegProblem([0, 0, 0], [3000, 4000, 0], speed=2.82, current=UniformCurrent(0.6, -0.4), limits=None)
    expected = uniform_time(p.start, p.goal, 0.6, -0.4, 2.82)
    r = plan_path(p, "de", np.random.default_rng(0), FAST)
    assert r.feasible
    assert r.time == pytest.approx(expected, rel=1e-3)
    g = plan_path(p, "graph", params=COARSE)
    assert g.time == pytest.approx(expected, rel=1e-6)  # the straight leg is on the lattice


def test_still_water_planned_time_is_length_over_speed():
    p = LegProblem([0, 0, 0], [2000, 500, 0], speed=2.0, limits=None)
    r = plan_path(p, "de", np.random.default_rng(1), FAST)
    assert r.time == pytest.approx(r.length / 2.0, rel=1e-9)
    assert r.length == pytest.approx(p.distance, rel=1e-3)


def peninsula_problem() -> LegProblem:
    bounds = (0.0, 0.0, 4000.0, 3000.0)
    poly = np.array([[1800, -10], [2200, -10], [2200, 2200], [1800, 2200]])
    land = LandMask.from_polygons([poly], bounds, (150, 200))
    return LegProblem([500, 1000, 0], [3500, 1000, 0], speed=2.82, land=land, bounds=bounds)


@pytest.mark.parametrize("method", ["de", "graph"])
def test_peninsula_forces_a_detour(method):
    p = peninsula_problem()
    assert p.land.path_touches_land(np.array([500, 3500.0]), np.array([1000, 1000.0]))
    r = plan_path(p, method, np.random.default_rng(2), FAST if method == "de" else COARSE)
    assert r.feasible
    assert not p.land.path_touches_land(r.points[:, 0], r.points[:, 1])
    assert r.points[:, 1].max() > 2200  # went around the tip
    assert np.allclose(r.points[0], p.start) and np.allclose(r.points[-1], p.goal)


def vortex_problem(strength: float) -> LegProblem:
    # A clockwise vortex just north of the leg: adverse (westward) flow on the straight line,
    # weaker or favourable flow a little further out.
    return LegProblem([0, 0, 0], [3000, 0, 0], speed=2.82,
                      current=LambOseenVortex(1500, 300, 500, strength))


def test_favourable_vortex_beats_straight_line_and_respects_limits():
    p = vortex_problem(-3000.0)
    r = plan_path(p, "de", np.random.default_rng(3), FAST)
    line = straight(p)
    # The straight line crosses the vortex's edge where the cross current beats the sway
    # limit (track frame): it is not flyable, the planned path is, and it is faster.
    assert r.feasible and not line.feasible and line.penalties["sway"] > 0
    assert r.time < 0.99 * line.time
    lim = p.limits
    k = r.kinematics
    assert np.all(k["surge"] <= lim.surge_max + 1e-6)
    assert np.all(np.abs(k["sway"]) <= lim.sway_max + 1e-6)
    assert np.all(np.abs(k["yaw_rate"]) <= lim.yaw_rate_max + 1e-6)
    assert np.all(k["water_speed"] <= p.speed + 1e-9)
    # The reported times are the motion model re-integrated along the returned samples.
    times, ok = traverse(r.points, p.t0, p.speed, p.current, p.limits)
    assert ok.all()
    assert times[-1] - p.t0 == pytest.approx(r.time, rel=1e-9)


class CrossingObstacle(ObstacleField):
    """A disc drifting north across the leg, at y = 0 at time ``t_cross``."""

    def __init__(self, x: float, t_cross: float, speed: float, radius: float) -> None:
        self.x, self.t_cross, self.vy, self.r = x, t_cross, speed, radius

    @property
    def count(self) -> int:
        return 1

    def circles(self, t):
        t = np.asarray(t, dtype=float)[..., None]
        shape = t.shape
        return (np.full(shape, self.x), self.vy * (t - self.t_cross), np.full(shape, self.r))


def test_moving_obstacle_avoided_at_crossing_time():
    t_cross = 1500.0 / 2.7
    obs = CrossingObstacle(1500.0, t_cross, 0.5, 150.0)
    p = LegProblem([0, 0, 0], [3000, 0, 0], speed=2.82, obstacles=obs, bounds=(-500, -2000, 3500, 2000))
    # At departure the obstacle is ~280 m south of the leg: only its motion makes it a threat.
    assert obs.clearance(0.0, 1500.0, 0.0) > 100
    line = straight(p)
    assert not line.feasible and line.penalties["obstacle"] > 0
    r = plan_path(p, "de", np.random.default_rng(4), FAST)
    assert r.feasible
    clear = obs.clearance(r.times, r.points[:, 0], r.points[:, 1])
    assert clear.min() >= 0.0
    # Moving obstacles need the time-dependent label-setting search: keep its lattice small.
    g = plan_path(p, "graph", params=GraphParams(spacing=100.0, radius=2, half_width=700.0, along_margin=100.0))
    assert g.feasible
    assert obs.clearance(g.times, g.points[:, 0], g.points[:, 1]).min() >= 0.0


def test_result_json_round_trip():
    p = vortex_problem(-3000.0)
    r = plan_path(p, "de", np.random.default_rng(5), FAST)
    back = PathResult.from_dict(json.loads(json.dumps(r.to_dict())))
    assert back.time == r.time and back.feasible == r.feasible
    assert np.allclose(back.points, r.points) and np.allclose(back.control_points, r.control_points)
    assert set(back.kinematics) == set(r.kinematics)
    wp = r.waypoints(20.0)
    assert np.all(np.linalg.norm(np.diff(wp[:, 1:], axis=0), axis=1) <= 20.0 + 1e-9)


def test_refine_from_current_position_after_new_obstacle():
    p = LegProblem([0, 0, 0], [3000, 0, 0], speed=2.82, bounds=(-500, -2000, 3500, 2000))
    first = plan_path(p, "de", np.random.default_rng(6), FAST)
    k = len(first.points) // 4
    from uuvplan.env.obstacles import StaticCircles

    now = replace(p, obstacles=StaticCircles([1800.0], [0.0], [200.0])).with_start(first.points[k], first.times[k])
    r = refine_path(first, now, np.random.default_rng(7), FAST)
    assert r.method == "refine" and r.feasible
    assert np.allclose(r.points[0], first.points[k])
    assert r.times[0] == pytest.approx(first.times[k])
    assert math.isfinite(r.time)


def test_kinematic_limits_none_disables_throttle():
    p = LegProblem([0, 0, 0], [2820, 0, 0], speed=2.82, limits=None)
    assert straight(p).time == pytest.approx(1000.0)
    p2 = replace(p, limits=VehicleLimits())
    assert straight(p2).time == pytest.approx(2820 / 2.7)


# -- flyable plans under the water-referenced limits ---------------------------------------
def _within_limits(r: PathResult, p: LegProblem) -> bool:
    k, lim = r.kinematics, p.limits
    return bool(np.all(k["surge"] <= lim.surge_max + 1e-6) and np.all(np.abs(k["sway"]) <= lim.sway_max + 1e-6)
                and np.all(np.abs(k["yaw_rate"]) <= lim.yaw_rate_max + 1e-6)
                and np.all(k["water_speed"] <= p.speed + 1e-9))


def test_following_current_leg_takes_distance_over_surge_plus_current():
    p = LegProblem([0, 0, 0], [4000, 1500, 0], current=UniformCurrent(1.0 * 4000 / math.hypot(4000, 1500),
                                                                       1.0 * 1500 / math.hypot(4000, 1500)))
    r = plan_path(p, "de", np.random.default_rng(5), FAST)
    assert r.feasible
    assert r.time == pytest.approx(p.distance / 3.7, rel=5e-3)


def test_moderate_cross_current_is_flyable():
    p = LegProblem([0, 0, 0], [3000, 0, 0], current=UniformCurrent(0.0, 0.4))
    assert straight(p).feasible
    r = plan_path(p, "de", np.random.default_rng(6), FAST)
    assert r.feasible and _within_limits(r, p)


@pytest.mark.parametrize("method", ["de", "graph"])
def test_strong_cross_current_is_never_flown_silently(method):
    # 0.8 m/s straight across the leg: the straight track breaks the 0.5 m/s sway limit.
    p = LegProblem([0, 0, 0], [3000, 0, 0], current=UniformCurrent(0.0, 0.8), bounds=(-2000, -3000, 5000, 3000))
    line = straight(p)
    assert not line.feasible and line.penalties["sway"] > 0
    params = FAST if method == "de" else GraphParams(spacing=100.0, radius=3, hard_limits=True)
    try:
        r = plan_path(p, method, np.random.default_rng(7), params)
    except Exception as exc:  # the hard-limit graph may prove there is no route within the limits
        assert "no water route" in str(exc)
        return
    # Either the planner says so, or what it returns really is within the limits.
    if r.feasible:
        assert _within_limits(r, p)
        _, ok = traverse(r.points, p.t0, p.speed, p.current, p.limits)
        assert ok.all()
    else:
        assert any(r.penalties[k] > 0 for k in ("sway", "yaw_rate", "infeasible"))


def test_plan_under_way_starts_along_the_flown_track():
    from uuvplan.path.problem import Entry

    heading = math.radians(150.0)  # flying away from the goal
    p = LegProblem([0, 0, 0], [2500, 0, 0], current=UniformCurrent(0.1, -0.1),
                   entry=Entry(heading, heading, 0.0, 3.7))
    r = plan_path(p, "de", np.random.default_rng(8), FAST)
    assert r.feasible and _within_limits(r, p)
    first = r.points[1] - r.points[0]
    assert abs(math.atan2(first[1], first[0]) - heading) < math.radians(10)
    # Without the entry, the straight line would be optimal -- and a 150 deg kink at the start.
    kinked = evaluate_path(p, straight(p).points, method="line")
    assert not kinked.feasible and kinked.penalties["yaw_rate"] > 0


def test_spline_samples_have_no_repeated_points():
    from uuvplan.path.bspline import sample_parameters

    for n in range(24, 400, 13):
        for length in (300.0, 3000.0, 7000.0):
            u = sample_parameters(10, n, length, 10.0, dense_spans=2, growth=0.0)
            assert u[0] == 0.0 and u[-1] == 1.0 and np.all(np.diff(u) > 1e-9)
            # the graded start (the default, bspline.DENSE_GROWTH): the same, and 10 m steps over the flat part
            for flat in (0.0, 300.0):
                g = sample_parameters(10, n, length, 10.0, dense_spans=2, growth=0.05, flat=flat)
                assert g[0] == 0.0 and g[-1] == 1.0 and np.all(np.diff(g) > 1e-9)
                step = np.diff(g * length)
                assert step[0] <= max(10.0, length / (n - 1)) + 1e-9
                assert step.max() <= 1.01 * max(10.0, length / (n - 1)) + 10.0


def test_graph_corners_are_judged_at_the_flown_resolution():
    # A lattice route is resampled to <= 10 m: its corners are turns over ~4 s, not over its long edges.
    p = LegProblem([0, 0, 0], [2000, 0, 0], current=UniformCurrent(0.0, 0.8), bounds=(-1000, -2000, 3000, 2000))
    try:
        r = plan_path(p, "graph", params=GraphParams(spacing=200.0, radius=3, hard_limits=True, smooth=False))
    except Exception:
        return  # no lattice route within the sway limit at all
    assert np.all(np.linalg.norm(np.diff(r.points, axis=0), axis=1) <= 10.0 + 1e-9)
    # The zig-zag that beats the 0.8 m/s cross current needs ~110 deg corners: not flyable.
    assert not r.feasible and r.penalties["yaw_rate"] > 0


def _yaw_rates(points, times):
    """Turn rate [rad/s] at every interior vertex, from the samples alone (independent of the package)."""
    d = np.diff(np.asarray(points)[:, :2], axis=0)
    psi = np.arctan2(d[:, 1], d[:, 0])
    dpsi = (np.diff(psi) + np.pi) % (2 * np.pi) - np.pi
    dt = np.diff(np.asarray(times))
    return dpsi / (0.5 * (dt[:-1] + dt[1:]))


def test_graph_rounds_its_corners_and_enters_on_the_flown_heading():
    from uuvplan.path.problem import Entry

    lim = VehicleLimits()
    # Still water, an island-free box, the vehicle flying due north at the start; the goal is east.
    p = LegProblem([0, 0, 0], [2000, 300, 0], current=UniformCurrent(0.0, 0.0), bounds=(-1000, -2000, 3000, 2000),
                   limits=lim, entry=Entry(np.pi / 2, np.pi / 2, 0.0, 4.0))
    raw = plan_path(p, "graph", params=GraphParams(spacing=100.0, smooth=False))
    smooth = plan_path(p, "graph", params=GraphParams(spacing=100.0))
    assert raw.penalties["yaw_rate"] > 0  # the 90 deg kink at the start
    assert smooth.feasible and "corners rounded" in smooth.message
    assert np.max(np.abs(_yaw_rates(smooth.points, smooth.times))) <= lim.yaw_rate_max
    d0 = np.diff(np.asarray(smooth.points)[:2, :2], axis=0)[0]
    assert abs(np.arctan2(d0[1], d0[0]) - np.pi / 2) < np.radians(10)  # leaves along the flown heading
    np.testing.assert_allclose(smooth.points[0], p.start)
    np.testing.assert_allclose(smooth.points[-1], p.goal)


@pytest.mark.parametrize("turn_deg", [30.0, 90.0, 135.0, -60.0])
def test_round_corners_puts_the_fillet_on_the_tangent_circle(turn_deg):
    from uuvplan.path.maneuvers import round_corners

    a = np.radians(turn_deg)
    p = np.array([[0.0, 0.0, 0.0], [200.0, 0.0, 20.0], [200.0 + 200.0 * np.cos(a), 200.0 * np.sin(a), 40.0]])
    radius = 30.0
    q = round_corners(p, radius, step=3.0)
    # Hand geometry: tangent points at R tan(|a|/2) from the corner, centre R off the first leg.
    d = radius * np.tan(abs(a) / 2)
    centre = np.array([200.0 - d, np.sign(a) * radius])
    on_arc = (q[:, 0] >= 200.0 - d - 1e-9) & (np.linalg.norm(q[:, :2] - p[1, :2], axis=1) <= d + 1e-6)
    np.testing.assert_allclose(np.hypot(*(q[on_arc, :2] - centre).T), radius, atol=1e-6)
    assert np.all(np.linalg.norm(np.diff(q[:, :2], axis=0), axis=1) <= 200.0)
    np.testing.assert_allclose(q[[0, -1]], p[[0, -1]])
    assert np.all(np.diff(q[:, 2]) >= -1e-9)  # depth still runs monotonically


def test_straightening_removes_the_staircase_but_keeps_the_passage():
    """Douglas-Peucker with a land and obstacle check: checked by independent geometry (shapely)."""
    import shapely

    from uuvplan.env.obstacles import StaticCircles
    from uuvplan.path.graph_planner import _straightened

    island = np.array([[900.0, -300.0], [1100.0, -300.0], [1100.0, 300.0], [900.0, 300.0]])
    land = LandMask.from_polygons([island], (-500.0, -1500.0, 2500.0, 1500.0), (300, 300))
    obstacles = StaticCircles(np.array([1500.0]), np.array([420.0]), np.array([60.0]))
    p = LegProblem([0, 0, 0], [2000, 0, 0], land=land, obstacles=obstacles, limits=VehicleLimits())
    # A lattice-like route: a zigzag staircase north of the island, then down to the goal.
    h = 25.0
    xs = np.arange(0.0, 2000.0 + h, h)
    ys = np.where(xs < 800, np.minimum(xs, 400.0), np.where(xs <= 1200, 400.0, np.maximum(2000.0 - xs, 0.0) / 2))
    ys = ys + np.where(np.arange(xs.size) % 2 == 1, h / 2, 0.0)  # the staircase
    route = np.column_stack([xs, ys, np.zeros_like(xs)])
    route[-1] = p.goal
    out = _straightened(p, route, h)
    assert 3 <= len(out) < len(route) // 5  # the zigzag is gone
    np.testing.assert_allclose(out[[0, -1]], route[[0, -1]])
    # Every kept vertex is a route vertex, in order; every dropped one within h of its chord.
    idx = [int(np.flatnonzero((route == q).all(axis=1))[0]) for q in out]
    assert idx == sorted(idx)
    isl = shapely.Polygon(island)
    disc = shapely.Point(1500.0, 420.0).buffer(60.0, 256)
    for i, j in itertools.pairwise(idx):
        chord = shapely.LineString(route[[i, j], :2])
        assert not chord.intersects(isl) and not chord.intersects(disc)
        for k in range(i + 1, j):
            assert chord.distance(shapely.Point(route[k, :2])) <= h + 1e-9
    # The route still passes north of the island (its passage is kept).
    mid = np.interp(1000.0, out[:, 0], out[:, 1])
    assert mid > 300.0


def test_leg_spline_grades_its_dense_start():
    # The start is sampled at the final spacing over three lead lengths (the turn away from the
    # entry), then the spacing grows by DENSE_GROWTH per metre until it meets the uniform one:
    # fewer segments per candidate than 10 m over the whole first span(s), the same start.
    from uuvplan.path import bspline
    from uuvplan.path.bspline import LegSpline, sample_parameters

    assert bspline.DENSE_GROWTH > 0.0
    start, goal, lead = np.array([0.0, 0, 0]), np.array([4000.0, 0, 0]), np.array([-40.0, 30.0, 0])
    s = LegSpline(start, goal, 6, 85, lead=lead, dense_spacing=10.0)
    flat = bspline.DENSE_FLAT_LEADS * 50.0
    n_total = 6 + 1 + 2
    graded, even = (sample_parameters(n_total, 85, 1.4 * 4000.0, 10.0, 3, 2, growth=g, flat=flat) for g in (0.05, 0.0))
    assert np.array_equal(s.u, graded)
    assert len(graded) < 0.8 * len(even)
    arc = np.diff(graded) * 1.4 * 4000.0
    n_flat = int(flat // 10.0)
    assert np.allclose(arc[:n_flat], 10.0)
    assert np.all(np.diff(arc[n_flat:np.argmax(arc)]) >= -1e-9)  # then it only grows


def test_arrive_by_stops_de_at_a_good_enough_feasible_path():
    # The way-home estimate's stop: a feasible path that arrives by ``arrive_by`` ends the DE
    # run early; an unreachable ``arrive_by`` changes nothing, bit for bit.
    p = vortex_problem(-3000.0)
    full = plan_path(p, "de", np.random.default_rng(3), FAST)
    assert full.feasible
    loose = replace(FAST, polish=False, arrive_by=p.t0 + 1.3 * full.time)
    quick = plan_path(p, "de", np.random.default_rng(3), loose)
    assert quick.feasible and quick.n_evaluations < full.n_evaluations
    # The returned path is the one the stop judged: it arrives by then, strictly evaluated.
    again = evaluate_path(p, quick.points, method="check")
    assert again.feasible and p.t0 + again.time <= loose.arrive_by
    # Once answered, the run polishes nothing: with the polish on, the same path and evaluations.
    polished = plan_path(p, "de", np.random.default_rng(3), replace(loose, polish=True))
    assert np.array_equal(polished.points, quick.points) and polished.n_evaluations == quick.n_evaluations
    assert polished.time == again.time and "arrives by" in polished.message
    never = plan_path(p, "de", np.random.default_rng(3), replace(FAST, arrive_by=p.t0 + 0.5 * full.time))
    assert np.array_equal(never.points, full.points) and never.n_evaluations == full.n_evaluations


def test_arrive_by_is_checked_in_a_planner_table():
    from uuvplan.errors import ScenarioError
    from uuvplan.registry import parse_params

    with pytest.raises(ScenarioError, match="arrive_by"):
        parse_params("path", "de", {"arrive_by": -5.0})


def test_guide_resolution_is_a_short_ladder_at_or_under_d_over_60():
    from uuvplan.path.de_planner import GUIDE_MIN_RESOLUTION, guide_resolution

    lengths = np.linspace(10.0, 15_000.0, 3001)
    res = np.array([guide_resolution(d) for d in lengths])
    target = np.maximum(GUIDE_MIN_RESOLUTION, lengths / 60.0)
    assert np.all(res <= target * (1 + 1e-12)) and np.all(res > target / math.sqrt(2.0) * (1 - 1e-12))
    assert sorted(set(res.round(6))) == pytest.approx([50.0, 50.0 * 2**0.5, 100.0, 100.0 * 2**0.5, 200.0])
    assert guide_resolution(6000.0) == 100.0 and guide_resolution(5999.0) == pytest.approx(50.0 * 2**0.5)

"""The compiled cost kernels agree with the reference numpy motion model and penalties."""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.env.currents import LambOseenVortex, UniformCurrent, VortexField
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import StaticCircles
from uuvplan.path import LegProblem
from uuvplan.path.bspline import LegSpline
from uuvplan.path.cost import PathCost, fast_penalties, path_penalties
from uuvplan.path.fastmotion import FastMotion, supports, table_velocity, vortex_table
from uuvplan.path.kinematics import segment_motion

BOUNDS = (0.0, 0.0, 6000.0, 4000.0)


def vortex_field() -> VortexField:
    return VortexField.random(np.random.default_rng(3), BOUNDS, 4, peak_speed=(0.4, 1.0), time_scale=3600.0)


def population(problem: LegProblem, n_ctrl: int = 6, n: int = 80, pop: int = 20, seed: int = 0):
    sp = LegSpline(problem.start, problem.goal, n_ctrl, n)
    lo, hi = sp.corridor(0.4 * problem.distance, 0.1 * problem.distance)
    x = lo + np.random.default_rng(seed).random((pop, sp.dim)) * (hi - lo)
    return sp, x


def test_table_reproduces_the_vortex_field():
    field = vortex_field() + UniformCurrent(0.1, -0.05) + LambOseenVortex(3000, 2000, 400, 2000)
    assert supports(field)
    table = vortex_table(field, 100.0, 5000.0)
    rng = np.random.default_rng(1)
    t = rng.uniform(100.0, 5000.0, 500)
    x = rng.uniform(0, 6000, 500)
    y = rng.uniform(0, 4000, 500)
    u, v = table_velocity(table, t, x, y)
    ue, ve = field.velocity(t, x, y)
    assert np.allclose(u, ue, atol=1e-9) and np.allclose(v, ve, atol=1e-9)
    with pytest.raises(ValueError):
        table_velocity(table, np.array([1e6]), np.array([0.0]), np.array([0.0]))


def test_fast_march_matches_converged_time_march():
    p = LegProblem([500, 500, 0], [5000, 3200, 20], t0=900.0, current=vortex_field(), bounds=BOUNDS)
    sp, x = population(p, n=150)
    pts = sp.samples(x)
    fast = FastMotion(p.current, p.t0, horizon=100.0).motion(pts, p.speed, p.limits)  # window must widen
    ref = segment_motion(pts, p.t0, p.speed, p.current, p.limits, tol=1e-6)
    # one predictor step per segment: well under a second over an hour-long path
    assert np.abs(fast.times - ref.times).max() < 1e-4 * (ref.times[:, -1] - p.t0).max()
    for key in ("sway", "surge", "ground_speed", "water_speed"):
        assert np.abs(getattr(fast, key) - getattr(ref, key)).max() < 5e-3, key
    assert np.allclose(fast.ds, ref.ds)
    assert np.array_equal(fast.feasible, ref.feasible)


def test_penalty_kernel_matches_reference():
    poly = np.array([[2500, 1200], [3200, 1200], [3200, 2600], [2500, 2600]])
    land = LandMask.from_polygons([poly], BOUNDS, (400, 600))
    obs = StaticCircles(np.array([1500.0, 4200.0]), np.array([800.0, 2800.0]), np.array([150.0, 200.0]))
    p = LegProblem([500, 500, 0], [5500, 3500, 0], current=vortex_field(), land=land, obstacles=obs,
                   bounds=BOUNDS)
    sp, x = population(p, pop=40, seed=2)
    cost = PathCost(p, sp)
    ev = cost.evaluate(x)
    t_ref, pen_ref = path_penalties(p, ev.points, ev.motion, cost.tighten, 0.3)
    t_fast, length, pen = fast_penalties(p, ev.points, ev.motion, cost.tighten, 0.3)
    assert np.allclose(t_fast, t_ref)
    assert np.allclose(length, ev.motion.ds.sum(axis=-1))
    for key, ref in pen_ref.items():
        assert np.allclose(pen[key], ref, atol=1e-12), key
    assert (pen["land"] > 0).any() and (pen["land"] == 0).any()  # the population exercises both branches


def test_obstacle_table_is_a_tight_lower_bound():
    from uuvplan.env.obstacles import ObstacleUnion, PredictedObstacles
    from uuvplan.path.cost import ObstacleTable, obstacle_rate

    moving = PredictedObstacles(100.0, [2000.0, 4000.0], [1000.0, 3000.0], [0.3, -0.2], [0.1, -0.4],
                                [0.2, 0.0], [0.0, 0.1], [60.0, 90.0], 0.3, 600.0, 0.5)
    static = StaticCircles(np.array([1500.0]), np.array([2500.0]), np.array([150.0]))
    p = LegProblem([500, 500, 0], [5500, 3500, 0], t0=100.0, obstacles=ObstacleUnion((moving, static)),
                   bounds=BOUNDS)
    sp, x = population(p, pop=10)
    pts = sp.samples(x)
    times = p.t0 + np.cumsum(np.full(pts.shape[:2], 30.0), axis=-1)  # up to ~2400 s: the table must widen
    rate = obstacle_rate(p, 600.0)
    assert rate > 0.5
    table = ObstacleTable(p, 600.0, rate)
    lower = table.clearance(times, pts)
    exact = p.obstacles.clearance(times, pts[..., 0], pts[..., 1])
    assert np.all(lower <= exact + 1e-9)
    assert np.max(exact - lower) <= 0.5 * rate * table.step + 1e-6


@pytest.mark.parametrize("variant", ["open", "land+obstacles", "entry+exit", "no limits", "crab", "steady",
                                     "moving obstacles", "pitch limit", "slow"])
def test_de_hot_path_equals_the_full_evaluation(variant: str) -> None:
    # PathCost.__call__ (what DE calls) takes the kernels' buffers directly; it must give
    # exactly what the full evaluation gives, in every configuration of the leg.
    from uuvplan.path.problem import Entry, VehicleLimits

    poly = np.array([[2500, 1200], [3200, 1200], [3200, 2600], [2500, 2600]])
    land = LandMask.from_polygons([poly], BOUNDS, (400, 600))
    obs = StaticCircles(np.array([1500.0, 4200.0]), np.array([800.0, 2800.0]), np.array([150.0, 200.0]))
    kw: dict = {"current": vortex_field(), "bounds": BOUNDS}
    if variant == "land+obstacles":
        kw.update(land=land, obstacles=obs)
    elif variant == "entry+exit":
        kw.update(land=land, entry=Entry(track_heading=2.5, heading=2.5, segment_time=4.0), exit_radius=300.0)
    elif variant == "no limits":
        kw.update(limits=None)
    elif variant == "crab":
        kw.update(limits=VehicleLimits(surge_max=2.0, sway_max=0.5, yaw_rate_max=0.3, body_frame="crab"))
    elif variant == "steady":
        kw.update(current=LambOseenVortex(3000, 2000, 400, 2000) + UniformCurrent(0.2, 0.1))
    elif variant == "moving obstacles":  # the fused kernel reads the obstacle table (widened on demand)
        from uuvplan.env.obstacles import ObstacleUnion, PredictedObstacles

        moving = PredictedObstacles(600.0, [2000.0, 4000.0], [1000.0, 3000.0], [0.3, -0.2], [0.1, -0.4],
                                    [0.2, 0.0], [0.0, 0.1], [60.0, 90.0], 0.3, 600.0, 0.5)
        kw.update(land=land, obstacles=ObstacleUnion((moving, obs)), entry=Entry(1.0, 1.0, 0.0, 3.0))
    elif variant == "pitch limit":
        kw.update(limits=VehicleLimits(pitch_max=0.2), entry=Entry(0.5, 0.5, 0.0, 3.0))
    elif variant == "slow":  # a through-water speed below the current: the tables must widen
        kw.update(speed=0.6)
    p = LegProblem([500, 500, 0], [5500, 3500, 10], t0=600.0, **kw)
    sp, x = population(p, pop=25, seed=4)
    cost = PathCost(p, sp)
    fast = cost(x)
    full = cost.evaluate(x).cost
    assert np.array_equal(fast, full)
    assert cost.n_evaluations == 2 * len(x)
    if variant == "land+obstacles":
        assert np.isfinite(fast).all() and (fast > cost.t_ref).all()

"""Obstacles (paper eq. 6): uncertain static zones, moving obstacles, prediction, union."""

import json

import numpy as np
import pytest

from uuvplan.env.currents import UniformCurrent, VortexField
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import (
    MAX_TIME_STEPS,
    NO_OBSTACLES,
    MovingObstacles,
    ObstacleUnion,
    PredictedObstacles,
    PredictedTracks,
    StaticCircles,
    UncertainStaticObstacles,
    _ou_position_variance,
    confidence_factor,
    obstacles_from_dict,
    swept_clearance,
    water_points,
)
from uuvplan.env.world import ObstacleSubset
from uuvplan.errors import DataFormatError, ScenarioError

BOUNDS = (0.0, 0.0, 10_000.0, 10_000.0)
SQUARE = np.array([[3000.0, 3000.0], [7000.0, 3000.0], [7000.0, 7000.0], [3000.0, 7000.0]])


@pytest.fixture(scope="module")
def land():
    return LandMask.from_polygons([SQUARE], BOUNDS, (200, 200))


def test_uncertain_static_radius_varies_within_bound(land):
    obs = UncertainStaticObstacles.random(np.random.default_rng(0), land, 6)
    assert obs.count == 6
    assert np.all(land.is_water(obs.x, obs.y))
    t = np.linspace(0, 14_400, 2000)
    r = obs.radius(t)
    assert r.shape == (2000, 6)
    assert np.all(r >= 0) and np.all(r <= obs.max_radius + 1e-9)
    assert np.all(r.std(axis=0) > 0.2 * obs.sigma)  # it does change
    np.testing.assert_allclose(r.mean(axis=0), obs.mean_radius, rtol=0.25)
    again = UncertainStaticObstacles.random(np.random.default_rng(0), land, 6)
    np.testing.assert_array_equal(again.radius(t), r)
    pred = obs.predicted(100.0)
    _, _, rp = pred.circles(t)
    assert np.all(rp >= r)


def test_moving_positions_deterministic_and_in_water(land):
    cur = VortexField.random(np.random.default_rng(1), BOUNDS)
    a = MovingObstacles.random(np.random.default_rng(2), land, 8, current=cur, horizon=7200.0)
    b = MovingObstacles.random(np.random.default_rng(2), land, 8, current=cur, horizon=7200.0)
    t = np.random.default_rng(3).uniform(0, 7200, (4, 50))
    np.testing.assert_array_equal(a.circles(t)[0], b.circles(t)[0])
    cx, cy, r = a.circles(t)
    assert cx.shape == cy.shape == r.shape == (4, 50, 8)
    assert np.all(land.is_water(a.px, a.py))
    assert a.horizon == pytest.approx(7200.0)
    # Continuous in time: positions move at most a few m/s.
    x1, _ = a.positions(1000.0)
    x2, _ = a.positions(1001.0)
    assert np.all(np.abs(x2 - x1) < 5.0)


def test_moving_drifts_with_current():
    mask = LandMask.all_water(BOUNDS, (50, 50))
    obs = MovingObstacles.simulate(
        np.random.default_rng(0), [[1000.0, 1000.0]], 50.0, land=mask,
        current=UniformCurrent(0.4, 0.3), horizon=3600.0, speed_sigma=0.0,
    )
    cx, cy = obs.positions(np.array([0.0, 1000.0, 3600.0]))
    np.testing.assert_allclose(cx[:, 0], [1000.0, 1400.0, 2440.0])
    np.testing.assert_allclose(cy[:, 0], [1000.0, 1300.0, 2080.0])


def test_moving_stops_at_coast():
    mask = LandMask.from_polygons([np.array([[5000.0, 0.0], [10_000.0, 0.0], [10_000.0, 10_000.0], [5000.0, 10_000.0]])], BOUNDS, (100, 100))
    obs = MovingObstacles.simulate(
        np.random.default_rng(0), [[4000.0, 5000.0]], 50.0, land=mask,
        current=UniformCurrent(1.0, 0.0), horizon=3600.0, speed_sigma=0.0,
    )
    assert np.all(obs.px < 5000.0)
    assert obs.px[-1, 0] > 4900.0


def test_predicted_radius_grows_and_contains_truth():
    mask = LandMask.all_water(BOUNDS, (100, 100))
    inside, total = 0, 0
    for seed in range(6):
        rng = np.random.default_rng(seed)
        cur = VortexField.random(rng, BOUNDS)
        obs = MovingObstacles.random(rng, mask, 10, current=cur, horizon=6000.0)
        for t_now in (0.0, 2000.0):
            pred = obs.predicted(t_now)
            assert isinstance(pred, PredictedTracks)
            ts = t_now + np.linspace(0.0, 3000.0, 31)
            px, py, pr = pred.circles(ts)
            assert np.all(np.diff(pr, axis=0) >= 0)  # grows with the horizon (growth term dominates)
            np.testing.assert_allclose(pr[0], obs.radius)
            cx, cy = obs.positions(ts)
            np.testing.assert_allclose([px[0], py[0]], [cx[0], cy[0]])  # observed exactly at t_now
            ok = np.hypot(cx - px, cy - py) + obs.radius <= pr + 1e-9
            inside += int(ok.sum())
            total += ok.size
    assert inside / total >= 0.98  # 98 % circles, widened by the drift uncertainty


def test_confidence_factor():
    assert confidence_factor(0.98) == pytest.approx(2.797, abs=1e-3)
    with pytest.raises(ValueError):
        confidence_factor(1.0)


def test_union_and_serialisation(land):
    rng = np.random.default_rng(4)
    cur = VortexField.random(rng, BOUNDS)
    union = ObstacleUnion([
        UncertainStaticObstacles.random(rng, land, 3),
        MovingObstacles.random(rng, land, 2, current=cur, horizon=3600.0),
        StaticCircles([100.0], [200.0], [30.0]),
        NO_OBSTACLES,
    ])
    assert union.count == 6
    t = np.array([[0.0, 500.0], [1200.0, 3000.0]])
    cx, _, r = union.circles(t)
    assert cx.shape == r.shape == (2, 2, 6)
    back = obstacles_from_dict(json.loads(json.dumps(union.to_dict())))
    for a, b in zip(union.circles(t), back.circles(t), strict=True):
        np.testing.assert_allclose(a, b)
    pred = union.predicted(600.0)
    assert pred.count == 6
    pred_back = obstacles_from_dict(json.loads(json.dumps(pred.to_dict())))
    np.testing.assert_allclose(pred.circles(2000.0)[2], pred_back.circles(2000.0)[2])
    d = union.clearance(1000.0, np.array([100.0, 5000.0]), np.array([200.0, 5000.0]))
    assert d[0] < 0  # inside the static circle
    with pytest.raises(DataFormatError):
        obstacles_from_dict({"type": "nonsense"})
    with pytest.raises(DataFormatError):
        obstacles_from_dict({"type": "moving", "t0": 0.0})
    assert ObstacleUnion([]).circles(np.zeros(3))[0].shape == (3, 0)


# --------------------------------------------------------------------------------------------
# prediction coverage (Monte Carlo against the simulated truth)
# --------------------------------------------------------------------------------------------
#: Prediction horizons [s] up to the longest leg of the default missions (~5,000 s).
HORIZONS = np.array([60.0, 500.0, 1000.0, 2000.0, 3000.0, 5000.0])
#: Land east of x = 5 km: a straight coastline.
STRAIGHT = np.array([[5000.0, -10.0], [10_010.0, -10.0], [10_010.0, 10_010.0], [5000.0, 10_010.0]])


@pytest.fixture(scope="module")
def world():
    from uuvplan.scenario import build_world, default_scenario

    return build_world(default_scenario())  # the shipped coast (Whitsunday Passage) and vortex current


def _coverage(obs, t_now, horizons=HORIZONS):
    """Per horizon, the fraction of obstacles whose whole true zone lies in the predicted circle."""
    pred = obs.predicted(t_now)
    ts = t_now + horizons
    px, py, pr = pred.circles(ts)
    cx, cy = obs.positions(ts)
    return (np.hypot(cx - px, cy - py) + obs.radius <= pr + 1e-9).mean(axis=1)


def _near_coast(rng, land, count, within):
    """``count`` water points with land within ``within`` m (16 directions probed)."""
    out = np.empty((0, 2))
    ang = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    while len(out) < count:
        p = water_points(rng, land, 4 * count)
        qx = p[:, :1] + within * np.cos(ang)
        qy = p[:, 1:] + within * np.sin(ang)
        out = np.vstack([out, p[~land.is_water(qx, qy).all(axis=1)]])
    return out[:count]


def _cases(world, rng, n):
    """(name, land, current, starts): open water, the shipped coast, a straight coast pushed against."""
    open_water = LandMask.all_water(world.land.bounds, (100, 100))
    straight = LandMask.from_polygons([STRAIGHT], BOUNDS, (400, 400))
    starts = np.column_stack([rng.uniform(4000.0, 5000.0, n), rng.uniform(1000.0, 9000.0, n)])
    return [
        ("open water", open_water, world.current, water_points(rng, open_water, n)),
        ("shipped coast", world.land, world.current, _near_coast(rng, world.land, n, 500.0)),
        ("straight coast", straight, UniformCurrent(0.5, 0.1), starts),
    ]


def _check_coverage(world, n, t_nows, uncertainties, pooled_min, each_min, seed=0):
    rng = np.random.default_rng(seed)
    for name, land, cur, starts in _cases(world, rng, n):
        for cu in uncertainties:
            obs = MovingObstacles.simulate(
                rng, starts, rng.uniform(50.0, 150.0, n), land=land, current=cur,
                horizon=max(t_nows) + HORIZONS[-1], current_uncertainty=cu,
            )
            cov = np.array([_coverage(obs, t) for t in t_nows])
            assert cov.mean() >= pooled_min, (name, cu, cov)
            assert cov.min() >= each_min, (name, cu, cov)


def test_prediction_covers_truth_open_water_and_coast(world):
    # The model alone (no drift-uncertainty margin) must keep its 98 % promise.
    _check_coverage(world, 300, (0.0, 1015.0), (0.0,), pooled_min=0.97, each_min=0.94)


@pytest.mark.slow
def test_prediction_covers_truth_large_sample(world):
    # 3,000 obstacles per case: a 0.98 coverage measures 0.98 +- 0.0026 (1 sd).
    _check_coverage(world, 3000, (0.0, 2015.0, 4000.0), (0.0, 0.3), pooled_min=0.975, each_min=0.97, seed=1)


def test_prediction_holds_at_the_coast_like_the_truth():
    # Without own motion the truth is the mean motion: pushed east into the coast by the
    # current, it stops there, and so must the prediction (the old extrapolation went inland).
    straight = LandMask.from_polygons([STRAIGHT], BOUNDS, (400, 400))
    obs = MovingObstacles.simulate(
        np.random.default_rng(0), [[4000.0, 5000.0], [4800.0, 2000.0]], 80.0, land=straight,
        current=UniformCurrent(1.0, 0.2), horizon=4000.0, speed_sigma=0.0, current_uncertainty=0.0,
    )
    for t_now in (0.0, 615.0):
        pred = obs.predicted(t_now)
        ts = np.linspace(t_now, 5000.0, 777)  # includes times past the truth's horizon
        px, py, pr = pred.circles(ts)
        cx, cy = obs.positions(ts)
        assert np.all(straight.is_water(px, py))
        np.testing.assert_allclose(px, cx, atol=1e-6)
        np.testing.assert_allclose(py, cy, atol=1e-6)
        np.testing.assert_allclose(pr, 80.0)  # no noise, no margin: nothing to widen
    assert obs.px[-1].max() > 4900.0  # they did reach the coast


def test_prediction_variance_is_the_discrete_ou_variance():
    # Independent reference: the position error of the truth's trapezoid sum of an AR(1)
    # velocity v_k (a = e^(-h/tau)) given v_0 has variance h^2 w' C w with
    # C_ij = s^2 (a^|i-j| - a^(i+j)) and weights w = (1/2, 1, ..., 1, 1/2).
    sig, tau, h = 0.3, 600.0, 30.0
    obs = MovingObstacles.simulate(
        np.random.default_rng(0), [[5000.0, 5000.0]], 50.0, land=LandMask.all_water(BOUNDS, (10, 10)),
        horizon=6000.0, dt=h, speed_sigma=sig, time_scale=tau, current_uncertainty=0.0,
    )
    pred = obs.predicted(0.0)
    assert isinstance(pred, PredictedTracks)
    a = np.exp(-h / tau)
    z = confidence_factor(0.98)
    for k in (1, 2, 10, 50, 200):
        i = np.arange(k + 1)
        c = sig**2 * (a ** np.abs(i[:, None] - i[None]) - a ** (i[:, None] + i[None]))
        w = np.ones(k + 1)
        w[[0, -1]] = 0.5
        ref = h * np.sqrt(w @ c @ w)
        _, _, r = pred.circles(k * h)
        np.testing.assert_allclose((r[0] - 50.0) / z, ref, rtol=1e-9)
        # ... and, once a few steps long, the continuous OU formula of the closed form (a single
        # trapezoid step is 14 % below it: the discrete truth, not the formula, is what counts).
        if k >= 10:
            np.testing.assert_allclose(ref, np.sqrt(_ou_position_variance(k * h, sig, tau)), rtol=2e-3)
    # Without land and current the prediction is the closed form (exact in open water).
    bare = MovingObstacles.from_dict(obs.to_dict())
    assert isinstance(bare.predicted(0.0), PredictedObstacles)
    again = MovingObstacles.from_dict(obs.to_dict(), land=obs.land)
    assert isinstance(again.predicted(0.0), PredictedTracks)


def test_predicted_tracks_serialise_and_are_lazy(world):
    obs = world.moving_obstacles
    pred = obs.predicted(1234.5)
    assert obs.predicted(1234.5) is pred  # cached
    t = np.array([0.0, 1234.5, 1300.0, 5000.0, 30_000.0])
    first = pred.circles(t[:3])
    assert pred.x.shape[0] < pred.n_knots  # only what was asked for (in chunks)
    back = obstacles_from_dict(json.loads(json.dumps(pred.to_dict())))
    assert isinstance(back, PredictedTracks) and back.x.shape[0] == back.n_knots
    for a, b in zip(pred.circles(t), back.circles(t), strict=True):
        np.testing.assert_allclose(a, b)
    for a, b in zip(first, back.circles(t[:3]), strict=True):
        np.testing.assert_allclose(a, b)
    np.testing.assert_allclose(back.circles(30_000.0)[0], back.circles(obs.t_end)[0])  # held after t_end


def test_moving_track_size_is_bounded():
    start = [[1000.0, 1000.0]]
    for dt in (1e-3, 0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ScenarioError, match=r"obstacles\.moving_dt") as info:
            MovingObstacles.simulate(np.random.default_rng(0), start, 50.0, horizon=21_600.0, dt=dt)
        assert isinstance(info.value, ValueError)
    with pytest.raises(ValueError, match=r"obstacles\.moving_dt"):
        MovingObstacles.simulate(np.random.default_rng(0), start, 50.0, horizon=30.0 * (MAX_TIME_STEPS + 1))
    with pytest.raises(ValueError, match="moving obstacles"):  # too many values for the step
        MovingObstacles.simulate(np.random.default_rng(0), np.zeros((5000, 2)), 50.0, horizon=21_600.0)


def test_scenario_with_tiny_moving_dt_is_a_scenario_error():
    import dataclasses

    from uuvplan.scenario import build_world, default_scenario

    s = default_scenario()
    with pytest.raises(ScenarioError, match=r"obstacles\.moving_dt"):  # scenario.py or this module
        build_world(dataclasses.replace(s, obstacles=dataclasses.replace(s.obstacles, moving_dt=1e-3)))


# --------------------------------------------------------------------------------------------
# swept (continuous) clearance
# --------------------------------------------------------------------------------------------
def _two_knot_track(x0, y0, x1, y1, t1, radius):
    """One obstacle moving linearly from (x0, y0) at t = 0 to (x1, y1) at t1 (a 2-knot track)."""
    z = np.zeros((2, 1))
    return MovingObstacles(0.0, t1, [[x0], [x1]], [[y0], [y1]], z, z, z, z, [radius])


def test_swept_catches_a_crossing_between_samples():
    # Vehicle east from (0, 0) at t = 0 to (1000, 0) at t = 100 s; the obstacle runs north
    # across its path, at (500, 0) at t = 50 s.  Both end samples are far clear.
    obs = _two_knot_track(500.0, -500.0, 500.0, 500.0, 100.0, 30.0)
    ends = obs.clearance(np.array([0.0, 100.0]), np.array([0.0, 1000.0]), np.array([0.0, 0.0]))
    assert np.all(ends > 600.0)  # the vertex-only test says clear
    d = swept_clearance(obs, 0.0, 0.0, 0.0, 100.0, 1000.0, 0.0)
    assert d.shape == ()
    assert float(d) == pytest.approx(-30.0)  # the centres meet: clearance = -radius
    # Shifted 100 m east the paths miss: |q(t)| = sqrt((10t - 600)^2 + (500 - 10t)^2), min
    # at t = 55 s, sqrt(50^2 + 50^2) = 70.71 m, clearance 40.71 m.
    miss = _two_knot_track(600.0, -500.0, 600.0, 500.0, 100.0, 30.0)
    assert float(swept_clearance(miss, 0.0, 0.0, 0.0, 100.0, 1000.0, 0.0)) == pytest.approx(
        50.0 * np.sqrt(2.0) - 30.0, abs=1e-9
    )
    # Vectorised, per obstacle, and a union takes the minimum over its parts.
    both = ObstacleUnion([obs, miss, NO_OBSTACLES])
    per = swept_clearance(both, [0.0, 0.0], 0.0, 0.0, [100.0, 40.0], [1000.0, 400.0], 0.0, per_obstacle=True)
    assert per.shape == (2, 2)
    np.testing.assert_allclose(per[0], [-30.0, 50.0 * np.sqrt(2.0) - 30.0], atol=1e-9)
    np.testing.assert_allclose(swept_clearance(both, [0.0, 0.0], 0.0, 0.0, [100.0, 40.0], [1000.0, 400.0], 0.0),
                               per.min(axis=1))
    # A zero-duration segment sweeps its chord at one time; no obstacles: +inf.
    assert float(swept_clearance(StaticCircles([500.0], [0.0], [10.0]), 5.0, 0.0, 0.0, 5.0, 1000.0, 0.0)) == -10.0
    assert swept_clearance(NO_OBSTACLES, [0.0, 1.0], 0.0, 0.0, [1.0, 2.0], 1.0, 1.0).tolist() == [np.inf, np.inf]
    with pytest.raises(ValueError, match="tb >= ta"):
        swept_clearance(obs, 10.0, 0.0, 0.0, 5.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="finite"):
        swept_clearance(obs, 0.0, np.nan, 0.0, 5.0, 1.0, 1.0)


def _fields(world):
    rng = np.random.default_rng(7)
    land = world.land
    cur = world.current
    moving = MovingObstacles.random(rng, land, 6, current=cur, horizon=4000.0)
    static = UncertainStaticObstacles.random(rng, land, 5)
    x0, y0, vx, vy, cu, cv = moving._interp(300.0, moving.px, moving.py, moving.vx, moving.vy, moving.cu, moving.cv)
    closed = PredictedObstacles(300.0, x0, y0, vx, vy, cu, cv, moving.radius, 0.3, 600.0, 0.5)
    return {
        "static circles": StaticCircles([5000.0, 3000.0], [5000.0, 7000.0], [200.0, 150.0]),
        "uncertain static": static,
        "moving": moving,
        "predicted tracks": moving.predicted(300.0),
        "predicted closed form": closed,
        "union": ObstacleUnion([static, moving, moving.predicted(1000.0)]),
        "subset (generic)": ObstacleSubset(moving, np.array([0, 2, 5])),
    }


@pytest.mark.parametrize(
    "name", ["static circles", "uncertain static", "moving", "predicted tracks", "predicted closed form", "union",
             "subset (generic)"],
)
def test_swept_matches_dense_sampling(world, name):
    field_ = _fields(world)[name]
    rng = np.random.default_rng(11)
    n_seg, n_samp = 16, 10_000
    ta = rng.uniform(0.0, 3000.0, n_seg)
    dur = rng.choice([0.0, 7.0, 45.0, 200.0, 600.0], n_seg)
    tb = ta + dur
    # Aim the segments at the obstacles: start near a circle, end across it.
    cx, cy, r = field_.circles(ta)
    pick = rng.integers(0, field_.count, n_seg)
    ang = rng.uniform(0.0, 2.0 * np.pi, n_seg)
    reach = r[np.arange(n_seg), pick] + rng.uniform(-50.0, 400.0, n_seg)
    xa = cx[np.arange(n_seg), pick] + reach * np.cos(ang)
    ya = cy[np.arange(n_seg), pick] + reach * np.sin(ang)
    step = rng.uniform(0.0, 2.5, n_seg) * np.maximum(dur, 100.0)  # up to 2.5 m/s (or a jump)
    xb, yb = xa - step * np.cos(ang + 0.3), ya - step * np.sin(ang + 0.3)
    got = swept_clearance(field_, ta, xa, ya, tb, xb, yb)
    u = np.linspace(0.0, 1.0, n_samp)
    tt = ta[:, None] + u * dur[:, None]
    dense = field_.clearance(tt, xa[:, None] + u * (xb - xa)[:, None], ya[:, None] + u * (yb - ya)[:, None]).min(axis=1)
    # Never above the true minimum (dense sampling only over-estimates it) ...
    assert np.all(got <= dense + 1e-7), np.max(got - dense)
    # ... and below it only by what the samples can miss (relative speed <= ~15 m/s between
    # samples) plus the proven slack of the smooth fields (<= 5 cm).  The generic 5 s grid's
    # heuristic slack is 0.75 (|dc| + |dr|) per piece: up to ~4 m/s * 3.75 s here.
    speed = np.hypot(xb - xa, yb - ya) / np.maximum(dur, 1e-9)
    gap = np.where(dur > 0, (speed + 15.0) * dur / (n_samp - 1), np.hypot(xb - xa, yb - ya) / (n_samp - 1))
    tol = gap + (15.0 if name == "subset (generic)" else 0.06)
    assert np.all(dense - got <= tol), np.max(dense - got - tol)
    assert (got < 0).any() and (got > 0).any()  # both contact and clear segments were tested

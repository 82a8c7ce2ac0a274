"""Obstacles (paper eq. 6): uncertain static zones, moving obstacles, prediction, union."""

import json

import numpy as np
import pytest

from uuvplan.env.currents import UniformCurrent, VortexField
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import (
    NO_OBSTACLES,
    MovingObstacles,
    ObstacleUnion,
    StaticCircles,
    UncertainStaticObstacles,
    confidence_factor,
    obstacles_from_dict,
)
from uuvplan.errors import DataFormatError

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
            ts = t_now + np.linspace(0.0, 3000.0, 31)
            px, py, pr = pred.circles(ts)
            assert np.all(np.diff(pr, axis=0) >= 0)  # grows with the horizon
            np.testing.assert_allclose(pr[0], obs.radius)
            cx, cy = obs.positions(ts)
            ok = np.hypot(cx - px, cy - py) + obs.radius <= pr + 1e-9
            inside += int(ok.sum())
            total += ok.size
    assert inside / total >= 0.95  # nominally 98 % circles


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

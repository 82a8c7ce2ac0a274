"""Sensor network (paper eq. 2-4): placement, drift bounds, deaths, noise, reproducibility."""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.env.currents import LambOseenVortex, UniformCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.env.stations import SensorNetwork, land_clearance, simulate_drift

BOUNDS = (0.0, 0.0, 10_000.0, 10_000.0)


@pytest.fixture(scope="module")
def land() -> LandMask:
    # An island in the middle and a peninsula from the east edge, 200 x 200 cells (50 m).
    island = np.array([[3000, 3000], [6000, 3000], [6000, 7000], [3000, 7000]], dtype=float)
    spit = np.array([[8000, 1000], [10000, 1000], [10000, 2000], [8000, 2000]], dtype=float)
    return LandMask.from_polygons([island, spit], BOUNDS, shape=(200, 200))


@pytest.fixture(scope="module")
def strong_current() -> LambOseenVortex | UniformCurrent:
    # A strong vortex next to the island plus a steady push east: sensors press on their bounds.
    return LambOseenVortex(2500.0, 5000.0, 800.0, 8000.0) + UniformCurrent(0.6, 0.2)


@pytest.fixture(scope="module")
def network(land, strong_current) -> SensorNetwork:
    return SensorNetwork.random(
        np.random.default_rng(7), land, 40, drifting_fraction=0.6, bound_sigma=400.0,
        current=strong_current, horizon=20_000.0, dt=60.0, mean_lifetime=10_000.0,
        sonar_sigma=10.0,
    )


def test_every_station_is_in_water_and_in_the_volume(network, land):
    a = network.anchors
    assert land.is_water(a[:, 0], a[:, 1]).all()
    assert (a[:, 2] >= 0).all() and (a[:, 2] <= 1000).all()
    assert ((a[:, 0] >= 0) & (a[:, 0] <= 10_000) & (a[:, 1] >= 0) & (a[:, 1] <= 10_000)).all()


def test_placement_rejects_land_even_when_land_dominates():
    water = np.zeros((100, 100), dtype=bool)
    water[:10, :10] = True  # 1 % water
    land = LandMask(water, BOUNDS)
    net = SensorNetwork.random(np.random.default_rng(0), land, 30, horizon=600.0)
    assert land.is_water(net.anchors[:, 0], net.anchors[:, 1]).all()


def test_drifting_sensors_stay_in_their_bounds_and_in_water_over_a_long_run(network, land):
    t = np.linspace(0.0, 20_000.0, 4001)  # between and on the grid
    pos = network.true_positions(t)
    off = np.hypot(pos[..., 0] - network.anchors[:, 0], pos[..., 1] - network.anchors[:, 1])
    assert (off <= network.bounds + 1e-9).all()
    assert land.is_water(pos[..., 0], pos[..., 1]).all()
    # They really move (the current pushes them) ...
    moved = off[:, network.drifting].max(axis=0)
    assert (moved[network.bounds[network.drifting] > 20] > 1.0).all()
    # ... while fixed stations do not, and depth is the anchor's.
    assert np.all(off[:, ~network.drifting] == 0.0)
    assert np.all(pos[..., 2] == network.anchors[:, 2])


def test_bounds_never_reach_land(network, land):
    d = network.drifting
    clearance = land_clearance(land, network.anchors[d, 0], network.anchors[d, 1])
    assert (network.bounds[d] <= clearance + 1e-9).all()
    # Points on each disc's rim are water.
    ang = np.linspace(0, 2 * np.pi, 64)
    rim_x = network.anchors[d, 0, None] + network.bounds[d, None] * np.cos(ang)
    rim_y = network.anchors[d, 1, None] + network.bounds[d, None] * np.sin(ang)
    assert land.is_water(rim_x, rim_y).all()


def test_drift_follows_the_current():
    # A steady east current, no mooring pull: the sensor ends at the east rim of its disc.
    off = simulate_drift(np.random.default_rng(1), [[5000.0, 5000.0]], [300.0],
                         np.arange(0.0, 3600.0, 60.0), UniformCurrent(0.5, 0.0), mooring_time=np.inf)
    assert off[-1, 0, 0] > 250.0
    assert np.hypot(*off[-1, 0]) == pytest.approx(300.0)


def test_start_and_goal_never_die_and_others_do(network):
    assert network.death_times[network.start] == np.inf
    assert network.death_times[network.goal] == np.inf
    alive_late = network.alive(1e9)
    assert alive_late[[network.start, network.goal]].all()
    assert alive_late.sum() == 2
    assert network.alive(0.0).all()


def test_values_are_integers_in_range_and_zero_at_start_and_goal(network):
    v = network.values
    assert v[network.start] == 0 and v[network.goal] == 0
    others = np.delete(v, [network.start, network.goal])
    assert ((others >= 1) & (others <= 10) & (others == np.round(others))).all()


def test_start_goal_default_first_and_last(network):
    assert (network.start, network.goal) == (0, network.n - 1)
    assert not network.drifting[[network.start, network.goal]].any()


def test_broadcast_is_noisy_for_drifting_sensors_only_and_reproducible(network):
    t = 1234.5
    truth = network.true_positions(t)
    heard = network.broadcast_positions(t)
    alive = network.alive(t)
    err = np.linalg.norm(heard - truth, axis=1)
    assert np.all(err[~network.drifting] == 0.0)
    assert np.all(err[network.drifting & alive] > 0.0)
    np.testing.assert_array_equal(heard, network.broadcast_positions(t))
    assert not np.array_equal(heard, network.broadcast_positions(t + 1.0))
    # With an explicit stream the noise comes from it.
    a = network.broadcast_positions(t, np.random.default_rng(5))
    b = network.broadcast_positions(t, np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_broadcast_noise_has_the_configured_sigma(network):
    d = network.drifting & (network.death_times > 20_000)
    errs = np.concatenate([
        (network.broadcast_positions(t) - network.true_positions(t))[d, :2].ravel()
        for t in np.linspace(0, 19_000, 400)
    ])
    assert np.std(errs) == pytest.approx(10.0, rel=0.05)


def test_same_seed_same_network(land, strong_current):
    kw = dict(current=strong_current, horizon=3600.0, mean_lifetime=5000.0)
    a = SensorNetwork.random(np.random.default_rng(3), land, 15, **kw)
    b = SensorNetwork.random(np.random.default_rng(3), land, 15, **kw)
    c = SensorNetwork.random(np.random.default_rng(4), land, 15, **kw)
    for name in ("anchors", "values", "drifting", "bounds", "death_times", "offsets"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.anchors, c.anchors)


def test_dict_round_trip(network):
    import json

    back = SensorNetwork.from_dict(json.loads(json.dumps(network.to_dict())))
    for name in ("anchors", "values", "drifting", "bounds", "death_times", "times", "offsets"):
        np.testing.assert_array_equal(getattr(back, name), getattr(network, name))
    np.testing.assert_array_equal(back.broadcast_positions(99.0), network.broadcast_positions(99.0))


def test_positions_are_clamped_outside_the_horizon(network):
    np.testing.assert_array_equal(network.true_positions(-10.0), network.true_positions(0.0))
    np.testing.assert_array_equal(network.true_positions(1e9), network.true_positions(network.horizon))
    assert network.true_positions(np.zeros((2, 3))).shape == (2, 3, network.n, 3)

"""Sensor network (paper eq. 2-4): placement, drift law and bounds, deaths, noise, reproducibility."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import ks_2samp, kstest, rayleigh

from uuvplan.env.currents import CurrentField, LambOseenVortex, UniformCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.env.stations import SensorNetwork, drift_grid, land_clearance, simulate_drift
from uuvplan.errors import ScenarioError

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


# -- the drift's law (module docstring: a bounded OU offset, eq. 3-4) ---------------------------
TAU = 1800.0


class _Tide(CurrentField):
    """A spatially uniform current that turns and changes strength over hours."""

    def velocity(self, t, x, y):
        t, _, _ = np.broadcast_arrays(np.asarray(t, float), np.asarray(x, float), np.asarray(y, float))
        return 0.8 * np.sin(2 * np.pi * t / 7200.0), 0.3 * np.cos(2 * np.pi * t / 5000.0)


def _reference(rng, n, bound, t, bias=(0.0, 0.0), tau=TAU):
    """Offsets at 0 and ``t`` drawn from the exact two-time law, written independently.

    The latent pair is Gaussian: ``z0 ~ N(m, I)``, ``z1 = m + rho (z0 - m) + sqrt(1 - rho^2) xi``
    with ``rho = exp(-t / tau)`` (the OU correlation); each is mapped onto the disc by
    sending the Rayleigh quantile of its radius to the same quantile of the radius of
    ``N(0, B^2 I)`` truncated to ``|d| <= B`` (scipy's Rayleigh, not the module's formula).
    """
    m = np.asarray(bias, float)
    rho = np.exp(-t / tau)
    z0 = m + rng.normal(size=(n, 2))
    z1 = m + rho * (z0 - m) + np.sqrt(1 - rho**2) * rng.normal(size=(n, 2))

    def disc(z):
        r = np.hypot(z[:, 0], z[:, 1])
        radius = bound * rayleigh.ppf(rayleigh.cdf(r) * rayleigh.cdf(1.0))
        return z / r[:, None] * radius[:, None]

    return disc(z0), disc(z1)


def _paired(seed, n, bound, dt, t_end, current, chunk=500, tau=TAU):
    """simulate_drift for ``n`` sensors at one anchor: offsets at 0 and ``t_end`` (chunked for memory)."""
    times = dt * np.arange(round(t_end / dt) + 1)
    assert times[-1] == pytest.approx(t_end)
    out = []
    for c in range(0, n, chunk):
        k = min(chunk, n - c)
        off = simulate_drift(np.random.default_rng([seed, c]), np.full((k, 2), 5000.0),
                             np.full(k, bound), times, current, mooring_time=tau)
        out.append(off[[0, -1]])
    both = np.concatenate(out, axis=1)
    return both[0], both[1]


def _features(d0, d1):
    return {"x(1 h)": d1[:, 0], "y(1 h)": d1[:, 1],
            "|d(1 h) - d(0)|": np.hypot(*(d1 - d0).T)}


def _check_dt_independence(n):
    runs = {dt: _paired(seed, n, 250.0, dt, 3600.0, _Tide())
            for seed, dt in ((11, 0.6), (12, 6.0), (13, 60.0))}
    for a, b in ((0.6, 6.0), (6.0, 60.0), (0.6, 60.0)):
        fa, fb = _features(*runs[a]), _features(*runs[b])
        for name in fa:
            p = ks_2samp(fa[name], fb[name]).pvalue
            assert p > 0.01, f"{name}: dt {a} s vs {b} s, KS p = {p:.3g}"


def test_drift_at_one_hour_does_not_depend_on_the_time_step():
    _check_dt_independence(400)


@pytest.mark.slow
def test_drift_at_one_hour_does_not_depend_on_the_time_step_many_paths():
    _check_dt_independence(2000)
    # The test has power: a spread 20 % wider (the dt dependence was 3-10x) is found.
    a = _features(*_paired(21, 2000, 250.0, 60.0, 3600.0, _Tide()))
    b = _features(*_paired(22, 2000, 300.0, 60.0, 3600.0, _Tide()))
    assert ks_2samp(a["x(1 h)"], b["x(1 h)"]).pvalue < 1e-3
    assert ks_2samp(a["|d(1 h) - d(0)|"], b["|d(1 h) - d(0)|"]).pvalue < 1e-6


@pytest.mark.parametrize("current", [None, UniformCurrent(0.4, -0.2)], ids=["still", "current"])
def test_drift_has_the_exact_two_time_law(current):
    # Steady conditions: the exact law is known in closed form (bias 0.5 tanh(|v| / 0.3) v / |v|).
    n, bound = 1500, 300.0
    if current is None:
        bias = (0.0, 0.0)
    else:
        v = np.array([0.4, -0.2])
        bias = 0.5 * np.tanh(np.hypot(*v) / 0.3) * v / np.hypot(*v)
    got = _features(*_paired(31, n, bound, 60.0, 3600.0, current))
    ref = _features(*_reference(np.random.default_rng(32), 20_000, bound, 3600.0, bias))
    for name in got:
        p = ks_2samp(got[name], ref[name]).pvalue
        assert p > 0.01, f"{name}: KS p = {p:.3g}"


def test_offset_in_still_water_is_eq4s_truncated_normal():
    # Radius CDF of N(0, s^2 I) truncated to the disc |d| <= B, with s = B; direction uniform.
    bound = 200.0
    off = simulate_drift(np.random.default_rng(41), np.zeros((3000, 2)), np.full(3000, bound),
                         [0.0, 5000.0])[-1]
    r = np.hypot(off[:, 0], off[:, 1])
    assert r.max() < bound
    cdf = lambda x: (1 - np.exp(-(x**2) / (2 * bound**2))) / (1 - np.exp(-0.5))  # noqa: E731
    assert kstest(r, cdf).pvalue > 0.01
    assert kstest(np.arctan2(off[:, 1], off[:, 0]), "uniform", args=(-np.pi, 2 * np.pi)).pvalue > 0.01


def test_drifting_sensors_are_rarely_at_their_bound(network):
    # In the strong-current fixture (the issue measured 61-74 % at >= 99 % of the bound).
    t = np.linspace(0.0, 20_000.0, 2001)
    off = network.true_positions(t)[..., :2] - network.anchors[:, :2]
    d = network.drifting & (network.bounds > 1.0)  # a disc clipped to nothing by land stays put
    frac = np.mean(np.hypot(off[..., d, 0], off[..., d, 1]) >= 0.99 * network.bounds[d])
    assert frac < 0.05


def test_drift_follows_the_current_without_pinning():
    # A strong steady east current: sensors sit downstream on average, yet spread over their disc.
    bound, k = 300.0, 400
    off = simulate_drift(np.random.default_rng(1), np.full((k, 2), 5000.0), np.full(k, bound),
                         np.arange(0.0, 6 * 3600.0 + 1, 60.0), UniformCurrent(1.5, 0.0))
    x, y = off[..., 0] / bound, off[..., 1] / bound
    r = np.hypot(x, y)
    # The exact law with the saturated bias (0.5 tanh(5) ~ 0.5): mean x/B 0.232, P(r >= 0.99 B) 2.4 %.
    ref = _reference(np.random.default_rng(2), 200_000, 1.0, 0.0, (0.5 * np.tanh(5.0), 0.0))[0]
    assert x.mean() == pytest.approx(ref[:, 0].mean(), abs=0.02)
    assert abs(y.mean()) < 0.02
    assert np.mean(r >= 0.99) < 0.04
    assert x.std() > 0.4 and np.mean(x < 0) > 0.25  # still a spread, not a wall


def test_infinite_mooring_time_keeps_the_initial_draw():
    off = simulate_drift(np.random.default_rng(3), np.zeros((5, 2)), np.full(5, 100.0),
                         np.arange(0.0, 3600.0, 60.0), UniformCurrent(0.5, 0.0), mooring_time=np.inf)
    np.testing.assert_array_equal(off, np.broadcast_to(off[0], off.shape))
    assert np.all(np.hypot(off[0, :, 0], off[0, :, 1]) < 100.0)


def test_drift_grid_covers_the_horizon():
    g = drift_grid(21_600.0, 60.0)
    assert g.size == 361 and g[0] == 0.0 and g[-1] == 21_600.0
    g = drift_grid(100.0, 30.0)
    np.testing.assert_array_equal(g, [0.0, 30.0, 60.0, 90.0, 120.0])
    assert drift_grid(0.0, 60.0).tolist() == [0.0]


@pytest.mark.parametrize(("kw", "field"), [
    ({"dt": 1e-6}, "network.drift_dt"),              # 2 * 10^10 steps
    ({"dt": 1e-300}, "network.drift_dt"),
    ({"horizon": 1e300}, "network.drift_dt"),        # names the budget too
    ({"horizon": 1e300}, "mission.time_budget"),
    ({"dt": 0.0}, "network.drift_dt"),
    ({"dt": float("nan")}, "network.drift_dt"),
    ({"dt": float("inf")}, "network.drift_dt"),
    ({"horizon": float("inf")}, "mission.time_budget"),
    ({"horizon": -1.0}, "mission.time_budget"),
    ({"mooring_time": 0.0}, "network.mooring_time"),
])
def test_unusable_drift_grid_is_a_one_line_error_naming_the_field(land, kw, field):
    # Raised before anything sized by the grid is allocated (the issue: MemoryError here).
    args = dict(horizon=21_600.0, dt=60.0) | kw
    anchors = [[1000.0, 1000.0, 10.0], [1500.0, 1000.0, 10.0], [2000.0, 1000.0, 10.0]]
    with pytest.raises(ScenarioError, match=field.replace(".", r"\.")) as err:
        SensorNetwork.from_anchors(np.random.default_rng(0), anchors, [0, 5, 0], [0, 100, 0],
                                   land=land, **args)
    assert "\n" not in str(err.value)


def test_drift_grid_limit_scales_with_the_stations(land):
    # 10 000 stations on the default grid are fine; at 0.5 s they would need 7 GB.
    assert drift_grid(21_600.0, 60.0, 10_000).size == 361
    assert drift_grid(21_600.0, 10.8, 10_000).size == 2001   # 2000 steps x 10 000: the limit
    with pytest.raises(ScenarioError, match=r"network\.drift_dt"):
        drift_grid(21_600.0, 10.79, 10_000)
    with pytest.raises(ScenarioError, match=r"network\.drift_dt"):
        drift_grid(21_600.0, 0.5, 10_000)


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


def test_repeated_broadcasts_are_the_first_one_and_not_shared(network):
    """A broadcast heard again (served from the network's store) is the one computed fresh."""
    from uuvplan.env.stations import SensorNetwork

    t = 4321.0
    first = network.broadcast_positions(t)
    first[:] = -1.0  # the caller owns what it gets
    again = network.broadcast_positions(t)
    fresh = SensorNetwork.from_dict(network.to_dict()).broadcast_positions(t)  # a network with empty stores
    np.testing.assert_array_equal(again, fresh)
    for tt in np.linspace(0.0, 5000.0, 25):  # more times than the store keeps, then back
        network.broadcast_positions(float(tt))
    np.testing.assert_array_equal(network.broadcast_positions(t), fresh)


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


def test_broadcast_of_dead_and_living_stations_matches_true_positions_bitwise(network):
    """Each station is heard where it truly was at its own last broadcast time."""
    t = float(np.nanmax(network.death_times[np.isfinite(network.death_times)])) + 10.0 \
        if np.isfinite(network.death_times).any() else 5000.0
    times = np.minimum(t, network.death_times)
    pos = network._positions_each_at(times)
    for i in range(network.n):
        np.testing.assert_array_equal(pos[i], network.true_positions(float(times[i]))[i])

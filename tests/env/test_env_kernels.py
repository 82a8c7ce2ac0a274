"""The environment's compiled kernels against the numpy versions and exact references."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from uuvplan.env.currents import LambOseenVortex, VortexField, lamb_oseen_velocity
from uuvplan.env.landmask import LandMask


def _random_mask(rng: np.random.Generator) -> LandMask:
    """A 60 x 50 raster of 20 m x 25 m cells with blobs of land."""
    ny, nx = 50, 60
    gy, gx = np.mgrid[0:ny, 0:nx]
    land = np.zeros((ny, nx), dtype=bool)
    for _ in range(6):
        cy, cx, r = rng.uniform(0, ny), rng.uniform(0, nx), rng.uniform(1.0, 6.0)
        land |= (gy - cy) ** 2 + (gx - cx) ** 2 < r * r
    land[rng.integers(0, ny, 40), rng.integers(0, nx, 40)] = True  # single cells: corner cuts
    return LandMask(~land, (100.0, -200.0, 100.0 + nx * 20.0, -200.0 + ny * 25.0))


def _segments(mask: LandMask, rng: np.random.Generator, m: int) -> tuple[np.ndarray, ...]:
    xmin, ymin, xmax, ymax = mask.bounds
    x0, x1 = rng.uniform(xmin - 50, xmax + 50, (2, m))
    y0, y1 = rng.uniform(ymin - 50, ymax + 50, (2, m))
    return x0, y0, x1, y1


def _exact(mask: LandMask, x0, y0, x1, y1) -> tuple[np.ndarray, np.ndarray]:
    """Exact answers (shapely: meets a land cell or leaves the area) and where they are clear-cut.

    Segments that pass within 1e-6 m of a land cell or the edge without
    entering it (a touching corner) are not clear-cut: there the raster test
    may go either way.
    """
    (dx, dy), (xmin, ymin, xmax, ymax) = mask.cell_size, mask.bounds
    rows, cols = np.nonzero(~mask.water)
    land = shapely.union_all(shapely.box(xmin + cols * dx, ymin + rows * dy, xmin + (cols + 1) * dx,
                                         ymin + (rows + 1) * dy))
    area = shapely.box(xmin, ymin, xmax, ymax)
    lines = shapely.linestrings(np.stack([np.stack([x0, x1], -1), np.stack([y0, y1], -1)], -1))
    exact = shapely.intersects(lines, land) | ~shapely.within(lines, area)
    gap = np.minimum(shapely.distance(lines, land), shapely.distance(lines, area.exterior))
    return exact, exact | (gap > 1e-6)


@pytest.mark.parametrize("seed", range(5))
def test_segments_touch_land_matches_exact_geometry(seed: int) -> None:
    rng = np.random.default_rng(seed)
    mask = _random_mask(rng)
    x0, y0, x1, y1 = _segments(mask, rng, 2000)
    x1[:1200] = x0[:1200] + rng.normal(0, 60, 1200)  # short ones: both answers, corner cuts
    y1[:1200] = y0[:1200] + rng.normal(0, 60, 1200)
    x1[1200:1210], y1[1200:1210] = x0[1200:1210], y0[1200:1210]  # points
    exact, clear_cut = _exact(mask, x0, y0, x1, y1)
    got = mask._segments_touch_land(x0, y0, x1, y1)
    assert got.dtype == bool and got.shape == (2000,)
    assert clear_cut.sum() > 1900 and 500 < exact.sum() < 1500  # a real mix of both answers
    np.testing.assert_array_equal(got[clear_cut], exact[clear_cut])


def test_a_non_finite_segment_touches_land() -> None:
    mask = _random_mask(np.random.default_rng(0))
    x0 = np.array([500.0, 500.0, -np.inf])
    y0 = np.array([300.0, np.inf, 300.0])
    x1 = np.array([np.nan, 510.0, 510.0])
    assert mask._segments_touch_land(x0, y0, x1, np.full(3, 310.0)).all()


def _field(n: int, seed: int) -> VortexField:
    return VortexField.random(np.random.default_rng(seed), (0.0, 0.0, 10_000.0, 10_000.0), n)


def _numpy_sum(field: VortexField, t, x, y) -> tuple[np.ndarray, np.ndarray]:
    """The reference: eq. (5) per vortex by numpy (lamb_oseen_velocity), summed over the vortices."""
    _, xa, ya = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(x, dtype=float),
                                     np.asarray(y, dtype=float))
    cx, cy, rad, strength = field.parameters(np.asarray(t, dtype=float))
    u, v = lamb_oseen_velocity(xa[..., None], ya[..., None], cx, cy, rad, strength)
    return u.sum(axis=-1), v.sum(axis=-1)


@pytest.mark.parametrize("n", [1, 4, 9])
def test_vortex_sum_matches_numpy_on_every_shape(n: int) -> None:
    field = _field(n, n)
    rng = np.random.default_rng(n)
    cases = [
        (1234.0, rng.uniform(0, 1e4, 7), rng.uniform(0, 1e4, 7)),  # the forecaster: one time, many points
        (rng.uniform(0, 3600, 50), rng.uniform(0, 1e4, 50), rng.uniform(0, 1e4, 50)),  # a track
        (500.0, rng.uniform(0, 1e4, (6, 5)), rng.uniform(0, 1e4, (6, 5))),
        (rng.uniform(0, 3600, (3, 1)), rng.uniform(0, 1e4, (3, 4)), rng.uniform(0, 1e4, (3, 4))),  # broadcast
        (np.float64(7.0), 5.0, 6.0),
        (10.0, rng.uniform(0, 1e4, (4, 6))[:, ::2], rng.uniform(0, 1e4, (4, 3))),  # strided
    ]
    cx, cy, _, _ = field.parameters(250.0)
    cases.append((250.0, cx.copy(), cy.copy()))  # the centres themselves: the formula's limit, 0
    got = [field.velocity(*c) for c in cases]
    for (u, v), c in zip(got, cases, strict=True):
        ru, rv = _numpy_sum(field, *c)
        assert u.shape == ru.shape and v.shape == rv.shape
        np.testing.assert_allclose(u, ru, rtol=1e-13, atol=1e-16)
        np.testing.assert_allclose(v, rv, rtol=1e-13, atol=1e-16)


def test_vortex_sum_is_eq5_by_hand() -> None:
    """One steady vortex against paper eq. (5) written out: u = -S (1 - e^(-r^2/l^2)) dy / (2 pi r^2)."""
    s, core, x0, y0 = 2500.0, 800.0, 3000.0, 4000.0
    field = VortexField(np.array([x0]), np.array([y0]), np.array([core]), np.array([s]), np.zeros(1),
                        np.ones((1, 4, 1)), np.zeros((1, 4, 1)), 0.0)
    x, y = np.array([3500.0, 3000.0, 2000.0]), np.array([4000.0, 5200.0, 3100.0])
    dx, dy = x - x0, y - y0
    r2 = dx * dx + dy * dy
    k = s * (1.0 - np.exp(-r2 / core**2)) / (2.0 * np.pi * r2)
    u, v = field.velocity(60.0, x, y)
    np.testing.assert_allclose(u, -k * dy, rtol=1e-12)
    np.testing.assert_allclose(v, k * dx, rtol=1e-12)
    su, sv = LambOseenVortex(x0, y0, core, s).velocity(0.0, x, y)
    np.testing.assert_allclose(u, su, rtol=1e-12)
    np.testing.assert_allclose(v, sv, rtol=1e-12)


def test_open_sea_shortcut_matches_the_sampled_test() -> None:
    """In open sea a segment touches 'land' exactly when an end lies outside the area."""
    mask = LandMask.all_water((0.0, 0.0, 3000.0, 2000.0), (40, 60))
    rng = np.random.default_rng(3)
    x0, x1 = rng.uniform(-300, 3300, (2, 4000))
    y0, y1 = rng.uniform(-300, 2300, (2, 4000))
    x0[:5] = np.nan
    fast = mask._segments_touch_land(x0, y0, x1, y1)
    object.__setattr__(mask, "_all_water", False)  # the general sampled test on the same mask
    slow = mask._segments_touch_land(x0, y0, x1, y1)
    np.testing.assert_array_equal(fast, slow)
    assert 500 < fast.sum() < 3500 and fast[:5].all()


def test_open_sea_water_distances_are_straight_without_a_graph() -> None:
    from uuvplan.env import waterways

    mask = LandMask.all_water((0.0, 0.0, 3000.0, 2000.0), (40, 60))
    pts = np.random.default_rng(5).uniform((10.0, 10.0), (2990.0, 1990.0), (30, 2))
    d = waterways.water_distances(mask, pts)
    ref = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    np.testing.assert_allclose(d, ref, rtol=1e-15, atol=1e-9)
    assert np.array_equal(d, d.T) and not np.diag(d).any()
    assert not mask._cache.get("graphs")  # no coarse graph was built


@pytest.mark.parametrize("with_current", [True, False])
def test_compiled_obstacle_drift_is_the_python_loop(with_current, monkeypatch):
    # The compiled truth of the moving obstacles (env/_kernels.drift_steps) against the
    # simulate loop it replaces, on a real coast and a time-varying vortex field: the same
    # tracks bit for bit, and the generator left in the same state.
    from uuvplan.env.obstacles import moving
    from uuvplan.env.obstacles.moving import MovingObstacles
    from uuvplan.scenario import default_scenario
    from uuvplan.scenario.build import build_land

    sc = default_scenario()
    land, _ = build_land(sc, np.random.default_rng(0))
    current = (VortexField.random(np.random.default_rng(4), land.bounds, 4, peak_speed=(0.3, 0.9))
               if with_current else None)
    start = np.array([[3000.0, 5000.0], [6000.0, 2000.0], [7500.0, 6400.0], [1500.0, 3000.0]])
    start = start[land.is_water(start[:, 0], start[:, 1])]

    def simulate(compiled: bool) -> tuple[MovingObstacles, float]:
        if not compiled:
            monkeypatch.setattr(moving, "_compiled_drift", lambda *args: False)
        rng = np.random.default_rng(11)
        out = MovingObstacles.simulate(rng, start, 80.0, land=land, current=current, horizon=7200.0, dt=30.0)
        monkeypatch.undo()
        return out, float(rng.random())

    ref, after_ref = simulate(False)
    fast, after_fast = simulate(True)
    for name in ("px", "py", "vx", "vy", "cu", "cv"):
        assert np.array_equal(getattr(ref, name), getattr(fast, name)), name
    assert after_ref == after_fast
    assert ref.current_scale == fast.current_scale


def test_static_circles_clearance_is_the_numpy_formula_bit_for_bit():
    from uuvplan.env.obstacles import StaticCircles
    from uuvplan.env.obstacles.base import ObstacleField

    rng = np.random.default_rng(11)
    for n in (0, 1, 3, 40):
        obs = StaticCircles(rng.uniform(0, 1e4, n), rng.uniform(0, 1e4, n), rng.uniform(10, 300, n))
        for shape in ((7,), (300, 17), (1,)):
            x, y = rng.uniform(-100, 1e4, shape), rng.uniform(-100, 1e4, shape)
            if x.size > 5:
                x.flat[3] = np.nan  # NaN propagates, as numpy's minimum does
            t = rng.uniform(0, 100, shape)
            for when in (t, 0.0):
                ref = ObstacleField.clearance(obs, when, x, y)  # the generic (points, circles) formula
                got = obs.clearance(when, x, y)
                assert got.shape == ref.shape and np.array_equal(got, ref, equal_nan=True)


@pytest.mark.parametrize("case", ["vortices", "no current", "ground first", "chunked"])
def test_compiled_forecast_is_the_python_step(case):
    # The moving obstacles' forecast (env/_kernels.forecast_steps) against the numpy step it
    # replaces, on a real coast and a strong time-varying vortex field: the mean tracks bit for
    # bit (land refusals included) and the covariance's spread to the last bits of its small
    # matrix products (numpy's matmul sums in its own order).
    from uuvplan.env.obstacles.forecaster import _Forecaster
    from uuvplan.scenario import default_scenario
    from uuvplan.scenario.build import build_land

    land, _ = build_land(default_scenario(), np.random.default_rng(0))
    rng = np.random.default_rng(21)
    current = None if case == "no current" else VortexField.random(rng, land.bounds, 4, peak_speed=(0.5, 1.5))
    start = rng.uniform(500.0, 9500.0, (40, 2))
    start = start[land.is_water(start[:, 0], start[:, 1])][:6]
    own = rng.normal(0.0, 0.6, start.shape)
    ground = rng.normal(0.0, 0.6, start.shape) if case == "ground first" else None
    steps = [float(h) for h in rng.choice([30.0, 60.0, 12.5], size=60)]

    def forecaster() -> _Forecaster:
        return _Forecaster(1234.5, start.copy(), own.copy(), 0.3, 1800.0, land, current, ground)

    ref = forecaster()
    ref_rows = [ref.step(h) for h in steps]
    fast = forecaster()
    if case == "chunked":
        parts = [fast.steps(steps[:7]), fast.steps(steps[7:8]), fast.steps(steps[8:])]
        pos = np.concatenate([p for p, _ in parts])
        sig = np.concatenate([s for _, s in parts])
    else:
        pos, sig = fast.steps(steps)
    assert np.array_equal(pos, np.array([p for p, _ in ref_rows]))
    assert np.array_equal(fast.p, ref.p) and np.array_equal(fast.v, ref.v) and fast.t == ref.t
    np.testing.assert_allclose(sig, np.array([s for _, s in ref_rows]), rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(fast.cov, ref.cov, rtol=1e-12, atol=1e-12)
    assert np.any(sig > 1.0)  # the spread grew: the covariance was exercised
    # Some steps were refused on land (the velocity reversed): the coast was exercised.
    if case == "vortices":
        moved = np.diff(np.concatenate([start[None], pos]), axis=0)
        assert np.any(np.all(moved == 0.0, axis=-1))


def test_forecast_in_another_current_takes_the_python_step():
    from uuvplan.env.currents import UniformCurrent
    from uuvplan.env.obstacles.forecaster import _Forecaster

    current = UniformCurrent(0.2, -0.1) + VortexField.random(np.random.default_rng(2), (0, 0, 5000, 5000), 2)
    p, v = np.array([[1000.0, 2000.0], [3000.0, 1500.0]]), np.array([[0.3, 0.0], [0.0, -0.2]])
    ref = _Forecaster(0.0, p.copy(), v.copy(), 0.3, 1800.0, None, current)
    fast = _Forecaster(0.0, p.copy(), v.copy(), 0.3, 1800.0, None, current)
    rows = [ref.step(30.0) for _ in range(10)]
    pos, sig = fast.steps([30.0] * 10)
    assert np.array_equal(pos, np.array([r[0] for r in rows]))
    assert np.array_equal(sig, np.array([r[1] for r in rows]))  # the same numpy step, exactly

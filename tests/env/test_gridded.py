"""Gridded current: interpolation, land (NaN) cells, serialisation."""

import json

import numpy as np
import pytest

from uuvplan.env.currents import UniformCurrent, VortexField
from uuvplan.env.gridded import GriddedCurrent
from uuvplan.env.landmask import LandMask

BOUNDS = (0.0, 0.0, 10_000.0, 10_000.0)
SQUARE = np.array([[4000.0, 4000.0], [6000.0, 4000.0], [6000.0, 6000.0], [4000.0, 6000.0]])


def _points(seed, n=5000):
    rng = np.random.default_rng(seed)
    return rng.uniform(0, 10_000, n), rng.uniform(0, 10_000, n), rng.uniform(0, 3600, n)


def test_from_field_matches_analytic_paper_grid():
    field = VortexField.random(np.random.default_rng(1), BOUNDS)
    grid = GriddedCurrent.from_field(field, BOUNDS, shape=(200, 200))
    assert grid.shape == (1, 200, 200)
    x, y, _ = _points(0)
    err = np.hypot(*np.subtract(grid.velocity(0.0, x, y), field.velocity(0.0, x, y)))
    assert err.max() < 0.02  # bilinear error at 50 m spacing
    # Exact at the nodes.
    np.testing.assert_allclose(grid.velocity(0.0, grid.x[3], grid.y[7])[0], grid.u[0, 7, 3])


def test_time_interpolation_and_clamping():
    field = VortexField.random(np.random.default_rng(2), BOUNDS)
    times = np.arange(0.0, 1801.0, 120.0)
    grid = GriddedCurrent.from_field(field, BOUNDS, shape=(101, 101), times=times)
    x, y, t = _points(1)
    t = t / 2
    err = np.hypot(*np.subtract(grid.velocity(t, x, y), field.velocity(t, x, y)))
    assert err.max() < 0.03
    # Clamped outside the time range.
    np.testing.assert_array_equal(grid.velocity(-500.0, x, y)[0], grid.velocity(0.0, x, y)[0])
    np.testing.assert_array_equal(grid.velocity(1e6, x, y)[1], grid.velocity(1800.0, x, y)[1])


def test_linear_field_is_exact():
    xs = np.linspace(0, 1000, 11)
    ys = np.linspace(0, 500, 6)
    gx, gy = np.meshgrid(xs, ys)
    u = np.stack([0.001 * gx + 0.002 * gy, 1 + 0.001 * gx + 0.002 * gy])
    grid = GriddedCurrent([0.0, 100.0], xs, ys, u, -u)
    q = np.random.default_rng(0).uniform(0, 500, (3, 40))
    t = np.array([[0.0], [25.0], [100.0]])
    expect = 0.001 * q + 0.002 * q * 0.5 + t / 100.0
    np.testing.assert_allclose(grid.velocity(t, q, q * 0.5)[0], expect, atol=1e-12)
    np.testing.assert_allclose(grid.velocity(t, q, q * 0.5)[1], -expect, atol=1e-12)


def test_nan_cells_are_land_not_still_water():
    land = LandMask.from_polygons([SQUARE], BOUNDS, (200, 200))
    grid = GriddedCurrent.from_field(UniformCurrent(0.5, 0.2), BOUNDS, (101, 101), land=land)
    u, v = grid.velocity(0.0, [5000.0, 1000.0], [5000.0, 1000.0])
    assert u[0] == 0.0 and v[0] == 0.0  # on land: zero, never NaN
    assert u[1] == pytest.approx(0.5) and v[1] == pytest.approx(0.2)
    mask = grid.land_mask()
    assert mask is not None
    np.testing.assert_array_equal(mask.is_water([5000.0, 1000.0, 3000.0], [5000.0, 1000.0, 8000.0]), [False, True, True])
    assert GriddedCurrent.from_field(UniformCurrent(0.5, 0.2), BOUNDS, (11, 11)).land_mask() is None
    assert np.all(np.isfinite(grid.velocity(0.0, *np.meshgrid(np.linspace(0, 1e4, 77), np.linspace(0, 1e4, 77)))))


def test_outside_modes():
    xs = np.linspace(0, 100, 3)
    u = np.ones((1, 3, 3))
    zero = GriddedCurrent([0.0], xs, xs, u, u)
    assert zero.velocity(0.0, -10.0, 50.0)[0] == 0.0
    near = GriddedCurrent([0.0], xs, xs, u, u, outside="nearest")
    assert near.velocity(0.0, -10.0, 50.0)[0] == 1.0
    strict = GriddedCurrent([0.0], xs, xs, u, u, outside="error")
    with pytest.raises(ValueError):
        strict.velocity(0.0, 200.0, 50.0)


def test_validation_and_roundtrip():
    xs = np.linspace(0, 100, 3)
    with pytest.raises(ValueError):
        GriddedCurrent([0.0], xs, xs, np.ones((1, 2, 3)), np.ones((1, 2, 3)))
    with pytest.raises(ValueError):
        GriddedCurrent([0.0], [0.0, 1.0, 5.0], xs, np.ones((1, 3, 3)), np.ones((1, 3, 3)))
    u = np.ones((2, 3, 3))
    u[1, 1, 1] = np.nan
    grid = GriddedCurrent([0.0, 10.0], xs, xs, u, 2 * u)
    back = GriddedCurrent.from_dict(json.loads(json.dumps(grid.to_dict())))
    np.testing.assert_array_equal(back.u, grid.u)
    assert back.land_mask() is not None

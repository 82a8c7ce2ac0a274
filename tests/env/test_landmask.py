"""Land mask path queries and water-only distances."""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.env.landmask import LandMask
from uuvplan.errors import InfeasibleProblemError

BOUNDS = (0.0, 0.0, 10_000.0, 10_000.0)


def strip_mask() -> LandMask:
    """100 x 100 cells of 10 m with a one-cell-wide land strip at x in [500, 510)."""
    water = np.ones((100, 100), dtype=bool)
    water[:, 50] = False
    return LandMask(water, (0.0, 0.0, 1000.0, 1000.0))


def peninsula_mask(shape: tuple[int, int] = (200, 200)) -> LandMask:
    """A 200 m wide peninsula from the south coast up to y = 7 km at x ~ 5 km."""
    poly = np.array([[4900.0, -10.0], [5100.0, -10.0], [5100.0, 7000.0], [4900.0, 7000.0]])
    return LandMask.from_polygons([poly], BOUNDS, shape)


def test_thin_strip_between_two_samples_is_caught() -> None:
    mask = strip_mask()
    # Both vertices in water, 800 m apart, the 10 m strip between them.
    assert mask.path_touches_land([100.0, 900.0], [500.0, 500.0])
    assert not mask.path_touches_land([100.0, 400.0], [500.0, 500.0])
    assert not mask.segment_is_clear([100.0, 500.0], [900.0, 520.0])


def test_diagonal_corner_cut_is_caught() -> None:
    water = np.ones((10, 10), dtype=bool)
    water[5, 4] = False  # cell x in [4, 5), y in [5, 6) on 1 m cells
    mask = LandMask(water, (0.0, 0.0, 10.0, 10.0))
    # This segment clips the lower-left corner of the land cell.
    assert not mask.segment_is_clear([3.5, 4.5], [4.6, 5.1])
    # This one passes below it, through the diagonal neighbour only.
    assert mask.segment_is_clear([3.5, 4.5], [5.5, 4.9])


def test_population_of_paths_vectorised() -> None:
    mask = strip_mask()
    x = np.array([[[100.0, 200.0, 300.0], [100.0, 700.0, 800.0]], [[600.0, 700.0, 900.0]] * 2])
    y = np.full_like(x, 300.0)
    out = mask.path_touches_land(x, y)
    assert out.shape == (2, 2)
    assert out.tolist() == [[False, True], [False, False]]


def test_leaving_the_area_or_nan_touches_land() -> None:
    mask = LandMask.all_water((0.0, 0.0, 100.0, 100.0), (10, 10))
    assert mask.path_touches_land([50.0, 150.0], [50.0, 50.0])
    assert mask.path_touches_land([50.0, np.nan], [50.0, 50.0])
    assert not mask.path_touches_land([1.0, 99.0], [1.0, 99.0])


def test_water_distances_go_around_the_peninsula() -> None:
    mask = peninsula_mask()
    pts = np.array([[2000.0, 2000.0], [8000.0, 2000.0], [2000.0, 9000.0], [8000.0, 9000.0]])
    d = mask.water_distances(pts, resolution=200.0)
    assert d.shape == (4, 4)
    np.testing.assert_allclose(d, d.T)
    assert np.all(np.diag(d) == 0.0)
    # West -> east in the south must round the tip at y ~ 7 km.
    lower = 2 * np.hypot(3000.0, 5000.0)
    assert d[0, 1] > 6000.0 * 1.5
    assert lower * 0.999 < d[0, 1] < lower * 1.05
    # Clear straight lines are exact.
    assert d[0, 2] == pytest.approx(7000.0)
    assert d[2, 3] == pytest.approx(6000.0)


def test_water_distances_open_water_is_straight_line() -> None:
    mask = LandMask.all_water(BOUNDS, (100, 100))
    rng = np.random.default_rng(3)
    pts = rng.uniform(100.0, 9900.0, (6, 2))
    d = mask.water_distances(pts)
    expected = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    np.testing.assert_allclose(d, expected, rtol=1e-12, atol=1e-9)


def test_unreachable_is_inf_and_water_path_raises() -> None:
    water = np.ones((50, 50), dtype=bool)
    water[:, 25] = False  # a wall from south to north edge
    mask = LandMask(water, BOUNDS)
    d = mask.water_distances([[1000.0, 5000.0], [9000.0, 5000.0], [2000.0, 5000.0]])
    assert np.isinf(d[0, 1]) and np.isfinite(d[0, 2])
    with pytest.raises(InfeasibleProblemError):
        mask.water_path([1000.0, 5000.0], [9000.0, 5000.0])


def test_water_path_is_clear_and_rounds_the_tip() -> None:
    mask = peninsula_mask()
    path = mask.water_path([2000.0, 2000.0], [8000.0, 2000.0], resolution=200.0)
    np.testing.assert_allclose(path[0], [2000.0, 2000.0])
    np.testing.assert_allclose(path[-1], [8000.0, 2000.0])
    assert not mask.path_touches_land(path[:, 0], path[:, 1])
    assert path[:, 1].max() > 7000.0
    straight = mask.water_path([2000.0, 2000.0], [2000.0, 9000.0])
    assert straight.shape == (2, 2)


def test_nearest_water_and_coarsen() -> None:
    mask = strip_mask()
    x, y = mask.nearest_water([505.0, 200.0, 2000.0], [300.0, 300.0, 300.0])
    assert mask.is_water(x, y).all()
    assert x[1] == 200.0 and y[1] == 300.0  # already in water: unchanged
    assert abs(x[0] - 505.0) <= 10.0
    coarse = mask.coarsen(10)
    assert coarse.shape == (10, 10) and coarse.bounds == mask.bounds
    assert not coarse.water[:, 5].any() and coarse.water[:, 0].all()
    assert mask.coarsen(10, "any").water.all()
    with pytest.raises(ValueError, match="divide"):
        mask.coarsen(3)


def test_distance_to_land_is_the_brute_force_distance_between_cell_centres() -> None:
    rng = np.random.default_rng(9)
    water = rng.random((12, 17)) > 0.2
    mask = LandMask(water, (0.0, 0.0, 34.0, 18.0))  # cells of 2 m x 1.5 m
    dx, dy = mask.cell_size
    ry, rx = np.nonzero(~water)
    gy, gx = np.mgrid[0:12, 0:17]
    brute = np.min(np.hypot((gx[..., None] - rx) * dx, (gy[..., None] - ry) * dy), axis=-1)
    np.testing.assert_allclose(mask.distance_to_land(), brute, rtol=1e-12, atol=1e-12)
    # The ring just outside the area as land too: rows/columns -1 and n.
    ring_y = np.concatenate([np.full(19, -1), np.full(19, 12), np.arange(12), np.arange(12)])
    ring_x = np.concatenate([np.arange(-1, 18), np.arange(-1, 18), np.full(12, -1), np.full(12, 17)])
    ry2, rx2 = np.concatenate([ry, ring_y]), np.concatenate([rx, ring_x])
    brute2 = np.min(np.hypot((gx[..., None] - rx2) * dx, (gy[..., None] - ry2) * dy), axis=-1)
    np.testing.assert_allclose(mask.distance_to_land(outside_is_land=True), brute2, rtol=1e-12, atol=1e-12)
    # Computed once, read-only.
    assert mask.distance_to_land() is mask.distance_to_land()
    assert not mask.distance_to_land().flags.writeable

"""Random stations go to the largest body of water only (a cut-off pocket can never be visited)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from uuvplan.env.landmask import LandMask
from uuvplan.env.stations import sample_fixed_positions

BOUNDS = (0.0, 0.0, 4000.0, 4000.0)


def lagoon_mask() -> LandMask:
    # A land ring round a 1 km x 1 km lagoon in the middle: two bodies of water.
    c = (np.arange(400) + 0.5) * 10.0  # cell centres [m] of a 10 m raster
    x, y = np.meshgrid(c, c)
    ring = (np.maximum(abs(x - 2000), abs(y - 2000)) < 1000) & (np.maximum(abs(x - 2000), abs(y - 2000)) > 500)
    return LandMask(~ring, BOUNDS)


def test_stations_never_land_in_a_cut_off_lagoon() -> None:
    land = lagoon_mask()
    # the reference: scipy's own labelling of the raster, independent of the mask's cache
    labels, n = ndimage.label(land.water, structure=np.ones((3, 3), dtype=bool))
    assert n == 2
    sizes = np.bincount(labels.ravel())[1:]
    outer = int(np.argmax(sizes)) + 1
    pts = sample_fixed_positions(np.random.default_rng(0), land, 400)
    row, col, inside = land.cell_index(pts[:, 0], pts[:, 1])
    assert inside.all() and (labels[row, col] == outer).all()
    # the lagoon holds ~1/13 of the water: uniform draws over all water would put ~30 there
    lagoon = (pts[:, 0] > 1500) & (pts[:, 0] < 2500) & (pts[:, 1] > 1500) & (pts[:, 1] < 2500)
    assert not lagoon.any()


def test_open_sea_and_one_body_are_plain_water() -> None:
    land = LandMask.all_water(BOUNDS, (100, 100))
    x = np.array([10.0, 3999.0, -5.0])
    y = np.array([10.0, 10.0, 10.0])
    assert land.in_main_water(x, y).tolist() == [True, True, False]
    assert land.water_bodies()[1] == 1


def test_a_perturbed_station_stays_in_its_body_of_water() -> None:
    from uuvplan.scenario.trials import _perturb_anchors

    land = lagoon_mask()
    labels, _ = ndimage.label(land.water, structure=np.ones((3, 3), dtype=bool))
    # one station in the lagoon, one just outside the ring; sigma spans the ring (500 m wide)
    anchors = np.array([[2000.0, 2000.0, 10.0], [3100.0, 2000.0, 10.0]] * 50)
    moved = _perturb_anchors(np.random.default_rng(2), anchors, land, 900.0, 0.0, 100.0)
    body = lambda p: labels[land.cell_index(p[:, 0], p[:, 1])[:2]]  # noqa: E731
    assert (body(moved) == body(anchors)).all()
    assert not np.array_equal(moved, anchors)  # they did move

"""Geographic anchor and local projection."""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.errors import DataFormatError, ScenarioError
from uuvplan.geo import GeoAnchor, LocalProjection


def test_anchor_is_the_origin() -> None:
    proj = LocalProjection(GeoAnchor(148.95, -20.35))
    x, y = proj.to_local(148.95, -20.35)
    assert abs(float(x)) < 1e-6 and abs(float(y)) < 1e-6


@pytest.mark.parametrize("lon, lat", [(148.95, -20.35), (151.2, -33.86), (5.2, 59.1), (-179.9, 0.0)])
def test_round_trip_within_one_metre(lon: float, lat: float) -> None:
    proj = GeoAnchor(lon, lat).projection()
    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, 10_000.0, 200)
    y = rng.uniform(0.0, 10_000.0, 200)
    lo, la = proj.to_lonlat(x, y)
    x2, y2 = proj.to_local(lo, la)
    assert np.max(np.hypot(x2 - x, y2 - y)) < 1.0


def test_axes_point_east_and_north_with_true_scale() -> None:
    proj = GeoAnchor(151.2, -33.86).projection()
    # 0.01 deg of latitude is about 1109 m near 34 S; going north increases y only.
    x, y = proj.to_local(151.2, -33.85)
    assert abs(float(x)) < 1.0
    assert 1100.0 < float(y) < 1120.0
    x, y = proj.to_local(151.21, -33.86)
    assert 900.0 < float(x) < 940.0  # 0.01 deg lon * cos(33.86 deg) * 111.3 km
    assert abs(float(y)) < 5.0


def test_vectorised_broadcast_shape() -> None:
    proj = GeoAnchor(0.0, 45.0).projection()
    x, y = proj.to_local(np.zeros((3, 4)), 45.0)
    assert x.shape == (3, 4) and y.shape == (3, 4)


def test_anchor_validation_and_dict() -> None:
    a = GeoAnchor(10.5, -3.25)
    assert GeoAnchor.from_dict(a.to_dict()) == a
    with pytest.raises(ScenarioError, match="lon"):
        GeoAnchor(200.0, 0.0)
    with pytest.raises(ScenarioError, match="lat"):
        GeoAnchor(0.0, 95.0)
    with pytest.raises(DataFormatError, match="lon"):
        GeoAnchor.from_dict({"lat": 1.0})

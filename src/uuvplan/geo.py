"""Geographic anchor and the local metric projection.

The planners work in a local Cartesian frame (x east, y north, metres) whose
origin is the south-west corner of the operating area.  :class:`GeoAnchor`
records where that origin lies on the Earth, and :class:`LocalProjection`
converts between lon/lat (degrees, WGS 84) and local metres.

Projection choice: a transverse Mercator projection on the WGS 84 ellipsoid
whose central meridian and latitude of origin pass through the anchor
(``false_easting = false_northing = 0``).  Why transverse Mercator:

* it is conformal, so local angles (headings, current directions) are exact
  and grid north equals true north along the anchor meridian;
* on a 10-100 km area around its central meridian its scale error is of the
  order of ``(d / R)^2 / 2`` (about 1e-6 at 10 km, 1e-4 at 100 km), far below
  any planning tolerance, and it is an exact ellipsoidal mapping (not the
  flat-earth ``dx = R cos(lat) dlon`` shortcut, which bends with latitude);
* the inverse is exact, so lon/lat -> metres -> lon/lat round-trips to
  millimetres.

An azimuthal equidistant projection would keep distances from the anchor
exact but not angles; for a motion planner in a current field headings
matter more, hence TM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.errors import DataFormatError, ScenarioError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class GeoAnchor:
    """Geographic position of the local origin (x = 0, y = 0).

    Parameters
    ----------
    lon : float
        Longitude of the origin [degrees east, WGS 84], in [-180, 180].
    lat : float
        Latitude of the origin [degrees north, WGS 84], in [-85, 85] (a local
        transverse Mercator frame is not meant for the poles).
    """

    lon: float
    lat: float

    def __post_init__(self) -> None:
        lon = float(self.lon)
        lat = float(self.lat)
        if not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
            raise ScenarioError(f"anchor lon must be in [-180, 180] degrees, got {self.lon}")
        if not (math.isfinite(lat) and -85.0 <= lat <= 85.0):
            raise ScenarioError(f"anchor lat must be in [-85, 85] degrees, got {self.lat}")
        object.__setattr__(self, "lon", lon)
        object.__setattr__(self, "lat", lat)

    def to_dict(self) -> dict[str, float]:
        """JSON-ready ``{"lon": ..., "lat": ...}`` [degrees]."""
        return {"lon": self.lon, "lat": self.lat}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GeoAnchor:
        """Inverse of :meth:`to_dict`; a missing or non-numeric key is a DataFormatError."""
        try:
            return cls(float(data["lon"]), float(data["lat"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise DataFormatError(
                f"anchor needs numeric 'lon' and 'lat' keys (degrees), got {data!r}"
            ) from exc

    def projection(self) -> LocalProjection:
        """The :class:`LocalProjection` centred at this anchor."""
        return LocalProjection(self)


class LocalProjection:
    """Conversion between lon/lat [deg] and local metres (x east, y north).

    Transverse Mercator on WGS 84 centred at ``anchor`` (see the module
    docstring for why); ``to_local(anchor.lon, anchor.lat) == (0, 0)``.
    Both directions are vectorised and broadcast their inputs.
    """

    def __init__(self, anchor: GeoAnchor) -> None:
        self.anchor = anchor

    @cached_property
    def _transformer(self) -> Any:
        from pyproj import CRS, Transformer

        crs = CRS.from_proj4(
            f"+proj=tmerc +lat_0={self.anchor.lat!r} +lon_0={self.anchor.lon!r} "
            "+k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"
        )
        return Transformer.from_crs("EPSG:4326", crs, always_xy=True)

    def to_local(self, lon: ArrayLike, lat: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Project ``lon, lat`` [degrees] to local ``x, y`` [m]."""
        lo, la = np.broadcast_arrays(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float))
        x, y = self._transformer.transform(lo, la)
        return np.asarray(x, dtype=float), np.asarray(y, dtype=float)

    def to_lonlat(self, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Inverse: local ``x, y`` [m] to ``lon, lat`` [degrees]."""
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        lon, lat = self._transformer.transform(xa, ya, direction="INVERSE")
        return np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)

    def __repr__(self) -> str:
        return f"LocalProjection({self.anchor!r})"

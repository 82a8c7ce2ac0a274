"""Current given on a regular (t, y, x) grid and interpolated (canonical gridded form).

:class:`GriddedCurrent` is the form every external data source (NetCDF ocean
models, see :mod:`uuvplan.env.netcdf`) is converted to once, and the form of
the paper's 200 x 200 grid computed from the analytic vortex field
(:meth:`GriddedCurrent.from_field`).

Interpolation rules (vectorised, t/x/y broadcast):

* space: bilinear between the grid nodes ``x[j], y[i]`` [m];
* time: linear between the grid times [s], clamped outside their range (a
  single time is a steady field);
* outside the spatial grid: ``outside="zero"`` (default) gives zero current,
  ``"nearest"`` holds the edge value, ``"error"`` raises ``ValueError``;
* land: a NaN node (at any time) is land.  A query whose nearest node is
  land returns zero velocity there, and :meth:`GriddedCurrent.land_mask`
  reports those cells as land -- land is never mistaken for still water.
  Next to the coast, NaN neighbours count as zero in the bilinear weights,
  so the current tapers to zero at the shore (no NaN ever leaks out).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.env.currents import CurrentField, FloatArray, _broadcast, register_current_type
from uuvplan.env.landmask import LandMask
from uuvplan.errors import DataFormatError

_OUTSIDE = ("zero", "nearest", "error")


def _regular(axis: FloatArray, name: str) -> tuple[float, float]:
    """Origin and (positive) step of a strictly increasing, evenly spaced axis."""
    if axis.ndim != 1 or axis.size < 1 or not np.all(np.isfinite(axis)):
        raise ValueError(f"gridded current {name} must be a finite 1-D array")
    if axis.size == 1:
        return float(axis[0]), 1.0
    step = np.diff(axis)
    h = float(step.mean())
    if not np.all(step > 0) or np.max(np.abs(step - h)) > 1e-6 * max(abs(h), 1.0):
        raise ValueError(f"gridded current {name} must be increasing and evenly spaced")
    return float(axis[0]), h


@dataclass(frozen=True, eq=False)
class GriddedCurrent(CurrentField):
    """Current ``u, v`` [m/s] on nodes ``(times, y, x)``, interpolated.

    Parameters
    ----------
    times : array, shape (nt,)
        Node times [s since mission start], increasing (any spacing).
    x, y : array, shape (nx,), (ny,)
        Node coordinates [m], increasing and evenly spaced (a single node is
        allowed along an axis: the field is constant along it).
    u, v : array, shape (nt, ny, nx)
        Eastward / northward current [m/s]; NaN marks land.
    outside : {"zero", "nearest", "error"}
        What a query outside the spatial grid returns (see module docstring).
    """

    times: FloatArray
    x: FloatArray
    y: FloatArray
    u: FloatArray
    v: FloatArray
    outside: str = "zero"

    def __post_init__(self) -> None:
        for name in ("times", "x", "y"):
            object.__setattr__(self, name, np.atleast_1d(np.array(getattr(self, name), dtype=float)))
        shape = (self.times.size, self.y.size, self.x.size)
        for name in ("u", "v"):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.ndim == 2:
                arr = arr[None]
            if arr.shape != shape:
                raise ValueError(f"gridded current {name} must have shape (nt, ny, nx) = {shape}, got {arr.shape}")
            object.__setattr__(self, name, arr)
        if np.any(np.diff(self.times) <= 0) or not np.all(np.isfinite(self.times)):
            raise ValueError("gridded current times must be finite and strictly increasing")
        if self.outside not in _OUTSIDE:
            raise ValueError(f"gridded current outside must be one of {_OUTSIDE}, got {self.outside!r}")
        x0, dx = _regular(self.x, "x")
        y0, dy = _regular(self.y, "y")
        land: NDArray[np.bool_] = np.asarray(np.isnan(self.u).any(axis=0) | np.isnan(self.v).any(axis=0))
        # Zero-filled copies for interpolation, so NaN never leaks into a result.
        uf = np.where(np.isnan(self.u), 0.0, self.u)
        vf = np.where(np.isnan(self.v), 0.0, self.v)
        frozen: list[NDArray[Any]] = [self.times, self.x, self.y, self.u, self.v, land, uf, vf]
        for arr in frozen:
            arr.setflags(write=False)
        object.__setattr__(self, "_geom", (x0, dx, y0, dy))
        object.__setattr__(self, "_land", land)
        object.__setattr__(self, "_filled", (uf, vf))

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_field(
        cls,
        field: CurrentField,
        bounds: Sequence[float],
        shape: tuple[int, int] = (200, 200),
        times: ArrayLike | None = None,
        *,
        land: LandMask | None = None,
        outside: str = "zero",
    ) -> GriddedCurrent:
        """Sample ``field`` on ``shape = (ny, nx)`` nodes spanning ``bounds`` [m].

        Nodes run from ``xmin`` to ``xmax`` inclusive (likewise y), so the
        whole area interpolates.  ``times`` [s] default to ``[0.0]`` (a steady
        snapshot).  Nodes on land of ``land`` (if given) become NaN.  With the
        paper's 200 x 200 grid over 10 km (50 m spacing) the bilinear error of
        the default vortices is a few mm/s.
        """
        xmin, ymin, xmax, ymax = map(float, bounds)
        ny, nx = shape
        if ny < 1 or nx < 1:
            raise ValueError(f"grid shape must be positive, got {shape}")
        xs = np.linspace(xmin, xmax, nx)
        ys = np.linspace(ymin, ymax, ny)
        ts = np.atleast_1d(np.asarray([0.0] if times is None else times, dtype=float))
        gx, gy = np.meshgrid(xs, ys)
        u, v = field.velocity(ts[:, None, None], gx[None], gy[None])
        if land is not None:
            dry = ~land.is_water(gx, gy)
            u = np.where(dry, np.nan, u)
            v = np.where(dry, np.nan, v)
        return cls(ts, xs, ys, u, v, outside)

    # -- geometry -----------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int, int]:
        """Grid shape ``(nt, ny, nx)``."""
        nt, ny, nx = self.u.shape
        return nt, ny, nx

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Extent of the nodes ``(xmin, ymin, xmax, ymax)`` [m]."""
        return float(self.x[0]), float(self.y[0]), float(self.x[-1]), float(self.y[-1])

    def land_mask(self) -> LandMask | None:
        """Land of the NaN nodes as a :class:`LandMask` (one cell per node), or None.

        Cell ``(i, j)`` is centred on node ``(y[i], x[j])``, so the mask
        bounds extend half a spacing beyond the nodes.
        """
        land: NDArray[np.bool_] = self._land  # type: ignore[attr-defined]
        if not land.any():
            return None
        x0, dx, y0, dy = self._geom  # type: ignore[attr-defined]
        ny, nx = land.shape
        bounds = (x0 - dx / 2, y0 - dy / 2, x0 + (nx - 0.5) * dx, y0 + (ny - 0.5) * dy)
        return LandMask(~land, bounds)

    # -- evaluation ---------------------------------------------------------------------------
    def _axis(
        self, q: FloatArray, origin: float, step: float, n: int
    ) -> tuple[NDArray[np.intp], FloatArray, NDArray[np.bool_]]:
        """Lower index, weight of the upper node, inside flag along one axis."""
        s = (q - origin) / step
        inside = (s >= -1e-9) & (s <= n - 1 + 1e-9)
        s = np.clip(s, 0.0, n - 1)
        if n == 1:
            return np.zeros(q.shape, dtype=np.intp), np.zeros(q.shape), np.ones(q.shape, dtype=bool)
        i = np.minimum(np.floor(s).astype(np.intp), n - 2)
        return i, s - i, inside

    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        ta, xa, ya = _broadcast(t, x, y)
        x0, dx, y0, dy = self._geom  # type: ignore[attr-defined]
        nt, ny, nx = self.shape
        j, fx, in_x = self._axis(xa, x0, dx, nx)
        i, fy, in_y = self._axis(ya, y0, dy, ny)
        inside = in_x & in_y & np.isfinite(xa) & np.isfinite(ya)
        if self.outside == "error" and not np.all(inside):
            raise ValueError("current queried outside its grid (GriddedCurrent outside='error')")
        if nt == 1:
            k = np.zeros(ta.shape, dtype=np.intp)
            ft = np.zeros(ta.shape)
        else:
            k = np.clip(np.searchsorted(self.times, ta, side="right") - 1, 0, nt - 2)
            ft = np.clip((ta - self.times[k]) / (self.times[k + 1] - self.times[k]), 0.0, 1.0)
        k1 = np.minimum(k + 1, nt - 1)
        i1 = np.minimum(i + 1, ny - 1)
        j1 = np.minimum(j + 1, nx - 1)
        w00 = (1 - fy) * (1 - fx)
        w01 = (1 - fy) * fx
        w10 = fy * (1 - fx)
        w11 = fy * fx
        out = []
        for arr in self._filled:  # type: ignore[attr-defined]
            a = arr[k, i, j] * w00 + arr[k, i, j1] * w01 + arr[k, i1, j] * w10 + arr[k, i1, j1] * w11
            b = arr[k1, i, j] * w00 + arr[k1, i, j1] * w01 + arr[k1, i1, j] * w10 + arr[k1, i1, j1] * w11
            out.append(a * (1 - ft) + b * ft)
        # Land: the nearest node is NaN.
        ni = np.where(fy >= 0.5, i1, i)
        nj = np.where(fx >= 0.5, j1, j)
        dry = self._land[ni, nj]  # type: ignore[attr-defined]
        keep = ~dry & (inside | (self.outside == "nearest"))
        return np.where(keep, out[0], 0.0), np.where(keep, out[1], 0.0)

    # -- serialisation ------------------------------------------------------------------------
    def is_steady(self) -> bool:
        """True for a single time node."""
        return self.times.size == 1

    def speed_bound(self) -> float | None:
        """The largest node speed: interpolation weights are convex, so no point between
        nodes is faster (land nodes, NaN, count as still water)."""
        speed = np.hypot(np.nan_to_num(self.u), np.nan_to_num(self.v))
        return float(speed.max()) if speed.size else 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (NaN land nodes as ``null``)."""

        def nested(a: FloatArray) -> Any:
            obj = a.astype(object)
            obj[np.isnan(a)] = None
            return obj.tolist()

        return {
            "type": "gridded",
            "times": self.times.tolist(),
            "x": self.x.tolist(),
            "y": self.y.tolist(),
            "u": nested(self.u),
            "v": nested(self.v),
            "outside": self.outside,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GriddedCurrent:
        """Inverse of :meth:`to_dict`."""
        try:
            u = np.array(data["u"], dtype=float)  # None -> nan
            v = np.array(data["v"], dtype=float)
            return cls(data["times"], data["x"], data["y"], u, v, data.get("outside", "zero"))
        except (KeyError, TypeError, ValueError) as exc:
            raise DataFormatError(f"gridded current: bad or missing key ({exc}); expected times, x, y, u, v") from exc


register_current_type("gridded", GriddedCurrent.from_dict)

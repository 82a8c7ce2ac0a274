"""Helpers shared by the obstacle models: array types, (de)serialisation, knot grids, placement."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import DataFormatError

if TYPE_CHECKING:
    from uuvplan.env.currents import CurrentField
    from uuvplan.env.landmask import LandMask

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def vortex_rows(current: CurrentField | None, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The vortex parameters ``(cx, cy, radius, strength)`` at times ``t`` [s], ``(t.size, nv)``
    each and contiguous, as the compiled obstacle steps take them (``nv = 0`` without a current;
    ``current`` is a :class:`~uuvplan.env.currents.VortexField` or None)."""
    if current is None:
        none = np.zeros((t.size, 0))
        return none, none, none, none
    cx, cy, radius, strength = (np.ascontiguousarray(x, dtype=float)
                                for x in current.parameters(t))  # type: ignore[attr-defined]
    return cx, cy, radius, strength


def land_raster(land: LandMask | None) -> tuple[NDArray[np.bool_], tuple[float, float], tuple[float, float]]:
    """The water raster, its lower-left corner and cell size [m] as the compiled obstacle steps
    take them (a dummy 1 x 1 raster without land)."""
    if land is None:
        return np.zeros((1, 1), dtype=bool), (0.0, 0.0), (1.0, 1.0)
    x0, y0 = land.bounds[:2]
    return np.ascontiguousarray(land.water), (float(x0), float(y0)), land.cell_size


def _dump(obj: Any, tag: str, keys: tuple[str, ...]) -> dict[str, Any]:
    """JSON-ready dict of ``obj``'s fields ``keys`` under type ``tag`` (inverse: :func:`_load`)."""
    out: dict[str, Any] = {"type": tag}
    for k in keys:
        val = getattr(obj, k)
        out[k] = val.tolist() if isinstance(val, np.ndarray) else val
    return out


def _load(cls: Any, data: dict[str, Any], keys: Sequence[str], **fixed: Any) -> Any:
    """Build ``cls(**{k: data[k]})``; bad data is a DataFormatError naming the class."""
    try:
        return cls(**{k: data[k] for k in keys}, **fixed)
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFormatError(
            f"{cls.__name__}: bad or missing key ({exc}); expected the keys of {cls.__name__}.to_dict()"
        ) from exc


def _no_knots() -> tuple[IntArray, FloatArray]:
    return np.zeros(0, dtype=np.intp), np.zeros(0)


def _grid_knots(
    ta: FloatArray, tb: FloatArray, origin: float, step: float, k_min: int | None = None, k_max: int | None = None
) -> tuple[IntArray, FloatArray]:
    """``(segment index, time)`` of the grid times ``origin + k step`` strictly inside
    each ``(ta_i, tb_i)``, with ``k`` limited to ``[k_min, k_max]`` when given."""
    lo = np.floor((ta - origin) / step) + 1.0
    hi = np.ceil((tb - origin) / step) - 1.0
    if k_min is not None:
        lo = np.maximum(lo, k_min)
    if k_max is not None:
        hi = np.minimum(hi, k_max)
    counts = np.maximum(hi - lo + 1.0, 0.0)
    total = float(counts.sum())
    if total > 5e7:
        raise ValueError(
            f"swept_clearance: the segments span {total:.3g} knots of a {step:g} s grid; split them"
        )
    n = counts.astype(np.intp)
    seg = np.repeat(np.arange(ta.size, dtype=np.intp), n)
    first = np.repeat(np.cumsum(n) - n, n)
    k = lo.astype(np.int64)[seg] + (np.arange(seg.size) - first)
    return seg, np.asarray(origin + k * step, dtype=float)


def _frozen(value: Any, ndim: int | None = None) -> FloatArray:
    arr = np.array(value, dtype=float)
    if ndim == 1:
        arr = np.atleast_1d(arr)
    arr.setflags(write=False)
    return arr


def water_points(rng: np.random.Generator, land: LandMask, count: int, max_tries: int = 1000) -> FloatArray:
    """``count`` points ``(count, 2)`` [m] uniform over the water of ``land``.

    Rejection sampling over ``land.bounds``; raises ``ValueError`` when the
    area has (almost) no water.
    """
    xmin, ymin, xmax, ymax = land.bounds
    out = np.empty((0, 2))
    for _ in range(max_tries):
        if len(out) >= count:
            break
        need = 2 * (count - len(out)) + 4
        pts = np.column_stack([rng.uniform(xmin, xmax, need), rng.uniform(ymin, ymax, need)])
        out = np.vstack([out, pts[land.is_water(pts[:, 0], pts[:, 1])]])
    if len(out) < count:
        raise ValueError("cannot place obstacles: the operating area has no water")
    return out[:count]


#: Radius factor of the isotropic 2-D Gaussian circle holding 98 % of the mass.
def confidence_factor(confidence: float) -> float:
    """``z`` with ``P(|N2(0, s^2 I)| <= z s) = confidence`` (2-D Rayleigh quantile)."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    return math.sqrt(-2.0 * math.log1p(-confidence))

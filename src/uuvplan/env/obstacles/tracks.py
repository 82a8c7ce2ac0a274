"""Moving obstacles predicted along forecast tracks through the current and around the coast."""

from __future__ import annotations

import itertools
import math
import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from uuvplan.env.obstacles._common import (
    FloatArray,
    IntArray,
    _dump,
    _frozen,
    _grid_knots,
    _load,
    confidence_factor,
)
from uuvplan.env.obstacles.base import ObstacleField
from uuvplan.env.obstacles.forecaster import _Forecaster

if TYPE_CHECKING:
    from uuvplan.env.currents import CurrentField
    from uuvplan.env.landmask import LandMask

#: Knots a lazily extended forecast computes ahead of the latest query.
FORECAST_CHUNK = 8


def _first_knot(t_now: float, grid_t0: float, dt: float) -> int:
    """Index of the first grid knot ``grid_t0 + k dt`` after ``t_now`` (one within 1 ms is merged)."""
    return math.floor((t_now - grid_t0) / dt + 1e-3 / dt) + 1


@dataclass(frozen=True, eq=False)
class PredictedTracks(ObstacleField):
    """Moving obstacles predicted from one observation at ``t_now`` [s] along forecast tracks.

    The prediction of :meth:`MovingObstacles.predicted` for an obstacle field
    that knows its land and current.  Knots at ``t_now`` and at the truth's
    grid times ``grid_t0 + k dt`` after it, up to ``t_end`` (after which
    the truth is held, and so is the prediction); in between, everything is
    linearly interpolated, like the truth.  At knot ``j``::

        centre = m_j                        (mean track, see _Forecaster)
        radius = body + z * s_j + growth * (t_j - t_now)

    ``s_j`` [m] is the major-axis std of the linearised position covariance,
    ``z = sqrt(-2 ln(1 - confidence))`` the radius of the 2-D Gaussian's
    ``confidence`` circle in units of that std (2.80 for 98 %; a circle of
    ``z`` times the major-axis std holds at least ``confidence`` of an
    anisotropic Gaussian too), and ``growth`` [m/s] the paper's drift
    uncertainty (``current_uncertainty * current_scale``).  Because the
    centre and radius of both truth and prediction are linear between the
    same knots, a truth inside the circle at two consecutive knots is inside
    it all the way between them.

    Built by :meth:`forecast` with a forecaster that extends the tables
    lazily, as far as the queries reach; :meth:`to_dict` stores the full
    tables (``x, y, sigma`` of shape ``(m, n)`` [m]) and
    :meth:`from_dict` rebuilds the same circles without the forecaster.
    """

    t_now: float
    grid_t0: float
    dt: float
    t_end: float
    x: FloatArray
    y: FloatArray
    sigma: FloatArray
    radius: FloatArray
    growth: float
    confidence: float = 0.98
    forecaster: _Forecaster | None = field(default=None, repr=False)
    _lock: threading.Lock = field(init=False, repr=False, compare=False)

    _KEYS = ("t_now", "grid_t0", "dt", "t_end", "x", "y", "sigma", "radius", "growth", "confidence")

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _frozen(self.radius, 1))
        n = self.radius.size
        for name in ("x", "y", "sigma"):
            object.__setattr__(self, name, _frozen(np.reshape(getattr(self, name), (-1, n))))
        for name in ("t_now", "grid_t0", "dt", "t_end", "growth", "confidence"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ValueError("predicted tracks: dt must be > 0 s")
        if self.x.shape[0] < 1 or self.y.shape != self.x.shape or self.sigma.shape != self.x.shape:
            raise ValueError("predicted tracks: x, y and sigma must all have shape (m >= 1, n)")
        if self.x.shape[0] > self.n_knots:
            raise ValueError(f"predicted tracks: at most {self.n_knots} knots fit before t_end")
        if self.forecaster is None and self.x.shape[0] < self.n_knots:
            raise ValueError(f"predicted tracks: need all {self.n_knots} knots without a forecaster")
        confidence_factor(self.confidence)
        object.__setattr__(self, "_lock", threading.Lock())

    @classmethod
    def forecast(
        cls, t_now: float, x0: ArrayLike, y0: ArrayLike, vx: ArrayLike, vy: ArrayLike, radius: ArrayLike, *,
        grid_t0: float, dt: float, t_end: float, speed_sigma: float, time_scale: float, growth: float,
        confidence: float = 0.98, land: LandMask | None = None, current: CurrentField | None = None,
        ground: ArrayLike | None = None,
    ) -> PredictedTracks:
        """Prediction from the observed positions ``x0, y0`` [m] and own velocities ``vx, vy`` [m/s].

        ``ground`` ``(n, 2)`` [m/s] is the observed ground velocity: when
        ``t_now`` lies inside a piece of the truth's grid, the prediction
        follows it to the piece's end (the truth is linear on it).
        """
        p = np.column_stack([np.atleast_1d(np.asarray(x0, dtype=float)), np.atleast_1d(np.asarray(y0, dtype=float))])
        v = np.column_stack([np.atleast_1d(np.asarray(vx, dtype=float)), np.atleast_1d(np.asarray(vy, dtype=float))])
        t_next = grid_t0 + _first_knot(t_now, grid_t0, dt) * dt
        if ground is not None and not (t_now >= grid_t0 and t_next - t_now < dt - 1e-3):
            ground = None  # on a knot (or before the grid): the next step is the model's
        g = None if ground is None else np.asarray(ground, dtype=float).reshape(-1, 2)
        fc = _Forecaster(float(t_now), p, v, float(speed_sigma), float(time_scale), land, current, g)
        zero = np.zeros((1, p.shape[0]))
        return cls(t_now, grid_t0, dt, t_end, p[None, :, 0], p[None, :, 1], zero, np.asarray(radius, dtype=float),
                   growth, confidence, fc)

    @property
    def count(self) -> int:
        return int(self.radius.size)

    @property
    def _k1(self) -> int:
        """Index of the first grid knot strictly after ``t_now`` (a knot within 1 ms is merged)."""
        return _first_knot(self.t_now, self.grid_t0, self.dt)

    @property
    def n_knots(self) -> int:
        """Number of knots from ``t_now`` to ``t_end``."""
        if self.t_now >= self.t_end:
            return 1
        k_end = round((self.t_end - self.grid_t0) / self.dt)
        return 1 + max(0, k_end - self._k1 + 1)

    def knot_times(self, j: ArrayLike) -> FloatArray:
        """Times [s] of knots ``j`` (0 is ``t_now``)."""
        ja = np.asarray(j)
        grid = self.grid_t0 + (self._k1 + ja - 1) * self.dt
        return np.where(ja <= 0, self.t_now, np.minimum(grid, max(self.t_end, self.t_now)))

    def _ensure(self, m: int) -> None:
        """Extend the tables to at least ``m`` knots (capped at :attr:`n_knots`)."""
        m = min(m, self.n_knots)
        if self.x.shape[0] >= m:
            return
        with self._lock:
            have = self.x.shape[0]
            if have >= m or self.forecaster is None:
                return
            # Extend in small chunks: queries creep forward, and a forecast is often dropped
            # after a few queries (a new snapshot predicts afresh), so steps made far ahead
            # are mostly wasted.  The steps do not depend on the chunking.
            m = max(m, min(self.n_knots, have + FORECAST_CHUNK))
            fc = self.forecaster
            times = self.knot_times(np.arange(have - 1, m))
            pos, sig = fc.steps([float(t_next - t_prev) for t_prev, t_next in itertools.pairwise(times)])
            new = [np.vstack([getattr(self, k), pos[:, :, i]]) for i, k in enumerate("xy")]
            sig = np.vstack([self.sigma, sig])
            for name, arr in (("x", new[0]), ("y", new[1]), ("sigma", sig)):
                arr.setflags(write=False)
                object.__setattr__(self, name, arr)

    def _locate(self, t: FloatArray) -> tuple[IntArray, FloatArray, FloatArray]:
        """Knot index ``j`` and weight ``f`` with ``t`` between knots ``j`` and ``j + 1``; clipped ``t``."""
        tc = np.clip(t, self.t_now, max(self.t_end, self.t_now))
        m = self.n_knots
        if m == 1:
            return np.zeros(t.shape, dtype=np.intp), np.zeros(t.shape), tc
        t1 = float(self.knot_times(1))
        j = np.where(tc < t1, 0, np.floor((tc - t1) / self.dt).astype(np.intp) + 1)
        j = np.clip(j, 0, m - 2)
        lo = self.knot_times(j)
        hi = self.knot_times(j + 1)
        width = np.where(hi > lo, hi - lo, 1.0)
        f = np.clip((tc - lo) / width, 0.0, 1.0)
        return j, f, tc

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        ta = np.asarray(t, dtype=float)
        j, f, tc = self._locate(ta)
        if j.size:
            self._ensure(int(j.max()) + 2)
        j1 = np.minimum(j + 1, self.x.shape[0] - 1)
        f = f[..., None]

        def lerp(arr: FloatArray) -> FloatArray:
            return arr[j] * (1.0 - f) + arr[j1] * f

        z = confidence_factor(self.confidence)
        r = self.radius + z * lerp(self.sigma) + self.growth * (tc - self.t_now)[..., None]
        return lerp(self.x), lerp(self.y), r

    def predicted(self, t_now: float) -> ObstacleField:
        return self

    def _sweep_knots(self, ta: FloatArray, tb: FloatArray) -> tuple[IntArray, FloatArray]:
        # t_now is a kink too (the circles are held before it).
        inside = np.flatnonzero((ta < self.t_now) & (self.t_now < tb))
        seg0, t0 = inside, np.full(inside.size, self.t_now)
        if self.n_knots == 1:
            return seg0, t0
        seg, tk = _grid_knots(ta, tb, self.grid_t0, self.dt, self._k1, self._k1 + self.n_knots - 2)
        return np.concatenate([seg0, seg]), np.concatenate([t0, tk])

    def _sweep_pieces(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, ...]:
        # Exact: centres and radii are linear between the knots.
        cx1, cy1, r1 = self.circles(t1)
        cx2, cy2, r2 = self.circles(t2)
        return cx1, cy1, r1, cx2, cy2, r2, np.zeros(1)

    def to_dict(self) -> dict[str, Any]:
        self._ensure(self.n_knots)
        return _dump(self, "predicted_tracks", self._KEYS)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PredictedTracks:
        """Inverse of :meth:`to_dict`."""
        return _load(cls, data, cls._KEYS)

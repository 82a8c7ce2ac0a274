"""Uncertain static obstacles: known centres, radii varying in time (paper eq. 6, first part)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from uuvplan.env.obstacles._common import (
    FloatArray,
    IntArray,
    _frozen,
    _grid_knots,
    _load,
    water_points,
)
from uuvplan.env.obstacles.base import ObstacleField
from uuvplan.env.obstacles.static import StaticCircles

if TYPE_CHECKING:
    from uuvplan.env.currents import CurrentField
    from uuvplan.env.landmask import LandMask


@dataclass(frozen=True, eq=False)
class UncertainStaticObstacles(ObstacleField):
    """No-go zones with a known centre and a radius ``~ N(mean, sigma0)`` varying in time.

    ``radius_i(t) = max(0, mean_i + sigma_i * g_i(t))`` with
    ``g(t) = sqrt(2/K) sum_k cos(omega_k t + phi_k)``: a smooth, stationary,
    approximately Gaussian process of unit variance (the paper's
    "Theta_r changes iteratively"), deterministic given the seed and exact at
    any ``t``.  It is bounded by ``sqrt(2K)``, so :meth:`predicted` can give a
    circle that always contains the zone: ``mean + sqrt(2K) * sigma``
    (2.83 sigma for the default K = 4, a little above the 98 % two-sided
    Gaussian bound of 2.33 sigma).

    Arrays ``x, y, mean_radius, sigma`` have shape ``(n,)`` [m];
    ``omega`` [rad/s] and ``phase`` [rad] have shape ``(n, K)``.
    """

    x: FloatArray
    y: FloatArray
    mean_radius: FloatArray
    sigma: FloatArray
    omega: FloatArray
    phase: FloatArray

    def __post_init__(self) -> None:
        for name in ("x", "y", "mean_radius", "sigma"):
            object.__setattr__(self, name, _frozen(getattr(self, name), 1))
        n = self.x.size
        for name in ("omega", "phase"):
            object.__setattr__(self, name, _frozen(np.reshape(getattr(self, name), (n, -1))))
        if not all(getattr(self, a).shape == (n,) for a in ("y", "mean_radius", "sigma")):
            raise ValueError("obstacle x, y, mean_radius and sigma must be 1-D of equal length")
        if self.omega.shape != self.phase.shape:
            raise ValueError("obstacle omega and phase must have the same shape (n, K)")
        if np.any(self.mean_radius < 0) or np.any(self.sigma < 0):
            raise ValueError("obstacle mean_radius and sigma must be >= 0 m")

    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        land: LandMask,
        count: int,
        *,
        mean_radius: tuple[float, float] = (100.0, 300.0),
        sigma: float = 0.2,
        time_scale: float = 1800.0,
        n_modes: int = 4,
        current: CurrentField | None = None,
        horizon: float = 14400.0,
    ) -> UncertainStaticObstacles:
        """``count`` zones centred in water.

        ``mean_radius`` [m] is drawn uniformly from the range; ``sigma0 =
        sigma * mean`` (relative, default 0.2); the radius varies with typical
        period ``time_scale`` [s] (sinusoid periods log-uniform in
        ``[time_scale/2, 2 time_scale]``).  ``current`` and ``horizon`` are
        accepted for a uniform factory signature and unused (a static zone
        does not drift).
        """
        del current, horizon
        pts = water_points(rng, land, count)
        mean = rng.uniform(*mean_radius, count)
        periods = time_scale * np.exp(rng.uniform(np.log(0.5), np.log(2.0), (count, n_modes)))
        phase = rng.uniform(0.0, 2.0 * np.pi, (count, n_modes))
        return cls(pts[:, 0], pts[:, 1], mean, sigma * mean, 2.0 * np.pi / periods, phase)

    @property
    def count(self) -> int:
        return int(self.x.size)

    @property
    def max_radius(self) -> FloatArray:
        """Largest radius [m] each zone ever takes: ``mean + sqrt(2K) sigma``."""
        k = self.omega.shape[1]
        return self.mean_radius + math.sqrt(2.0 * k) * self.sigma

    def radius(self, t: ArrayLike) -> FloatArray:
        """True radius [m] at times ``t`` [s], shape ``np.shape(t) + (n,)``."""
        ta = np.asarray(t, dtype=float)
        k = self.omega.shape[1]
        if k == 0:
            return np.broadcast_to(self.mean_radius, (*ta.shape, self.count)).copy()
        g = np.cos(ta[..., None, None] * self.omega + self.phase).sum(axis=-1) * math.sqrt(2.0 / k)
        return np.maximum(self.mean_radius + self.sigma * g, 0.0)

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        r = self.radius(t)
        return np.broadcast_to(self.x, r.shape), np.broadcast_to(self.y, r.shape), r

    def predicted(self, t_now: float) -> ObstacleField:
        """Known centres with the hard upper bound of the radius (always contains the zone)."""
        return StaticCircles(self.x, self.y, self.max_radius)

    @property
    def _curvature(self) -> FloatArray:
        """Bound [m/s^2] of ``|r''(t)|`` per zone: ``sigma sqrt(2/K) sum_k omega_k^2``."""
        k = self.omega.shape[1]
        if k == 0:
            return np.zeros(self.count)
        return self.sigma * math.sqrt(2.0 / k) * (self.omega**2).sum(axis=1)

    def _sweep_step(self) -> float:
        # Knot spacing that keeps the interpolation slack M h^2 / 8 under 5 cm.
        m = float(self._curvature.max()) if self.count else 0.0
        return 600.0 if m <= 0 else min(600.0, max(0.5, math.sqrt(8.0 * 0.05 / m)))

    def _sweep_knots(self, ta: FloatArray, tb: FloatArray) -> tuple[IntArray, FloatArray]:
        return _grid_knots(ta, tb, 0.0, self._sweep_step())

    def _sweep_pieces(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, ...]:
        # Fixed centres; the radius is a smooth function clipped at 0 (1-Lipschitz and
        # convex), so it exceeds its chord by at most M h^2 / 8 on a piece of length h.
        _, _, r1 = self.circles(t1)
        cx, cy, r2 = self.circles(t2)
        slack = self._curvature * ((t2 - t1) ** 2 / 8.0)[:, None]
        return cx, cy, r1, cx, cy, r2, slack

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "uncertain_static",
            **{k: getattr(self, k).tolist() for k in ("x", "y", "mean_radius", "sigma", "omega", "phase")},
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> UncertainStaticObstacles:
        """Inverse of :meth:`to_dict`."""
        return _load(cls, data, ("x", "y", "mean_radius", "sigma", "omega", "phase"))

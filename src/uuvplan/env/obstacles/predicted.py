"""Moving obstacles predicted in closed form from one observation (open water, no current)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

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


def _ou_position_variance(dt: FloatArray, sigma_v: float, tau: float) -> FloatArray:
    """Per-axis variance [m^2] of the displacement error of an Ornstein-Uhlenbeck
    velocity (std ``sigma_v``, time constant ``tau``) after ``dt`` [s], given the
    velocity at ``dt = 0``: ``sigma_v^2 tau^2 (2s - 3 + 4 e^-s - e^-2s)``, ``s = dt/tau``."""
    s = np.maximum(np.asarray(dt, dtype=float), 0.0) / tau
    with np.errstate(over="ignore"):
        exact = 2.0 * s - 3.0 + 4.0 * np.exp(-s) - np.exp(-2.0 * s)
    series = (2.0 / 3.0) * s**3 - 0.5 * s**4  # exact form cancels badly for small s
    f = np.where(s < 1e-2, series, exact)
    return sigma_v**2 * tau**2 * np.maximum(f, 0.0)


@dataclass(frozen=True, eq=False)
class PredictedObstacles(ObstacleField):
    """Moving obstacles as predicted from one observation at ``t_now`` [s].

    For ``t >= t_now`` (``dt = t - t_now``; earlier times use ``dt = 0``)::

        centre = p0 + v_own * tau * (1 - exp(-dt / tau)) + c0 * dt
        radius = body + z * sigma_ou(dt) + growth * dt

    ``p0`` [m], ``v_own`` and ``c0`` (own velocity and current drift, m/s)
    are the observed state (arrays ``(n,)``); ``sigma_ou`` is the per-axis
    std of an OU velocity's displacement error, ``z`` the 2-D Gaussian factor
    for ``confidence`` (2.80 for 98 %), ``growth`` [m/s] the drift
    uncertainty rate.
    """

    t_now: float
    x0: FloatArray
    y0: FloatArray
    vx: FloatArray
    vy: FloatArray
    cu: FloatArray
    cv: FloatArray
    radius: FloatArray
    speed_sigma: float
    time_scale: float
    growth: float
    confidence: float = 0.98

    _KEYS = (
        "t_now", "x0", "y0", "vx", "vy", "cu", "cv", "radius", "speed_sigma", "time_scale", "growth",
        "confidence",
    )

    def __post_init__(self) -> None:
        for name in ("x0", "y0", "vx", "vy", "cu", "cv", "radius"):
            object.__setattr__(self, name, _frozen(getattr(self, name), 1))
        for name in ("t_now", "speed_sigma", "time_scale", "growth", "confidence"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def count(self) -> int:
        return int(self.radius.size)

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        d = np.maximum(np.asarray(t, dtype=float) - self.t_now, 0.0)[..., None]
        own = self.time_scale * -np.expm1(-d / self.time_scale)
        cx = self.x0 + self.vx * own + self.cu * d
        cy = self.y0 + self.vy * own + self.cv * d
        sig = np.sqrt(_ou_position_variance(d, self.speed_sigma, self.time_scale))
        r = self.radius + confidence_factor(self.confidence) * sig + self.growth * d
        return cx, cy, r

    def predicted(self, t_now: float) -> ObstacleField:
        return self

    def _sweep_knots(self, ta: FloatArray, tb: FloatArray) -> tuple[IntArray, FloatArray]:
        return _grid_knots(ta, tb, self.t_now, min(10.0, 0.05 * self.time_scale))

    def _sweep_pieces(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, ...]:
        # Chords of centre and radius plus what the curves can exceed them by on a piece of
        # length h (|f - chord| <= h^2/8 max|f''|).  Centre: only the own-velocity term bends,
        # |d2/dt2 v tau (1 - e^(-d/tau))| <= |v| / tau.  Radius: z sigma_ou(d) + growth d
        # exceeds its chord only where it is concave; sigma_ou = s_v tau sqrt(F(d/tau)),
        # F(s) = 2s - 3 + 4e^-s - e^-2s, and max(-(sqrt F)'') = 0.1078 (at s = 2.02).
        cx1, cy1, r1 = self.circles(t1)
        cx2, cy2, r2 = self.circles(t2)
        bend = np.hypot(self.vx, self.vy) / self.time_scale
        bend = bend + confidence_factor(self.confidence) * self.speed_sigma / self.time_scale * 0.108
        slack = bend * ((t2 - t1) ** 2 / 8.0)[:, None]
        return cx1, cy1, r1, cx2, cy2, r2, slack

    def to_dict(self) -> dict[str, Any]:
        return _dump(self, "predicted", self._KEYS)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PredictedObstacles:
        """Inverse of :meth:`to_dict`."""
        return _load(cls, data, cls._KEYS)

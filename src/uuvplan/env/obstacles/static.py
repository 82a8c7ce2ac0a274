"""Fixed circular no-go zones, and the empty field :data:`NO_OBSTACLES`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from uuvplan.env.obstacles._common import FloatArray, IntArray, _load, _no_knots
from uuvplan.env.obstacles.base import ObstacleField


@dataclass(frozen=True, eq=False)
class StaticCircles(ObstacleField):
    """Fixed circles (centres ``x, y`` and radii ``radius``, all in m)."""

    x: FloatArray
    y: FloatArray
    radius: FloatArray

    def __post_init__(self) -> None:
        for name in ("x", "y", "radius"):
            arr = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
            object.__setattr__(self, name, arr)
        if not (self.x.shape == self.y.shape == self.radius.shape) or self.x.ndim != 1:
            raise ValueError("obstacle x, y and radius must be 1-D arrays of equal length")
        if np.any(self.radius < 0):
            raise ValueError("obstacle radius must be >= 0 m")

    @property
    def count(self) -> int:
        return int(self.x.size)

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        shape = (*np.shape(t), self.count)
        return (
            np.broadcast_to(self.x, shape),
            np.broadcast_to(self.y, shape),
            np.broadcast_to(self.radius, shape),
        )

    def clearance(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """As :meth:`ObstacleField.clearance <uuvplan.env.obstacles.base.ObstacleField.clearance>`
        (the same numbers), by a compiled loop over the circles: no ``(points, circles)``
        arrays (the graph planner tests a lattice's every edge, densified, against them)."""
        from uuvplan.env._kernels import circles_clearance

        _, xa, ya = np.broadcast_arrays(  # (the time only shapes the answer: the circles stay)
            np.asarray(t, dtype=float), np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        )
        out = np.empty(xa.shape)
        circles_clearance(np.ascontiguousarray(xa).reshape(-1), np.ascontiguousarray(ya).reshape(-1),
                          self.x, self.y, self.radius, out.reshape(-1))
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"type": "static", "x": self.x.tolist(), "y": self.y.tolist(), "radius": self.radius.tolist()}

    def _sweep_knots(self, ta: FloatArray, tb: FloatArray) -> tuple[IntArray, FloatArray]:
        return _no_knots()

    def _sweep_pieces(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, ...]:
        cx, cy, r = self.circles(t1)
        return cx, cy, r, cx, cy, r, np.zeros(1)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StaticCircles:
        """Inverse of :meth:`to_dict`."""
        return _load(cls, data, ("x", "y", "radius"))


NO_OBSTACLES = StaticCircles(np.zeros(0), np.zeros(0), np.zeros(0))

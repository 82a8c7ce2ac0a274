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

"""Obstacles as circles that may move and change radius in time (paper eq. 6).

An :class:`ObstacleField` answers, for any time ``t`` [s], the list of
collision circles ``(x, y, r)`` [m] (centre and the radius including its
uncertainty).  Queries are vectorised over many path points with their own
times, because a path crosses a moving obstacle at the time the vehicle is
there.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class ObstacleField(abc.ABC):
    """A set of circular no-go zones whose centres and radii depend on time."""

    @abc.abstractmethod
    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Centres and collision radii at times ``t`` [s].

        Returns ``cx, cy, r`` [m], each of shape ``np.shape(t) + (n_obstacles,)``.
        """

    @property
    @abc.abstractmethod
    def count(self) -> int:
        """Number of obstacles."""

    def clearance(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Distance [m] from ``(x, y)`` at time ``t`` to the nearest obstacle boundary.

        Negative inside an obstacle; ``+inf`` when there are no obstacles.
        ``t``, ``x`` and ``y`` broadcast against each other.
        """
        ta, xa, ya = np.broadcast_arrays(
            np.asarray(t, dtype=float), np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        )
        if self.count == 0:
            return np.full(ta.shape, np.inf)
        cx, cy, r = self.circles(ta)
        d = np.hypot(xa[..., None] - cx, ya[..., None] - cy) - r
        return d.min(axis=-1)

    def collides(self, t: ArrayLike, x: ArrayLike, y: ArrayLike, margin: float = 0.0) -> NDArray[np.bool_]:
        """True where ``(x, y)`` at time ``t`` is within ``margin`` [m] of an obstacle."""
        return self.clearance(t, x, y) < margin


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
        shape = np.shape(t) + (self.count,)
        return (
            np.broadcast_to(self.x, shape),
            np.broadcast_to(self.y, shape),
            np.broadcast_to(self.radius, shape),
        )


NO_OBSTACLES = StaticCircles(np.zeros(0), np.zeros(0), np.zeros(0))

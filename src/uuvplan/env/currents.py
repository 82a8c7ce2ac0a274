"""Ocean current fields (paper Sec. II-B, eq. 5).

Every field implements :class:`CurrentField`: a vectorised
``velocity(t, x, y) -> (u, v)`` in m/s, x east, y north, in the local metric
frame; ``t`` in seconds since mission start broadcasts against ``x`` and
``y`` (planners evaluate the field at the time the vehicle will be at each
sample).  Fields are immutable and cheap to evaluate at any time in any order.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class CurrentField(abc.ABC):
    """A horizontal current ``(u, v)`` [m/s] as a function of time and position."""

    @abc.abstractmethod
    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Current at time ``t`` [s] and position ``(x, y)`` [m].

        ``t``, ``x`` and ``y`` broadcast against each other; the result has the
        broadcast shape.  Returns eastward ``u`` and northward ``v`` in m/s.
        """

    def speed(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Current magnitude ``|v_c|`` [m/s] at ``(t, x, y)``."""
        u, v = self.velocity(t, x, y)
        return np.hypot(u, v)

    def __add__(self, other: CurrentField) -> CurrentSum:
        return CurrentSum((self, other))


def _broadcast(t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    ta, xa, ya = np.broadcast_arrays(
        np.asarray(t, dtype=float), np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    )
    return ta, xa, ya


@dataclass(frozen=True)
class UniformCurrent(CurrentField):
    """Spatially and temporally constant current ``(u, v)`` [m/s]."""

    u: float = 0.0
    v: float = 0.0

    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        ta, _, _ = _broadcast(t, x, y)
        return np.full(ta.shape, float(self.u)), np.full(ta.shape, float(self.v))


def lamb_oseen_velocity(
    x: ArrayLike,
    y: ArrayLike,
    x0: ArrayLike,
    y0: ArrayLike,
    radius: ArrayLike,
    strength: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Velocity of one Lamb-Oseen vortex, paper eq. (5).

    ``u = -S (1 - exp(-r^2 / l^2)) (y - y0) / (2 pi r^2)`` and
    ``v =  S (1 - exp(-r^2 / l^2)) (x - x0) / (2 pi r^2)`` with centre
    ``(x0, y0)`` [m], core radius ``l`` [m] and strength (circulation)
    ``S`` [m^2/s]; ``S > 0`` turns counter-clockwise.  The centre itself has
    zero velocity (the limit of the formula).  All inputs broadcast.
    """
    dx = np.asarray(x, dtype=float) - x0
    dy = np.asarray(y, dtype=float) - y0
    r2 = dx * dx + dy * dy
    l2 = np.asarray(radius, dtype=float) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        # (1 - exp(-r2/l2)) / r2 -> 1/l2 as r -> 0; -expm1 keeps precision near the core.
        factor = np.where(r2 > 1e-12 * l2, -np.expm1(-r2 / l2) / r2, 1.0 / l2)
    k = np.asarray(strength, dtype=float) * factor / (2.0 * np.pi)
    return -k * dy, k * dx


@dataclass(frozen=True)
class LambOseenVortex(CurrentField):
    """One steady Lamb-Oseen vortex, paper eq. (5).

    Parameters
    ----------
    x, y : float
        Vortex centre [m].
    radius : float
        Core radius ``l`` [m] (> 0).
    strength : float
        Circulation ``S`` [m^2/s]; positive is counter-clockwise.  The peak
        tangential speed is about ``0.1019 S / l`` at ``r = 1.121 l``.
    """

    x: float
    y: float
    radius: float
    strength: float

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise ValueError(f"vortex radius must be > 0 m, got {self.radius}")

    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        _, xa, ya = _broadcast(t, x, y)
        return lamb_oseen_velocity(xa, ya, self.x, self.y, self.radius, self.strength)


@dataclass(frozen=True)
class CurrentSum(CurrentField):
    """Superposition of several current fields (velocities add)."""

    fields: Sequence[CurrentField]

    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        ta, xa, ya = _broadcast(t, x, y)
        u = np.zeros(ta.shape)
        v = np.zeros(ta.shape)
        for field in self.fields:
            fu, fv = field.velocity(ta, xa, ya)
            u += fu
            v += fv
        return u, v

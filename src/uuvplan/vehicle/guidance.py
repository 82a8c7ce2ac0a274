"""Integral line-of-sight (ILOS) path following along a waypoint list, with acceptance circles.

Along the straight run from waypoint ``k`` to ``k + 1`` (path bearing
``pi_k``, compass: 0 north, clockwise), with the cross-track error ``e``
(positive to the right of the run) and the lookahead distance ``Delta``
(Fossen 2021, Sec. 12.5; Borhaug, Pavlov & Pettersen 2008)::

    psi_d = pi_k - atan((e + kappa y_int) / Delta)
    y_int' = Delta e / (Delta^2 + (e + kappa y_int)^2)

The integral state ``y_int`` builds up the crab angle a steady cross current
needs, so the cross-track error goes to zero and the heading settles at
``pi_k + asin(c_perp / U)``, U the water speed (tests/vehicle/test_guidance.py).

Waypoint switching as ArduSub and MOOS-IvP ``BHV_Waypoint`` do it: the next
waypoint becomes active when the vehicle enters the acceptance circle
(``capture_radius``, horizontal) of the current one, or when it passes the
line through the waypoint square to the run (the "slip" case).  A waypoint
whose circle the vehicle never entered while it was active is *missed*
(:attr:`WaypointGuidance.missed`), which the closed-loop verdict counts as a
failure.  The wanted depth runs linearly between the waypoints' depths along
the run; the climb angle of the run is the pitch feed-forward.  The wanted
ground speed is the plan's: the run's remaining length over the plan's
remaining time to the next waypoint (as fast as the vehicle can when late).

Frame: the project's local metres (x east, y north, z depth down).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class GuidanceCommand:
    """What the guidance asks of the autopilot at one instant.

    Attributes
    ----------
    heading : float
        Wanted compass heading [rad].
    depth : float
        Wanted depth [m].
    climb : float
        Climb angle of the active run [rad] (positive up).
    ground_speed : float
        Wanted speed over ground along the run [m/s] (``inf``: as fast as possible).
    cross_track : float
        Signed horizontal cross-track error from the active run [m] (positive right).
    segment : int
        Index ``k`` of the active run ``k -> k + 1``.
    """

    heading: float
    depth: float
    climb: float
    ground_speed: float
    cross_track: float
    segment: int


@dataclass
class WaypointGuidance:
    """ILOS along ``points`` with acceptance circles (module docs).

    Parameters
    ----------
    points : ndarray (n, 3)
        Waypoints [m] (x east, y north, z depth), n >= 2.
    times : ndarray (n,) or None
        Planned time at each waypoint [s]; None: no schedule (as fast as possible).
    capture_radius : float
        Acceptance circle radius [m].
    lookahead : float
        ILOS lookahead distance Delta [m].
    kappa : float
        Integral gain of ILOS (dimensionless, ``0`` gives plain LOS).
    """

    points: FloatArray
    times: FloatArray | None = None
    capture_radius: float = 5.0
    lookahead: float = 12.0
    kappa: float = 0.4
    segment: int = 0
    y_int: float = 0.0
    done: bool = False
    reached: NDArray[np.bool_] = field(init=False)
    closest: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        self.points = np.asarray(self.points, dtype=float)
        if self.points.ndim != 2 or self.points.shape[0] < 2 or self.points.shape[1] != 3:
            raise ValueError("guidance needs at least two waypoints (x, y, z)")
        n = self.points.shape[0]
        self.reached = np.zeros(n, dtype=bool)
        self.reached[0] = True
        self.closest = np.full(n, np.inf)
        self.closest[0] = 0.0
        self._pts: list[list[float]] = self.points.tolist()  # plain floats: the loop runs at 10 Hz
        self._times: list[float] | None = None if self.times is None else np.asarray(self.times, float).tolist()

    @property
    def missed(self) -> NDArray[np.intp]:
        """Indices of the waypoints passed without entering their acceptance circle."""
        passed = np.arange(len(self.points)) < (len(self.points) if self.done else self.segment + 1)
        return np.flatnonzero(passed & ~self.reached)

    def _run(self, k: int) -> tuple[float, float, float, float, float]:
        """Start ``(ax, ay)``, direction ``(dx, dy)`` and horizontal length of run ``k`` [m]."""
        ax, ay = self._pts[k][0], self._pts[k][1]
        dx, dy = self._pts[k + 1][0] - ax, self._pts[k + 1][1] - ay
        return ax, ay, dx, dy, math.hypot(dx, dy)

    def update(self, xyz: FloatArray, t: float, dt: float) -> GuidanceCommand:
        """Switch waypoints if due and return the command at position ``xyz`` [m], time ``t`` [s].

        ``dt`` [s] is the step of the integral state.
        """
        px, py = float(xyz[0]), float(xyz[1])
        last = len(self.points) - 1
        while not self.done:
            k1 = self.segment + 1
            dist = math.hypot(px - self._pts[k1][0], py - self._pts[k1][1])
            if dist < self.closest[k1]:
                self.closest[k1] = dist
            ax, ay, dx, dy, length = self._run(self.segment)
            along = ((px - ax) * dx + (py - ay) * dy) / length if length > 0 else 0.0
            if dist <= self.capture_radius:
                self.reached[k1] = True
            elif along < length:
                break
            # reached, or slipped past the line through the waypoint: the next run
            if k1 == last:
                self.done = True
                break
            self.segment = k1
            self.y_int = 0.0
        k = min(self.segment, last - 1)
        ax, ay, dx, dy, length = self._run(k)
        if length > 0:
            bearing = math.atan2(dx, dy)
            tx, ty = dx / length, dy / length
            along = (px - ax) * tx + (py - ay) * ty
            e = (px - ax) * ty - (py - ay) * tx  # right of the run is positive
        else:
            bearing, along, e = 0.0, 0.0, 0.0
        e_int = e + self.kappa * self.y_int
        heading = bearing - math.atan(e_int / self.lookahead)
        self.y_int += dt * self.lookahead * e / (self.lookahead**2 + e_int**2)
        frac = min(max(along / length, 0.0), 1.0) if length > 0 else 1.0
        z0, z1 = self._pts[k][2], self._pts[k + 1][2]
        depth = z0 + frac * (z1 - z0)
        climb = math.atan2(z0 - z1, length) if length > 0 else 0.0
        speed = math.inf
        if self._times is not None:
            left = self._times[k + 1] - t
            if left > 1.0:
                speed = max(length - along, 0.0) / left
        return GuidanceCommand(heading, depth, climb, speed, e, k)

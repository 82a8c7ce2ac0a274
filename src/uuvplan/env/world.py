"""The simulated world (the truth) and the vehicle's view of it (:class:`Snapshot`).

:class:`World` owns the truth: the sensor network with its drift and deaths,
the true current field, the land mask, the static and moving obstacles and the
geographic anchor of the local frame.  It is immutable; "advancing in time"
means asking it about a later ``t`` (everything in it is a deterministic
function of time, fixed by the seed that built it).

:meth:`World.snapshot` hands a planner what the vehicle knows at time ``t``:

* station positions as broadcast (drifting sensors with sonar noise), their
  values, which are still alive, which drift, start and goal;
* the current estimate: ``"forecast"`` (default) gives the vehicle the field
  model itself (the paper's planners evaluate the modelled, time-varying
  current ahead of the vehicle); ``"nowcast"`` freezes the field as measured
  at ``t`` (:meth:`CurrentField.at_time`: a vortex field's vortices frozen,
  a sum frozen member by member, steady fields as they are);
* the land mask (known from the chart);
* obstacles: static no-go zones are charted, so always known, with the
  prediction a vehicle can make from ``t`` (``predicted(t)``); moving obstacles
  are known only once sensed: those whose collision circle at ``t`` comes
  within ``sonar_range`` of the vehicle position.  With ``vehicle_xyz=None``
  (pre-mission planning, or a world without a sensing model) every moving
  obstacle is included.

Frame: local metres, x east, y north, z depth positive down; time in seconds
since mission start.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.env.bathymetry import DepthLimit, Seabed, seabed_contact
from uuvplan.env.currents import CurrentField
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import NO_OBSTACLES, ObstacleField, ObstacleUnion
from uuvplan.env.stations import SensorNetwork
from uuvplan.errors import ScenarioError

FloatArray = NDArray[np.float64]

CURRENT_KNOWLEDGE = ("forecast", "nowcast")


def _readonly(a: ArrayLike, dtype: Any = float) -> NDArray[Any]:
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


# -- obstacle helpers (generic over any ObstacleField) ----------------------------------------
@dataclass(frozen=True, eq=False)
class ObstacleSubset(ObstacleField):
    """The obstacles ``indices`` of ``field`` (same circles, fewer of them)."""

    field: ObstacleField
    indices: NDArray[np.intp]

    def __post_init__(self) -> None:
        object.__setattr__(self, "indices", _readonly(self.indices, np.intp).reshape(-1))

    @property
    def count(self) -> int:
        return int(self.indices.size)

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        cx, cy, r = self.field.circles(t)
        return cx[..., self.indices], cy[..., self.indices], r[..., self.indices]

    def predicted(self, t_now: float) -> ObstacleField:
        """The subset of the parent's prediction from ``t_now``."""
        return ObstacleSubset(self.field.predicted(t_now), self.indices)


def combine_obstacles(fields: Sequence[ObstacleField]) -> ObstacleField:
    """One field holding every obstacle of ``fields`` (empty ones dropped)."""
    keep = [f for f in fields if f.count > 0]
    if not keep:
        return NO_OBSTACLES
    if len(keep) == 1:
        return keep[0]
    return ObstacleUnion(tuple(keep))


# -- snapshot ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Snapshot:
    """What the vehicle knows at time ``t`` (immutable; planners never change it).

    Attributes
    ----------
    t : float
        Time [s] of the snapshot.
    positions : ndarray, shape (n, 3)
        Broadcast station positions [m] (drifting sensors carry sonar noise;
        dead stations keep their last broadcast).
    values : ndarray, shape (n,)
        Station values (priorities).
    alive : ndarray of bool, shape (n,)
        False for stations that have left the network.
    drifting : ndarray of bool, shape (n,)
        True for drifting moored sensors.
    anchors : ndarray, shape (n, 3)
        Charted positions / mooring anchors [m].
    bounds : ndarray, shape (n,)
        Excursion radii [m] of drifting sensors (0 for fixed).
    start, goal : int
        0-based indices of the start and goal stations.
    current : CurrentField
        The vehicle's current estimate.
    land : LandMask
        Land/water mask.
    obstacles : ObstacleField
        Known obstacles (charted static ones and sensed moving ones), as
        predicted from ``t``.
    vehicle_xyz : ndarray or None
        Vehicle position [m] the snapshot was taken from.
    depth_max : float
        Deepest point of the operating volume [m].
    depth_limit : DepthLimit or None
        The charted seabed less the clearance: the deepest the vehicle may be
        at a point (:class:`uuvplan.env.bathymetry.DepthLimit`); None without
        bathymetry.
    """

    t: float
    positions: FloatArray
    values: FloatArray
    alive: NDArray[np.bool_]
    drifting: NDArray[np.bool_]
    anchors: FloatArray
    bounds: FloatArray
    start: int
    goal: int
    current: CurrentField
    land: LandMask
    obstacles: ObstacleField = NO_OBSTACLES
    vehicle_xyz: FloatArray | None = None
    depth_max: float = 1000.0
    depth_limit: DepthLimit | None = None

    def __post_init__(self) -> None:
        for name, dtype in (("positions", float), ("values", float), ("alive", bool),
                            ("drifting", bool), ("anchors", float), ("bounds", float)):
            object.__setattr__(self, name, _readonly(getattr(self, name), dtype))
        if self.vehicle_xyz is not None:
            object.__setattr__(self, "vehicle_xyz", _readonly(self.vehicle_xyz))

    @property
    def n(self) -> int:
        """Number of stations (alive or not)."""
        return int(self.positions.shape[0])

    @property
    def alive_indices(self) -> NDArray[np.intp]:
        """0-based indices of the stations still in the network."""
        return np.flatnonzero(self.alive)

    @property
    def dead(self) -> frozenset[int]:
        """Indices of stations that have left the network (for ``RouteProblem.excluded``)."""
        return frozenset(int(i) for i in np.flatnonzero(~self.alive))

    @property
    def area(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the operating area [m]."""
        return self.land.bounds

    def to_dict(self) -> dict[str, Any]:
        """The station part as JSON-ready data (fields and masks are not serialised)."""
        return {
            "t": float(self.t),
            "positions": self.positions.tolist(),
            "values": self.values.tolist(),
            "alive": self.alive.tolist(),
            "drifting": self.drifting.tolist(),
            "anchors": self.anchors.tolist(),
            "bounds": self.bounds.tolist(),
            "start": self.start,
            "goal": self.goal,
            "n_obstacles": self.obstacles.count,
            "vehicle_xyz": None if self.vehicle_xyz is None else self.vehicle_xyz.tolist(),
        }


# -- world ------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class World:
    """The truth of one simulated operating field.

    Parameters
    ----------
    network : SensorNetwork
        Stations with their true drift and lifetimes.
    current : CurrentField
        The true current.
    land : LandMask
        Land/water mask; its bounds are the operating area [m].
    static_obstacles : ObstacleField
        Charted (uncertain) static no-go zones.
    moving_obstacles : ObstacleField
        Moving obstacles, known once sensed.
    anchor : GeoAnchor or None
        Geographic position of the local origin (``uuvplan.geo.GeoAnchor``).
    depth_max : float
        Depth of the operating volume [m].
    sonar_range : float
        Range [m] within which the vehicle senses moving obstacles.
    current_knowledge : str
        ``"forecast"`` or ``"nowcast"`` (see the module docs).
    name : str
        Label (the scenario's name or coast).
    seabed : Seabed or None
        The seabed (:mod:`uuvplan.env.bathymetry`); None: no bathymetry (the
        paper's volume, depths synthetic).
    clearance : float
        Height [m] the vehicle keeps above the seabed.
    """

    network: SensorNetwork
    current: CurrentField
    land: LandMask
    static_obstacles: ObstacleField = NO_OBSTACLES
    moving_obstacles: ObstacleField = NO_OBSTACLES
    anchor: Any = None
    depth_max: float = 1000.0
    sonar_range: float = 1500.0
    current_knowledge: str = "forecast"
    name: str = "world"
    metadata: dict[str, Any] = field(default_factory=dict)
    seabed: Seabed | None = None
    clearance: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.clearance) and self.clearance >= 0):
            raise ScenarioError(f"bathymetry.clearance: must be >= 0 m, got {self.clearance}")
        if self.current_knowledge not in CURRENT_KNOWLEDGE:
            raise ScenarioError(
                f"vehicle.current_knowledge: {self.current_knowledge!r} is not one of "
                f"{', '.join(CURRENT_KNOWLEDGE)}"
            )
        if not self.sonar_range >= 0:
            raise ScenarioError(f"vehicle.sonar_range: must be >= 0 m, got {self.sonar_range}")

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Operating area ``(xmin, ymin, xmax, ymax)`` [m]."""
        return self.land.bounds

    @property
    def depth_limit(self) -> DepthLimit | None:
        """``seabed - clearance`` (:class:`~uuvplan.env.bathymetry.DepthLimit`), None without a seabed."""
        return None if self.seabed is None else DepthLimit(self.seabed, self.clearance)

    def seabed_contact(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Per segment of ``points (n, 3)`` [m]: does it touch the seabed (all False without one)?"""
        p = np.asarray(points, dtype=float)
        n = max(0, len(p) - 1)
        if self.seabed is None or n == 0:
            return np.zeros(n, dtype=bool)
        return seabed_contact(p, self.seabed, 0.0)

    @property
    def obstacles(self) -> ObstacleField:
        """Every obstacle (static first, then moving), as they truly are."""
        return combine_obstacles([self.static_obstacles, self.moving_obstacles])

    # -- truth ------------------------------------------------------------------------------
    def true_positions(self, t: ArrayLike) -> FloatArray:
        """True station positions [m] at time(s) ``t`` [s]: ``np.shape(t) + (n, 3)``."""
        return self.network.true_positions(t)

    def true_station_position(self, i: int, t: float) -> FloatArray:
        """True position ``(x, y, z)`` [m] of station ``i`` (0-based) at ``t`` [s]."""
        return self.network.true_position(i, t)

    def alive(self, t: ArrayLike) -> NDArray[np.bool_]:
        """Which stations are in the network at time(s) ``t``."""
        return self.network.alive(t)

    # -- what the vehicle knows ---------------------------------------------------------------
    def current_estimate(self, t: float) -> CurrentField:
        """The vehicle's current estimate at time ``t`` (see ``current_knowledge``)."""
        if self.current_knowledge == "nowcast":
            return self.current.at_time(float(t))
        return self.current

    def sensed_moving(self, t: float, vehicle_xyz: ArrayLike | None) -> NDArray[np.intp]:
        """Indices of the moving obstacles the vehicle at ``vehicle_xyz`` senses at ``t``."""
        n = self.moving_obstacles.count
        if n == 0:
            return np.zeros(0, dtype=np.intp)
        if vehicle_xyz is None:
            return np.arange(n)
        p = np.asarray(vehicle_xyz, dtype=float).reshape(-1)
        cx, cy, r = self.moving_obstacles.circles(float(t))
        dist = np.hypot(cx - p[0], cy - p[1]) - r
        return np.flatnonzero(dist <= self.sonar_range)

    def known_obstacles(self, t: float, vehicle_xyz: ArrayLike | None = None) -> ObstacleField:
        """Charted static obstacles and sensed moving ones, as predicted from ``t``."""
        parts: list[ObstacleField] = []
        if self.static_obstacles.count:
            parts.append(self.static_obstacles.predicted(t))
        idx = self.sensed_moving(t, vehicle_xyz)
        if idx.size == self.moving_obstacles.count and idx.size:
            parts.append(self.moving_obstacles.predicted(t))
        elif idx.size:
            parts.append(ObstacleSubset(self.moving_obstacles.predicted(t), idx))
        return combine_obstacles(parts)

    def snapshot(self, t: float, vehicle_xyz: ArrayLike | None = None) -> Snapshot:
        """What the vehicle knows at time ``t`` [s] when at ``vehicle_xyz`` [m] (see module docs)."""
        t = float(t)
        net = self.network
        return Snapshot(
            t=t,
            positions=net.broadcast_positions(t),
            values=net.values,
            alive=net.alive(t),
            drifting=net.drifting,
            anchors=net.anchors,
            bounds=net.bounds,
            start=net.start,
            goal=net.goal,
            current=self.current_estimate(t),
            land=self.land,
            obstacles=self.known_obstacles(t, vehicle_xyz),
            vehicle_xyz=None if vehicle_xyz is None else np.asarray(vehicle_xyz, dtype=float),
            depth_max=self.depth_max,
            depth_limit=self.depth_limit,
        )

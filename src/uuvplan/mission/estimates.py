"""Leg-time estimates ``T_ij`` for the base layer (paper eq. 8, extended).

Three models, selected by :attr:`MissionOptions.leg_time_estimate`:

``distance``
    The paper's eq. (8): straight 3-D distance over the through-water speed.
``land``
    The horizontal part is the shortest water-only route around land
    (:meth:`LandMask.water_distances` on a coarse grid), combined with the
    depth change as ``sqrt(d_water^2 + dz^2)``: the vehicle can change depth
    while it goes around an island.  The land does not move, so the water
    distances reuse per-point distance fields cached on the mask for the whole
    mission (and later missions on the same coast); the cached estimate equals
    the uncached one to within a relative ``1e-9`` (summation order only,
    see :mod:`uuvplan.env.waterways`; ``UUVPLAN_WATER_CACHE=0`` turns it off).
``current``
    ``land``, scaled by the ratio of still-water to current-aware time along
    the straight leg: the crab-angle motion model (:func:`uuvplan.path.traverse`)
    integrated in the current the vehicle knows at planning time.  Legs the
    vehicle cannot hold against the current keep their ``land`` estimate
    times a penalty factor, so the route planner avoids them without
    declaring them impossible (the local planner may still find a way).

``flyable``
    The fastest route over a coarse water graph of segments the vehicle can
    fly in the current it knows at planning time (holdable, within the sway
    limit); pairs with no such route keep their ``land`` estimate times
    :data:`UNHOLDABLE_FACTOR`.  See :mod:`uuvplan.mission.flyable`.

All matrices are ``(n, n)`` in seconds with a zero diagonal and may be
asymmetric (``current``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.env.currents import CurrentField
from uuvplan.env.landmask import LandMask

if TYPE_CHECKING:
    from uuvplan.mission.flyable import FlyableGraphCache

FloatArray = NDArray[np.float64]

#: Factor applied to legs the vehicle cannot hold in the estimated current.
UNHOLDABLE_FACTOR = 2.0
#: Grid spacing [m] of the water-only routing graph used for estimates.
WATER_GRID = 100.0


def distance_times(positions: FloatArray, speed: float) -> FloatArray:
    """Eq. (8): straight 3-D distance / speed [s] between all pairs of ``positions`` (n, 3) [m]."""
    p = np.asarray(positions, dtype=float)
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
    return d / float(speed)


def land_times(positions: FloatArray, speed: float, land: LandMask) -> FloatArray:
    """Water-only route time [s]: around land horizontally, depth change combined."""
    p = np.asarray(positions, dtype=float)
    horizontal = land.water_distances(p[:, :2], resolution=WATER_GRID)
    straight = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
    # The coarse graph can be slightly longer than a clear straight segment and never
    # shorter than it; keep the estimate consistent with eq. (8) in open water.
    horizontal = np.maximum(horizontal, straight)
    dz = p[:, None, 2] - p[None, :, 2]
    return np.sqrt(horizontal**2 + dz**2) / float(speed)


def current_times(
    positions: FloatArray,
    speed: float,
    land: LandMask,
    current: CurrentField,
    t: float,
    samples: int = 40,
    limits: Any = None,
) -> FloatArray:
    """``land`` times corrected by the current along each straight leg at time ``t`` [s].

    ``speed`` is the through-water speed [m/s]; with ``limits`` the vehicle
    throttles to the surge limit as in the inner layer's motion model.
    """
    from uuvplan.path.kinematics import segment_motion

    p = np.asarray(positions, dtype=float)
    cruise = cruise_speed(speed, limits)
    base = land_times(p, cruise, land)
    n = p.shape[0]
    ii, jj = np.nonzero(~np.eye(n, dtype=bool))
    s = np.linspace(0.0, 1.0, samples)
    pts = p[ii, None, :] + s[None, :, None] * (p[jj] - p[ii])[:, None, :]
    motion = segment_motion(pts, t, speed, current, limits)
    still = np.linalg.norm(p[jj] - p[ii], axis=-1) / cruise
    moving = motion.times[:, -1] - motion.times[:, 0]
    holdable = motion.feasible.all(axis=1) & np.isfinite(moving)
    ratio = np.where(holdable & (still > 0), moving / np.maximum(still, 1e-9), UNHOLDABLE_FACTOR)
    out = base.copy()
    out[ii, jj] = base[ii, jj] * ratio
    return out


def cruise_speed(speed: float, limits: Any = None) -> float:
    """Still-water ground speed [m/s]: ``speed`` throttled to ``limits.surge_max``."""
    surge_max = getattr(limits, "surge_max", None)
    return float(speed) if surge_max is None else min(float(speed), float(surge_max))


def leg_time_matrix(
    model: str,
    positions: FloatArray,
    speed: float,
    land: LandMask | None = None,
    current: CurrentField | None = None,
    t: float = 0.0,
    limits: Any = None,
    cache: FlyableGraphCache | None = None,
    closed_out: NDArray[np.bool_] | None = None,
) -> FloatArray:
    """Leg-time matrix [s] by the named model (see the module docstring).

    ``speed`` is the through-water speed [m/s]; ``limits`` (``VehicleLimits``)
    throttles it to the surge limit, as the inner layer flies.  The
    ``flyable`` model freezes the current at :func:`flow_time` of ``t`` and
    reuses the timed grid of ``cache`` when given; it alone fills ``closed_out``
    (``(n, n)`` bool: the pairs the current closes, see :func:`flyable_times`), which the
    other models leave all False.
    """
    cruise = cruise_speed(speed, limits)
    if closed_out is not None:
        closed_out[...] = False
    if model == "distance" or land is None:
        return distance_times(positions, cruise)
    if model == "land":
        return land_times(positions, cruise, land)
    if model == "current":
        if current is None:
            return land_times(positions, cruise, land)
        return current_times(positions, speed, land, current, t, limits=limits)
    if model == "flyable":
        if current is None:
            return land_times(positions, cruise, land)
        from uuvplan.mission.flyable import flow_resolution, flow_time, flyable_times

        return flyable_times(positions, speed, land, current, flow_time(t), limits=limits,
                             resolution=flow_resolution(land), cache=cache, closed_out=closed_out)
    raise ValueError(f"unknown leg-time model {model!r}")

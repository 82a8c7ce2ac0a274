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

from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.env.currents import CurrentField
from uuvplan.env.landmask import LandMask
from uuvplan.mission.flyable import (
    FlyableGraphCache,
    flow_resolution,
    flow_time,
    flyable_times,
    leg_index,
)
from uuvplan.mission.leg_models import (
    UNHOLDABLE_FACTOR,
    WATER_GRID,
    cruise_speed,
    current_times,
    distance_times,
    land_times,
)

__all__ = [
    "UNHOLDABLE_FACTOR",
    "WATER_GRID",
    "FlyableGraphCache",
    "cruise_speed",
    "current_times",
    "distance_times",
    "land_times",
    "leg_time_matrix",
]

FloatArray = NDArray[np.float64]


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
    legs: NDArray[np.integer[Any]] | None = None,
) -> FloatArray:
    """Leg-time matrix [s] by the named model (see the module docstring).

    ``speed`` is the through-water speed [m/s]; ``limits`` (``VehicleLimits``)
    throttles it to the surge limit, as the inner layer flies.  The
    ``flyable`` model freezes the current at :func:`flow_time` of ``t`` and
    reuses the timed grid of ``cache`` when given; it alone fills ``closed_out``
    (``(n, n)`` bool: the pairs the current closes, see :func:`flyable_times`), which the
    other models leave all False.  ``legs`` (``(k, 2)`` position indices ``i, j``), when
    given, asks for those legs alone: the result is then ``(k,)``, the matrix's entries
    ``[i, j]`` (the ``flyable`` model then searches only for them), and ``closed_out`` ``(k,)``.
    """
    cruise = cruise_speed(speed, limits)
    if closed_out is not None:
        closed_out[...] = False
    if model == "flyable" and land is not None and current is not None:
        return flyable_times(positions, speed, land, current, flow_time(t), limits=limits,
                             resolution=flow_resolution(land), cache=cache, closed_out=closed_out, legs=legs)
    if model == "distance" or land is None:
        out = distance_times(positions, cruise)
    elif model in ("land", "flyable") or (model == "current" and current is None):
        out = land_times(positions, cruise, land)
    elif model == "current":
        assert current is not None
        out = current_times(positions, speed, land, current, t, limits=limits)
    else:
        raise ValueError(f"unknown leg-time model {model!r}")
    if legs is None:
        return out
    pick = leg_index(legs, out.shape[0])
    return out[pick[:, 0], pick[:, 1]]

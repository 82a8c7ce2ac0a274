"""The leg-time models that need no timed graph: ``distance`` (paper eq. 8), ``land`` and
``current`` (:mod:`uuvplan.mission.estimates` describes them), and the still-water
cruise speed they share with the ``flyable`` model (:mod:`uuvplan.mission.flyable`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.env.currents import CurrentField
from uuvplan.env.landmask import LandMask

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

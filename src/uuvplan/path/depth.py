"""The depth profile of a path limited by the seabed (bathymetry).

The planners give every path point a depth by linear interpolation between the
start and goal depths (:mod:`uuvplan.path.bspline`, the graph lattice): depth is
no decision variable because the current is horizontal and depth-independent.
Over a shoal between two deep stations that straight depth profile would run
into the seabed, so the final polyline of every planner is raised, point by
point, to the depth limit ``max(0, seabed - clearance)`` of
:class:`uuvplan.env.bathymetry.DepthLimit`: ``z <- min(z, limit(x, y))``.  Points
already shallower are kept; without bathymetry the points are returned unchanged
(the same array).  :func:`uuvplan.path.evaluate.evaluate_path` applies it before
its exact evaluation, so the times, kinematics and the flown path all use the
limited depths.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def limit_depth(points: FloatArray, depth_limit: Any) -> FloatArray:
    """``points (n, 3)`` [m] with ``z = min(z, depth_limit(x, y))``; unchanged when ``depth_limit`` is None."""
    if depth_limit is None or len(points) == 0:
        return points
    limit = depth_limit(points[:, 0], points[:, 1])
    if not np.any(points[:, 2] > limit):
        return points
    out = np.array(points, dtype=float, copy=True)
    out[:, 2] = np.minimum(out[:, 2], limit)
    return out

"""Waypoints of an executed mission: the trajectory thinned to a tolerance.

The exported waypoints are the *executed* local paths (the mission trace's
``trajectory`` rows ``[t, x, y, z]``), not only the station positions: a
vehicle that follows them retraces the path the planner chose around land,
obstacles and through the current.  The dense trajectory is thinned with the
Ramer-Douglas-Peucker algorithm in 3-D (x, y and depth z, all metres), so
that every dropped sample lies within ``tolerance`` metres of the thinned
polyline (point-to-segment distance).  Why RDP in 3-D rather than shapely's
``simplify``: shapely simplifies in the plane only and would let depth
changes vanish; our own few lines of numpy keep z and return the indices of
the kept samples, so the time stamps travel along.

Station visits are mandatory waypoints: the trajectory is split at the sample
closest in time to each visit, each piece is thinned on its own, and the
split samples are always kept (they carry the 1-based station label).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import DataFormatError, ScenarioError
from uuvplan.mission.result import MissionResult

FloatArray = NDArray[np.float64]

#: Default thinning tolerance [m].
DEFAULT_TOLERANCE = 10.0


@dataclass(frozen=True)
class Waypoints:
    """Thinned executed path.

    Attributes
    ----------
    t : ndarray (n,)
        Mission time at which the vehicle passed the waypoint [s].
    xyz : ndarray (n, 3)
        Local position [m]: x east, y north, z depth (positive down).
    station : ndarray of int (n,)
        0-based index of the station visited at this waypoint, ``-1`` otherwise.
    tolerance : float
        Thinning tolerance used [m] (0: no thinning).
    """

    t: FloatArray
    xyz: FloatArray
    station: NDArray[np.int_]
    tolerance: float

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def labels(self) -> list[str]:
        """Human label per waypoint: ``"station 7"`` (1-based) or ``""``."""
        return [f"station {s + 1}" if s >= 0 else "" for s in self.station.tolist()]


def _segment_distance(points: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Euclidean distance [m] of ``points (n, d)`` to the segment ``a-b``."""
    ab = b - a
    denom = float(ab @ ab)
    if denom == 0.0:
        return np.linalg.norm(points - a, axis=1)
    s = np.clip((points - a) @ ab / denom, 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * ab), axis=1)


def rdp_indices(points: FloatArray, tolerance: float) -> NDArray[np.intp]:
    """Indices of the samples Ramer-Douglas-Peucker keeps.

    Parameters
    ----------
    points : ndarray (n, d)
        Polyline samples (any dimension d, metres).
    tolerance : float
        Largest allowed distance [m] of a dropped sample to the kept polyline.

    Returns
    -------
    ndarray of int
        Sorted indices, always including the first and last sample.
    """
    pts = np.asarray(points, dtype=float)
    n = pts.shape[0]
    if n <= 2:
        return np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    # Iterative rather than recursive: trajectories may have tens of thousands of samples.
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        d = _segment_distance(pts[i + 1 : j], pts[i], pts[j])
        k = int(np.argmax(d))
        if d[k] > tolerance:
            m = i + 1 + k
            keep[m] = True
            stack.append((i, m))
            stack.append((m, j))
    return np.flatnonzero(keep)


def trajectory_array(result: MissionResult) -> FloatArray:
    """The executed trajectory as an ``(n, 4)`` array of ``[t, x, y, z]`` rows [s, m].

    Raises DataFormatError when the result has no (or a malformed) trajectory.
    """
    try:
        traj = np.asarray(result.trajectory, dtype=float)
    except (TypeError, ValueError):
        raise DataFormatError("mission result: 'trajectory' must be rows [t, x, y, z]") from None
    if traj.ndim != 2 or traj.shape[1] != 4 or traj.shape[0] == 0:
        raise DataFormatError(
            "mission result: 'trajectory' must be a non-empty list of rows [t, x, y, z]"
        )
    return traj


def mission_waypoints(result: MissionResult, tolerance: float = DEFAULT_TOLERANCE) -> Waypoints:
    """Thin the executed trajectory of ``result`` to ``tolerance`` metres.

    Parameters
    ----------
    result : MissionResult
        Mission trace (uses ``trajectory`` and ``visits``).
    tolerance : float
        Largest distance [m] (3-D, local frame) of any trajectory sample to the
        returned polyline; ``0`` keeps every sample.

    Returns
    -------
    Waypoints
        First and last samples, one sample per station visit (the one closest
        in time to the visit) and the RDP break points between them.
    """
    if not np.isfinite(tolerance) or tolerance < 0:
        raise ScenarioError(f"export tolerance must be >= 0 metres, got {tolerance}")
    traj = trajectory_array(result)
    n = traj.shape[0]
    station = np.full(n, -1, dtype=int)
    mandatory = {0, n - 1}
    for visit in result.visits:
        k = int(np.argmin(np.abs(traj[:, 0] - visit.t)))
        station[k] = int(visit.station)
        mandatory.add(k)
    cuts = sorted(mandatory)
    if tolerance == 0:
        kept = np.arange(n)
    else:
        parts = [np.array([cuts[0]])]
        for a, b in itertools.pairwise(cuts):
            parts.append(a + rdp_indices(traj[a : b + 1, 1:4], tolerance)[1:])
        kept = np.concatenate(parts)
    return Waypoints(
        t=traj[kept, 0].copy(),
        xyz=traj[kept, 1:4].copy(),
        station=station[kept].copy(),
        tolerance=float(tolerance),
    )


def max_deviation(points: FloatArray, polyline: FloatArray) -> float:
    """Largest distance [m] from any of ``points (n, d)`` to the polyline ``(m, d)``."""
    pts = np.asarray(points, dtype=float)
    line = np.asarray(polyline, dtype=float)
    if line.shape[0] == 1:
        return float(np.linalg.norm(pts - line[0], axis=1).max())
    best = np.full(pts.shape[0], np.inf)
    for a, b in itertools.pairwise(line):
        best = np.minimum(best, _segment_distance(pts, a, b))
    return float(best.max())

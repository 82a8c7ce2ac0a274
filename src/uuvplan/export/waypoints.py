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

Depths and the seabed: with a ``depth_limit`` (the world's seabed less the
clearance, :class:`uuvplan.env.bathymetry.DepthLimit`) every waypoint is at most
that deep (a trajectory sample below it, which a mission with that bathymetry
never flies, is raised to it), and the thinning keeps, besides the RDP break
points, every sample needed so that the straight run between two waypoints
stays above the limit too: a dropped sample whose point on the run (its
projection) lies deeper than the limit there is kept, the worst first, until
none is.  :attr:`Waypoints.depth_limit` holds the limit at each waypoint; it
is None without bathymetry, when the depths are synthetic
(:attr:`Waypoints.synthetic_depths`).
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import DataFormatError, ScenarioError
from uuvplan.mission.result import MissionResult

FloatArray = NDArray[np.float64]

log = logging.getLogger(__name__)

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
    depth_limit : ndarray (n,) or None
        Deepest allowed depth [m] at each waypoint (seabed less clearance);
        None without bathymetry.
    hold : ndarray (n,) or None
        Time [s] the vehicle holds station at each waypoint (it waited there for
        a way through the current, ``MissionOptions.goal_wait``); None: no holds.
    """

    t: FloatArray
    xyz: FloatArray
    station: NDArray[np.int_]
    tolerance: float
    depth_limit: FloatArray | None = None
    hold: FloatArray | None = None

    def hold_times(self) -> FloatArray:
        """:attr:`hold` with zeros where there is none [s]."""
        return np.zeros(len(self)) if self.hold is None else np.asarray(self.hold, dtype=float)

    @property
    def synthetic_depths(self) -> bool:
        """True when no seabed bounds the depths (the scenario has no bathymetry)."""
        return self.depth_limit is None

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def labels(self) -> list[str]:
        """Human label per waypoint: ``"station 7"`` (1-based) or ``""``."""
        return [f"station {s + 1}" if s >= 0 else "" for s in self.station.tolist()]


#: Samples closer than this [m] in every coordinate are one position (a hold).
HOLD_TOL = 1e-9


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


#: Round-off allowance [m] on the depth limit of a run between two waypoints.
DEPTH_TOL = 1e-6


def _too_deep(traj: FloatArray, i: int, j: int, depth_limit: Any) -> tuple[int, float]:
    """The dropped sample of ``i < k < j`` whose projection on the run ``i -> j`` lies
    deepest below the depth limit there, and by how much [m] (``(-1, 0)`` if none)."""
    if j - i < 2:
        return -1, 0.0
    a, b = traj[i, 1:4], traj[j, 1:4]
    ab = b - a
    denom = float(ab @ ab)
    pts = traj[i + 1 : j, 1:4]
    s = np.zeros(len(pts)) if denom == 0.0 else np.clip((pts - a) @ ab / denom, 0.0, 1.0)
    on_run = a + s[:, None] * ab
    excess = on_run[:, 2] - depth_limit(on_run[:, 0], on_run[:, 1])
    k = int(np.argmax(excess))
    return (i + 1 + k, float(excess[k])) if excess[k] > DEPTH_TOL else (-1, 0.0)


def _keep_above_limit(traj: FloatArray, kept: NDArray[np.intp], depth_limit: Any) -> NDArray[np.intp]:
    """``kept`` plus the samples needed for every run between waypoints to stay above the limit."""
    out = sorted(int(k) for k in kept)
    stack = list(itertools.pairwise(out))
    extra: list[int] = []
    while stack:
        i, j = stack.pop()
        k, _ = _too_deep(traj, i, j, depth_limit)
        if k >= 0:
            extra.append(k)
            stack.extend([(i, k), (k, j)])
    return np.array(sorted(set(out) | set(extra)), dtype=np.intp)


def mission_waypoints(result: MissionResult, tolerance: float = DEFAULT_TOLERANCE,
                      depth_limit: Any = None) -> Waypoints:
    """Thin the executed trajectory of ``result`` to ``tolerance`` metres.

    Parameters
    ----------
    result : MissionResult
        Mission trace (uses ``trajectory`` and ``visits``).
    tolerance : float
        Largest distance [m] (3-D, local frame) of any trajectory sample to the
        returned polyline; ``0`` keeps every sample.
    depth_limit : DepthLimit, optional
        The world's seabed less the clearance (``world.depth_limit``): waypoints
        and the runs between them stay above it (module docs).  None: no
        bathymetry, the depths are synthetic.

    Returns
    -------
    Waypoints
        First and last samples, one sample per station visit (the one closest
        in time to the visit) and the RDP break points between them.
    """
    if not np.isfinite(tolerance) or tolerance < 0:
        raise ScenarioError(
            f"export tolerance (--tolerance): must be a finite number of metres >= 0 (0 keeps every sample), "
            f"got {tolerance}"
        )
    traj = trajectory_array(result)
    n = traj.shape[0]
    limits = None
    if depth_limit is not None:
        limits = depth_limit(traj[:, 1], traj[:, 2])
        deep = traj[:, 3] > limits + DEPTH_TOL
        if deep.any():
            why = ("the mission was flown without this bathymetry" if result.bathymetry is None else
                   "the trace records this seabed, so its trajectory is not the one flown: edited or damaged")
            log.warning("export: %d trajectory sample(s) below the seabed less the clearance raised to it "
                        "(%s)", int(deep.sum()), why)
            traj = traj.copy()
            traj[:, 3] = np.minimum(traj[:, 3], limits)
    station = np.full(n, -1, dtype=int)
    mandatory = {0, n - 1}
    for visit in result.visits:
        k = int(np.argmin(np.abs(traj[:, 0] - visit.t)))
        station[k] = int(visit.station)
        mandatory.add(k)
    # A hold (samples at one position, time running on) is one waypoint: its first sample,
    # which carries the hold's duration (and the label of a station visited during it).
    still = np.all(np.abs(np.diff(traj[:, 1:4], axis=0)) <= HOLD_TOL, axis=1)
    runs: list[tuple[int, int]] = []
    k = 0
    while k < n - 1:
        j = k
        while j < n - 1 and still[j]:
            j += 1
        if j > k:
            runs.append((k, j))
            mandatory.add(k)
        k = max(j, k + 1)
    cuts = sorted(mandatory)
    if tolerance == 0:
        kept = np.arange(n)
    else:
        parts = [np.array([cuts[0]])]
        for a, b in itertools.pairwise(cuts):
            parts.append(a + rdp_indices(traj[a : b + 1, 1:4], tolerance)[1:])
        kept = np.concatenate(parts)
        if depth_limit is not None:
            kept = _keep_above_limit(traj, kept, depth_limit)
    hold = None
    if runs:
        drop: set[int] = set()
        hold_at: dict[int, float] = {}
        for a, b in runs:
            gone = range(a + 1, b + 1) if b < n - 1 else range(a + 1, b)  # the last sample stays
            drop.update(gone)
            hold_at[a] = float(traj[b, 0] - traj[a, 0])
            labels = [int(station[i]) for i in gone if station[i] >= 0]
            if station[a] < 0 and labels:
                station[a] = labels[0]
        kept = np.array([i for i in kept.tolist() if i not in drop], dtype=int)
        hold = np.array([hold_at.get(int(i), 0.0) for i in kept])
    return Waypoints(
        t=traj[kept, 0].copy(),
        xyz=traj[kept, 1:4].copy(),
        station=station[kept].copy(),
        tolerance=float(tolerance),
        depth_limit=None if limits is None else limits[kept].copy(),
        hold=hold,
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

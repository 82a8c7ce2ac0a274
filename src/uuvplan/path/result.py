"""Result of a local path planner (:class:`PathResult`), JSON round-trip."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Names of the kinematic series (see :func:`uuvplan.path.kinematics.kinematic_series`).
KINEMATIC_KEYS = (
    "t",
    "t_turn",
    "heading",
    "pitch",
    "surge",
    "sway",
    "heave",
    "yaw_rate",
    "pitch_rate",
    "water_speed",
    "ground_speed",
)


@dataclass(eq=False)
class PathResult:
    """A planned local path and its evaluation.

    Attributes
    ----------
    points : ndarray (n, 3)
        Path samples [m] from start to goal (x east, y north, z depth down).
    times : ndarray (n,)
        Time [s since mission start] at which the vehicle passes each sample
        (the motion-in-current model integrated along ``points``).
    time : float
        Leg duration ``times[-1] - times[0]`` [s] (``inf`` if the vehicle
        cannot hold the track somewhere).
    length : float
        Path length [m].
    feasible : bool
        True only when no constraint is violated: no land, no obstacle, every
        point holdable in the current, surge/sway/yaw-rate within the limits.
    penalties : dict
        Violation measures (all 0.0 on a feasible path), see
        :mod:`uuvplan.path.cost`.
    kinematics : dict of ndarray
        Series per path segment (Fig. 10, :func:`uuvplan.path.kinematics.kinematic_series`):
        ``t`` (segment mid-time [s]), ``heading`` and ``pitch`` [rad], the
        water-referenced ``surge``, ``sway``, ``heave``, ``water_speed`` and the
        ``ground_speed`` [m/s]; ``yaw_rate`` and ``pitch_rate`` [rad/s] of the turn
        into each segment, stamped at ``t_turn`` (its start time [s]).
    history : list of float
        Best cost per generation (DE) or empty.
    n_evaluations : int
        Cost evaluations (paths evaluated).
    wall_time : float
        Planning wall time [s].
    method : str
        Planner name (``"de"``, ``"graph"``, ``"refine"``...).
    control_points : ndarray (m, 3) or None
        B-spline control points including start and goal (DE), else None.
    message : str
        Human-readable note (stop reason, fallbacks used).
    """

    points: FloatArray
    times: FloatArray
    time: float
    length: float
    feasible: bool
    penalties: dict[str, float] = field(default_factory=dict)
    kinematics: dict[str, FloatArray] = field(default_factory=dict)
    history: list[float] = field(default_factory=list)
    n_evaluations: int = 0
    wall_time: float = 0.0
    method: str = ""
    control_points: FloatArray | None = None
    message: str = ""

    def waypoints(self, max_spacing: float = 20.0) -> FloatArray:
        """``(k, 4)`` array of ``[t, x, y, z]`` with consecutive points <= ``max_spacing`` m apart.

        Extra points are inserted on the straight segments between samples
        (the time linearly interpolated, exact for the piecewise-constant
        ground speed of the motion model).
        """
        pts = np.asarray(self.points, dtype=float)
        times = np.asarray(self.times, dtype=float)
        if len(pts) < 2:
            return np.column_stack([times, pts])
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        n_sub = np.maximum(1, np.ceil(seg / max_spacing - 1e-9).astype(int))
        rows = []
        for i, k in enumerate(n_sub):
            f = np.arange(k)[:, None] / k
            p = pts[i] + f * (pts[i + 1] - pts[i])
            t = times[i] + f[:, 0] * (times[i + 1] - times[i])
            rows.append(np.column_stack([t, p]))
        rows.append(np.concatenate([[times[-1]], pts[-1]])[None, :])
        return np.vstack(rows)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (arrays as nested lists; ``inf`` as the string ``"inf"``)."""

        def num(v: float) -> float | str:
            return v if np.isfinite(v) else ("inf" if v > 0 else "-inf")

        return {
            "points": np.asarray(self.points).tolist(),
            "times": [num(float(v)) for v in np.asarray(self.times)],
            "time": num(float(self.time)),
            "length": float(self.length),
            "feasible": bool(self.feasible),
            "penalties": {k: num(float(v)) for k, v in self.penalties.items()},
            "kinematics": {
                k: [num(float(x)) for x in np.asarray(v)] for k, v in self.kinematics.items()
            },
            "history": [num(float(v)) for v in self.history],
            "n_evaluations": int(self.n_evaluations),
            "wall_time": float(self.wall_time),
            "method": self.method,
            "control_points": None
            if self.control_points is None
            else np.asarray(self.control_points).tolist(),
            "message": self.message,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PathResult:
        """Inverse of :meth:`to_dict`."""

        def arr(v: Any) -> FloatArray:
            return np.asarray([float(x) for x in v], dtype=float)

        cp = data.get("control_points")
        return cls(
            points=np.asarray(data["points"], dtype=float).reshape(-1, 3),
            times=arr(data["times"]),
            time=float(data["time"]),
            length=float(data["length"]),
            feasible=bool(data["feasible"]),
            penalties={k: float(v) for k, v in data.get("penalties", {}).items()},
            kinematics={k: arr(v) for k, v in data.get("kinematics", {}).items()},
            history=[float(v) for v in data.get("history", [])],
            n_evaluations=int(data.get("n_evaluations", 0)),
            wall_time=float(data.get("wall_time", 0.0)),
            method=str(data.get("method", "")),
            control_points=None if cp is None else np.asarray(cp, dtype=float).reshape(-1, 3),
            message=str(data.get("message", "")),
        )

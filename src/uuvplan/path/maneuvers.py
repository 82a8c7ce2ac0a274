"""Simple geometric manoeuvres that respect the heading the vehicle is flying.

An evasive run (the mission's give-way manoeuvre) must not start with a kink:
the vehicle turns from its present track direction on a circular arc of a
radius that keeps the turn rate well inside the yaw-rate limit, then runs
straight.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def turn_radius(yaw_rate_max: float, ground_speed: float, margin: float = 2.0) -> float:
    """Arc radius [m] at which ``ground_speed`` [m/s] turns at ``yaw_rate_max / margin`` [rad/s]."""
    return margin * ground_speed / max(yaw_rate_max, 1e-9)


def turn_then_run(
    start: FloatArray,
    heading: float | None,
    direction: float,
    length: float,
    radius: float,
    step: float = 10.0,
    long_way: bool = False,
) -> FloatArray:
    """Samples ``(n, 3)`` [m] of an arc from ``heading`` to ``direction`` [rad] and a straight run.

    The arc turns the short way (``long_way``: the other way round) with
    ``radius`` [m], sampled every ``step`` metres at most; the straight part is ``length`` [m] long.  Without a
    ``heading`` (the vehicle at rest) the run is straight from ``start``.
    Depth stays at the start's.
    """
    p = np.asarray(start, dtype=float).copy()
    pts = [p.copy()]
    turn = 0.0 if heading is None else (direction - heading + math.pi) % (2.0 * math.pi) - math.pi
    if long_way and abs(turn) > 1e-9:
        turn -= math.copysign(2.0 * math.pi, turn)
    if heading is not None and abs(turn) > 1e-9:  # no arc (and no repeated point) when straight on
        n_arc = max(1, math.ceil(abs(turn) * radius / step))
        dpsi = turn / n_arc
        chord = 2.0 * radius * math.sin(abs(dpsi) / 2.0)
        psi = heading
        for _ in range(n_arc):
            mid = psi + dpsi / 2.0  # an arc's chord points along the mean heading
            p = p + chord * np.array([math.cos(mid), math.sin(mid), 0.0])
            pts.append(p.copy())
            psi += dpsi
    n_run = max(1, math.ceil(length / step))
    e = np.array([math.cos(direction), math.sin(direction), 0.0])
    for k in range(1, n_run + 1):
        pts.append(p + (length * k / n_run) * e)
    return np.asarray(pts)

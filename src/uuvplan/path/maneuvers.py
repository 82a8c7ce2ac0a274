"""Simple geometric manoeuvres that respect the heading the vehicle is flying.

An evasive run (the mission's give-way manoeuvre) must not start with a kink:
the vehicle turns from its present track direction on a circular arc of a
radius that keeps the turn rate well inside the yaw-rate limit, then runs
straight.  A polyline route (the ``graph`` planner's lattice route) becomes
flyable the same way: it is entered on an arc from the flown heading
(:func:`turn_in`) and its corners are rounded by circular fillets
(:func:`round_corners`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def turn_radius(yaw_rate_max: float, ground_speed: float, margin: float = 2.0) -> float:
    """Arc radius [m] at which ``ground_speed`` [m/s] turns at ``yaw_rate_max / margin`` [rad/s]."""
    return margin * ground_speed / max(yaw_rate_max, 1e-9)


#: Current [m/s] allowed for in the ground speed of a turn-round arc (its radius).
TURN_CURRENT_ALLOWANCE = 1.0


def turn_round_radius(limits: Any) -> float | None:
    """Radius [m] of the arc a vehicle with ``limits`` turns round on (None without limits).

    Half the yaw-rate limit at the fastest likely ground speed, ``surge_max``
    plus :data:`TURN_CURRENT_ALLOWANCE`: the arc of
    :func:`uuvplan.path.de_planner.de_path` for a goal behind the vehicle, and
    the room a leg must leave at a station the vehicle leaves again
    (:attr:`uuvplan.path.problem.LegProblem.exit_radius`).
    """
    if limits is None:
        return None
    return turn_radius(float(limits.yaw_rate_max), float(limits.surge_max) + TURN_CURRENT_ALLOWANCE)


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


def round_corners(points: FloatArray, radius: float, step: float = 10.0) -> FloatArray:
    """The polyline ``points (n, 3)`` [m] with every corner replaced by a circular fillet.

    At a vertex where the horizontal direction turns by ``theta``, the fillet
    of ``radius`` [m] is tangent to both segments at ``radius tan(theta / 2)``
    from the vertex; where the segments are too short for that (at most half of
    each is used, the other half belongs to the next corner) the radius
    shrinks to fit.  Arcs are sampled every ``step`` metres at most; depth is
    interpolated along each fillet.  The end points are kept.
    """
    p = np.asarray(points, dtype=float)
    if len(p) < 3 or radius <= 0:
        return p.copy()
    seg = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    p = p[keep]
    if len(p) < 3:
        return p.copy()
    seg = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)
    out = [p[0]]
    for k in range(1, len(p) - 1):
        a = (p[k, :2] - p[k - 1, :2]) / seg[k - 1]
        b = (p[k + 1, :2] - p[k, :2]) / seg[k]
        cross = a[0] * b[1] - a[1] * b[0]
        theta = math.atan2(cross, float(a @ b))  # signed turn [rad], left positive
        if abs(theta) < 1e-6:
            out.append(p[k])
            continue
        half = math.tan(abs(theta) / 2.0)
        d = min(radius * half, 0.5 * seg[k - 1], 0.5 * seg[k])
        r = d / half
        t1 = p[k] + (p[k - 1] - p[k]) * (d / seg[k - 1])
        t2 = p[k] + (p[k + 1] - p[k]) * (d / seg[k])
        n_arc = max(1, math.ceil(abs(theta) * r / step))
        psi0 = math.atan2(a[1], a[0])
        left = math.copysign(1.0, theta)
        centre = t1[:2] + r * left * np.array([-a[1], a[0]])
        out.append(t1)
        for j in range(1, n_arc):
            psi = psi0 + theta * j / n_arc
            q = centre + r * left * np.array([math.sin(psi), -math.cos(psi)])
            out.append(np.array([q[0], q[1], t1[2] + (t2[2] - t1[2]) * j / n_arc]))
        out.append(t2)
    out.append(p[-1])
    res = np.asarray(out)
    d = np.linalg.norm(np.diff(res, axis=0), axis=1)
    return res[np.concatenate([[True], d > 1e-9])]


def turn_in(start: FloatArray, heading: float | None, route: FloatArray, radius: float,
            step: float = 10.0, long_way: bool = False) -> FloatArray:
    """``route (n, 3)`` (which starts at ``start``) entered on an arc from ``heading`` [rad].

    The vehicle flies along ``heading`` at ``start``; a route whose first leg
    points elsewhere would begin with a kink.  The arc of ``radius`` [m] turns
    the short way (``long_way``: the other way round, e.g. when the short way
    runs ashore) towards the first route vertex at least ``3 radius`` away, which
    the route then continues from (the vertices before it are dropped); the
    corner left where the arc meets the route is for :func:`round_corners`.
    Without a heading, or when the route starts along it, ``route`` is returned.
    """
    r = np.asarray(route, dtype=float)
    if heading is None or len(r) < 2:
        return r.copy()
    s = np.asarray(start, dtype=float)
    dist = np.linalg.norm(r[:, :2] - s[:2], axis=1)
    far = np.flatnonzero(dist >= 3.0 * radius)
    j = int(far[0]) if far.size else len(r) - 1
    direction = math.atan2(r[j, 1] - s[1], r[j, 0] - s[0])
    turn = (direction - heading + math.pi) % (2.0 * math.pi) - math.pi
    if abs(turn) < 1e-3:
        return r.copy()
    # The arc alone (no run): it ends where the heading points roughly at the vertex.
    arc = turn_then_run(s, heading, direction, 0.0, radius, step, long_way=long_way)[:-1]
    if len(arc) < 2:
        return r.copy()
    return np.vstack([arc, r[j:]])

"""A lattice search with the heading in its state: flyable paths where the others find none.

The ``graph`` reference searches over positions only: at a vertex it may turn
from any edge direction to any other.  In the ``track`` body frame a heading
is flyable at a point only while the cross current there stays within the
sway limit, so where the current is stronger than the sway limit the
flyable headings form two cones, around the current's direction and against
it.  A turn passes through every heading between its two ends, and a turn
from one cone into the other passes through the forbidden headings across
the current: no real turn of a track-frame vehicle makes it.  A positional
lattice (and a B-spline optimiser started from its route) keeps proposing
such corners; this search does not.

State: a lattice node and the direction of the edge it was reached by (the
32 directions of the radius-3 lattice).  A transition from direction ``a`` to
``b`` at node ``n`` is allowed when

* the turn is at most :data:`MAX_TURN` (a larger one takes several vertices,
  so every corner's fillet fits on its edges),
* every heading swept from ``a`` to ``b`` (the short way, sampled every
  ``2 pi / HEADING_BINS``) is flyable at ``n`` in the current there (surge,
  sway within ``sway_margin`` of the limit, track holdable), and
* the edge ``b`` itself is within the limits (the hard-limit edges of the
  ``graph`` planner, with the current at the time the vehicle would pass).

The first edge turns from the flown heading (``LegProblem.entry``) in the
same way; arrival directions from which the vehicle has no room to turn round
(``LegProblem.exit_radius``) do not end the search.  Node times are estimated
as the start time plus the straight-line distance at the nominal ground speed
(the current changes over minutes, the margin covers the rest).  The route's
corners are then rounded (the fillets of :mod:`uuvplan.path.maneuvers`) and
the result is evaluated strictly (:func:`~uuvplan.path.evaluate.evaluate_path`),
like every plan: this search proposes, the evaluation decides.

Beyond the paper.  It answers "is there a flyable path at all" far more
reliably than either a positional lattice or DE (an exhaustive search over
headings at the lattice's resolution); it is the mission's last resort before
a station is left for want of a flyable path.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import replace
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from uuvplan.env.obstacles import StaticCircles
from uuvplan.errors import InfeasibleProblemError

from ._kernels import SPEED_FLOOR_FRACTION, heading_mask_kernel
from ._lattice_kernels import lattice_edge_kernel, lattice_edge_samples, lattice_turns_kernel
from .cost import exit_penalty
from .evaluate import evaluate_path, resample
from .graph_planner import GraphParams, _Lattice, _smoothed, neighbour_offsets
from .kinematics import frame_of
from .problem import LegProblem
from .result import PathResult

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

#: Largest turn [rad] at one lattice vertex.
MAX_TURN = math.radians(60.0)
#: Headings sampled around the circle to judge a turn's sweep.
HEADING_BINS = 72
#: Share of the sway limit the lattice plans with (the rest absorbs the current's change
#: between the estimated and the actual passing time, and the fillets' cut corners).
SWAY_MARGIN = 0.85
#: Node budget of the lattice (states are 32 times more).
MAX_NODES = 9000


def heading_lattice_path(problem: LegProblem, spacing: float | None = None,
                         sway_margin: float = SWAY_MARGIN, max_nodes: int = MAX_NODES) -> PathResult:
    """A path within the vehicle's limits found by the heading-state lattice (module docs).

    Parameters
    ----------
    problem : LegProblem
        The leg; its ``limits`` are required.
    spacing : float or None
        Lattice spacing [m]; None: ``max(D / 40, 25 m)``, coarsened to at most ``max_nodes`` nodes.
    sway_margin : float
        Share of ``sway_max`` the search plans with (0 < margin <= 1).
    max_nodes : int
        Node budget of the lattice.

    Returns
    -------
    PathResult
        The rounded route, evaluated strictly in ``problem`` (``method = "heading-lattice"``);
        it may still break a limit by a little where the current changed, so callers test it.

    Raises
    ------
    InfeasibleProblemError
        When no state-lattice route within the limits joins start and goal.
    """
    if problem.limits is None:
        raise InfeasibleProblemError("the heading lattice needs the vehicle's limits")
    if not 0.0 < sway_margin <= 1.0:
        raise ValueError(f"sway_margin must be in (0, 1], got {sway_margin!r}")
    t_start = time.perf_counter()
    d = max(problem.distance, 1.0)
    half_width = 0.5 * d + 300.0
    along = 0.15 * d + 200.0
    h = float(spacing) if spacing is not None else max(d / 40.0, 25.0)
    h = max(h, math.sqrt(2.0 * half_width * (d + 2.0 * along) / max_nodes))
    params = GraphParams(spacing=h, radius=3, half_width=half_width, along_margin=along, n_sub=2,
                         hard_limits=True, smooth=True)
    tight = replace(problem, limits=replace(problem.limits, sway_max=problem.limits.sway_max * sway_margin))
    lat = _Lattice(problem, params, 1.0)
    nodes = _search(tight, lat, params)
    if nodes is None:
        raise InfeasibleProblemError(
            "no path within the vehicle's limits on the heading lattice "
            f"(h = {lat.h:.0f} m, {lat.na * lat.nc} nodes)")
    pts = lat.xyz(np.asarray(nodes, dtype=np.intp))
    pts[0] = problem.start
    pts[-1] = problem.goal
    route = resample(_smoothed(problem, pts), params.final_spacing)
    return evaluate_path(problem, route, method="heading-lattice", wall_time=time.perf_counter() - t_start,
                         message=f"heading lattice, h={lat.h:.1f} m, {len(nodes)} vertices")


def _directions(lat: _Lattice, offsets: NDArray[np.intp]) -> FloatArray:
    """World heading [rad] of every lattice offset ``(along, across)``."""
    vx = offsets[:, 0] * lat.ea[0] + offsets[:, 1] * lat.ec[0]
    vy = offsets[:, 0] * lat.ea[1] + offsets[:, 1] * lat.ec[1]
    return np.arctan2(vy, vx)


def _flyable_headings(problem: LegProblem, x: FloatArray, y: FloatArray, t: FloatArray) -> NDArray[np.bool_]:
    """``(n, HEADING_BINS)``: which headings are flyable at each point at its time."""
    assert problem.limits is not None
    theta = np.arange(HEADING_BINS) * (2.0 * math.pi / HEADING_BINS)
    cu, cv = problem.current.velocity(t, x, y)
    shape = (len(x),)
    cu = np.ascontiguousarray(np.broadcast_to(np.asarray(cu, dtype=float), shape))
    cv = np.ascontiguousarray(np.broadcast_to(np.asarray(cv, dtype=float), shape))
    lim = problem.limits
    cap, crab = frame_of(lim)
    out = np.empty((len(x), HEADING_BINS), dtype=np.bool_)
    # The motion model's holdability, sway and surge of every heading at every point in one
    # compiled pass (the same numbers as body_motion over the (points, headings) arrays).
    heading_mask_kernel(cu, cv, np.cos(theta), np.sin(theta), float(problem.speed), cap, crab,
                        float(lim.sway_max), float(lim.surge_max) + 1e-6, out)
    return out


def _sweep_bins(a: float, b: float) -> NDArray[np.intp]:
    """Heading bins swept turning from ``a`` to ``b`` [rad] the short way (both ends included)."""
    delta = math.remainder(b - a, 2.0 * math.pi)
    n = max(2, math.ceil(abs(delta) / (2.0 * math.pi / HEADING_BINS)) + 1)
    swept = a + np.linspace(0.0, delta, n)
    return np.unique(np.round(np.mod(swept, 2.0 * math.pi) / (2.0 * math.pi / HEADING_BINS)).astype(np.intp)
                     % HEADING_BINS)


def _edge_table(problem: LegProblem, lat: _Lattice, src: NDArray[np.intp], dst: NDArray[np.intp],
                t_dep: FloatArray, n_sub: int) -> FloatArray:
    """Durations [s] of the edges ``src -> dst`` leaving at ``t_dep``; inf where an edge breaks
    a limit, cannot be held, touches land, leaves the area or meets an obstacle.

    One pass of the motion model with the departure times given (the node times are
    estimates anyway), the obstacles as the static circles they sweep over the leg: the
    numbers of :func:`~uuvplan.path.kinematics.segment_motion` on the edges' ``n_sub``
    pieces, formed in two compiled passes around one call of the current
    (``_lattice_kernels.lattice_edge_samples``, ``lattice_edge_kernel``)."""
    assert problem.limits is not None
    p = np.ascontiguousarray(lat.xyz(src), dtype=float)
    q = np.ascontiguousarray(lat.xyz(dst), dtype=float)
    frac = np.linspace(0.0, 1.0, n_sub + 1)
    n = p.shape[0]
    mid_x, mid_y, t_mid = np.empty((n, n_sub)), np.empty((n, n_sub)), np.empty((n, n_sub))
    lattice_edge_samples(p, q, np.ascontiguousarray(t_dep, dtype=float), frac, max(problem.speed, 1e-9),
                         mid_x, mid_y, t_mid)
    cu, cv = problem.current.velocity(t_mid, mid_x, mid_y)
    shape = (n, n_sub)
    cu = np.ascontiguousarray(np.broadcast_to(np.asarray(cu, dtype=float), shape))
    cv = np.ascontiguousarray(np.broadcast_to(np.asarray(cv, dtype=float), shape))
    lim = problem.limits
    cap, crab = frame_of(lim)
    obstacles = problem.obstacles
    if isinstance(obstacles, StaticCircles) and obstacles.count:
        ox, oy, orad = (np.ascontiguousarray(np.ravel(a), dtype=float)
                        for a in (obstacles.x, obstacles.y, obstacles.radius))
    else:
        ox = oy = orad = np.zeros(0)
    duration = np.empty(n)
    bad = np.empty(n, dtype=np.bool_)
    lattice_edge_kernel(p, q, frac, cu, cv, float(problem.speed), cap, crab, float(lim.sway_max),
                        float(lim.surge_max) + 1e-9, SPEED_FLOOR_FRACTION * problem.speed,
                        np.asarray(problem.area(), dtype=float), ox, oy, orad, duration, bad)
    if problem.land is not None:
        length = np.hypot(q[:, 0] - p[:, 0], q[:, 1] - p[:, 1])
        near = ~bad & (lat.land_dist.ravel()[src] <= length)
        if near.any():
            idx = np.flatnonzero(near)
            bad[idx[~problem.land.segment_is_clear(p[idx, :2], q[idx, :2])]] = True
    return np.where(bad, np.inf, duration)


def _swept_obstacles(problem: LegProblem) -> Any:
    """The problem's obstacles as the static circles they cover over the leg (predicted
    tracks sampled at 8 times over 1.5 times the straight-line time): conservative, cheap."""
    obstacles = problem.obstacles
    if not obstacles.count or isinstance(obstacles, StaticCircles):
        return obstacles
    horizon = 1.5 * problem.distance / max(problem.speed, 1e-9)
    cx, cy, r = obstacles.circles(problem.t0 + np.linspace(0.0, horizon, 8))
    return StaticCircles(np.ravel(cx), np.ravel(cy), np.ravel(r))


def _turns_allowed(fly: NDArray[np.bool_], heads: FloatArray) -> NDArray[np.bool_]:
    """``allowed[node, a, b]``: the turn from direction ``a`` to ``b`` (at most
    :data:`MAX_TURN`, the short way) sweeps only headings flyable at the node: the bins
    from ``a``'s over the turn's steps, both ends included, and ``b``'s own bin.

    The pairs and their bins are listed once; one compiled pass over the nodes reads them
    (``_lattice_kernels.lattice_turns_kernel``)."""
    n, nb = fly.shape
    k = len(heads)
    width = 2.0 * math.pi / nb
    bins = np.round(np.mod(heads, 2.0 * math.pi) / width).astype(np.intp) % nb
    pairs: list[tuple[int, int, int, int, int, int]] = []
    for a in range(k):
        for b in range(k):
            delta = math.remainder(float(heads[b] - heads[a]), 2.0 * math.pi)
            if abs(delta) > MAX_TURN + 1e-9:
                continue
            steps = round(abs(delta) / width)
            pairs.append((a, b, int(bins[a]), steps, 1 if delta >= 0 else -1, int(bins[b])))
    allowed = np.zeros((n, k, k), dtype=np.bool_)
    if pairs:
        pair_a, pair_b, first_bin, steps_of, sense, last_bin = (
            np.ascontiguousarray(c) for c in np.array(pairs, dtype=np.int64).T)
        lattice_turns_kernel(np.ascontiguousarray(fly), pair_a, pair_b, first_bin, steps_of, sense, last_bin,
                             allowed)
    return allowed


def _search(problem: LegProblem, lat: _Lattice, params: GraphParams) -> list[int] | None:
    offsets = np.array(neighbour_offsets(params.radius), dtype=np.intp)
    k = len(offsets)
    n = lat.na * lat.nc
    heads = _directions(lat, offsets)
    # The estimated time the vehicle passes each node: straight-line distance at cruise speed.
    cruise = min(problem.speed, problem.limits.surge_max) if problem.limits is not None else problem.speed
    xs, ys = lat.x.ravel(), lat.y.ravel()
    t_node = problem.t0 + np.hypot(xs - problem.start[0], ys - problem.start[1]) / cruise
    okf = lat.ok.ravel()
    swept = replace(problem, obstacles=_swept_obstacles(problem))
    # Edges: destination and duration per (node, direction).
    ia, ic = np.divmod(np.arange(n), lat.nc)
    dst = np.full((n, k), -1, dtype=np.int64)
    weight = np.full((n, k), np.inf)
    for j, (di, dj) in enumerate(offsets):
        ja, jc = ia + di, ic + dj
        valid = (ja >= 0) & (ja < lat.na) & (jc >= 0) & (jc < lat.nc) & okf
        target = np.where(valid, ja * lat.nc + jc, 0)
        valid &= okf[target]
        src = np.flatnonzero(valid)
        if src.size == 0:
            continue
        dst[src, j] = target[src]
        weight[src, j] = _edge_table(swept, lat, src, target[src], t_node[src], params.n_sub)
    # Turns: allowed[node, a, b].
    fly = _flyable_headings(problem, xs, ys, t_node)
    allowed = _turns_allowed(fly, heads)
    # First edges: the turn from the flown heading at the start.
    first = np.isfinite(weight[lat.start])
    if problem.entry is not None:
        fly0 = _flyable_headings(problem, xs[[lat.start]], ys[[lat.start]], t_node[[lat.start]])[0]
        h0 = float(problem.entry.track_heading)
        for b in range(k):
            if first[b]:
                turn = abs(math.remainder(float(heads[b]) - h0, 2.0 * math.pi))
                first[b] = turn <= MAX_TURN + 1e-9 and bool(fly0[_sweep_bins(h0, float(heads[b]))].all())
    # Arrivals: directions from which the vehicle can turn round at the goal.
    arrive_ok = np.ones(k, dtype=np.bool_)
    if problem.exit_radius:
        g = np.asarray(problem.goal, dtype=float)
        back = np.stack([g - lat.h * np.array([math.cos(hd), math.sin(hd), 0.0]) for hd in heads])
        polys = np.stack([back, np.broadcast_to(g, back.shape)], axis=1)
        arrive_ok = np.asarray(exit_penalty(problem, polys) <= 0.0)
    start_w = np.where(first, weight[lat.start], np.inf)
    goal_state, pred = _dijkstra(dst, weight, allowed, start_w, int(lat.start), int(lat.goal), arrive_ok)
    if goal_state < 0:
        return None
    states = [int(goal_state)]
    while pred[states[-1]] >= 0:
        states.append(int(pred[states[-1]]))
    return [int(lat.start)] + [s // k for s in reversed(states)]


@numba.njit(cache=True, inline="always")
def _before(dist: FloatArray, a: int, b: int) -> bool:
    """State ``a`` is settled before ``b``: the smaller time, then the smaller index (the order
    of a heap of ``(time, state)`` pairs)."""
    return dist[a] < dist[b] or (dist[a] == dist[b] and a < b)


@numba.njit(cache=True, inline="always")
def _rise(dist: FloatArray, heap: NDArray[np.int64], where: NDArray[np.int64], count: int, t: int) -> int:
    """Put state ``t`` (new, or with a lower time) in its place in the heap; returns the count."""
    if where[t] == -1:
        where[t] = count
        heap[count] = t
        count += 1
    i = where[t]
    while i > 0:
        up = (i - 1) // 2
        if not _before(dist, t, heap[up]):
            break
        heap[i] = heap[up]
        where[heap[i]] = i
        i = up
    heap[i] = t
    where[t] = i
    return count


@numba.njit(cache=True)
def _dijkstra(dst: NDArray[np.int64], weight: FloatArray, allowed: NDArray[np.bool_], start_w: FloatArray,
              start: int, goal: int, arrive_ok: NDArray[np.bool_]) -> tuple[int | np.int64, NDArray[np.int64]]:
    """Label-setting search over (node, incoming direction); returns the settled goal state
    (``node * K + direction``, -1 when none) and the predecessor of every state (-1: first edge).

    States are settled in the order of their ``(time, state)`` pairs, ties to the smaller index
    (as a heap of such pairs would settle them); the heap holds each reached state once
    (``where[s]`` its place, -1 before it is reached, -2 once settled)."""
    n, k = weight.shape
    size = n * k
    dist = np.full(size, np.inf)
    pred = np.full(size, -1, dtype=np.int64)
    where = np.full(size, -1, dtype=np.int64)
    heap = np.empty(size, dtype=np.int64)
    count = 0
    for b in range(k):
        m = dst[start, b]
        if m >= 0 and np.isfinite(start_w[b]):
            t = m * k + b
            if start_w[b] < dist[t]:
                dist[t] = start_w[b]
                count = _rise(dist, heap, where, count, t)
    while count > 0:
        s = heap[0]
        where[s] = -2
        count -= 1
        if count > 0:  # the last state sinks from the root
            x = heap[count]
            i = 0
            while True:
                c = 2 * i + 1
                if c >= count:
                    break
                if c + 1 < count and _before(dist, heap[c + 1], heap[c]):
                    c += 1
                if not _before(dist, heap[c], x):
                    break
                heap[i] = heap[c]
                where[heap[i]] = i
                i = c
            heap[i] = x
            where[x] = i
        node = s // k
        a = s % k
        if node == goal and arrive_ok[a]:
            return s, pred
        d = dist[s]
        for b in range(k):
            if not allowed[node, a, b]:
                continue
            w = weight[node, b]
            m = dst[node, b]
            if m < 0 or not np.isfinite(w):
                continue
            t = m * k + b
            nd = d + w
            if where[t] != -2 and nd < dist[t]:
                dist[t] = nd
                pred[t] = s
                count = _rise(dist, heap, where, count, t)
    return -1, pred

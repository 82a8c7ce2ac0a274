"""Reference local planner ``graph``: Dijkstra on a fine, current-aware lattice.

The lattice is aligned with the leg: nodes at ``start + a e_along + c e_cross``
for ``a, c`` multiples of a spacing ``h``.  ``h`` divides the leg length, so
the start and the goal are nodes.  Edges join each node to all *primitive*
offsets ``(i, j)`` with ``max(|i|, |j|) <= radius``.  ``radius = 2`` gives 16
neighbours, ``radius = 3`` (default) 32.  The denser direction set cuts the
lattice's direction-discretisation error.  An edge's time comes from the same
motion model as everything else (:func:`segment_motion`: water-referenced
surge and sway in the vehicle's body frame), evaluated on ``n_sub`` sub-segments.  That is the
uniform-current formula with the local current at each sub-segment's
midpoint, so edge times depend on the direction.

Time in the current:

* steady current and static obstacles: all edge times are computed at once
  (the time does not matter) and ``scipy.sparse.csgraph.dijkstra`` solves the
  graph exactly;
* time-varying current or moving obstacles: a label-setting search with its
  own heap.  Each node is expanded at its earliest arrival time, and the
  current and the obstacles on its outgoing edges are taken *at that
  departure time*, marching along the edge.  The search assumes FIFO
  (departing later never arrives earlier), which holds for slowly varying
  ocean currents.

Edges that touch land or leave the operating area, that cross an obstacle
(static: at any time; moving: when the vehicle would pass), or where the
vehicle cannot hold the track are removed.  Sway and surge excess are kept
but penalised: the edge weight is ``dt (1 + 10 excess / limit)``.  Yaw rate
depends on consecutive edges, so the graph ignores it.  The final path's
kinematics are checked like every planner's (:func:`evaluate_path`).  The
returned time is the motion model re-integrated along the lattice polyline.
"""

from __future__ import annotations

import heapq
import logging
import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from uuvplan.env.currents import UniformCurrent
from uuvplan.env.obstacles import StaticCircles, swept_clearance
from uuvplan.errors import InfeasibleProblemError

from ._kernels import SPEED_FLOOR_FRACTION
from ._lattice_kernels import edge_costs_kernel, edge_pieces_kernel
from .evaluate import evaluate_path, resample
from .kinematics import frame_of, is_steady, segment_motion
from .maneuvers import round_corners, turn_in, turn_radius
from .problem import LegProblem
from .result import PathResult

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

#: Default node budget of the lattice.
MAX_NODES = 20000
#: Largest number of lattice nodes on either side of the leg and beyond its ends.
MAX_SIDE = 150


@dataclass(frozen=True)
class GraphParams:
    """Settings of the lattice planner.

    Parameters
    ----------
    spacing : float or None
        Lattice spacing ``h`` [m]; None: ``clip(D / 120, 10, 60)``, coarsened if the
        lattice would have more than ``MAX_NODES`` nodes.
    radius : int
        Neighbour radius (2: 16-connected, 3: 32-connected).
    half_width : float or None
        Lattice half width across the leg [m]; None: ``0.5 D + 200``.
    along_margin : float or None
        Lattice extension before the start and after the goal [m]; None:
        ``0.15 D + 100``.
    n_sub : int
        Sub-segments per edge for the current.
    final_spacing : float
        The lattice route is resampled to segments of at most this length [m]
        before it is evaluated (and flown): its corners are judged against the
        yaw-rate limit at the resolution of every other plan.
    hard_limits : bool
        Remove edges that break the sway or surge limit instead of penalising
        them: the reference then only returns paths within the limits (turns
        at the lattice vertices aside, which the final evaluation checks).
    smooth : bool
        Make the route flyable at its corners: enter it on an arc from the
        flown heading (``LegProblem.entry``) and round every lattice corner
        with a circular fillet whose radius turns the fastest ground speed at
        half the yaw-rate limit (:mod:`uuvplan.path.maneuvers`).  The smoothed
        route is kept only when it is no worse (collision-free first, then
        within the limits) than the raw lattice route.  ``False``: the lattice
        optimum as it is (a time reference, and the mission's internal
        fallbacks and DE seeds).
    """

    spacing: float | None = None
    radius: int = 3
    half_width: float | None = None
    along_margin: float | None = None
    n_sub: int = 4
    final_spacing: float = 10.0
    hard_limits: bool = False
    smooth: bool = True


def neighbour_offsets(radius: int) -> list[tuple[int, int]]:
    """Primitive lattice offsets with ``max(|i|, |j|) <= radius`` (16 for 2, 32 for 3)."""
    out = []
    for i in range(-radius, radius + 1):
        for j in range(-radius, radius + 1):
            if (i or j) and math.gcd(abs(i), abs(j)) == 1:
                out.append((i, j))
    return out


def _static_obstacles(problem: LegProblem) -> bool:
    return problem.obstacles.count == 0 or isinstance(problem.obstacles, StaticCircles) or bool(
        getattr(problem.obstacles, "static", False)
    )


class _Lattice:
    def __init__(self, problem: LegProblem, params: GraphParams, widen: float) -> None:
        d = problem.distance if problem.distance > 0 else 1.0
        w = (params.half_width if params.half_width is not None else 0.5 * d + 200.0) * widen
        m = (params.along_margin if params.along_margin is not None else 0.15 * d + 100.0) * widen
        if params.spacing is not None:
            h0 = float(params.spacing)
        else:
            # D / 120, but at most MAX_NODES nodes (the lattice time grows with its size).
            h0 = max(float(np.clip(d / 120.0, 10.0, 60.0)), math.sqrt(2 * w * (d + 2 * m) / MAX_NODES))
        self.na_leg = max(1, math.ceil(d / h0))
        self.h = d / self.na_leg
        # A very short leg has a tiny spacing: bound the lattice's width in nodes, not metres.
        self.kc = min(max(1, math.ceil(w / self.h)), MAX_SIDE)
        self.ka = min(max(0, math.ceil(m / self.h)), MAX_SIDE)
        self.na = self.na_leg + 2 * self.ka + 1
        self.nc = 2 * self.kc + 1
        s, g = problem.start, problem.goal
        dxy = g[:2] - s[:2]
        self.ea = dxy / np.hypot(*dxy) if np.hypot(*dxy) > 0 else np.array([1.0, 0.0])
        self.ec = np.array([-self.ea[1], self.ea[0]])
        ia, ic = np.meshgrid(np.arange(self.na), np.arange(self.nc), indexing="ij")
        a = (ia - self.ka) * self.h
        c = (ic - self.kc) * self.h
        self.x = s[0] + a * self.ea[0] + c * self.ec[0]
        self.y = s[1] + a * self.ea[1] + c * self.ec[1]
        frac = np.clip(a / d, 0.0, 1.0)
        self.z = s[2] + frac * (g[2] - s[2])
        xmin, ymin, xmax, ymax = problem.area()
        ok = (self.x >= xmin) & (self.x <= xmax) & (self.y >= ymin) & (self.y <= ymax)
        if problem.land is not None:
            ok &= problem.land.is_water(self.x, self.y)
        self.ok = ok
        self.start = self.node(self.ka, self.kc)
        self.goal = self.node(self.ka + self.na_leg, self.kc)
        # Distance [m] from each node to the nearest land cell: edges shorter than that
        # are clear without a cell-by-cell test.
        if problem.land is not None:
            cell = problem.land.cell_size
            dist = problem.land.distance_to_land()  # computed once per mask
            row, col, inside = problem.land.cell_index(self.x, self.y)
            self.land_dist = np.where(inside, dist[row, col], 0.0) - math.hypot(*cell)
        else:
            self.land_dist = np.full(self.x.shape, np.inf)

    def node(self, ia: int, ic: int) -> int:
        return ia * self.nc + ic

    def xyz(self, flat: NDArray[np.intp]) -> FloatArray:
        return np.column_stack([self.x.ravel()[flat], self.y.ravel()[flat], self.z.ravel()[flat]])


def _edge_geometry(lat: _Lattice, src: NDArray[np.intp], dst: NDArray[np.intp], n_sub: int) -> FloatArray:
    p = lat.xyz(src)
    q = lat.xyz(dst)
    f = np.linspace(0.0, 1.0, n_sub + 1)
    return p[:, None, :] + f[None, :, None] * (q - p)[:, None, :]


def _edge_weights(
    problem: LegProblem, lat: _Lattice, src: NDArray[np.intp], dst: NDArray[np.intp], t_dep: FloatArray | float,
    n_sub: int, hard_limits: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """(weight, duration) of edges; weight = inf for removed edges."""
    pts = _edge_geometry(lat, src, dst, n_sub)
    lim = problem.limits
    if np.isscalar(t_dep) and is_steady(problem.current) and 1 <= n_sub <= 7:
        # A steady field (the frozen leg of the static solver): segment_motion's one pass,
        # formed in two compiled loops around one call of the current, the same numbers.
        w, dur, bad, times = _steady_edge_costs(problem, pts, float(t_dep), hard_limits)  # type: ignore[arg-type]
    else:
        if np.isscalar(t_dep):
            m = segment_motion(pts, float(t_dep), problem.speed, problem.current, problem.limits,  # type: ignore[arg-type]
                               angles=False)
        else:
            # Per-edge departure times: shift a march started at 0 (time enters via the current).
            m = _motion_from(problem, pts, np.asarray(t_dep, dtype=float))
        times = m.times
        dur = m.dt.sum(axis=-1)
        w = dur.copy()
        bad = np.asarray(~m.feasible.all(axis=-1), dtype=np.bool_)
        if lim is not None:
            ex = np.maximum(np.abs(m.sway) - lim.sway_max, 0.0) / lim.sway_max
            ex += np.maximum(m.surge - lim.surge_max - 1e-9, 0.0) / lim.surge_max
            w = w + 10.0 * (ex * m.dt).sum(axis=-1)
            if hard_limits:
                bad |= (ex > 0).any(axis=-1)
    # Land / area.
    length = np.linalg.norm(pts[:, -1, :2] - pts[:, 0, :2], axis=1)
    near = lat.land_dist.ravel()[src] <= length
    xmin, ymin, xmax, ymax = problem.area()
    if problem.land is not None and near.any():
        clear = problem.land.segment_is_clear(pts[near, 0, :2], pts[near, -1, :2])
        blocked = np.zeros(len(src), dtype=bool)
        blocked[np.flatnonzero(near)[~clear]] = True
        bad |= blocked
    ex_pts = pts[..., 0], pts[..., 1]
    bad |= ((ex_pts[0] < xmin) | (ex_pts[0] > xmax) | (ex_pts[1] < ymin) | (ex_pts[1] > ymax)).any(axis=1)
    if problem.obstacles.count:
        # Densify each edge to a quarter of the smallest radius for the obstacle test.
        _, _, r = problem.obstacles.circles(np.array([problem.t0]))
        step = max(float(np.min(r)) / 4.0, 1.0)
        k = max(2, math.ceil(float(length.max()) / step) + 1)
        near_obs = _may_touch_static(problem.obstacles, pts, length)
        f = np.linspace(0.0, 1.0, k)
        e0, e1, t_e = pts[near_obs, 0], pts[near_obs, -1], times[near_obs]
        px = e0[:, 0, None] + f * (e1[:, 0] - e0[:, 0])[:, None]
        py = e0[:, 1, None] + f * (e1[:, 1] - e0[:, 1])[:, None]
        pt = t_e[:, 0, None] + f * (t_e[:, -1] - t_e[:, 0])[:, None]
        hit = np.zeros(len(src), dtype=bool)
        hit[near_obs] = (problem.obstacles.clearance(pt, px, py) < 0).any(axis=1)
        bad |= hit
    w[bad] = np.inf
    return w, dur


def _steady_edge_costs(problem: LegProblem, pts: FloatArray, t0: float, hard_limits: bool
                       ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], FloatArray]:
    """(weight, duration, refused, sample times) of the edges ``pts (n, n_sub + 1, 3)`` in a
    steady current, leaving at ``t0`` [s]: :func:`_edge_weights`' motion part, compiled."""
    n, m = pts.shape[0], pts.shape[1] - 1
    pieces = [np.empty((n, m)) for _ in range(6)]
    ds, tx, ty, mid_x, mid_y, t_mid = pieces
    edge_pieces_kernel(np.ascontiguousarray(pts, dtype=float), t0, float(problem.speed), ds, tx, ty, mid_x, mid_y,
                       t_mid)
    cu, cv = problem.current.velocity(t_mid, mid_x, mid_y)
    cu = np.ascontiguousarray(np.broadcast_to(np.asarray(cu, dtype=float), (n, m)))
    cv = np.ascontiguousarray(np.broadcast_to(np.asarray(cv, dtype=float), (n, m)))
    lim = problem.limits
    cap, crab = frame_of(lim)
    weight, duration = np.empty(n), np.empty(n)
    bad = np.empty(n, dtype=np.bool_)
    times = np.empty((n, m + 1))
    edge_costs_kernel(ds, tx, ty, cu, cv, t0, float(problem.speed), cap, crab, SPEED_FLOOR_FRACTION * problem.speed,
                      float(lim.sway_max) if lim is not None else 1.0,
                      float(lim.surge_max) if lim is not None else 1.0, lim is not None, bool(hard_limits),
                      weight, duration, bad, times)
    return weight, duration, bad, times


def _may_touch_static(obstacles: Any, pts: FloatArray, length: FloatArray) -> NDArray[np.bool_]:
    """Edges the obstacle test must sample: all of them, except for fixed circles, where an
    edge whose midpoint is farther from every circle than half its length cannot touch one."""
    if not isinstance(obstacles, StaticCircles):
        return np.ones(len(length), dtype=bool)
    mid = 0.5 * (pts[:, 0, :2] + pts[:, -1, :2])
    gap = obstacles.clearance(0.0, mid[:, 0], mid[:, 1])  # (compiled, no per-circle arrays)
    return np.asarray(gap <= 0.5 * length + 1e-6)


def _motion_from(problem: LegProblem, pts: FloatArray, t_dep: FloatArray):
    """Motion along edges with individual departure times (vectorised fixed point)."""
    d = np.linalg.norm(np.diff(pts, axis=-2), axis=-1)
    cum = np.concatenate([np.zeros((*d.shape[:-1], 1)), np.cumsum(d, axis=-1)], axis=-1)
    guess = t_dep[:, None] + cum / problem.speed
    m = segment_motion(pts, 0.0, problem.speed, problem.current, problem.limits, times=guess, n_pass=1,
                       angles=False)
    for _ in range(2):
        guess = t_dep[:, None] + (m.times - m.times[:, :1])
        m = segment_motion(pts, 0.0, problem.speed, problem.current, problem.limits, times=guess, n_pass=1,
                           angles=False)
    m.times = t_dep[:, None] + (m.times - m.times[:, :1])
    return m


def _solve_static(problem: LegProblem, lat: _Lattice, params: GraphParams) -> list[int] | None:
    n = lat.na * lat.nc
    rows, cols, data = [], [], []
    ia, ic = np.meshgrid(np.arange(lat.na), np.arange(lat.nc), indexing="ij")
    okf = lat.ok.ravel()
    for di, dj in neighbour_offsets(params.radius):
        ja, jc = ia + di, ic + dj
        valid = (ja >= 0) & (ja < lat.na) & (jc >= 0) & (jc < lat.nc)
        src = (ia * lat.nc + ic)[valid]
        dst = (ja * lat.nc + jc)[valid]
        keep = okf[src] & okf[dst]
        src, dst = src[keep], dst[keep]
        if src.size == 0:
            continue
        w, _ = _edge_weights(problem, lat, src, dst, problem.t0, params.n_sub, params.hard_limits)
        fin = np.isfinite(w)
        rows.append(src[fin])
        cols.append(dst[fin])
        data.append(np.maximum(w[fin], 1e-9))
    if not rows:
        return None
    graph = csr_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    dist, pred = dijkstra(graph, directed=True, indices=lat.start, return_predecessors=True)
    if not np.isfinite(dist[lat.goal]):
        return None
    path = [lat.goal]
    while path[-1] != lat.start:
        path.append(int(pred[path[-1]]))
    return path[::-1]


def _min_edge_time(problem: LegProblem, lat: _Lattice) -> float:
    """A lower bound [s] of every lattice edge's weight, or 0 when the current has no speed bound.

    Edges are at least ``h`` long and the ground speed is at most the current's
    bound plus the vehicle's largest through-water speed along the track
    (``min(V, surge_max)``); weights are durations plus penalties.
    """
    bound = problem.current.speed_bound()
    if bound is None or not math.isfinite(bound):
        return 0.0
    cruise = problem.speed
    if problem.limits is not None:
        cruise = min(cruise, problem.limits.surge_max)
    return lat.h / (bound + cruise) * (1.0 - 1e-9)


def _solve_dynamic(problem: LegProblem, lat: _Lattice, params: GraphParams) -> list[int] | None:
    """Label-setting search in time; nodes are settled in buckets of the smallest edge weight.

    Every node whose label is below the smallest label plus the smallest possible
    edge weight (:func:`_min_edge_time`) is final (no other node can still improve
    it), so such a bucket is expanded in one vectorised edge evaluation: the
    labels and the route are those of node-by-node Dijkstra (ties between equal
    labels go to the node settled first, as with a heap).
    """
    offs = np.array(neighbour_offsets(params.radius))
    n = lat.na * lat.nc
    okf = lat.ok.ravel()
    best = np.full(n, np.inf)
    arrive = np.full(n, np.inf)
    pred = np.full(n, -1, dtype=np.intp)
    done = np.zeros(n, dtype=bool)
    best[lat.start] = 0.0
    arrive[lat.start] = problem.t0
    heap = [(0.0, lat.start)]
    delta = _min_edge_time(problem, lat)
    while heap:
        cost_u, u = heapq.heappop(heap)
        if done[u]:
            continue
        batch = [u]
        done[u] = True
        while heap and heap[0][0] < cost_u + delta:
            _, v = heapq.heappop(heap)
            if not done[v]:
                batch.append(v)
                done[v] = True
        if done[lat.goal]:
            break
        nodes = np.asarray(batch, dtype=np.intp)
        ua, uc = np.divmod(nodes, lat.nc)
        ja = ua[:, None] + offs[None, :, 0]
        jc = uc[:, None] + offs[None, :, 1]
        valid = (ja >= 0) & (ja < lat.na) & (jc >= 0) & (jc < lat.nc)
        src = np.broadcast_to(nodes[:, None], ja.shape)[valid]
        dst = (ja * lat.nc + jc)[valid]
        keep = okf[dst] & ~done[dst]
        src, dst = src[keep], dst[keep]
        if dst.size == 0:
            continue
        w, dur = _edge_weights(problem, lat, src, dst, arrive[src], params.n_sub, params.hard_limits)
        new = best[src] + w
        # Per destination the smallest new label; among equal ones the source settled first.
        order = np.lexsort((np.arange(dst.size), new, dst))
        first = np.ones(order.size, dtype=bool)
        first[1:] = dst[order[1:]] != dst[order[:-1]]
        pick = order[first]
        better = pick[new[pick] < best[dst[pick]]]
        for v, c, t, s in zip(dst[better], new[better], arrive[src[better]] + dur[better], src[better],
                              strict=True):
            best[v] = c
            arrive[v] = t
            pred[v] = s
            heapq.heappush(heap, (float(c), int(v)))
    if not np.isfinite(best[lat.goal]):
        return None
    path = [lat.goal]
    while path[-1] != lat.start:
        path.append(int(pred[path[-1]]))
    return path[::-1]


_NO_ROUTE = "graph planner found no water route from start to goal; check land, obstacles and bounds"


class NoLatticeRoute(InfeasibleProblemError):
    """No lattice route joins start and goal.  The message says why: the current (a route
    exists in still water) or the geometry.  It is worked out (one more lattice search) only
    when the message is read: planners that catch the error and go on never pay for it."""

    def __init__(self, problem: LegProblem, params: GraphParams) -> None:
        super().__init__(_NO_ROUTE)
        self._problem, self._params = problem, params
        self._text: str | None = None

    def __str__(self) -> str:
        if self._text is None:
            self._text = _no_route_reason(self._problem, self._params)
        return self._text

    def __reduce__(self) -> tuple[Any, tuple[str]]:  # across processes: the plain error, message read
        return InfeasibleProblemError, (str(self),)


def _no_route_reason(problem: LegProblem, params: GraphParams) -> str:
    """Why the lattice holds no route: water that does not join (the land mask's bodies of
    water, the one notion of connected water), the current (a route exists in still water) or
    the geometry (land, obstacles, bounds, a channel narrower than the lattice)."""
    joined = _one_body(problem)
    if joined is False:
        return ("graph planner found no water route from start to goal: they lie in different bodies of "
                "water (LandMask.water_bodies; no water route exists at all)")
    if not _still(problem.current):
        calm = replace(problem, current=UniformCurrent(0.0, 0.0))
        still = _Lattice(calm, params, 2.0)
        route = _solve_static(calm, still, params) if _static_obstacles(calm) else _solve_dynamic(calm, still, params)
        if route is not None:
            return ("graph planner found no route the vehicle can fly against the current (it beats the "
                    f"vehicle's {problem.speed:g} m/s or its limits on every way to the goal); a route "
                    "exists in still water: plan at another time or choose another goal")
    if joined:
        h = _Lattice(problem, params, 1.0).h
        return (f"{_NO_ROUTE} (start and goal share one body of water: the way may be a channel "
                f"narrower than the lattice spacing h = {h:.1f} m; set a smaller GraphParams.spacing)")
    return _NO_ROUTE


def _one_body(problem: LegProblem) -> bool | None:
    """Whether start and goal lie in one body of water of ``problem.land`` (None: no land, or
    an end on land or outside the area)."""
    land = problem.land
    if land is None:
        return None
    x = np.array([problem.start[0], problem.goal[0]], dtype=float)
    y = np.array([problem.start[1], problem.goal[1]], dtype=float)
    row, col, inside = land.cell_index(x, y)
    labels, _ = land.water_bodies()
    body = np.where(inside, labels[row, col], 0)
    if body[0] == 0 or body[1] == 0:
        return None
    return bool(body[0] == body[1])


def _still(current: Any) -> bool:
    """True for a field known to be zero everywhere (a uniform current of 0 m/s)."""
    return isinstance(current, UniformCurrent) and current.u == 0.0 and current.v == 0.0


def graph_path(problem: LegProblem, params: GraphParams | None = None) -> PathResult:
    """Near time-optimal path on a current-aware lattice (see module docs).

    Raises
    ------
    InfeasibleProblemError
        When no lattice route joins start and goal (even on a twice wider lattice).
    """
    t_start = time.perf_counter()
    params = params or GraphParams()
    steady = is_steady(problem.current) and _static_obstacles(problem)
    nodes: list[int] | None = None
    lat = None
    for widen in (1.0, 2.0):
        lat = _Lattice(problem, params, widen)
        nodes = _solve_static(problem, lat, params) if steady else _solve_dynamic(problem, lat, params)
        if nodes is not None:
            break
        log.info("graph planner: no route on the lattice, widening it")
    if nodes is None or lat is None:
        raise NoLatticeRoute(problem, params)
    pts = lat.xyz(np.asarray(nodes, dtype=np.intp))
    pts[0] = problem.start
    pts[-1] = problem.goal
    mode = "steady csgraph" if steady else "time-dependent heap"
    message = f"{mode}, h={lat.h:.1f} m, {len(neighbour_offsets(params.radius))}-connected"
    smooth = None
    if params.smooth and problem.limits is not None:
        # The lattice's staircase first straightened (its short zigzags leave no room for a
        # fillet of the full radius), then the corners rounded; the unstraightened route too
        # when the straightened one collides or breaks a limit.
        # Each entered the short way round, then (when that runs ashore or into an obstacle) the
        # long way.
        straight = _straightened(problem, pts, lat.h)
        tries = [(straight, False, "straightened, corners rounded"), (pts, False, "corners rounded"),
                 (straight, True, "straightened, entered the long way round, corners rounded")]
        for route, long_way, note in tries:
            cand = evaluate_path(problem, resample(_smoothed(problem, route, long_way), params.final_spacing),
                                 method="graph", wall_time=time.perf_counter() - t_start,
                                 message=f"{message}, {note}")
            if smooth is None or (_rank(cand), cand.time) < (_rank(smooth), smooth.time):
                smooth = cand
            if _rank(smooth) == (False, False):  # collision-free and flyable: nothing else can beat it
                return smooth
    raw = evaluate_path(problem, resample(pts, params.final_spacing), method="graph",
                        wall_time=time.perf_counter() - t_start, message=message)
    return smooth if smooth is not None and _rank(smooth) <= _rank(raw) else raw


def _rank(r: PathResult) -> tuple[bool, bool]:
    """Preference of a route: collision-free (and holdable) first, then within the limits."""
    collides = r.penalties.get("land", 0.0) > 0 or r.penalties.get("obstacle", 0.0) > 0 or not np.isfinite(r.time)
    return bool(collides), not r.feasible


def _straightened(problem: LegProblem, pts: FloatArray, tolerance: float) -> FloatArray:
    """The lattice route with its staircase removed: Douglas-Peucker at ``tolerance`` [m].

    A run of vertices is replaced by its chord when none lies farther than
    ``tolerance`` (the lattice spacing) from it and the chord is clear of land
    and of the obstacles where they are at ``t0``; so the route keeps the
    lattice's choice of side and passage (its current-aware optimum) and loses
    only the zigzag of the lattice directions.  The ends are kept.
    """
    p = np.asarray(pts, dtype=float)
    if len(p) < 3:
        return p.copy()
    land = problem.land
    obstacles = problem.obstacles
    t0 = problem.t0

    def clear(i: int, j: int) -> bool:
        a, b = p[i, :2], p[j, :2]
        if land is not None and not bool(land.segment_is_clear(a, b)):
            return False
        # The obstacles where they are at t0: an instantaneous sweep of the chord.
        return not obstacles.count or float(swept_clearance(obstacles, t0, a[0], a[1], t0, b[0], b[1])) > 0.0

    keep = np.zeros(len(p), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(p) - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        a, d = p[i, :2], p[j, :2] - p[i, :2]
        norm = float(np.hypot(*d))
        q = p[i + 1:j, :2] - a
        dev = np.abs(q[:, 0] * d[1] - q[:, 1] * d[0]) / norm if norm > 0 else np.hypot(q[:, 0], q[:, 1])
        k = i + 1 + int(np.argmax(dev))
        if float(dev.max()) <= tolerance and clear(i, j):
            continue
        keep[k] = True
        stack += [(i, k), (k, j)]
    return p[keep]


def _smoothed(problem: LegProblem, pts: FloatArray, long_way: bool = False) -> FloatArray:
    """The lattice route entered on an arc from the flown heading, its corners rounded."""
    assert problem.limits is not None
    bound = problem.current.speed_bound()
    fastest = min(problem.speed, problem.limits.surge_max) + (1.0 if bound is None else bound)
    radius = turn_radius(problem.limits.yaw_rate_max, fastest)
    heading = None if problem.entry is None else problem.entry.track_heading
    step = 0.5 * GraphParams.final_spacing
    return round_corners(turn_in(problem.start, heading, pts, radius, step, long_way), radius, step)

"""The ``flyable`` leg-time estimate (:mod:`uuvplan.mission.estimates`): the fastest route
over a coarse water graph of segments the vehicle can fly in the current it knows.

The fastest route on a coarse water graph (:data:`FLOW_GRID` spacing, coarser
in an area wider than :data:`FLOW_NODES_PER_SIDE` of them,
the stations joined to it and to each other where the straight segment
is clear) over segments the vehicle can fly in the current it knows at
planning time: holdable, within the sway limit (in the ``track`` frame
a cross current above ``sway_max`` closes a segment), each segment timed
by the inner layer's motion model with the current sampled every
:data:`FLOW_GRID` metres along it.  A strong stream thus lengthens the
legs that must cross it, and closes the stations inside it that cannot
be entered, which the other models miss: their route then sends the
vehicle into legs with no flyable path.  Pairs with no such route keep
their ``land`` estimate times :data:`UNHOLDABLE_FACTOR` (the current
changes; the local planner may still find a way).  Turn-rate limits are
not modelled (a graph route has corners): the learned leg-time factor
covers them as it covers the curvature of every other model.

The graph's nodes are split into two cone states where the current beats the sway limit
(:func:`_cone_states`); the searches stop once the stations are settled (:func:`_search`).
The timed grid is cached per :data:`FLOW_TIME_STEP` of mission time
(:class:`FlyableGraphCache`).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.env.currents import CurrentField
from uuvplan.env.landmask import LandMask
from uuvplan.mission.leg_models import UNHOLDABLE_FACTOR, cruise_speed, land_times

FloatArray = NDArray[np.float64]

#: Grid spacing [m] of the graph of the ``flyable`` estimate: coarser than :data:`~uuvplan.mission.leg_models.WATER_GRID`
#: because its edge weights change with the current, so it is searched afresh at every plan.
FLOW_GRID = 200.0
#: At most this many graph nodes along the area's longer side: a larger area gets a coarser
#: graph (a 70 km side, 1.4 km), so that the estimate's cost does not grow with the area.
FLOW_NODES_PER_SIDE = 50
#: Networks of more stations than this join only nearby stations directly (within
#: :data:`DIRECT_RANGE` graph spacings); the rest go through the graph (at most ~2.7 % longer).
DIRECT_STATIONS = 120
DIRECT_RANGE = 6.0
#: The ``flyable`` estimate freezes the current at the planning time rounded to this [s]
#: (the current's periods are hours: a vortex field's default ``time_scale`` is 2 h).
FLOW_TIME_STEP = 300.0
#: Timed grids, and answers, kept by a :class:`FlyableGraphCache`.
FLOW_CACHE = 4
FLOW_ANSWERS = 64


@dataclass(frozen=True)
class _Edges:
    """Directed edges of the ``flyable`` estimate's graph, timed in a frozen current.

    ``src``, ``dst`` node indices, ``time`` [s] (only edges the vehicle can fly), ``tan``
    their unit directions ``(k, 2)``.
    """

    src: NDArray[np.int64]
    dst: NDArray[np.int64]
    time: FloatArray
    tan: FloatArray


@dataclass(frozen=True)
class _Pieces:
    """The part of :func:`_timed_edges` that does not depend on the current: both directions
    of the undirected edges ``a - b``, cut into pieces of at most one grid spacing.

    Attributes
    ----------
    src, dst : ndarray of int64, shape (k,)
        Node indices of the directed edges.
    tan : ndarray, shape (k, 2)
        Their unit directions.
    edge : ndarray of int64, shape (m,)
        The edge of every piece (nondecreasing).
    mid : ndarray, shape (m // 2, 2)
        The midpoints [m] of the pieces of the first direction (``a -> b``), where the
        current is sampled; the other direction's pieces are the same ones in reverse order.
    sample : ndarray of int64, shape (m,)
        The row of ``mid`` of every piece.
    tangent : ndarray, shape (m, 3)
        The pieces' unit directions, vertical part zero (a column-major view: the motion
        model reads it by columns, which then need no copy).
    step : ndarray, shape (m,)
        The pieces' lengths [m].
    """

    src: NDArray[np.int64]
    dst: NDArray[np.int64]
    tan: FloatArray
    edge: NDArray[np.int64]
    mid: FloatArray
    sample: NDArray[np.int64]
    tangent: FloatArray
    step: FloatArray


def _pieces(coords: FloatArray, a: NDArray[np.int64], b: NDArray[np.int64], resolution: float) -> _Pieces:
    """Cut both directions of the undirected edges ``a - b`` between ``coords`` (n, 2) [m] into
    pieces of at most ``resolution`` [m]."""
    src = np.concatenate([a, b])
    dst = np.concatenate([b, a])
    delta = coords[dst] - coords[src]
    length = np.hypot(delta[:, 0], delta[:, 1])
    # Every edge is cut into pieces of at most one grid spacing, the current sampled at each
    # piece's midpoint: a long direct leg crosses more than one stream.
    pieces = np.maximum(1, np.ceil(length / resolution)).astype(np.int64)
    edge = np.repeat(np.arange(src.size), pieces)
    first = np.cumsum(pieces) - pieces
    k = np.arange(edge.size) - np.repeat(first, pieces)
    # The current is sampled once per place: the midpoints of the a -> b pieces, which the
    # b -> a pieces meet again in reverse order (piece k of P is the other way's P - 1 - k).
    n_fwd = a.size
    m_fwd = int(first[n_fwd]) if n_fwd < src.size else edge.size
    fwd = edge[:m_fwd]
    frac = (k[:m_fwd] + 0.5) / pieces[fwd]
    mid = coords[src][fwd] + frac[:, None] * delta[fwd]
    back = edge[m_fwd:]
    sample = np.concatenate([np.arange(m_fwd, dtype=np.int64),
                             first[back - n_fwd] + pieces[back] - 1 - k[m_fwd:]])
    tan = delta / np.maximum(length, 1e-12)[:, None]
    tangent = np.zeros((3, edge.size))
    tangent[:2] = tan[edge].T
    return _Pieces(src, dst, tan, edge, mid, sample, tangent.T, length[edge] / pieces[edge])


def _time_pieces(pieces: _Pieces, speed: float, current: CurrentField, t: float, limits: Any) -> _Edges:
    """The edges of ``pieces`` the vehicle can fly in ``current`` frozen at ``t`` [s], timed [s]
    at the through-water ``speed`` [m/s] under ``limits``."""
    from uuvplan.path._kernels import SPEED_FLOOR_FRACTION
    from uuvplan.path.kinematics import track_motion

    edge = pieces.edge
    n_edges = pieces.src.size
    cu, cv = current.velocity(float(t), pieces.mid[:, 0], pieces.mid[:, 1])
    half = (pieces.mid.shape[0],)
    cu = np.broadcast_to(np.asarray(cu, dtype=float), half)[pieces.sample]
    cv = np.broadcast_to(np.asarray(cv, dtype=float), half)[pieces.sample]
    ground, _, sway, held = track_motion(pieces.tangent, cu, cv, speed, limits)
    ok = held & (ground > SPEED_FLOOR_FRACTION * speed)
    sway_max = getattr(limits, "sway_max", None)
    if sway_max is not None:
        ok &= np.abs(sway) <= float(sway_max)
    piece_time = pieces.step / np.where(ok, ground, 1.0)
    edge_time = np.bincount(edge, weights=piece_time, minlength=n_edges)
    edge_ok = np.bincount(edge, weights=(~ok).astype(float), minlength=n_edges) == 0
    # np.compress: the same rows as a boolean index, several times faster on a 2-D array.
    return _Edges(pieces.src[edge_ok], pieces.dst[edge_ok], edge_time[edge_ok], np.compress(edge_ok, pieces.tan, axis=0))


def _timed_edges(coords: FloatArray, a: NDArray[np.int64], b: NDArray[np.int64], speed: float,
                 current: CurrentField, t: float, limits: Any, resolution: float) -> _Edges:
    """Both directions of the undirected edges ``a - b``, keeping those the vehicle can fly."""
    return _time_pieces(_pieces(coords, a, b, resolution), speed, current, t, limits)


@dataclass(frozen=True)
class _States:
    """Edges between the cone states of the ``flyable`` estimate's graph (state ``2 v`` heads
    with the current at node ``v``, ``2 v + 1`` against it): ``rows -> cols``, weights [s]."""

    rows: NDArray[np.int64]
    cols: NDArray[np.int64]
    w: FloatArray


def _strong(node_c: FloatArray, limits: Any) -> NDArray[np.bool_]:
    """Nodes where a track-frame vehicle's cross current can exceed its sway limit."""
    sway_max = getattr(limits, "sway_max", None)
    if sway_max is None or getattr(limits, "body_frame", "track") != "track":
        return np.zeros(len(node_c), dtype=bool)
    return np.asarray(np.hypot(node_c[:, 0], node_c[:, 1]) > float(sway_max))


def _cone_states(edges: _Edges, node_c: FloatArray, strong: NDArray[np.bool_], nodes: NDArray[np.int64]
                 ) -> _States:
    """The state edges of ``edges`` (and the free change of cone at the weak ones of ``nodes``).

    A track-frame vehicle in a cross current above its sway limit may head only into two
    cones, along and against the current; turning from one into the other sweeps headings
    it cannot hold.  The graph's corners would hide that, so every node is split in two
    states, the cone the vehicle heads in there, and an edge joins the states its direction
    has at its two ends.  Where the current is within the sway limit any heading is
    holdable: the two states are joined at no cost.
    """
    src, dst, tan = edges.src, edges.dst, edges.tan
    # np.take: the same rows as an integer index, several times faster on a 2-D array.
    against_src = (np.einsum("ij,ij->i", tan, np.take(node_c, src, axis=0)) < 0) & strong[src]
    against_dst = (np.einsum("ij,ij->i", tan, np.take(node_c, dst, axis=0)) < 0) & strong[dst]
    weak = nodes[~strong[nodes]]
    # csgraph drops explicit zeros: a coincident pair (and a free change of cone) gets a
    # tiny positive weight.
    return _States(
        rows=np.concatenate([2 * src + against_src, 2 * weak, 2 * weak + 1]),
        cols=np.concatenate([2 * dst + against_dst, 2 * weak + 1, 2 * weak]),
        w=np.maximum(np.concatenate([edges.time, np.zeros(2 * weak.size)]), 1e-9),
    )


@dataclass(frozen=True)
class _Grid:
    """The grid part of the ``flyable`` estimate's state graph in a frozen current.

    Attributes
    ----------
    coords : ndarray, shape (n, 2)
        The water graph's node coordinates [m].
    node_c : ndarray, shape (n, 2)
        The current at the nodes [m/s].
    indptr, indices, data : ndarray
        The canonical CSR arrays (indices sorted within a row, no duplicates) of the edges
        between the ``2 n`` cone states, weights [s].
    """

    coords: FloatArray
    node_c: FloatArray
    indptr: NDArray[np.integer[Any]]
    indices: NDArray[np.integer[Any]]
    data: FloatArray


def _extra_csr(rows: NDArray[np.int64], cols: NDArray[np.int64], w: FloatArray, size: int
               ) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray]:
    """The edges ``rows -> cols`` (weights ``w`` [s]) as CSR arrays ``(indptr, indices, data)``
    over ``size`` states, a repeated edge summed (as a sparse matrix sums it; with two copies
    the sum is scipy's to the bit, with three or more the order of the additions may differ
    in the last bit; the station links and pairs are not meant to repeat an edge more than
    twice)."""
    order = np.lexsort((cols, rows))
    r, c, x = rows[order], cols[order], w[order]
    first = np.ones(r.size, dtype=bool)
    first[1:] = (r[1:] != r[:-1]) | (c[1:] != c[:-1])
    if not first.all():
        starts = np.flatnonzero(first)
        r, c, x = r[starts], c[starts], np.add.reduceat(x, starts)
    indptr = np.zeros(size + 1, dtype=np.int64)
    np.cumsum(np.bincount(r, minlength=size), out=indptr[1:])
    return indptr, c.astype(np.int64), x


def _search_py(g_indptr: NDArray[np.integer[Any]], g_indices: NDArray[np.integer[Any]], g_data: FloatArray,
               e_indptr: NDArray[np.int64], e_indices: NDArray[np.int64], e_data: FloatArray,
               sources: NDArray[np.int64], targets: NDArray[np.int64], out: FloatArray) -> None:
    """Dijkstra from every one of ``sources`` until all ``targets`` are settled, the times [s]
    into ``out`` ``(len(sources), len(targets))``; compiled by :func:`_search` (see there)."""
    n_grid = g_indptr.size - 1
    size = e_indptr.size - 1
    dist = np.empty(size)
    # A binary heap of states keyed by ``dist``; ``where[v]`` is the state's place in it,
    # -1 before it is reached and -2 once it is settled.
    heap = np.empty(size, dtype=np.int64)
    where = np.empty(size, dtype=np.int64)
    wanted = np.zeros(size, dtype=np.bool_)
    for k in range(targets.size):
        wanted[targets[k]] = True
    n_wanted = 0
    for v in range(size):
        if wanted[v]:
            n_wanted += 1
    for s in range(sources.size):
        dist[:] = np.inf
        where[:] = -1
        left = n_wanted
        dist[sources[s]] = 0.0
        heap[0] = sources[s]
        where[sources[s]] = 0
        n = 1
        while n > 0 and left > 0:
            u = heap[0]
            d = dist[u]
            where[u] = -2
            if wanted[u]:
                left -= 1
            n -= 1
            if n > 0:
                # The last state sinks from the root.
                x = heap[n]
                key = dist[x]
                i = 0
                while True:
                    c = 2 * i + 1
                    if c >= n:
                        break
                    if c + 1 < n and dist[heap[c + 1]] < dist[heap[c]]:
                        c += 1
                    if dist[heap[c]] < key:
                        heap[i] = heap[c]
                        where[heap[i]] = i
                        i = c
                    else:
                        break
                heap[i] = x
                where[x] = i
            for part in range(2):
                if part == 0:
                    if u >= n_grid:
                        continue
                    lo = g_indptr[u]
                    hi = g_indptr[u + 1]
                else:
                    lo = e_indptr[u]
                    hi = e_indptr[u + 1]
                for j in range(lo, hi):
                    if part == 0:
                        v = g_indices[j]
                        nd = d + g_data[j]
                    else:
                        v = e_indices[j]
                        nd = d + e_data[j]
                    at = where[v]
                    if at == -2 or not nd < dist[v]:
                        continue
                    dist[v] = nd
                    # A new or improved state rises from its place (a new one from the end).
                    if at == -1:
                        i = n
                        n += 1
                    else:
                        i = at
                    while i > 0:
                        p = (i - 1) // 2
                        if dist[heap[p]] > nd:
                            heap[i] = heap[p]
                            where[heap[i]] = i
                            i = p
                        else:
                            break
                    heap[i] = v
                    where[v] = i
        for k in range(targets.size):
            out[s, k] = dist[targets[k]] if where[targets[k]] == -2 else np.inf


_SEARCH: list[Any] = []


def _search(grid: _Grid, extra: tuple[NDArray[np.int64], NDArray[np.int64], FloatArray],
            sources: NDArray[np.int64], targets: NDArray[np.int64]) -> FloatArray:
    """Shortest times [s] from ``sources`` to ``targets`` over the grid's state edges and the
    ``extra`` ones together.

    Parameters
    ----------
    grid : _Grid
        The timed grid: its CSR state edges, weights [s] (all positive).
    extra : tuple of ndarray
        ``(indptr, indices, data)`` of the stations' edges over all states (:func:`_extra_csr`),
        weights [s] (all positive); none of them repeats a grid edge.
    sources, targets : ndarray of int64
        State indices.

    Returns
    -------
    ndarray, shape (len(sources), len(targets))
        The shortest times [s], ``inf`` where there is no route.

    Notes
    -----
    Each search stops once every target is settled (a small query's two stations need only
    part of the grid).  The times are those of ``scipy.sparse.csgraph.dijkstra`` on one
    sparse matrix of all the edges, bit for bit: with positive weights (and rounding, which
    is monotone, a sum never below its first term) a settled state's time is the least
    ``t_u + w_uv``, one floating-point sum, over its predecessors' settled times, the same
    least value whatever order the edges are relaxed in, ties are broken in, or the search
    stops in once the state is settled.
    """
    if not _SEARCH:
        import numba

        # Compiled at the first search (and cached on disk): the other models never need it.
        _SEARCH.append(numba.njit(cache=True, nogil=True)(_search_py))
    out = np.empty((sources.size, targets.size))
    _SEARCH[0](grid.indptr, grid.indices, grid.data, *extra, sources.astype(np.int64), targets.astype(np.int64), out)
    return out


class FlyableGraphCache:
    """The grid part of the ``flyable`` estimate (its timed cone-state edges, a sparse
    matrix, and node currents) per evaluation time, so that the many small queries of one
    mission (a route review, the way home) search it without timing its tens of thousands of
    edges again; the grid's edge pieces, which do not depend on the time (a new time bucket
    only samples the current and times them); and the last answers.

    Only the last :data:`FLOW_CACHE` grids and :data:`FLOW_ANSWERS` answers are kept.  The
    concurrent base layer asks from its worker thread while the main thread flies: a lock
    guards the stores (evicting the oldest entry iterates a dict another thread may change).
    """

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._entries: dict[tuple[Any, ...], tuple[Any, CurrentField, _Grid]] = {}
        self._answers: dict[tuple[Any, ...], tuple[Any, CurrentField, FloatArray, NDArray[np.bool_]]] = {}
        self._pieces: dict[tuple[int, float], tuple[Any, _Pieces]] = {}

    def answer(self, key: tuple[Any, ...], land: LandMask, current: CurrentField
               ) -> tuple[FloatArray, NDArray[np.bool_]] | None:
        """Copies of the matrix and its closed pairs stored under ``key`` for this ``land``
        and ``current``, or None."""
        with self._lock:
            hit = self._answers.get(key)
        if hit is None or hit[0] is not land or hit[1] is not current:
            return None
        return hit[2].copy(), hit[3].copy()

    def keep(self, key: tuple[Any, ...], land: LandMask, current: CurrentField, out: FloatArray,
             closed: NDArray[np.bool_]) -> None:
        """Store the matrix ``out`` and its closed pairs under ``key`` (the oldest answer goes
        first)."""
        with self._lock:
            if len(self._answers) >= FLOW_ANSWERS:
                self._answers.pop(next(iter(self._answers)))
            self._answers[key] = (land, current, out.copy(), closed.copy())

    def pieces(self, graph: Any, resolution: float) -> _Pieces:
        """The edge pieces of the water graph ``graph`` (at ``resolution`` [m]): they depend on
        its geometry only, so every timed grid of a mission shares them."""
        key = (id(graph), float(resolution))
        with self._lock:
            hit = self._pieces.get(key)
            # The entry holds its graph, so that its id cannot be reused while it lives.
            if hit is None or hit[0] is not graph:
                base = graph.adjacency.tocoo()
                upper = base.row < base.col
                hit = (graph, _pieces(graph.coords, base.row[upper].astype(np.int64),
                                      base.col[upper].astype(np.int64), resolution))
                if len(self._pieces) >= FLOW_CACHE:
                    self._pieces.pop(next(iter(self._pieces)))
                self._pieces[key] = hit
        return hit[1]

    def grid(self, land: LandMask, speed: float, current: CurrentField, t: float, limits: Any,
             resolution: float) -> _Grid:
        """The timed state graph of the water graph at ``resolution`` [m] at ``t`` [s]."""
        from uuvplan.env.waterways import water_graph

        graph = water_graph(land, resolution)
        key = (id(graph), id(current), float(resolution), float(t), float(speed), repr(limits))
        with self._lock:
            hit = self._entries.get(key)
        # The entry holds its graph and current, so their ids cannot be reused while it lives.
        if hit is not None and hit[0] is graph and hit[1] is current:
            return hit[2]
        # Built outside the lock (tens of thousands of edges timed): a thread asking for another
        # grid meanwhile does not wait for this one.  Two threads building the same grid build
        # the same numbers; the first stored is kept.
        built = (graph, current, self._build_grid(graph, speed, current, t, limits, resolution))
        with self._lock:
            hit = self._entries.get(key)
            if hit is None or hit[0] is not graph or hit[1] is not current:
                if len(self._entries) >= FLOW_CACHE:
                    self._entries.pop(next(iter(self._entries)))
                self._entries[key] = hit = built
        return hit[2]

    def _build_grid(self, graph: Any, speed: float, current: CurrentField, t: float, limits: Any,
                    resolution: float) -> _Grid:
        from scipy.sparse import csr_matrix

        edges = _time_pieces(self.pieces(graph, resolution), speed, current, t, limits)
        node_c = _node_current(current, t, graph.coords)
        states = _cone_states(edges, node_c, _strong(node_c, limits), np.arange(graph.n, dtype=np.int64))
        n_states = 2 * graph.n
        block = csr_matrix((states.w, (states.rows, states.cols)), shape=(n_states, n_states))
        return _Grid(graph.coords, node_c, block.indptr, block.indices, block.data)


def _node_current(current: CurrentField, t: float, xy: FloatArray) -> FloatArray:
    u, v = current.velocity(float(t), xy[:, 0], xy[:, 1])
    shape = (len(xy),)
    return np.column_stack([np.broadcast_to(np.asarray(u, dtype=float), shape),
                            np.broadcast_to(np.asarray(v, dtype=float), shape)])


def _joined(land: LandMask, resolution: float, n_all: int, a: NDArray[np.int64], b: NDArray[np.int64],
            stations: NDArray[np.int64]) -> NDArray[np.bool_]:
    """``(n, n)``: whether two stations are joined by the coarse water graph in still water:
    the grid's own edges (at ``resolution`` [m]) and the links and pairs ``a - b``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from uuvplan.env.waterways import water_graph

    grid = water_graph(land, resolution).adjacency.tocoo()
    rows = np.concatenate([grid.row, a])
    cols = np.concatenate([grid.col, b])
    graph = coo_matrix((np.ones(rows.size), (rows, cols)), shape=(n_all, n_all))
    _, labels = connected_components(graph, directed=False)
    label = labels[stations]
    return np.asarray(label[:, None] == label[None, :])


def flow_resolution(land: LandMask) -> float:
    """The ``flyable`` estimate's graph spacing [m] over ``land``'s area: :data:`FLOW_GRID`, or
    the longer side over :data:`FLOW_NODES_PER_SIDE` when that is coarser."""
    xmin, ymin, xmax, ymax = land.bounds
    return float(max(FLOW_GRID, max(xmax - xmin, ymax - ymin) / FLOW_NODES_PER_SIDE))


def flow_time(t: float) -> float:
    """The time [s] the ``flyable`` estimate freezes the current at: ``t`` rounded to
    :data:`FLOW_TIME_STEP` (the current's periods are hours; the rounding lets the queries
    of one stretch of the mission share one timed graph)."""
    return float(round(float(t) / FLOW_TIME_STEP) * FLOW_TIME_STEP)


def leg_index(legs: Any, n: int) -> NDArray[np.int64]:
    """``legs`` as a ``(k, 2)`` array of position indices ``i, j`` into ``n`` positions; a
    ``ValueError`` names an index outside them (numpy would wrap a negative one)."""
    pick = np.asarray(legs, dtype=np.int64).reshape(-1, 2)
    if pick.size and (int(pick.min()) < 0 or int(pick.max()) >= n):
        raise ValueError(f"legs must index the {n} positions (0..{n - 1}), got {pick.min()}..{pick.max()}")
    return pick


def flyable_times(
    positions: FloatArray,
    speed: float,
    land: LandMask,
    current: CurrentField,
    t: float,
    limits: Any = None,
    resolution: float = FLOW_GRID,
    cache: FlyableGraphCache | None = None,
    closed_out: NDArray[np.bool_] | None = None,
    legs: NDArray[np.integer[Any]] | None = None,
) -> FloatArray:
    """The ``flyable`` estimate [s] (module docstring) in the current frozen at ``t`` [s].

    ``legs`` (``(k, 2)`` position indices ``i, j``), when given, asks for those legs alone:
    the result is then ``(k,)``, the same numbers as the matrix's entries ``[i, j]``, and
    ``closed_out`` (when given) ``(k,)`` too.  Each search then stops once the legs from its
    position are settled (a route review needs each station's next one only).

    ``speed`` is the through-water speed [m/s]; ``limits`` (``VehicleLimits``)
    gives the surge cap, the body frame and ``sway_max`` [m/s] (None: no
    sway limit, only holdability).  The current is evaluated at exactly ``t``
    (callers round it with :func:`flow_time` to share a ``cache``).
    ``closed_out`` (an ``(n, n)`` bool array), when given, is set to the pairs
    the current closes (no flyable route; they get the penalised ``land``
    estimate).
    """
    from uuvplan.env.waterways import water_links

    p = np.asarray(positions, dtype=float)
    n = p.shape[0]
    cruise = cruise_speed(speed, limits)
    if closed_out is not None:
        closed_out[...] = False
    pick = None if legs is None else leg_index(legs, n)
    if n < 2:
        out0 = land_times(p, cruise, land)
        return out0 if pick is None else out0[pick[:, 0], pick[:, 1]]
    # The same query in the same frozen current (a leg's repeated look at its way on to the
    # goal) gets the same answer: the positions are compared exactly.
    key = (p.tobytes(), p.shape, float(t), float(speed), repr(limits), float(resolution),
           None if pick is None else pick.tobytes())
    if cache is not None:
        hit = cache.answer(key, land, current)
        if hit is not None:
            if closed_out is not None:
                closed_out[...] = hit[1]
            return hit[0]
    grid = (cache or FlyableGraphCache()).grid(land, speed, current, t, limits, resolution)
    n_nodes = len(grid.coords)
    coords, a, b = water_links(land, p[:, :2], resolution,
                               pair_range=None if n <= DIRECT_STATIONS else DIRECT_RANGE * resolution)
    extra = _timed_edges(coords, a, b, speed, current, t, limits, resolution)
    node_c = np.vstack([grid.node_c, _node_current(current, t, coords[n_nodes:])])
    stations = n_nodes + np.arange(n)
    linked = _cone_states(extra, node_c, _strong(node_c, limits), stations)
    n_all = len(coords)
    # The vehicle may leave a station in either cone (it can hold there and turn): each
    # station gets a departure state (after the 2 * n_all cone states) joined to both of its
    # cone states, so that only a departure, not a pass through a station, turns for free.
    depart = 2 * n_all + np.arange(n)
    rows = np.concatenate([linked.rows, depart, depart])
    cols = np.concatenate([linked.cols, 2 * stations, 2 * stations + 1])
    w = np.concatenate([linked.w, np.full(2 * n, 1e-9)])
    # The grid's CSR part (built once per timed grid) is searched as it is, the stations'
    # edges beside it: every one of these touches a station, so none repeats a grid edge
    # (a sparse matrix of all the edges would have summed the two).
    extra_csr = _extra_csr(rows, cols, w, 2 * n_all + n)
    if pick is None:
        reach = _search(grid, extra_csr, depart, np.concatenate([2 * stations, 2 * stations + 1]))
        flow = np.minimum(reach[:, :n], reach[:, n:])
        src, dst = np.arange(n)[:, None], np.arange(n)[None, :]
    else:
        flow = np.empty(len(pick))
        for i in np.unique(pick[:, 0]):
            mine = np.flatnonzero(pick[:, 0] == i)
            ends = stations[pick[mine, 1]]
            reach = _search(grid, extra_csr, depart[i:i + 1], np.concatenate([2 * ends, 2 * ends + 1]))
            flow[mine] = np.minimum(reach[0, : mine.size], reach[0, mine.size:])
        src, dst = pick[:, 0], pick[:, 1]
    # The depth change is combined as the ``land`` estimate combines it: scale by the ratio
    # of the 3-D to the horizontal still-water time.
    horizontal = np.maximum(np.hypot(p[src, 0] - p[dst, 0], p[src, 1] - p[dst, 1]), 1e-9)
    depth = np.sqrt(1.0 + ((p[src, 2] - p[dst, 2]) / horizontal) ** 2)
    out = flow * depth
    if pick is None:
        np.fill_diagonal(out, 0.0)
    else:
        out[src == dst] = 0.0
    closed = ~np.isfinite(out)
    by_current = np.zeros(out.shape, dtype=bool)
    if closed.any():
        # The water distances cost a search per new point: only where a pair has no route.
        land_estimate = land_times(p, cruise, land)[src, dst]
        # A pair the coarse graph cannot join even in still water lies beyond a channel
        # narrower than its spacing (the land estimate searches finer graphs there): the
        # current is not what closes it, so it keeps the land estimate unpenalised.
        joined = _joined(land, resolution, len(coords), a, b, stations)[src, dst]
        out[closed] = np.where(joined[closed], land_estimate[closed] * UNHOLDABLE_FACTOR, land_estimate[closed])
        by_current = closed & joined
    if closed_out is not None:
        closed_out[...] = by_current
    if cache is not None:
        cache.keep(key, land, current, out, by_current)
    return out

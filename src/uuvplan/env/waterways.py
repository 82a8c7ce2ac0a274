"""Water-only routing over a :class:`~uuvplan.env.landmask.LandMask`.

The global planner needs leg lengths that go around land, and the local
planner can be seeded with a route around a peninsula.  Both come from a
coarse graph:

* **nodes**: the centres of a regular grid of ``resolution`` [m] spacing
  over the area, kept where the centre is water on the fine mask;
* **edges**: 16-connected (the 8 king moves plus the 8 knight moves, so
  headings are quantised to 16 directions and a graph route is at most ~2.7 %
  longer than the true shortest route in open water), kept only when the
  straight segment is clear on the *fine* mask (an exact raster test), with
  the Euclidean length as weight.

So every graph route is a real water route on the fine mask: the distances
are upper bounds of the true shortest water distance.  The edges pass the
same segment test as every path and flown segment (a corner between two
diagonal land cells is closed), so at the mask's own resolution the graph
joins exactly the water of one :meth:`~uuvplan.env.landmask.LandMask.water_bodies`
body (4-connectivity, the scenario check's notion).  A coarser graph can
miss a channel narrower than its spacing; two points of one body that it
cannot join are therefore searched again on finer graphs (the spacing
halved, down to the mask's cell), so :func:`water_distances` and
:func:`water_path` call water unreachable exactly when the bodies do.  Query points are
joined to the nearest nodes they can see (straight segment clear) and to each
other when the straight segment between them is clear, so in open water the
distance is exactly the straight line.  Points on land are first snapped to
the nearest water cell.  Shortest paths use
:func:`scipy.sparse.csgraph.dijkstra`.  Graphs are cached on the mask per
resolution (the last :data:`MAX_GRAPHS`).

**Distance cache.**  The land does not move, so :func:`water_distances` keeps,
per graph, each query point's links to the graph, its distance field (one
Dijkstra from the point to every node) and the clearance of point pairs, keyed
by the point's exact (snapped) coordinates.  The distance of a blocked pair
``(p, q)`` is then ``min_b F_p(b) + |b q|`` over the nodes ``b`` linked to
``q``, and routes through other query points are recovered by a min-plus
closure over the points; this is the same shortest route as one Dijkstra per
point over the graph with every query point added (the uncached reference,
``cache=False`` or ``UUVPLAN_WATER_CACHE=0``), so the two agree to within a
relative ``1e-9`` (only the floating-point summation order differs; observed
below ``1e-15``).  A point that moves, even slightly, is a new point (its
links and field are computed afresh): no approximation is made for drift.
The field of a pair is always taken from its lexicographically smaller
point, so results do not depend on what the cache holds, and repeated
missions in one process give the same numbers as a fresh process.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections import OrderedDict
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.errors import InfeasibleProblemError

if TYPE_CHECKING:
    from uuvplan.env.landmask import LandMask

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

#: Half of the 16-neighbourhood as (d_row, d_col); the other half is symmetric.
_OFFSETS = ((0, 1), (1, 0), (1, 1), (1, -1), (1, 2), (2, 1), (1, -2), (2, -1))
#: Candidate nodes tried when joining a query point to the graph (then a wider search).
_K_NEAR = (8, 64)
#: Weight [m] of a zero-length link (sparse sums drop explicit zeros).
_TINY = 1e-9
#: Environment variable that turns the distance cache off (``0``), for benchmarks.
CACHE_ENV = "UUVPLAN_WATER_CACHE"
#: Water graphs kept per mask (least recently used resolution dropped first).
MAX_GRAPHS = 8
#: Memory [bytes] for cached per-point distance fields, per graph.
_FIELD_BYTES = 64 * 2**20
#: Cached point links and whole answers per graph; answers kept only for calls of
#: at most this many points.
_LINK_ENTRIES = 4096
_PAIR_ENTRIES = 1 << 16
_RESULT_ENTRIES = 64
_RESULT_POINTS = 64
#: Calls with more points go uncached: the closure over the points costs O(n^3),
#: about what n Dijkstra runs cost at this size.
_CACHED_POINTS = 400
#: Dijkstra sources per sparse matrix (bounds the (k, n) distance block in memory).
_SOURCE_BATCH = 64

_GRAPH_LOCK = threading.Lock()
_STATS_LOCK = threading.Lock()
_STATS: dict[str, float] = {
    "calls": 0, "seconds": 0.0, "sources": 0, "field_hits": 0, "result_hits": 0,
}


class _Graph:
    """Coarse water graph: node coordinates, symmetric CSR adjacency, KD-tree."""

    def __init__(self, coords: FloatArray, adjacency: Any) -> None:
        from scipy.spatial import cKDTree

        self.coords = coords
        self.adjacency = adjacency
        self.tree = cKDTree(coords) if len(coords) else None
        self.distance_cache: _DistanceCache | None = None

    @property
    def n(self) -> int:
        return len(self.coords)


def _build_graph(mask: LandMask, resolution: float) -> _Graph:
    from scipy.sparse import coo_matrix

    xmin, ymin, xmax, ymax = mask.bounds
    nxn = max(1, round((xmax - xmin) / resolution))
    nyn = max(1, round((ymax - ymin) / resolution))
    sx = (xmax - xmin) / nxn
    sy = (ymax - ymin) / nyn
    gx, gy = np.meshgrid(xmin + (np.arange(nxn) + 0.5) * sx, ymin + (np.arange(nyn) + 0.5) * sy)
    valid = mask.is_water(gx, gy)
    ids = np.full(valid.shape, -1, dtype=np.int64)
    ids[valid] = np.arange(int(valid.sum()))
    coords = np.column_stack([gx[valid], gy[valid]])
    rows: list[NDArray[np.int64]] = []
    cols: list[NDArray[np.int64]] = []
    for dr, dc in _OFFSETS:
        r0 = slice(0, nyn - dr)
        r1 = slice(dr, nyn)
        c0 = slice(max(0, -dc), nxn - max(0, dc))
        c1 = slice(max(0, dc), nxn - max(0, -dc))
        a = ids[r0, c0].ravel()
        b = ids[r1, c1].ravel()
        keep = (a >= 0) & (b >= 0)
        rows.append(a[keep])
        cols.append(b[keep])
    ea = np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64)
    eb = np.concatenate(cols) if cols else np.zeros(0, dtype=np.int64)
    pa = coords[ea]
    pb = coords[eb]
    clear = ~mask._segments_touch_land(pa[:, 0], pa[:, 1], pb[:, 0], pb[:, 1])
    ea, eb = ea[clear], eb[clear]
    w = np.hypot(*(coords[ea] - coords[eb]).T)
    n = len(coords)
    adjacency = coo_matrix(
        (np.concatenate([w, w]), (np.concatenate([ea, eb]), np.concatenate([eb, ea]))),
        shape=(n, n),
    ).tocsr()
    log.debug("water graph at %.0f m: %d nodes, %d edges", resolution, n, ea.size)
    return _Graph(coords, adjacency)


def _graphs(mask: LandMask) -> OrderedDict[float, _Graph]:
    graphs = mask._cache.get("graphs")
    if graphs is None:
        graphs = mask._cache.setdefault("graphs", OrderedDict())
    return graphs


def water_graph(mask: LandMask, resolution: float = 100.0) -> _Graph:
    """The cached coarse water graph of ``mask`` at ``resolution`` [m].

    The last :data:`MAX_GRAPHS` resolutions used are kept (callers that vary the
    resolution per leg would otherwise grow the mask's cache without bound).
    """
    resolution = float(resolution)
    if not (np.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution must be a positive number of metres, got {resolution}")
    graphs = _graphs(mask)
    with _GRAPH_LOCK:
        graph = graphs.get(resolution)
        if graph is not None:
            graphs.move_to_end(resolution)
            return graph
    graph = _build_graph(mask, resolution)
    with _GRAPH_LOCK:
        graph = graphs.setdefault(resolution, graph)
        graphs.move_to_end(resolution)
        while len(graphs) > MAX_GRAPHS:
            graphs.popitem(last=False)
    return graph


def _links(mask: LandMask, graph: _Graph, pts: FloatArray) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray]:
    """Edges joining query points to the graph: ``(point index, node index, length [m])``.

    Each point is joined to every node it sees among its 8 nearest, else among
    its 64 nearest, else (with a warning) to its nearest node by a straight
    link.  The result for one point does not depend on the other points.
    """
    n_nodes = graph.n
    m = len(pts)
    rows: list[NDArray[np.int64]] = []
    cols: list[NDArray[np.int64]] = []
    wts: list[FloatArray] = []
    if n_nodes:
        joined = np.zeros(m, dtype=bool)
        for k in _K_NEAR:
            todo = np.flatnonzero(~joined)
            if todo.size == 0:
                break
            kk = min(k, n_nodes)
            dist, idx = graph.tree.query(pts[todo], k=kk)  # type: ignore[union-attr]
            dist = np.asarray(dist).reshape(todo.size, kk)
            idx = np.asarray(idx).reshape(todo.size, kk)
            p = np.repeat(pts[todo], kk, axis=0)
            q = graph.coords[idx.ravel()]
            vis = ~mask._segments_touch_land(p[:, 0], p[:, 1], q[:, 0], q[:, 1])
            vis = vis.reshape(todo.size, kk)
            pi, ci = np.nonzero(vis)
            rows.append(todo[pi])
            cols.append(idx[pi, ci])
            wts.append(dist[pi, ci])
            joined[todo[vis.any(axis=1)]] = True
            if kk == n_nodes:
                break
        for i in np.flatnonzero(~joined):
            # No node in sight (a point deep in a narrow inlet): join the nearest node
            # with its straight-line distance, an approximation worth a warning.
            d, j = graph.tree.query(pts[i])  # type: ignore[union-attr]
            log.warning(
                "point (%.0f, %.0f) m sees no water-graph node; using a straight-line link",
                pts[i, 0],
                pts[i, 1],
            )
            rows.append(np.array([i]))
            cols.append(np.array([int(j)]))
            wts.append(np.array([float(d)]))
    r = np.concatenate(rows).astype(np.int64) if rows else np.zeros(0, dtype=np.int64)
    c = np.concatenate(cols).astype(np.int64) if cols else np.zeros(0, dtype=np.int64)
    # A point exactly on a node gets a tiny positive weight: a sparse sum drops explicit zeros.
    w = np.maximum(np.concatenate(wts), _TINY) if wts else np.zeros(0)
    return r, c, w


def water_links(mask: LandMask, points_xy: ArrayLike, resolution: float = 100.0, *,
                pair_range: float | None = None
                ) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64]]:
    """How query points join the water graph at ``resolution`` [m], as undirected edges.

    Returns ``(coords, a, b)``: node coordinates ``(graph.n + m, 2)`` [m] (the
    graph's nodes, then the query points, snapped off land as
    :func:`water_distances` does) and the edges ``a[k] - b[k]``: each point's
    links to the graph nodes it sees and the clear point-to-point pairs (only
    those at most ``pair_range`` [m] apart when it is given: a large network's
    far pairs go through the graph), every one a straight segment clear on the
    fine mask.  The graph's own edges are ``water_graph(mask, resolution).adjacency``.
    Callers that weight edges by something other than length (the current-aware
    leg-time estimate) build their own directed graph from these.
    """
    pts = _as_points(points_xy)
    sx, sy = mask.nearest_water(pts[:, 0], pts[:, 1])
    pts = np.column_stack([sx, sy])
    graph = water_graph(mask, resolution)
    m = len(pts)
    # A point's links and a pair's clearance depend on those points only: the distance
    # cache's entries (keyed by the exact coordinates) serve here too.
    cache = _distance_cache(graph)
    keys = [pts[i].tobytes() for i in range(m)]
    links = _point_links(mask, graph, cache, pts, keys) if graph.n and m else []
    empty = np.zeros(0, dtype=np.int64)
    lr = np.concatenate([empty] + [np.full(c.size, i, dtype=np.int64) for i, (c, _) in enumerate(links)])
    lc = np.concatenate([empty] + [c.astype(np.int64) for c, _ in links])
    iu, ju = np.triu_indices(m, k=1)
    if pair_range is not None and iu.size:
        near = np.hypot(*(pts[iu] - pts[ju]).T) <= pair_range
        iu, ju = iu[near], ju[near]
    if iu.size:
        clear = _pairs_clear(mask, cache, pts, keys, iu, ju)
        iu, ju = iu[clear], ju[clear]
    a = np.concatenate([graph.n + lr, graph.n + iu]).astype(np.int64)
    b = np.concatenate([lc, graph.n + ju]).astype(np.int64)
    return np.vstack([graph.coords, pts]), a, b


def _augmented(mask: LandMask, graph: _Graph, pts: FloatArray) -> Any:
    """Graph plus one node per query point (indices ``graph.n + i``)."""
    from scipy.sparse import coo_matrix

    n_nodes = graph.n
    m = len(pts)
    lr, lc, lw = _links(mask, graph, pts)
    rows = [n_nodes + lr]
    cols = [lc]
    wts = [lw]
    # Direct links between query points whose straight segment is clear.
    iu, ju = np.triu_indices(m, k=1)
    if iu.size:
        clear = ~mask._segments_touch_land(pts[iu, 0], pts[iu, 1], pts[ju, 0], pts[ju, 1])
        iu, ju = iu[clear], ju[clear]
        rows.append(n_nodes + iu)
        cols.append(n_nodes + ju)
        # Coincident points get a tiny positive weight: csgraph drops explicit zeros.
        wts.append(np.maximum(np.hypot(*(pts[iu] - pts[ju]).T), _TINY))
    total = n_nodes + m
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    w = np.concatenate(wts)
    extra = coo_matrix(
        (np.concatenate([w, w]), (np.concatenate([r, c]), np.concatenate([c, r]))),
        shape=(total, total),
    )
    base = graph.adjacency.tocoo()
    base = coo_matrix((base.data, (base.row, base.col)), shape=(total, total))
    return (base + extra).tocsr()


def _as_points(points_xy: ArrayLike) -> FloatArray:
    pts = np.asarray(points_xy, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (n, 2) of [x, y] metres, got {pts.shape}")
    if not np.isfinite(pts).all():
        raise ValueError("points must be finite")
    return pts


def _cache_enabled(cache: bool | None) -> bool:
    if cache is not None:
        return bool(cache)
    return os.environ.get(CACHE_ENV, "1").strip().lower() not in ("0", "false", "no", "off")


def water_distances(
    mask: LandMask, points_xy: ArrayLike, resolution: float = 100.0, cache: bool | None = None
) -> FloatArray:
    """Shortest water-only distances [m] between points, shape ``(n, n)``.

    Parameters
    ----------
    mask : LandMask
        The fine land mask (every route is clear on it).
    points_xy : array_like, shape (n, 2)
        Points ``[x, y]`` [m]; points on land are snapped to the nearest water.
    resolution : float
        Spacing of the coarse graph [m].
    cache : bool or None
        Reuse per-point distance fields kept on ``mask`` (see the module
        docstring); None: on unless the environment variable
        ``UUVPLAN_WATER_CACHE`` is ``0``.  Calls of more than 400 points
        always go uncached.  Both ways give the same distances
        to within a relative ``1e-9`` (floating-point summation order).

    Returns
    -------
    ndarray, shape (n, n)
        Symmetric, zero diagonal; the straight-line distance where the straight
        segment is clear, else the graph route length; ``inf`` if unreachable.
    """
    t0 = time.perf_counter()
    pts = _as_points(points_xy)
    n = len(pts)
    if n == 0:
        return np.zeros((0, 0))
    sx, sy = mask.nearest_water(pts[:, 0], pts[:, 1])
    pts = np.column_stack([sx, sy])
    if mask.open_sea:
        # No land: every segment inside the (convex) area is clear, so every distance is the
        # straight one -- what the graph search would return, without building the graph.
        _, _, inside = mask.cell_index(pts[:, 0], pts[:, 1])
        if inside.all():
            out = _straight_distances(pts)
            _count(calls=1, seconds=time.perf_counter() - t0)
            return out
    graph = water_graph(mask, resolution)
    if _cache_enabled(cache) and n <= _CACHED_POINTS:
        out = _cached_distances(mask, graph, pts)
    else:
        out = _uncached_distances(mask, graph, pts)
    out = _through_narrows(mask, pts, out, float(resolution))
    _count(calls=1, seconds=time.perf_counter() - t0)
    return out


def _same_body(mask: LandMask, pts: FloatArray) -> NDArray[np.bool_]:
    """``(n, n)``: whether two (snapped, in-water) points lie in one body of water."""
    labels, _ = mask.water_bodies()
    row, col, inside = mask.cell_index(pts[:, 0], pts[:, 1])
    body = np.where(inside, labels[row, col], 0)
    return (body[:, None] == body[None, :]) & (body[:, None] > 0)


def _finer(mask: LandMask, resolution: float) -> float | None:
    """The next finer graph spacing [m] (half, at least the mask's cell), or None at the cell."""
    cell = float(max(mask.cell_size))
    return None if resolution <= cell * (1.0 + 1e-9) else max(0.5 * resolution, cell)


def _through_narrows(mask: LandMask, pts: FloatArray, out: FloatArray, resolution: float) -> FloatArray:
    """``out`` with the pairs of one body of water that the graph could not join (a channel
    narrower than its spacing) searched again on finer graphs (module notes)."""
    gap = ~np.isfinite(out)
    if not gap.any():
        return out
    gap &= _same_body(mask, pts)
    if not gap.any():
        return out
    out = out.copy()  # the array may be held by the distance cache
    res = _finer(mask, resolution)
    while gap.any() and res is not None:
        idx = np.flatnonzero(gap.any(axis=1))
        log.info("water graph at %.0f m joins no route between %d point(s) in one body of water; "
                 "trying %.3g m", resolution, idx.size, res)
        sub = _uncached_distances(mask, water_graph(mask, res), pts[idx])
        block = np.ix_(idx, idx)
        out[block] = np.where(gap[block], sub, out[block])
        gap &= ~np.isfinite(out)
        res = _finer(mask, res)
    return out


def _straight_distances(pts: FloatArray) -> FloatArray:
    """Straight-line distances between all points, as the cached search writes clear pairs."""
    m = len(pts)
    out = np.zeros((m, m))
    iu, ju = np.triu_indices(m, k=1)
    out[iu, ju] = np.maximum(np.hypot(*(pts[iu] - pts[ju]).T), _TINY)
    out[ju, iu] = out[iu, ju]
    return out


def _uncached_distances(mask: LandMask, graph: _Graph, pts: FloatArray) -> FloatArray:
    """One Dijkstra per point over the graph plus every query point (the reference)."""
    from scipy.sparse.csgraph import dijkstra

    n = len(pts)
    adj = _augmented(mask, graph, pts)
    dist = dijkstra(adj, directed=False, indices=graph.n + np.arange(n))
    _count(sources=n)
    out = np.asarray(dist[:, graph.n :], dtype=float)
    out = np.minimum(out, out.T)
    np.fill_diagonal(out, 0.0)
    return out


class _DistanceCache:
    """Exact per-point data of one graph, keyed by the point's exact coordinates.

    ``links``: the point's edges to the graph (:func:`_links`); ``fields``:
    the point's distance [m] to every graph node (one Dijkstra); ``clear``:
    whether the straight segment between two points is clear; ``results``:
    whole answers of recent calls.  All bounded, least recently used first out.
    """

    def __init__(self, n_nodes: int) -> None:
        self.lock = threading.Lock()
        self.links: OrderedDict[bytes, tuple[NDArray[np.int64], FloatArray]] = OrderedDict()
        self.fields: OrderedDict[bytes, FloatArray] = OrderedDict()
        self.results: OrderedDict[bytes, FloatArray] = OrderedDict()
        self.clear: OrderedDict[bytes, bool] = OrderedDict()
        self.max_fields = max(16, _FIELD_BYTES // (8 * max(n_nodes, 1)))

    @staticmethod
    def _put(store: OrderedDict[bytes, Any], key: bytes, value: Any, limit: int) -> None:
        store[key] = value
        store.move_to_end(key)
        while len(store) > limit:
            store.popitem(last=False)

    def get(self, store: OrderedDict[bytes, Any], key: bytes) -> Any:
        with self.lock:
            value = store.get(key)
            if value is not None:
                store.move_to_end(key)
            return value

    def put(self, store: OrderedDict[bytes, Any], key: bytes, value: Any, limit: int) -> None:
        with self.lock:
            self._put(store, key, value, limit)


def _distance_cache(graph: _Graph) -> _DistanceCache:
    # Lives on the graph, so it goes when the graph does (and with the mask).
    c = getattr(graph, "distance_cache", None)
    if c is None:
        c = graph.distance_cache = _DistanceCache(graph.n)
    return c


def _point_links(
    mask: LandMask, graph: _Graph, cache: _DistanceCache, pts: FloatArray, keys: list[bytes]
) -> list[tuple[NDArray[np.int64], FloatArray]]:
    out: list[Any] = [cache.get(cache.links, k) for k in keys]
    todo = [i for i, v in enumerate(out) if v is None]
    if todo:
        r, c, w = _links(mask, graph, pts[todo])
        for j, i in enumerate(todo):
            sel = r == j
            out[i] = (c[sel], w[sel])
            cache.put(cache.links, keys[i], out[i], _LINK_ENTRIES)
    return out


def _point_fields(
    graph: _Graph, cache: _DistanceCache, need: list[int], keys: list[bytes],
    links: dict[int, tuple[NDArray[np.int64], FloatArray]],
) -> dict[int, FloatArray]:
    """Distance [m] from each point ``need[i]`` to every graph node (cached or one Dijkstra)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    fields: dict[int, FloatArray] = {}
    todo: list[int] = []
    for i in need:
        f = cache.get(cache.fields, keys[i])
        if f is None:
            todo.append(i)
        else:
            fields[i] = f
    _count(field_hits=len(need) - len(todo))
    n = graph.n
    adj = graph.adjacency
    for start in range(0, len(todo), _SOURCE_BATCH):
        batch = todo[start : start + _SOURCE_BATCH]
        # The point as a source only: one extra row of out-edges to its links, no
        # in-edges, so no route passes through it (or through another query point).
        sizes = np.array([links[i][0].size for i in batch], dtype=np.int64)
        indptr = np.concatenate([adj.indptr, adj.indptr[-1] + np.cumsum(sizes)])
        indices = np.concatenate([adj.indices, *(links[i][0] for i in batch)])
        data = np.concatenate([adj.data, *(links[i][1] for i in batch)])
        k = len(batch)
        big = csr_matrix((data, indices, indptr), shape=(n + k, n + k))
        dist = dijkstra(big, directed=True, indices=n + np.arange(k))
        _count(sources=k)
        for j, i in enumerate(batch):
            f = np.array(dist[j, :n], dtype=float)
            f.setflags(write=False)
            fields[i] = f
            cache.put(cache.fields, keys[i], f, cache.max_fields)
    return fields


def _pairs_clear(
    mask: LandMask, cache: _DistanceCache, pts: FloatArray, keys: list[bytes],
    iu: NDArray[np.intp], ju: NDArray[np.intp],
) -> NDArray[np.bool_]:
    """Whether the segment between points ``iu[k]`` and ``ju[k]`` is clear (cached per pair)."""
    if iu.size > _PAIR_ENTRIES // 4:  # more pairs than the cache would keep
        return ~mask._segments_touch_land(pts[iu, 0], pts[iu, 1], pts[ju, 0], pts[ju, 1])
    pair_keys = [keys[i] + keys[j] if keys[i] <= keys[j] else keys[j] + keys[i]
                 for i, j in zip(iu.tolist(), ju.tolist(), strict=True)]
    known = [cache.get(cache.clear, k) for k in pair_keys]
    todo = np.array([k for k, v in enumerate(known) if v is None], dtype=np.intp)
    out = np.array([bool(v) for v in known], dtype=bool)
    if todo.size:
        a, b = iu[todo], ju[todo]
        out[todo] = ~mask._segments_touch_land(pts[a, 0], pts[a, 1], pts[b, 0], pts[b, 1])
        with cache.lock:
            for k in todo.tolist():
                cache._put(cache.clear, pair_keys[k], bool(out[k]), _PAIR_ENTRIES)
    return out


def _cached_distances(mask: LandMask, graph: _Graph, pts: FloatArray) -> FloatArray:
    """The same distances as :func:`_uncached_distances`, from cached per-point fields.

    For points ``p, q`` the reference's shortest route either is the straight
    segment (when clear), or runs ``p -> node a -> ... -> node b -> q`` with
    ``a, b`` linked nodes, or passes through other query points; so it is the
    min-plus closure over the query points of the two-point distance
    ``d(p, q) = min_b F_p(b) + |b q|``, ``F_p`` being the Dijkstra distance from
    ``p`` alone to every node.  ``d(p, q)`` is always taken from the field of
    the lexicographically smaller point (x, then y), so the value depends on
    ``p`` and ``q`` only, never on what is in the cache.
    """
    m = len(pts)
    cache = _distance_cache(graph)
    rkey = pts.tobytes()
    hit = cache.get(cache.results, rkey)
    if hit is not None:
        _count(result_hits=1)
        return hit.copy()
    keys = [pts[i].tobytes() for i in range(m)]
    out = np.full((m, m), np.inf)
    iu, ju = np.triu_indices(m, k=1)
    clear = _pairs_clear(mask, cache, pts, keys, iu, ju)
    out[iu[clear], ju[clear]] = np.maximum(np.hypot(*(pts[iu[clear]] - pts[ju[clear]]).T), _TINY)
    blocked = ~clear
    if blocked.any() and graph.n:
        a, b = iu[blocked], ju[blocked]
        a_first = (pts[a, 0] < pts[b, 0]) | ((pts[a, 0] == pts[b, 0]) & (pts[a, 1] <= pts[b, 1]))
        owner = np.where(a_first, a, b)
        other = np.where(a_first, b, a)
        involved = np.unique(np.concatenate([owner, other]))
        sub = _point_links(mask, graph, cache, pts[involved], [keys[i] for i in involved])
        links = dict(zip(involved.tolist(), sub, strict=True))
        # Links as padded (m, width) tables: padding has weight inf.
        width = max(1, max(c.size for c, _ in sub))
        li = np.zeros((m, width), dtype=np.int64)
        lw = np.full((m, width), np.inf)
        for i, (c, w) in links.items():
            li[i, : c.size] = c
            lw[i, : c.size] = w
        fields = _point_fields(graph, cache, np.unique(owner).tolist(), keys, links)
        for o, f in fields.items():
            sel = owner == o
            js = other[sel]
            d = (f[li[js]] + lw[js]).min(axis=1)
            out[np.minimum(o, js), np.maximum(o, js)] = d
    low = np.tril_indices(m, k=-1)
    out[low] = out.T[low]
    np.fill_diagonal(out, 0.0)
    _closure(out, np.unique(np.concatenate([iu[blocked], ju[blocked]])))
    if m <= _RESULT_POINTS:
        cache.put(cache.results, rkey, out.copy(), _RESULT_ENTRIES)
    return out


def _closure(d: FloatArray, rows: NDArray[np.intp]) -> None:
    """Min-plus (Floyd-Warshall) closure of ``d`` in place, updating only ``rows`` x ``rows``.

    Pairs outside ``rows`` x ``rows`` are straight clear segments, already the
    shortest; so the intermediate step ``k`` only needs ``d[rows, k]`` and
    ``d[k, rows]``, which are either final or in the updated block.
    """
    if rows.size < 2:
        return
    block = d[np.ix_(rows, rows)]
    for k in range(d.shape[0]):
        # Column k of the block is up to date when k is in rows; read it from the block.
        pos = np.searchsorted(rows, k)
        if pos < rows.size and rows[pos] == k:
            col = block[:, pos]
            row = block[pos, :]
        else:
            col = d[rows, k]
            row = d[k, rows]
        np.minimum(block, col[:, None] + row[None, :], out=block)
    d[np.ix_(rows, rows)] = block


def distance_stats() -> dict[str, float]:
    """Counters of :func:`water_distances` since the last reset (for benchmarks).

    ``calls``, ``seconds`` (wall time inside), ``sources`` (single-source
    Dijkstra runs), ``field_hits`` (per-point fields reused), ``result_hits``
    (whole answers reused).
    """
    with _STATS_LOCK:
        return dict(_STATS)


def reset_distance_stats() -> None:
    """Zero the counters of :func:`distance_stats`."""
    with _STATS_LOCK:
        for k in _STATS:
            _STATS[k] = 0


def clear_distance_cache(mask: LandMask) -> None:
    """Forget the cached per-point fields and answers of ``mask`` (the graphs stay)."""
    for graph in list(_graphs(mask).values()):
        if getattr(graph, "distance_cache", None) is not None:
            graph.distance_cache = None


def _count(**amounts: float) -> None:
    with _STATS_LOCK:
        for k, v in amounts.items():
            _STATS[k] = _STATS.get(k, 0) + v


def _string_pull(mask: LandMask, poly: FloatArray) -> FloatArray:
    """Greedy shortcutting: from each kept vertex jump to the furthest visible one."""
    keep = [0]
    i = 0
    last = len(poly) - 1
    while i < last:
        cand = np.arange(i + 1, last + 1)
        p = np.broadcast_to(poly[i], (cand.size, 2))
        clear = ~mask._segments_touch_land(p[:, 0], p[:, 1], poly[cand, 0], poly[cand, 1])
        # The next vertex is always visible (graph edges are clear), so a hit exists.
        j = int(cand[np.flatnonzero(clear)[-1]]) if clear.any() else i + 1
        keep.append(j)
        i = j
    return poly[keep]


def water_path(mask: LandMask, p: ArrayLike, q: ArrayLike, resolution: float = 100.0) -> FloatArray:
    """A short water-only polyline from ``p`` to ``q``, shape ``(m, 2)`` [m].

    ``[p, q]`` when the straight segment is clear; otherwise the shortest
    route on the coarse water graph, shortened by string pulling (every
    segment stays clear on the fine mask).  End points on land are snapped to
    the nearest water first (the returned polyline starts and ends at the
    snapped points).  Raises :class:`InfeasibleProblemError` when ``q`` cannot
    be reached from ``p`` by water.
    """
    pts = _as_points(np.vstack([np.asarray(p, dtype=float)[:2], np.asarray(q, dtype=float)[:2]]))
    sx, sy = mask.nearest_water(pts[:, 0], pts[:, 1])
    pts = np.column_stack([sx, sy])
    if mask.segment_is_clear(pts[0], pts[1]):
        return pts
    graph = water_graph(mask, resolution)
    from scipy.sparse.csgraph import dijkstra

    adj = _augmented(mask, graph, pts)
    src, dst = graph.n, graph.n + 1
    dist, pred = dijkstra(adj, directed=False, indices=src, return_predecessors=True)
    if not np.isfinite(dist[dst]):
        finer = _finer(mask, float(resolution))
        if finer is not None and bool(_same_body(mask, pts)[0, 1]):  # a channel narrower than the graph
            return water_path(mask, pts[0], pts[1], finer)
        raise InfeasibleProblemError(
            f"no water route from ({pts[0, 0]:.0f}, {pts[0, 1]:.0f}) m to "
            f"({pts[1, 0]:.0f}, {pts[1, 1]:.0f}) m; move one end point or use a finer resolution"
        )
    chain = [dst]
    while chain[-1] != src:
        chain.append(int(pred[chain[-1]]))
    chain.reverse()
    all_xy = np.vstack([graph.coords, pts])
    return _string_pull(mask, all_xy[chain])

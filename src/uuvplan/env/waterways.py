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
are upper bounds of the true shortest water distance.  Query points are
joined to the nearest nodes they can see (straight segment clear) and to each
other when the straight segment between them is clear, so in open water the
distance is exactly the straight line.  Points on land are first snapped to
the nearest water cell.  Shortest paths use
:func:`scipy.sparse.csgraph.dijkstra`.  Graphs are cached on the mask per
resolution.
"""

from __future__ import annotations

import logging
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


class _Graph:
    """Coarse water graph: node coordinates, symmetric CSR adjacency, KD-tree."""

    def __init__(self, coords: FloatArray, adjacency: Any) -> None:
        from scipy.spatial import cKDTree

        self.coords = coords
        self.adjacency = adjacency
        self.tree = cKDTree(coords) if len(coords) else None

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


def water_graph(mask: LandMask, resolution: float = 100.0) -> _Graph:
    """The cached coarse water graph of ``mask`` at ``resolution`` [m]."""
    resolution = float(resolution)
    if not (np.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution must be a positive number of metres, got {resolution}")
    key = ("graph", resolution)
    if key not in mask._cache:
        mask._cache[key] = _build_graph(mask, resolution)
    return mask._cache[key]


def _augmented(mask: LandMask, graph: _Graph, pts: FloatArray) -> Any:
    """Graph plus one node per query point (indices ``graph.n + i``)."""
    from scipy.sparse import coo_matrix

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
            rows.append(n_nodes + todo[pi])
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
            rows.append(np.array([n_nodes + i]))
            cols.append(np.array([int(j)]))
            wts.append(np.array([float(d)]))
    # Direct links between query points whose straight segment is clear.
    iu, ju = np.triu_indices(m, k=1)
    if iu.size:
        clear = ~mask._segments_touch_land(pts[iu, 0], pts[iu, 1], pts[ju, 0], pts[ju, 1])
        iu, ju = iu[clear], ju[clear]
        rows.append(n_nodes + iu)
        cols.append(n_nodes + ju)
        # Coincident points get a tiny positive weight: csgraph drops explicit zeros.
        wts.append(np.maximum(np.hypot(*(pts[iu] - pts[ju]).T), 1e-9))
    total = n_nodes + m
    r = np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, dtype=np.int64)
    w = np.concatenate(wts) if wts else np.zeros(0)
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


def water_distances(mask: LandMask, points_xy: ArrayLike, resolution: float = 100.0) -> FloatArray:
    """Shortest water-only distances [m] between points, shape ``(n, n)``.

    Parameters
    ----------
    mask : LandMask
        The fine land mask (every route is clear on it).
    points_xy : array_like, shape (n, 2)
        Points ``[x, y]`` [m]; points on land are snapped to the nearest water.
    resolution : float
        Spacing of the coarse graph [m].

    Returns
    -------
    ndarray, shape (n, n)
        Symmetric, zero diagonal; the straight-line distance where the straight
        segment is clear, else the graph route length; ``inf`` if unreachable.
    """
    pts = _as_points(points_xy)
    n = len(pts)
    if n == 0:
        return np.zeros((0, 0))
    sx, sy = mask.nearest_water(pts[:, 0], pts[:, 1])
    pts = np.column_stack([sx, sy])
    graph = water_graph(mask, resolution)
    from scipy.sparse.csgraph import dijkstra

    adj = _augmented(mask, graph, pts)
    dist = dijkstra(adj, directed=False, indices=graph.n + np.arange(n))
    out = np.asarray(dist[:, graph.n :], dtype=float)
    out = np.minimum(out, out.T)
    np.fill_diagonal(out, 0.0)
    return out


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

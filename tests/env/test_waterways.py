"""Cached water-only distances against the uncached computation and independent references."""

from __future__ import annotations

import heapq

import numpy as np
import pytest
from scipy.spatial import cKDTree

from uuvplan.env import coastline, waterways
from uuvplan.env.landmask import LandMask
from uuvplan.mission.estimates import land_times

#: Agreement promised between cached and uncached distances (relative).
RTOL = 1e-9


@pytest.fixture(scope="module", params=["whitsunday", "sibenik"])
def coast_mask(request: pytest.FixtureRequest) -> LandMask:
    return coastline.load_coast(request.param).mask


def water_points(mask: LandMask, rng: np.random.Generator, n: int) -> np.ndarray:
    xmin, ymin, xmax, ymax = mask.bounds
    out: list[np.ndarray] = []
    while len(out) < n:
        p = rng.uniform([xmin, ymin], [xmax, ymax])
        if mask.is_water(p[0], p[1]):
            out.append(p)
    return np.array(out)


def assert_same_distances(a: np.ndarray, b: np.ndarray) -> None:
    assert a.shape == b.shape
    assert np.array_equal(np.isinf(a), np.isinf(b))
    f = np.isfinite(a)
    np.testing.assert_allclose(a[f], b[f], rtol=RTOL, atol=0.0)


def test_cached_equals_uncached_on_shipped_coasts(coast_mask: LandMask) -> None:
    mask = coast_mask
    res = 200.0
    waterways.clear_distance_cache(mask)
    rng = np.random.default_rng(11)
    pts = water_points(mask, rng, 14)
    # One point on land (snapped) and two nearly coincident points.
    land = np.argwhere(~mask.water)[len(np.argwhere(~mask.water)) // 2]
    dx, dy = mask.cell_size
    on_land = [mask.bounds[0] + (land[1] + 0.5) * dx, mask.bounds[1] + (land[0] + 0.5) * dy]
    pts = np.vstack([pts, on_land, pts[0] + [0.3, -0.2]])
    ref = mask.water_distances(pts, res, cache=False)
    cold = mask.water_distances(pts, res, cache=True)
    assert_same_distances(ref, cold)
    # The island forces detours: the cached path must have been exercised.
    straight = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    assert np.any(ref > straight * 1.05)
    # Drift: half the points move a little, the call mixes cached and new points.
    moved = pts.copy()
    moved[::2] += rng.normal(0.0, 40.0, moved[::2].shape)
    moved = np.where(mask.is_water(moved[:, 0], moved[:, 1])[:, None], moved, pts)
    for sub in (moved, moved[[3, 0, 7]], moved[[5, 2]], pts[::-1]):
        assert_same_distances(mask.water_distances(sub, res, cache=False),
                              mask.water_distances(sub, res, cache=True))


def test_result_does_not_depend_on_the_cache_state(coast_mask: LandMask) -> None:
    mask = coast_mask
    rng = np.random.default_rng(5)
    pts = water_points(mask, rng, 10)
    calls = [pts, pts[[1, 4]], pts[[4, 1, 6]], pts[2:9]]
    waterways.clear_distance_cache(mask)
    warm = [mask.water_distances(c, 200.0) for c in calls]
    for c, w in zip(reversed(calls), reversed(warm), strict=True):
        waterways.clear_distance_cache(mask)
        assert np.array_equal(mask.water_distances(c, 200.0), w)


def _reference_by_heapq(mask: LandMask, pts: np.ndarray, res: float) -> np.ndarray:
    """Independent: textbook Dijkstra (heapq) over the graph plus every query point,
    each point joined to the nodes it sees among its 8 nearest (else 64 nearest)
    and to every point it sees, as the module documents."""
    graph = waterways.water_graph(mask, res)
    adj = graph.adjacency
    n, m = graph.n, len(pts)
    nbrs: list[list[tuple[int, float]]] = [
        list(zip(adj.indices[adj.indptr[i]:adj.indptr[i + 1]].tolist(),
                 adj.data[adj.indptr[i]:adj.indptr[i + 1]].tolist(), strict=True))
        for i in range(n)
    ] + [[] for _ in range(m)]
    tree = cKDTree(graph.coords)
    for i, p in enumerate(pts):
        for k in (8, 64):
            d, idx = tree.query(p, k=k)
            vis = mask.segment_is_clear(np.broadcast_to(p, (k, 2)), graph.coords[idx])
            if vis.any():
                break
        for dd, j in zip(d[vis], idx[vis], strict=True):
            nbrs[n + i].append((int(j), float(dd)))
            nbrs[int(j)].append((n + i, float(dd)))
        for j in range(i + 1, m):
            if mask.segment_is_clear(p, pts[j]):
                w = max(float(np.hypot(*(p - pts[j]))), 1e-9)
                nbrs[n + i].append((n + j, w))
                nbrs[n + j].append((n + i, w))
    out = np.full((m, m), np.inf)
    for s in range(m):
        dist = {n + s: 0.0}
        heap = [(0.0, n + s)]
        done: set[int] = set()
        while heap:
            d0, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            for v, w in nbrs[u]:
                if d0 + w < dist.get(v, np.inf):
                    dist[v] = d0 + w
                    heapq.heappush(heap, (d0 + w, v))
        out[s] = [dist.get(n + j, np.inf) for j in range(m)]
    np.fill_diagonal(out, 0.0)
    return out


def test_cached_matches_an_independent_dijkstra_with_routes_through_points() -> None:
    # Islands and a bay on a 4 km square; points chosen so that some routes pass
    # another query point (a headland point between two bays).
    polys = [
        np.array([[1000.0, -10.0], [1200.0, -10.0], [1200.0, 2600.0], [1000.0, 2600.0]]),
        np.array([[2300.0, 1400.0], [4010.0, 1400.0], [4010.0, 1600.0], [2300.0, 1600.0]]),
        np.array([[2200.0, 2800.0], [2900.0, 2800.0], [2900.0, 3300.0], [2200.0, 3300.0]]),
    ]
    mask = LandMask.from_polygons(polys, (0.0, 0.0, 4000.0, 4000.0), (400, 400))
    pts = np.array([[500.0, 500.0], [1100.0, 2700.0], [1600.0, 600.0], [3500.0, 800.0],
                    [3500.0, 2200.0], [2550.0, 3600.0], [2000.0, 2000.0], [600.0, 3800.0]])
    waterways.clear_distance_cache(mask)
    got = mask.water_distances(pts, 250.0)
    assert_same_distances(_reference_by_heapq(mask, pts, 250.0), got)
    # Shortest distances: symmetric, above the straight line, triangle inequality.
    np.testing.assert_array_equal(got, got.T)
    straight = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    assert np.all(got >= straight * (1 - 1e-12))
    assert np.all(got[:, None, :] + got[None, :, :] >= got[:, :, None] * (1 - 1e-12))
    # Around the wall from the south-west to the bay east of it: at least the exact
    # geodesic over the wall's tip, at most the 16-direction quantisation (2.7 %) of it
    # plus the way to graph nodes clear of the tip (two node spacings).
    tip = np.array([1000.0, 2600.0]), np.array([1200.0, 2600.0])
    geodesic = np.hypot(*(pts[0] - tip[0])) + 200.0 + np.hypot(*(tip[1] - pts[2]))
    assert geodesic * 0.999 < got[0, 2] < geodesic * 1.03 + 2 * 250.0


def test_cache_reuses_fields_and_answers() -> None:
    mask = coastline.load_coast("whitsunday").mask
    rng = np.random.default_rng(2)
    pts = water_points(mask, rng, 8)
    waterways.clear_distance_cache(mask)
    waterways.water_graph(mask, 200.0)
    waterways.reset_distance_stats()
    mask.water_distances(pts, 200.0)
    first = waterways.distance_stats()
    assert first["calls"] == 1 and first["result_hits"] == 0
    assert first["sources"] <= len(pts)
    mask.water_distances(pts, 200.0)
    assert waterways.distance_stats()["result_hits"] == 1
    assert waterways.distance_stats()["sources"] == first["sources"]
    # Any subset of known points needs no new Dijkstra.
    mask.water_distances(pts[[6, 1, 3, 0]], 200.0)
    assert waterways.distance_stats()["sources"] == first["sources"]


def test_environment_switch_turns_the_cache_off(monkeypatch: pytest.MonkeyPatch) -> None:
    mask = coastline.load_coast("whitsunday").mask
    pts = water_points(mask, np.random.default_rng(4), 5)
    monkeypatch.setenv(waterways.CACHE_ENV, "0")
    waterways.water_graph(mask, 200.0)
    waterways.reset_distance_stats()
    off = mask.water_distances(pts, 200.0)
    mask.water_distances(pts, 200.0)
    assert waterways.distance_stats()["sources"] == 2 * len(pts)
    assert waterways.distance_stats()["result_hits"] == 0
    monkeypatch.setenv(waterways.CACHE_ENV, "1")
    assert_same_distances(off, mask.water_distances(pts, 200.0))


def test_land_times_with_and_without_cache_agree() -> None:
    mask = coastline.load_coast("sibenik").mask
    rng = np.random.default_rng(8)
    xy = water_points(mask, rng, 9)
    pos = np.column_stack([xy, rng.uniform(0.0, 1000.0, len(xy))])
    waterways.clear_distance_cache(mask)
    with_cache = land_times(pos, 2.0, mask)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(waterways.CACHE_ENV, "0")
        without = land_times(pos, 2.0, mask)
    np.testing.assert_allclose(with_cache, without, rtol=RTOL, atol=0.0)


def test_open_sea_and_no_graph() -> None:
    mask = LandMask.all_water((0.0, 0.0, 1000.0, 1000.0), (50, 50))
    pts = np.random.default_rng(1).uniform(10.0, 990.0, (5, 2))
    d = mask.water_distances(pts, 100.0)
    np.testing.assert_allclose(d, np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)))
    # Two basins with no water link: inf between them, both ways.
    water = np.ones((40, 40), dtype=bool)
    water[:, 20] = False
    split = LandMask(water, (0.0, 0.0, 400.0, 400.0))
    pts = np.array([[50.0, 50.0], [350.0, 350.0], [60.0, 300.0]])
    for cache in (True, False):
        d = split.water_distances(pts, 50.0, cache=cache)
        assert np.isinf(d[0, 1]) and np.isinf(d[1, 2]) and np.isfinite(d[0, 2])


def test_graphs_per_mask_are_bounded() -> None:
    mask = LandMask.all_water((0.0, 0.0, 1000.0, 1000.0), (20, 20))
    first = waterways.water_graph(mask, 100.0)
    for k in range(waterways.MAX_GRAPHS + 2):
        waterways.water_graph(mask, 101.0 + k)
        waterways.water_graph(mask, 100.0)  # used all along: stays
    assert len(mask._cache["graphs"]) == waterways.MAX_GRAPHS
    assert waterways.water_graph(mask, 100.0) is first
    assert 101.0 not in mask._cache["graphs"]


def test_large_calls_go_uncached(monkeypatch: pytest.MonkeyPatch) -> None:
    mask = coastline.load_coast("whitsunday").mask
    pts = water_points(mask, np.random.default_rng(6), 5)
    waterways.water_graph(mask, 200.0)
    monkeypatch.setattr(waterways, "_CACHED_POINTS", 4)
    waterways.reset_distance_stats()
    big = mask.water_distances(pts, 200.0)
    assert waterways.distance_stats()["sources"] == len(pts)
    monkeypatch.setattr(waterways, "_CACHED_POINTS", 400)
    assert_same_distances(big, mask.water_distances(pts, 200.0))

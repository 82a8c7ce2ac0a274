"""The ``flyable`` estimate's faster parts give the plain construction's results bit for bit.

The estimate caches the grid's edge pieces (they do not depend on the time), keeps the grid's
state edges as a CSR matrix per timed grid and searches it with the stations' edges beside it
in its own Dijkstra, which stops once the stations are settled (issue #26).  Each of these is
compared here with the straightforward version: one sparse matrix of all the edges searched
by ``scipy.sparse.csgraph.dijkstra``, a fresh cache per call.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from uuvplan.env.currents import LambOseenVortex, UniformCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.mission import estimates, flyable
from uuvplan.mission.flyable import FlyableGraphCache, flyable_times
from uuvplan.path.kinematics import VehicleLimits

SPEED = 2.0
LIMITS = VehicleLimits(surge_max=SPEED, sway_max=0.5, body_frame="track")
BOUNDS = (-6000.0, -6000.0, 6000.0, 6000.0)
ISLAND = LandMask.from_polygons(
    [np.array([[-500.0, -1500.0], [500.0, -1500.0], [500.0, 1500.0], [-500.0, 1500.0]])],
    BOUNDS, shape=(240, 240))
# A vortex of 1 m/s peak (above the sway limit: both cones matter) in a weak drift.
CURRENT = LambOseenVortex(2500.0, 0.0, 1500.0, 15000.0) + UniformCurrent(0.2, -0.1)
# A uniform cross current above the sway limit: a track-frame vehicle holds only two cones.
STREAM = UniformCurrent(0.8, 0.0)


def _stations(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-5500.0, 5500.0, (8 * n, 2))
    xy = xy[ISLAND.is_water(xy[:, 0], xy[:, 1])][:n]
    return np.column_stack([xy, rng.uniform(0.0, 40.0, len(xy))])


def _scipy_search(grid: flyable._Grid, extra: tuple[np.ndarray, np.ndarray, np.ndarray],
                  sources: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """The plain search: one sparse matrix of all the edges (duplicates summed), scipy."""
    n_grid = grid.indptr.size - 1
    size = extra[0].size - 1
    rows = np.concatenate([np.repeat(np.arange(n_grid), np.diff(grid.indptr)),
                           np.repeat(np.arange(size), np.diff(extra[0]))])
    cols = np.concatenate([grid.indices, extra[1]])
    graph = csr_matrix((np.concatenate([grid.data, extra[2]]), (rows, cols)), shape=(size, size))
    return np.asarray(dijkstra(graph, directed=True, indices=sources)[:, targets])


@pytest.mark.parametrize("current", [CURRENT, STREAM], ids=["vortex", "stream"])
@pytest.mark.parametrize("limits", [LIMITS, VehicleLimits(surge_max=SPEED, sway_max=0.5, body_frame="crab"), None],
                         ids=["track", "crab", "none"])
def test_the_search_and_the_caches_change_no_bit(monkeypatch: pytest.MonkeyPatch, limits: object,
                                                 current: object) -> None:
    cache = FlyableGraphCache()
    queries = [(_stations(n, seed), t) for seed, (n, t) in enumerate(
        [(2, 0.0), (2, 0.0), (5, 0.0), (2, 300.0), (12, 300.0), (3, 1800.0), (2, 0.0)])]
    fast = [flyable_times(p, SPEED, ISLAND, current, t, limits, cache=cache) for p, t in queries]
    monkeypatch.setattr(flyable, "_search", _scipy_search)
    plain = [flyable_times(p, SPEED, ISLAND, current, t, limits) for p, t in queries]
    for f, p in zip(fast, plain, strict=True):
        assert f.shape == p.shape
        assert np.array_equal(f, p)
    if current is STREAM and limits is LIMITS:
        # The stream closes some pairs: the comparison covered the estimate's fallback too.
        land = estimates.land_times(queries[4][0], SPEED, ISLAND)
        assert np.any(np.isclose(fast[4], land * estimates.UNHOLDABLE_FACTOR, rtol=1e-12) & (land > 0))


def test_the_search_equals_scipy_on_random_graphs() -> None:
    rng = np.random.default_rng(7)
    for trial in range(20):
        n_grid, size = 60, 80
        k = 400
        # Grid edges among the first n_grid states, extras touching the others; a few
        # weights tiny (as the free changes of cone) and some states unreachable.
        gr, gc = rng.integers(0, n_grid, k), rng.integers(0, n_grid, k)
        keep = gr != gc
        gw = rng.uniform(1e-9, 50.0, k)[keep] * np.where(rng.random(keep.sum()) < 0.1, 1e-8, 1.0)
        block = csr_matrix((gw, (gr[keep], gc[keep])), shape=(n_grid, n_grid))
        grid = flyable._Grid(np.zeros((n_grid // 2, 2)), np.zeros((n_grid // 2, 2)),
                               block.indptr, block.indices, block.data)
        m = 60
        er = np.concatenate([rng.integers(n_grid, size, m // 2), rng.integers(0, n_grid, m // 2)])
        ec = np.concatenate([rng.integers(0, size, m // 2), rng.integers(n_grid, size, m // 2)])
        ew = rng.uniform(1e-9, 50.0, m)
        extra = flyable._extra_csr(er.astype(np.int64), ec.astype(np.int64), ew, size)
        sources = rng.choice(np.arange(n_grid, size), 3, replace=False).astype(np.int64)
        targets = rng.choice(size, 1 + trial % 7, replace=False).astype(np.int64)
        got = flyable._search(grid, extra, sources, targets)
        assert np.array_equal(got, _scipy_search(grid, extra, sources, targets))


def test_a_repeated_extra_edge_is_summed_as_a_sparse_matrix_sums_it() -> None:
    rows = np.array([3, 1, 3, 0, 3], dtype=np.int64)
    cols = np.array([2, 0, 2, 3, 1], dtype=np.int64)
    w = np.array([1.0, 2.0, 0.5, 4.0, 3.0])
    indptr, indices, data = flyable._extra_csr(rows, cols, w, 5)
    want = csr_matrix((w, (rows, cols)), shape=(5, 5))
    assert np.array_equal(indptr, want.indptr)
    assert np.array_equal(indices, want.indices)
    assert np.array_equal(data, want.data)


@pytest.mark.parametrize("current", [CURRENT, STREAM], ids=["vortex", "stream"])
@pytest.mark.parametrize("limits", [LIMITS, None], ids=["track", "none"])
def test_asking_for_some_legs_gives_the_matrix_entries_bit_for_bit(limits: object, current: object) -> None:
    # A route's legs, pairs both ways, a repeated pair, a leg from a point to itself and the
    # closed legs of the stream: each is the full matrix's entry, and so are the closed flags.
    cache = FlyableGraphCache()
    for seed, n in enumerate((2, 9, 25)):
        p = _stations(n, seed)
        full_closed = np.zeros((len(p), len(p)), dtype=bool)
        full = flyable_times(p, SPEED, ISLAND, current, 600.0, limits=limits, closed_out=full_closed)
        route = np.column_stack([np.arange(len(p) - 1), np.arange(1, len(p))])
        rng = np.random.default_rng(seed)
        others = rng.integers(0, len(p), (6, 2))
        legs = np.vstack([route, route[:, ::-1], others, others[:1], [[0, 0]]])
        for c in (None, cache, cache):  # fresh, then the cache's stored answer
            closed = np.zeros(len(legs), dtype=bool)
            got = flyable_times(p, SPEED, ISLAND, current, 600.0, limits=limits, cache=c, closed_out=closed,
                                legs=legs)
            assert got.tobytes() == full[legs[:, 0], legs[:, 1]].tobytes()
            assert np.array_equal(closed, full_closed[legs[:, 0], legs[:, 1]])
        for model in ("distance", "land"):  # the other models pick the same entries
            matrix = estimates.leg_time_matrix(model, p, SPEED, land=ISLAND, current=current, t=600.0, limits=limits)
            some = estimates.leg_time_matrix(model, p, SPEED, land=ISLAND, current=current, t=600.0, limits=limits,
                                             legs=legs)
            assert some.tobytes() == matrix[legs[:, 0], legs[:, 1]].tobytes()


def test_a_leg_outside_the_positions_is_a_clear_error() -> None:
    p = _stations(4, 0)
    for model in ("flyable", "land"):
        with pytest.raises(ValueError, match="legs must index the 4 positions"):
            estimates.leg_time_matrix(model, p, SPEED, land=ISLAND, current=CURRENT, t=0.0, limits=LIMITS,
                                      legs=np.array([[0, 4]]))
        with pytest.raises(ValueError, match="legs must index"):
            estimates.leg_time_matrix(model, p, SPEED, land=ISLAND, current=CURRENT, t=0.0, limits=LIMITS,
                                      legs=np.array([[-1, 2]]))


@pytest.mark.parametrize("current", [CURRENT, STREAM], ids=["vortex", "stream"])
def test_each_place_is_sampled_once_for_both_directions(current: object) -> None:
    # The current is sampled at the a -> b pieces' midpoints only; each b -> a piece reads the
    # sample of the same place.  Against the plain cut (every directed piece its own midpoint,
    # computed from its own end): the same places to rounding, the same flyable edges, and
    # edge times equal to the last bits (a different midpoint rounding, a reversed sum).
    from uuvplan.env.waterways import water_graph

    res = flyable.flow_resolution(ISLAND)
    graph = water_graph(ISLAND, res)
    coo = graph.adjacency.tocoo()
    up = coo.row < coo.col
    a, b = coo.row[up].astype(np.int64), coo.col[up].astype(np.int64)
    pieces = flyable._pieces(graph.coords, a, b, res)
    assert pieces.mid.shape[0] * 2 == pieces.edge.size
    # The plain midpoints of every directed piece.
    src, dst = np.concatenate([a, b]), np.concatenate([b, a])
    delta = graph.coords[dst] - graph.coords[src]
    n_cut = np.maximum(1, np.ceil(np.hypot(delta[:, 0], delta[:, 1]) / res)).astype(np.int64)
    k = np.arange(pieces.edge.size) - np.repeat(np.cumsum(n_cut) - n_cut, n_cut)
    plain_mid = graph.coords[src][pieces.edge] + ((k + 0.5) / n_cut[pieces.edge])[:, None] * delta[pieces.edge]
    np.testing.assert_allclose(pieces.mid[pieces.sample], plain_mid, rtol=0.0, atol=1e-9)
    assert np.array_equal(np.bincount(pieces.sample), np.full(pieces.mid.shape[0], 2))

    timed = flyable._time_pieces(pieces, SPEED, current, 600.0, LIMITS)
    plain = flyable._Pieces(pieces.src, pieces.dst, pieces.tan, pieces.edge, plain_mid,
                            np.arange(pieces.edge.size, dtype=np.int64), pieces.tangent, pieces.step)
    ref = flyable._time_pieces(plain, SPEED, current, 600.0, LIMITS)
    assert np.array_equal(timed.src, ref.src) and np.array_equal(timed.dst, ref.dst)
    np.testing.assert_allclose(timed.time, ref.time, rtol=1e-12)

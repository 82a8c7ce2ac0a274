"""A start route of a large instance from a coarsened instance (multilevel orienteering).

The iterated local search of a large instance moves at most ``KICK_MAX``
stations a kick, so the macro structure of its start route - which areas of
the network the tour covers, and in which order - mostly stays: on OPLib's
rd400-gen3-50 our route and EA4OP's share 171 of about 215 stations, and
the rest differ by area.  Multilevel methods (Walshaw 2002, "A multilevel
approach to the travelling salesman problem", Oper. Res. 50) decide that
structure on a coarse instance first: here the stations are grouped into
clusters (farthest-point centres on the travel times, each station to its
nearest centre), a cluster becomes one node worth the sum of its values,
whose visit costs an estimate of the tour through it (a nearest-neighbour
path from its centre), and the small orienteering problem of the clusters
is solved by the small-instance search (which is at the best known score on
the literature's instances).  Its route, expanded to the clusters'
stations (each cluster's in nearest-neighbour order from where the route
enters), ordered by the granular 2-opt / or-opt and cut to the budget by
EA4OP's drop (least value per saved time), is a start of its own.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from uuvplan.route.ils import _positions
from uuvplan.route.moves import _drop, _time, _tsp_opt
from uuvplan.route.problem import RouteProblem

__all__: list[str] = []

#: Stations per cluster of the coarse instance (about).
CLUSTER_SIZE = 8

#: Fewest and most clusters.
MIN_CLUSTERS, MAX_CLUSTERS = 16, 100

#: Re-solves of the coarse instance with its budget corrected by the last expansion's time.
CALIBRATIONS = 1

#: The coarse instance's first budget as a multiple of the real one: the cluster visits'
#: estimate (a nearest-neighbour path from the centre, plus the centre-to-centre legs) runs
#: about a third over the expanded route's time once it is ordered (rd400-gen3-50: 7637 s
#: estimated, 5758 s expanded; rat783-gen2-50: 4399 s, 3365 s).
FIRST_SCALE = 1.3


def _clusters(tt: NDArray[np.float64], allowed: NDArray[np.int64], k: int,
              first: int) -> NDArray[np.int64]:
    """Farthest-point clustering of ``allowed`` by ``min(T_ij, T_ji)`` [s].

    The first centre is ``allowed[first]``, each next one the station
    farthest from all centres so far (Gonzalez 1985, "Clustering to minimize
    the maximum intercluster distance", Theor. Comput. Sci. 38), ``k`` in all
    or fewer where every station is a centre's duplicate; each station is
    labelled with its nearest centre (ties: the earlier centre).  Returns the
    label of every entry of ``allowed``: the position in ``allowed`` of its
    centre.  Works on rows and columns of ``tt``, never on an
    ``allowed x allowed`` copy (7,397 OPLib nodes: 440 MB each).
    """
    def dist(i: int) -> NDArray[np.float64]:
        a = allowed[i]
        return np.minimum(tt[a, allowed], tt[allowed, a])

    centres = [first]
    dmin = dist(first)
    for _ in range(k - 1):
        c = int(np.argmax(dmin))
        if not dmin[c] > 0.0:
            break
        centres.append(c)
        np.minimum(dmin, dist(c), out=dmin)
    ctr = np.asarray(centres, dtype=np.int64)
    to = np.minimum(tt[np.ix_(allowed, allowed[ctr])], tt[np.ix_(allowed[ctr], allowed)].T)
    return ctr[np.argmin(to, axis=1)]


def _nn_order(members: list[int], tt: NDArray[np.float64], entry: int) -> tuple[list[int], float]:
    """The members in nearest-neighbour order from ``entry`` and the path's time [s]."""
    left = list(members)
    out: list[int] = []
    cur, total = entry, 0.0
    while left:
        d = tt[cur, left]
        j = int(np.argmin(d))
        total += float(d[j])
        cur = left.pop(j)
        out.append(cur)
    return out, total


def coarse_start(problem: RouteProblem, tt: NDArray[np.float64], values: NDArray[np.float64],
                 allowed: NDArray[np.int64], nb: NDArray[np.int64],
                 rng: np.random.Generator,
                 solve: Callable[[RouteProblem, np.random.Generator], list[int]],
                 cluster_size: int = CLUSTER_SIZE) -> list[int] | None:
    """A feasible start route from the coarsened instance, or None (no room for it).

    Parameters
    ----------
    problem : RouteProblem
        The instance (its start, goal and budget [s]).
    tt, values : ndarray
        The search's travel times [s] and effective values.
    allowed : ndarray of int
        Stations a route may hold (the start and goal not among them).
    nb : ndarray of int
        The granular neighbour lists.
    rng : numpy.random.Generator
        Draws the first centre and seeds the coarse search.
    solve : callable
        The search of the coarse instance: ``solve(problem, rng)`` returns its route.
    cluster_size : int
        Stations per cluster (about; at least :data:`MIN_CLUSTERS`, at most
        :data:`MAX_CLUSTERS` clusters).
    """
    start, goal, budget = int(problem.start), int(problem.goal), float(problem.budget)
    n_ok = allowed.shape[0]
    k = int(np.clip(round(n_ok / cluster_size), MIN_CLUSTERS, MAX_CLUSTERS))
    if n_ok < 2 * k:
        return None
    label = _clusters(tt, allowed, k, int(rng.integers(n_ok)))
    centres = np.unique(label)
    groups = [allowed[label == c].tolist() for c in centres]
    # the cost of a cluster's visit: a nearest-neighbour path from its centre
    inner = np.array([_nn_order([m for m in g if m != allowed[c]], tt, int(allowed[c]))[1]
                      for g, c in zip(groups, centres, strict=True)])
    ends = [start] if start == goal else [start, goal]
    nodes = ends + allowed[centres].tolist()
    half = np.concatenate([np.zeros(len(ends)), 0.5 * inner])
    ctt = tt[np.ix_(nodes, nodes)] + half[:, None] + half[None, :]
    np.fill_diagonal(ctt, 0.0)
    cval = np.concatenate([np.zeros(len(ends)), [float(values[g].sum()) for g in groups]])
    cpos = problem.positions[nodes]
    n = tt.shape[0]
    best: list[int] | None = None
    best_v = -np.inf
    scale = FIRST_SCALE
    for _ in range(CALIBRATIONS + 1):
        coarse = RouteProblem(cpos, cval, ctt, 0, len(ends) - 1, budget * scale)
        croute = solve(coarse, np.random.default_rng(int(rng.integers(2**62))))
        if len(croute) <= 2:
            break
        # expand: each chosen cluster's stations in nearest-neighbour order from the route so far
        route = [start]
        for c in croute[1:-1]:
            order, _ = _nn_order(groups[c - len(ends)], tt, route[-1])
            route.extend(order)
        route.append(goal)
        cap = len(route) + 2
        r = np.full(cap, -1, dtype=np.int64)
        r[: len(route)] = route
        nr = len(route)
        inr = np.zeros(n, dtype=np.bool_)
        inr[route] = True
        fwd, bwd = np.zeros(cap + 1), np.zeros(cap + 1)
        buf = np.empty(cap + 1, dtype=np.int64)
        _tsp_opt(r, nr, tt, fwd, bwd, buf, nb, inr, _positions(n, nb))
        t_full = _time(r, nr, tt)
        nr, t = _drop(r, nr, inr, tt, values, budget, t_full, np.zeros(n, dtype=np.bool_))
        if t <= budget:
            v = float(values[r[:nr]].sum())
            if v > best_v:
                best, best_v = r[:nr].tolist(), v
        # the estimate's error on this route: the next round asks for the budget it really has
        if not t_full > 0.0 or abs(t_full - budget) <= 0.02 * budget:
            break
        scale *= budget / t_full
    return best

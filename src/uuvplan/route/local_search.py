"""Route local search of the memetic planner ``de-ls`` (Python entry points).

The compiled moves live in :mod:`uuvplan.route.moves`: 2-opt and or-opt
(order), add and 1-1 replace (selection), repeated until none improves.
:func:`improve_route` runs that local search on one route,
:func:`improve_routes` on many at once (one compiled call).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uuvplan.route.ils import _improve

__all__ = ["FULL_FIRST_MAX", "GRANULAR_MIN", "NEAR_K", "improve_route", "improve_routes", "neighbour_lists"]

#: Up to this many stations the moves scan every station and edge (the results of small
#: instances do not depend on the granular neighbourhood); a first plan up to
#: ``FULL_FIRST_MAX``.
GRANULAR_MIN = 128
#: A first plan (no warm start) scans every station and edge up to this many stations, a
#: re-plan up to ``GRANULAR_MIN``: on OPLib's 28 instances of 136-159 nodes (gens 1-4, seeds
#: 1-5) the full scans put 133 of 140 runs at or above EA4OP's score against 116 with the
#: granular search, for 1.2x its CPU (median 1.60 s against 1.33 s); at 195-299 nodes they
#: cost 2-7x (up to 20 s of CPU on pr299-gen4-95) for 2-7 more of 80-100 runs, and a
#: mission's re-plans keep the cheaper granular search (docs/route.md, issue 27).
FULL_FIRST_MAX = 160
#: Nearest stations of each station in the granular neighbourhood of larger instances (the
#: add and replace moves use them all, 2-opt and or-opt the first ``moves._ORDER_K``).
NEAR_K = 20


def neighbour_lists(travel_time: NDArray[np.float64], k: int = NEAR_K,
                    full_up_to: int = GRANULAR_MIN) -> NDArray[np.int64]:
    """Granular neighbourhood: row ``i`` lists the ``k`` nearest stations of ``i``, nearest first.

    Nearness is ``min(T_ij, T_ji)`` [s]; ties go to the lower index; ``i``
    itself is left out.  With at most ``full_up_to`` stations (or ``k`` of
    at least ``n - 1``) the lists have no columns, which the compiled moves
    read as "scan everything".
    """
    tt = np.asarray(travel_time, dtype=float)
    n = tt.shape[0]
    if n <= max(full_up_to, k + 1):
        return np.zeros((n, 0), dtype=np.int64)
    sym = np.minimum(tt, tt.T)
    np.fill_diagonal(sym, -1.0)  # itself first, whatever the duplicates at distance 0
    order = np.argsort(sym, axis=1, kind="stable")
    return np.ascontiguousarray(order[:, 1: k + 1], dtype=np.int64)


def improve_routes(
    routes: NDArray[np.int64],
    lengths: NDArray[np.int64],
    allowed: NDArray[np.int64],
    travel_time: NDArray[np.float64],
    values: NDArray[np.float64],
    budget: float,
    neighbours: NDArray[np.int64] | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Local search on every feasible route (rows of ``routes``, ``lengths`` used entries).

    Parameters
    ----------
    routes : ndarray (k, cap) int
        Routes padded with -1; ``cap`` must hold every allowed station plus
        start and goal.
    lengths : ndarray (k,) int
    allowed : ndarray int
        Stations a route may hold besides start and goal.
    travel_time : ndarray (n, n)
        Leg times [s].
    values : ndarray (n,)
        Effective station values.
    budget : float
        Time budget [s].
    neighbours : ndarray (n, k) int, optional
        Granular neighbourhood (default :func:`neighbour_lists` of the times).

    Returns
    -------
    routes, lengths, times
        Improved copies (times in s); every route stays feasible.
    """
    r = np.array(routes, dtype=np.int64, copy=True)
    ln = np.array(lengths, dtype=np.int64, copy=True)
    tt = np.ascontiguousarray(travel_time, dtype=np.float64)
    if neighbours is None:
        neighbours = neighbour_lists(tt)
    times = _improve(r, ln, np.ascontiguousarray(allowed, dtype=np.int64), tt,
                     np.ascontiguousarray(neighbours, dtype=np.int64),
                     np.ascontiguousarray(values, dtype=np.float64), float(budget), 1)
    return r, ln, times


def improve_route(
    route: list[int],
    cand: NDArray[np.int64],
    travel_time: NDArray[np.float64],
    values: NDArray[np.float64],
    budget: float,
) -> tuple[list[int], float]:
    """Local search on one feasible route; returns the improved route and its time [s].

    ``cand`` lists the stations that may be added (the route's own inner
    stations may stay or go); ``values`` are the effective values (0 for
    visited).  The result stays feasible.
    """
    allowed = np.unique(np.concatenate([np.asarray(cand, dtype=np.int64),
                                        np.asarray(route[1:-1], dtype=np.int64)]))
    cap = len(route) + allowed.size + 2
    r = np.full((1, cap), -1, dtype=np.int64)
    r[0, : len(route)] = route
    r, ln, times = improve_routes(r, np.array([len(route)]), allowed, travel_time, values, budget)
    return r[0, : ln[0]].tolist(), float(times[0])

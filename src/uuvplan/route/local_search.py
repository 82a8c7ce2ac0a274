"""Route local search of the memetic planner ``de-ls`` (Python entry points).

The compiled moves live in :mod:`uuvplan.route.ils`: 2-opt and or-opt
(order), add and 1-1 replace (selection), repeated until none improves.
:func:`improve_route` runs that local search on one route,
:func:`improve_routes` on many at once (one compiled call).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uuvplan.route.ils import _improve

__all__ = ["GRANULAR_MIN", "NEAR_K", "improve_route", "improve_routes", "near_matrix"]

#: Up to this many stations every pair counts as near (full scans, the results of small
#: instances do not depend on the granular neighbourhood).
GRANULAR_MIN = 128
#: Nearest stations of each station in the granular neighbourhood of larger instances.
NEAR_K = 40


def near_matrix(travel_time: NDArray[np.float64], k: int = NEAR_K,
                full_up_to: int = GRANULAR_MIN) -> NDArray[np.bool_]:
    """Granular neighbourhood: ``near[i, j]`` when j is among the ``k`` nearest of i or i of j.

    Nearness is ``min(T_ij, T_ji)`` [s].  With at most ``full_up_to`` stations
    every pair is near.
    """
    tt = np.asarray(travel_time, dtype=float)
    n = tt.shape[0]
    if n <= max(full_up_to, k + 1):
        return np.ones((n, n), dtype=np.bool_)
    sym = np.minimum(tt, tt.T)
    idx = np.argpartition(sym, k, axis=1)[:, : k + 1]  # k nearest and (distance 0) itself
    near = np.zeros((n, n), dtype=np.bool_)
    near[np.arange(n)[:, None], idx] = True
    return near | near.T


def improve_routes(
    routes: NDArray[np.int64],
    lengths: NDArray[np.int64],
    allowed: NDArray[np.int64],
    travel_time: NDArray[np.float64],
    values: NDArray[np.float64],
    budget: float,
    near: NDArray[np.bool_] | None = None,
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
    near : ndarray (n, n) bool, optional
        Granular neighbourhood (default :func:`near_matrix` of the times).

    Returns
    -------
    routes, lengths, times
        Improved copies (times in s); every route stays feasible.
    """
    r = np.array(routes, dtype=np.int64, copy=True)
    ln = np.array(lengths, dtype=np.int64, copy=True)
    tt = np.ascontiguousarray(travel_time, dtype=np.float64)
    if near is None:
        near = near_matrix(tt)
    times = _improve(r, ln, np.ascontiguousarray(allowed, dtype=np.int64), tt, near,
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

"""Priority-vector encoding of routes (paper Sec. IV, "priority vector").

Every candidate station (not start, goal, excluded or visited) owns one real
key in [0, 1].  Decoding visits the candidates in decreasing key order and
inserts each one at its cheapest position of the growing route (cheapest
feasible insertion); a station whose cheapest insertion would break the
budget is skipped.  The route starts as the fastest start -> goal path (the
direct leg unless travel times break the triangle inequality), so every
decoded route is feasible by construction: start first, goal last, no
repeats, only candidates, time <= budget.

The kernels are compiled with numba (``cache=True``: the first call in a
fresh environment compiles once, later processes load the cache).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["decode_costs", "decode_keys", "decode_population", "encode_route"]


@njit(cache=True)
def _decode_one(keys, cand, tt, base, budget, values, out):  # pragma: no cover - compiled
    """Decode one key vector into ``out``; returns (length, time, value)."""
    m = cand.shape[0]
    nb = base.shape[0]
    for k in range(nb):
        out[k] = base[k]
    length = nb
    time = 0.0
    for k in range(nb - 1):
        time += tt[base[k], base[k + 1]]
    order = np.argsort(-keys)
    for q in range(m):
        c = cand[order[q]]
        best = np.inf
        pos = -1
        for p in range(length - 1):
            a = out[p]
            b = out[p + 1]
            d = tt[a, c] + tt[c, b] - tt[a, b]
            if d < best:
                best = d
                pos = p
        if pos >= 0 and time + best <= budget:
            for k in range(length, pos + 1, -1):
                out[k] = out[k - 1]
            out[pos + 1] = c
            length += 1
            time += best
    # exact sequential time and value
    time = 0.0
    value = 0.0
    for k in range(length - 1):
        time += tt[out[k], out[k + 1]]
    for k in range(length):
        value += values[out[k]]
    if base[0] == base[nb - 1]:
        value -= values[base[0]]  # closed tour: the depot is listed twice
    return length, time, value


@njit(cache=True)
def _decode_pop(keys, cand, tt, base, budget, values, routes, lengths, times, vals):  # pragma: no cover
    for i in range(keys.shape[0]):
        ln, t, v = _decode_one(keys[i], cand, tt, base, budget, values, routes[i])
        lengths[i] = ln
        times[i] = t
        vals[i] = v


def _key_rows(keys: NDArray[np.float64]) -> NDArray[np.float64]:
    """Key vectors as contiguous float rows ``(pop, m)`` (one vector ``(m,)`` as one row)."""
    rows = np.ascontiguousarray(keys, dtype=np.float64)
    return rows[None, :] if rows.ndim == 1 else rows


@njit(cache=True)
def _decode_costs(keys, cand, tt, base, budget, values, terms, scratch, costs):  # pragma: no cover
    rho_max, floor, w, tm, big = terms[0], terms[1], terms[2], terms[3], terms[4]
    for i in range(keys.shape[0]):
        _, t, v = _decode_one(keys[i], cand, tt, base, budget, values, scratch)
        # RouteProblem.cost_of, term for term
        c = rho_max / max(v, floor) + w * t / tm
        if t > budget:
            c = c + big * (1.0 + max(0.0, t / tm - 1.0))
        costs[i] = c


def decode_costs(
    keys: NDArray[np.float64],
    cand: NDArray[np.int64],
    travel_time: NDArray[np.float64],
    base: NDArray[np.int64],
    budget: float,
    values: NDArray[np.float64],
    terms: tuple[float, float, float, float, float],
) -> NDArray[np.float64]:
    """The route cost ``C_R`` ``(pop,)`` of a population of key vectors: decoded as
    :func:`decode_population` decodes them, costed as
    :meth:`RouteProblem.cost_of <uuvplan.route.problem.RouteProblem.cost_of>` costs the
    values and times (``terms``: :meth:`RouteProblem.cost_terms
    <uuvplan.route.problem.RouteProblem.cost_terms>`), the same numbers in one compiled call
    without the routes.  The arrays must be contiguous, of the types
    :func:`decode_population` converts them to."""
    keys = _key_rows(keys)
    costs = np.empty(keys.shape[0])
    scratch = np.empty(base.shape[0] + cand.shape[0], dtype=np.int64)
    _decode_costs(keys, cand, travel_time, base, float(budget), values, np.asarray(terms, dtype=np.float64),
                  scratch, costs)
    return costs


def decode_population(
    keys: NDArray[np.float64],
    cand: NDArray[np.int64],
    travel_time: NDArray[np.float64],
    base: NDArray[np.int64],
    budget: float,
    values: NDArray[np.float64],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Decode a population of key vectors.

    Parameters
    ----------
    keys : ndarray (pop, m)
        One key per candidate station (column ``k`` belongs to ``cand[k]``).
    cand : ndarray (m,) int
        Candidate station indices.
    travel_time : ndarray (n, n)
        Leg times [s].
    base : ndarray int
        Initial route (start ... goal), feasible.
    budget : float
        Time budget [s].
    values : ndarray (n,)
        Effective station values (0 for visited stations).

    Returns
    -------
    routes : ndarray (pop, len(base) + m) int, padded with -1
    lengths : ndarray (pop,) int
    times : ndarray (pop,) [s]
    values : ndarray (pop,)
    """
    keys = _key_rows(keys)
    pop = keys.shape[0]
    routes = np.full((pop, base.shape[0] + cand.shape[0]), -1, dtype=np.int64)
    lengths = np.zeros(pop, dtype=np.int64)
    times = np.zeros(pop)
    vals = np.zeros(pop)
    _decode_pop(keys, np.ascontiguousarray(cand, dtype=np.int64),
                np.ascontiguousarray(travel_time, dtype=np.float64),
                np.ascontiguousarray(base, dtype=np.int64), float(budget),
                np.ascontiguousarray(values, dtype=np.float64), routes, lengths, times, vals)
    return routes, lengths, times, vals


def decode_keys(
    keys: NDArray[np.float64],
    cand: NDArray[np.int64],
    travel_time: NDArray[np.float64],
    base: NDArray[np.int64],
    budget: float,
    values: NDArray[np.float64],
) -> list[int]:
    """Decode one key vector (m,) into a route (list of station indices)."""
    routes, lengths, _, _ = decode_population(np.asarray(keys)[None, :], cand, travel_time,
                                              base, budget, values)
    return routes[0, : lengths[0]].tolist()


def encode_route(route: list[int], cand: NDArray[np.int64], old_keys: NDArray[np.float64] | None = None
                 ) -> NDArray[np.float64]:
    """Keys that make the decoder try ``route``'s stations first, in route order.

    Route stations get keys in (0.5, 1] decreasing along the route; the other
    candidates keep the order of ``old_keys`` (or the index order) inside
    [0, 0.5).  Decoding need not reproduce ``route`` exactly (cheapest
    insertion may order the same stations differently) but starts from the
    same selection, which is what a warm start needs.
    """
    m = cand.shape[0]
    keys = np.empty(m)
    if old_keys is None:
        rest = np.linspace(0.45, 0.0, m) if m > 1 else np.zeros(m)
    else:
        ok = np.asarray(old_keys, dtype=float)
        lo, hi = float(ok.min()), float(ok.max())
        rest = 0.45 * (ok - lo) / (hi - lo) if hi > lo else np.zeros(m)
    keys[:] = rest
    col = {int(c): k for k, c in enumerate(cand.tolist())}
    inner = [int(s) for s in route if int(s) in col]
    for q, s in enumerate(inner):
        keys[col[s]] = 1.0 - 0.45 * q / max(len(inner), 1)
    return keys

"""Route improvement moves for the memetic planner ``de-ls`` (numba kernels).

Order moves shorten a route without changing its stations: 2-opt (segment
reversal, exact for asymmetric travel times through prefix sums of the
forward and backward leg times) and or-opt (move a chain of 1-3 stations).
Selection moves raise the value within the budget: insert (add the
highest-value station that fits, cheapest position), swap (replace one route
station by a more valuable outside one) and drop-and-refill (remove one
station and greedily refill the freed time with more value).  Every move
keeps the route feasible; :func:`improve_route` repeats them until none
applies (a local optimum for all five neighbourhoods).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["improve_route"]

_EPS = 1e-9


@njit(cache=True)
def _time(r, n, tt):  # pragma: no cover - compiled
    t = 0.0
    for k in range(n - 1):
        t += tt[r[k], r[k + 1]]
    return t


@njit(cache=True)
def _two_opt(r, n, tt):  # pragma: no cover
    fwd = np.zeros(n)
    bwd = np.zeros(n)
    improved_any = False
    improved = True
    while improved:
        improved = False
        for k in range(n - 1):
            fwd[k + 1] = fwd[k] + tt[r[k], r[k + 1]]
            bwd[k + 1] = bwd[k] + tt[r[k + 1], r[k]]
        for i in range(1, n - 2):
            for j in range(i + 1, n - 1):
                old = tt[r[i - 1], r[i]] + (fwd[j] - fwd[i]) + tt[r[j], r[j + 1]]
                new = tt[r[i - 1], r[j]] + (bwd[j] - bwd[i]) + tt[r[i], r[j + 1]]
                if new < old - _EPS * (1.0 + old):
                    a, b = i, j
                    while a < b:
                        r[a], r[b] = r[b], r[a]
                        a += 1
                        b -= 1
                    improved = True
                    improved_any = True
                    break
            if improved:
                break
    return improved_any


@njit(cache=True)
def _or_opt(r, n, tt, buf):  # pragma: no cover
    improved_any = False
    improved = True
    while improved:
        improved = False
        for seg in range(1, 4):
            for i in range(1, n - seg):
                j = i + seg - 1  # segment r[i..j]
                if j >= n - 1:
                    break
                a, b = r[i - 1], r[j + 1]
                removal = tt[a, r[i]] + tt[r[j], b] - tt[a, b]
                for p in range(0, n - 1):
                    if p >= i - 1 and p <= j:
                        continue  # insertion edge touches the segment
                    u, v = r[p], r[p + 1]
                    add = tt[u, r[i]] + tt[r[j], v] - tt[u, v]
                    if add < removal - _EPS * (1.0 + removal):
                        # rebuild: route without the segment, segment after position p
                        m = 0
                        for k in range(n):
                            if k >= i and k <= j:
                                continue
                            buf[m] = r[k]
                            m += 1
                            if k == p:
                                for s in range(i, j + 1):
                                    buf[m] = r[s]
                                    m += 1
                        for k in range(n):
                            r[k] = buf[k]
                        improved = True
                        improved_any = True
                        break
                if improved:
                    break
            if improved:
                break
    return improved_any


@njit(cache=True)
def _best_insertion(r, n, c, tt):  # pragma: no cover
    best = np.inf
    pos = -1
    for p in range(n - 1):
        d = tt[r[p], c] + tt[c, r[p + 1]] - tt[r[p], r[p + 1]]
        if d < best:
            best = d
            pos = p
    return pos, best


@njit(cache=True)
def _insert_at(r, n, pos, c):  # pragma: no cover
    for k in range(n, pos + 1, -1):
        r[k] = r[k - 1]
    r[pos + 1] = c
    return n + 1


@njit(cache=True)
def _remove_at(r, n, i):  # pragma: no cover
    for k in range(i, n - 1):
        r[k] = r[k + 1]
    return n - 1


@njit(cache=True)
def _insert_greedy(r, n, inr, cand, tt, values, budget, time):  # pragma: no cover
    """Insert the most valuable fitting station until none fits."""
    while True:
        bc = -1
        bv = -1.0
        bd = np.inf
        bp = -1
        for q in range(cand.shape[0]):
            c = cand[q]
            if inr[c]:
                continue
            pos, d = _best_insertion(r, n, c, tt)
            if pos < 0 or time + d > budget:
                continue
            v = values[c]
            if v > bv or (v == bv and d < bd):
                bc, bv, bd, bp = c, v, d, pos
        if bc < 0:
            return n, time
        n = _insert_at(r, n, bp, bc)
        inr[bc] = True
        time = _time(r, n, tt)


@njit(cache=True)
def _swap(r, n, inr, cand, tt, values, budget, time):  # pragma: no cover
    """Replace one route station by a more valuable outside one (first improvement)."""
    for i in range(1, n - 1):
        s = r[i]
        saving = tt[r[i - 1], s] + tt[s, r[i + 1]] - tt[r[i - 1], r[i + 1]]
        for q in range(cand.shape[0]):
            c = cand[q]
            if inr[c] or values[c] <= values[s]:
                continue
            # cheapest insertion of c into the route without s
            best = np.inf
            pos = -1
            for p in range(n - 1):
                if p == i:
                    continue  # edge (s, next) does not exist once s is gone
                a = r[p]
                b = r[p + 1]
                if p == i - 1:
                    b = r[i + 1]
                d = tt[a, c] + tt[c, b] - tt[a, b]
                if d < best:
                    best = d
                    pos = p
            if pos >= 0 and time - saving + best <= budget:
                n = _remove_at(r, n, i)
                inr[s] = False
                p2 = pos if pos < i else pos - 1
                n = _insert_at(r, n, p2, c)
                inr[c] = True
                return n, _time(r, n, tt), True
    return n, time, False


@njit(cache=True)
def _drop_refill(r, n, inr, cand, tt, values, budget, time, buf, inr2):  # pragma: no cover
    """Remove one station, refill greedily; keep if the value rises."""
    v0 = 0.0
    for k in range(n):
        v0 += values[r[k]]
    for i in range(1, n - 1):
        for k in range(n):
            buf[k] = r[k]
        for k in range(inr.shape[0]):
            inr2[k] = inr[k]
        s = buf[i]
        m = _remove_at(buf, n, i)
        inr2[s] = True  # do not re-insert the dropped station
        t = _time(buf, m, tt)
        m, t = _insert_greedy(buf, m, inr2, cand, tt, values, budget, t)
        inr2[s] = False
        v = 0.0
        for k in range(m):
            v += values[buf[k]]
        if v > v0 + _EPS:
            for k in range(m):
                r[k] = buf[k]
            for k in range(inr.shape[0]):
                inr[k] = inr2[k]
            return m, t, True
    return n, time, False


@njit(cache=True)
def _improve(r, n, cand, tt, values, budget, max_rounds):  # pragma: no cover
    nn = tt.shape[0]
    inr = np.zeros(nn, dtype=np.bool_)
    inr2 = np.zeros(nn, dtype=np.bool_)
    for k in range(n):
        inr[r[k]] = True
    buf = np.empty(r.shape[0], dtype=np.int64)
    time = _time(r, n, tt)
    for _ in range(max_rounds):
        _two_opt(r, n, tt)
        _or_opt(r, n, tt, buf)
        time = _time(r, n, tt)
        n, time = _insert_greedy(r, n, inr, cand, tt, values, budget, time)
        n, time, ok = _swap(r, n, inr, cand, tt, values, budget, time)
        if ok:
            continue
        n, time, ok = _drop_refill(r, n, inr, cand, tt, values, budget, time, buf, inr2)
        if not ok:
            break
    _two_opt(r, n, tt)
    _or_opt(r, n, tt, buf)
    return n, _time(r, n, tt)


def improve_route(
    route: list[int],
    cand: NDArray[np.int64],
    travel_time: NDArray[np.float64],
    values: NDArray[np.float64],
    budget: float,
    max_rounds: int = 50,
) -> tuple[list[int], float]:
    """Local search on a feasible route; returns the improved route and its time [s].

    ``cand`` lists the stations that may be added; ``values`` are the
    effective values (0 for visited).  The result stays feasible.
    """
    size = len(route) + len(cand) + 1
    r = np.full(size, -1, dtype=np.int64)
    r[: len(route)] = route
    n, t = _improve(r, len(route), np.ascontiguousarray(cand, dtype=np.int64),
                    np.ascontiguousarray(travel_time, dtype=np.float64),
                    np.ascontiguousarray(values, dtype=np.float64), float(budget), int(max_rounds))
    return r[:n].tolist(), float(t)

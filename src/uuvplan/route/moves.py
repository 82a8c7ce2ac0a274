"""The compiled moves of the memetic planner's route search (numba kernels).

The neighbourhoods of :mod:`uuvplan.route.ils` (its docstring has the
design and the references): the splitmix64 random stream, route basics
(time, value, insertion and removal), the order moves (2-opt, or-opt and
their granular versions) and the selection moves (add, cached add,
replace, drop), and the local search that runs them to a local optimum.
Every move computes the exact change of the route time, so every route it
keeps is feasible.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__: list[str] = []

_EPS = 1e-9
#: Nearest stations the granular 2-opt and or-opt try per station (``nb``'s first columns).
_ORDER_K = 10
#: Nearest stations the granular replace move tries per outside station.
_REPLACE_K = 20

# --------------------------------------------------------------------------- random stream


@njit(cache=True)
def _next(state):  # pragma: no cover - compiled
    state[0] += np.uint64(0x9E3779B97F4A7C15)
    z = state[0]
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def _rand(state):  # pragma: no cover
    """Uniform in [0, 1)."""
    return float(_next(state) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _randint(state, n):  # pragma: no cover
    """Uniform integer in [0, n) (n >= 1)."""
    k = int(_rand(state) * n)
    return k if k < n else n - 1


# --------------------------------------------------------------------------- basics


@njit(cache=True)
def _time(r, nr, tt):  # pragma: no cover
    t = 0.0
    for k in range(nr - 1):
        t += tt[r[k], r[k + 1]]
    return t


@njit(cache=True)
def _value(r, nr, val, closed):  # pragma: no cover
    v = 0.0
    for k in range(nr):
        v += val[r[k]]
    if closed:
        v -= val[r[0]]
    return v


@njit(cache=True)
def _insert_at(r, nr, pos, c):  # pragma: no cover
    """Insert ``c`` after position ``pos``."""
    for k in range(nr, pos + 1, -1):
        r[k] = r[k - 1]
    r[pos + 1] = c
    return nr + 1


@njit(cache=True)
def _remove_at(r, nr, i):  # pragma: no cover
    for k in range(i, nr - 1):
        r[k] = r[k + 1]
    return nr - 1


@njit(cache=True)
def _best_insertion(r, nr, c, tt):  # pragma: no cover
    best = np.inf
    pos = -1
    for p in range(nr - 1):
        d = tt[r[p], c] + tt[c, r[p + 1]] - tt[r[p], r[p + 1]]
        if d < best:
            best = d
            pos = p
    return pos, best


@njit(cache=True)
def _set_pos(r, nr, pos):  # pragma: no cover
    """``pos[s]`` = index of station ``s`` in the route (valid where ``inr[s]``)."""
    for k in range(nr):
        pos[r[k]] = k


@njit(cache=True)
def _edges_at(r, nr, pos, v):  # pragma: no cover
    """The (up to two) route edges that touch route station ``v``: (ea, eb), -1 for none.

    Edge ``p`` joins ``r[p]`` and ``r[p + 1]``; the depot of a closed tour
    touches the first and the last edge.
    """
    p = pos[v]
    if v == r[0] and v == r[nr - 1]:
        ea, eb = 0, nr - 2
    elif p == 0:
        ea, eb = 0, -1
    elif p == nr - 1:
        ea, eb = nr - 2, -1
    else:
        ea, eb = p - 1, p
    if eb == ea:
        eb = -1
    return ea, eb


@njit(cache=True)
def _near_insertion(r, nr, c, tt, nb, inr, pos):  # pragma: no cover
    """Cheapest insertion of ``c`` over the edges that touch one of its neighbours.

    ``nb[c]`` lists the nearest stations of ``c`` (the granular neighbourhood
    of Toth & Vigo 2003, "The granular tabu search and its application to
    the vehicle-routing problem", INFORMS J. Comput. 15: the cheapest
    insertion of a station is next to one of its nearest stations).
    Returns (-1, inf) when no neighbour of ``c`` is on the route.
    """
    best = np.inf
    pos_ = -1
    for q in range(nb.shape[1]):
        v = nb[c, q]
        if not inr[v]:
            continue
        ea, eb = _edges_at(r, nr, pos, v)
        for e in (ea, eb):
            if e < 0:
                continue
            d = tt[r[e], c] + tt[c, r[e + 1]] - tt[r[e], r[e + 1]]
            if d < best or (d == best and e < pos_):
                best = d
                pos_ = e
    return pos_, best


@njit(cache=True)
def _insertion(r, nr, c, tt, nb, inr, pos):  # pragma: no cover
    """Cheapest insertion of ``c``: every edge (``nb`` empty), else the granular one.

    A granular scan that finds no neighbour of ``c`` on the route scans
    every edge while the route is shorter than the neighbour list (a short
    route passes near few stations) and gives up otherwise: ``c`` is far
    from a route that covers the area, so its insertion is dear.
    """
    if nb.shape[1] == 0:
        return _best_insertion(r, nr, c, tt)
    p, d = _near_insertion(r, nr, c, tt, nb, inr, pos)
    if p < 0 and nr - 2 < nb.shape[1]:
        return _best_insertion(r, nr, c, tt)
    return p, d


# --------------------------------------------------------------------------- order moves


@njit(cache=True)
def _reverse(r, i, j):  # pragma: no cover
    """Reverse ``r[i:j+1]`` in place (the 2-opt move)."""
    while i < j:
        r[i], r[j] = r[j], r[i]
        i += 1
        j -= 1


@njit(cache=True)
def _chain_time(r, i, j, tt):  # pragma: no cover
    """Time along the chain ``r[i..j]`` forwards and backwards (the or-opt chain)."""
    inner = 0.0
    inner_rev = 0.0
    for k in range(i, j):
        inner += tt[r[k], r[k + 1]]
        inner_rev += tt[r[k + 1], r[k]]
    return inner, inner_rev


@njit(cache=True)
def _chain_into_edge(r, p, tt, si, sj, inner, inner_rev, both, best, bp, brev):  # pragma: no cover
    """Or-opt: the chain ``si .. sj`` (time ``inner``, reversed ``inner_rev``) inserted into edge
    ``(r[p], r[p+1])``, forwards and (``both``) reversed; the better of it and ``(best, bp, brev)``."""
    u = r[p]
    w = r[p + 1]
    base = tt[u, w]
    add = tt[u, si] + inner + tt[sj, w] - base
    if add < best:
        best = add
        bp = p
        brev = False
    if both:
        add = tt[u, sj] + inner_rev + tt[si, w] - base
        if add < best:
            best = add
            bp = p
            brev = True
    return best, bp, brev


@njit(cache=True)
def _move_chain(r, nr, buf, i, j, bp, brev):  # pragma: no cover
    """Move the chain ``r[i..j]`` (reversed with ``brev``) after position ``bp``, in place via ``buf``."""
    m = 0
    for k in range(nr):
        if k >= i and k <= j:
            continue
        buf[m] = r[k]
        m += 1
        if k == bp:
            if brev:
                for s in range(j, i - 1, -1):
                    buf[m] = r[s]
                    m += 1
            else:
                for s in range(i, j + 1):
                    buf[m] = r[s]
                    m += 1
    for k in range(nr):
        r[k] = buf[k]


@njit(cache=True)
def _prefix(r, nr, tt, fwd, bwd):  # pragma: no cover
    fwd[0] = 0.0
    bwd[0] = 0.0
    for k in range(nr - 1):
        fwd[k + 1] = fwd[k] + tt[r[k], r[k + 1]]
        bwd[k + 1] = bwd[k] + tt[r[k + 1], r[k]]


@njit(cache=True)
def _two_opt(r, nr, tt, fwd, bwd):  # pragma: no cover
    """2-opt (segment reversal) to a local optimum; True if the route changed.

    Exact for asymmetric times through the prefix sums.  The scan goes on
    after a move instead of starting over and ends after a full pass
    without one.
    """
    changed = False
    improved = True
    while improved:
        improved = False
        _prefix(r, nr, tt, fwd, bwd)
        for i in range(1, nr - 2):
            j = i + 1
            while j < nr - 1:
                a = r[i - 1]
                ri = r[i]
                rj = r[j]
                b = r[j + 1]
                old = tt[a, ri] + (fwd[j] - fwd[i]) + tt[rj, b]
                new = tt[a, rj] + (bwd[j] - bwd[i]) + tt[ri, b]
                if new < old - _EPS * (1.0 + old):
                    _reverse(r, i, j)
                    _prefix(r, nr, tt, fwd, bwd)
                    improved = True
                    changed = True
                j += 1
    return changed


@njit(cache=True)
def _or_opt(r, nr, tt, buf):  # pragma: no cover
    """Move a chain of 1-3 stations elsewhere (either orientation); True if changed.

    Best insertion point per chain; the scan goes on after a move and ends
    after a full pass without one.
    """
    changed = False
    improved = True
    while improved:
        improved = False
        for seg in range(1, 4):
            i = 1
            while i + seg - 1 < nr - 1:
                j = i + seg - 1
                si, sj, inner, inner_rev, best = _chain_removal(r, i, j, tt)
                bp = -1
                brev = False
                for p in range(nr - 1):
                    if p >= i - 1 and p <= j:
                        continue  # the edge touches the chain
                    best, bp, brev = _chain_into_edge(r, p, tt, si, sj, inner, inner_rev, seg > 1, best, bp, brev)
                if bp >= 0:
                    _move_chain(r, nr, buf, i, j, bp, brev)
                    improved = True
                    changed = True
                i += 1
    return changed


@njit(cache=True)
def _g_two_opt(r, nr, tt, fwd, bwd, nb, kk, inr, pos):  # pragma: no cover
    """Granular 2-opt: a reversal of ``r[i:j+1]`` is tried only when a new edge is short.

    One of the two new edges, ``(r[i-1], r[j])`` or ``(r[i], r[j+1])``,
    must join a station to one of its ``kk`` nearest (``nb``; Toth & Vigo
    2003; a reversal that shortens a symmetric route shortens at least one
    edge): O(nr kk) per pass instead of O(nr^2).  Exact for asymmetric
    times (prefix sums).  First improvement; ends after a pass without one.
    """
    changed = False
    improved = True
    while improved:
        improved = False
        _set_pos(r, nr, pos)
        _prefix(r, nr, tt, fwd, bwd)
        for i in range(1, nr - 2):
            moved = False
            for side in range(2):
                for q in range(kk):
                    if side == 0:
                        c = nb[r[i - 1], q]  # new edge (r[i-1], r[j])
                        if not inr[c]:
                            continue
                        j = pos[c]
                    else:
                        c = nb[r[i], q]  # new edge (r[i], r[j+1])
                        if not inr[c]:
                            continue
                        j = pos[c] - 1
                    if j <= i or j >= nr - 1:
                        continue
                    a = r[i - 1]
                    ri = r[i]
                    rj = r[j]
                    b = r[j + 1]
                    old = tt[a, ri] + (fwd[j] - fwd[i]) + tt[rj, b]
                    new = tt[a, rj] + (bwd[j] - bwd[i]) + tt[ri, b]
                    if new < old - _EPS * (1.0 + old):
                        _reverse(r, i, j)
                        _set_pos(r, nr, pos)
                        _prefix(r, nr, tt, fwd, bwd)
                        improved = True
                        changed = True
                        moved = True
                        break
                if moved:
                    break
    return changed


@njit(cache=True)
def _chain_removal(r, i, j, tt):  # pragma: no cover
    """The chain ``r[i..j]``'s ends, its time forward and reversed, and what removing it saves
    (less the tolerance): ``(si, sj, inner, inner_rev, best)``, where a move must beat ``best``."""
    a = r[i - 1]
    b = r[j + 1]
    si = r[i]
    sj = r[j]
    inner, inner_rev = _chain_time(r, i, j, tt)
    removal = tt[a, si] + inner + tt[sj, b] - tt[a, b]
    return si, sj, inner, inner_rev, removal - _EPS * (1.0 + abs(removal))


@njit(cache=True)
def _best_chain_move(r, nr, pos, i, j, tt, nb, kk, inr):  # pragma: no cover
    """The best granular insertion of the chain ``r[i..j]``: ``(bp, brev)``, the edge index it
    moves into and whether reversed (``bp = -1``: no move shortens the route).  The edges
    tried touch one of the ``kk`` nearest stations of either chain end (``nb``)."""
    si, sj, inner, inner_rev, best = _chain_removal(r, i, j, tt)
    bp = -1
    brev = False
    for end in range(2 if j > i else 1):
        x = si if end == 0 else sj
        for q in range(kk):
            v = nb[x, q]
            if not inr[v]:
                continue
            ea, eb = _edges_at(r, nr, pos, v)
            for p in (ea, eb):
                if p < 0 or (p >= i - 1 and p <= j):
                    continue  # no edge, or it touches the chain
                best, bp, brev = _chain_into_edge(r, p, tt, si, sj, inner, inner_rev, j > i, best, bp, brev)
    return bp, brev


@njit(cache=True)
def _g_or_opt(r, nr, tt, buf, nb, kk, inr, pos):  # pragma: no cover
    """Granular or-opt: a chain of 1-3 stations moves only next to a neighbour of its ends.

    The insertion edges tried are those that touch one of the ``kk``
    nearest stations of the chain's first or last station (``nb``), in
    both orientations: O(nr kk) per pass.  Best insertion per chain; ends
    after a pass without a move.
    """
    changed = False
    improved = True
    _set_pos(r, nr, pos)
    while improved:
        improved = False
        for seg in range(1, 4):
            i = 1
            while i + seg - 1 < nr - 1:
                j = i + seg - 1
                bp, brev = _best_chain_move(r, nr, pos, i, j, tt, nb, kk, inr)
                if bp >= 0:
                    _move_chain(r, nr, buf, i, j, bp, brev)
                    _set_pos(r, nr, pos)
                    improved = True
                    changed = True
                i += 1
    return changed


@njit(cache=True)
def _dl_mark(r, nr, pos, n):  # pragma: no cover
    """Don't-look bits of the granular order moves from the route's edges (see :func:`_tsp_opt`).

    ``pos[n:2n]`` and ``pos[2n:3n]`` hold every station's two route neighbours
    as the order moves last left them; a station whose neighbours differ now
    (as an unordered pair: a reversed segment keeps its moves) is marked
    active for 2-opt (``pos[3n:4n]``) and or-opt (``pos[4n:5n]``).
    """
    for k in range(nr):
        x = r[k]
        a = r[k - 1] if k > 0 else -1
        b = r[k + 1] if k < nr - 1 else -1
        if x == r[0] and x == r[nr - 1]:
            a, b = r[1], r[nr - 2]
        la = pos[n + x]
        lb = pos[2 * n + x]
        same = (la == a and lb == b) or (la == b and lb == a)
        if not same:
            pos[3 * n + x] = 1
            pos[4 * n + x] = 1


@njit(cache=True)
def _dl_store(r, nr, pos, n):  # pragma: no cover
    """Remember every route station's two neighbours and clear its bits (the route is optimal)."""
    for k in range(nr):
        x = r[k]
        a = r[k - 1] if k > 0 else -1
        b = r[k + 1] if k < nr - 1 else -1
        if x == r[0] and x == r[nr - 1]:
            a, b = r[1], r[nr - 2]
        pos[n + x] = a
        pos[2 * n + x] = b
        pos[3 * n + x] = 0
        pos[4 * n + x] = 0


@njit(cache=True)
def _dl_wake(pos, n, x):  # pragma: no cover
    pos[3 * n + x] = 1
    pos[4 * n + x] = 1


@njit(cache=True)
def _dl_two_opt(r, nr, tt, fwd, bwd, nb, kk, inr, pos, n):  # pragma: no cover
    """Granular 2-opt with don't-look bits (Bentley 1992, "Fast algorithms for geometric
    traveling salesman problems", ORSA J. Comput. 4).

    Only active stations (``pos[3n:4n]``) are scanned: every reversal that
    gives station ``x`` a new edge to one of its ``kk`` nearest, whichever
    side of ``x`` that neighbour lies; a station without one goes inactive,
    the four ends of an applied move become active.  Exact for asymmetric
    times (prefix sums).  First improvement; ends after a pass without a
    move.  True if the route changed.
    """
    changed = False
    while True:
        moved_any = False
        _set_pos(r, nr, pos)
        _prefix(r, nr, tt, fwd, bwd)
        p = 0
        while p < nr:
            x = r[p]
            if pos[3 * n + x] == 0:
                p += 1
                continue
            found = False
            for q in range(kk):
                c = nb[x, q]
                if not inr[c]:
                    continue
                qc = pos[c]
                for case in range(4):
                    # the new edge (x, c) as (r[i-1], r[j]) or (r[i], r[j+1]), x first or second
                    if case == 0:
                        i = p + 1
                        j = qc
                    elif case == 1:
                        i = qc + 1
                        j = p
                    elif case == 2:
                        i = p
                        j = qc - 1
                    else:
                        i = qc
                        j = p - 1
                    if c == r[0] and case == 1:
                        i = 1  # the start (or a closed tour's depot) at position 0
                        j = p
                    if i < 1 or j > nr - 2 or j <= i:
                        continue
                    a = r[i - 1]
                    ri = r[i]
                    rj = r[j]
                    b = r[j + 1]
                    old = tt[a, ri] + (fwd[j] - fwd[i]) + tt[rj, b]
                    new = tt[a, rj] + (bwd[j] - bwd[i]) + tt[ri, b]
                    if new < old - _EPS * (1.0 + old):
                        _reverse(r, i, j)
                        _set_pos(r, nr, pos)
                        _prefix(r, nr, tt, fwd, bwd)
                        _dl_wake(pos, n, a)
                        _dl_wake(pos, n, ri)
                        _dl_wake(pos, n, rj)
                        _dl_wake(pos, n, b)
                        found = True
                        break
                if found:
                    break
            if found:
                moved_any = True
                changed = True
                continue  # scan this position again
            if not (x == r[0] and x == r[nr - 1]):
                pos[3 * n + x] = 0
            p += 1
        if not moved_any:
            return changed


@njit(cache=True)
def _dl_or_opt(r, nr, tt, buf, nb, kk, inr, pos, n):  # pragma: no cover
    """:func:`_g_or_opt` with don't-look bits: only chains with an active end (``pos[4n:5n]``)
    are tried, a chain end without a move goes inactive, an applied move wakes the
    ends of its five touched edges.  True if the route changed."""
    changed = False
    improved = True
    _set_pos(r, nr, pos)
    while improved:
        improved = False
        for seg in range(1, 4):
            i = 1
            while i + seg - 1 < nr - 1:
                j = i + seg - 1
                si = r[i]
                sj = r[j]
                if pos[4 * n + si] == 0 and pos[4 * n + sj] == 0:
                    i += 1
                    continue
                a = r[i - 1]
                b = r[j + 1]
                bp, brev = _best_chain_move(r, nr, pos, i, j, tt, nb, kk, inr)
                if bp >= 0:
                    u = r[bp]
                    w = r[bp + 1]
                    _move_chain(r, nr, buf, i, j, bp, brev)
                    _set_pos(r, nr, pos)
                    for y in (a, b, si, sj, u, w):
                        _dl_wake(pos, n, y)
                    improved = True
                    changed = True
                elif seg == 3:
                    # no chain of 1-3 from here moves: the chain ends rest
                    pos[4 * n + si] = 0
                i += 1
    return changed


@njit(cache=True)
def _tsp_opt(r, nr, tt, fwd, bwd, buf, nb, inr, pos):  # pragma: no cover
    """2-opt and or-opt until neither shortens the route.

    Full scans when ``nb`` is empty, else the granular ones over the
    ``_ORDER_K`` nearest stations.  Returns whether the last round changed
    the route.  An or-opt call ends on a pass without a move, so after a
    2-opt call that changes nothing the route is the one that pass scanned:
    the or-opt call is skipped, as it could only find nothing again (the
    scans are deterministic: the same routes; with the matching skip in
    ``ils._perturb``, 4-9 % less CPU time on the slowest 100-node OPLib
    runs).
    """
    gran = nb.shape[1] > 0
    kk = min(_ORDER_K, nb.shape[1])
    n = tt.shape[0]
    dl = gran and pos.shape[0] >= 5 * n
    if dl:
        _dl_mark(r, nr, pos, n)
    first = True
    while True:
        if dl:
            a = _dl_two_opt(r, nr, tt, fwd, bwd, nb, kk, inr, pos, n)
        elif gran:
            a = _g_two_opt(r, nr, tt, fwd, bwd, nb, kk, inr, pos)
        else:
            a = _two_opt(r, nr, tt, fwd, bwd)
        if not a and not first:
            break  # unchanged since an or-opt pass that found no move
        first = False
        if dl:
            b = _dl_or_opt(r, nr, tt, buf, nb, kk, inr, pos, n)
        elif gran:
            b = _g_or_opt(r, nr, tt, buf, nb, kk, inr, pos)
        else:
            b = _or_opt(r, nr, tt, buf)
        if not b:
            if dl:
                _dl_store(r, nr, pos, n)
            return a
    if dl:
        _dl_store(r, nr, pos, n)
    return False


# --------------------------------------------------------------------------- selection moves


@njit(cache=True)
def _add(r, nr, inr, allowed, tt, nb, pos, val, budget, t, tabu, noise, state):  # pragma: no cover
    """Insert stations while one fits.

    ``noise == 0``: the most valuable station that fits (ties: the cheapest
    insertion); ``noise > 0``: the best ratio value / (added time) times a
    random factor in [1 - noise, 1] (a randomised greedy, as in GRASP).
    Insertions per :func:`_insertion`; with full scans see :func:`_add_full`,
    on a granular route of at least ``nb.shape[1]`` stations :func:`_add_cached`.
    """
    if nb.shape[1] == 0:
        return _add_full(r, nr, inr, allowed, tt, val, budget, t, tabu, noise, state)
    if nr - 2 >= nb.shape[1]:
        return _add_cached(r, nr, inr, allowed, tt, nb, pos, val, budget, t, tabu, noise, state)
    gran = nb.shape[1] > 0
    if gran:
        _set_pos(r, nr, pos)
    while True:
        bc = -1
        bp = -1
        bs = -np.inf
        bd = np.inf
        for q in range(allowed.shape[0]):
            c = allowed[q]
            if inr[c] or tabu[c]:
                continue
            p, d = _insertion(r, nr, c, tt, nb, inr, pos)
            if p < 0 or not t + d <= budget:
                continue
            if noise > 0.0:
                s = (val[c] + 1e-12) / max(d, 1e-9) * (1.0 - noise * _rand(state))
            else:
                s = val[c]
            if s > bs or (s == bs and d < bd):
                bc, bp, bs, bd = c, p, s, d
        if bc < 0:
            return nr, t
        nr = _insert_at(r, nr, bp, bc)
        inr[bc] = True
        t += bd
        if gran:
            _set_pos(r, nr, pos)


@njit(cache=True)
def _pick_cached(allowed, inr, tabu, cd, ce, t, budget, val, noise, state):  # pragma: no cover
    """The outside station :func:`_add` inserts next from cached insertions ``(cd, ce)``
    (``ce < 0``: none), and its insertion cost; ``(-1, inf)`` when none fits the budget."""
    bc = -1
    bs = -np.inf
    bd = np.inf
    for q in range(allowed.shape[0]):
        c = allowed[q]
        if inr[c] or tabu[c] or ce[c] < 0:
            continue
        d = cd[c]
        if not t + d <= budget:
            continue
        if noise > 0.0:
            s = (val[c] + 1e-12) / max(d, 1e-9) * (1.0 - noise * _rand(state))
        else:
            s = val[c]
        if s > bs or (s == bs and d < bd):
            bc, bs, bd = c, s, d
    return bc, bd


@njit(cache=True)
def _add_full(r, nr, inr, allowed, tt, val, budget, t, tabu, noise, state):  # pragma: no cover
    """:func:`_add` with full scans, each station's cheapest insertion kept between insertions.

    The same insertions as rescanning every edge before every insertion
    (:func:`_best_insertion`: the cheapest edge, the first one on ties): an
    insertion of ``c`` at edge ``e`` replaces that edge by ``e`` and ``e + 1``
    and shifts the later ones by one, so a station keeps its cached edge
    unless that was ``e`` (then it is rescanned) and otherwise compares it with
    the two new edges, by cost and then by position.  O(m nr) for the first
    scan and O(m) per insertion (plus the rescans) instead of O(m nr) per
    insertion.
    """
    n = tt.shape[0]
    cd = np.empty(n)
    ce = np.full(n, -1, dtype=np.int64)  # index of the cheapest edge, -1: none
    for q in range(allowed.shape[0]):
        c = allowed[q]
        if inr[c] or tabu[c]:
            continue
        p, d = _best_insertion(r, nr, c, tt)
        ce[c] = p
        cd[c] = d
    while True:
        bc, bd = _pick_cached(allowed, inr, tabu, cd, ce, t, budget, val, noise, state)
        if bc < 0:
            return nr, t
        e = ce[bc]
        nr = _insert_at(r, nr, e, bc)
        inr[bc] = True
        t += bd
        a = r[e]
        b = r[e + 2]
        for q in range(allowed.shape[0]):
            x = allowed[q]
            if inr[x] or tabu[x]:
                continue
            if ce[x] == e:
                p, d = _best_insertion(r, nr, x, tt)  # its edge (a, b) is gone
                ce[x] = p
                cd[x] = d
                continue
            if ce[x] > e:
                ce[x] += 1
            d = tt[a, x] + tt[x, bc] - tt[a, bc]
            if d < cd[x] or (d == cd[x] and e < ce[x]) or ce[x] < 0:
                cd[x], ce[x] = d, e
            d = tt[bc, x] + tt[x, b] - tt[bc, b]
            if d < cd[x] or (d == cd[x] and e + 1 < ce[x]):
                cd[x], ce[x] = d, e + 1


@njit(cache=True)
def _add_cached(r, nr, inr, allowed, tt, nb, pos, val, budget, t, tabu, noise,
                state):  # pragma: no cover
    """:func:`_add` on a granular route with the insertion costs kept between insertions.

    One granular scan gives every outside station its cheapest insertion
    (cost and the station that starts the edge); an insertion of ``c``
    between ``a`` and ``b`` then only rescans the stations whose edge was
    ``(a, b)`` and offers the new edges ``(a, c)``, ``(c, b)`` to the
    neighbours of ``a``, ``b`` and ``c``: O(n) per insertion instead of
    O(n k).  The choice among the stations is :func:`_add`'s.
    """
    n = tt.shape[0]
    cd = np.empty(n)
    ce = np.full(n, -1, dtype=np.int64)  # the station that starts the cached edge, -1: none
    _set_pos(r, nr, pos)
    for q in range(allowed.shape[0]):
        c = allowed[q]
        if inr[c] or tabu[c]:
            continue
        p, d = _near_insertion(r, nr, c, tt, nb, inr, pos)
        if p >= 0:
            cd[c] = d
            ce[c] = r[p]
    while True:
        bc, bd = _pick_cached(allowed, inr, tabu, cd, ce, t, budget, val, noise, state)
        if bc < 0:
            return nr, t
        u = ce[bc]
        e = 0 if u == r[0] else pos[u]
        nr = _insert_at(r, nr, e, bc)
        inr[bc] = True
        t += bd
        _set_pos(r, nr, pos)
        a = r[e]
        b = r[e + 2]
        for q in range(allowed.shape[0]):
            x = allowed[q]
            if inr[x] or tabu[x] or ce[x] != a:
                continue
            p, d = _near_insertion(r, nr, x, tt, nb, inr, pos)  # its edge (a, b) is gone
            ce[x] = r[p] if p >= 0 else -1
            cd[x] = d
        for w in range(3):
            y = a if w == 0 else (b if w == 1 else bc)
            for q in range(nb.shape[1]):
                x = nb[y, q]
                if inr[x] or tabu[x]:
                    continue
                d = tt[a, x] + tt[x, bc] - tt[a, bc]
                if ce[x] < 0 or d < cd[x]:
                    cd[x], ce[x] = d, a
                d = tt[bc, x] + tt[x, b] - tt[bc, b]
                if d < cd[x]:
                    cd[x], ce[x] = d, bc


@njit(cache=True)
def _inner_min_value(r, nr, val):  # pragma: no cover
    """Least value of a route station other than the ends (inf when there is none)."""
    vmin = np.inf
    for i in range(1, nr - 1):
        if val[r[i]] < vmin:
            vmin = val[r[i]]
    return vmin


@njit(cache=True)
def _has_cheaper_neighbour(r, nr, c, nb, kk, inr, pos, val):  # pragma: no cover
    """Whether one of the ``kk`` nearest stations of ``c`` is an inner route station worth at
    most ``val[c]`` (the stations :func:`_replace` lets ``c`` take the place of)."""
    for x in range(kk):
        v = nb[c, x]
        if not inr[v] or v == r[0]:
            continue
        i = pos[v]
        if 1 <= i <= nr - 2 and val[v] <= val[c] + _EPS:
            return True
    return False


@njit(cache=True)
def _replace(r, nr, inr, allowed, tt, nb, pos, val, budget, t):  # pragma: no cover
    """Best 1-1 exchange of a route station for an outside one.

    Improving means more value within the budget, or the same value in less
    time.  The cheapest insertion of the incoming station into the route
    without the outgoing one is the best of the three cheapest insertion
    edges of the current route that do not touch the outgoing station, or
    the new edge that closes its gap.  Full scans when ``nb`` is empty;
    otherwise granular over the ``_REPLACE_K`` nearest stations of the
    incoming station ``c``: the insertion edges touch one of them and ``c``
    takes the place of one of them.  Either way every outside station's best
    exchange is applied as the scan meets it (a sweep: one scan for all the
    exchanges a kick opens, not one scan per exchange; ~15 % less time per
    kick on the 100-node OPLib instances than the single best exchange per
    scan).  Returns (nr, t, changed).
    """
    gran = nb.shape[1] > 0
    kk = min(_REPLACE_K, nb.shape[1])
    if gran:
        _set_pos(r, nr, pos)
    bdv = 0.0
    bt = t
    bi = -1
    bj = -1
    bpos = -1  # insertion edge index in the current route, -2: the closing edge
    moved = False
    vmin = _inner_min_value(r, nr, val)
    for q in range(allowed.shape[0]):
        c = allowed[q]
        if inr[c]:
            continue
        # an exchange never loses value: c can only take the place of a station worth at
        # most val[c]; without one among its candidates the scans below find nothing (the
        # same routes; most outside stations of a scored instance are worth less than every
        # route station near them)
        if val[c] < vmin - _EPS:
            continue
        if gran and not _has_cheaper_neighbour(r, nr, c, nb, kk, inr, pos, val):
            continue
        e1 = -1
        e2 = -1
        e3 = -1
        d1 = np.inf
        d2 = np.inf
        d3 = np.inf
        ne = nr - 1 if not gran else 2 * kk
        for x in range(ne):
            if gran:
                v = nb[c, x // 2]
                if not inr[v]:
                    continue
                ea, eb = _edges_at(r, nr, pos, v)
                p = ea if x % 2 == 0 else eb
                if p < 0 or p == e1 or p == e2 or p == e3:
                    continue
            else:
                p = x
            d = tt[r[p], c] + tt[c, r[p + 1]] - tt[r[p], r[p + 1]]
            if d < d1:
                e3, d3 = e2, d2
                e2, d2 = e1, d1
                e1, d1 = p, d
            elif d < d2:
                e3, d3 = e2, d2
                e2, d2 = p, d
            elif d < d3:
                e3, d3 = p, d
        ni = nr - 2 if not gran else kk
        for x in range(ni):
            if gran:
                v = nb[c, x]  # c takes the place of one of its neighbours
                if not inr[v]:
                    continue
                i = pos[v]
                if i < 1 or i > nr - 2 or v == r[0]:
                    continue
            else:
                i = x + 1
            s = r[i]
            dv = val[c] - val[s]
            if dv < bdv - _EPS:
                continue
            a = r[i - 1]
            b = r[i + 1]
            saving = tt[a, s] + tt[s, b] - tt[a, b]
            ins = tt[a, c] + tt[c, b] - tt[a, b]
            pos_ = -2
            if e1 >= 0 and e1 != i - 1 and e1 != i:
                if d1 < ins:
                    ins, pos_ = d1, e1
            elif e2 >= 0 and e2 != i - 1 and e2 != i:
                if d2 < ins:
                    ins, pos_ = d2, e2
            elif e3 >= 0 and d3 < ins:
                ins, pos_ = d3, e3
            nt = t - saving + ins
            if not nt <= budget:
                continue
            if dv > bdv + _EPS or (dv > bdv - _EPS and nt < bt - _EPS * (1.0 + bt)):
                if dv > _EPS or nt < t - _EPS * (1.0 + t):
                    bdv, bt, bi, bj, bpos = dv, nt, i, c, pos_
        if bi >= 0:
            # a sweep: this outside station's best exchange applied now
            nr = _apply_replace(r, nr, inr, bi, bj, bpos)
            t = _time(r, nr, tt)
            if gran:
                _set_pos(r, nr, pos)
            vmin = _inner_min_value(r, nr, val)
            moved = True
            bdv, bt, bi = 0.0, t, -1
    return nr, t, moved


@njit(cache=True)
def _apply_replace(r, nr, inr, bi, bj, bpos):  # pragma: no cover
    """Put ``bj`` in place of ``r[bi]`` (``bpos`` -2) or at edge ``bpos``; returns nr."""
    s = r[bi]
    if bpos == -2:
        r[bi] = bj
    else:
        nr = _remove_at(r, nr, bi)
        p = bpos if bpos < bi else bpos - 1
        nr = _insert_at(r, nr, p, bj)
    inr[s] = False
    inr[bj] = True
    return nr


@njit(cache=True)
def _drop_ratio(r, i, tt, val, keep):  # pragma: no cover
    """Value per saved time of removing ``r[i]`` (inf: never removed - kept, or no saving)."""
    s = r[i]
    if keep[s]:
        return np.inf
    saving = tt[r[i - 1], s] + tt[s, r[i + 1]] - tt[r[i - 1], r[i + 1]]
    if not saving > 0.0:
        return np.inf
    return val[s] / saving


@njit(cache=True)
def _drop(r, nr, inr, tt, val, budget, t, keep):  # pragma: no cover
    """Remove the station of least value per saved time until the budget holds.

    Stations with ``keep`` set are never removed.  Returns (nr, t); ``t`` may
    still exceed the budget when nothing removable saves time.

    The ratios are kept per route position: a removal changes only those of
    its two neighbours, so each removal costs one pass over a flat array
    instead of a pass over the route's legs in the travel-time matrix (a
    kick that adds 15 far stations to a 350-station route drops dozens).
    The route time follows the savings and is summed afresh wherever the
    budget test is near its edge and at the end, so the removals and the
    returned time are those of summing the route after every removal.
    """
    if t <= budget:
        return nr, t
    ratio = np.empty(nr)
    ratio[0] = np.inf
    ratio[nr - 1] = np.inf
    for i in range(1, nr - 1):
        ratio[i] = _drop_ratio(r, i, tt, val, keep)
    tol = 1e-7 * (1.0 + abs(budget))
    n0 = nr
    while True:
        if t < budget - tol:
            break
        if t <= budget + tol:
            t = _time(r, nr, tt)
            if t <= budget:
                break
        bi = -1
        br = np.inf
        for i in range(1, nr - 1):
            if ratio[i] < br:
                br = ratio[i]
                bi = i
        if bi < 0:
            break
        s = r[bi]
        t -= tt[r[bi - 1], s] + tt[s, r[bi + 1]] - tt[r[bi - 1], r[bi + 1]]
        inr[s] = False
        nr = _remove_at(r, nr, bi)
        for k in range(bi, nr):
            ratio[k] = ratio[k + 1]
        if bi - 1 >= 1:
            ratio[bi - 1] = _drop_ratio(r, bi - 1, tt, val, keep)
        if bi <= nr - 2:
            ratio[bi] = _drop_ratio(r, bi, tt, val, keep)
    return nr, (_time(r, nr, tt) if nr < n0 else t)


@njit(cache=True)
def _local_search(r, nr, inr, allowed, tt, nb, pos, val, budget, fwd, bwd, buf, tabu, state,
                  ordered):  # pragma: no cover
    """Add and replace moves, then order moves, until none improves; returns (nr, t).

    The order moves (the costly scans) run only once the selection moves are
    stuck, and the loop ends when they no longer shorten the route;
    ``ordered`` says the route is already 2-opt / or-opt optimal.  A route
    that :func:`_tsp_opt` left and no selection move changed since is not
    scanned again (that scan could only confirm it: the loop ends as if it had
    run, ~30 us less per kick on a 50-station route).
    """
    if not ordered:
        _tsp_opt(r, nr, tt, fwd, bwd, buf, nb, inr, pos)
    t = _time(r, nr, tt)
    fresh = True  # the route is as the order moves left it
    for _ in range(10 * (allowed.shape[0] + 2)):
        n0 = nr
        nr, t = _add(r, nr, inr, allowed, tt, nb, pos, val, budget, t, tabu, 0.0, state)
        nr, t, ok = _replace(r, nr, inr, allowed, tt, nb, pos, val, budget, t)
        if ok:
            fresh = False
            continue
        if fresh and nr == n0:
            break  # add only inserts: nothing changed since the order moves
        if not _tsp_opt(r, nr, tt, fwd, bwd, buf, nb, inr, pos):
            break
        fresh = True
        t = _time(r, nr, tt)
    return nr, _time(r, nr, tt)

"""Compiled route search of the memetic planner ``de-ls`` (numba kernels): the kicks and the driver.

The moves themselves (and the random stream) are in :mod:`uuvplan.route.moves`;
this module holds the perturbation and the parallel iterated local search
(:func:`_ils`) that uses them.

A route is an ``int64`` array ``r[0:nr]`` (start first, goal last; a closed
tour lists the depot twice), its membership mask ``inr`` and its time ``t``.
Every move below computes the exact change of the route time (prefix sums
of the forward and backward leg times make 2-opt exact for asymmetric
times), so every route the search keeps is feasible.

Neighbourhoods, after the operators of the best orienteering heuristics:

* order: 2-opt and or-opt (chains of 1-3 stations, both orientations), the
  tour improvement of EA4OP (Kobeaga, Merino & Lozano 2018, "An efficient
  evolutionary algorithm for the orienteering problem", Comput. Oper. Res.
  90) and of the ILS of Vansteenwegen et al. (2009, "Iterated local search
  for the team orienteering problem with time windows", Comput. Oper. Res.
  36);
* selection: *add* (insert the most valuable station that fits at its
  cheapest position), *replace* (1-1 exchange of a route station for an
  outside one of more value, or of equal value for a shorter route), *drop*
  (EA4OP: remove the station of least value per saved time until the
  budget holds);
* granular neighbourhoods on large instances (Toth & Vigo 2003, see
  :func:`uuvplan.route.moves._near_insertion`): given neighbour lists ``nb`` (the nearest
  stations of each station, :func:`uuvplan.route.local_search.neighbour_lists`;
  none on small instances, which then scan every pair), add and replace
  try only the edges next to a neighbour of the station, 2-opt only the
  reversals that create an edge to a neighbour, or-opt only the edges next
  to a neighbour of the chain's ends, and add keeps every outside
  station's cheapest insertion between its insertions
  (:func:`uuvplan.route.moves._add_cached`); a move then costs O(k) per station instead of
  O(route length), which keeps a kick on a route of 500 stations in the
  milliseconds;
* tour improvement on large instances (:mod:`uuvplan.route.tour`): the
  order moves iterated by segment-local double bridges on every start
  route (and optionally on every trial route), the time it frees filled
  by the local search;
* perturbation (iterated local search): remove a chain of consecutive
  stations (the "shake" of Vansteenwegen et al. 2009), remove random
  stations, add random outside stations regardless of the budget, or
  combine the route with another search's best route: on a small instance
  add a chain of it (path relinking, Glover, Laguna & Marti 2000,
  "Fundamentals of scatter search and path relinking", Control Cybern. 29),
  on a granular one cross the two (EA4OP's crossover: the stations both
  share stay, each of the others with probability 1/2); added stations
  stay while the others are dropped by value per saved time (EA4OP's
  add-drop), a crossover's compete with the rest; removed stations are
  tabu while the route is refilled by a randomised value/time greedy (as
  in GRASP);
* acceptance: record-to-record travel (Dueck 1993) around the best route of
  the current start (a trial within ``accept`` of it becomes the current
  route), and a return to that best route after ``restart`` kicks without
  improvement.

Randomness comes from a splitmix64 stream (Steele, Lea & Flood 2014) whose
seed the caller draws from its ``numpy.random.Generator``; the kernels hold
no global random state, so concurrent planners (threads) do not interfere
and a seed gives the same route on every machine.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .moves import (  # the neighbourhoods (order, selection) and their basics
    _EPS,
    _add,
    _best_insertion,
    _drop,
    _insert_at,
    _local_search,
    _randint,
    _remove_at,
    _time,
    _tsp_opt,
    _value,
)
from .tour import _tour_ils

__all__: list[str] = []


# --------------------------------------------------------------------------- perturbation


@njit(cache=True)
def _perturb(r, nr, inr, allowed, ok, tt, nb, pos, val, budget, fwd, bwd, buf, tabu, keep, state,
             strength, kick_max, guide, ng):  # pragma: no cover
    """One ILS kick followed by a refill; returns (nr, t).  ``keep`` must be all False.

    Kinds: remove a chain, remove random stations, add random outside
    stations, and (with a guide route ``guide[:ng]``, ``ng > 2``) recombine
    with the guide.  On a small instance that adds a chain of the guide - a
    step of path relinking towards another elite route (Glover, Laguna &
    Marti 2000) that moves whole pieces of tour between the parallel
    searches.  On a granular instance it is EA4OP's crossover (Kobeaga et
    al. 2018): the stations both routes hold stay, each station only one of
    them holds with probability 1/2, and the drop then chooses among all of
    them.  There the routes differ by which areas they cover, spread over
    the whole tour (d657-gen2-50: 281 of 346 stations shared with EA4OP's
    route), which no chain of at most ``kick_max`` stations moves; on the 51
    OPLib instances of gens 2-4 with 400-1,000 nodes, seeds 1-2, the mean
    gap to EA4OP fell from 0.72 % to 0.39 %, and to 0.43 % with the smaller
    kick budget that pays for it (a crossover costs about 3.5 other kicks;
    ``DELSParams.large_scale``, docs/route.md).
    Small instances keep the chain: they are at the best known, and the
    mission's plans stay as they were.  Added stations (of a chain or a
    random addition) stay while the stations of least value per saved time
    make room (EA4OP's drop).  On a granular instance
    half of the random additions are a region instead: an outside station
    and its nearest outside stations (``nb``; ``ok`` marks the allowed
    ones).  A lone station far from the route costs a long detour and the
    drop that follows removes it again; a group of them pays for the detour,
    so a kick can carry the route into an area it did not reach (OPLib's
    clustered p654-gen3-50: an unvisited cluster is out of every granular
    add's reach, seeds 1-2 gave 21603 and 22067 against EA4OP's 24130
    without regions, 24366 and 24121 with them); the scattered half keeps
    the single far stations that open a distant area one at a time.
    """
    inner = nr - 2
    for k in range(tabu.shape[0]):
        tabu[k] = False
    kind = _randint(state, 4 if ng > 2 else 3)
    if inner < 1 and kind < 2:
        kind = 2
    if kind == 0:
        # remove a chain of consecutive stations
        ln = 1 + _randint(state, min(max(1, min(inner, int(strength * inner) + 1)), kick_max))
        start = 1 + _randint(state, inner - ln + 1)
        for _ in range(ln):
            s = r[start]
            inr[s] = False
            tabu[s] = True
            nr = _remove_at(r, nr, start)
            if start >= nr - 1:
                break
    elif kind == 1:
        # remove random stations
        ln = 1 + _randint(state, min(max(1, min(inner, int(strength * inner) + 1)), kick_max))
        for _ in range(ln):
            if nr <= 2:
                break
            i = 1 + _randint(state, nr - 2)
            s = r[i]
            inr[s] = False
            tabu[s] = True
            nr = _remove_at(r, nr, i)
    else:
        added = 0
        if kind == 2:
            # add random outside stations regardless of the budget (granular: half the
            # time a region around one of them)
            ln = 1 + _randint(state, min(max(1, int(strength * (inner + 2)) + 1), kick_max))
            gran = nb.shape[1] > 0 and _randint(state, 2) == 0
            c0 = allowed[_randint(state, allowed.shape[0])]
            if gran:
                for _ in range(8):  # the region's centre: an outside station, if one is drawn
                    if not inr[c0]:
                        break
                    c0 = allowed[_randint(state, allowed.shape[0])]
            for q in range(ln if not gran else nb.shape[1] + 1):
                if gran:
                    if added >= ln:
                        break
                    c = c0 if q == 0 else nb[c0, q - 1]
                    if not ok[c]:
                        continue
                else:
                    c = c0 if q == 0 else allowed[_randint(state, allowed.shape[0])]
                if inr[c]:
                    continue
                at, d = _best_insertion(r, nr, c, tt)
                if at < 0 or not d < np.inf:
                    continue
                nr = _insert_at(r, nr, at, c)
                inr[c] = True
                keep[c] = True  # the new stations stay; the old ones make room
                added += 1
        else:
            gin = ng - 2
            cross = nb.shape[1] > 0
            if cross:
                # recombination on a granular instance (EA4OP's crossover): the stations
                # both routes share stay, each of the others with probability 1/2
                for k in range(1, ng - 1):
                    keep[guide[k]] = True  # for now: marks the guide's stations
                w = 1  # one compacting pass (a removal each would shift the tail each time)
                for i in range(1, nr - 1):
                    s = r[i]
                    if not keep[s] and _randint(state, 2) == 0:
                        inr[s] = False
                        tabu[s] = True
                    else:
                        r[w] = s
                        w += 1
                r[w] = r[nr - 1]
                nr = w + 1
                for k in range(1, ng - 1):
                    keep[guide[k]] = False
                start, ln = 1, gin
            else:
                # add a chain of the guide route
                ln = 1 + _randint(state, min(max(1, min(gin, int(strength * gin) + 1)), kick_max))
                start = 1 + _randint(state, gin - ln + 1)
            for k in range(start, start + ln):
                c = guide[k]
                if inr[c] or (cross and _randint(state, 2) == 0):
                    continue
                at, d = _best_insertion(r, nr, c, tt)
                if at < 0 or not d < np.inf:
                    continue
                nr = _insert_at(r, nr, at, c)
                inr[c] = True
                keep[c] = not cross  # a chain stays; a child's stations all compete
                added += 1
        ordered = False
        if added > 0:
            _tsp_opt(r, nr, tt, fwd, bwd, buf, nb, inr, pos)
            t = _time(r, nr, tt)
            n1 = nr
            nr, t = _drop(r, nr, inr, tt, val, budget, t, keep)
            for q in range(allowed.shape[0]):
                keep[allowed[q]] = False
            if not t <= budget:
                return nr, t
            # nothing dropped: the route is as _tsp_opt left it, and a second call
            # could only scan it again without a move (the same routes either way)
            ordered = nr == n1
        if not ordered:
            _tsp_opt(r, nr, tt, fwd, bwd, buf, nb, inr, pos)
    t = _time(r, nr, tt)
    n0 = nr
    nr, t = _add(r, nr, inr, allowed, tt, nb, pos, val, budget, t, tabu, 0.5, state)
    for k in range(tabu.shape[0]):
        tabu[k] = False
    if nr == n0 and kind >= 2:
        return _local_search(r, nr, inr, allowed, tt, nb, pos, val, budget, fwd, bwd, buf, tabu, state,
                             True)
    return _local_search(r, nr, inr, allowed, tt, nb, pos, val, budget, fwd, bwd, buf, tabu, state,
                         False)


@njit(cache=True)
def _positions(n, nb):  # pragma: no cover
    """The moves' station-position array; on a granular instance with room for the
    don't-look memory of the order moves (:func:`uuvplan.route.moves._dl_mark`), no
    neighbours remembered yet."""
    if nb.shape[1] == 0:
        return np.zeros(n, dtype=np.int64)
    pos = np.zeros(5 * n, dtype=np.int64)
    for k in range(n, 3 * n):
        pos[k] = -1
    return pos


@njit(cache=True)
def _better(v, t, bv, bt):  # pragma: no cover
    return v > bv + _EPS * (1.0 + abs(bv)) or (v > bv - _EPS * (1.0 + abs(bv))
                                               and t < bt - _EPS * (1.0 + bt))


@njit(cache=True)
def _ils(routes, lengths, allowed, tt, nb, val, budget, closed, ub, iters, stall_max,
         restart, strength, kick_max, acc, fill, value_stall, tour_start, tour_kicks, tour_seg,
         seed, out):  # pragma: no cover
    """Parallel iterated local searches from the given start routes; best route into ``out``.

    Every start (row of ``routes``, ``lengths[s]`` entries, feasible) gets a
    local search and then up to ``iters`` kicks; the starts take turns, one
    kick each, and a kick may pull a chain of another start's best route
    into the route (path relinking).  A start stops after ``stall_max``
    kicks in a row without a better best route; all stop once a route
    reaches the upper bound ``ub`` of the value.  ``strength`` is the
    largest share of the route a kick removes or adds, ``kick_max`` the
    most stations it removes or adds; ``nb`` the neighbour lists of the
    granular moves (no columns: full scans); ``fill`` > 0 fills every start
    by the randomised value / time greedy of :func:`_add` with that noise
    before its first local search; ``acc[s]`` the
    record-to-record tolerance of start ``s`` (a share of its best value); after
    ``restart`` kicks without improvement a start returns to its best
    route.  With ``value_stall`` only more value resets a start's stall
    count (a shorter route of the same value still becomes its best).
    With a granular neighbourhood, ``tour_start`` > 0 and ``tour_kicks`` > 0
    iterate the order moves (:func:`uuvplan.route.tour._tour_ils`, double
    bridges of up to ``tour_seg`` stations): ``tour_start`` kicks on every
    start route after its first local search and on the best route at the
    end, ``tour_kicks`` on every trial route after its kick, each followed
    by the local search when the tour got shorter (the time it frees takes
    more stations).
    Returns (length, time, value, kicks).
    """
    n = tt.shape[0]
    cap = out.shape[0]
    ns = routes.shape[0]
    state = np.empty(1, dtype=np.uint64)
    state[0] = np.uint64(seed)
    fwd = np.zeros(cap + 1)
    bwd = np.zeros(cap + 1)
    buf = np.empty(cap + 1, dtype=np.int64)
    tabu = np.zeros(n, dtype=np.bool_)
    pos = _positions(n, nb)
    keep = np.zeros(n, dtype=np.bool_)
    ok = np.zeros(n, dtype=np.bool_)  # the allowed stations, as a mask
    for q in range(allowed.shape[0]):
        ok[allowed[q]] = True
    trial = np.empty(cap, dtype=np.int64)
    save = np.empty(cap, dtype=np.int64)
    gran = nb.shape[1] > 0
    inr_tr = np.zeros(n, dtype=np.bool_)
    cur = np.empty((ns, cap), dtype=np.int64)
    inr_cur = np.zeros((ns, n), dtype=np.bool_)
    cn = np.zeros(ns, dtype=np.int64)
    ct = np.zeros(ns)
    cv = np.zeros(ns)
    lb = np.empty((ns, cap), dtype=np.int64)  # best route of every start
    ln = np.zeros(ns, dtype=np.int64)
    lt = np.zeros(ns)
    lv = np.zeros(ns)
    stall = np.zeros(ns, dtype=np.int64)
    since = np.zeros(ns, dtype=np.int64)
    best_n = 0
    best_t = 1e300
    best_v = -1e300
    for s in range(ns):
        nr = lengths[s]
        for k in range(nr):
            cur[s, k] = routes[s, k]
            inr_cur[s, cur[s, k]] = True
        if fill > 0.0:
            nr, _ = _add(cur[s], nr, inr_cur[s], allowed, tt, nb, pos, val, budget,
                         _time(cur[s], nr, tt), tabu, fill, state)
        nr, t = _local_search(cur[s], nr, inr_cur[s], allowed, tt, nb, pos, val, budget, fwd, bwd, buf,
                              tabu, state, False)
        if gran and tour_start > 0:
            t2 = _tour_ils(cur[s], nr, tt, fwd, bwd, buf, save, nb, inr_cur[s], pos, state,
                           tour_start, tour_seg)
            if t2 < t - _EPS * (1.0 + t):
                nr, t = _local_search(cur[s], nr, inr_cur[s], allowed, tt, nb, pos, val, budget,
                                      fwd, bwd, buf, tabu, state, True)
        v = _value(cur[s], nr, val, closed)
        cn[s], ct[s], cv[s] = nr, t, v
        ln[s], lt[s], lv[s] = nr, t, v
        for k in range(nr):
            lb[s, k] = cur[s, k]
        if _better(v, t, best_v, best_t):
            best_n, best_t, best_v = nr, t, v
            for k in range(nr):
                out[k] = cur[s, k]
    total = 0
    for _ in range(iters):
        active = 0
        for s in range(ns):
            if stall[s] >= stall_max or best_v >= ub - _EPS * (1.0 + abs(ub)):
                continue
            active += 1
            total += 1
            m = cn[s]
            for k in range(m):
                trial[k] = cur[s, k]
            for k in range(n):
                inr_tr[k] = inr_cur[s, k]
            g = s
            if ns > 1:
                g = (s + 1 + _randint(state, ns - 1)) % ns
            tn, tt_ = _perturb(trial, m, inr_tr, allowed, ok, tt, nb, pos, val, budget, fwd, bwd, buf, tabu,
                               keep, state, strength, kick_max, lb[g], ln[g] if g != s else 0)
            if not tt_ <= budget:
                stall[s] += 1
                continue
            if gran and tour_kicks > 0:
                t2 = _tour_ils(trial, tn, tt, fwd, bwd, buf, save, nb, inr_tr, pos, state,
                               tour_kicks, tour_seg)
                if t2 < tt_ - _EPS * (1.0 + tt_):
                    tn, tt_ = _local_search(trial, tn, inr_tr, allowed, tt, nb, pos, val, budget,
                                            fwd, bwd, buf, tabu, state, True)
            tv = _value(trial, tn, val, closed)
            if _better(tv, tt_, lv[s], lt[s]):
                if not value_stall or tv > lv[s] + _EPS * (1.0 + abs(lv[s])):
                    stall[s] = 0
                else:
                    stall[s] += 1
                ln[s], lt[s], lv[s] = tn, tt_, tv
                for k in range(tn):
                    lb[s, k] = trial[k]
                since[s] = 0
                if _better(tv, tt_, best_v, best_t):
                    best_n, best_t, best_v = tn, tt_, tv
                    for k in range(tn):
                        out[k] = trial[k]
            else:
                stall[s] += 1
                since[s] += 1
            if tv >= cv[s] - _EPS * (1.0 + abs(cv[s])) or tv >= lv[s] * (1.0 - acc[s]):
                cn[s], ct[s], cv[s] = tn, tt_, tv
                for k in range(tn):
                    cur[s, k] = trial[k]
                for k in range(n):
                    inr_cur[s, k] = inr_tr[k]
            if since[s] >= restart:
                since[s] = 0
                cn[s], ct[s], cv[s] = ln[s], lt[s], lv[s]
                for k in range(n):
                    inr_cur[s, k] = False
                for k in range(ln[s]):
                    cur[s, k] = lb[s, k]
                    inr_cur[s, cur[s, k]] = True
        if active == 0:
            break
    if gran and tour_start > 0 and best_n > 0:
        # the best route's tour once more (its last kicks ordered it locally only)
        for k in range(n):
            inr_tr[k] = False
        for k in range(best_n):
            trial[k] = out[k]
            inr_tr[trial[k]] = True
        t2 = _tour_ils(trial, best_n, tt, fwd, bwd, buf, save, nb, inr_tr, pos, state,
                       tour_start, tour_seg)
        if t2 < best_t - _EPS * (1.0 + best_t):
            tn, tt_ = _local_search(trial, best_n, inr_tr, allowed, tt, nb, pos, val, budget,
                                    fwd, bwd, buf, tabu, state, True)
            tv = _value(trial, tn, val, closed)
            if tt_ <= budget and _better(tv, tt_, best_v, best_t):
                best_n, best_t, best_v = tn, tt_, tv
                for k in range(tn):
                    out[k] = trial[k]
    return best_n, best_t, best_v, total


@njit(cache=True)
def _improve(routes, lengths, allowed, tt, nb, val, budget, seed):  # pragma: no cover
    """Local search (no kicks) on every row of ``routes`` in place; returns the times."""
    n = tt.shape[0]
    cap = routes.shape[1]
    state = np.empty(1, dtype=np.uint64)
    state[0] = np.uint64(seed)
    fwd = np.zeros(cap + 1)
    bwd = np.zeros(cap + 1)
    buf = np.empty(cap + 1, dtype=np.int64)
    pos = _positions(n, nb)
    tabu = np.zeros(n, dtype=np.bool_)
    inr = np.zeros(n, dtype=np.bool_)
    times = np.zeros(routes.shape[0])
    for s in range(routes.shape[0]):
        for k in range(n):
            inr[k] = False
        for k in range(lengths[s]):
            inr[routes[s, k]] = True
        nr, t = _local_search(routes[s], lengths[s], inr, allowed, tt, nb, pos, val, budget, fwd, bwd,
                              buf, tabu, state, False)
        lengths[s] = nr
        times[s] = t
    return times

"""Tour improvement of the large-instance route search: an iterated 2-opt / or-opt (numba).

The order moves of :mod:`uuvplan.route.moves` (granular 2-opt and or-opt
with don't-look bits) stop at a local optimum of the tour, a few per cent
longer than the best tour through the same stations on routes of several
hundred stations; in the orienteering problem those per cent are budget
that more stations could use.  :func:`_tour_ils` iterates them: a
*segment-local double bridge* (Martin, Otto & Felten 1991, "Large-step
Markov chains for the traveling salesman problem", Complex Systems 5; the
local variant of Johnson & McGeoch 1997, "The traveling salesman problem:
a case study in local optimization") exchanges two adjacent segments of
the route, the order moves repair the tour around the four changed edges
(only the stations whose neighbours changed are awake), and the result is
kept when it is shorter, else the route goes back.  The start and the goal
stay at the ends; the kick keeps the tour's direction, so it is exact for
asymmetric times as well.
"""

from __future__ import annotations

from numba import njit

from .moves import _EPS, _dl_store, _randint, _time, _tsp_opt

__all__: list[str] = []


@njit(cache=True)
def _double_bridge(r, nr, buf, p1, p2, p3):  # pragma: no cover
    """``r[p1:p2]`` and ``r[p2:p3]`` change places (A B C D -> A C B D), in place via ``buf``."""
    m = 0
    for k in range(p2, p3):
        buf[m] = r[k]
        m += 1
    for k in range(p1, p2):
        buf[m] = r[k]
        m += 1
    for k in range(m):
        r[p1 + k] = buf[k]


@njit(cache=True)
def _tour_ils(r, nr, tt, fwd, bwd, buf, save, nb, inr, pos, state, kicks, seg):  # pragma: no cover
    """Shorten the route ``r[:nr]`` by ``kicks`` segment-local double bridges; returns its time.

    The route must be a local optimum of :func:`uuvplan.route.moves._tsp_opt`
    (granular, with the don't-look memory in ``pos``); its stations and ends
    stay, only their order changes.  Each kick exchanges two adjacent
    segments of 1 to ``seg`` stations at a random place, runs the order
    moves and keeps the route when it is shorter (then the memory holds it),
    else restores it from ``save`` (``save.shape[0] >= nr``).
    """
    t = _time(r, nr, tt)
    n = tt.shape[0]
    if nr < 6 or kicks <= 0:
        return t
    for _ in range(kicks):
        span = nr - 2  # the inner stations r[1 .. nr-2]
        l1 = 1 + _randint(state, min(seg, span // 3))
        l2 = 1 + _randint(state, min(seg, span // 3))
        p1 = 1 + _randint(state, span - l1 - l2 + 1)
        p2 = p1 + l1
        p3 = p2 + l2
        for k in range(nr):
            save[k] = r[k]
        _double_bridge(r, nr, buf, p1, p2, p3)
        _tsp_opt(r, nr, tt, fwd, bwd, buf, nb, inr, pos)
        t2 = _time(r, nr, tt)
        if t2 < t - _EPS * (1.0 + t):
            t = t2
        else:
            for k in range(nr):
                r[k] = save[k]
            _dl_store(r, nr, pos, n)
    return t

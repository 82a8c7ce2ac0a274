"""DE route planners: ``de`` (paper-faithful) and ``de-ls`` (memetic).

``de`` is the paper's base-layer planner (Fig. 5): DE over priority vectors
(one key per candidate station, see :mod:`uuvplan.route.decode`) with the
paper's donor mutation (eq. 17-18) and crossover (eq. 19), each vector
decoded into a feasible route and scored by ``C_R``
(:mod:`uuvplan.route.problem`).

``de-ls`` is a memetic algorithm in two phases.  (1) The same DE over
priority vectors, shorter, where after every generation the best and two
random individuals are decoded, improved by the compiled local search
(2-opt, or-opt, add, replace; :mod:`uuvplan.route.moves`) and written back as
keys (Lamarckian).  (2) Parallel iterated local searches (:func:`uuvplan.route.ils._ils`)
from routes decoded from fresh random priority vectors (and a warm start's
route), taking turns: kicks that remove a chain of stations, remove random
stations, add random stations, or add a chain of another search's best
route (path relinking), the added stations staying while those of least
value per saved time make room; each followed by a randomised refill and
the local search, with record-to-record acceptance and restarts from the
search's best route; the DE's best route competes at the end.  Both phases
stop at the value's upper bound (every station that fits on its own).
On small instances phase (2) starts with a race (:meth:`MemeticSearch._race`):
many random starts search alone for a few kicks, and the best distinct ones go
on to the parallel searches, which stop after ``stall`` kicks without more
value.

On large instances (over :data:`~uuvplan.route.local_search.GRANULAR_MIN`
stations; a first plan over :data:`~uuvplan.route.local_search.FULL_FIRST_MAX`) the moves are granular (neighbour lists, see
:mod:`uuvplan.route.ils`), phase 1 is skipped, the starts of a first plan are the
routes of coarsened instances (``coarse_starts`` of them, :mod:`uuvplan.route.coarse`:
which areas the tour covers, and in which order, decided on clusters of stations;
the others the base path, the last :data:`ANCHORED_STARTS` of them through a
random anchor region, :func:`_anchored`), each filled by a randomised value / time
greedy, a kick removes or adds at most
:data:`KICK_MAX` stations, the kick budget and the acceptance tolerance
shrink as ``GRANULAR_MIN / n``, there is no race, a shorter route of the same
value resets the stall count, every start's tour is shortened by an iterated
2-opt / or-opt (``tour_start`` double bridges, :mod:`uuvplan.route.tour`)
before the kicks, and a warm-started re-plan searches from the
repaired previous plan alone (:func:`_repair`).
Design after Kobeaga, Merino & Lozano (2018, EA4OP: add / drop / 2-opt)
and the iterated local search of Vansteenwegen et al. (2009); see
:mod:`uuvplan.route.ils` for the references.  Every random choice comes from
the caller's ``numpy.random.Generator`` (the compiled search takes a seed
drawn from it).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import UuvplanError
from uuvplan.optim.de import DEParams, DifferentialEvolution, minimize
from uuvplan.route.coarse import coarse_start
from uuvplan.route.decode import decode_costs, decode_population, encode_route
from uuvplan.route.ils import _ils
from uuvplan.route.local_search import FULL_FIRST_MAX, GRANULAR_MIN, improve_routes, neighbour_lists
from uuvplan.route.problem import RouteProblem, RouteResult

__all__ = ["DELS_DEFAULTS", "DE_DEFAULTS", "SOLVE_DEFAULTS", "DELSParams", "MemeticSearch", "plan_de",
           "plan_de_ls", "with_time_limit"]

log = logging.getLogger(__name__)

#: Paper settings: 200 generations (Sec. V, Fig. 11).
DE_DEFAULTS = DEParams(pop_size=40, scale=0.7, crossover=0.9, strategy="paper",
                       max_generations=200)
#: DE phase of ``de-ls``: the local search does most of the work, so a short run.
# No wall-clock limit by default: a time limit that binds makes the result depend on the
# machine's load, and the same seed must give the same route on any executor.
DELS_DE_DEFAULTS = DEParams(pop_size=20, scale=0.7, crossover=0.3, strategy="paper",
                            max_generations=30, stall_generations=10)


@dataclass(frozen=True)
class DELSParams:
    """Settings of the memetic planner ``de-ls``.

    Parameters
    ----------
    de : DEParams
        The DE phase (its ``time_limit`` [s], if any, bounds the whole run).
    starts : int
        Parallel iterated local searches, each from a route decoded from a
        fresh random priority vector (they take turns and relink, see
        :func:`uuvplan.route.ils._ils`).
    kicks : int
        Most kicks (perturbation + local search) per start (on large
        instances times ``GRANULAR_MIN / n``, as is ``accept``).
    stall : int
        A start ends after this many kicks in a row without a better route
        (small instances: without more value; a shorter route of the same
        value is kept but does not reset the count - on OPLib gen1, where
        every station is worth 1, such routes kept the searches going for
        thousands of kicks after their last gain).
    restart : int
        Kicks without improvement after which the search returns to the
        start's best route.
    strength : float
        Largest share of the route one kick removes or adds, in (0, 1]
        (on large instances at most :data:`KICK_MAX` stations).
    accept : float
        Record-to-record tolerance: a trial within this share of the start's
        best value becomes the current route, in [0, 1); the starts spread
        their tolerances around it (a portfolio, see :func:`_tolerances`).
    race : int
        Small instances (no granular neighbourhood): this many random start
        routes each get ``race_kicks`` kicks on their own first, and the
        ``starts`` best of them (distinct routes) go on to the parallel
        searches; their kicks count against the budget, each of the
        ``starts`` gets ``kicks - race * race_kicks / starts``.  At most
        ``starts`` turns the race off (large instances never race).
    race_kicks : int
        Kicks of every race start.
    large_starts : int
        Parallel searches on large instances (over ``GRANULAR_MIN`` allowed
        stations, a first plan over ``FULL_FIRST_MAX``) instead of ``starts``: a kick there changes a small share
        of the route, so a few long searches gain more than many short ones.
    large_scale : float
        Kick budget per start on large instances: ``kicks * (GRANULAR_MIN /
        n) ** large_scale`` for ``n`` allowed stations, in [0, 1] (1: the cost
        of the search about flat in ``n``; 0: the full ``kicks``), times
        ``(KICK_KNEE / n) ** 0.5`` above :data:`KICK_KNEE` stations; a
        warm-started re-plan, which searches from the previous plan alone,
        keeps ``kicks * GRANULAR_MIN / n``.
    tour_start : int
        Large instances: iterations of the tour improvement
        (:func:`uuvplan.route.tour._tour_ils`, a double bridge and the
        granular 2-opt / or-opt) on every start route after its first local
        search and on the best route at the end, the local search filling
        the time it frees (a warm-started
        re-plan: ``tour_start * GRANULAR_MIN / n`` on the repaired plan, which
        was improved before).  0: none.  The default holds the 1,000-station
        scenario's first plan at its time (``benchmarks/scale_benchmark.py``,
        seeds 1-3, CPU: 4.0 s before, 4.1 s with 1,000, 4.8 s with 2,000).
    tour_kicks : int
        Large instances: iterations of the tour improvement on every trial
        route after its kick (each followed by the local search when the
        tour got shorter).  0 (default): none; it costs about as much as the
        kick itself per ~20 iterations (see ``docs/route.md``).
    tour_seg : int
        Longest segment (stations) a double bridge of the tour improvement
        moves, >= 1.
    coarse_starts : int
        Large instances, first plans: this many of the ``large_starts``
        starts (the first ones, before the anchored) begin at the route of
        the coarsened instance instead (:func:`uuvplan.route.coarse.coarse_start`:
        clusters of about 8 stations solved as a small orienteering problem,
        each from its own clustering); 0: none.
    large_kicks : int, optional
        Kicks per start on large instances before the scaling by ``large_scale``
        (None: ``kicks``); their ``stall`` and ``restart`` scale with
        ``large_kicks / kicks``.  A one-shot solve (:data:`SOLVE_DEFAULTS`)
        spends half the kicks, each trial with 20 ``tour_kicks``, where
        ``tour_cover`` allows.
    tour_cover : float
        Large first plans: ``tour_kicks`` and ``large_kicks`` apply only where
        the start routes hold on average at least this share of the allowed
        stations, in [0, 1] (0: always, on re-plans too; a re-plan never uses
        ``large_kicks``).
    """

    de: DEParams = field(default_factory=lambda: DELS_DE_DEFAULTS)
    starts: int = 5
    kicks: int = 1000
    stall: int = 600
    restart: int = 300
    strength: float = 0.3
    accept: float = 0.05
    race: int = 20
    race_kicks: int = 50
    large_starts: int = 5
    large_scale: float = 0.3
    tour_start: int = 1000
    tour_kicks: int = 0
    tour_seg: int = 30
    coarse_starts: int = 5
    large_kicks: int | None = None
    tour_cover: float = 0.0

    def __post_init__(self) -> None:
        if self.large_kicks is not None and (int(self.large_kicks) != self.large_kicks
                                             or self.large_kicks < 1):
            raise UuvplanError(f"large_kicks must be an integer >= 1 or None, got "
                               f"{self.large_kicks!r}")
        if not isinstance(self.de, DEParams):
            raise UuvplanError(f"de must be DEParams, got {type(self.de).__name__}")
        for name in ("starts", "kicks", "stall", "restart", "race", "race_kicks", "large_starts",
                     "tour_start", "tour_kicks", "tour_seg", "coarse_starts"):
            v = getattr(self, name)
            low = 1 if name in ("starts", "stall", "restart", "large_starts", "tour_seg") else 0
            if int(v) != v or v < low:
                raise UuvplanError(f"{name} must be an integer >= {low}, got {v!r}")
        if not 0.0 < self.strength <= 1.0:
            raise UuvplanError(f"strength must be in (0, 1], got {self.strength!r}")
        if not 0.0 <= self.accept < 1.0:
            raise UuvplanError(f"accept must be in [0, 1), got {self.accept!r}")
        if not 0.0 <= self.tour_cover <= 1.0:
            raise UuvplanError(f"tour_cover must be in [0, 1], got {self.tour_cover!r}")
        if not 0.0 <= self.large_scale <= 1.0:
            raise UuvplanError(f"large_scale must be in [0, 1], got {self.large_scale!r}")


#: Most stations one kick removes or adds on instances with a granular neighbourhood
#: (over ``GRANULAR_MIN`` stations): ``strength`` of a 1,000-station route would remove
#: hundreds, and every one of them costs a scan of the outside stations to refill.
KICK_MAX = 30

#: Allowed stations above which the kick budget per start of a first plan falls as
#: ``(KICK_KNEE / n) ** 0.5`` (a kick costs about O(n) there, so the search time grows as
#: about ``sqrt(n)``): with ``large_scale`` 0.2, 600 held OPLib's 1,000-node instances at
#: 514 kicks a start (663 with 1,000: dsj1000-gen3-50 took 10.5 s of CPU on a loaded
#: machine, 5.6 s with the former ``large_scale`` 0.5 and 358 kicks) and 7,397 nodes
#: within 60 s; with the crossover kicks and ``large_scale`` 0.3, 1,000 stations get 418.
KICK_KNEE = 600

#: Noise of the randomised greedy that fills the starts of large instances (see ``_ils``).
FILL_NOISE = 0.5

#: Memetic settings (``de-ls``): :func:`uuvplan.route.plan_route`'s and the mission's.
DELS_DEFAULTS = DELSParams()

#: Settings of a one-shot solve (``uuvplan op solve``, ``benchmarks/oplib_benchmark.py``):
#: seven coarse starts on a large instance instead of five.  A mission plans once and then
#: re-plans at every station, and its first plan of 1,000 stations keeps its time with
#: :data:`DELS_DEFAULTS` (issue 27, target 4); a single solve has its 10 s: on OPLib's 244
#: instances of up to 1,000 nodes the two starts more cost about a fifth more CPU on the large
#: ones for more runs at or above EA4OP's score (docs/route.md).  Each trial route of a large
#: instance whose start routes hold two thirds of the stations or more also gets 20
#: iterations of the tour improvement, for half the kicks: on such high budgets (OPLib gen4
#: with limits of 70-95 %: 80-98 % of the stations in the route) the tour decides: the local
#: search leaves it nearly 3-opt optimal yet some tenths of a per cent longer than LKH-3's
#: (docs/route.md, "The tour on every trial").  Small instances (where
#: ``starts`` counts) run the same search as with :data:`DELS_DEFAULTS`.
SOLVE_DEFAULTS = replace(DELS_DEFAULTS, large_starts=7, coarse_starts=7, large_kicks=500,
                         tour_kicks=20, tour_cover=2 / 3)

#: Settings of the search of a large instance's coarse instance (:mod:`uuvplan.route.coarse`):
#: a short one, its route only sets the areas and their order.
COARSE_PARAMS = DELSParams(de=replace(DELS_DE_DEFAULTS, max_generations=10, stall_generations=5),
                           starts=3, kicks=100, stall=60, race=0)


def _solve_coarse(problem: RouteProblem, rng: np.random.Generator) -> list[int]:
    return list(plan_de_ls(problem, rng, COARSE_PARAMS).route)


@dataclass(frozen=True)
class _Setup:
    base: NDArray[np.int64]
    cand: NDArray[np.int64]
    values: NDArray[np.float64]
    tt: NDArray[np.float64]
    base_time: float


def _setup(problem: RouteProblem) -> _Setup | RouteResult:
    base, t_min = problem.shortest_path()
    if not t_min <= problem.budget:
        need = "the goal is unreachable" if math.isinf(t_min) else f"at least {t_min:.6g} s"
        return RouteResult(
            route=[], value=0.0, time=t_min, cost=math.inf, feasible=False,
            message=f"infeasible: start {problem.start} -> goal {problem.goal} needs {need}, "
            f"the budget is {problem.budget:.6g} s; raise the budget or move the goal",
        )
    inner = set(base[1:-1])
    cand = np.array([c for c in problem.candidates.tolist() if c not in inner], dtype=np.int64)
    return _Setup(np.asarray(base, dtype=np.int64), cand, problem.effective_values,
                  np.ascontiguousarray(problem.travel_time), t_min)


def _finish(problem: RouteProblem, route: list[int], method: str, **kw: object) -> RouteResult:
    """Build a result; drop stations should rounding ever push the time over budget."""
    route = list(route)
    while problem.route_time(route) > problem.budget and len(route) > 2:
        # remove the station whose removal saves the most time (never start / goal)
        tt = problem.travel_time
        saves = [tt[route[k - 1], route[k]] + tt[route[k], route[k + 1]] - tt[route[k - 1], route[k + 1]]
                 for k in range(1, len(route) - 1)]
        route.pop(1 + int(np.argmax(saves)))
    why = problem.check_route(route)
    if why is not None:  # pragma: no cover - a bug, not a user error
        raise RuntimeError(f"planner produced an invalid route: {why}")
    value, t = problem.route_value(route), problem.route_time(route)
    return RouteResult(route=route, value=value, time=t, cost=float(problem.cost_of(value, t)),
                       feasible=True, method=method, **kw)  # type: ignore[arg-type]


def _initial(setup: _Setup, warm_start: RouteResult | None, pop_size: int,
             rng: np.random.Generator) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """Warm-start population (columns mapped by station) and x0 from a previous result."""
    if warm_start is None:
        return None, None
    m = setup.cand.shape[0]
    init = None
    if warm_start.population is not None and len(warm_start.population_stations):
        old = np.atleast_2d(np.asarray(warm_start.population, dtype=float))
        col = {s: k for k, s in enumerate(warm_start.population_stations)}
        rows = min(old.shape[0], pop_size)
        init = rng.random((rows, m))
        for k, s in enumerate(setup.cand.tolist()):
            if s in col:
                init[:, k] = old[:rows, col[s]]
    x0 = encode_route(list(warm_start.route), setup.cand) if warm_start.route else None
    return init, x0


def _prepare(problem: RouteProblem, method: str, t0: float) -> _Setup | RouteResult:
    """The setup, or the final result when there is nothing to search."""
    setup = _setup(problem)
    if isinstance(setup, RouteResult):
        setup.method = method
        setup.wall_time = time.perf_counter() - t0
        return setup
    if setup.cand.shape[0] == 0:
        res = _finish(problem, setup.base.tolist(), method, message="no candidate station")
        res.wall_time = time.perf_counter() - t0
        return res
    return setup


def _run(problem: RouteProblem, rng: np.random.Generator, params: DEParams,
         warm_start: RouteResult | None, method: str) -> RouteResult:
    """The paper's DE (``de``)."""
    t0 = time.perf_counter()
    s = _prepare(problem, method, t0)
    if isinstance(s, RouteResult):
        return s
    m = s.cand.shape[0]

    terms = problem.cost_terms()

    def cost(keys: NDArray[np.float64]) -> NDArray[np.float64]:
        return decode_costs(keys, s.cand, s.tt, s.base, problem.budget, s.values, terms)

    init, x0 = _initial(s, warm_start, params.pop_size, rng)
    res = minimize(cost, np.zeros(m), np.ones(m), params, rng, init_population=init, x0=x0)
    routes, lengths, _, _ = decode_population(res.x[None, :], s.cand, s.tt, s.base,
                                              problem.budget, s.values)
    best = routes[0, : lengths[0]].tolist()
    history = res.history.tolist()
    out = _finish(problem, best, method, history=history,
                  n_evaluations=res.n_evaluations, population=res.population.copy(),
                  population_stations=s.cand.tolist(),
                  message=f"DE stopped: {res.stop_reason} after {res.n_generations} generations")
    if history and out.cost < history[-1]:
        out.history = [*history, out.cost]
    out.wall_time = time.perf_counter() - t0
    return out


def _value_bound(problem: RouteProblem, s: _Setup, allowed: NDArray[np.int64]) -> float:
    """Upper bound of a route's value: start, goal and every station that fits on its own."""
    tt = s.tt
    alone = tt[problem.start, allowed] + tt[allowed, problem.goal]
    ub = float(s.values[allowed[alone <= problem.budget]].sum()) + float(s.values[problem.start])
    if problem.goal != problem.start:
        ub += float(s.values[problem.goal])
    return ub


def _repair(problem: RouteProblem, route: list[int]) -> list[int]:
    """A previous plan made a route of ``problem``: its stations that may still be visited
    (in order, after the new start if the old route passed it), between the new start and
    the goal, stations of least value per saved time dropped until the budget holds."""
    if problem.start in route[1:-1]:
        route = route[route.index(problem.start) + 1:]
    ok = set(problem.candidates.tolist())
    inner = [s for s in route if s in ok]
    out = [problem.start, *dict.fromkeys(inner), problem.goal]
    tt, val = problem.travel_time, problem.effective_values
    while len(out) > 2 and not problem.route_time(out) <= problem.budget:
        a, s, b = np.array(out[:-2]), np.array(out[1:-1]), np.array(out[2:])
        saving = tt[a, s] + tt[s, b] - tt[a, b]
        ratio = np.where(saving > 0, val[s] / np.maximum(saving, 1e-300), np.inf)
        out.pop(1 + int(np.argmin(ratio)))
    return out


#: Random allowed stations of which the one with the most valuable region anchors a start
#: of a large instance (see :func:`_anchored`).
ANCHOR_TRIES = 2

#: Starts of a large instance (first plans) that begin at an anchor region, the others
#: being the base path alone.
ANCHORED_STARTS = 2


def _anchored(problem: RouteProblem, base: list[int], allowed: NDArray[np.int64],
              region_value: NDArray[np.float64], nb: NDArray[np.int64],
              rng: np.random.Generator) -> list[int]:
    """The base path through an anchor region: a start of a large instance.

    The anchor is the allowed station of most ``region_value`` (its value
    plus its neighbours', ``nb``) among :data:`ANCHOR_TRIES` drawn from
    ``rng``; it and its allowed neighbours are inserted at their cheapest
    positions while the budget [s] holds.  The value / time greedy that
    fills a start grows the route outwards from the depot, so every start
    took the same side of a clustered instance: OPLib's p654-gen3-50 (scores
    growing with the distance from the depot) has two ways from the depot to
    its far corner, and 4 of 5 seeds took the one that misses a cluster
    worth about 25 % of the best score.  Starts through random anchor regions
    reach different sides, and the best of the parallel searches wins.
    """
    tt, budget = problem.travel_time, problem.budget
    ok = np.zeros(tt.shape[0], dtype=bool)
    ok[allowed] = True
    picks = rng.integers(0, allowed.shape[0], size=ANCHOR_TRIES)
    a = int(allowed[picks[int(np.argmax(region_value[picks]))]])
    route = list(base)
    t = problem.route_time(route)
    for c in [a, *nb[a].tolist()]:
        if not ok[c] or c in route:
            continue
        r = np.asarray(route)
        d = tt[r[:-1], c] + tt[c, r[1:]] - tt[r[:-1], r[1:]]
        e = int(np.argmin(d))
        if not t + d[e] <= budget:
            continue
        route.insert(e + 1, c)
        t += float(d[e])
    return route


def _tolerances(accept: float, ns: int, large: bool) -> NDArray[np.float64]:
    """Record-to-record tolerance of each of ``ns`` starts (shares of the start's best value).

    A portfolio, since which tolerance an instance needs is not known beforehand: a
    tight one intensifies, a loose one escapes wide basins, and the starts take turns
    and relink, so a tight start can take up what a loose one found.  Small instances:
    a geometric spread from ``accept / 20`` to ``7 accept / 4`` (OPLib gen1-3 want
    ~0.01, Chao's set_64_1_30 loses its best known score without a loose start; seeds
    1-5 of the 116 instances: 574 runs at the best known score, 571 with the linear
    spread).  Large instances: a linear spread from ``accept / 4`` to ``7 accept / 4``.
    """
    if ns <= 1:
        return np.full(max(ns, 0), float(accept))
    k = np.arange(ns) / (ns - 1)
    if large:
        return accept * (0.25 + 1.5 * k)
    lo, hi = 0.05, 1.75
    return accept * hi * (lo / hi) ** (1.0 - k)


class MemeticSearch:
    """One run of the memetic planner ``de-ls`` with its state held explicitly.

    The phases of the module docstring as steps: the constructor prepares
    the problem (the candidate and allowed stations, the value's upper bound
    ``ub``, the route capacity) and the DE solver of phase 1
    (:class:`~uuvplan.optim.de.DifferentialEvolution`, not yet run; none on a large instance);
    :meth:`de_step` runs one DE generation with its Lamarckian refinement,
    :meth:`ils` the iterated local searches of phase 2, and :meth:`result`
    builds the :class:`RouteResult`.  :meth:`run` does all three.  The best
    route the refinement met (``top_route``, ``top_value``, ``top_cost``)
    and the count of local searches (``n_local_searches``) are attributes,
    as is ``done`` (nothing to search: ``early`` holds the result).

    Every random draw comes from ``rng``, in the same order as one call of
    :func:`plan_de_ls`; the same seed gives the same route.
    """

    method = "de-ls"

    def __init__(self, problem: RouteProblem, rng: np.random.Generator, params: DELSParams,
                 warm_start: RouteResult | None = None) -> None:
        self.t0 = time.perf_counter()
        self.problem, self.rng, self.params, self.warm_start = problem, rng, params, warm_start
        self.top_value, self.top_cost = -math.inf, math.inf
        self.top_route: list[int] | None = None
        self.n_local_searches = 0
        self.ils_route: list[int] | None = None
        self.n_kicks = 0
        self.n_starts = 0
        prepared = _prepare(problem, self.method, self.t0)
        self.early: RouteResult | None = prepared if isinstance(prepared, RouteResult) else None
        if self.early is not None:
            return
        assert isinstance(prepared, _Setup)
        s = self.setup = prepared
        self.m = s.cand.shape[0]
        budget = problem.budget
        # stations a route may hold: the candidates and those of a triangle-breaking base path
        allowed = np.concatenate([s.cand, s.base[1:-1]]).astype(np.int64)
        self.ub = _value_bound(problem, s, allowed)
        # a station that does not fit on its own never fits: leave it out of every scan (the
        # base path's stations stay, whatever their times, so the start routes remain valid)
        alone = s.tt[problem.start, allowed] + s.tt[allowed, problem.goal]
        fits = (alone <= budget) | np.isin(allowed, s.base[1:-1])
        self.allowed = allowed[fits]
        self.cap = 2 * s.base.shape[0] + self.m + 2  # any decoded route and any route of allowed
        self.tol = 1e-9 * (1.0 + abs(self.ub))
        # full scans up to GRANULAR_MIN stations, and a little further for a first plan
        # (its one search may cost more than each of a mission's re-plans)
        self.nb = neighbour_lists(s.tt, full_up_to=GRANULAR_MIN if warm_start is not None
                                  else FULL_FIRST_MAX)
        # a kick stays local on large routes: at most KICK_MAX stations (binds above ~100)
        self.kick_max = KICK_MAX if self.nb.shape[1] else max(problem.n, 1)
        init, x0 = _initial(s, warm_start, params.de.pop_size, rng)
        self.de: DifferentialEvolution | None = None
        self.keys: NDArray[np.float64] | None = None
        if self.nb.shape[1]:
            # large instance: phase 1 would cost more than all the kicks (a decode is O(m n),
            # a local search from a decoded route rebuilds most of it) and its best route
            # loses to the iterated local searches (1,000 stations: 6 s for 2947 against
            # 2908 from one decoded start after one local search); not even its initial
            # population is decoded (7,397 OPLib nodes: ~4 s of one core), the result carries
            # the keys it would have started from (a warm start for a later `de` run)
            keys = rng.random((params.de.pop_size, self.m))
            if init is not None:
                keys[: init.shape[0]] = np.clip(init, 0.0, 1.0)
            if x0 is not None:
                keys[0] = np.clip(x0, 0.0, 1.0)
            self.keys = keys
        else:
            self.de = DifferentialEvolution(self._cost, np.zeros(self.m), np.ones(self.m),
                                            params.de, rng, init_population=init, x0=x0,
                                            refine=self._refine)

    @property
    def done(self) -> bool:
        """True when there is nothing to search (see ``early``)."""
        return self.early is not None

    # ------------------------------------------------------------------ phase 1: memetic DE

    def _cost(self, keys: NDArray[np.float64]) -> NDArray[np.float64]:
        s = self.setup
        return decode_costs(keys, s.cand, s.tt, s.base, self.problem.budget, s.values,
                            self.problem.cost_terms())

    def _improve(self, keys: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64],
                                                           NDArray[np.float64]]:
        s = self.setup
        routes, lengths, _, _ = decode_population(keys, s.cand, s.tt, s.base, self.problem.budget,
                                                  s.values)
        padded = np.full((routes.shape[0], self.cap), -1, dtype=np.int64)
        padded[:, : routes.shape[1]] = routes
        return improve_routes(padded, lengths, self.allowed, s.tt, s.values, self.problem.budget,
                              self.nb)

    def _refine(self, pop: NDArray[np.float64], costs: NDArray[np.float64],
                g: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        # Lamarckian step: improve the best and two random individuals, write them back
        problem = self.problem
        picks = [int(np.argmin(costs))] + [int(i) for i in g.choice(pop.shape[0], size=2,
                                                                    replace=False)]
        routes, lengths, _ = self._improve(pop[picks])
        self.n_local_searches += len(picks)
        for q, i in enumerate(picks):
            route = routes[q, : lengths[q]].tolist()
            c_route = float(problem.route_cost(route))
            if c_route < self.top_cost:
                self.top_value, self.top_cost, self.top_route = (problem.route_value(route),
                                                                 c_route, route)
            keys = encode_route(route, self.setup.cand, pop[i])
            c_keys = float(self._cost(keys[None, :])[0])
            if c_keys <= costs[i]:
                pop[i], costs[i] = keys, c_keys
        return pop, costs

    @property
    def bound_reached(self) -> bool:
        """Whether the refinement met a route of the value's upper bound."""
        return bool(self.top_value >= self.ub - self.tol)

    def de_step(self) -> bool:
        """One DE generation; False once phase 1 is over (its criteria or the upper bound)."""
        if self.de is None or self.de.stopped:
            return False
        next(self.de, None)
        if self.bound_reached:
            self.de.stop("upper bound")
        return not self.de.stopped

    # ------------------------------------------------------------------ phase 2: ILS

    def ils(self) -> list[int]:
        """The parallel iterated local searches; returns their best route."""
        problem, s, rng, params = self.problem, self.setup, self.rng, self.params
        budget = problem.budget
        # iterated local searches from fresh random priority vectors, not from the DE
        # population: it has converged around its best by now, and a start in that basin
        # draws the others into it through the relinking kicks (measured on the OPLib sets:
        # fewer runs at the best known score); the DE's best route competes at the end
        large = self.nb.shape[1] > 0
        race = not large and params.race > params.starts and params.kicks > 0
        n_starts = params.large_starts if large else params.starts
        keys = rng.random((params.race if race else n_starts, self.m))
        warm = self.warm_start
        warm_route = list(warm.route) if warm is not None and warm.route else []
        if large and warm_route:
            warm_route = _repair(problem, warm_route)
        warm_ok = bool(warm_route) and problem.check_route(warm_route) is None
        if large:
            # large instance: every start is a path filled by a randomised value / time greedy
            # (a random decode packs the budget with a random selection, and the local search
            # does not recover from it on a long route); on a first plan the first
            # coarse_starts paths are the routes of coarsened instances (their areas and the
            # order of them decided on clusters of stations, see uuvplan.route.coarse), the
            # others the base path, the last ANCHORED_STARTS of them through an anchor region
            # (see _anchored); a re-plan searches from the previous plan alone
            base_list = s.base.tolist()
            paths: list[list[int]] = []
            limit = params.de.time_limit
            spent = limit is not None and time.perf_counter() - self.t0 >= limit
            if not warm_ok and not spent:
                for _ in range(min(params.coarse_starts, n_starts)):
                    cs = coarse_start(problem, s.tt, s.values, self.allowed, self.nb, rng,
                                      _solve_coarse)
                    paths.append(base_list if cs is None else cs)
            rest = n_starts - len(paths)
            n_anc = 0 if warm_ok else max(0, min(ANCHORED_STARTS, rest - (0 if paths else 1)))
            paths += [base_list] * (rest - n_anc)
            if n_anc:
                region_value = s.values[self.allowed] + s.values[self.nb[self.allowed]].sum(axis=1)
                paths += [_anchored(problem, base_list, self.allowed, region_value, self.nb, rng)
                          for _ in range(n_anc)]
            width = max(len(a) for a in paths)
            routes = np.full((n_starts, width), -1, dtype=np.int64)
            for k, a in enumerate(paths):
                routes[k, : len(a)] = a
            lengths = np.array([len(a) for a in paths], dtype=np.int64)
        else:
            routes, lengths, _, _ = decode_population(keys, s.cand, s.tt, s.base, budget,
                                                      s.values)
        rows = list(range(keys.shape[0]))
        if large and warm_ok:
            # a re-plan of a large instance repairs the previous plan and searches around it
            # only (the old plan is near the new optimum: a leg flown, a few stations changed)
            rows = []
        starts = np.full((len(rows) + 1, self.cap), -1, dtype=np.int64)
        starts[: len(rows), : routes.shape[1]] = routes[rows]
        start_len = np.zeros(len(rows) + 1, dtype=np.int64)
        start_len[: len(rows)] = lengths[rows]
        if warm_ok:
            # the previous plan, when it is still valid, is a start of its own
            starts[-1, : len(warm_route)] = warm_route
            start_len[-1] = len(warm_route)
        else:
            starts, start_len = starts[:-1], start_len[:-1]
        out = np.full(self.cap, -1, dtype=np.int64)
        seed = int(rng.integers(1, 2**62))
        kicks, stall, restart, accept = params.kicks, params.stall, params.restart, params.accept
        tour_start = params.tour_start if large else 0
        # the tour-heavy search (tour_kicks, large_kicks) only where the start routes hold
        # most of the stations: there the route is nearly a tour of the instance and its
        # length decides; where they hold about half, the choice of stations does, and the
        # kicks are worth more (docs/route.md, "The tour on every trial")
        cover_ok = large and (params.tour_cover <= 0.0 or (
            not warm_ok
            and float(np.mean(start_len)) - 2.0 >= params.tour_cover * self.allowed.shape[0]))
        tour_kicks = params.tour_kicks if cover_ok else 0
        if large:
            # a kick on a long route costs O(n k) (the scans of the outside stations): the
            # kick budget shrinks as (128 / n) ** large_scale, and faster above KICK_KNEE
            # (OPLib gen2-3 of 401-1,000 nodes, 12 instances, seeds 1-2, every random add a
            # region: large_scale 0.2 mean gap to EA4OP 0.53 %, CPU median 3.4 s; 0.5 0.84 %,
            # 2.1 s; 0.5 without regions 1.55 %; half regions, as now, at 0.2: 0.65 %);
            # the default is 0.2 since the tour improvement and the anchored starts (issue
            # 27: OPLib gen2-4 of 400-1,000 nodes, 39 instances, seeds 1-2: 16 -> 20 of 78
            # runs at or above EA4OP, mean gap 0.86 -> 0.66 %, CPU max 5.2 -> 8.4 s with
            # KICK_KNEE 600; the knee of 1,000 gave 0.63 % but up to 10.5 s; 4 starts at 0.1
            # or 3 at 0.05, the same kicks in fewer searches, lost a far cluster of
            # p654-gen3-50 in one of its two runs); the first plan of the 1,000-station
            # scenario of benchmarks/scale_benchmark.py takes 1.4x (seeds 1-3: 4.0 s -> 5.7 s
            # CPU, 3220 -> 3249 mean value); 0.3 since the crossover kicks (ils._perturb),
            # which cost about 3.5 other kicks each: at 0.2 that first plan took 1.15-1.2x
            # its CPU, at 0.3 the same as before the crossover (issue 27's target 4), for
            # 0.43 % against 0.39 % mean gap on the 51 OPLib instances of gens 2-4 of
            # 400-1,000 nodes, seeds 1-2 (0.72 % before the crossover)
            # (stall and restart stay: with local kicks an improvement is rarer, not likelier);
            # so does the record-to-record tolerance, a share of the route's value: a kick
            # changes at most KICK_MAX stations, a share ~ 1 / n of the route (1,000 stations,
            # seeds 1-3: 3128 mean value at the full tolerance, 3162 at a tolerance of 0.002)
            # a re-plan from the repaired previous plan searches near it: the budget of the
            # mission's re-plans stays 128 / n (1,000 stations: ~0.6 s)
            n_ok = self.allowed.shape[0]
            f = min(1.0, GRANULAR_MIN / n_ok)
            if params.large_kicks is not None and cover_ok and not warm_ok and kicks > 0:
                share = params.large_kicks / kicks
                kicks = params.large_kicks
                stall = max(1, round(stall * share))
                restart = max(1, round(restart * share))
            knee = 1.0 if warm_ok else min(1.0, KICK_KNEE / n_ok) ** 0.5
            kicks = max(1, round(kicks * f ** (1.0 if warm_ok else params.large_scale) * knee))
            accept *= f
            tour_start = round(tour_start * f) if warm_ok else tour_start
        if params.de.time_limit is not None and time.perf_counter() - self.t0 >= params.de.time_limit:
            kicks = 0
            tour_start = 0
            race = False
        if race:
            starts, start_len, kicks = self._race(starts, start_len, warm_ok, kicks)
        acc = _tolerances(accept, len(start_len), large)
        nr, _, _, n_kicks = _ils(starts, start_len, self.allowed, s.tt, self.nb, s.values,
                                      budget, problem.start == problem.goal, self.ub, kicks,
                                      stall, restart, params.strength, self.kick_max,
                                      acc, FILL_NOISE if large else 0.0, not large,
                                      tour_start, tour_kicks,
                                      params.tour_seg, seed, out)
        self.n_kicks += n_kicks
        self.n_starts = len(start_len)
        self.ils_route = out[:nr].tolist()
        return self.ils_route

    def _race(self, starts: NDArray[np.int64], start_len: NDArray[np.int64], warm_ok: bool,
              kicks: int) -> tuple[NDArray[np.int64], NDArray[np.int64], int]:
        """Phase 2a on small instances: every random start searches alone for a few kicks.

        A multi-start selection (as the elite of a GRASP or the selection of a
        memetic algorithm, Kobeaga, Merino & Lozano 2018): which start basin
        leads to the best route decides most of the hard instances (OPLib's
        eil76-gen2-50: 2542 from most basins, 2550 from a few), so many cheap
        independent starts, then the long relinked searches from the best
        ``starts`` of them.  Returns the new starts (the previous plan kept as
        the last when ``warm_ok``), their lengths and the kicks left per start.
        """
        problem, s, rng, params = self.problem, self.setup, self.rng, self.params
        nr_race = starts.shape[0] - (1 if warm_ok else 0)
        acc = _tolerances(params.accept, nr_race, False)
        closed = problem.start == problem.goal
        found: list[tuple[float, float, list[int]]] = []
        out = np.full(self.cap, -1, dtype=np.int64)
        for k in range(nr_race):
            seed = int(rng.integers(1, 2**62))
            nr, t, v, n_k = _ils(starts[k:k + 1], start_len[k:k + 1], self.allowed, s.tt, self.nb,
                                 s.values, problem.budget, closed, self.ub, params.race_kicks,
                                 params.stall, params.restart, params.strength, self.kick_max,
                                 acc[k:k + 1], 0.0, True, 0, 0, params.tour_seg, seed, out)
            self.n_kicks += n_k
            found.append((v, t, out[:nr].tolist()))
        # the best distinct routes: most value, then least time, then the earlier start
        order = sorted(range(nr_race), key=lambda k: (-found[k][0], found[k][1], k))
        keep: list[list[int]] = []
        for k in order:
            if found[k][2] not in keep:
                keep.append(found[k][2])
            if len(keep) == params.starts:
                break
        if warm_ok:
            keep.append(starts[-1, : start_len[-1]].tolist())
        new = np.full((len(keep), self.cap), -1, dtype=np.int64)
        new_len = np.array([len(r) for r in keep], dtype=np.int64)
        for k, r in enumerate(keep):
            new[k, : len(r)] = r
        left = max(0, kicks - round(nr_race * params.race_kicks / params.starts))
        return new, new_len, left

    # ------------------------------------------------------------------ result

    def result(self) -> RouteResult:
        """The better of the ILS route and the DE phase's best route, as a result."""
        if self.early is not None:
            return self.early
        problem = self.problem
        best = list(self.ils_route) if self.ils_route is not None else [problem.start, problem.goal]
        if self.top_route is not None and self.top_cost < problem.route_cost(best):
            best = list(self.top_route)
        if self.de is not None:
            res = self.de.result()
            history: list[float] = res.history.tolist()
            n_eval = res.n_evaluations
            population: NDArray[np.float64] | None = res.population
            stopped = f"DE stopped: {res.stop_reason} after {res.n_generations} generations"
        else:
            history, n_eval, population = [], 0, self.keys
            stopped = "DE stopped: skipped (large instance) after 0 generations"
        result = _finish(
            problem, best, self.method, history=history, n_evaluations=n_eval,
            population=population, population_stations=self.setup.cand.tolist(),
            message=f"{stopped}, "
            f"{self.n_local_searches} local searches; {self.n_kicks} kicks from {self.n_starts} "
            "starts" + (", upper bound reached" if problem.route_value(best) >= self.ub - self.tol
                        else ""))
        if history and result.cost < history[-1]:
            result.history = [*history, result.cost]
        result.wall_time = time.perf_counter() - self.t0
        return result

    def run(self) -> RouteResult:
        """Both phases and the result."""
        if self.early is not None:
            return self.early
        while self.de_step():
            pass
        self.ils()
        return self.result()


def _params(params: DEParams | None, defaults: DEParams) -> DEParams:
    if params is None:
        return defaults
    if not isinstance(params, DEParams):
        raise UuvplanError(f"params for a DE route planner must be DEParams, got {type(params).__name__}")
    return params


def plan_de(problem: RouteProblem, rng: np.random.Generator, params: DEParams | None = None,
            warm_start: RouteResult | None = None) -> RouteResult:
    """Paper-faithful DE route planner (``de``); see the module docstring."""
    return _run(problem, rng, _params(params, DE_DEFAULTS), warm_start, "de")


def plan_de_ls(problem: RouteProblem, rng: np.random.Generator,
               params: DELSParams | DEParams | None = None,
               warm_start: RouteResult | None = None) -> RouteResult:
    """Memetic route planner (``de-ls``); see the module docstring.

    ``params`` may be :class:`DELSParams` or, for the DE phase only,
    :class:`~uuvplan.optim.de.DEParams` (the other settings keep their defaults).
    """
    if params is None:
        p = DELS_DEFAULTS
    elif isinstance(params, DELSParams):
        p = params
    elif isinstance(params, DEParams):
        p = replace(DELS_DEFAULTS, de=params)
    else:
        raise UuvplanError("params for 'de-ls' must be DELSParams or DEParams, "
                           f"got {type(params).__name__}")
    return MemeticSearch(problem, rng, p, warm_start).run()


def with_time_limit(params: DEParams | DELSParams, seconds: float | None) -> DEParams | DELSParams:
    """Copy of ``params`` with a wall-clock limit [s] (``de-ls``: on its DE phase)."""
    if seconds is None:
        return params
    if isinstance(params, DELSParams):
        return replace(params, de=replace(params.de, time_limit=float(seconds)))
    return replace(params, time_limit=float(seconds))

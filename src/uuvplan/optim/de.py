"""Differential Evolution engine shared by both planning layers (paper Sec. IV).

One engine, vectorised over the population: the cost function receives the
whole population ``(pop, dim)`` and returns ``(pop,)`` costs in one call; no
Python loop runs over individuals.

Strategies (``DEParams.strategy``)
----------------------------------
``"paper"``
    Eq. (17)-(18): three distinct random members ``r1, r2, r3`` (all different
    from the target ``i``); the base vector is the *donor*, a random convex
    combination ``sum_k lambda_k / sum(lambda) * x_rk`` with
    ``lambda_k ~ U(0, 1)`` (eq. 18), and the mutant is
    ``donor + F * (x_r1 - x_r2)`` (eq. 17 with ``x_r3`` replaced by the donor,
    as the pseudo-code of Fig. 5 says "determine the donor, then apply
    mutation").  The forced crossover index ``k`` of eq. (19) is drawn *once
    for the whole population* each generation, as the paper states.
``"rand1"``, ``"best1"``, ``"current-to-best1"``
    The classic DE/rand/1, DE/best/1 and DE/current-to-best/1 mutations; the
    forced crossover index is drawn per individual (Storn & Price).
callable
    ``strategy(population, costs, best_index, scale, rng) -> mutants`` with
    shapes ``(pop, dim), (pop,), int, float, Generator -> (pop, dim)``;
    per-individual forced index.

Crossover is binomial (eq. 19): component ``j`` comes from the mutant when
``rand_j <= Cr`` or ``j == k``.  Selection is greedy one-to-one: the trial
replaces its parent when its cost is lower or equal (ties move the population,
which helps on plateaus such as the route planner's integer-valued routes).

Bounds handling (``DEParams.boundary``)
---------------------------------------
``"reflect"`` (default) mirrors an out-of-range component back into
``[lower, upper]`` (repeatedly, so very large steps stay inside); ``"clip"``
clamps to the nearest bound; ``"random"`` redraws the offending component
uniformly in the box; ``"none"`` leaves trials unbounded (the cost function
must then cope).

Iterating and stopping
----------------------
:class:`DifferentialEvolution` holds the whole run state (:class:`DEState`)
and runs one generation per ``next()`` (after scipy's
``DifferentialEvolutionSolver``); the stop criteria are separate small
objects (:mod:`uuvplan.optim.stop`).  :func:`minimize` is the loop over it
with the criteria of :class:`DEParams`: the run stops at the first of
``max_generations``; ``time_limit`` seconds of wall time (tested after every
generation and before the first); ``stall_generations`` generations in a
row without the best cost improving by more than ``tol``; a population cost
spread ``max(costs) - min(costs) <= tol`` (only when ``tol > 0``); a
callback returning ``True``.  ``DEResult.stop_reason`` says which.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.errors import UuvplanError
from uuvplan.optim._kernels import BOUNDARY_CODES, paper_trials
from uuvplan.optim.stop import (
    AnyOf,
    Converged,
    MaxGenerations,
    Stall,
    StopCriterion,
    TimeLimit,
)

__all__ = [
    "STRATEGIES",
    "CostFunction",
    "DEParams",
    "DEResult",
    "DEState",
    "DifferentialEvolution",
    "minimize",
    "stop_criterion",
]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
#: ``cost(population (pop, dim)) -> (pop,)``.
CostFunction = Callable[[FloatArray], ArrayLike]
StrategyFunction = Callable[[FloatArray, FloatArray, int, float, np.random.Generator], FloatArray]

_BOUNDARIES = ("reflect", "clip", "random", "none")


@dataclass(frozen=True)
class DEParams:
    """Differential Evolution settings.

    Parameters
    ----------
    pop_size : int
        Number of individuals ``i_max`` (>= 4; the paper strategy needs 3
        distinct partners besides the target).
    scale : float
        Scaling factor ``S_f`` (``F``) of the difference vector, > 0.
    crossover : float
        Crossover rate ``C_r`` in [0, 1].
    strategy : str or callable
        ``"paper"``, ``"rand1"``, ``"best1"``, ``"current-to-best1"`` or a
        callable (see the module docstring).
    max_generations : int
        Maximum number of generations ``t_max`` (0: only evaluate the
        initial population).
    time_limit : float or None
        Wall-clock limit [s]; checked after every generation.
    stall_generations : int or None
        Stop after this many generations without improvement (> ``tol``).
    tol : float
        Improvement threshold for the stall test; when > 0, also stop once
        the population cost spread is <= ``tol``.
    boundary : str
        ``"reflect"``, ``"clip"``, ``"random"`` or ``"none"``.
    """

    pop_size: int = 40
    scale: float = 0.7
    crossover: float = 0.9
    strategy: str | Callable[..., Any] = "paper"
    max_generations: int = 200
    time_limit: float | None = None
    stall_generations: int | None = None
    tol: float = 0.0
    boundary: str = "reflect"

    def __post_init__(self) -> None:
        if int(self.pop_size) != self.pop_size or self.pop_size < 4:
            raise UuvplanError(f"pop_size must be an integer >= 4, got {self.pop_size!r}")
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise UuvplanError(f"scale must be a positive number, got {self.scale!r}")
        if not (0.0 <= self.crossover <= 1.0):
            raise UuvplanError(f"crossover must be in [0, 1], got {self.crossover!r}")
        if isinstance(self.strategy, str) and self.strategy not in STRATEGIES:
            raise UuvplanError(
                f"strategy {self.strategy!r} is unknown; use one of {', '.join(sorted(STRATEGIES))} "
                "(from Python also a callable)"
            )
        if not isinstance(self.strategy, str) and not callable(self.strategy):
            raise UuvplanError("strategy must be a strategy name or a callable")
        if int(self.max_generations) != self.max_generations or self.max_generations < 0:
            raise UuvplanError(
                f"max_generations must be an integer >= 0, got {self.max_generations!r}"
            )
        if self.time_limit is not None and not self.time_limit > 0:
            raise UuvplanError(f"time_limit must be > 0 seconds or None, got {self.time_limit!r}")
        if self.stall_generations is not None and self.stall_generations < 1:
            raise UuvplanError(
                f"stall_generations must be >= 1 or None, got {self.stall_generations!r}"
            )
        if not self.tol >= 0:
            raise UuvplanError(f"tol must be >= 0, got {self.tol!r}")
        if self.boundary not in _BOUNDARIES:
            raise UuvplanError(f"boundary {self.boundary!r} is unknown; use one of {_BOUNDARIES}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (a callable strategy is stored by its name)."""
        d = asdict(self)
        if not isinstance(self.strategy, str):
            d["strategy"] = getattr(self.strategy, "__name__", "callable")
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DEParams:
        """Inverse of :meth:`to_dict` (named strategies only)."""
        return cls(**d)


@dataclass
class DEResult:
    """Outcome of :func:`minimize`.

    Attributes
    ----------
    x : ndarray (dim,)
        Best individual found.
    cost : float
        Its cost.
    population, costs : ndarray (pop, dim), (pop,)
        Final population and costs (feed ``population`` back as
        ``init_population`` to warm-start a re-plan).
    history : ndarray (n_generations + 1,)
        Best cost after initialisation and after every generation.
    n_evaluations : int
        Number of individuals evaluated.
    n_generations : int
        Generations run.
    wall_time : float
        Seconds spent in :func:`minimize`.
    stop_reason : str
        ``"max_generations"``, ``"time_limit"``, ``"stall"``, ``"converged"``
        or ``"callback"``.
    """

    x: FloatArray
    cost: float
    population: FloatArray
    costs: FloatArray
    history: FloatArray
    n_evaluations: int
    n_generations: int
    wall_time: float
    stop_reason: str
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (arrays as nested lists)."""
        return {
            "x": self.x.tolist(),
            "cost": float(self.cost),
            "population": self.population.tolist(),
            "costs": self.costs.tolist(),
            "history": self.history.tolist(),
            "n_evaluations": int(self.n_evaluations),
            "n_generations": int(self.n_generations),
            "wall_time": float(self.wall_time),
            "stop_reason": self.stop_reason,
            "extra": dict(self.extra),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DEResult:
        """Inverse of :meth:`to_dict`."""
        return cls(
            x=np.asarray(d["x"], dtype=float),
            cost=float(d["cost"]),
            population=np.asarray(d["population"], dtype=float),
            costs=np.asarray(d["costs"], dtype=float),
            history=np.asarray(d["history"], dtype=float),
            n_evaluations=int(d["n_evaluations"]),
            n_generations=int(d["n_generations"]),
            wall_time=float(d["wall_time"]),
            stop_reason=str(d["stop_reason"]),
            extra=dict(d.get("extra", {})),
        )


# --------------------------------------------------------------------------- strategies


def _partners(pop: int, count: int, rng: np.random.Generator) -> NDArray[np.intp]:
    """``(pop, count)`` indices, distinct per row and different from the row index."""
    keys = rng.random((pop, pop))
    keys[np.arange(pop), np.arange(pop)] = np.inf  # never pick the target itself
    return np.argpartition(keys, count, axis=1)[:, :count]


def _paper(x: FloatArray, costs: FloatArray, best: int, f: float, rng: np.random.Generator) -> FloatArray:
    r = _partners(x.shape[0], 3, rng)
    lam = rng.random((x.shape[0], 3)) + 1e-12  # guard the (measure-zero) all-zero draw
    lam /= lam.sum(axis=1, keepdims=True)
    donor = np.einsum("pk,pkd->pd", lam, x[r])  # eq. 18
    return donor + f * (x[r[:, 0]] - x[r[:, 1]])  # eq. 17


def _rand1(x: FloatArray, costs: FloatArray, best: int, f: float, rng: np.random.Generator) -> FloatArray:
    r = _partners(x.shape[0], 3, rng)
    return x[r[:, 2]] + f * (x[r[:, 0]] - x[r[:, 1]])


def _best1(x: FloatArray, costs: FloatArray, best: int, f: float, rng: np.random.Generator) -> FloatArray:
    r = _partners(x.shape[0], 2, rng)
    return x[best] + f * (x[r[:, 0]] - x[r[:, 1]])


def _current_to_best1(
    x: FloatArray, costs: FloatArray, best: int, f: float, rng: np.random.Generator
) -> FloatArray:
    r = _partners(x.shape[0], 2, rng)
    return x + f * (x[best] - x) + f * (x[r[:, 0]] - x[r[:, 1]])


#: Named mutation strategies.
STRATEGIES: dict[str, StrategyFunction] = {
    "paper": _paper,
    "rand1": _rand1,
    "best1": _best1,
    "current-to-best1": _current_to_best1,
}


# --------------------------------------------------------------------------- helpers


def _apply_bounds(
    trial: FloatArray, lo: FloatArray, hi: FloatArray, mode: str, rng: np.random.Generator
) -> FloatArray:
    if mode == "none":
        return trial
    if mode == "clip":
        return np.clip(trial, lo, hi)
    out = (trial < lo) | (trial > hi)
    if not out.any():
        return trial
    if mode == "random":
        fresh = lo + rng.random(trial.shape) * (hi - lo)
        return np.where(out, fresh, trial)
    # reflect: fold onto a period of length 2 * width, then mirror the upper half
    width = hi - lo
    safe = np.where(width > 0, width, 1.0)
    u = np.mod(trial - lo, 2.0 * safe)
    u = np.where(u > safe, 2.0 * safe - u, u)
    return np.where(width > 0, lo + u, lo)


def _evaluate(cost: CostFunction, pop: FloatArray) -> FloatArray:
    c = np.asarray(cost(pop), dtype=float).reshape(-1)
    if c.shape[0] != pop.shape[0]:
        raise UuvplanError(
            f"cost function returned {c.shape[0]} values for a population of {pop.shape[0]}; "
            "it must map (pop, dim) to (pop,)"
        )
    # NaN would break the comparisons: treat it as the worst possible cost
    return np.where(np.isnan(c), np.inf, c)


def _check_bounds(lower: ArrayLike, upper: ArrayLike) -> tuple[FloatArray, FloatArray]:
    lo = np.atleast_1d(np.asarray(lower, dtype=float))
    hi = np.atleast_1d(np.asarray(upper, dtype=float))
    lo, hi = np.broadcast_arrays(lo, hi)
    if lo.ndim != 1 or lo.size == 0:
        raise UuvplanError("lower/upper must be 1-D bounds with one entry per dimension")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise UuvplanError("lower/upper bounds must be finite")
    if np.any(hi < lo):
        raise UuvplanError("every upper bound must be >= the matching lower bound")
    return lo.astype(float).copy(), hi.astype(float).copy()


# --------------------------------------------------------------------------- engine

#: ``refine(population, costs, rng) -> (population, costs) | None``.
RefineFunction = Callable[[FloatArray, FloatArray, np.random.Generator],
                          "tuple[FloatArray, FloatArray] | None"]


def stop_criterion(params: DEParams) -> StopCriterion:
    """The stop criteria that :class:`DEParams` describes, as one :class:`~uuvplan.optim.stop.AnyOf`.

    Order (it decides the reason when several fire after the same
    generation): stall, converged (only when ``tol > 0``), max generations,
    time limit.
    """
    crit: list[StopCriterion] = []
    if params.stall_generations is not None:
        crit.append(Stall(int(params.stall_generations), float(params.tol)))
    if params.tol > 0:
        crit.append(Converged(float(params.tol)))
    crit.append(MaxGenerations(int(params.max_generations)))
    if params.time_limit is not None:
        crit.append(TimeLimit(float(params.time_limit)))
    return AnyOf(*crit)


@dataclass
class DEState:
    """The whole state of a :class:`DifferentialEvolution` run between generations.

    Attributes
    ----------
    population, costs : ndarray (pop, dim), (pop,)
        Current population and its costs.
    best : int
        Row of the best individual.
    history : list of float
        Best cost after the initial evaluation and after every generation.
    generation : int
        Generations run.
    n_evaluations : int
        Individuals evaluated.
    t_start : float
        ``time.perf_counter()`` when the solver was created [s].
    stop_reason : str or None
        Why the run stopped; ``None`` while it may go on.
    """

    population: FloatArray
    costs: FloatArray
    best: int
    history: list[float]
    generation: int = 0
    n_evaluations: int = 0
    t_start: float = 0.0
    stop_reason: str | None = None

    @property
    def elapsed(self) -> float:
        """Wall time since the solver was created [s]."""
        return time.perf_counter() - self.t_start

    @property
    def x(self) -> FloatArray:
        """The best individual (a view; copy it to keep it)."""
        return self.population[self.best]

    @property
    def cost(self) -> float:
        """The best cost."""
        return float(self.costs[self.best])


class DifferentialEvolution:
    """Differential Evolution as an iterator: one generation per :func:`next`.

    ``DifferentialEvolution(cost, lower, upper, params, rng)`` draws and
    evaluates the initial population; every ``next(solver)`` runs one
    generation (mutation, crossover, bounds, evaluation, greedy selection,
    the optional ``refine`` hook), then tests the stop criterion, and
    returns the live :class:`DEState` (read it, do not mutate it).  Once the
    criterion has fired, ``next`` raises ``StopIteration``; :meth:`stop`
    ends a run from outside (e.g. a caller's own test) with a reason of its
    choosing.  :meth:`result` gives the :class:`DEResult` at any point.

    Parameters
    ----------
    cost, lower, upper, params, rng, init_population, x0, refine
        As in :func:`minimize`.
    stop : StopCriterion, optional
        Replaces the criteria ``params`` describes (default
        :func:`stop_criterion` of ``params``); tested after the initial
        evaluation and after every generation.

    Examples
    --------
    >>> solver = DifferentialEvolution(cost, lo, hi, DEParams(), rng)  # doctest: +SKIP
    >>> for state in solver:  # doctest: +SKIP
    ...     print(state.generation, state.cost)
    """

    def __init__(
        self,
        cost: CostFunction,
        lower: ArrayLike,
        upper: ArrayLike,
        params: DEParams | None = None,
        rng: np.random.Generator | None = None,
        *,
        init_population: ArrayLike | None = None,
        x0: ArrayLike | None = None,
        refine: RefineFunction | None = None,
        stop: StopCriterion | None = None,
    ) -> None:
        t_start = time.perf_counter()
        params = DEParams() if params is None else params
        if rng is None:
            raise UuvplanError("rng is required: pass numpy.random.default_rng(seed)")
        lo, hi = _check_bounds(lower, upper)
        self.cost_function = cost
        self.params = params
        self.rng = rng
        self.lower, self.upper = lo, hi
        self.refine = refine
        self.criterion: StopCriterion = stop_criterion(params) if stop is None else stop
        self._strategy: StrategyFunction = (
            STRATEGIES[params.strategy] if isinstance(params.strategy, str) else params.strategy
        )
        # eq. 19 of the paper: one forced crossover index for the whole population
        self._shared_k = params.strategy == "paper"
        dim, npop = lo.size, int(params.pop_size)
        self._idx = np.arange(npop)
        #: The compiled paper strategy's bounds code (:mod:`uuvplan.optim._kernels`), or None.
        self._compiled: int | None = (
            BOUNDARY_CODES.get(params.boundary) if params.strategy == "paper" else None)

        pop = lo + rng.random((npop, dim)) * (hi - lo)
        costs: FloatArray | None = None
        n_eval = 0
        if init_population is not None:
            init = np.atleast_2d(np.asarray(init_population, dtype=float))
            if init.ndim != 2 or init.shape[1] != dim:
                raise UuvplanError(
                    f"init_population must have shape (m, {dim}), got {np.shape(init_population)}"
                )
            init = _apply_bounds(init, lo, hi, "clip", rng)
            if init.shape[0] > npop:
                c_init = _evaluate(cost, init)
                n_eval += init.shape[0]
                keep = np.argsort(c_init, kind="stable")[:npop]
                pop, costs = init[keep].copy(), c_init[keep]
            else:
                pop[: init.shape[0]] = init
        if x0 is not None:
            x0a = np.asarray(x0, dtype=float).reshape(-1)
            if x0a.size != dim:
                raise UuvplanError(f"x0 must have {dim} entries, got {x0a.size}")
            pop[0] = np.clip(x0a, lo, hi)
            costs = None  # row 0 changed: re-evaluate
        if costs is None:
            costs = _evaluate(cost, pop)
            n_eval += npop
        best = int(np.argmin(costs))
        self.state = DEState(population=pop, costs=costs, best=best, history=[float(costs[best])],
                             generation=0, n_evaluations=n_eval, t_start=t_start)
        self.state.stop_reason = self.criterion(self.state)

    def __iter__(self) -> DifferentialEvolution:
        return self

    def __next__(self) -> DEState:
        st = self.state
        if st.stop_reason is not None:
            raise StopIteration
        self.step()
        st.stop_reason = self.criterion(st)
        return st

    def step(self) -> DEState:
        """Run one generation whatever the stop criterion says; returns the state."""
        st, rng, params = self.state, self.rng, self.params
        pop, costs = st.population, st.costs
        npop, dim = pop.shape
        if self._compiled is not None:
            # The paper strategy in one compiled call: the same draws in the same order as
            # _paper and the crossover below, the same arithmetic (bit-identical trials).
            keys = rng.random((npop, npop))
            keys[self._idx, self._idx] = np.inf
            partners = np.argpartition(keys, 3, axis=1)
            lam = rng.random((npop, 3))
            u = rng.random((npop, dim))
            forced = int(rng.integers(dim))
            trial = np.empty_like(pop)
            paper_trials(np.ascontiguousarray(pop), partners, lam, float(params.scale), u, float(params.crossover), forced,
                         self.lower, self.upper, self._compiled, trial)
        else:
            mutant = np.asarray(self._strategy(pop, costs, st.best, float(params.scale), rng),
                                dtype=float)
            cross = rng.random((npop, dim)) <= params.crossover
            if self._shared_k:
                cross[:, int(rng.integers(dim))] = True
            else:
                cross[self._idx, rng.integers(dim, size=npop)] = True
            trial = _apply_bounds(np.where(cross, mutant, pop), self.lower, self.upper,
                                  params.boundary, rng)
        c_trial = _evaluate(self.cost_function, trial)
        st.n_evaluations += npop
        better = c_trial <= costs
        pop = np.where(better[:, None], trial, pop)
        costs = np.where(better, c_trial, costs)
        if self.refine is not None:
            out = self.refine(pop, costs, rng)
            if out is not None:
                pop = np.asarray(out[0], dtype=float)
                costs = np.asarray(out[1], dtype=float)
        st.population, st.costs = pop, costs
        st.generation += 1
        st.best = int(np.argmin(costs))
        st.history.append(float(costs[st.best]))
        return st

    def stop(self, reason: str) -> None:
        """End the run now with ``reason`` (later ``next`` calls raise ``StopIteration``)."""
        self.state.stop_reason = str(reason)

    @property
    def stopped(self) -> bool:
        """Whether the run has ended."""
        return self.state.stop_reason is not None

    def result(self, copy: bool = True) -> DEResult:
        """The outcome so far as a :class:`DEResult` (population copied unless ``copy=False``)."""
        st = self.state
        return DEResult(
            x=st.population[st.best].copy(),
            cost=float(st.costs[st.best]),
            population=st.population.copy() if copy else st.population,
            costs=st.costs.copy() if copy else st.costs,
            history=np.asarray(st.history),
            n_evaluations=st.n_evaluations,
            n_generations=st.generation,
            wall_time=st.elapsed,
            stop_reason=st.stop_reason or "max_generations",
        )


def minimize(
    cost: CostFunction,
    lower: ArrayLike,
    upper: ArrayLike,
    params: DEParams | None = None,
    rng: np.random.Generator | None = None,
    *,
    init_population: ArrayLike | None = None,
    x0: ArrayLike | None = None,
    callback: Callable[[DEResult], bool | None] | None = None,
    refine: RefineFunction | None = None,
) -> DEResult:
    """Minimise ``cost`` over the box ``[lower, upper]`` by Differential Evolution.

    A thin loop over :class:`DifferentialEvolution` with the stop criteria of
    ``params`` (:func:`stop_criterion`) and an optional callback.

    Parameters
    ----------
    cost : callable
        ``cost(population (pop, dim)) -> (pop,)``; NaN counts as +inf.
    lower, upper : array_like (dim,)
        Finite box bounds (units of the decision variables).
    params : DEParams, optional
        Settings (default ``DEParams()``).
    rng : numpy.random.Generator
        Source of all randomness (required for reproducibility; ``None``
        raises).
    init_population : array_like (m, dim), optional
        Warm start, e.g. the ``population`` of a previous result.  With
        ``m < pop_size`` the rest is drawn uniformly; with ``m > pop_size``
        the ``pop_size`` best are kept.  Values are mapped into the box.
    x0 : array_like (dim,), optional
        A known good point; replaces the first individual.
    callback : callable, optional
        ``callback(state: DEResult) -> bool | None`` after every generation
        (``state`` holds the current best, population and history; do not
        mutate it).  Returning ``True`` stops the run (reason
        ``"callback"``, which wins over a criterion firing at the same
        generation).
    refine : callable, optional
        Lamarckian hook ``refine(population, costs, rng) -> (population,
        costs) | None`` after every generation (e.g. a local search that
        writes improved individuals back); ``None`` keeps them.

    Returns
    -------
    DEResult
    """
    solver = DifferentialEvolution(cost, lower, upper, params, rng, init_population=init_population,
                                   x0=x0, refine=refine)
    for _ in solver:
        if callback is not None and callback(solver.result(copy=False)):
            solver.stop("callback")
    result = solver.result()
    log.debug(
        "DE stopped (%s) after %d generations, %d evaluations, best %.6g",
        result.stop_reason, result.n_generations, result.n_evaluations, result.cost,
    )
    return result

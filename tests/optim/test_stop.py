"""Tests of the DE stop criteria, each on its own, and of the iterable solver."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from uuvplan.errors import UuvplanError
from uuvplan.optim import (
    AnyOf,
    Converged,
    ConvergenceWindow,
    DEParams,
    DifferentialEvolution,
    MaxGenerations,
    Stall,
    StopCriterion,
    TimeLimit,
    minimize,
    stop_criterion,
)


@dataclass
class FakeState:
    """A hand-made solver state: the criteria read only these four fields."""

    history: list[float] = field(default_factory=lambda: [10.0])
    costs: np.ndarray = field(default_factory=lambda: np.array([1.0, 2.0]))
    elapsed: float = 0.0

    @property
    def generation(self) -> int:
        return len(self.history) - 1


def sphere(x: np.ndarray) -> np.ndarray:
    return np.sum(x**2, axis=1)


# --------------------------------------------------------------------------- criteria


@pytest.mark.parametrize(("n", "gens", "fires"), [(0, 0, True), (3, 2, False), (3, 3, True),
                                                  (3, 4, True)])
def test_max_generations(n: int, gens: int, fires: bool) -> None:
    st = FakeState(history=[1.0] * (gens + 1))
    assert MaxGenerations(n)(st) == ("max_generations" if fires else None)


@pytest.mark.parametrize(("limit", "elapsed", "fires"), [(1.0, 0.5, False), (1.0, 1.0, True),
                                                         (1.0, 2.0, True),
                                                         (math.inf, 1e9, False)])
def test_time_limit(limit: float, elapsed: float, fires: bool) -> None:
    assert TimeLimit(limit)(FakeState(elapsed=elapsed)) == ("time_limit" if fires else None)


@pytest.mark.parametrize(
    ("history", "n", "tol", "fires"),
    [
        ([5, 4, 4, 4], 2, 0.0, True),  # two generations without a gain
        ([5, 4, 4, 4], 3, 0.0, False),  # the first generation gained 1
        ([5, 4, 4], 3, 0.0, False),  # not enough generations yet
        ([5, 4.95, 4.9, 4.85], 3, 0.1, True),  # every gain 0.05 <= tol
        ([5, 4.95, 4.7, 4.65], 3, 0.1, False),  # one gain 0.25 > tol
        ([5.0], 1, 0.0, False),  # generation 0 never stalls
    ],
)
def test_stall(history: list[float], n: int, tol: float, fires: bool) -> None:
    assert Stall(n, tol)(FakeState(history=[float(h) for h in history])) == ("stall" if fires else None)


def test_converged_spread_and_not_at_generation_zero() -> None:
    flat = np.array([3.0, 3.0, 3.05])
    assert Converged(0.1)(FakeState(history=[3.0, 3.0], costs=flat)) == "converged"
    assert Converged(0.01)(FakeState(history=[3.0, 3.0], costs=flat)) is None
    # the initial population is never tested
    assert Converged(0.1)(FakeState(history=[3.0], costs=flat)) is None


@pytest.mark.parametrize(
    ("history", "window", "tol", "fires"),
    [
        ([10, 9, 8.95, 8.9], 2, 0.2, True),  # 9 -> 8.9 over the last two: 0.1 < 0.2
        ([10, 9, 8.95, 8.9], 3, 0.2, False),  # 10 -> 8.9: 1.1
        ([10, 9], 2, 0.2, False),  # window not filled
        ([10, 9.9, 9.8, 9.7, 9.6], 4, 0.5, True),  # a creep of gains (0.1 each) that Stall misses
    ],
)
def test_convergence_window(history: list[float], window: int, tol: float, fires: bool) -> None:
    st = FakeState(history=[float(h) for h in history])
    assert ConvergenceWindow(window, tol)(st) == ("window" if fires else None)
    if history == [10, 9.9, 9.8, 9.7, 9.6]:
        assert Stall(4, 0.05)(st) is None


def test_any_of_first_member_wins() -> None:
    st = FakeState(history=[5.0, 5.0, 5.0], elapsed=10.0)
    assert AnyOf(Stall(2), TimeLimit(1.0))(st) == "stall"
    assert AnyOf(TimeLimit(1.0), Stall(2))(st) == "time_limit"
    assert AnyOf(MaxGenerations(9), Stall(5))(st) is None
    assert AnyOf()(st) is None
    assert isinstance(AnyOf(Stall(2)), StopCriterion)


@pytest.mark.parametrize(
    "make",
    [lambda: MaxGenerations(-1), lambda: MaxGenerations(1.5), lambda: TimeLimit(0.0),
     lambda: TimeLimit(float("nan")), lambda: Stall(0), lambda: Stall(2, -1.0),
     lambda: Converged(float("nan")), lambda: ConvergenceWindow(0, 1.0), lambda: AnyOf(3)],
)
def test_bad_criteria(make) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(UuvplanError):
        make()


# --------------------------------------------------------------------------- iterable solver


def test_iteration_equals_minimize() -> None:
    p = DEParams(pop_size=12, max_generations=25, stall_generations=6, strategy="rand1")
    ref = minimize(sphere, [-3] * 4, [3] * 4, p, np.random.default_rng(11))
    solver = DifferentialEvolution(sphere, [-3] * 4, [3] * 4, p, np.random.default_rng(11))
    gens = [st.generation for st in solver]
    assert gens == list(range(1, ref.n_generations + 1))
    res = solver.result()
    assert np.array_equal(res.population, ref.population)
    assert np.array_equal(res.history, ref.history)
    assert res.stop_reason == ref.stop_reason
    with pytest.raises(StopIteration):
        next(solver)


def test_one_generation_per_next_and_explicit_state() -> None:
    p = DEParams(pop_size=8, max_generations=100)
    solver = DifferentialEvolution(sphere, [-1, -1], [1, 1], p, np.random.default_rng(2))
    assert solver.state.generation == 0 and solver.state.n_evaluations == 8
    st = next(solver)
    assert st.generation == 1 and st.n_evaluations == 16 and len(st.history) == 2
    assert st.cost == float(np.min(st.costs)) and np.array_equal(st.x, st.population[st.best])
    solver.stop("mine")
    assert solver.stopped and solver.result().stop_reason == "mine"
    with pytest.raises(StopIteration):
        next(solver)


def test_custom_criterion_replaces_params() -> None:
    p = DEParams(pop_size=10, max_generations=1000)
    solver = DifferentialEvolution(sphere, [-2] * 3, [2] * 3, p, np.random.default_rng(4),
                                   stop=AnyOf(ConvergenceWindow(5, 1e-3), MaxGenerations(400)))
    for _ in solver:
        pass
    r = solver.result()
    assert r.stop_reason in ("window", "max_generations")
    h = r.history
    if r.stop_reason == "window":
        # it fired at the first generation whose 5-generation gain fell below 1e-3
        assert h[-6] - h[-1] < 1e-3
        assert all(h[g - 5] - h[g] >= 1e-3 for g in range(5, len(h) - 1))


def test_stop_criterion_of_params_order() -> None:
    crit = stop_criterion(DEParams(max_generations=3, stall_generations=2, tol=0.5, time_limit=9.0))
    assert isinstance(crit, AnyOf)
    assert [type(c) for c in crit.criteria] == [Stall, Converged, MaxGenerations, TimeLimit]
    # stall and max generations fire together: stall is named, as minimize always did
    st = FakeState(history=[1.0, 1.0, 1.0, 1.0], costs=np.array([0.0, 5.0]))
    assert crit(st) == "stall"


def test_zero_generations_and_time_limit_before_first() -> None:
    s = DifferentialEvolution(sphere, [0], [1], DEParams(max_generations=0), np.random.default_rng(0))
    assert s.stopped and s.result().stop_reason == "max_generations"
    assert list(s) == []

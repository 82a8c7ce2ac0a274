"""Tests of the Differential Evolution engine."""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.errors import UuvplanError
from uuvplan.optim import STRATEGIES, DEParams, DEResult, minimize


def sphere(x: np.ndarray) -> np.ndarray:
    return np.sum(x**2, axis=1)


def rosenbrock(x: np.ndarray) -> np.ndarray:
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


@pytest.mark.parametrize("strategy", sorted(STRATEGIES))
def test_sphere_minimum(strategy: str) -> None:
    params = DEParams(pop_size=30, strategy=strategy, max_generations=300)
    res = minimize(sphere, [-5] * 5, [5] * 5, params, np.random.default_rng(1))
    assert res.cost < 1e-6
    assert np.allclose(res.x, 0.0, atol=1e-3)
    assert res.n_evaluations == 30 * 301
    assert res.history.shape == (301,)
    assert np.all(np.diff(res.history) <= 0)


def test_rosenbrock_minimum() -> None:
    params = DEParams(pop_size=40, strategy="rand1", scale=0.6, crossover=0.9, max_generations=1500)
    res = minimize(rosenbrock, [-2] * 3, [2] * 3, params, np.random.default_rng(3))
    assert np.allclose(res.x, 1.0, atol=1e-2)


def test_paper_strategy_rosenbrock_2d() -> None:
    params = DEParams(pop_size=30, max_generations=600)
    res = minimize(rosenbrock, [-2, -2], [2, 2], params, np.random.default_rng(5))
    assert np.allclose(res.x, 1.0, atol=2e-2)


def test_reproducible_and_bounds() -> None:
    p = DEParams(pop_size=10, max_generations=20)
    for boundary in ("reflect", "clip", "random"):
        pp = DEParams(pop_size=10, max_generations=20, boundary=boundary)
        r = minimize(lambda x: -np.sum(x, axis=1), [0, 0], [1, 2], pp, np.random.default_rng(0))
        assert np.all(r.population >= [0, 0]) and np.all(r.population <= [1, 2])
    a = minimize(sphere, [-1, -1], [1, 1], p, np.random.default_rng(7))
    b = minimize(sphere, [-1, -1], [1, 1], p, np.random.default_rng(7))
    assert np.array_equal(a.population, b.population)


def test_warm_start_population_and_x0() -> None:
    p = DEParams(pop_size=10, max_generations=0)
    init = np.full((3, 4), 0.25)
    r = minimize(sphere, [-1] * 4, [1] * 4, p, np.random.default_rng(0), init_population=init)
    assert np.array_equal(r.population[:3], init)
    r = minimize(sphere, [-1] * 4, [1] * 4, p, np.random.default_rng(0), x0=np.zeros(4))
    assert r.cost == 0.0
    # a bigger warm population keeps its best members
    big = np.vstack([np.zeros((1, 4)), np.full((20, 4), 0.9)])
    r = minimize(sphere, [-1] * 4, [1] * 4, p, np.random.default_rng(0), init_population=big)
    assert r.population.shape == (10, 4) and r.cost == 0.0
    # re-planning from a previous result continues from its best
    prev = minimize(sphere, [-1] * 4, [1] * 4, DEParams(pop_size=10, max_generations=50),
                    np.random.default_rng(1))
    again = minimize(sphere, [-1] * 4, [1] * 4, DEParams(pop_size=10, max_generations=1),
                     np.random.default_rng(2), init_population=prev.population)
    assert again.cost <= prev.cost


def test_stopping_rules_and_callback() -> None:
    r = minimize(lambda x: np.zeros(len(x)), [0], [1],
                 DEParams(pop_size=5, stall_generations=3), np.random.default_rng(0))
    assert r.stop_reason == "stall" and r.n_generations == 3
    r = minimize(sphere, [-1], [1], DEParams(pop_size=5, tol=1.0), np.random.default_rng(0))
    assert r.stop_reason == "converged"
    r = minimize(sphere, [-1], [1], DEParams(pop_size=5), np.random.default_rng(0),
                 callback=lambda s: s.n_generations >= 4)
    assert r.stop_reason == "callback" and r.n_generations == 4
    r = minimize(sphere, [-1], [1], DEParams(pop_size=5, max_generations=10**9, time_limit=0.05),
                 np.random.default_rng(0))
    assert r.stop_reason == "time_limit"


def test_callable_strategy_and_roundtrip() -> None:
    calls = []

    def mine(pop, costs, best, f, rng):
        calls.append(1)
        return pop + f * rng.standard_normal(pop.shape) * 0.1

    r = minimize(sphere, [-1, -1], [1, 1], DEParams(pop_size=6, strategy=mine, max_generations=5),
                 np.random.default_rng(0))
    assert len(calls) == 5
    assert DEResult.from_dict(r.to_dict()).cost == r.cost


def test_bad_input() -> None:
    with pytest.raises(UuvplanError, match="pop_size"):
        DEParams(pop_size=2)
    with pytest.raises(UuvplanError, match="strategy"):
        DEParams(strategy="nope")
    with pytest.raises(UuvplanError, match="rng"):
        minimize(sphere, [0], [1], DEParams())
    with pytest.raises(UuvplanError, match="cost function"):
        minimize(lambda x: np.zeros(1), [0], [1], DEParams(), np.random.default_rng(0))


@pytest.mark.parametrize("boundary", ["reflect", "clip", "none"])
def test_compiled_paper_generation_is_the_numpy_one(boundary: str) -> None:
    # The compiled trial generation (optim/_kernels.py) draws the same numbers and does the
    # same arithmetic as _paper, the crossover and _apply_bounds: the same run bit for bit.
    from uuvplan.optim.de import DifferentialEvolution

    def rastrigin(x: np.ndarray) -> np.ndarray:
        return 10.0 * x.shape[1] + np.sum(x**2 - 10.0 * np.cos(2.0 * np.pi * x), axis=1)

    params = DEParams(pop_size=30, strategy="paper", boundary=boundary, max_generations=100)
    lo, hi = -5.0 * np.ones(8), 5.0 * np.ones(8)
    hi[3] = lo[3]  # a dimension of zero width
    compiled = DifferentialEvolution(rastrigin, lo, hi, params, np.random.default_rng(4))
    plain = DifferentialEvolution(rastrigin, lo, hi, params, np.random.default_rng(4))
    assert compiled._compiled is not None
    plain._compiled = None
    for _ in range(100):
        compiled.step()
        plain.step()
    assert np.array_equal(compiled.state.population, plain.state.population)
    assert np.array_equal(compiled.state.costs, plain.state.costs)
    if boundary != "none":
        assert np.all(compiled.state.population >= lo) and np.all(compiled.state.population <= hi)

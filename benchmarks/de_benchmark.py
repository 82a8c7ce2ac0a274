"""Compare uuvplan's DE engine with scipy.optimize.differential_evolution.

Standard test functions (sphere, Rosenbrock, Rastrigin, Ackley) in ``--dim``
dimensions; every method gets the same population size and generation budget
(scipy is run with ``polish=False``, ``tol=0`` and ``updating="deferred"``,
i.e. a vectorised population like ours).  Prints the median best cost and the
median time over the seeds.  Timings are wall-clock on a possibly shared
machine: treat them as noisy.

    .venv/bin/python benchmarks/de_benchmark.py --dim 10 --seeds 5
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np
from scipy.optimize import differential_evolution

from uuvplan.optim.de import DEParams, minimize


def sphere(x: np.ndarray) -> np.ndarray:
    return np.sum(x**2, axis=-1)


def rosenbrock(x: np.ndarray) -> np.ndarray:
    return np.sum(100.0 * (x[..., 1:] - x[..., :-1] ** 2) ** 2 + (1 - x[..., :-1]) ** 2, axis=-1)


def rastrigin(x: np.ndarray) -> np.ndarray:
    return 10.0 * x.shape[-1] + np.sum(x**2 - 10.0 * np.cos(2 * np.pi * x), axis=-1)


def ackley(x: np.ndarray) -> np.ndarray:
    d = x.shape[-1]
    return (-20.0 * np.exp(-0.2 * np.sqrt(np.sum(x**2, axis=-1) / d))
            - np.exp(np.sum(np.cos(2 * np.pi * x), axis=-1) / d) + 20.0 + np.e)


FUNCTIONS = {"sphere": (sphere, 5.12), "rosenbrock": (rosenbrock, 2.048),
             "rastrigin": (rastrigin, 5.12), "ackley": (ackley, 32.768)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dim", type=int, default=10)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--pop", type=int, default=50)
    ap.add_argument("--generations", type=int, default=1000)
    args = ap.parse_args(argv)
    d, pop, gens = args.dim, args.pop, args.generations
    print(f"dim {d}, population {pop}, {gens} generations, {args.seeds} seeds; median best cost "
          "(global minimum 0) and median seconds")
    print(f"{'function':12s} {'method':32s} {'median best':>12s} {'med s':>7s}")
    for name, (f, b) in FUNCTIONS.items():
        lo, hi = -b * np.ones(d), b * np.ones(d)
        rows = {}
        for strat, F, cr in (("paper", 0.7, 0.9), ("rand1", 0.5, 0.9), ("best1", 0.5, 0.9),
                             ("current-to-best1", 0.5, 0.9)):
            costs, secs = [], []
            for seed in range(args.seeds):
                t = time.perf_counter()
                r = minimize(f, lo, hi, DEParams(pop_size=pop, scale=F, crossover=cr,
                                                 strategy=strat, max_generations=gens),
                             np.random.default_rng(seed))
                secs.append(time.perf_counter() - t)
                costs.append(r.cost)
            rows[f"uuvplan {strat} F={F}"] = (costs, secs)
        for strat in ("rand1bin", "best1bin"):
            costs, secs = [], []
            for seed in range(args.seeds):
                t = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = differential_evolution(
                        lambda x, f=f: f(x.T), list(zip(lo, hi, strict=True)), strategy=strat,
                        popsize=max(1, pop // d), maxiter=gens, tol=0, atol=0, mutation=0.5,
                        recombination=0.9, polish=False, vectorized=True, updating="deferred",
                        rng=np.random.default_rng(seed))
                secs.append(time.perf_counter() - t)
                costs.append(float(r.fun))
            rows[f"scipy {strat} F=0.5"] = (costs, secs)
        for label, (costs, secs) in rows.items():
            print(f"{name:12s} {label:32s} {statistics.median(costs):12.3e} "
                  f"{statistics.median(secs):7.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

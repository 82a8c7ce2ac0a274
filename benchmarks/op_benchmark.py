"""Orienteering benchmark of the route planners.

Runs a method over every instance of a folder (recursively: ``*.txt`` in the
Tsiligirides / Chao format, ``*.oplib``) with several seeds and prints a table
(instance, best known, best / median value, gap %, median seconds) and a
summary line; then the route-evaluation rate of ``de`` on 20 stations and
the exact solver's time on 20-station problems like the paper's default
mission (random stations in 10 x 10 x 1 km, 2.82 m/s, T_M = 14,400 s).

    .venv/bin/python benchmarks/op_benchmark.py --method de-ls --seeds 5
    .venv/bin/python benchmarks/op_benchmark.py --data ../shared/data/op/chao --method de

Timings are wall-clock on a possibly shared machine: treat them as noisy.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from uuvplan.errors import UuvplanError
from uuvplan.optim.de import DEParams
from uuvplan.route import ExactParams, RouteProblem, plan_route, read_instance
from uuvplan.route.de_planner import _setup
from uuvplan.route.decode import decode_population

REPO = Path(__file__).resolve().parents[1]


def default_like(seed: int, n: int = 20) -> RouteProblem:
    """Random problem like the paper's default mission (values 1..10)."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform([0, 0, 0], [10_000, 10_000, 1_000], (n, 3))
    vals = rng.integers(1, 11, n).astype(float)
    return RouteProblem.from_positions(pos, vals, 2.82, 0, n - 1, 14_400.0)


def tight_like(seed: int, n: int = 20) -> RouteProblem:
    """As :func:`default_like` but with T_M = 7,200 s, so the selection matters."""
    p = default_like(seed, n)
    return RouteProblem(p.positions, p.values, p.travel_time, p.start, p.goal, 7_200.0)


def evaluation_rate(n: int = 20, pop: int = 40, reps: int = 300) -> float:
    """Route evaluations (decode + C_R) per second of ``de``'s cost function."""
    prob = default_like(0, n)
    prob = RouteProblem(prob.positions, prob.values, prob.travel_time, 0, n - 1, 7_200.0)
    s = _setup(prob)
    rng = np.random.default_rng(0)
    keys = rng.random((pop, s.cand.size))
    decode_population(keys, s.cand, s.tt, s.base, prob.budget, s.values)  # compile / load
    t = time.perf_counter()
    for _ in range(reps):
        _, _, times, vals = decode_population(keys, s.cand, s.tt, s.base, prob.budget, s.values)
        prob.cost_of(vals, times)
    return reps * pop / (time.perf_counter() - t)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(REPO.parent / "shared" / "data"),
                    help="folder with instances (default ../shared/data; its op/ "
                    "tsiligirides and chao sets are used when it has an op/ folder)")
    ap.add_argument("--method", default="de-ls", choices=["de", "de-ls", "exact"])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--time-limit", type=float, default=None, help="per run [s]")
    ap.add_argument("--pattern", default="", help="only instances whose name contains this")
    ap.add_argument("--skip-instances", action="store_true")
    args = ap.parse_args(argv)

    data = Path(args.data)
    if (data / "op").is_dir():
        folders = [data / "op" / "tsiligirides", data / "op" / "chao"]
        bks_file = data / "op" / "bks.csv"
    else:
        folders = [data]
        bks_file = next((p / "bks.csv" for p in [data, *data.parents] if (p / "bks.csv").exists()),
                        None)
    bks: dict[str, float] = {}
    if bks_file is not None and bks_file.exists():
        with open(bks_file, newline="") as fh:
            bks = {r["instance"]: float(r["best_known_score"]) for r in csv.DictReader(fh)}
    files = sorted(f for d in folders for f in d.rglob("*")
                   if f.suffix in (".txt", ".oplib") and f.name != "OP_format_original.txt"
                   and "solutions" not in f.parts and args.pattern in f.stem)

    if not args.skip_instances:
        print(f"method {args.method}, {args.seeds} seed(s), {len(files)} instances")
        print(f"{'instance':44s} {'best known':>10s} {'best':>8s} {'median':>8s} {'gap %':>7s} {'med s':>7s}")
        at_bks, gaps, med_times = 0, [], []
        for f in files:
            try:
                inst = read_instance(f)
            except UuvplanError as exc:
                print(f"{f.name}: {exc}", file=sys.stderr)
                continue
            params = None
            if args.time_limit is not None:
                params = (ExactParams(time_limit=args.time_limit) if args.method == "exact"
                          else DEParams(**{**(DEParams().__dict__),
                                           "time_limit": args.time_limit}))
            vals, secs = [], []
            seeds = 1 if args.method == "exact" else args.seeds
            for seed in range(seeds):
                t = time.perf_counter()
                r = plan_route(inst.problem, args.method, np.random.default_rng(seed), params)
                secs.append(time.perf_counter() - t)
                vals.append(r.value)
            best, med = max(vals), statistics.median(vals)
            ref = bks.get(f.stem, bks.get(inst.name, float("nan")))
            gap = 100.0 * (ref - med) / ref if ref and ref == ref else float("nan")
            if ref == ref:
                at_bks += med >= ref - 1e-9
                gaps.append(gap)
            med_times.append(statistics.median(secs))
            print(f"{f.stem:44s} {ref:10.0f} {best:8.0f} {med:8.1f} {gap:7.2f} {med_times[-1]:7.3f}")
        if med_times:
            n_ref = len(gaps)
            print(f"summary: {at_bks}/{n_ref} instances at best known "
                  f"({100.0 * at_bks / max(n_ref, 1):.1f} %), worst gap {max(gaps, default=0):.2f} %, "
                  f"median time {statistics.median(med_times):.3f} s, max median time "
                  f"{max(med_times):.3f} s")

    print(f"de route evaluations per second (20 stations, one process): {evaluation_rate():,.0f}")
    for make, label in ((default_like, "T_M 14,400 s (default)"), (tight_like, "T_M 7,200 s (tight)")):
        times, proven = [], 0
        for seed in range(5):
            r = plan_route(make(seed), "exact", params=ExactParams(time_limit=60.0))
            times.append(r.wall_time)
            proven += r.message.startswith("optimal")
        print(f"exact, 20-station default-like problems, {label}, 5 seeds: {proven}/5 proven "
              f"optimal, times " + " ".join(f"{t:.2f}" for t in times) + " s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

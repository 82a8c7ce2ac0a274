"""Orienteering benchmark of the route planners against the best-known scores.

Runs a method on every instance of the shared benchmark sets (Tsiligirides
sets 1-3, Chao's 64- and 66-node sets, OPLib generations 1-3) for each seed
and prints

* a per-set table: instances, runs at the best known score (and instances
  at it for every seed), mean and worst gap [%], median and max seconds per
  run (wall clock and CPU time of this process);
* one line per seed: runs at the best known score and the worst gap;
* every run below the best known score, and every instance where a run
  beat the listed score (``bks.csv`` lists lower bounds for some OPLib
  instances).

    .venv/bin/python benchmarks/op_benchmark.py                       # de-ls, seeds 1-5
    .venv/bin/python benchmarks/op_benchmark.py --seeds 1-2 --sets oplib
    .venv/bin/python benchmarks/op_benchmark.py --method de --seeds 1
    .venv/bin/python benchmarks/op_benchmark.py --exact-reference     # also time the MILP

Timings are per run, one process, one core; on a shared machine wall-clock
numbers are noisy, the CPU column is the steadier one.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from uuvplan.route import RouteProblem, plan_route, read_instance
from uuvplan.route.de_planner import DELS_DEFAULTS, DELSParams

REPO = Path(__file__).resolve().parents[1]

#: (label, sub-folder of the data folder, file suffix); the first five are the literature sets.
SETS = (
    ("tsiligirides/set1", "tsiligirides/set1", ".txt"),
    ("tsiligirides/set2", "tsiligirides/set2", ".txt"),
    ("tsiligirides/set3", "tsiligirides/set3", ".txt"),
    ("chao/set_64", "chao/set_64", ".txt"),
    ("chao/set_66", "chao/set_66", ".txt"),
    ("oplib/gen1", "oplib/gen1", ".oplib"),
    ("oplib/gen2", "oplib/gen2", ".oplib"),
    ("oplib/gen3", "oplib/gen3", ".oplib"),
)


@dataclass
class Run:
    set: str
    instance: str
    seed: int
    value: float
    best_known: float
    wall: float
    cpu: float
    proven: bool = False  # exact: optimality proven

    @property
    def gap(self) -> float:
        """Gap to the best known score [%] (negative: better than listed)."""
        return 100.0 * (self.best_known - self.value) / self.best_known if self.best_known else 0.0

    @property
    def at_best(self) -> bool:
        return self.value >= self.best_known - 1e-9


def parse_seeds(text: str) -> list[int]:
    """``"1-5"``, ``"1,3,7"`` or ``"5"`` (= 1-5) -> list of seeds."""
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            lo, hi = part.split("-", 1)
            out.extend(range(int(lo), int(hi) + 1))
        elif "," in text:
            out.append(int(part))
        else:
            out.extend(range(1, int(part) + 1))
    if not out:
        raise argparse.ArgumentTypeError(f"--seeds {text!r}: give e.g. 1-5 or 1,2,3")
    return out


def default_like(seed: int, n: int = 20, budget: float = 14_400.0) -> RouteProblem:
    """Random problem like the paper's default mission (values 1..10)."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform([0, 0, 0], [10_000, 10_000, 1_000], (n, 3))
    vals = rng.integers(1, 11, n).astype(float)
    return RouteProblem.from_positions(pos, vals, 2.82, 0, n - 1, budget)


def exact_reference() -> None:
    """Time the MILP on 20-station problems like the paper's default mission."""
    from uuvplan.route import ExactParams

    for budget, label in ((14_400.0, "T_M 14,400 s (default)"), (7_200.0, "T_M 7,200 s (tight)")):
        times, proven = [], 0
        for seed in range(5):
            r = plan_route(default_like(seed, budget=budget), "exact",
                           params=ExactParams(time_limit=60.0))
            times.append(r.wall_time)
            proven += r.message.startswith("optimal")
        print(f"exact, 20-station default-like problems, {label}, 5 seeds: {proven}/5 proven "
              "optimal, times " + " ".join(f"{t:.2f}" for t in times) + " s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(REPO.parent / "shared" / "data" / "op"),
                    help="the op benchmark folder (with bks.csv); default ../shared/data/op")
    ap.add_argument("--method", default="de-ls", choices=["de", "de-ls", "exact"])
    ap.add_argument("--seeds", type=parse_seeds, default=parse_seeds("1-5"),
                    help="seeds, e.g. 1-5 (default) or 1,4")
    ap.add_argument("--sets", default="", help="only sets whose label contains this (e.g. oplib)")
    ap.add_argument("--pattern", default="", help="only instances whose name contains this")
    ap.add_argument("--per-instance", action="store_true", help="print one line per instance")
    ap.add_argument("--time-limit", type=float, default=None,
                    help="exact: seconds per instance (default: ExactParams' 60 s)")
    ap.add_argument("--exact-reference", action="store_true",
                    help="also time the MILP on 20-station default-like problems")
    for name in ("starts", "kicks", "stall", "restart", "race", "race_kicks"):
        ap.add_argument(f"--{name.replace('_', '-')}", type=int, default=None,
                        help=f"de-ls {name} (DELSParams)")
    for name in ("strength", "accept"):
        ap.add_argument(f"--{name}", type=float, default=None, help=f"de-ls {name} (DELSParams)")
    args = ap.parse_args(argv)

    data = Path(args.data)
    if (data / "op").is_dir():
        data = data / "op"
    bks_file = data / "bks.csv"
    if not bks_file.exists():
        print(f"error: --data: {bks_file} not found; point --data at the op benchmark folder",
              file=sys.stderr)
        return 2
    with open(bks_file, newline="") as fh:
        bks = {r["instance"]: float(r["best_known_score"]) for r in csv.DictReader(fh)}

    params: object = None
    if args.method == "exact" and args.time_limit is not None:
        from uuvplan.route.exact import ExactParams

        params = ExactParams(time_limit=args.time_limit)
    if args.method == "de-ls":
        tuned = {k: getattr(args, k) for k in ("starts", "kicks", "stall", "restart", "strength",
                                               "accept", "race", "race_kicks")
                 if getattr(args, k) is not None}
        params = replace(DELS_DEFAULTS, **tuned) if tuned else DELS_DEFAULTS
        assert isinstance(params, DELSParams)
        print(f"method de-ls: {params.starts} starts, {params.kicks} kicks, stall {params.stall}, "
              f"restart {params.restart}, strength {params.strength}, accept {params.accept}, "
              f"race {getattr(params, 'race', 0)} x {getattr(params, 'race_kicks', 0)} kicks; "
              f"DE pop {params.de.pop_size}, {params.de.max_generations} generations")
    else:
        print(f"method {args.method}")
    seeds = [0] if args.method == "exact" else args.seeds
    print(f"seeds {seeds[0]}-{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1))
          else f"seeds {seeds}")

    # compile / load the kernels outside the timed runs
    warm = read_instance(sorted((data / "tsiligirides" / "set2").glob("*.txt"))[0]).problem
    if args.method != "exact":
        plan_route(warm, args.method, np.random.default_rng(0), params)

    runs: list[Run] = []
    for label, folder, suffix in SETS:
        if args.sets not in label:
            continue
        files = sorted(f for f in (data / folder).glob(f"*{suffix}") if args.pattern in f.stem)
        for f in files:
            inst = read_instance(f)
            ref = bks.get(f.stem, float("nan"))
            for seed in seeds:
                w, c = time.perf_counter(), time.process_time()
                r = plan_route(inst.problem, args.method, np.random.default_rng(seed), params)
                w, c = time.perf_counter() - w, time.process_time() - c
                if not r.feasible or inst.problem.check_route(r.route) is not None:
                    print(f"{f.stem} seed {seed}: INVALID route ({r.message})", file=sys.stderr)
                    return 1
                runs.append(Run(label, f.stem, seed, r.value, ref, w, c,
                                r.message.startswith("optimal")))
            if args.per_instance:
                mine = [x for x in runs if x.instance == f.stem]
                vals = [x.value for x in mine]
                print(f"  {f.stem:40s} best known {ref:7.0f}  values "
                      + " ".join(f"{v:.0f}" for v in vals)
                      + f"  median {statistics.median(x.wall for x in mine):.3f} s", flush=True)

    if not runs:
        print("no instance matched", file=sys.stderr)
        return 2
    head = (f"{'set':20s} {'inst':>4s} {'runs at bks':>12s} {'inst at bks':>11s} {'mean gap %':>10s} "
            f"{'worst gap %':>11s} {'med s':>6s} {'max s':>6s} {'cpu med':>7s} {'cpu max':>7s}")
    print()
    print(head)
    print("-" * len(head))

    def row(label: str, rs: list[Run]) -> None:
        names = sorted({x.instance for x in rs})
        all_seeds = sum(all(x.at_best for x in rs if x.instance == nm) for nm in names)
        gaps = [max(x.gap, 0.0) for x in rs]
        walls = [x.wall for x in rs]
        cpus = [x.cpu for x in rs]
        print(f"{label:20s} {len(names):4d} {sum(x.at_best for x in rs):5d}/{len(rs):<6d} "
              f"{all_seeds:5d}/{len(names):<5d} {statistics.fmean(gaps):10.3f} {max(gaps):11.3f} "
              f"{statistics.median(walls):6.3f} {max(walls):6.3f} {statistics.median(cpus):7.3f} "
              f"{max(cpus):7.3f}")

    for label, _, _ in SETS:
        rs = [x for x in runs if x.set == label]
        if rs:
            row(label, rs)
    if args.method == "exact":
        print()
        for label, _, _ in SETS:
            rs = [x for x in runs if x.set == label]
            if rs:
                ts = [x.wall for x in rs if x.proven]
                print(f"exact {label:20s} proven optimal {sum(x.proven for x in rs)}/{len(rs)}; "
                      f"median {statistics.median(x.wall for x in rs):.2f} s, max "
                      f"{max(x.wall for x in rs):.2f} s over all"
                      + (f"; proven ones median {statistics.median(ts):.2f} s" if ts else ""))
    lit = [x for x in runs if not x.set.startswith("oplib")]
    opl = [x for x in runs if x.set.startswith("oplib")]
    print("-" * len(head))
    if lit:
        row("literature (89)", lit)
    if opl:
        row("oplib gen1-3 (27)", opl)
    row("all", runs)
    small = [x for x in runs if read_n(x, data) <= 101]
    if small:
        print(f"instances of <= 101 nodes: median {statistics.median(x.wall for x in small):.3f} s, "
              f"max {max(x.wall for x in small):.3f} s wall; median "
              f"{statistics.median(x.cpu for x in small):.3f} s, max {max(x.cpu for x in small):.3f} s "
              "CPU per run")
        slow = sorted(small, key=lambda x: -x.cpu)[:5]
        print("slowest runs (CPU s): " + ", ".join(f"{x.instance} seed {x.seed} {x.cpu:.2f}"
                                                   for x in slow))

    print()
    for seed in seeds:
        rs = [x for x in runs if x.seed == seed]
        worst = max(rs, key=lambda x: x.gap)
        print(f"seed {seed}: {sum(x.at_best for x in rs)}/{len(rs)} at best known, worst gap "
              f"{max(worst.gap, 0.0):.3f} % ({worst.instance})")
    below = [x for x in runs if not x.at_best]
    if below:
        print("\nbelow best known:")
        for x in below:
            print(f"  {x.instance} seed {x.seed}: {x.value:g} < {x.best_known:g} ({x.gap:.2f} %)")
    above = sorted({(x.instance, x.best_known, max(y.value for y in runs if y.instance == x.instance))
                    for x in runs if x.value > x.best_known + 1e-9})
    for name, ref, best in above:
        print(f"above best known: {name} {best:g} > {ref:g}")
    if args.exact_reference:
        print()
        exact_reference()
    return 0


_N_CACHE: dict[str, int] = {}


def read_n(run: Run, data: Path) -> int:
    """Number of nodes of a run's instance (from bks.csv's n_nodes column)."""
    if not _N_CACHE:
        with open(data / "bks.csv", newline="") as fh:
            _N_CACHE.update({r["instance"]: int(r["n_nodes"]) for r in csv.DictReader(fh)})
    return _N_CACHE.get(run.instance, 0)


if __name__ == "__main__":
    raise SystemExit(main())

"""Monte Carlo missions against the exact optimum of their initial network.

For each run of a finished ``uuvplan experiment montecarlo`` folder this rebuilds
the run's world and mission exactly as the experiment flew it (its own random
stream, :func:`uuvplan.experiments.specs.run_spec`), makes the mission's first
route problem (the initial network, with the planner's own leg-time estimates
``T_ij``, the battery less the reserve) and solves it with the exact
branch-and-cut (``uuvplan.route`` method ``exact``).  It prints, per run, the
mission's collected value, the exact optimum, their ratio, the unused battery,
the stations visited by the mission and by the optimum's route, and the
stations left; then the mean and worst ratio and the lowest visited fractions.

The ratio is a yardstick, not a bound: the mission re-plans in a changing
world (stations die and drift, legs take longer than estimated, some stations
cannot be reached within the limits), so it can be below 1 for good reasons,
and above 1 where the estimates were pessimistic.

Usage::

    python benchmarks/exact_ratio_benchmark.py --runs DIR [--only 1-30] [--time-limit 20]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

from uuvplan.experiments.protocols import montecarlo_mission
from uuvplan.experiments.specs import run_spec
from uuvplan.route import ExactParams, plan_route


def initial_problem(index: int, seed: int, params: dict) -> tuple[object, int]:
    """The first route problem of Monte Carlo run ``index`` (0-based) and its station count."""
    mission, _, n_stations = montecarlo_mission(run_spec(index, seed, params))
    mission._global_plan("initial")  # the base layer builds (and keeps) its first problem
    problem = mission.base.first_problem
    mission.base.close()
    return problem, n_stations


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", required=True, help="a finished experiment montecarlo folder")
    ap.add_argument("--only", default=None, help="runs to check, e.g. 1-30 (1-based, default all)")
    ap.add_argument("--time-limit", type=float, default=20.0, help="exact solver limit per run [s]")
    args = ap.parse_args(argv)
    folder = Path(args.runs)
    if not (folder / "experiment.json").is_file() or not (folder / "runs.jsonl").is_file():
        ap.error(f"--runs {args.runs}: not a finished `uuvplan experiment montecarlo` folder "
                 "(experiment.json and runs.jsonl)")
    if not args.time_limit > 0:
        ap.error(f"--time-limit {args.time_limit}: give a positive number of seconds")
    meta = json.loads((folder / "experiment.json").read_text())["identity"]
    records = {}
    for line in (folder / "runs.jsonl").read_text().splitlines():
        rec = json.loads(line)
        if rec.get("status") == "ok":
            records[int(rec["index"])] = rec["result"]
    wanted = sorted(records)
    if args.only:
        lo, _, hi = args.only.partition("-")
        if not (lo.isdigit() and (hi or lo).isdigit()):
            ap.error(f"--only {args.only}: give runs as N or LO-HI (1-based)")
        wanted = [i for i in wanted if int(lo) - 1 <= i <= int(hi or lo) - 1]
    print(f"{'run':>4} {'n':>3} {'value':>6} {'exact':>6} {'ratio':>6} {'gap':>6} {'unused%':>7} "
          f"{'visited':>7} {'exact':>5}  left")
    ratios, fractions = [], []
    for i in wanted:
        rec = records[i]
        problem, n = initial_problem(i, int(meta["seed"]), meta["params"])
        exact = plan_route(problem, method="exact", params=ExactParams(time_limit=args.time_limit))
        opt = float(exact.value)
        ratio = float(rec["total_value"]) / opt if opt > 0 else float("nan")
        ratios.append(ratio)
        proved = f"{100 * exact.gap:.1f}%" if exact.gap is not None else "?"
        unused = rec.get("unused_battery")
        unused_s = f"{100 * unused:7.1f}" if isinstance(unused, int | float) else f"{'-':>7}"
        # Stations visited (start and goal included) by the mission and by the exact optimum's route.
        visited = int(rec.get("visited_stations", 0))
        fractions.append((visited / n, len(exact.route) / n))
        print(f"{i + 1:>4} {n:>3} {rec['total_value']:6g} {opt:6g} {ratio:6.3f} {proved:>6} {unused_s} "
              f"{visited:>7} {len(exact.route):>5}  {rec.get('left_summary', '')}", flush=True)
    if ratios:
        print(f"\nruns {len(ratios)}: mission value / exact optimum of the initial network: "
              f"mean {statistics.fmean(ratios):.3f}, worst {min(ratios):.3f}, best {max(ratios):.3f}")
        print(f"lowest visited fraction: mission {min(f for f, _ in fractions):.2f}, "
              f"exact optimum of the initial network {min(e for _, e in fractions):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

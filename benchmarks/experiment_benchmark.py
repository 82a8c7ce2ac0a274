"""Experiment benchmark: Monte Carlo throughput (1 vs N workers) and the Table II trials.

Targets (issue 6, then issues 11 and 26):

* 100 Monte Carlo runs with the default planners on 2 workers in <= 150 s on a 2-core
  machine (issue 26, set for today's planners, with their reachability and flyability
  checks; issue 11 had asked for 120 s of the planners then, issue 6 for 5 minutes);
  runs per minute for 1 and 2 workers (scaling);
* trials: 30/30 successful missions; our Table II next to the paper's means.

Both print the unused battery and the stations left per run and count the runs flagged
hollow (most of the battery unused while stations were left; issue 22).

Usage::

    .venv/bin/python benchmarks/experiment_benchmark.py                  # full (minutes)
    .venv/bin/python benchmarks/experiment_benchmark.py --n 6 --trials 4 --scaling-n 4  # quick

The 1-worker measurement runs the first ``--scaling-n`` Monte Carlo runs in this process;
the N-worker measurement runs all ``--n`` on a process pool; both are timed from a fresh
output directory, and the runs they share must be identical (same seed, same results,
whichever executor).  The speed-up is taken on the same runs: the sum of the pool's runs'
own wall times against the pool's wall time (the first ``--scaling-n`` runs are a
different mix of station counts).  Timings are wall-clock and noisy on a shared machine.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from uuvplan.experiments.protocols import experiment_params, run_montecarlo, run_trials
from uuvplan.experiments.tables import compare_with_paper

#: Issue 26's target for 100 Monte Carlo runs on 2 workers [s].
TARGET_SECONDS_PER_100 = 150.0


def _montecarlo(n: int, workers: int, seed: int, out: Path, params: dict, stations: str) -> tuple:
    t0 = time.perf_counter()
    outcome = run_montecarlo(
        n, seed, stations=stations, params=params, out=out, workers=workers, progress=None
    )
    return outcome, time.perf_counter() - t0


#: Measured times differ from run to run by nature; every other field must be identical.
TIMING_KEYS = {"cpu_time", "wall_time"}


def _untimed(records: list, below: int | None = None) -> dict:
    return {
        r.index: {k: v for k, v in (r.result or {}).items() if k not in TIMING_KEYS}
        for r in records
        if below is None or r.index < below
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--n", type=int, default=100, help="Monte Carlo runs (default 100)")
    ap.add_argument(
        "--scaling-n", type=int, default=20, help="runs timed with 1 worker (default 20)"
    )
    ap.add_argument(
        "--workers", type=int, default=2, help="pool size of the N-worker run (default 2)"
    )
    ap.add_argument("--trials", type=int, default=30, help="Table II trials (default 30; 0: skip)")
    ap.add_argument("--stations", default="20-50", help="Monte Carlo station range (default 20-50)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--out", type=Path, default=None, help="keep outputs here (default: a temp dir)"
    )
    args = ap.parse_args(argv)

    root = args.out or Path(tempfile.mkdtemp(prefix="uuvplan-expbench-"))
    params = experiment_params()
    print(f"outputs in {root}; timings are wall-clock on a shared machine (noisy)")

    ok = True
    if args.n > 0:
        k = min(args.scaling_n, args.n)
        one, t_one = _montecarlo(k, 1, args.seed, root / "mc_w1", params, args.stations)
        many, t_many = _montecarlo(
            args.n, args.workers, args.seed, root / f"mc_w{args.workers}", params, args.stations
        )
        rpm_one, rpm_many = 60.0 * k / t_one, 60.0 * args.n / t_many
        a, b = _untimed(one.experiment.records), _untimed(many.experiment.records, k)
        same = a == b
        for i in sorted(set(a) & set(b)):
            diff = {key: (a[i][key], b[i].get(key)) for key in a[i] if a[i][key] != b[i].get(key)}
            if diff:
                print(f"run {i} differs between 1 and {args.workers} workers: {diff}")
        per100 = 100.0 * t_many / args.n
        print("\n## Monte Carlo throughput\n")
        print("| workers | runs | wall time (s) | runs / min |")
        print("|---|---|---|---|")
        print(f"| 1 | {k} | {t_one:.1f} | {rpm_one:.1f} |")
        print(f"| {args.workers} | {args.n} | {t_many:.1f} | {rpm_many:.1f} |")
        # The first k runs and all n differ in work (station counts are drawn per run), so the
        # speed-up is measured on the same runs: the sum of their own times against the pool's wall.
        work = sum(float((r.result or {}).get("wall_time", 0.0)) for r in many.experiment.records)
        print(f"\nspeed-up {work / t_many:.2f}x with {args.workers} workers on the same {args.n} runs "
              f"(their own times add up to {work:.1f} s; parallel efficiency "
              f"{100.0 * work / (args.workers * t_many):.0f} %); shared runs identical across "
              f"executors: {'yes' if same else 'NO'}")  # fmt: skip
        print(f"(runs / min of the first {k} on 1 worker against all {args.n}: {rpm_many / rpm_one:.2f}x, "
              "a different mix of station counts)")
        verdict = "meets" if per100 <= TARGET_SECONDS_PER_100 else "MISSES"
        print(
            f"100 runs at this rate: {per100:.0f} s ({verdict} issue 26's {TARGET_SECONDS_PER_100:.0f} s "
            "target)"
        )
        print(f"failed runs: {len(many.experiment.failed_records)}; {many.summary.summary()}\n")
        print(many.summary.to_markdown())
        ok &= same and not many.experiment.failed_records

    if args.trials > 0:
        t0 = time.perf_counter()
        trials = run_trials(
            args.trials, args.seed, params=params, out=root / "trials", workers=args.workers
        )
        dt = time.perf_counter() - t0
        print(f"\n## Table II trials ({args.trials} runs, {args.workers} workers, {dt:.1f} s)\n")
        print(trials.table.to_markdown())
        print(compare_with_paper(trials.table))
        print(trials.table.summary())
        ok &= trials.table.n_success == args.trials
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

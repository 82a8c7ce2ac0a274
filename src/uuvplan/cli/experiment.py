"""``uuvplan experiment``: the paper's 30 trials (Table II) and Monte Carlo runs (Fig. 12).

Runs execute on a local process pool (default, all cores), in this process
(``--workers 1``) or on a Dask cluster (``--scheduler tcp://HOST:8786`` or ``local:N``).
Results stream to ``--out/runs.jsonl``; the same command again resumes.  See
docs/experiments.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uuvplan.cli import common
from uuvplan.cli.mission import timeout_seconds
from uuvplan.experiments.runner import ExperimentError, ExperimentResult, parse_scheduler

#: Most runs one experiment may ask for (a run is a whole mission: 100,000 runs of ~10 s are
#: days of a cluster; the paper's protocols ask for 30 and 100).
MAX_RUNS = 100_000


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``experiment`` parser with its ``trials`` and ``montecarlo`` sub-commands."""
    p = sub.add_parser(
        "experiment",
        help="statistical evaluation: Table II trials, Fig. 12 Monte Carlo (resumable, parallel)",
        description="Repeat whole missions with transformed networks (paper Sec. IV). Results "
        "stream to OUT/runs.jsonl; running the same command again resumes.",
    )
    psub = p.add_subparsers(dest="protocol", metavar="PROTOCOL")
    t = psub.add_parser(
        "trials",
        help="Table II: the default network transformed by Gaussian noise per trial",
        description="Table II protocol: per trial the network is moved by Gaussian noise and a "
        "whole mission is flown. Writes table2.csv, table2.md and table2.png to --out and prints them.",
    )
    _common(t, n=30, out="experiment_trials")
    t.set_defaults(func=run_trials_cmd)
    m = psub.add_parser(
        "montecarlo",
        help="Fig. 12: station count uniform in a range, network transformed by Gaussian noise",
        description="Fig. 12 protocol: per run the station count is drawn uniformly from "
        "--stations and the network moved by Gaussian noise. Writes montecarlo.csv, "
        "montecarlo.md and fig12_costs.png to --out.",
    )
    _common(m, n=100, out="experiment_montecarlo")
    m.add_argument(
        "--stations", default="20-50", metavar="LO-HI",
        help="station-count range, uniform (default: 20-50, the paper's)",
    )  # fmt: skip
    m.set_defaults(func=run_montecarlo_cmd)
    p.set_defaults(func=lambda args: _no_protocol(p))


def _no_protocol(p: argparse.ArgumentParser) -> int:
    p.print_help()
    return 2


def _common(p: argparse.ArgumentParser, n: int, out: str) -> None:
    from uuvplan.cli.mission import add_planner_options
    from uuvplan.experiments.protocols import DEFAULT_SIGMA

    p.add_argument("--n", type=int, default=n, help=f"number of runs (default: {n})")
    p.add_argument("--seed", type=common.seed, default=1, help="experiment seed (default: 1)")
    p.add_argument(
        "--out", type=Path, default=Path(out),
        help=f"output directory; an existing one is resumed (default: {out})",
    )  # fmt: skip
    p.add_argument(
        "--workers", type=int, default=None,
        help="local worker processes (default: all cores; 1: in this process)",
    )  # fmt: skip
    p.add_argument(
        "--scheduler", default=None, metavar="ADDRESS",
        help="run on a Dask cluster: tcp://HOST:8786, or local:N for a local test cluster",
    )  # fmt: skip
    p.add_argument(
        "--sigma", type=float, default=DEFAULT_SIGMA, metavar="M",
        help=f"std of the network's Gaussian transformation [m] (default: {DEFAULT_SIGMA:g})",
    )  # fmt: skip
    p.add_argument(
        "--timeout", type=timeout_seconds, default=None, metavar="SECONDS",
        help="wall-clock budget of one run (inf: none); a run past it has its worker process "
        "ended and replaced, and is recorded as a timeout run (retried on resume)",
    )  # fmt: skip
    p.add_argument(
        "--only", type=int, default=None, metavar="RUN",
        help="fly run RUN (numbered from 1) alone again, in this process, on its own random "
        "stream: compare it with its record in OUT/runs.jsonl and write its mission.json, "
        "Table I and figures to OUT/runRUN/",
    )  # fmt: skip
    add_planner_options(p)
    p.add_argument("--quiet", action="store_true",
                   help="no progress (a bar on a terminal, else a line per finished run on stderr)")


def _check(args: argparse.Namespace) -> None:
    common.output_dir(args.out)
    if args.n < 1:
        raise ExperimentError(f"--n {args.n}: the number of runs must be at least 1")
    if args.n > MAX_RUNS:
        # every run's spec is built up front: a typo of a few zeros would fill the memory
        raise ExperimentError(f"--n {args.n}: at most {MAX_RUNS} runs (each is a whole mission); "
                              "split the experiment into several --out directories")
    if args.workers is not None and args.scheduler is not None:
        raise ExperimentError("--workers and --scheduler exclude each other; give one")
    if args.workers is not None and args.workers < 1:
        raise ExperimentError(f"--workers {args.workers}: give at least 1 worker")
    if args.scheduler is not None:
        parse_scheduler(args.scheduler)
    if not args.sigma >= 0 or args.sigma == float("inf"):
        raise ExperimentError(f"--sigma {args.sigma}: must be a finite distance >= 0 m")
    if args.timeout is not None and not args.timeout > 0:
        raise ExperimentError(f"--timeout {args.timeout:g}: give a number of seconds > 0 (inf: no budget)")
    if args.only is not None and not 1 <= args.only <= MAX_RUNS:
        raise ExperimentError(f"--only {args.only}: give a run number in 1..{MAX_RUNS} (runs are "
                              "numbered from 1, as in the tables)")
    if args.only is not None and args.scheduler is not None:
        raise ExperimentError("--only flies its run in this process; drop --scheduler")
    if args.timeout is not None and args.scheduler is not None:
        # Dask runs tasks in worker threads, where no alarm can stop a run: refuse rather
        # than promise a budget nobody enforces.
        raise ExperimentError("--timeout cannot be enforced on a Dask cluster (runs execute in "
                              "worker threads); drop --timeout or use --workers N")  # fmt: skip


def _params(args: argparse.Namespace) -> dict[str, Any]:
    from uuvplan.cli.mission import load_scenario_and_options
    from uuvplan.experiments.protocols import experiment_params

    scenario, options = load_scenario_and_options(args)
    side = max(scenario.area.width, scenario.area.height)
    if args.sigma > side:
        # Most moves would leave the area; a station with no move into water after its tries is
        # kept where it was, so the "transformed" networks would mostly be the original one.
        raise ExperimentError(f"--sigma {args.sigma:g}: more than the area's side ({side:g} m); most "
                              "stations would not move at all: give a sigma well inside the area")
    return experiment_params(scenario, sigma=args.sigma, options=options)


def _report(exp: ExperimentResult, files: list[Path]) -> None:
    from uuvplan.experiments.tables import left_text, unused_text

    for rec in exp.ok_records:  # finished, but the mission did not succeed: say why
        r = rec.result or {}
        if r.get("hollow") is True:
            print(f"  run {rec.index + 1} flagged hollow: {unused_text(r)} of the battery unused, "
                  f"{left_text(r)}")
        if not r.get("success", True):
            if r.get("verdict"):  # the mission's own verdict, e.g. GOAL REACHED WITH 2 LIMIT VIOLATIONS
                print(f"  run {rec.index + 1} unsuccessful: {r['verdict']} ({r.get('message', '')})")
                continue
            why = f"{r.get('collisions', 0)} collision samples" if r.get("collisions") else ""
            print(f"  run {rec.index + 1} unsuccessful: {r.get('message', '')} {why}".rstrip())
    failed = exp.failed_records
    print(
        f"{exp.name}: {len(exp.records)}/{exp.n} runs recorded ({exp.n_resumed} resumed, "
        f"{exp.n_executed} run now) in {exp.wall_time:.1f} s; {len(failed)} raised or timed out"
    )
    for rec in failed[:5]:
        err = rec.error or {}
        what = "timed out:" if rec.status == "timeout" else f"{err.get('type')}:"
        print(f"  run {rec.index + 1}: {what} {err.get('message')}")
    if len(failed) > 5:
        print(f"  ... and {len(failed) - 5} more (see runs.jsonl); rerun to retry them")
    if files:
        print(f"wrote {', '.join(str(f) for f in files)}")


def run_trials_cmd(args: argparse.Namespace) -> int:
    """Run (or resume) the Table II trials, print the table and the paper comparison."""
    from uuvplan.experiments.protocols import run_trials
    from uuvplan.experiments.tables import compare_with_paper

    _check(args)
    if args.only is not None:
        return _only("trials", args, _params(args))
    outcome = run_trials(
        args.n, args.seed, params=_params(args), out=args.out, workers=args.workers,
        scheduler=args.scheduler, progress=False if args.quiet else None, timeout=args.timeout,
    )  # fmt: skip
    print(outcome.table.to_markdown())
    print(compare_with_paper(outcome.table))
    print(outcome.table.summary())
    _report(outcome.experiment, outcome.files)
    return 0 if not outcome.experiment.failed_records else 1


def run_montecarlo_cmd(args: argparse.Namespace) -> int:
    """Run (or resume) the Monte Carlo runs, print the summary table."""
    from uuvplan.experiments.protocols import parse_station_range, run_montecarlo

    _check(args)
    stations = parse_station_range(args.stations)
    if args.only is not None:
        params = _params(args)
        return _only("montecarlo", args, {**params, "stations": list(stations)})
    outcome = run_montecarlo(
        args.n, args.seed, stations=stations, params=_params(args), out=args.out,
        workers=args.workers, scheduler=args.scheduler, progress=False if args.quiet else None,
        timeout=args.timeout,
    )  # fmt: skip
    print(outcome.summary.to_markdown())
    _report(outcome.experiment, outcome.files)
    return 0 if not outcome.experiment.failed_records else 1


def _only(name: str, args: argparse.Namespace, params: dict[str, Any]) -> int:
    """``--only RUN``: fly one run again, compare it with its record, write its report."""
    from uuvplan.experiments.protocols import replay_run
    from uuvplan.experiments.store import RUNS_FILE
    from uuvplan.jsonio import output_error
    from uuvplan.report.mission_report import write_mission_report
    from uuvplan.report.table1 import table1_console

    if name == "montecarlo":
        _check_station_range(params)
    run = args.only
    replay = replay_run(name, run - 1, args.seed, params, out=args.out)
    flight = replay.flight
    target = args.out / f"run{run}"
    try:
        written = write_mission_report(flight.result, flight.mission.world, target,
                                       limits=flight.mission.vehicle.limits)  # fmt: skip
    except OSError as exc:
        raise output_error(Path(exc.filename) if exc.filename else target, exc) from None
    print(table1_console(flight.result))
    print()
    print(f"{name} run {run}: {flight.result.summary()}")
    runs = args.out / RUNS_FILE
    if replay.stored is None:
        print(f"run {run}: no finished record of it in {runs} to compare with")
    elif replay.identical:
        print(f"run {run}: bit-identical to its record in {runs} ({replay.compared} values; "
              "cpu_time and wall_time are measured anew)")
    else:
        shown = ", ".join(f"{k} {replay.stored.get(k)!r} -> {flight.record.get(k)!r}"
                          for k in replay.differences[:4])  # fmt: skip
        more = f" and {len(replay.differences) - 4} more" if len(replay.differences) > 4 else ""
        print(f"run {run}: DIFFERS from its record in {runs}: {shown}{more}")
    print(f"wrote {len(written)} files to {target}/: " + ", ".join(p.name for p in written))
    if replay.stored is not None and not replay.identical:
        return 1
    return 0 if flight.result.success else 1


def _check_station_range(params: dict[str, Any]) -> None:
    from uuvplan.errors import ScenarioError
    from uuvplan.experiments.protocols import with_station_count
    from uuvplan.scenario import Scenario

    lo, hi = params["stations"]
    base = Scenario.from_dict(params["scenario"])
    for count in (lo, hi):
        try:
            with_station_count(base, count)
        except ScenarioError as exc:
            raise ExperimentError(f"--stations {lo}-{hi}: {exc}") from None

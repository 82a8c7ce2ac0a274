"""Hollow successes: what each mission left, why, and whether an independent search reaches it.

For every mission it prints the value, the stations visited, the battery left
unused, the stations left per reason (``MissionResult.stations_left``) and the
``hollow`` flag (more than 20 % of the battery unused while stations not dead or
charted out are left).  With ``--check`` every ``no-flyable-path`` event is
re-examined by searches that are not the mission's own plan, in the world as the
vehicle knew it at that instant, the current frozen there (the trace alone
rebuilds it: ``uuvplan.mission.rebuild.world_of``):

* DE with a much larger budget (population 60, 600 generations, the paper's
  strategy), warm-started from the positional hard-limit lattice when it has a
  route, and cold;
* the heading-state lattice (``uuvplan.path.heading_lattice``) at half the
  mission's spacing and the full sway limit.

A left station counts as *reachable* when any of them returns a plan that
the mission may fly: one that keeps every limit (``uuvplan.mission.safety.flyable``),
stays off land and meets no known obstacle within the look-ahead
(``LegSafety.is_safe``; until 2026-12-24 the check ignored obstacles, and the three
"reachable" stations of that day's strong-current flights were reachable only
through an obstacle).  The
vehicle may also hold a step and turn into the current (the mission's own
manoeuvre): the same searches from that hold count too.  The same searches
without any heading (``entry = None``) tell whether the departure or the
destination was the cause.  The vehicle's heading at the instant is the flown
one: the last segment it flew, or, after a hold, the hull into the current with that
hold step's length (until 2026-12-24 a hold was skipped over, so the check gave the
vehicle the heading it had before the hold and the whole hold to turn from it, and
called strong-current seed 1's station 15 at t = 4,166 s reachable).  A ``no-way-on`` event (a station
left because its flyable way there arrives in a current that lets the vehicle go
on nowhere: neither to the next station nor to the goal) is re-examined the same
way from the arrival the mission predicted: it counts as *reachable* when an
independent search flies on from there.  A station left ``closed by current``
(the base layer found no chain of flyable legs to it and on to the goal) is
re-examined at the plan that closed it: *reachable* when the searches fly from
where the vehicle was to it and from it to the goal.

Usage::

    python benchmarks/reachability_benchmark.py --seeds 10 [--scenario strong-current] [--check]
    python benchmarks/reachability_benchmark.py --traces DIR --check   # missions saved earlier
    python benchmarks/reachability_benchmark.py --seeds 10 --save DIR  # keep the traces
    python benchmarks/reachability_benchmark.py --montecarlo 1-100 --check --workers 2
        # the runs of `uuvplan experiment montecarlo --n 100 --stations 20-50 --seed 1`,
        # flown again on their own streams (bit-identical to the experiment's records)

With ``--montecarlo`` each run is flown and checked in a worker process (the
checks' DE draws from ``default_rng([12345, run])``, so a run's check does not
depend on which others were asked for).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.errors import UuvplanError
from uuvplan.mission import MissionOptions, MissionResult, options_from_scenario, run_mission
from uuvplan.mission.execution import HOLD_STEP
from uuvplan.mission.planners import path_params
from uuvplan.mission.rebuild import world_of
from uuvplan.mission.safety import LegSafety, flyable, frozen_leg, graph_reference, hold_entry
from uuvplan.mission.state import EventLog
from uuvplan.path import LegProblem, evaluate_path, plan_path
from uuvplan.path.graph_planner import GraphParams
from uuvplan.path.heading_lattice import heading_lattice_path
from uuvplan.path.maneuvers import turn_round_radius
from uuvplan.path.problem import Entry, VehicleLimits
from uuvplan.scenario import default_scenario, load_scenario


def _position_and_entry(result: MissionResult, t: float) -> tuple[np.ndarray, Entry | None]:
    """The vehicle's position at ``t`` [s] and the flown segment before it (from the trajectory)."""
    traj = np.asarray(result.trajectory, dtype=float)
    i = int(np.searchsorted(traj[:, 0], t, side="right")) - 1
    i = max(0, min(i, len(traj) - 1))
    pos = traj[i, 1:4].copy()
    held = _held_entry(result, t)
    if held is not None:
        return pos, held
    j = i
    while j > 0 and np.hypot(*(traj[i, 1:3] - traj[j - 1, 1:3])) < 1e-6:
        j -= 1
    if j == 0:
        return pos, None
    d = traj[i, 1:3] - traj[j - 1, 1:3]
    heading = math.atan2(d[1], d[0])
    return pos, Entry(heading, heading, 0.0, float(traj[i, 0] - traj[j - 1, 0]))


def _held_entry(result: MissionResult, t: float) -> Entry | None:
    """The entry after a hold that ended at ``t`` [s] (the flown series' last stretch before
    ``t`` has no ground speed): the hull into the current, that step's length, as the flight
    recorder leaves it (a vehicle that has held station does not carry the heading of the
    segment it flew before the hold); ``None`` when the vehicle was under way."""
    ex = result.executed
    if not ex or not ex.get("t_turn"):
        return None
    start = np.asarray(ex["t_turn"], dtype=float)
    dt = np.asarray(ex["dt"], dtype=float)
    done = np.flatnonzero(start + dt <= t + 1e-6)
    if done.size == 0:
        return None
    k = int(done[-1])
    if float(ex["ground_speed"][k]) > 1e-9 or abs(float(start[k] + dt[k]) - t) > 1e-3:
        return None
    h = float(ex["heading"][k])
    return Entry(h, h, 0.0, float(dt[k]))


def _leg_problem(result: MissionResult, world: Any, t: float, station: int, entry_on: bool,
                 frozen: bool = True, at: tuple[float, np.ndarray, Entry] | None = None) -> LegProblem:
    """The leg to ``station`` from where the vehicle was at ``t`` [s] (the trajectory), in the
    world as known then; ``at = (t0, position, entry)``: from there instead, planned at ``t``
    (a departure the mission tested before flying a leg)."""
    pos, entry = _position_and_entry(result, t)
    snap = world.snapshot(t, pos)
    t0 = t
    if at is not None:
        t0, pos, entry = at
    goal = np.asarray(snap.positions, dtype=float)[station].copy()
    if snap.land is not None and not bool(snap.land.is_water(goal[0], goal[1])):
        goal[:2] = snap.land.nearest_water(goal[0], goal[1])
    limits = VehicleLimits.from_dict(result.limits)
    problem = LegProblem(
        start=pos, goal=goal, t0=t0, speed=float(result.limits["speed"]), current=snap.current,
        land=snap.land, obstacles=snap.obstacles, limits=limits,
        bounds=tuple(snap.land.bounds) if snap.land is not None else None,
        entry=entry if entry_on else None, depth_limit=snap.depth_limit,
        exit_radius=turn_round_radius(limits) if station != result.network.goal else None,
    )
    return frozen_leg(problem, sweep=False) if frozen else problem


#: What the mission may fly: within the limits (``flyable``) and safe (no land, no contact with a
#: known obstacle within the look-ahead: ``LegSafety.is_safe``, the mission's default options).
_SAFETY = LegSafety(MissionOptions(), VehicleLimits(), None, EventLog())


def _fit(plan: Any, problem: LegProblem) -> bool:
    """Whether ``plan`` is one the mission may fly in ``problem``: flyable and safe."""
    return bool(flyable(plan) and _SAFETY.is_safe(plan, problem))


def _reachable(problem: LegProblem, rng: np.random.Generator, truth: LegProblem | None = None) -> str | None:
    """The name of the first independent search that finds a plan the mission may fly (within
    the limits, off land, clear of the known obstacles) in the frozen ``problem``, or None;
    with ``truth`` (the same leg in the time-varying world) the name says whether that plan
    is one there too (``... (frozen only)`` otherwise)."""
    d = max(problem.distance, 1.0)

    def named(name: str, plan: Any) -> str:
        if truth is None or _fit(evaluate_path(truth, plan.points, method=plan.method), truth):
            return name
        return name + " (frozen only)"

    try:
        found = heading_lattice_path(problem, spacing=max(d / 120.0, 10.0), sway_margin=1.0, max_nodes=60000)
        if _fit(found, problem):
            return named("heading-lattice", found)
    except Exception:
        pass
    hard = GraphParams(spacing=max(d / 40.0, 25.0), radius=3, n_sub=2, hard_limits=True, smooth=False)
    try:
        warm = graph_reference(problem, None, hard)
    except Exception:
        warm = None
    big = path_params("de", {"pop_size": 60, "max_generations": 600})
    for start in ([warm] if warm is not None else []) + [None]:
        try:
            plan = plan_path(problem, method="de", rng=rng, params=big, warm_start=start)
        except Exception:
            continue
        if _fit(plan, problem):
            return named("de-large" + ("-warm" if start is not None else ""), plan)
    return None


def check_left(result: MissionResult, rng: np.random.Generator) -> list[dict[str, Any]]:
    """Every ``no-flyable-path`` event of ``result`` re-examined (module docs)."""
    world = world_of(result)
    out = []
    for event in result.events:
        if event.get("event") != "no-flyable-path":
            continue
        t, station = float(event["t"]), int(event["station"])
        truth = _leg_problem(result, world, t, station, True, frozen=False)
        with_entry = _reachable(_leg_problem(result, world, t, station, True), rng, truth)
        if with_entry is None:
            # The vehicle may also hold a step there, its hull turning into the current.
            at = _after_hold(result, world, t)
            if at is not None:
                truth = _leg_problem(result, world, t, station, True, frozen=False, at=at)
                with_entry = _reachable(_leg_problem(result, world, t, station, True, at=at), rng, truth)
                with_entry = None if with_entry is None else with_entry + " after a hold"
        cause = None
        if with_entry is not None:
            cause = "reachable in the frozen world only" if "(frozen only)" in with_entry else "reachable"
        if with_entry is None:
            cause = "departure" if _reachable(_leg_problem(result, world, t, station, False), rng) else "destination"
        out.append({"t": t, "station": station, "found_by": with_entry, "cause": cause})
    for event in result.events:
        if event.get("event") == "no-way-on":
            out.append(_check_way_on(result, world, event, rng))
    out += _check_closed(result, world, rng)
    return out


def _check_closed(result: MissionResult, world: Any, rng: np.random.Generator) -> list[dict[str, Any]]:
    """Every station left ``closed by current`` re-examined at the plan that closed it: does an
    independent search fly from where the vehicle was to it (or after a hold), and from it to
    the goal?  ``reachable`` when both legs are found (the estimate's closure was wrong)."""
    left = result.stations_left()
    closed_at: dict[int, float] = {}
    for event in result.events:
        if event.get("event") == "stations-closed-by-current":
            for s in event.get("stations", []):
                closed_at[int(s)] = float(event["t"])
    goal = result.network.goal
    out = []
    for station, t in sorted(closed_at.items()):
        if left.get(station) != "closed by current":
            continue
        truth = _leg_problem(result, world, t, station, True, frozen=False)
        into = _reachable(_leg_problem(result, world, t, station, True), rng, truth)
        at = _after_hold(result, world, t) if into is None else None
        if at is not None:
            truth = _leg_problem(result, world, t, station, True, frozen=False, at=at)
            into = _reachable(_leg_problem(result, world, t, station, True, at=at), rng, truth)
        onward = None
        if into is not None:
            there = (t, np.asarray(world.snapshot(t).positions, dtype=float)[station], None)
            truth = _leg_problem(result, world, t, goal, False, frozen=False, at=there)
            onward = _reachable(_leg_problem(result, world, t, goal, False, at=there), rng, truth)
        found = None if into is None or onward is None else f"{into}; on to the goal: {onward}"
        cause = "closed" if found is None else ("reachable in the frozen world only" if "(frozen only)" in found
                                                else "reachable")
        out.append({"t": t, "station": station, "found_by": found, "cause": cause, "event": "closed-by-current"})
    return out


def _after_hold(result: MissionResult, world: Any, t: float, where: tuple[float, np.ndarray, Entry | None] | None = None
                ) -> tuple[float, np.ndarray, Entry] | None:
    """``(t0, position, entry)`` after holding ``HOLD_STEP`` seconds from ``where`` (default: where
    the vehicle was at ``t`` [s], the trajectory), its hull into the current as known then."""
    if where is None:
        pos, entry = _position_and_entry(result, t)
        where = (t, pos, entry)
    t0, pos, entry = where
    held = hold_entry(world.snapshot(t, pos).current, t0 + HOLD_STEP, pos, HOLD_STEP, entry)
    return None if held is None else (t0 + HOLD_STEP, pos, held)


def _check_way_on(result: MissionResult, world: Any, event: dict[str, Any], rng: np.random.Generator
                  ) -> dict[str, Any]:
    """A ``no-way-on`` event re-examined: from the arrival the mission predicted (position,
    time, heading), does an independent search reach any station it tried to go on to?"""
    t, station = float(event["t"]), int(event["station"])
    heading = float(event["heading"])
    at = (float(event["t_arrival"]), np.asarray(event["arrival"], dtype=float), Entry(heading, heading))
    found = None
    held = _after_hold(result, world, t, at)
    for start, tail in ((at, ""), (held, " after a hold")):
        for onward in event.get("onward", [result.network.goal]) if start is not None else []:
            truth = _leg_problem(result, world, t, int(onward), True, frozen=False, at=start)
            found = _reachable(_leg_problem(result, world, t, int(onward), True, at=start), rng, truth)
            if found is not None:
                found += tail
                break
        if found is not None:
            break
    cause = "no way on" if found is None else ("way on in the frozen world only" if "(frozen only)" in found
                                               else "reachable")
    return {"t": t, "station": station, "found_by": found, "cause": cause, "event": "no-way-on"}


def _montecarlo_one(job: tuple[int, int, str, bool, str | None]) -> tuple[MissionResult, list[dict[str, Any]] | None]:
    """Fly Monte Carlo run ``index`` (0-based) of the experiment with ``seed`` and station
    range ``stations`` again (``uuvplan.experiments.protocols.fly_montecarlo``) and check it."""
    from uuvplan.experiments.protocols import experiment_params, fly_montecarlo, parse_station_range
    from uuvplan.experiments.specs import run_spec

    index, seed, stations, check, save = job
    params = {**experiment_params(), "stations": list(parse_station_range(stations))}
    result = fly_montecarlo(run_spec(index, seed, params)).result
    if save:
        result.save(Path(save) / f"run{index + 1}.json")
    checks = check_left(result, np.random.default_rng([12345, index])) if check else None
    return result, checks


def _montecarlo(args: argparse.Namespace) -> list[tuple[str, MissionResult, list[dict[str, Any]] | None]]:
    """The ``--montecarlo`` runs, flown (and checked) on ``--workers`` processes."""
    from concurrent.futures import ProcessPoolExecutor

    runs: list[int] = []
    for part in args.montecarlo.split(","):
        lo, _, hi = part.partition("-")
        try:
            first, last = int(lo), int(hi or lo)
        except ValueError:
            raise SystemExit(f"--montecarlo {args.montecarlo}: give runs as N, FIRST-LAST or a comma list "
                             f"of those (1-based)") from None
        if not 1 <= first <= last:
            raise SystemExit(f"--montecarlo {args.montecarlo}: give runs as N or FIRST-LAST with 1 <= FIRST <= LAST")
        runs += range(first, last + 1)
    if args.save:
        Path(args.save).mkdir(parents=True, exist_ok=True)
    jobs = [(i - 1, args.mc_seed, args.stations, args.check, args.save) for i in runs]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        out = []
        for (index, *_), (result, checks) in zip(jobs, pool.map(_montecarlo_one, jobs), strict=True):
            print(f"# run {index + 1}: {result.wall_time:.1f} s", file=sys.stderr, flush=True)
            out.append((f"r{index + 1}", result, checks))
    return out


def _fly(args: argparse.Namespace) -> list[MissionResult]:
    scenario = load_scenario(args.scenario) if args.scenario else default_scenario()
    results = []
    for seed in range(args.first, args.first + args.seeds):
        options = options_from_scenario(scenario) if args.scenario else MissionOptions()
        t0 = time.perf_counter()
        result = run_mission(scenario, seed=seed, options=options)
        print(f"# seed {seed}: {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
        if args.save:
            Path(args.save).mkdir(parents=True, exist_ok=True)
            result.save(Path(args.save) / f"seed{seed}.json")
        results.append(result)
    return results


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first", type=int, default=1)
    ap.add_argument("--scenario", default=None, help="scenario file or shipped name (default: the embedded one)")
    ap.add_argument("--traces", default=None, help="a folder of mission.json traces to read instead of flying")
    ap.add_argument("--save", default=None, help="write each trace to this folder")
    ap.add_argument("--check", action="store_true", help="re-examine every no-flyable-path and no-way-on event")
    ap.add_argument("--montecarlo", default=None, metavar="RUNS",
                    help="fly these runs (N, FIRST-LAST or a comma list, 1-based) of `uuvplan experiment montecarlo` instead")
    ap.add_argument("--mc-seed", type=int, default=1, help="the Monte Carlo experiment's seed (default 1)")
    ap.add_argument("--stations", default="20-50", help="the Monte Carlo station range (default 20-50)")
    ap.add_argument("--workers", type=int, default=1, help="processes for --montecarlo (default 1)")
    args = ap.parse_args(argv)
    if args.seeds < 1:
        ap.error(f"--seeds {args.seeds}: give at least 1")
    if args.montecarlo:
        from uuvplan.experiments.errors import ExperimentError
        from uuvplan.experiments.protocols import parse_station_range

        try:
            parse_station_range(args.stations)
        except ExperimentError as exc:
            ap.error(str(exc))
        if args.mc_seed < 0:
            ap.error(f"--mc-seed {args.mc_seed}: give an integer >= 0")
        if args.workers < 1:
            ap.error(f"--workers {args.workers}: give at least 1")
    labels: list[str] | None = None
    if args.traces:
        files = sorted(Path(args.traces).glob("*.json"), key=lambda p: (len(p.name), p.name))
        if not files:
            ap.error(f"--traces {args.traces}: no mission .json files there")
        try:
            results = [MissionResult.load(f) for f in files]
            labels = [f.stem for f in files]
        except UuvplanError as exc:
            ap.error(str(exc))
    elif args.montecarlo:
        flown = _montecarlo(args)
    else:
        results = _fly(args)
    if not args.montecarlo:
        flown = [(labels[i] if labels else str(r.seed), r, None) for i, r in enumerate(results)]
    rng = np.random.default_rng(12345)
    print(f"{'seed':>5} {'verdict':>8} {'value':>6} {'visited':>8} {'unused%':>8} {'hollow':>6}  left")
    reach_total = events_total = 0
    causes: dict[str, int] = {}
    results = [r for _, r, _ in flown]
    for label, r, done in flown:
        n = len(r.network.values)
        verdict = "SUCCESS" if r.success else "FAIL"
        print(f"{label:>5} {verdict:>8} {r.total_value:6g} {len(r.visits):>4}/{n:<3} "
              f"{100 * r.unused_battery_fraction:8.1f} {'yes' if r.hollow else 'no':>6}  {r.left_summary()}")
        if args.check:
            try:
                checks = done if done is not None else check_left(r, rng)
            except UuvplanError as exc:  # e.g. an experiment's trace: its world cannot be rebuilt alone
                print(f"      not re-checked: {exc}")
                continue
            for c in checks:
                events_total += 1
                reach_total += c["cause"] == "reachable"
                causes[c["cause"]] = causes.get(c["cause"], 0) + 1
                print(f"      {c.get('event', 'no-flyable-path')} t={c['t']:.0f} s station {c['station'] + 1}: {c['cause']}"
                      + (f" (found by {c['found_by']})" if c["found_by"] else ""))
    values = [r.total_value for r in results]
    print(f"\nmissions {len(results)}, successes {sum(r.success for r in results)}, "
          f"hollow {sum(r.hollow for r in results)}, mean value {statistics.fmean(values):.1f}, "
          f"min value {min(values):g}, lowest visited fraction "
          f"{min(len(r.visits) / len(r.network.values) for r in results):.2f}, "
          f"flown violations {sum(len(r.violations) for r in results)}, "
          f"contacts {sum(len(r.collisions) for r in results)}")
    if args.check:
        print(f"no-flyable-path, no-way-on and closed-by-current events {events_total}: " + ", ".join(f"{v} {k}" for k, v in sorted(causes.items()))
              + f"; reachable by an independent search: {reach_total}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""How the global planner and the mission grow with the network: N = 100 ... 1000 stations.

For each N the default scenario is grown so that the station density stays
the default's (20 stations in 10 km x 10 km: the side grows as
``10 km * sqrt(N / 20)``), in open sea (``coast.source = "open"``), with
start station 1 and goal station N, and with a battery that lets about half
the stations fit: ``T_M = f * 0.7124 * sqrt(N/2 * A) / V``, the
Beardwood-Halton-Hammersley length of a tour through N/2 uniform points in
the area ``A`` (Beardwood, Halton & Hammersley 1959; 0.7124 after Percus &
Martin 1996), times ``f`` (``--battery-factor``, default 0.7: an
orienteering route picks the densest stations, so a shorter battery already
holds half of them).  Each N runs in its own process (so that peak memory
is per N) and prints one row:

* ``fit``: stations on the first plan / N;
* ``plan s``, ``cpu``: the first global plan (``de-ls``, seed 1) on the eq. 8
  problem of the scenario's stations (straight-line times at 2.82 m/s);
* ``replan s``: one re-plan after the first leg (start moved to the first
  station, it and the old start visited, the leg's time off the battery,
  warm-started from the first plan, as the mission's base layer does);
* ``pyvrp``: PyVRP's value (prize-collecting, start and end depots, the
  budget as ``max_distance``, distances in 1/100 s rounded up, so its
  routes are feasible here too) with the same time limit as the first plan,
  and the ratio de-ls / PyVRP;
* ``exact``: the branch-and-cut's value and whether it proved it (where it
  finishes within ``--exact-limit`` seconds; only for N <= ``--exact-max``);
* ``mission s``: wall time of ``uuvplan.mission.run_mission`` (``de-ls``
  global, ``de`` local, seed 1) to the goal, when the process for that N
  ends within ``--process-limit`` (600 s) + ``--mission-limit`` (otherwise
  the N is measured again without the mission, ``-``), with its outcome;
* ``peak MiB``: the process's peak resident memory after planning and after
  the mission (``resource.getrusage``).

At the end, each measure's growth exponent ``k`` in ``t ~ N^k`` (least
squares on the logs).  PyVRP is optional (``pip install '.[test]'``).

    .venv/bin/python benchmarks/scale_benchmark.py                      # N = 100, 200, 500, 1000
    .venv/bin/python benchmarks/scale_benchmark.py --n 100,200 --mission-limit 0

Timings are wall clock on whatever else the machine runs; one process at a time.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import resource
import subprocess
import sys
import time
from typing import Any

import numpy as np

#: The default scenario's density: 20 stations in 10 km x 10 km.
BASE_N, BASE_SIDE = 20, 10_000.0
#: Tour-length constant of Beardwood, Halton & Hammersley for uniform points (Percus & Martin 1996).
BHH = 0.7124


def scaled_scenario(n: int, battery_factor: float) -> Any:
    """The default scenario grown to ``n`` stations at the default density, open sea."""
    from uuvplan.scenario import default_scenario

    s = default_scenario()
    side = BASE_SIDE * math.sqrt(n / BASE_N)
    speed = s.vehicle.speed
    budget = battery_factor * BHH * math.sqrt(n / 2 * side * side) / speed
    # a coarse raster in open sea: it only carries land, and there is none
    cells = 1000
    return dataclasses.replace(
        s,
        name=f"scale-{n}",
        area=dataclasses.replace(s.area, width=side, height=side, nx=cells, ny=cells),
        coast=dataclasses.replace(s.coast, source="open"),
        network=dataclasses.replace(s.network, n_stations=n, start=1, goal=n),
        mission=dataclasses.replace(s.mission, time_budget=round(budget)),
    )


def route_problem(scenario: Any) -> Any:
    """The eq. 8 route problem of the scenario's world (anchors, values, straight-line times)."""
    from uuvplan.route import RouteProblem
    from uuvplan.scenario import build_world

    world = build_world(scenario)
    net = world.network
    return RouteProblem.from_positions(net.anchors, net.values, scenario.vehicle.speed, net.start,
                                       net.goal, float(scenario.mission.time_budget))


def pyvrp_value(problem: Any, seconds: float, seed: int = 1) -> tuple[float | None, str]:
    """PyVRP's prize-collecting value on ``problem`` within ``seconds``, or None if absent."""
    try:
        import pyvrp
        from pyvrp.stop import MaxRuntime
    except ImportError:
        return None, "pyvrp not installed"
    s, g = problem.start, problem.goal
    scale = 100.0  # 1/100 s
    dist = np.ceil(np.where(np.isfinite(problem.travel_time), problem.travel_time, 1e9) * scale)
    depots = [s] if s == g else [s, g]
    clients = [i for i in problem.candidates.tolist()]
    order = depots + clients  # pyvrp: depots first, then clients
    mat = dist[np.ix_(order, order)].astype(np.int64)
    np.fill_diagonal(mat, 0)
    locs = [pyvrp.Location(float(problem.positions[i, 0]), float(problem.positions[i, 1]))
            for i in order]
    # the prize dominates the distance (which only breaks ties): value * big > any route length
    big = int(10 ** math.ceil(math.log10(float(mat.max()) * (len(order) + 1) + 10)))
    vals = problem.effective_values
    cl = [pyvrp.Client(location=len(depots) + k, prize=round(float(vals[i]) * big), required=False)
          for k, i in enumerate(clients)]
    dep = [pyvrp.Depot(location=k) for k in range(len(depots))]
    vt = pyvrp.VehicleType(num_available=1, start_depot=0, end_depot=len(depots) - 1,
                           max_distance=math.floor(problem.budget * scale))
    data = pyvrp.ProblemData(locs, cl, dep, [vt], [mat], [mat])
    res = pyvrp.solve(data, stop=MaxRuntime(seconds), seed=seed, display=False)
    if not res.is_feasible():
        return 0.0, "no feasible solution"
    route = [s]
    for r in res.best.routes():
        # client activities in visit order; a client's idx counts the clients only
        route += [clients[a.idx] for a in r.schedule() if _flag(a.is_client)]
    route.append(g)
    why = problem.check_route(route)
    if why is not None:
        return None, f"invalid route: {why}"
    return problem.route_value(route), "ok"


def _flag(x: Any) -> bool:
    return bool(x() if callable(x) else x)


def peak_mib() -> float:
    """Peak resident memory of this process [MiB] (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def one(n: int, args: argparse.Namespace) -> dict[str, Any]:
    """Every measure for one N (run in a fresh process)."""
    from uuvplan.route import plan_route

    scenario = scaled_scenario(n, args.battery_factor)
    problem = route_problem(scenario)
    rng = np.random.default_rng(0)
    plan_route(route_problem(scaled_scenario(20, 1.0)), "de-ls", rng)  # load the compiled kernels
    row: dict[str, Any] = {"n": n, "side_km": scenario.area.width / 1000.0,
                           "budget_s": float(scenario.mission.time_budget)}
    t, c = time.perf_counter(), time.process_time()
    first = plan_route(problem, "de-ls", np.random.default_rng(1))
    row["plan_s"], row["plan_cpu"] = time.perf_counter() - t, time.process_time() - c
    row["value"] = first.value
    row["fit"] = (len(first.route) - (1 if problem.start == problem.goal else 0)) / n
    # one re-plan after the first leg, as the mission's base layer poses it
    from uuvplan.route import RouteProblem

    nxt = first.route[1]
    leg = float(problem.travel_time[problem.start, nxt])
    if nxt != problem.goal:
        again = RouteProblem(problem.positions, problem.values, problem.travel_time, nxt, problem.goal,
                             problem.budget - leg, visited={problem.start, nxt})
        t, c = time.perf_counter(), time.process_time()
        second = plan_route(again, "de-ls", np.random.default_rng(2), warm_start=first)
        row["replan_s"], row["replan_cpu"] = time.perf_counter() - t, time.process_time() - c
        row["replan_value"] = second.value + float(problem.effective_values[[problem.start, nxt]].sum())
    row["peak_plan_mib"] = peak_mib()
    if args.pyvrp:
        v, why = pyvrp_value(problem, max(row["plan_s"], 0.1))
        row["pyvrp"], row["pyvrp_note"] = v, why
    if n <= args.exact_max:
        from uuvplan.route.exact import ExactParams

        t = time.perf_counter()
        ex = plan_route(problem, "exact", params=ExactParams(time_limit=args.exact_limit),
                        warm_start=first)
        row["exact_s"] = time.perf_counter() - t
        row["exact"] = ex.value
        row["exact_proven"] = ex.gap == 0.0
        row["exact_bound"] = ex.bound
    if args.mission_limit > 0:
        from uuvplan.mission import MissionOptions, run_mission

        t = time.perf_counter()
        res = run_mission(scenario, seed=1, options=MissionOptions(global_method="de-ls"))
        row["mission_s"] = time.perf_counter() - t
        row["mission_ok"] = bool(res.reached_goal)
        row["mission_value"] = float(res.total_value)
        row["mission_plans"] = len(res.global_plans)
        row["mission_legs"] = len(res.legs)
        row["peak_mission_mib"] = peak_mib()
    return row


def fit_exponent(ns: list[int], ys: list[float]) -> float | None:
    """``k`` of ``y ~ N^k`` by least squares on the logs (None with fewer than two points)."""
    pts = [(math.log(n), math.log(y)) for n, y in zip(ns, ys, strict=True) if y and y > 0]
    if len(pts) < 2:
        return None
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", default="100,200,500,1000", help="station counts, comma-separated")
    ap.add_argument("--battery-factor", type=float, default=0.7,
                    help="battery = factor x BHH tour length through N/2 stations / speed")
    ap.add_argument("--exact-max", type=int, default=100, help="largest N the exact solver tries")
    ap.add_argument("--exact-limit", type=float, default=60.0, help="exact solver time limit [s]")
    ap.add_argument("--mission-limit", type=float, default=600.0,
                    help="seconds a whole mission may take before it is given up (0: skip)")
    ap.add_argument("--process-limit", type=float, default=600.0,
                    help="seconds the planning measures of one N may take (plus the mission's)")
    ap.add_argument("--no-pyvrp", dest="pyvrp", action="store_false", help="skip PyVRP")
    ap.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one is not None:
        print(json.dumps(one(args.one, args)), flush=True)
        return 0
    try:
        ns = [int(x) for x in args.n.split(",") if x.strip()]
    except ValueError:
        print(f"error: --n {args.n!r}: give station counts such as 100,200", file=sys.stderr)
        return 2
    if not ns or min(ns) < 2:
        print("error: --n: every station count must be >= 2", file=sys.stderr)
        return 2
    base = [sys.executable, __file__, "--battery-factor", str(args.battery_factor), "--exact-max",
            str(args.exact_max), "--exact-limit", str(args.exact_limit)]
    if not args.pyvrp:
        base.append("--no-pyvrp")
    rows = []
    for n in ns:
        row = None
        for limit in ((args.mission_limit, 0.0) if args.mission_limit > 0 else (0.0,)):
            cmd = [*base, "--mission-limit", str(limit), "--one", str(n)]
            budget = args.process_limit + limit + (args.exact_limit if n <= args.exact_max else 0.0)
            try:
                out = subprocess.run(cmd, capture_output=True, text=True, timeout=budget)
            except subprocess.TimeoutExpired:
                print(f"N={n}: gave up after {budget:.0f} s (mission limit {limit:.0f} s)",
                      file=sys.stderr, flush=True)
                continue
            if out.returncode != 0:
                print(f"N={n}: failed\n{out.stderr[-2000:]}", file=sys.stderr)
                break
            row = json.loads(out.stdout.strip().splitlines()[-1])
            if limit > 0 or args.mission_limit <= 0:
                break
        if row is None:
            continue
        rows.append(row)
        print(json.dumps(row), flush=True)
    if not rows:
        return 1

    def f(x: Any, fmt: str) -> str:
        return "-" if x is None else format(x, fmt)

    print()
    print(f"{'N':>5s} {'side km':>7s} {'T_M s':>8s} {'fit':>5s} {'plan s':>7s} {'cpu':>5s} "
          f"{'replan s':>8s} {'cpu':>5s} "
          f"{'value':>6s} {'pyvrp':>6s} {'ratio':>6s} {'exact':>12s} {'mission s':>9s} "
          f"{'peak MiB':>13s}")
    for r in rows:
        ratio = r["value"] / r["pyvrp"] if r.get("pyvrp") else None
        ex = "-"
        if "exact" in r:
            ex = f"{r['exact']:.0f}{'*' if r['exact_proven'] else ''} {r['exact_s']:.0f}s"
        mission = "-"
        if "mission_s" in r:
            mission = f"{r['mission_s']:.1f}" + ("" if r["mission_ok"] else "!")
        peak = f"{r['peak_plan_mib']:.0f}/{f(r.get('peak_mission_mib'), '.0f')}"
        print(f"{r['n']:5d} {r['side_km']:7.1f} {r['budget_s']:8.0f} {r['fit']:5.2f} {r['plan_s']:7.2f} "
              f"{f(r.get('plan_cpu'), '5.2f')} {f(r.get('replan_s'), '8.2f')} "
              f"{f(r.get('replan_cpu'), '5.2f')} {r['value']:6.0f} {f(r.get('pyvrp'), '6.0f')} "
              f"{f(ratio, '6.3f')} {ex:>12s} {mission:>9s} {peak:>13s}")
    print("(cpu: CPU seconds of the planning process; exact: * = proven optimal; mission: ! = did "
          "not reach the goal; peak: after planning / after the mission)")
    ns_ = [r["n"] for r in rows]
    print()
    for key, label in (("plan_s", "first plan"), ("plan_cpu", "first plan (CPU)"),
                       ("replan_s", "re-plan"), ("replan_cpu", "re-plan (CPU)"), ("mission_s", "mission"),
                       ("peak_plan_mib", "peak memory (planning)"),
                       ("peak_mission_mib", "peak memory (mission)")):
        have = [(r["n"], r[key]) for r in rows if r.get(key)]
        k = fit_exponent([a for a, _ in have], [b for _, b in have]) if have else None
        print(f"growth of {label:24s} ~ N^{f(k, '.2f')}  ({len(have)} points)")
    at = {r["n"]: r for r in rows}
    if 1000 in at:
        r = at[1000]
        print(f"\nN = 1000: first plan {r['plan_s']:.2f} s (target <= 5 s), re-plan "
              f"{f(r.get('replan_s'), '.2f')} s (target <= 2 s)")
    del ns_
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

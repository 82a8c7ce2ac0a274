"""`uuvplan path solve LEG.json`: plan one leg with a local path planner."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from uuvplan.cli import common
from uuvplan.registry import planner_names


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `path` parser."""
    parser = sub.add_parser("path", help="local path planning of one leg (inner layer)")
    psub = parser.add_subparsers(dest="path_command", metavar="ACTION")
    solve = psub.add_parser("solve", help="plan a leg described by a LEG.json file (docs/path.md)")
    solve.add_argument("leg", metavar="LEG.json", help="leg problem file")
    solve.add_argument("--method", default="de", choices=planner_names("path"),
                       help="local path planner: de (Differential Evolution, the paper's) or "
                       "graph (time-dependent graph search, a reference)")
    solve.add_argument("--seed", type=common.seed, default=0, help="random seed of the DE planner (default: 0)")
    solve.add_argument("--json", action="store_true", help="print time, length, feasible, waypoints as JSON")
    solve.set_defaults(func=_solve)
    parser.set_defaults(func=lambda args: (parser.print_help(), 2)[1])


def _check_water_route(name: str, problem: Any) -> None:
    """A goal that land cuts off from the start has no path at all: say so in one line
    (exit status 2) instead of planning a path through land (``de``) or reporting a
    failed search (``graph``)."""
    from uuvplan.errors import DataFormatError
    from uuvplan.scenario.build import water_bodies

    land = problem.land
    if land is None:
        return
    labels, n = water_bodies(land)
    if n <= 1:
        return
    row, col, inside = land.cell_index([problem.start[0], problem.goal[0]], [problem.start[1], problem.goal[1]])
    if inside.all() and labels[row[0], col[0]] != labels[row[1], col[1]]:
        raise DataFormatError(f"{name}: key 'goal' lies in water that land cuts off from 'start' "
                              "(no water route joins them); move one of them or open the land")


def _check_ends_clear(name: str, problem: Any) -> None:
    """A start or goal inside one of the leg's static obstacle circles can be left or reached
    only through it: one line naming the end and the obstacle (exit status 2)."""
    import numpy as np

    from uuvplan.env.obstacles import StaticCircles
    from uuvplan.errors import DataFormatError

    obs = problem.obstacles
    if not isinstance(obs, StaticCircles) or obs.count == 0:
        return
    for key, point in (("start", problem.start), ("goal", problem.goal)):
        inside = np.flatnonzero(np.hypot(obs.x - point[0], obs.y - point[1]) < obs.radius)
        if inside.size:
            k = int(inside[0])
            raise DataFormatError(
                f"{name}: key '{key}' lies inside obstacles[{k}] (radius {obs.radius[k]:g} m at "
                f"({obs.x[k]:g}, {obs.y[k]:g})); move it out or shrink the obstacle")


def _solve(args: argparse.Namespace) -> int:
    import numpy as np

    from uuvplan.path import plan_path
    from uuvplan.path.legfile import load_leg

    problem = load_leg(args.leg)
    _check_water_route(args.leg, problem)
    _check_ends_clear(args.leg, problem)
    result = plan_path(problem, method=args.method, rng=np.random.default_rng(args.seed))
    time = result.time if math.isfinite(result.time) else None
    if args.json:
        wps = result.waypoints(20.0)
        out = {
            "time": time,
            "length": result.length if math.isfinite(result.length) else None,
            "feasible": result.feasible,
            "waypoints": [[None if not math.isfinite(v) else round(float(v), 3) for v in row] for row in wps],
        }
        print(json.dumps(out, allow_nan=False))  # strict JSON (RFC 8259): non-finite values are null
    else:
        print(f"method:    {result.method}")
        print(f"time:      {result.time:.1f} s")
        print(f"length:    {result.length:.1f} m")
        print(f"feasible:  {result.feasible}")
        bad = {k: v for k, v in result.penalties.items() if v > 0}
        if bad:
            print("violations: " + ", ".join(f"{k}={v:.3g}" for k, v in bad.items()))
        print(f"planning:  {result.wall_time:.2f} s, {result.n_evaluations} evaluations")
    return 0 if result.feasible else 1

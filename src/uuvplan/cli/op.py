"""``uuvplan op solve FILE``: solve one orienteering benchmark file."""

from __future__ import annotations

import argparse
import json

from uuvplan.cli import common
from uuvplan.errors import UuvplanError
from uuvplan.registry import planner_names


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``op`` parser and its ``solve`` sub-command."""
    p = sub.add_parser("op", help="orienteering benchmark instances (solve one file)")
    opsub = p.add_subparsers(dest="op_command", metavar="ACTION")
    s = opsub.add_parser("solve", help="solve a Tsiligirides/Chao .txt or OPLib .oplib file")
    s.add_argument("file", help="instance file (either format)")
    s.add_argument("--method", default="de-ls", choices=planner_names("route"),
                   help="route planner: de (Differential Evolution), de-ls (DE with local "
                   "search, memetic) or exact (MILP, optimal)")
    s.add_argument("--seed", type=common.seed, default=0, help="random seed of the DE methods")
    s.add_argument("--time-limit", type=common.finite_float, default=None, metavar="S",
                   help="wall-clock limit in seconds (finite, > 0)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=_solve)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _solve(args: argparse.Namespace) -> int:
    # Imported here: `uuvplan --help` need not load numpy or numba; scipy.optimize only for
    # exact.
    from typing import Any

    import numpy as np

    from uuvplan.route import plan_route, read_instance
    from uuvplan.route.de_planner import DE_DEFAULTS, SOLVE_DEFAULTS, with_time_limit

    if args.time_limit is not None and not args.time_limit > 0:
        raise UuvplanError(f"--time-limit must be > 0 s, got {args.time_limit}")
    inst = read_instance(args.file)
    params: Any
    if args.method == "exact":
        from uuvplan.route.exact import ExactParams

        params = ExactParams() if args.time_limit is None else ExactParams(time_limit=args.time_limit)
    else:
        params = with_time_limit(DE_DEFAULTS if args.method == "de" else SOLVE_DEFAULTS,
                                 args.time_limit)
    r = plan_route(inst.problem, args.method, np.random.default_rng(args.seed), params)
    if args.json:
        out = {"value": r.value, "length": r.time if r.feasible else None, "route": r.route,
               "seconds": r.wall_time, "method": r.method, "feasible": r.feasible,
               "bound": r.bound, "gap": r.gap, "message": r.message}
        print(json.dumps(out))
    else:
        print(f"instance {inst.name} ({inst.format}), method {r.method}")
        print(f"value   {r.value:g}")
        print(f"length  {r.time:.6g} (budget {inst.problem.budget:g})")
        print(f"route   {' '.join(map(str, r.route))}")
        print(f"seconds {r.wall_time:.3f}")
        if r.bound is not None:
            print(f"bound   {r.bound:g} (gap {100 * (r.gap or 0):.3f} %)")
        print(r.message)
    return 0 if r.feasible else 1

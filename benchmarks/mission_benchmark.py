"""Default missions over several seeds against the paper's Table II means.

Runs ``uuvplan.mission.run_mission`` on the embedded default scenario (the
paper's settings: 20 stations, 10 x 10 x 1 km, 14,400 s, 2.82 m/s) for
``--seeds`` seeds in this one process (one core) and prints one row per
mission and a summary next to the paper's means (MATLAB, per mission).  The
first mission also pays numba's JIT compilation (cached on disk afterwards).

A mission counts as a success only as its verdict does: goal reached, residual
>= 0, no collision and no flown limit violation.  Per seed it prints the flown
violations by kind (surge / sway / yaw rate / through-water speed / holding)
and how many stations were left because no flyable path to them existed.
``--scenario strong-current`` flies the shipped strong-current world.

Where the time goes: per mission the number of candidate paths the local
planner evaluated (``paths k``, thousands: DE populations, polish batches,
checks) and the seconds inside the compiled march through the current
(``march s``; :class:`uuvplan.path.fastmotion.FastMotion` and the fused DE
population cost ``PathCost.fused_cost``, which marches, tests clearance and sums
the penalties in one pass; counted by wrappers in this script only).  The summary gives the march's cost per
segment, the floor a mission's time rests on with the paper's DE budget.

Usage::

    python benchmarks/mission_benchmark.py [--seeds 10] [--scenario NAME|FILE] [--global de] [--local de]
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

from uuvplan.mission import MissionOptions, options_from_scenario, run_mission
from uuvplan.path import cost, fastmotion
from uuvplan.scenario import default_scenario, load_scenario

#: Paper Table II means over 30 trials (its M +- SE row is shifted by a column; these are
#: the per-column means of its 30 rows).
PAPER = {"value": 40.5, "visited": 10.0, "replans": 4.1, "residual": 356.3, "cpu": 305.0}


class _MarchMeter:
    """Counts the paths and segments marched through the current, and the seconds it takes:
    :meth:`FastMotion.march` (every :meth:`FastMotion.motion`) and the fused DE population
    cost :meth:`PathCost.fused_cost` (march, clearance and penalties in one compiled pass)."""

    def __init__(self) -> None:
        self.paths = self.segments = 0
        self.seconds = 0.0
        self._march = fastmotion.FastMotion.march
        self._fused = cost.PathCost.fused_cost
        meter = self

        def counted(n_paths: int, n: int, t0: float) -> None:
            meter.seconds += time.perf_counter() - t0
            meter.paths += n_paths
            meter.segments += n_paths * (n - 1)

        def march(fm: Any, paths: Any, speed: float, limits: Any) -> Any:
            t0 = time.perf_counter()
            out = meter._march(fm, paths, speed, limits)
            counted(paths.shape[0], paths.shape[1], t0)
            return out

        def fused(pc: Any, pts: Any) -> Any:
            t0 = time.perf_counter()
            out = meter._fused(pc, pts)
            counted(pts.shape[0], pts.shape[1], t0)
            return out

        fastmotion.FastMotion.march = march  # type: ignore[method-assign,assignment]
        cost.PathCost.fused_cost = fused  # type: ignore[method-assign,assignment]

    def take(self) -> tuple[int, int, float]:
        """(paths, segments, seconds) since the last call."""
        out = (self.paths, self.segments, self.seconds)
        self.paths = self.segments = 0
        self.seconds = 0.0
        return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--global", dest="global_method", default=None)
    ap.add_argument("--local", dest="local_method", default=None)
    ap.add_argument("--estimate", dest="leg_time_estimate", default=None, choices=("distance", "land", "current", "flyable"))
    ap.add_argument("--scenario", default=None, help="a shipped scenario name or a .toml file (default: embedded)")
    args = ap.parse_args()
    scenario = default_scenario() if args.scenario is None else load_scenario(args.scenario)
    overrides = {
        k: v
        for k, v in (("global_method", args.global_method), ("local_method", args.local_method),
                     ("leg_time_estimate", args.leg_time_estimate))
        if v
    }
    options: MissionOptions = options_from_scenario(scenario, **overrides)
    header = (f"{'seed':>4} {'ok':>3} {'value':>6} {'visited':>7} {'replans':>7} {'refine':>6} {'residual s':>10} "
              f"{'collis':>6} {'violations (su/sw/yaw/V/hold)':>29} {'left':>4} {'cpu s':>6} {'wall s':>6} "
              f"{'paths k':>7} {'march s':>7}")
    meter = _MarchMeter()
    marched = []
    print(f"scenario {scenario.name} ({scenario.coast.source}), global={options.global_method}, "
          f"local={options.local_method}, leg-time estimate={options.leg_time_estimate}")
    print(header)
    print("-" * len(header))
    rows = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        t0 = time.perf_counter()
        r = run_mission(scenario, seed=seed, options=options)
        wall = time.perf_counter() - t0
        rows.append((r, wall))
        marched.append(meter.take())
        vc = r.violation_counts()
        kinds = "/".join(str(vc.get(k, 0)) for k in ("surge", "sway", "yaw_rate", "water_speed", "holding"))
        left = sum(1 for e in r.events if e.get("event") == "no-flyable-path")
        print(
            f"{seed:>4} {'yes' if r.success else 'NO':>3} {r.total_value:>6g} {len(r.visits):>7} "
            f"{r.n_global_replans:>7} {r.n_local_refinements:>6} {r.residual_time:>10.0f} "
            f"{len(r.collisions):>6} {kinds:>29} {left:>4} {r.planning_cpu_time:>6.2f} {wall:>6.2f} "
            f"{marched[-1][0] / 1000:>7.1f} {marched[-1][2]:>7.2f}",
            flush=True,
        )
    res = [r for r, _ in rows]
    walls = [w for _, w in rows]
    ok = sum(r.success for r in res)

    def mean(xs: list[float]) -> float:
        return statistics.fmean(xs) if xs else float("nan")

    n_plans = sum(len(r.local_plans) for r in res)
    unflyable = [e for r in res for e in r.events if e.get("event") == "unflyable-plan"]
    unresolved = sum(1 for e in unflyable if not e.get("resolved"))
    print(f"local plans {n_plans}: {n_plans - len(unflyable)} flyable at the first try, {len(unflyable)} re-planned "
          f"for a limit, of which {unresolved} found no flyable path (station left, or the goal flown anyway)")
    print()
    print(f"{'':>12} {'ours (mean)':>12} {'paper (mean)':>12}")
    print(f"{'value':>12} {mean([r.total_value for r in res]):>12.1f} {PAPER['value']:>12.1f}")
    print(f"{'visited':>12} {mean([len(r.visits) for r in res]):>12.1f} {PAPER['visited']:>12.1f}")
    print(f"{'re-plans':>12} {mean([r.n_global_replans for r in res]):>12.1f} {PAPER['replans']:>12.1f}")
    print(f"{'residual s':>12} {mean([r.residual_time for r in res]):>12.0f} {PAPER['residual']:>12.0f}")
    print(f"{'CPU s':>12} {mean([r.planning_cpu_time for r in res]):>12.2f} {PAPER['cpu']:>12.0f}")
    print()
    print(
        f"summary: {ok}/{len(res)} missions succeeded (goal, residual >= 0, no collision, no flown limit "
        f"violation); collisions total {sum(len(r.collisions) for r in res)}; flown violations total "
        f"{sum(len(r.violations) for r in res)} in {sum(bool(r.violations) for r in res)} missions; "
        f"median wall {statistics.median(walls):.2f} s per mission, "
        f"first {walls[0]:.2f} s (includes JIT compilation)"
    )
    later = marched[1:] or marched
    segs = sum(m[1] for m in later)
    print(
        f"local planner: median {statistics.median(m[0] for m in later) / 1000:.1f} k candidate paths per mission, "
        f"{segs / max(len(later), 1) / 1e6:.1f} M segments marched, "
        f"{statistics.median(m[2] for m in later):.2f} s in the compiled march "
        f"({1e9 * sum(m[2] for m in later) / max(segs, 1):.0f} ns per segment; missions after the first)"
    )


if __name__ == "__main__":
    main()

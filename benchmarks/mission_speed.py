"""Wall time of default missions with and without the water-distance cache.

Runs ``uuvplan.mission.run_mission`` on the embedded default scenario (or
``--scenario``) for ``--seeds`` seeds in this one process, each seed once with
the cache of :func:`uuvplan.env.waterways.water_distances` off
(``UUVPLAN_WATER_CACHE=0``: one Dijkstra per point per call, the old
computation) and once on, rotating which goes first so that a changing
machine load hits both alike.  ``--mode all`` adds ``on+edt``: the cache on
and the graph planner's land distance transform computed once per mask (a
preview of ``path/graph_planner.py`` using ``LandMask.distance_to_land()``,
patched in here only).  Everything else is the same code.  Before each
mission the per-mask distance cache is emptied (as in a fresh ``uuvplan
mission`` process; the water graph itself stays built in both modes), unless
``--keep-cache``.  One untimed mission first warms numba's cache and builds
the graph.

Prints per mission: verdict, value, visits, wall and process CPU seconds
(CPU is steadier on a shared machine), and the water
distances' calls, seconds inside, and Dijkstra sources; then per mode the
median wall, the median water-distance seconds and counts, and whether the
two modes made the same decisions (same visits, value, success and re-plans
per seed).

Usage::

    python benchmarks/mission_speed.py [--seeds 10] [--first-seed 1] [--mode both|all|on|off] [--keep-cache]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from typing import Any

from uuvplan.env import waterways
from uuvplan.mission import MissionOptions, options_from_scenario, run_mission
from uuvplan.scenario import build_land, default_scenario, load_scenario, world_rng


class _SharedEdt:
    """``scipy.ndimage`` for the graph planner, with the land's distance transform
    computed once per mask: what ``LandMask.distance_to_land()`` in
    ``path/graph_planner.py`` would give (the same array, bitwise)."""

    def __init__(self) -> None:
        from scipy import ndimage

        self._nd = ndimage
        self._memo: dict[tuple[int, Any], tuple[Any, Any]] = {}

    def __getattr__(self, name: str) -> Any:
        return getattr(self._nd, name)

    def distance_transform_edt(self, a: Any, sampling: Any = None, **kw: Any) -> Any:
        if kw:
            return self._nd.distance_transform_edt(a, sampling=sampling, **kw)
        key = (id(a), None if sampling is None else tuple(sampling))
        hit = self._memo.get(key)
        if hit is None or hit[0] is not a:
            hit = self._memo[key] = (a, self._nd.distance_transform_edt(a, sampling=sampling))
        return hit[1]


def _fly(scenario: Any, seed: int, options: MissionOptions, mode: str, keep: bool) -> dict[str, Any]:
    import uuvplan.path.graph_planner as gp

    os.environ[waterways.CACHE_ENV] = "0" if mode == "off" else "1"
    if not keep:
        land, _ = build_land(scenario, world_rng(scenario.seed).spawn(4)[0])
        waterways.clear_distance_cache(land)
    waterways.reset_distance_stats()
    nd = gp.ndimage
    if mode == "on+edt":
        gp.ndimage = _SharedEdt()  # type: ignore[assignment]
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        r = run_mission(scenario, seed=seed, options=options)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        gp.ndimage = nd
    st = waterways.distance_stats()
    return {
        "seed": seed, "mode": mode, "wall": wall, "cpu": cpu, "success": r.success, "value": r.total_value,
        "visits": tuple(r.visited_stations), "replans": r.n_global_replans,
        "residual": r.residual_time, "wd_calls": int(st["calls"]), "wd_seconds": st["seconds"],
        "wd_sources": int(st["sources"]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--mode", choices=("both", "all", "on", "off"), default="both",
                    help="both: off and on; all: also on+edt (a preview of the graph planner sharing "
                         "LandMask.distance_to_land())")
    ap.add_argument("--keep-cache", action="store_true", help="keep the distance cache between missions")
    ap.add_argument("--scenario", default=None, help="a shipped scenario name or a .toml file (default: embedded)")
    args = ap.parse_args()
    scenario = default_scenario() if args.scenario is None else load_scenario(args.scenario)
    options = options_from_scenario(scenario)
    modes = {"both": ("off", "on"), "all": ("off", "on", "on+edt"), "on": ("on",), "off": ("off",)}[args.mode]
    print(f"scenario {scenario.name} ({scenario.coast.source}), leg-time estimate={options.leg_time_estimate}, "
          f"seeds {args.first_seed}..{args.first_seed + args.seeds - 1}, cache between missions: "
          f"{'kept' if args.keep_cache else 'cleared'}")
    _fly(scenario, args.first_seed, options, "on", args.keep_cache)  # warm-up: numba, graph
    header = (f"{'seed':>4} {'mode':>6} {'ok':>3} {'value':>6} {'visited':>7} {'replans':>7} {'wall s':>7} {'cpu s':>6} "
              f"{'wd calls':>8} {'wd s':>6} {'dijkstra':>8}")
    print(header)
    print("-" * len(header))
    rows: list[dict[str, Any]] = []
    for k, seed in enumerate(range(args.first_seed, args.first_seed + args.seeds)):
        order = modes[k % len(modes):] + modes[: k % len(modes)]
        for mode in order:
            row = _fly(scenario, seed, options, mode, args.keep_cache)
            rows.append(row)
            print(f"{seed:>4} {mode:>6} {'yes' if row['success'] else 'NO':>3} "
                  f"{row['value']:>6g} {len(row['visits']):>7} {row['replans']:>7} {row['wall']:>7.2f} {row['cpu']:>6.2f} "
                  f"{row['wd_calls']:>8} {row['wd_seconds']:>6.2f} {row['wd_sources']:>8}", flush=True)
    os.environ.pop(waterways.CACHE_ENV, None)
    print()
    print(f"{'mode':>6} {'missions':>8} {'success':>7} {'value':>7} {'median wall s':>13} {'median cpu s':>12} "
          f"{'median wd s':>11} {'wd calls/mission':>16} {'dijkstra/mission':>16} {'s/call (ms)':>11}")
    for mode in modes:
        sel = [r for r in rows if r["mode"] == mode]
        calls = statistics.median(r["wd_calls"] for r in sel)
        wd = statistics.median(r["wd_seconds"] for r in sel)
        print(f"{mode:>6} {len(sel):>8} {sum(r['success'] for r in sel):>7} "
              f"{sum(r['value'] for r in sel):>7g} {statistics.median(r['wall'] for r in sel):>13.2f} "
              f"{statistics.median(r['cpu'] for r in sel):>12.2f} {wd:>11.3f} {calls:>16g} {statistics.median(r['wd_sources'] for r in sel):>16g} "
              f"{1000 * sum(r['wd_seconds'] for r in sel) / max(1, sum(r['wd_calls'] for r in sel)):>11.2f}")
    keys = ("success", "value", "visits", "replans")
    by = {(r["seed"], r["mode"]): r for r in rows}
    for mode in modes[1:]:
        differ = [s for s in range(args.first_seed, args.first_seed + args.seeds)
                  if any(by[s, modes[0]][k] != by[s, mode][k] for k in keys)]
        print(f"{mode} vs {modes[0]}: same decisions (success, value, visits, re-plans) on "
              f"{args.seeds - len(differ)} of {args.seeds} seeds" + (f"; differ: {differ}" if differ else ""))


if __name__ == "__main__":
    main()

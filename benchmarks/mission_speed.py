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

Prints per mission: verdict, value, visits, re-plans, flown violations and contacts, wall and process CPU seconds
(CPU is steadier on a shared machine), and the water
distances' calls, seconds inside, and Dijkstra sources; then per mode the
median wall, the median water-distance seconds and counts, and whether the
two modes made the same decisions (same visits, value, success and re-plans
per seed).

``--threads 1,2,auto`` flies every mode once per thread count of the population cost
(:mod:`uuvplan.path.threads`; a number: always that many; ``auto``: the default, a
split only where it is measured to pay; the results are the same, bit for bit, so the
decisions must agree): the wall-clock gain of the second core on the same missions.

``--command`` times the whole ``uuvplan mission --out DIR`` command instead
(default scenario and seed, ``--runs`` runs after one untimed warm-up, warm numba
cache), twice per run: as the real command in a fresh process (the console script's
entry, ``uuvplan.cli.console_main``, where the checkout has it; its wall time, and
its CPU time, user + sys, from ``getrusage``), and again in a fresh process
of this script that runs the same command (``uuvplan.cli.main``) with each part
timed: the imports of the CLI and the planner, the imports of the output
(the report and export modules, which the command imports after the
flight; matplotlib is imported by the figure children, or with the first figure this
process draws), the world build, the flight, and each output file (``mission.json``,
Table I, every figure, every ``--extra`` export, the viewer); "other" is the
rest (parsing, the scenario, the printed summary).  Prints the medians of wall
and CPU seconds per part, and the load average before each run (others share
the machine; CPU seconds are the steadier number).  ``--src DIR`` runs another
checkout's ``src`` (``PYTHONPATH``), e.g. ``git archive HEAD src | tar -x -C
/tmp/base`` for a before/after comparison; its first run compiles numba's cache.

Usage::

    python benchmarks/mission_speed.py [--seeds 10] [--first-seed 1] [--mode both|all|on|off] [--keep-cache]
    python benchmarks/mission_speed.py --mode on --threads 1,2,auto
    python benchmarks/mission_speed.py --command [--runs 5] [--extra "--export qgc-plan,kml --html"] [--src DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

# (uuvplan is imported inside the functions: --command's split run times its imports)

#: The report's own time in the split run: what is not a timed file, chiefly the wait for
#: the figure children (:mod:`uuvplan.report.figure_standby`: forked before the flight, they
#: draw the figures while this process writes the rest).
_REPORT = "report: rest (waiting for the figure children)"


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


def _fly(scenario: Any, seed: int, options: Any, mode: str, keep: bool) -> dict[str, Any]:
    import uuvplan.path.graph_planner as gp
    from uuvplan.env import waterways
    from uuvplan.mission import run_mission
    from uuvplan.path.threads import set_cost_threads
    from uuvplan.scenario import build_land, world_rng

    mode_name = mode
    mode, _, threads = mode.partition("@")
    # "auto": the default (at most 2 threads, split where measured to pay); a number: always
    # that many
    set_cost_threads(int(threads) if threads and threads != "auto" else None)
    os.environ[waterways.CACHE_ENV] = "0" if mode == "off" else "1"
    if not keep:
        land, _ = build_land(scenario, world_rng(scenario.seed).spawn(4)[0])
        waterways.clear_distance_cache(land)
    waterways.reset_distance_stats()
    # (the graph planner shares the mask's distance transform itself since it stopped importing
    # scipy.ndimage: on+edt is then the same as on)
    nd = getattr(gp, "ndimage", None)
    if mode == "on+edt" and nd is not None:
        gp.ndimage = _SharedEdt()  # type: ignore[attr-defined]
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        r = run_mission(scenario, seed=seed, options=options)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        if nd is not None:
            gp.ndimage = nd  # type: ignore[attr-defined]
    st = waterways.distance_stats()
    return {
        "seed": seed, "mode": mode_name, "wall": wall, "cpu": cpu, "success": r.success, "value": r.total_value,
        "violations": len(r.violations), "collisions": len(r.collisions),
        "visits": tuple(r.visited_stations), "replans": r.n_global_replans,
        "residual": r.residual_time, "wd_calls": int(st["calls"]), "wd_seconds": st["seconds"],
        "wd_sources": int(st["sources"]),
    }


#: Functions the split run times, as (module, attribute, part name); a name with "{0}"
#: takes the call's second argument (the export format).  A part that runs inside another
#: (a figure inside the report) is counted in its own line only.
_PARTS = (
    ("uuvplan.mission.loop", "Mission.__init__", "world build"),
    ("uuvplan.mission.loop", "Mission.run", "flight (planning and execution)"),
    ("uuvplan.report.mission_report", "write_mission_report", _REPORT),
    ("uuvplan.mission.result", "MissionResult.save", "mission.json"),
    ("uuvplan.report.mission_report", "write_table1", "table1.csv, table1.md"),
    ("uuvplan.export.formats", "_export", "export {0}"),
    ("uuvplan.report.viewer", "write_mission_html", "mission.html"),
)

#: Modules the command imports only after the flight, for its output (without matplotlib:
#: the figure children import it, or the report where it draws a figure itself).
_OUTPUT_MODULES = ("uuvplan.report.mission_report", "uuvplan.export.formats", "uuvplan.report.viewer")


def _split_child(argv: list[str]) -> None:
    """Run ``uuvplan mission ARGV`` in this process with each part timed; print one JSON
    line ``{part: [wall s, cpu s]}`` (parts in the order they ran).

    Figures drawn by the figure children (forked before the flight, or the figure worker
    after it) are not seen here: their time is the report's wait for them (:data:`_REPORT`
    less the parts timed inside it).  A figure this process draws itself is timed by its
    file name, its matplotlib import inside the first one."""
    import importlib

    parts: dict[str, list[float]] = {}
    open_parts: list[list[float]] = []  # per running part: time of the parts inside it

    def add(name: str, wall: float, cpu: float) -> None:
        w, c = parts.get(name, [0.0, 0.0])
        parts[name] = [w + wall, c + cpu]

    t0, c0 = time.perf_counter(), time.process_time()
    import uuvplan.cli
    import uuvplan.cli.mission
    import uuvplan.mission
    import uuvplan.scenario
    t1, c1 = time.perf_counter(), time.process_time()
    add("imports: CLI and planner", t1 - t0, c1 - c0)
    for name in _OUTPUT_MODULES:
        importlib.import_module(name)
    add("imports: output (report, export)", time.perf_counter() - t1, time.process_time() - c1)

    def timed(fn: Any, label: str) -> Any:
        def call(*a: Any, **k: Any) -> Any:
            name = label.format(a[1] if len(a) > 1 else "")
            w, c = time.perf_counter(), time.process_time()
            open_parts.append([0.0, 0.0])
            try:
                return fn(*a, **k)
            finally:
                inner = open_parts.pop()
                wall, cpu = time.perf_counter() - w, time.process_time() - c
                add(name, wall - inner[0], cpu - inner[1])  # its own time, nested parts apart
                if open_parts:
                    open_parts[-1][0] += wall
                    open_parts[-1][1] += cpu

        return call

    report = importlib.import_module("uuvplan.report.mission_report")
    jobs_of = report.figure_jobs

    def figure_jobs(*a: Any, **k: Any) -> dict[str, Any]:  # each figure drawn here, by its file name
        return {name: timed(job, name) for name, job in jobs_of(*a, **k).items()}

    report.figure_jobs = figure_jobs
    for module, attr, label in _PARTS:
        owner: Any = importlib.import_module(module)
        *path, last = attr.split(".")
        for p in path:
            owner = getattr(owner, p)
        if hasattr(owner, last):
            setattr(owner, last, timed(getattr(owner, last), label))
    t2, c2 = time.perf_counter(), time.process_time()
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        code = uuvplan.cli.main(argv)
    wall, cpu = time.perf_counter() - t2, time.process_time() - c2
    timed_parts = [v for k, v in parts.items() if not k.startswith("imports")]
    add("other (parsing, scenario, summary)", wall - sum(v[0] for v in timed_parts), cpu - sum(v[1] for v in timed_parts))
    print(json.dumps({"exit": code, "parts": parts}))


def _command(args: argparse.Namespace) -> None:
    """``--command``: the whole ``uuvplan mission --out DIR`` command, whole and split."""
    env = dict(os.environ)
    if args.src:
        env["PYTHONPATH"] = str(Path(args.src).resolve()) + os.pathsep + env.get("PYTHONPATH", "")
    extra = shlex.split(args.extra)
    tmp = Path(tempfile.mkdtemp(prefix="mission_speed_"))
    # The console script's own entry (its quick exit; `python -m uuvplan` exits the normal way),
    # or `main` in a checkout from before it.
    entry = ("import sys, uuvplan.cli as c; f = getattr(c, 'console_main', None); "
             "sys.exit(f() if f else c.main())")
    command = [sys.executable, "-c", entry, "mission", "--quiet", "--out", str(tmp / "whole"), *extra]
    split = [sys.executable, __file__, "--split-child", "--", "mission", "--quiet", "--out", str(tmp / "split"), *extra]
    where = args.src or "this checkout"
    print(f"`uuvplan mission --out DIR {args.extra}`, default scenario, {args.runs} runs, src: {where}")
    subprocess.run(command, env=env, check=False, capture_output=True)  # warm-up: numba cache, file cache
    wholes: list[tuple[float, float, float]] = []
    splits: list[dict[str, list[float]]] = []
    for k in range(args.runs):
        load = os.getloadavg()[0]
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        done = subprocess.run(command, env=env, check=False, capture_output=True, text=True)
        wall = time.perf_counter() - t
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        if done.returncode not in (0, 1):
            raise SystemExit(f"the command failed ({done.returncode}): {done.stderr.strip()[-400:]}")
        wholes.append((wall, cpu, load))
        child = subprocess.run(split, env=env, check=True, capture_output=True, text=True)
        splits.append(json.loads(child.stdout.strip().splitlines()[-1])["parts"])
        print(f"run {k + 1}: whole command {wall:.2f} s wall, {cpu:.2f} s CPU (load {load:.2f} before)", flush=True)
    names = list(dict.fromkeys(n for s in splits for n in s))
    print()
    print(f"{'part':<46} {'wall s':>7} {'CPU s':>6}   (medians of {args.runs} runs, split run)")
    totals = [0.0, 0.0]
    for name in names:
        w = statistics.median(s.get(name, [0.0, 0.0])[0] for s in splits)
        c = statistics.median(s.get(name, [0.0, 0.0])[1] for s in splits)
        print(f"{name:<46} {w:>7.2f} {c:>6.2f}")
    out_names = [n for n in names if n.startswith(("imports: output", "mission.json", "table1", "fig", "export",
                                                    "mission.html", "report"))]
    for label, sel in (("output (its imports and every file)", out_names), ("split run, all parts", names)):
        w = statistics.median(sum(s.get(n, [0.0, 0.0])[0] for n in sel) for s in splits)
        c = statistics.median(sum(s.get(n, [0.0, 0.0])[1] for n in sel) for s in splits)
        print(f"{'= ' + label:<46} {w:>7.2f} {c:>6.2f}")
    totals = [statistics.median(x[0] for x in wholes), statistics.median(x[1] for x in wholes)]
    loads = [x[2] for x in wholes]
    print(f"{'whole command (real process, incl. Python)':<46} {totals[0]:>7.2f} {totals[1]:>6.2f}   "
          f"load {min(loads):.2f}-{max(loads):.2f}")


def main() -> None:
    if "--split-child" in sys.argv:
        _split_child(sys.argv[sys.argv.index("--") + 1:])
        return
    from uuvplan.env import waterways
    from uuvplan.mission import options_from_scenario
    from uuvplan.scenario import default_scenario, load_scenario

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--mode", choices=("both", "all", "on", "off"), default="both",
                    help="both: off and on; all: also on+edt (a preview of the graph planner sharing "
                         "LandMask.distance_to_land())")
    ap.add_argument("--keep-cache", action="store_true", help="keep the distance cache between missions")
    ap.add_argument("--threads", default=None,
                    help="thread counts of a population's cost to compare, e.g. '1,2,auto' (each mode once "
                         "per count; 'auto': the package's default, a split only where measured to pay; "
                         "default: the package's default)")
    ap.add_argument("--scenario", default=None, help="a shipped scenario name or a .toml file (default: embedded)")
    ap.add_argument("--command", action="store_true",
                    help="time the whole `uuvplan mission --out DIR` command instead, split into its parts")
    ap.add_argument("--runs", type=int, default=5, help="--command: timed runs (default 5)")
    ap.add_argument("--extra", default="", help="--command: more options of the command, e.g. '--export kml --html'")
    ap.add_argument("--src", default=None, help="--command: run another checkout's src directory")
    args = ap.parse_args()
    if args.command:
        _command(args)
        return
    scenario = default_scenario() if args.scenario is None else load_scenario(args.scenario)
    options = options_from_scenario(scenario)
    modes = {"both": ("off", "on"), "all": ("off", "on", "on+edt"), "on": ("on",), "off": ("off",)}[args.mode]
    if args.threads:
        counts = [n.strip() for n in args.threads.split(",")]
        if any(n != "auto" and not (n.isdigit() and int(n) >= 1) for n in counts):
            ap.error("--threads: a comma-separated list of integers >= 1 or 'auto', e.g. '1,2,auto'")
        modes = tuple(f"{m}@{n}" for m in modes for n in counts)
    print(f"scenario {scenario.name} ({scenario.coast.source}), leg-time estimate={options.leg_time_estimate}, "
          f"seeds {args.first_seed}..{args.first_seed + args.seeds - 1}, cache between missions: "
          f"{'kept' if args.keep_cache else 'cleared'}")
    _fly(scenario, args.first_seed, options, modes[-1], args.keep_cache)  # warm-up: numba, graph
    header = (f"{'seed':>4} {'mode':>6} {'ok':>3} {'value':>6} {'visited':>7} {'replans':>7} {'viol':>4} {'coll':>4} "
              f"{'wall s':>7} {'cpu s':>6} "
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
                  f"{row['value']:>6g} {len(row['visits']):>7} {row['replans']:>7} {row['violations']:>4} "
                  f"{row['collisions']:>4} {row['wall']:>7.2f} {row['cpu']:>6.2f} "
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

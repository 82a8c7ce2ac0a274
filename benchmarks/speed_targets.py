"""The four speed targets of issue 26, before and after, alternating, with the statistics that must hold.

Measures, for this checkout ("after") and optionally another one ("before", ``--src DIR``: its
``src`` directory, e.g. ``git worktree add /tmp/base <commit>`` then ``--src /tmp/base/src``),
each in fresh processes (``PYTHONPATH``), in alternating order (``--rounds``: the order flips
every round, so that a changing machine load hits both alike):

1. the default mission: wall time per mission over seeds 1-``--seeds`` (one process, the
   default thread choice), median; target <= 2 s;
2. the whole ``uuvplan mission --out DIR`` command on the embedded scenario, median of
   ``--command-runs`` fresh processes after one untimed one; target <= 4 s;
3. the Monte Carlo, ``uuvplan experiment montecarlo --n 100 --stations 20-50 --seed 1
   --workers 2``, wall time of the command; target <= 150 s;
4. the ``strong-current`` scenario: median wall per mission over its seeds 1-``--strong-seeds``;
   target <= 20 s.

Then the statistics issue 26 says may not get worse, per version and paired run by run (default
seeds and Monte Carlo runs): successes, mean value, flown violations and contacts; and whether
the two versions made the same missions.  Numba's cache is warmed for each checkout first
(one untimed default mission).  A part is skipped with ``--seeds 0``, ``--command-runs 0``,
``--mc-runs 0`` or ``--strong-seeds 0``.  Timings are wall clock on a shared machine: compare
columns of one run of this script only.

    .venv/bin/python benchmarks/speed_targets.py --src /tmp/base/src --rounds 2
    .venv/bin/python benchmarks/speed_targets.py --mc-runs 0 --strong-seeds 0     # quick: default and command

``--paired`` flies the default and strong-current missions of both checkouts at the same
time, one process and one thread each (``UUVPLAN_THREADS=1``), instead of one after the other:
on a host whose speed drifts, the two columns then come from the same minutes (each has one
core, so the medians are one core's, not the default thread choice's).  With ``--paired`` the
command's runs alternate between the checkouts, one run each in turn (the command uses both
cores, so the two cannot run at once), and the run-by-run ratio is printed.

``--side-by-side N`` also flies the first ``N`` Monte Carlo runs of both checkouts at the same
time, one worker each, and compares them run by run (each run's wall time, after / before, and
whether the records are the same): on a host whose speed drifts between two sequential runs
this is the fair comparison of a change that leaves the missions as they were.

    .venv/bin/python benchmarks/speed_targets.py --src /tmp/base/src --seeds 0 --command-runs 0 \
        --mc-runs 0 --strong-seeds 0 --side-by-side 40
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS = {"default": 2.0, "command": 4.0, "montecarlo": 150.0, "strong": 20.0}
#: The sizes the targets are stated for (seeds, runs); other sizes print no verdict.
ISSUE_SIZES = {"default": 10, "montecarlo": 100, "strong": 10}
HERE = Path(__file__).resolve().parent.parent

#: Flies seeds of a scenario in this process; prints one JSON line per mission.
_MISSIONS = """
import json, sys, time
from uuvplan.mission import options_from_scenario, run_mission
from uuvplan.scenario import default_scenario, load_scenario
name = sys.argv[1]
scenario = default_scenario() if name == "default" else load_scenario(name)
options = options_from_scenario(scenario)
for seed in map(int, sys.argv[2:]):
    t = time.perf_counter()
    r = run_mission(scenario, seed=seed, options=options)
    print(json.dumps({"seed": seed, "wall": time.perf_counter() - t, "value": float(r.total_value),
                      "success": bool(r.success), "violations": len(r.violations or []),
                      "contacts": len(r.collisions or []), "visits": [int(v.station) for v in r.visits]}),
          flush=True)
"""


def _env(src: str | None) -> dict[str, str]:
    env = dict(os.environ)
    if src:
        env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _missions_of(versions: dict[str, str | None], scenario: str, seeds: int,
                 extra_env: dict[str, str] | None = None) -> dict[str, list[dict]]:
    """Seeds 1-``seeds`` of ``scenario`` for every checkout in ``versions``, each in a fresh
    process, all processes at the same time; one JSON row per mission."""
    procs = {}
    for name, src in versions.items():
        procs[name] = subprocess.Popen([sys.executable, "-c", _MISSIONS, scenario, *map(str, range(1, seeds + 1))],
                                       env={**_env(src), **(extra_env or {})}, cwd=HERE, stdout=subprocess.PIPE,
                                       stderr=subprocess.PIPE, text=True)
    rows = {}
    for name, proc in procs.items():
        out, err = proc.communicate()
        if proc.returncode:
            raise RuntimeError(f"the {name} missions failed: {err[-500:]}")
        rows[name] = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    return rows


def _missions(src: str | None, scenario: str, seeds: int) -> list[dict]:
    """One checkout's missions, alone on the host (the default thread choice)."""
    return _missions_of({"it": src}, scenario, seeds)["it"]


def _missions_paired(versions: dict[str, str | None], scenario: str, seeds: int) -> dict[str, list[dict]]:
    """:func:`_missions` of both checkouts at the same time, one process and one thread
    (``UUVPLAN_THREADS=1``) each: the two columns come from the same minutes of the host."""
    return _missions_of(versions, scenario, seeds, {"UUVPLAN_THREADS": "1"})


#: The ``uuvplan`` console script as ``pip install`` writes it (``python -m uuvplan`` keeps the
#: interpreter's full tear-down at exit, about 0.5 s, which the console script skips).
_CONSOLE = "import sys; from uuvplan.cli import console_main; sys.argv[0] = 'uuvplan'; console_main()"


def _command(src: str | None, runs: int) -> list[float]:
    """Wall times [s] of the README's ``uuvplan mission --out DIR``, as installed: the console
    script, with the package's bytecode cached by the untimed first run (``pip install .``
    compiles it; a ``PYTHONDONTWRITEBYTECODE`` in the environment would recompile every module
    of a source checkout at every start, about 0.5 s)."""
    walls = []
    env = _env(src)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    with tempfile.TemporaryDirectory(prefix="uuvplan-speed-") as tmp:
        for k in range(runs + 1):
            t = time.perf_counter()
            subprocess.run([sys.executable, "-c", _CONSOLE, "mission", "--out", str(Path(tmp) / f"out{k}")],
                           env=env, capture_output=True, check=True, cwd=HERE)
            if k:  # the first run is untimed (file cache, numba's cache index)
                walls.append(time.perf_counter() - t)
    return walls


def _command_interleaved(versions: dict[str, str | None], runs: int) -> dict[str, list[float]]:
    """:func:`_command` of every checkout, one run of each in turn (the first one to go
    alternates), after one untimed run each: on a host whose speed drifts within minutes,
    each pair of runs comes from the same seconds."""
    walls: dict[str, list[float]] = {name: [] for name in versions}
    envs = {}
    for name, src in versions.items():
        env = _env(src)
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        envs[name] = env
    names = list(versions)
    with tempfile.TemporaryDirectory(prefix="uuvplan-speed-") as tmp:
        for k in range(runs + 1):
            for name in names if k % 2 == 0 else names[::-1]:
                t = time.perf_counter()
                subprocess.run([sys.executable, "-c", _CONSOLE, "mission", "--out", str(Path(tmp) / f"{name}{k}")],
                               env=envs[name], capture_output=True, check=True, cwd=HERE)
                if k:
                    walls[name].append(time.perf_counter() - t)
    return walls


def _montecarlo(src: str | None, runs: int, workers: int) -> tuple[float, dict[int, dict]]:
    with tempfile.TemporaryDirectory(prefix="uuvplan-speed-") as tmp:
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "uuvplan", "experiment", "montecarlo", "--n", str(runs),
                        "--stations", "20-50", "--seed", "1", "--workers", str(workers), "--out", tmp],
                       env=_env(src), capture_output=True, check=True, cwd=HERE)
        wall = time.perf_counter() - t
        records = {}
        for line in (Path(tmp) / "runs.jsonl").read_text().splitlines():
            row = json.loads(line)
            records[int(row["index"])] = row.get("result") or {}
    return wall, records


def _side_by_side(src: str, runs: int) -> dict[str, dict[int, dict]]:
    """The first ``runs`` Monte Carlo runs of both checkouts at the same time, one worker each:
    each version has one core of the same machine at the same minutes (a host whose speed
    drifts by tens of per cent between two sequential runs hits both alike)."""
    with tempfile.TemporaryDirectory(prefix="uuvplan-speed-") as tmp:
        procs = {}
        for name, path in (("before", src), ("after", None)):
            out = Path(tmp) / name
            procs[name] = (out, subprocess.Popen(
                [sys.executable, "-m", "uuvplan", "experiment", "montecarlo", "--n", str(runs), "--stations",
                 "20-50", "--seed", "1", "--workers", "1", "--out", str(out), "--quiet"],
                env=_env(path), cwd=HERE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE))
        records: dict[str, dict[int, dict]] = {}
        for name, (out, proc) in procs.items():
            _, err = proc.communicate()
            if proc.returncode:
                raise RuntimeError(f"the {name} Monte Carlo failed: {err.decode()[-500:]}")
            records[name] = {int(row["index"]): row for row in map(json.loads, (out / "runs.jsonl").read_text().splitlines())}
    return records


def _side_by_side_report(records: dict[str, dict[int, dict]]) -> None:
    old, new = records["before"], records["after"]
    keys = sorted(set(old) & set(new))
    timing = ("wall_time", "cpu_time")
    same = all({k: v for k, v in (old[i].get("result") or {}).items() if k not in timing}
               == {k: v for k, v in (new[i].get("result") or {}).items() if k not in timing} for i in keys)
    for name, rec in records.items():
        print(f"side by side {name}: {len(keys)} runs, the runs' wall {sum(rec[i]['wall_time'] for i in keys):.1f} s, "
              f"planning CPU {sum((rec[i].get('result') or {}).get('cpu_time', 0.0) for i in keys):.1f} s")
    ratios = [new[i]["wall_time"] / old[i]["wall_time"] for i in keys if old[i]["wall_time"] > 0]
    print(f"side by side: after / before, run by run: median {statistics.median(ratios):.3f}, sum "
          f"{sum(new[i]['wall_time'] for i in keys) / sum(old[i]['wall_time'] for i in keys):.3f}; "
          f"the same records (timings aside): {'yes' if same else 'no'}")
    _mc_report("side by side", {name: {i: rec[i].get("result") or {} for i in keys} for name, rec in records.items()})


def _mc_report(label: str, mc: dict[str, dict[int, dict]]) -> None:
    """The Monte Carlo statistics per version (run index -> result), and paired run by run."""
    for name, records in mc.items():
        ok = [r for r in records.values() if r]
        print(f"{label} {name}: {sum(bool(r.get('success')) for r in ok)}/{len(records)} success, mean value "
              f"{statistics.mean(float(r.get('total_value') or 0.0) for r in ok):.2f}, violations "
              f"{sum(int(r.get('limit_violations') or 0) for r in ok)}, contacts "
              f"{sum(int(r.get('collisions') or 0) for r in ok)}")
    if len(mc) == 2:
        old, new = mc["before"], mc["after"]
        keys = sorted(set(old) & set(new))
        up = sum(float(new[k].get("total_value") or 0) > float(old[k].get("total_value") or 0) for k in keys)
        down = sum(float(new[k].get("total_value") or 0) < float(old[k].get("total_value") or 0) for k in keys)
        print(f"{label} paired: {up} runs better, {down} worse, {len(keys) - up - down} the same value")


def _stats(rows: list[dict]) -> str:
    if not rows:
        return "-"
    value = statistics.mean(r["value"] for r in rows)
    return (f"{sum(r['success'] for r in rows)}/{len(rows)} success, mean value {value:.2f}, "
            f"violations {sum(r['violations'] for r in rows)}, contacts {sum(r['contacts'] for r in rows)}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--src", default=None, help="the 'before' checkout's src directory (default: none)")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--seeds", type=int, default=10, help="default-mission seeds (0: skip)")
    ap.add_argument("--command-runs", type=int, default=5, help="timed runs of the command (0: skip)")
    ap.add_argument("--mc-runs", type=int, default=100, help="Monte Carlo runs (0: skip)")
    ap.add_argument("--mc-workers", type=int, default=2)
    ap.add_argument("--strong-seeds", type=int, default=10, help="strong-current seeds (0: skip)")
    ap.add_argument("--paired", action="store_true",
                    help="fly the default and strong-current missions of both checkouts at the same time, one "
                         "process and one thread each (needs --src), instead of one after the other; the "
                         "command's runs alternate between the checkouts run by run")
    ap.add_argument("--side-by-side", type=int, default=0, metavar="N",
                    help="also the first N Monte Carlo runs of both checkouts at the same time, one worker "
                         "each, compared run by run (needs --src; 0: skip)")
    args = ap.parse_args(argv)
    counts = {"--rounds": (args.rounds, 1), "--seeds": (args.seeds, 0), "--command-runs": (args.command_runs, 0),
              "--mc-runs": (args.mc_runs, 0), "--mc-workers": (args.mc_workers, 1),
              "--strong-seeds": (args.strong_seeds, 0), "--side-by-side": (args.side_by_side, 0)}
    for flag, (value, least) in counts.items():
        if value < least:
            print(f"error: {flag} must be at least {least}, got {value}", file=sys.stderr)
            return 2
    if args.src is not None and not (Path(args.src) / "uuvplan").is_dir():
        print(f"error: --src {args.src} holds no uuvplan package (give the checkout's src directory)",
              file=sys.stderr)
        return 2
    if args.paired and args.src is None:
        print("error: --paired compares two checkouts: give the other one's --src", file=sys.stderr)
        return 2
    if args.side_by_side and args.src is None:
        print("error: --side-by-side compares two checkouts: give the other one's --src", file=sys.stderr)
        return 2
    versions = {"after": None} if args.src is None else {"before": args.src, "after": None}
    for src in versions.values():
        _missions(src, "default", 1)  # numba's cache warm for this checkout
    times: dict[tuple[str, str], list[float]] = {}
    missions: dict[tuple[str, str], list[dict]] = {}
    mc: dict[str, dict[int, dict]] = {}
    command_walls: dict[str, list[float]] = {}
    for r in range(args.rounds):
        order = list(versions) if r % 2 == 0 else list(versions)[::-1]
        for part, scenario, count in (("default", "default", args.seeds), ("strong", "strong-current",
                                                                          args.strong_seeds)):
            if args.paired and count:
                for name, rows in _missions_paired(versions, scenario, count).items():
                    times.setdefault((name, part), []).append(statistics.median(x["wall"] for x in rows))
                    missions[(name, part)] = rows
        if args.paired and args.command_runs:
            for name, walls in _command_interleaved(versions, args.command_runs).items():
                times.setdefault((name, "command"), []).append(statistics.median(walls))
                command_walls.setdefault(name, []).extend(walls)
        for name in order:
            src = versions[name]
            if args.seeds and not args.paired:
                rows = _missions(src, "default", args.seeds)
                times.setdefault((name, "default"), []).append(statistics.median(x["wall"] for x in rows))
                missions[(name, "default")] = rows
            if args.command_runs and not args.paired:
                times.setdefault((name, "command"), []).append(statistics.median(_command(src, args.command_runs)))
            if args.mc_runs:
                wall, records = _montecarlo(src, args.mc_runs, args.mc_workers)
                times.setdefault((name, "montecarlo"), []).append(wall)
                mc[name] = records
            if args.strong_seeds and not args.paired:
                rows = _missions(src, "strong-current", args.strong_seeds)
                times.setdefault((name, "strong"), []).append(statistics.median(x["wall"] for x in rows))
                missions[(name, "strong")] = rows
            print(f"round {r + 1}: {name} measured", file=sys.stderr, flush=True)
    labels = {"default": f"default seeds 1-{args.seeds}, median wall per mission",
              "command": f"`uuvplan mission --out DIR`, median of {args.command_runs}",
              "montecarlo": f"Monte Carlo, {args.mc_runs} runs, {args.mc_workers} workers, wall",
              "strong": f"strong current seeds 1-{args.strong_seeds}, median wall per mission"}
    print("| target | " + " | ".join(versions) + " | target | met (after, every round) |")
    print("|---" * (len(versions) + 3) + "|")
    for part, label in labels.items():
        if ("after", part) not in times:
            continue
        cells = [" / ".join(f"{x:.2f} s" for x in times[(name, part)]) for name in versions]
        sizes = {"default": args.seeds, "command": args.command_runs, "montecarlo": args.mc_runs,
                 "strong": args.strong_seeds}
        if part in ISSUE_SIZES and sizes[part] != ISSUE_SIZES[part]:
            met = f"n/a (the target is for {ISSUE_SIZES[part]})"
        else:
            met = "yes" if all(x <= TARGETS[part] for x in times[("after", part)]) else "no"
        print(f"| {label} | " + " | ".join(cells) + f" | <= {TARGETS[part]:g} s | {met} |")
    print()
    for part in ("default", "strong"):
        for name in versions:
            if (name, part) in missions:
                print(f"{part} {name}: {_stats(missions[(name, part)])}")
        if len(versions) == 2 and ("before", part) in missions:
            a, b = missions[("before", part)], missions[("after", part)]
            same = all(x["visits"] == y["visits"] and x["value"] == y["value"] for x, y in zip(a, b, strict=True))
            print(f"{part}: values before {[int(x['value']) for x in a]}, after {[int(y['value']) for y in b]}; "
                  f"the same missions: {'yes' if same else 'no'}")
            if args.paired:
                ratios = [y["wall"] / x["wall"] for x, y in zip(a, b, strict=True) if x["wall"] > 0]
                print(f"{part} paired: after / before, mission by mission: median {statistics.median(ratios):.3f}, "
                      f"sum {sum(y['wall'] for y in b) / sum(x['wall'] for x in a):.3f}")
    if len(command_walls) == 2:
        pairs = list(zip(command_walls["before"], command_walls["after"], strict=True))
        print(f"command paired: after / before, run by run ({len(pairs)} pairs): median "
              f"{statistics.median(b / a for a, b in pairs):.3f}")
    _mc_report("montecarlo", mc)
    if args.side_by_side and args.src is not None:
        _side_by_side_report(_side_by_side(args.src, args.side_by_side))
    return 0


if __name__ == "__main__":
    sys.exit(main())

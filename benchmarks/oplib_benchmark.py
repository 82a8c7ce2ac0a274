"""OPLib benchmark of ``de-ls`` against EA4OP's routes, per generation and size band.

The planner runs with ``uuvplan op solve``'s settings
(``uuvplan.route.de_planner.SOLVE_DEFAULTS``); ``--param NAME=VALUE`` changes one of them.

Reads a folder in OPLib's own layout (github bcamath-ds/OPLib: a clone, or
``git archive`` of it; no copy ships with uuvplan)::

    FOLDER/instances/gen1/NAME.oplib ... gen4/
    FOLDER/solutions/ea4op/gen1/NAME.sol ... gen4/

takes EA4OP's score of every instance from its ``.sol`` file (Kobeaga,
Merino & Lozano 2018; EA4OP's route is re-checked on the instance, and where
OPLib re-generated an instance's scores after the EA4OP runs - 8 of gen3 -
the route is scored on the instance as it is now), runs the planner for every seed and prints, per
generation and size band: instances, runs at or above EA4OP's score (and
instances at or above it for every seed), mean and worst gap [%] (runs
above EA4OP count as gap 0), median and max seconds (wall clock and CPU of
the worker process).  Then every instance with a run below EA4OP, every
instance where a run beat it (a new best known: the route re-checked with
TSPLIB integer distances computed here from the file's coordinates, per leg;
EXPLICIT instances have no coordinates, their routes are measured on the
file's matrix as the reader built it), and the instances the reader cannot
load (more than ``uuvplan.route.instances.MAX_NODES`` nodes).  EA4OP's own
route must measure its ``ROUTE_COST`` exactly (all 344 OPLib instances do),
which checks the reader's distances, the EXPLICIT matrices included, against
EA4OP's own; an instance where it does not is listed and left out.

    .venv/bin/python benchmarks/oplib_benchmark.py --oplib /tmp/oplib             # <= 1,000 nodes, seeds 1-5
    .venv/bin/python benchmarks/oplib_benchmark.py --oplib /tmp/oplib --min-nodes 1001 --max-nodes 8000
    .venv/bin/python benchmarks/oplib_benchmark.py --oplib /tmp/oplib --every 3 --seeds 1-2 --workers 2

``--every K`` keeps every K-th instance of each generation in size order
(``--offset`` picks which), a subset for a shared machine; ``--names FILE``
keeps the instances the file names (one per line, e.g. the ones below EA4OP in
an earlier run); ``--csv FILE``
writes one row per run (to compare two versions run by run).  Timings are
per run; with ``--workers`` > 1 or on a shared machine the wall clock is
noisy, the CPU column is the steadier one.  Every route is re-checked (start
and end at the depot, no repeats, length within the limit with the integer
distances); an invalid route stops the benchmark with status 1.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

from uuvplan.errors import DataFormatError, UuvplanError
from uuvplan.route import plan_route, read_instance
from uuvplan.route.de_planner import SOLVE_DEFAULTS, DELSParams
from uuvplan.route.instances import WEIGHT_TYPES
from uuvplan.route.oplib_solutions import read_oplib_solution

#: Size bands (nodes): (label, lowest, highest).
BANDS = (
    ("<=200", 0, 200),
    ("201-400", 201, 400),
    ("401-700", 401, 700),
    ("701-1000", 701, 1000),
    ("1001-2000", 1001, 2000),
    ("2001-4000", 2001, 4000),
    (">4000", 4001, 10**9),
)


@dataclass
class Run:
    gen: str
    instance: str
    n: int
    seed: int
    value: float
    ea4op: float
    wall: float
    cpu: float
    length: float
    limit: float

    @property
    def gap(self) -> float:
        """Gap to EA4OP's score [%] (negative: above it)."""
        return 100.0 * (self.ea4op - self.value) / self.ea4op if self.ea4op else 0.0

    @property
    def at(self) -> bool:
        return self.value >= self.ea4op - 1e-9


def band_of(n: int) -> str:
    return next(label for label, lo, hi in BANDS if lo <= n <= hi)


def parse_seeds(text: str) -> list[int]:
    """``"1-5"`` or ``"1,3,7"`` -> list of seeds."""
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    if not out:
        raise argparse.ArgumentTypeError(f"--seeds {text!r}: give e.g. 1-5 or 1,2,3")
    return out


def _header(path: Path) -> tuple[int, str]:
    """DIMENSION and EDGE_WEIGHT_TYPE of an OPLib file, read from its header."""
    n, kind = 0, "EUC_2D"
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            key, colon, val = line.partition(":")
            if not colon:
                if line.strip().upper().endswith("SECTION"):
                    break
                continue
            key = key.strip().upper()
            if key == "DIMENSION":
                n = int(val.strip())
            elif key == "EDGE_WEIGHT_TYPE":
                kind = val.strip().upper()
    return n, kind


def _geo_leg(a: tuple[float, float], b: tuple[float, float]) -> float:
    """TSPLIB's GEO distance of one leg [km] (TSPLIB 95, sec. 2.4), in scalar math."""
    def rad(v: float) -> float:
        deg = float(int(v))  # C's cast, towards zero
        return 3.141592 * (deg + 5.0 * (v - deg) / 3.0) / 180.0
    lat_a, lon_a, lat_b, lon_b = rad(a[0]), rad(a[1]), rad(b[0]), rad(b[1])
    q1 = math.cos(lon_a - lon_b)
    q2 = math.cos(lat_a - lat_b)
    q3 = math.cos(lat_a + lat_b)
    c = max(-1.0, min(1.0, 0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3)))
    return float(int(6378.388 * math.acos(c) + 1.0))


def tsplib_length(xy: np.ndarray, route: list[int], kind: str,
                  matrix: np.ndarray | None = None) -> float:
    """Route length with TSPLIB's integer distances (TSPLIB 95, sec. 2), computed per leg.

    ``EXPLICIT``: the legs of ``matrix`` (the file's weights; there are no
    coordinates to compute them from).
    """
    if kind == "EXPLICIT":
        if matrix is None:
            raise ValueError("EXPLICIT weights need the matrix")
        return float(sum(matrix[i, j] for i, j in itertools.pairwise(route)))
    if kind == "GEO":
        return float(sum(0.0 if i == j else _geo_leg(tuple(xy[i]), tuple(xy[j]))
                         for i, j in itertools.pairwise(route)))
    a, b = xy[route[:-1]], xy[route[1:]]
    dx, dy = a[:, 0] - b[:, 0], a[:, 1] - b[:, 1]
    if kind == "EUC_2D":
        d = np.floor(np.sqrt(dx * dx + dy * dy) + 0.5)
    elif kind == "CEIL_2D":
        d = np.ceil(np.sqrt(dx * dx + dy * dy))
    elif kind == "ATT":
        r = np.sqrt((dx * dx + dy * dy) / 10.0)
        t = np.floor(r + 0.5)
        d = np.where(t < r, t + 1.0, t)
    else:
        raise ValueError(f"no integer distance for {kind}")
    return float(d.sum())


def recheck(xy: np.ndarray, scores: np.ndarray, depot: int, limit: float, kind: str,
            route: list[int], matrix: np.ndarray | None = None) -> tuple[float, float, str | None]:
    """Length, score and what is wrong (None: a valid closed tour within the limit)."""
    if len(route) < 2 or route[0] != depot or route[-1] != depot:
        return math.nan, math.nan, "does not start and end at the depot"
    inner = route[1:-1]
    if len(set(inner)) != len(inner) or depot in inner:
        return math.nan, math.nan, "repeats a node"
    length = tsplib_length(xy, route, kind, matrix)
    score = float(scores[route[:-1]].sum())
    if length > limit:
        return length, score, f"length {length:g} over the limit {limit:g}"
    return length, score, None


def parse_params(items: list[str]) -> DELSParams:
    """``["large_starts=2", "kicks=500"]`` -> the default :class:`DELSParams` with those set."""
    kinds = {f.name: f.type for f in fields(DELSParams) if f.name != "de"}
    out: dict[str, float | int] = {}
    for item in items:
        name, eq, text = item.partition("=")
        name = name.strip().replace("-", "_")
        if not eq or name not in kinds:
            raise argparse.ArgumentTypeError(f"--param {item!r}: give NAME=VALUE, NAME one of "
                                             + ", ".join(sorted(kinds)))
        try:
            out[name] = float(text) if kinds[name] in (float, "float") else int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"--param {item!r}: {name} takes a number") from None
    return replace(SOLVE_DEFAULTS, **out)  # type: ignore[arg-type]


def _solve(task: tuple[str, str, float, int, int, DELSParams]) -> tuple[Run, str | None]:
    gen, inst_file, ea4op, n, seed, params = task
    p = read_instance(inst_file).problem
    w, c = time.perf_counter(), time.process_time()
    r = plan_route(p, "de-ls", np.random.default_rng(seed), params)
    w, c = time.perf_counter() - w, time.process_time() - c
    _, kind = _header(Path(inst_file))
    length, score, why = recheck(p.positions[:, :2], p.values, p.start, p.budget, kind,
                                 list(r.route), p.travel_time)
    if why is None and abs(score - r.value) > 1e-9:
        why = f"score {score:g} but the planner says {r.value:g}"
    if why is None and not r.feasible:
        why = r.message
    return Run(gen, Path(inst_file).stem, n, seed, float(r.value), ea4op, w, c, length,
               p.budget), why


def _warm(_: int) -> int:
    """Compile / load the kernels in a worker before the timed runs."""
    import numpy as np_

    from uuvplan.route import RouteProblem

    rng = np_.random.default_rng(0)
    for n in (30, 200):
        pos = rng.uniform(0, 1000, (n, 3))
        p = RouteProblem.from_positions(pos, rng.integers(1, 10, n).astype(float), 1.0, 0, 0,
                                        2000.0 * math.sqrt(n / 30))
        plan_route(p, "de-ls", np_.random.default_rng(0))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--oplib", required=True,
                    help="OPLib folder (instances/genN/*.oplib, solutions/ea4op/genN/*.sol)")
    ap.add_argument("--gens", default="1-4", help="generations, e.g. 1-4 (default) or 2,4")
    ap.add_argument("--min-nodes", type=int, default=0)
    ap.add_argument("--max-nodes", type=int, default=1000)
    ap.add_argument("--seeds", type=parse_seeds, default=parse_seeds("1-5"))
    ap.add_argument("--every", type=int, default=1,
                    help="every K-th instance of a generation in size order (a subset)")
    ap.add_argument("--offset", type=int, default=0, help="which of every K (0..K-1)")
    ap.add_argument("--pattern", default="", help="only instances whose name contains this")
    ap.add_argument("--names", default="", metavar="FILE",
                    help="only the instances named in this file (one name per line, e.g. "
                         "u724-gen4-85, without .oplib)")
    ap.add_argument("--weights", default="", metavar="TYPES",
                    help="only these EDGE_WEIGHT_TYPEs, e.g. GEO,EXPLICIT (default: all)")
    ap.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--per-instance", action="store_true", help="one line per instance")
    ap.add_argument("--csv", default="", help="write one row per run to this file")
    ap.add_argument("--progress", action="store_true", help="one line per finished run (stderr)")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="override a DELSParams setting (repeatable), e.g. large_starts=2")
    args = ap.parse_args(argv)
    try:
        params = parse_params(args.param)
    except (argparse.ArgumentTypeError, ValueError, UuvplanError) as exc:  # a value out of range too
        print(f"error: {exc}", file=sys.stderr)
        return 2

    root = Path(args.oplib)
    if not (root / "instances").is_dir() or not (root / "solutions" / "ea4op").is_dir():
        print(f"error: --oplib: {root} has no instances/ and solutions/ea4op/ (OPLib's layout)",
              file=sys.stderr)
        return 2
    weight_types = {w.strip().upper() for w in args.weights.split(",") if w.strip()}
    if weight_types - set(WEIGHT_TYPES):
        print(f"error: --weights: unknown {', '.join(sorted(weight_types - set(WEIGHT_TYPES)))} "
              f"(give some of {', '.join(WEIGHT_TYPES)})", file=sys.stderr)
        return 2
    only: set[str] | None = None
    if args.names:
        try:
            only = {ln.strip() for ln in Path(args.names).read_text().splitlines() if ln.strip()}
        except (OSError, UnicodeDecodeError) as exc:
            print(f"error: --names: cannot read {args.names} ({exc})", file=sys.stderr)
            return 2
    gens = [f"gen{g}" for g in parse_seeds(args.gens)]
    tasks: list[tuple[str, str, float, int, int, DELSParams]] = []
    skipped: list[str] = []
    names: dict[str, int] = {}
    rescored: dict[str, tuple[float, float]] = {}
    for gen in gens:
        found = []
        for f in sorted((root / "instances" / gen).glob("*.oplib")):
            if args.pattern not in f.stem or (only is not None and f.stem not in only):
                continue
            n, kind = _header(f)
            if not args.min_nodes <= n <= args.max_nodes:
                continue
            if weight_types and kind not in weight_types:
                continue
            found.append((n, f.stem, f, kind))
        found.sort()
        found = found[args.offset::max(1, args.every)]
        for n, stem, f, kind in found:
            sol = root / "solutions" / "ea4op" / gen / f"{stem}.sol"
            if not sol.is_file():
                skipped.append(f"{stem} (no EA4OP solution)")
                continue
            try:
                p = read_instance(f).problem
                s = read_oplib_solution(sol)
            except DataFormatError as exc:
                skipped.append(f"{stem} ({str(exc).split(': ', 1)[-1][:60]})")
                continue
            # EA4OP's own route, re-checked: the score we compare with is a real one
            length, score, why = recheck(p.positions[:, :2], p.values, p.start, p.budget, kind,
                                         s.route, p.travel_time)
            if why is None and abs(length - s.cost) > 1e-9:
                why = f"length {length:g}, its ROUTE_COST {s.cost:g}"
            if why is not None:
                skipped.append(f"{stem} (EA4OP route does not check: {why})")
                continue
            if abs(score - s.score) > 1e-9:
                # OPLib re-generated 8 gen3 instances' scores after the EA4OP runs (commit
                # "Fix Gen3 scores"): EA4OP's route, still valid, is scored on the instance as
                # it is now, and the table marks it
                rescored[stem] = (s.score, score)
            names[stem] = n
            ea4op = rescored.get(stem, (s.score, s.score))[1]
            tasks.extend((gen, str(f), ea4op, n, seed, params) for seed in args.seeds)
    print(f"de-ls on OPLib {args.gens} (EA4OP scores from solutions/ea4op), {len(names)} instances "
          f"of {args.min_nodes}-{args.max_nodes} nodes"
          + (f" (every {args.every}-th in size order, offset {args.offset})" if args.every > 1 else "")
          + f", seeds {args.seeds[0]}-{args.seeds[-1]}, {args.workers} worker(s)", flush=True)
    changed = {f.name: getattr(params, f.name) for f in fields(DELSParams)
               if f.name != "de" and getattr(params, f.name) != getattr(SOLVE_DEFAULTS, f.name)}
    if changed:
        print("de-ls settings changed: " + ", ".join(f"{k}={v}" for k, v in changed.items()))
    if not tasks:
        print("no instance matched", file=sys.stderr)
        return 2
    # the largest first: the pool's tail is then short
    tasks.sort(key=lambda t: -t[3])
    t0 = time.perf_counter()
    runs: list[Run] = []
    bad = 0
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        list(pool.map(_warm, range(max(1, args.workers))))
        for run, why in pool.map(_solve, tasks):
            runs.append(run)
            if args.progress:
                print(f"[{len(runs)}/{len(tasks)}] {run.instance} seed {run.seed}: {run.value:g} "
                      f"(EA4OP {run.ea4op:g}), {run.cpu:.2f} s CPU", file=sys.stderr, flush=True)
            if why is not None:
                print(f"{run.instance} seed {run.seed}: INVALID route: {why}", file=sys.stderr)
                bad += 1
    wall = time.perf_counter() - t0
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=list(asdict(runs[0])))
            wr.writeheader()
            for r in sorted(runs, key=lambda x: (x.gen, x.n, x.instance, x.seed)):
                wr.writerow(asdict(r))
    if args.per_instance:
        for stem in sorted(names, key=lambda s: (names[s], s)):
            mine = sorted((x for x in runs if x.instance == stem), key=lambda x: x.seed)
            print(f"  {stem:28s} {mine[0].n:5d} EA4OP {mine[0].ea4op:7.0f}  values "
                  + " ".join(f"{x.value:.0f}" for x in mine)
                  + f"  median {statistics.median(x.cpu for x in mine):.2f} s CPU")

    head = (f"{'gen':5s} {'nodes':>10s} {'inst':>4s} {'runs >= EA4OP':>13s} {'inst >= EA4OP':>13s} "
            f"{'mean gap %':>10s} {'worst gap %':>11s} {'med s':>6s} {'max s':>6s} "
            f"{'cpu med':>7s} {'cpu max':>7s}")
    print()
    print(head)
    print("-" * len(head))

    def row(gen: str, band: str, rs: list[Run]) -> None:
        insts = sorted({x.instance for x in rs})
        every = sum(all(x.at for x in rs if x.instance == nm) for nm in insts)
        gaps = [max(x.gap, 0.0) for x in rs]
        print(f"{gen:5s} {band:>10s} {len(insts):4d} {sum(x.at for x in rs):6d}/{len(rs):<6d} "
              f"{every:6d}/{len(insts):<6d} {statistics.fmean(gaps):10.3f} {max(gaps):11.3f} "
              f"{statistics.median(x.wall for x in rs):6.2f} {max(x.wall for x in rs):6.2f} "
              f"{statistics.median(x.cpu for x in rs):7.2f} {max(x.cpu for x in rs):7.2f}")

    for gen in gens:
        for band, _, _ in BANDS:
            rs = [x for x in runs if x.gen == gen and band_of(x.n) == band]
            if rs:
                row(gen, band, rs)
    print("-" * len(head))
    for band, _, _ in BANDS:
        rs = [x for x in runs if band_of(x.n) == band]
        if rs:
            row("all", band, rs)
    row("all", "all", runs)
    print(f"{len(runs)} runs, {wall:.0f} s wall on {args.workers} worker(s)")
    print()
    for seed in args.seeds:
        rs = [x for x in runs if x.seed == seed]
        worst = max(rs, key=lambda x: x.gap)
        print(f"seed {seed}: {sum(x.at for x in rs)}/{len(rs)} at or above EA4OP, worst gap "
              f"{max(worst.gap, 0.0):.3f} % ({worst.instance})")
    below = sorted({x.instance for x in runs if not x.at}, key=lambda s: (names[s], s))
    if below:
        print("\nbelow EA4OP (instance: EA4OP, our values by seed, worst gap):")
        for stem in below:
            mine = sorted((x for x in runs if x.instance == stem), key=lambda x: x.seed)
            print(f"  {stem}: {mine[0].ea4op:g}, " + " ".join(f"{x.value:g}" for x in mine)
                  + f", {max(x.gap for x in mine):.2f} %")
    above = sorted({x.instance for x in runs if x.value > x.ea4op + 1e-9},
                   key=lambda s: (names[s], s))
    if above:
        print("\nabove EA4OP (new best known; routes re-checked with TSPLIB integer distances):")
        for stem in above:
            mine = [x for x in runs if x.instance == stem]
            top = max(mine, key=lambda x: x.value)
            print(f"  {stem}: {top.value:g} > {top.ea4op:g} (+{-top.gap:.2f} %, seed {top.seed}, "
                  f"length {top.length:g} <= {top.limit:g}); {sum(x.value > x.ea4op + 1e-9 for x in mine)}"
                  f"/{len(mine)} seeds above")
    if rescored:
        print("\nEA4OP's route scored on the instance as it is now (OPLib fixed the scores "
              "after the EA4OP runs): " + "; ".join(f"{k} {a:g} -> {b:g}" for k, (a, b) in rescored.items()))
    if skipped:
        print(f"\nnot read ({len(skipped)}): " + "; ".join(skipped))
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())

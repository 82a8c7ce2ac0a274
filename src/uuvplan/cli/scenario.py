"""`uuvplan scenario`: write, check and render scenario files.

* ``uuvplan scenario init [--out scenario.toml] [--force]`` writes the default
  file (the paper's values, commented); refuses to overwrite without ``--force``.
* ``uuvplan scenario show [FILE] [--seed N] [--t SECONDS] [--out scenario.png]``
  builds the world and renders coast, current, stations and obstacles.
* ``uuvplan scenario check FILE`` validates a file, builds its world and
  prints a summary.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from uuvplan.cli import common
from uuvplan.errors import ScenarioError

if TYPE_CHECKING:
    from uuvplan.scenario import Scenario


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `scenario` parser and its `init`, `show` and `check` actions."""
    parser = sub.add_parser("scenario", help="write, check and render scenario files",
                            description="Write, check and render scenario files (TOML).")
    actions = parser.add_subparsers(dest="action", metavar="ACTION")

    p = actions.add_parser("init", help="write the default scenario file",
                           description="Write the default scenario (the paper's values, every "
                           "key commented) to a TOML file to edit; see docs/scenario.md.")
    p.add_argument("--out", default="scenario.toml", help="file to write (default: scenario.toml)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file (default: refuse)")
    p.set_defaults(func=_init)

    p = actions.add_parser("show", help="render the scenario's world to a PNG",
                           description="Build the scenario's world and draw coast, current, "
                           "stations with their drift bounds and obstacles at one mission time.")
    p.add_argument("file", nargs="?", help="scenario file (default: the embedded default)")
    p.add_argument("--seed", type=common.seed,
                   help="random seed of the world (default: the scenario's seed)")
    p.add_argument("--t", type=common.finite_float, default=0.0, metavar="SECONDS",
                   help="mission time to show [s] (default 0)")
    p.add_argument("--out", type=common.png_output, default=Path("scenario.png"), metavar="FILE.png",
                   help="PNG to write (default: scenario.png)")
    p.set_defaults(func=_show)

    p = actions.add_parser("check", help="validate a scenario file and print a summary",
                           description="Validate a scenario file, build its world (coast, "
                           "stations, current, obstacles, seabed) and print a summary.")
    p.add_argument("file", help="scenario file (TOML)")
    p.set_defaults(func=_check)

    parser.set_defaults(func=lambda args: (parser.print_help(), 2)[1])


def _load(path: str | None, seed: int | None = None) -> Scenario:
    from uuvplan.scenario import default_scenario, load_scenario

    scenario = default_scenario() if path is None else load_scenario(path)
    if seed is not None:
        scenario = scenario.replace(seed=seed)
    return scenario


def _init(args: argparse.Namespace) -> int:
    from uuvplan.jsonio import write_text
    from uuvplan.scenario import default_scenario_text

    out = Path(args.out)
    if out.is_dir():
        raise ScenarioError(f"--out {out}: is a directory; give a file name (e.g. {out / 'scenario.toml'})")
    if out.exists() and not args.force:
        raise ScenarioError(f"{out} exists; use --force to overwrite it")
    # whole or not at all (a temporary file renamed), its directory created, like every output
    write_text(out, default_scenario_text())
    print(f"wrote {out}")
    return 0


def _show(args: argparse.Namespace) -> int:
    from uuvplan.report.mapplot import render_scenario
    from uuvplan.scenario import build_world

    if not np.isfinite(args.t) or args.t < 0:
        raise ScenarioError(f"--t: must be a time >= 0 s, got {args.t}")
    out = Path(args.out)
    if out.is_dir():
        raise ScenarioError(f"--out {out}: is a directory; give a .png file name")
    scenario = _load(args.file, args.seed)
    if args.t > 1.5 * scenario.mission.time_budget:
        raise ScenarioError(f"--t: {args.t:g} s is beyond the simulated horizon "
                            f"(1.5 x mission.time_budget = {1.5 * scenario.mission.time_budget:g} s)")
    world = build_world(scenario)
    try:
        path = render_scenario(world, out, t=args.t)
    except OSError as exc:
        raise ScenarioError(f"--out {out}: cannot write ({exc.strerror or exc})") from None
    print(f"wrote {path}")
    return 0


def _check(args: argparse.Namespace) -> int:
    from uuvplan.scenario import build_world, scenario_summary
    from uuvplan.scenario.build import check_reachable

    scenario = _load(args.file)
    world = build_world(scenario)
    if not scenario.network.stations:  # explicit stations were checked as the file was read
        check_reachable(scenario, world.land, np.asarray(world.network.anchors))
    summary = scenario_summary(scenario, world)  # before "ok": a failure must not follow it
    print(f"{args.file}: ok")
    print(summary)
    return 0

"""``uuvplan fly``: fly a saved mission's waypoints with the 6-DOF REMUS 100 and its autopilot."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from uuvplan.cli import common


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``fly`` parser."""
    p = sub.add_parser(
        "fly",
        help="fly a saved mission.json with the 6-DOF REMUS 100 model and its autopilot (closed loop)",
        description="Rebuild the world of a saved mission from its trace, fly the mission's waypoints "
        "(the list the exports carry) with the 6-DOF REMUS 100 model, ILOS guidance and the heading, "
        "depth and speed autopilots through the true current and obstacles, and report per leg and in "
        "total: cross-track error, arrival against the plan, clearance to land, seabed and obstacles, "
        "fin and propeller saturation and propeller energy. Exit status 0 only when the vehicle "
        "reached the goal within the battery with no contact and no missed waypoint or station, 1 "
        "otherwise. Writes closed_loop.json, closed_loop.png and closed_loop.html (the viewer with both tracks).",
    )
    p.add_argument("result", type=Path, help="mission result JSON (uuvplan mission --out DIR writes DIR/mission.json)")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default: the directory of RESULT)")
    p.add_argument("--tolerance", type=common.finite_float, default=1.0,
                   help="waypoint thinning tolerance in metres, as `uuvplan export --tolerance` (default: 1)")
    p.add_argument("--capture-radius", type=common.finite_float, default=5.0,
                   help="acceptance circle of each waypoint in metres (default: 5)")
    p.add_argument("--lookahead", type=common.finite_float, default=12.0,
                   help="ILOS lookahead distance in metres (default: 12)")
    p.add_argument("--no-figure", action="store_true", help="skip closed_loop.png")
    p.add_argument("--no-html", action="store_true",
                   help="skip closed_loop.html (the mission viewer with the flown track beside the plan)")
    p.add_argument("--dpi", type=common.int_range(20, 1200), default=None,
                   help="resolution of the figure in dots per inch (default: 110)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Fly the mission, print the per-leg table and the verdict, write the files; 0 on success."""
    from uuvplan.closedloop import FlyOptions, fly_mission
    from uuvplan.mission.rebuild import world_of
    from uuvplan.mission.result import MissionResult

    options = FlyOptions(tolerance=args.tolerance, capture_radius=args.capture_radius,
                         lookahead=args.lookahead)
    result = MissionResult.load(args.result)
    out = common.output_dir(args.out if args.out is not None else args.result.parent)
    world = world_of(result)
    out.mkdir(parents=True, exist_ok=True)
    flown = fly_mission(result, options, world=world)
    print(flown.table())
    print()
    written = ["closed_loop.json"]
    (out / "closed_loop.json").write_text(json.dumps(flown.to_dict(), allow_nan=True) + "\n")
    if not args.no_figure:
        from uuvplan.report.closed_loop import plot_closed_loop

        kwargs = {} if args.dpi is None else {"dpi": args.dpi}
        plot_closed_loop(flown, out / "closed_loop.png", world, **kwargs)
        written.append("closed_loop.png")
    if not args.no_html:
        from uuvplan.report.viewer import write_mission_html

        write_mission_html(result, world, out / "closed_loop.html", flown=flown)
        written.append("closed_loop.html")
    print(flown.summary())
    print(f"wrote {len(written)} files to {out}/: {', '.join(written)}")
    return 0 if flown.success else 1

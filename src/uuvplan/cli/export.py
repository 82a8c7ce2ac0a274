"""`uuvplan export`: write a saved mission result in waypoint / GIS formats."""

from __future__ import annotations

import argparse
from pathlib import Path

from uuvplan.cli import common
from uuvplan.export.formats import EXPORT_FORMATS, export_many
from uuvplan.export.waypoints import DEFAULT_TOLERANCE
from uuvplan.mission.result import MissionResult


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `export` parser."""
    p = sub.add_parser(
        "export",
        help="export a mission result (waypoints for QGC/ArduSub, MOOS-IvP, GeoJSON, KML, CSV)",
        description="Write the executed path of a mission result (thinned to --tolerance) in "
        "one or more formats; see docs/export.md for the conventions (depth = -altitude).",
    )
    p.add_argument("result", type=Path, help="mission result JSON (uuvplan mission --out)")
    p.add_argument(
        "--format", "-f", dest="formats", required=True, metavar="FMT[,FMT...]",
        help=f"comma-separated formats: {', '.join(EXPORT_FORMATS)}",
    )
    p.add_argument(
        "--out", "-o", type=Path, default=None, metavar="FILE_OR_DIR",
        help="output file (one format) or directory (files named after RESULT); "
        "default: the directory of RESULT",
    )
    p.add_argument(
        "--tolerance", type=float, default=DEFAULT_TOLERANCE, metavar="M",
        help=f"waypoint thinning tolerance in metres, 0 keeps every sample (default {DEFAULT_TOLERANCE:g})",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load the result, export, print the files written."""
    formats = common.export_formats("--format", args.formats)  # bad names fail before any I/O
    result = MissionResult.load(args.result)
    out = args.out if args.out is not None else args.result.parent
    # The seabed comes back with the world the trace records (scenario + seed); a trace flown
    # over a seabed that cannot be rebuilt is an error: its depths would go out unchecked.
    from uuvplan.mission.rebuild import depth_limit_of

    depth_limit = depth_limit_of(result)
    for path in export_many(result, formats, out, stem=args.result.stem, tolerance=args.tolerance,
                            depth_limit=depth_limit):
        print(path)
    return 0

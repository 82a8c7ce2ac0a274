"""`uuvplan export`: write a saved mission result in waypoint / GIS formats."""

from __future__ import annotations

import argparse
from pathlib import Path

from uuvplan.cli import common
from uuvplan.errors import UuvplanError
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
    _check_suffix(formats, out)
    # The library's one code path: it rebuilds the seabed the trace records (scenario + seed),
    # and a trace flown over a seabed that cannot be rebuilt is an error.
    for path in export_many(result, formats, out, stem=args.result.stem, tolerance=args.tolerance):
        print(path)
    return 0


def _check_suffix(formats: list[str], out: Path) -> None:
    """One format into a file named like another format's (``-f kml -o route.csv``) is a slip:
    a KML a tool reads as CSV.  Names with a suffix no format uses (``.txt``, ``.json``) pass."""
    if len(formats) != 1 or not out.suffix:
        return
    try:
        if out.is_dir():
            return
    except OSError:  # a name too long, a loop of links: the writer says so in one line
        return
    mine = EXPORT_FORMATS[formats[0]]
    last = out.suffix.lower()
    if last == _last(mine.suffix):  # .csv for csv-local's .local.csv too: both are CSV
        return
    for other in EXPORT_FORMATS.values():
        if other.name != mine.name and last == _last(other.suffix):
            raise UuvplanError(
                f"--out {out}: ends in {last}, the suffix of the {other.name} format, but --format "
                f"is {mine.name}; name it {out.with_suffix(mine.suffix).name} or use --format {other.name}")


def _last(suffix: str) -> str:
    """The last dotted part of a format's suffix: ``.csv`` of ``.local.csv``."""
    return "." + suffix.rsplit(".", 1)[-1]

"""``uuvplan report``: rebuild a saved mission's report without re-flying it."""

from __future__ import annotations

import argparse
from pathlib import Path

from uuvplan.cli import common
from uuvplan.errors import ScenarioError


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``report`` parser."""
    p = sub.add_parser(
        "report",
        help="rebuild the figures, Table I, the exports and the viewer from a saved mission.json",
        description="Rebuild everything `uuvplan mission` writes from a saved mission result, "
        "without re-flying it: Table I (table1.csv/.md), the figures, the exports and the "
        "interactive viewer. The world (coast, current, obstacles) is rebuilt from the scenario "
        "and the result's seed and checked against the stations the result recorded.",
    )
    p.add_argument("result", type=Path, help="mission result JSON (uuvplan mission --out DIR writes DIR/mission.json)")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default: the directory of RESULT)")
    p.add_argument("--scenario", type=Path, default=None,
                   help="scenario TOML the mission was flown in (default: the one mission.json records; "
                        "the embedded default for traces older than schema 3)")
    p.add_argument("--currents", type=Path, default=None, metavar="FILE.nc",
                   help="the NetCDF currents the mission was flown with (uuvplan mission --currents); "
                        "they replace the current of the scenario (--scenario, else the one recorded)")
    p.add_argument("--export", default=None, metavar="FMT,...",
                   help="export formats, or 'none' (default: every format the result supports: "
                   "qgc-plan, qgc-wpl, geojson, kml, moos, csv; moos, csv-local without an anchor)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--dpi", type=common.int_range(20, 1200), default=None,
                   help="resolution of the PNG figures in dots per inch (default: 110; 200 for a paper)")
    p.add_argument("--no-html", action="store_true", help="skip the interactive viewer mission.html")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load the result and the scenario, rebuild the report, list the files written."""
    from uuvplan.mission.result import MissionResult
    from uuvplan.report.mission_report import rebuild_report

    formats = None
    if args.export is not None:
        names = [] if args.export.strip().lower() == "none" else args.export.split(",")
        formats = common.export_formats("--export", names) if names else []
    out = common.output_dir(args.out if args.out is not None else args.result.parent)
    result = MissionResult.load(args.result)
    if formats:  # a geo format of a result without an anchor fails before any figure is written
        from uuvplan.export.formats import get_format
        from uuvplan.export.trace import result_projection

        for name in formats:
            if get_format(name).geo:
                result_projection(result, name)
    scenario = None
    if args.scenario is not None or args.currents is not None:
        from uuvplan.scenario import default_scenario, load_scenario

        if args.scenario is not None:
            scenario = load_scenario(args.scenario)
        elif result.scenario is not None:  # --currents alone: the scenario the trace records, its current replaced
            from uuvplan.mission.rebuild import scenario_of

            scenario = scenario_of(result)
        else:  # a trace older than schema 3 records none
            scenario = default_scenario()
        if args.currents is not None:
            scenario = scenario.with_currents_file(args.currents)
    try:
        written = rebuild_report(result, out, scenario=scenario, figures=not args.no_figures,
                                 formats=formats, html=not args.no_html, dpi=args.dpi)
    except ScenarioError as exc:
        if scenario is not None or not any(w in str(exc) for w in ("not found", "no such file")):
            raise
        # the scenario the trace records names files (a chart, a NetCDF) that have moved
        raise ScenarioError(f"{exc} (the scenario {args.result} records); give the scenario file "
                            "with --scenario FILE (and --currents FILE.nc)") from None
    except OSError as exc:  # the report writers' own files: full disk, no permission
        from uuvplan.jsonio import output_error

        raise output_error(Path(exc.filename) if exc.filename else out, exc) from None
    print(result.summary())
    print(f"wrote {len(written)} files to {out}/: " + ", ".join(p.name for p in written))
    return 0

"""``uuvplan mission``: run a whole mission and write its report (the main job)."""

from __future__ import annotations

import argparse
import dataclasses
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from uuvplan.cli import common
from uuvplan.errors import UuvplanError
from uuvplan.registry import planner_names


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``mission`` parser."""
    p = sub.add_parser(
        "mission",
        help="run a whole mission (default: the paper's embedded scenario) and write the report",
        description="Plan and simulate a whole mission: global route (base layer), local paths "
        "(inner layer), execution in the changing world with re-planning. Prints Table I and "
        "writes mission.json, table1.csv/.md and the figures to --out.",
        epilog="exit status:\n"
        "  0    success: the goal reached with battery to spare, no collision, no flown limit "
        "violation\n"
        "  1    the mission ran but did not succeed; the summary line says why (e.g. GOAL "
        "REACHED WITH 3 LIMIT VIOLATIONS); the report is written all the same\n"
        "  2    bad input (an option, the scenario, an unwritable --out), told in one line\n"
        f"  {TIMEOUT_EXIT}  stopped by --timeout; the partial trace is in OUT/mission.json\n"
        "  130  interrupted (Ctrl-C)",
    )
    add_planner_options(p)
    add_loop_options(p)
    p.add_argument("--seed", type=common.seed, default=None, help="random seed (default: the scenario's seed)")
    p.add_argument("--out", type=Path, default=Path("mission_out"), help="output directory (default: mission_out)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--dpi", type=common.int_range(20, 1200), default=None,
                   help="resolution of the PNG figures in dots per inch (default: 110; 200 for a paper)")
    p.add_argument("--export", default="", metavar="FMT,...",
                   help="also export the mission: qgc-plan, qgc-wpl, geojson, kml, moos, csv")
    p.add_argument("--html", action="store_true", help="write the interactive viewer mission.html")
    p.add_argument("--quiet", action="store_true",
                   help="no progress (a bar on a terminal, else a line per leg on stderr)")
    p.add_argument("--timeout", type=timeout_seconds, default=None, metavar="SECONDS",
                   help="wall-clock budget (inf: none): stop between legs once it is spent (exit status "
                   f"{TIMEOUT_EXIT}, the partial trace in OUT/mission.json)")
    p.set_defaults(func=run)


#: Exit status of a mission stopped by ``--timeout`` (that of coreutils' ``timeout``).
TIMEOUT_EXIT = 124


def timeout_seconds(text: str) -> float | None:
    """An ``argparse`` type for ``--timeout`` [s] (``mission`` and ``experiment``): ``inf``
    means no budget (None); a finite budget above
    :data:`~uuvplan.experiments.alarm.MAX_TIMEOUT` (about 31.7 years) is capped to it,
    since the system's timers overflow beyond; NaN is refused.  Zero and negative numbers
    pass, for the command's own one-line error."""
    from uuvplan.experiments.alarm import MAX_TIMEOUT

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a number of seconds") from None
    if value != value:
        raise argparse.ArgumentTypeError("must be a number of seconds > 0 (inf: no budget), got nan")
    if value == float("inf"):
        return None
    return min(value, MAX_TIMEOUT)


class _Deadline(BaseException):  # a stop, not an error: no ``except Exception`` swallows it
    """The ``--timeout`` budget is spent (``between_legs``: raised after a leg ended)."""

    def __init__(self, between_legs: bool) -> None:
        super().__init__()
        self.between_legs = between_legs


def add_planner_options(p: argparse.ArgumentParser) -> None:
    """Options shared by ``mission`` and ``experiment``: scenario and planners."""
    p.add_argument("--scenario", type=Path, default=None, help="scenario TOML file, or a shipped scenario name (strong-current, whitsunday-shelf); default: the embedded paper defaults")
    p.add_argument("--currents", type=Path, default=None, metavar="FILE.nc",
                   help="CF NetCDF ocean-model currents instead of the scenario's analytic field")
    p.add_argument("--global", dest="global_method", choices=planner_names("route"), default=None,
                   help="base-layer route planner (default: the scenario's, else de)")
    p.add_argument("--local", dest="local_method", choices=planner_names("path"), default=None,
                   help="inner-layer path planner (default: the scenario's, else de)")
    p.add_argument("--estimate", dest="leg_time_estimate", choices=("distance", "land", "current", "flyable"),
                   default=None, help="leg-time estimate of the base layer (default: flyable)")
    p.add_argument("--concurrent", action="store_true",
                   help="run the base layer in a worker thread while a leg executes")
    p.add_argument("--charge-compute-time", action="store_true",
                   help="charge blocking planning time to the battery time T_M")
    p.add_argument("--exact-reference", action="store_true",
                   help="solve each global route problem exactly too and report the DE gap")


def _number(lo: float, lo_open: bool, inf: bool, hi: float = math.inf, integer: bool = False) -> Any:
    """An ``argparse`` type: a number above ``lo`` (``lo_open``: strictly), at most ``hi``;
    ``inf`` only when ``inf`` is true ("never" for the intervals that allow it)."""
    op = ">" if lo_open else ">="

    def parse(text: str) -> float:
        try:
            value: float = int(text) if integer else float(text)
        except ValueError:
            kind = "an integer" if integer else "a number"
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is not {kind}") from None
        if math.isnan(value) or (math.isinf(value) and not inf and value > 0):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text[:40]}")
        if not (value > lo if lo_open else value >= lo) or value > hi:
            upper = f" and <= {hi:g}" if math.isfinite(hi) else ""
            raise argparse.ArgumentTypeError(f"must be {op} {lo:g}{upper}, got {text[:40]}")
        return value

    return parse


_SECONDS = _number(0.0, lo_open=True, inf=False)
_SECONDS_OR_NEVER = _number(0.0, lo_open=True, inf=True)
_AT_LEAST_ZERO = _number(0.0, lo_open=False, inf=False)

#: The mission loop's settings as options: (MissionOptions field, metavar, type, help).
#: Every one defaults to MissionOptions' value (stated in --help); docs/mission.md says
#: what each changes.
LOOP_OPTIONS: tuple[tuple[str, str, Any, str], ...] = (
    ("check_interval", "S", _SECONDS, "mission time between two looks at the sensed environment during a leg [s]"),
    ("sonar_interval", "S", _SECONDS_OR_NEVER,
     "sonar scans between two checks, every S seconds; inf: no scans, the paper's checks-only loop"),
    ("retry_after", "S", _SECONDS_OR_NEVER,
     "a station left for want of a flyable path may be planned again S seconds later; inf: never"),
    ("goal_wait", "S", _SECONDS_OR_NEVER,
     "hold station this long and plan again when no plan to the goal keeps within the limits; inf: never wait"),
    ("reserve", "S", _AT_LEAST_ZERO, "time kept in hand when planning routes [s] (default: the scenario's mission.reserve)"),
    ("capture_radius", "M", _number(0.0, lo_open=True, inf=False),
     "a station counts as visited within this distance [m] (default: the scenario's mission.capture_radius)"),
    ("obstacle_horizon", "S", _SECONDS, "a predicted obstacle contact sooner than this refines the path [s]"),
    ("goal_zone", "M", _AT_LEAST_ZERO, "radius around the target in which predicted contacts refine nothing [m]"),
    ("late_tolerance", "F", _AT_LEAST_ZERO, "a leg is late (re-plan) when T_p > (1 + F) T_ij; the paper: 0"),
    ("current_change_threshold", "F", _AT_LEAST_ZERO,
     "relative change of the predicted remaining leg time that refines the path"),
    ("drift_threshold", "F", _AT_LEAST_ZERO,
     "relative change of the remaining route time by station drift that re-plans the route"),
    ("spare_time_fraction", "F", _AT_LEAST_ZERO,
     "re-plan when the route leaves more than this fraction of the remaining battery unused"),
    ("max_refinements_per_leg", "N", _number(0, lo_open=False, inf=False, integer=True),
     "upper bound on local refinements in one leg"),
    ("target_move_fraction", "F", _AT_LEAST_ZERO,
     "a drifting target refines the path once it moved by more than this fraction of the path left"),
    ("approach_distance", "M", _AT_LEAST_ZERO,
     "a final approach to a drifted station shorter than this flies the straight segment [m]"),
    ("home_check_factor", "F", _number(0.0, lo_open=True, inf=False),
     "plan the way home after every station once the battery left is within F times its estimate"),
    ("leg_time_quantile", "Q", _number(0.0, lo_open=False, inf=False, hi=1.0),
     "quantile of the observed actual/estimated leg-time ratios that corrects the leg-time model"),
    ("exact_max_stations", "N", _number(1, lo_open=False, inf=False, integer=True),
     "--exact-reference solves route problems with at most N open stations"),
    ("exact_time_limit", "S", _SECONDS, "time limit of each --exact-reference solve [s]"),
)


def add_loop_options(p: argparse.ArgumentParser) -> None:
    """The mission loop's settings (:data:`LOOP_OPTIONS`, ``--no-learn-leg-times``)."""
    from uuvplan.mission import MissionOptions

    defaults = {f.name: f.default for f in dataclasses.fields(MissionOptions)}
    g = p.add_argument_group("mission loop", "how the loop watches the world, re-plans and waits "
                             "(uuvplan.mission.MissionOptions; docs/mission.md)")
    for name, metavar, kind, text in LOOP_OPTIONS:
        default = defaults[name]
        if "default" not in text:
            text = f"{text} (default: {default:g})"
        g.add_argument("--" + name.replace("_", "-"), dest=name, type=kind, default=None, metavar=metavar,
                       help=text.replace("%", "%%"))
    g.add_argument("--no-learn-leg-times", dest="learn_leg_times", action="store_false", default=None,
                   help="do not correct the leg-time model by the leg times observed so far")


def load_scenario_and_options(args: argparse.Namespace):
    """Scenario and MissionOptions from the shared options (library calls only)."""
    from uuvplan.mission import options_from_scenario
    from uuvplan.scenario import default_scenario, load_scenario

    scenario = default_scenario() if args.scenario is None else load_scenario(args.scenario)
    if getattr(args, "currents", None) is not None:
        scenario = scenario.with_currents_file(args.currents)
    overrides = {
        "global_method": args.global_method,
        "local_method": args.local_method,
        "leg_time_estimate": args.leg_time_estimate,
    }
    if args.concurrent:
        overrides["concurrent"] = True
    if args.charge_compute_time:
        overrides["charge_compute_time"] = True
    if args.exact_reference:
        overrides["exact_reference"] = True
    for name in [o[0] for o in LOOP_OPTIONS] + ["learn_leg_times"]:
        if getattr(args, name, None) is not None:  # `experiment` has none of them
            overrides[name] = getattr(args, name)
    _check_planner_tables(scenario, args)
    options = options_from_scenario(scenario, **{k: v for k, v in overrides.items() if v is not None})
    return scenario, options


def _check_planner_tables(scenario: Any, args: argparse.Namespace) -> None:
    """The scenario's planner tables, read by the planners ``--global`` / ``--local`` chose: a key
    written for the file's own planner is an error saying which option replaced it (before the
    mission starts, not as it builds its layers)."""
    from uuvplan.registry import parse_params

    p = scenario.planner
    for layer, option, method, table, where in (
        ("route", "--global", args.global_method, p.global_params, "planner.global_params"),
        ("path", "--local", args.local_method, p.local_params, "planner.local_params"),
    ):
        if method is None:
            continue
        try:
            parse_params(layer, method, dict(table), where)
        except UuvplanError as exc:
            raise UuvplanError(f"{exc}; {option} {method} replaced the scenario's planner: drop the key "
                               f"from [{where}] or the option") from None


def _check_export_anchor(scenario: Any, formats: list[str]) -> None:
    """Geo-referenced exports need the area's anchor: open sea and a chart image bring none, so
    without ``coast.anchor_lon/lat`` say so before the flight, not after it."""
    from uuvplan.export.formats import get_format
    from uuvplan.scenario import CHART_SUFFIXES, OPEN_SEA

    geo = [f for f in formats if get_format(f).geo]
    c = scenario.coast
    if geo and c.anchor_lon is None and (c.source == OPEN_SEA or c.source.lower().endswith(CHART_SUFFIXES)):
        raise UuvplanError(
            f"--export {geo[0]}: the scenario has no geographic anchor (coast.source {c.source!r} brings "
            "none); set coast.anchor_lon and coast.anchor_lat, or export moos or csv-local")


def run(args: argparse.Namespace) -> int:
    """Run the mission, print Table I and a summary, write the report files."""
    from uuvplan.mission import Mission
    from uuvplan.report.mission_report import write_mission_report
    from uuvplan.report.table1 import table1_console

    formats = [f.strip() for f in args.export.split(",") if f.strip()]
    if formats:
        common.export_formats("--export", formats)  # unknown names fail before the mission runs
    common.output_dir(args.out)
    scenario, options = load_scenario_and_options(args)
    _check_export_anchor(scenario, formats)
    from uuvplan.jsonio import output_error, prepare_parent

    prepare_parent(args.out / "mission.json")  # an --out that cannot be made fails before the flight
    bar = _progress_bar(options, scenario, disabled=args.quiet)
    progress: Callable[[Any], None] | None = bar.update if bar else None
    if bar is None and not args.quiet:  # not a terminal (batch log, CI): a line per leg
        from uuvplan.report.progress import mission_progress_lines

        progress = mission_progress_lines()
    if args.timeout is not None and not args.timeout > 0:
        from uuvplan.errors import UuvplanError

        raise UuvplanError(f"--timeout {args.timeout:g}: give a number of seconds > 0")
    deadline = None if args.timeout is None else time.monotonic() + args.timeout
    mission = Mission(scenario, args.seed, options=options, progress=_watch_deadline(progress, deadline))
    standby = None
    if not args.no_figures:
        from uuvplan.report.figure_standby import standby as figure_standby

        # forked now, while no other thread runs: the figure code is imported during the flight
        standby = figure_standby(mission.world)
    flown = False
    try:
        with _hard_stop(args.timeout):
            result = mission.run()
        flown = True
    except _Deadline:
        return _timed_out(args, mission, between_legs=True)
    except _HardDeadline:
        return _timed_out(args, mission, between_legs=False)
    finally:
        if bar:
            bar.close()
        if standby is not None and not flown:  # stopped, failed: no figures to wait for
            standby.cancel()
    try:
        # one call: the standby children (or the figure worker) draw while the rest is written
        written = write_mission_report(
            result, mission.world, args.out, figures=not args.no_figures, limits=mission.vehicle.limits,
            dpi=args.dpi, formats=formats, html=args.html, depth_limit=mission.world.depth_limit,
            standby=standby,
        )
    except OSError as exc:  # a full disk or a vanished directory, after the flight
        raise output_error(Path(exc.filename) if exc.filename else args.out, exc) from None
    print(table1_console(result))
    print()
    print(result.summary())
    print(f"wrote {len(written)} files to {args.out}/: " + ", ".join(p.name for p in written))
    return 0 if result.success else 1


def _watch_deadline(
    progress: Callable[[Any], None] | None, deadline: float | None
) -> Callable[[Any], None] | None:
    """The progress callback, which also stops the mission once ``deadline`` has passed.

    ``Mission`` calls it once a leg has ended, so the stop falls between legs and the trace
    so far is consistent; ``Mission.run`` still closes its planning thread on the way out.
    """
    if deadline is None:
        return progress

    def call(p: Any) -> None:
        if progress is not None:
            progress(p)
        if time.monotonic() >= deadline and not p.done:
            raise _Deadline(between_legs=True)

    return call


@contextmanager
def _hard_stop(timeout: float | None) -> Iterator[None]:
    """Backstop for a single leg (or the first plan) that never ends: ``SIGALRM`` a grace
    period after the budget (10 %, at least 5 s) stops the mission wherever it is."""
    if timeout is None or not hasattr(signal, "setitimer") or threading.current_thread() is not threading.main_thread():
        yield
        return

    from uuvplan.experiments.runner import sigalrm_after

    with sigalrm_after(timeout + max(5.0, 0.1 * timeout), _HardDeadline):
        yield


class _HardDeadline(BaseException):  # a stop raised by the backstop alarm, not an error
    """The backstop alarm: the budget and its grace are spent inside a leg."""


def _timed_out(args: argparse.Namespace, mission: Any, between_legs: bool) -> int:
    """Say that ``--timeout`` stopped the mission (one line), keep the trace if consistent."""
    legs = len(mission.legs)
    where = f"after {legs} leg{'s' if legs != 1 else ''}" if between_legs else f"during leg {legs + 1} (it ran past the grace period)"
    saved = ""
    try:
        # Mid-leg (the backstop), the trace holds what was flown before the stop: the
        # samples are recorded as they are flown, so it is still a consistent trace.
        result = mission.result()
        result = dataclasses.replace(
            result, message=f"stopped by --timeout {args.timeout:g} s {where}", success=False
        )
    except Exception as exc:  # a state torn mid-update: say so rather than write it
        saved = f"; no trace written (the stopped state is incomplete: {type(exc).__name__})"
    else:
        path = args.out / "mission.json"
        try:
            result.save(path)
            saved = f"; the partial trace is in {path}"
        except OSError as exc:
            saved = f"; the partial trace could not be written to {path} ({exc.strerror})"
    print(f"error: --timeout {args.timeout:g} s: the mission was stopped {where}, "
          f"before it ended{saved}", file=sys.stderr)  # fmt: skip
    return TIMEOUT_EXIT


class _Bar:
    """tqdm bar over mission time (seconds of battery used)."""

    def __init__(self, total: float) -> None:
        from tqdm import tqdm

        self._bar = tqdm(total=round(total), unit="s", desc="mission", file=sys.stderr,
                         bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s [{elapsed}] {postfix}")
        self._last = 0
        from uuvplan.report.progress import VehiclePlace

        self._place = VehiclePlace()

    def update(self, p) -> None:
        used = round(p.budget - p.remaining_time)
        self._bar.update(max(0, min(used, self._bar.total) - self._last))
        self._last = max(self._last, min(used, self._bar.total))
        self._bar.set_postfix_str(f"legs {p.legs_done}, stations {p.visited}, {self._place.update(p)}")

    def close(self) -> None:
        self._bar.close()


def _progress_bar(options, scenario, disabled: bool) -> _Bar | None:
    if disabled or not sys.stderr.isatty():
        return None
    from uuvplan.mission.vehicle import scenario_budget

    return _Bar(scenario_budget(scenario))

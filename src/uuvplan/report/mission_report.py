"""Write a mission's report: the trace, Table I and the figures (paper Fig. 8-11).

:func:`write_mission_report` is what ``uuvplan mission`` writes after flying;
:func:`rebuild_report` writes everything again from a saved ``mission.json``
without re-flying it (``uuvplan report``): the world is rebuilt from the
scenario and the trace's seed (the mission's world depends on nothing else)
and checked against the stations the trace recorded.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.errors import ScenarioError
from uuvplan.mission.result import MissionResult
from uuvplan.report.table1 import write_table1

log = logging.getLogger(__name__)

#: Figure file names, in the order they are written.
FIGURES = ("fig9_mission_map.png", "fig10_kinematics.png", "fig11_convergence.png", "fig8_leg_current.png")


def write_mission_report(
    result: MissionResult,
    world: Any,
    out_dir: str | Path,
    *,
    figures: bool = True,
    limits: Any = None,
    save_trace: bool = True,
    dpi: int | None = None,
    formats: Sequence[str] = (),
    html: bool = False,
    depth_limit: Any = None,
    standby: Any = None,
) -> list[Path]:
    """Write ``mission.json``, ``table1.csv``, ``table1.md``, the figures, the exports and the
    viewer to ``out_dir``.

    The two map figures are drawn in a forked child process where that is safe and
    a second CPU is there (:mod:`uuvplan.report.figure_worker`), while this process
    writes the rest; the files are the same either way.  With ``standby`` (children
    forked before the flight, :mod:`uuvplan.report.figure_standby`) they draw all four
    figures instead.

    Parameters
    ----------
    result : MissionResult
        The mission trace.
    world : World
        The world the mission ran in (coast, current, obstacles for the maps).
    out_dir : path
        Output directory (created).
    figures : bool
        Also draw the PNG figures.
    limits : VehicleLimits, optional
        Kinematic limits drawn in Fig. 10.
    save_trace : bool
        Also write ``mission.json`` (False when rebuilding from it).
    dpi : int, optional
        Resolution of the figures [dots per inch] (default
        :data:`~uuvplan.report.figure_basics.DEFAULT_DPI`; 200 for a paper).
    formats : sequence of str
        Export formats (:func:`uuvplan.export.formats.export_many`; default none).
    html : bool
        Also write the interactive viewer ``mission.html``.
    depth_limit : optional
        The seabed the exports keep to (``world.depth_limit``; see ``export_many``).
    standby : Standby, optional
        Figure children started before the flight in this ``world``
        (:func:`uuvplan.report.figure_standby.standby`): they draw the figures, or are
        cancelled when ``figures`` is False.

    Returns
    -------
    list of Path
        The files written: the trace, Table I, the figures, the exports, the viewer.
    """
    from uuvplan.report.figure_basics import DEFAULT_DPI, check_dpi

    try:
        dpi = check_dpi(DEFAULT_DPI if dpi is None else dpi)  # a bad dpi fails before anything is written
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
    except BaseException:
        if standby is not None:
            standby.cancel()
        raise
    if standby is not None:
        if figures:
            return _report_with_standby(standby, result, world, out, limits, dpi, save_trace, formats, html,
                                        depth_limit)
        standby.cancel()
    jobs = figure_jobs(result, world, out, limits, dpi) if figures else {}
    from uuvplan.report import figure_worker

    # the maps (most of the figures' time) go to the worker, which starts first
    aside = [name for name in (FIGURES[0], FIGURES[3]) if name in jobs]
    if aside and figure_worker.worker_possible():
        from uuvplan.report import figures as fig

        fig.prepare_maps(result, world)  # inherited by the worker, not built in it
    worker = figure_worker.start([jobs[name] for name in aside])
    try:
        written = _trace_and_table1(result, out, save_trace)
        drawn = {name: job() for name, job in jobs.items() if worker is None or name not in aside}
        after = _exports_and_viewer(result, world, out, formats, html, depth_limit)
        if worker is not None:
            drawn.update(zip(aside, worker.wait(), strict=True))
    except BaseException:
        if worker is not None:
            worker.stop()
        raise
    written += [drawn[name] for name in FIGURES if name in drawn]
    log.info("report written to %s", out)
    return written + after


def _report_with_standby(standby: Any, result: MissionResult, world: Any, out: Path, limits: Any, dpi: int,
                         save_trace: bool, formats: Sequence[str], html: bool, depth_limit: Any) -> list[Path]:
    """:func:`write_mission_report` with the figures drawn by the standby children, while
    this process writes the trace, Table I, the exports and the viewer."""
    try:
        standby.draw(result, out, limits, dpi)
        written = _trace_and_table1(result, out, save_trace)
        after = _exports_and_viewer(result, world, out, formats, html, depth_limit)
        drawn = standby.collect(lambda: figure_jobs(result, world, out, limits, dpi))
    except BaseException:
        standby.cancel()
        raise
    log.info("report written to %s", out)
    return written + [drawn[name] for name in FIGURES] + after


def _trace_and_table1(result: MissionResult, out: Path, save_trace: bool) -> list[Path]:
    """``mission.json`` (when ``save_trace``) and Table I's two files, written to ``out``."""
    written: list[Path] = []
    if save_trace:
        mission_json = out / "mission.json"
        result.save(mission_json)
        written.append(mission_json)
    return written + write_table1(result, out)


def _exports_and_viewer(result: MissionResult, world: Any, out: Path, formats: Sequence[str], html: bool,
                        depth_limit: Any) -> list[Path]:
    """The export files and the viewer, in that order."""
    after: list[Path] = []
    if formats:
        from uuvplan.export.formats import export_many

        after += export_many(result, list(formats), out, depth_limit=depth_limit)
    if html:
        from uuvplan.report.viewer import write_mission_html

        after.append(write_mission_html(result, world, out / "mission.html"))
    return after


def figure_jobs(result: MissionResult, world: Any, out: Path, limits: Any, dpi: int) -> dict[str, Any]:
    """File name -> a call that draws it (in :data:`FIGURES` order)."""
    from uuvplan.report import figures as fig  # matplotlib: imported before a worker forks

    return {
        FIGURES[0]: lambda: fig.plot_mission_map(result, world, out / FIGURES[0], dpi=dpi),
        FIGURES[1]: lambda: fig.plot_kinematics(result, limits, out / FIGURES[1], dpi=dpi),
        FIGURES[2]: lambda: fig.plot_convergence(result, out / FIGURES[2], dpi=dpi),
        FIGURES[3]: lambda: fig.plot_leg_in_current(result, world, out / FIGURES[3], dpi=dpi),
    }


def default_export_formats(result: MissionResult) -> list[str]:
    """Every export format the result supports: the geo-referenced ones need its anchor."""
    from uuvplan.export.formats import EXPORT_FORMATS

    if result.anchor:
        return [name for name in EXPORT_FORMATS if name != "csv-local"]
    return [name for name, spec in EXPORT_FORMATS.items() if not spec.geo]


def rebuild_world(result: MissionResult, scenario: Any = None) -> tuple[Any, Any]:
    """The world a saved mission flew in, and the vehicle's kinematic limits.

    Parameters
    ----------
    result : MissionResult
        The saved trace (its ``seed`` and ``scenario_name`` are used).
    scenario : Scenario, optional
        The scenario it was flown in (default: the one the trace records, else the
        embedded default scenario).

    Returns
    -------
    (World, VehicleLimits)

    Raises
    ------
    ScenarioError
        The trace records no seed, names another scenario, or the rebuilt
        world's stations are not the ones the trace recorded.
    """
    from uuvplan.mission.rebuild import root_seed, scenario_of
    from uuvplan.mission.vehicle import mission_setup
    from uuvplan.scenario import default_scenario

    if scenario is None:
        # The trace records its scenario (schema 3); older traces: the embedded default.
        scenario = scenario_of(result) if result.scenario is not None else default_scenario()
    root = root_seed(result)
    if root is None:
        raise ScenarioError(
            "the mission result records no seed (flown from a SeedSequence by an older version), so its world "
            "cannot be rebuilt; use --no-figures (the viewer then draws the trace alone)"
        )
    if result.scenario_name != scenario.name:
        raise ScenarioError(
            f"the mission was flown in scenario '{result.scenario_name}', not '{scenario.name}'; "
            "give its file with --scenario FILE"
        )
    setup = mission_setup(scenario, root)  # the same world as from the integer seed itself
    recorded = np.asarray((result.stations or {}).get("anchors", []), dtype=float)
    rebuilt = np.asarray(setup.world.snapshot(0.0).anchors, dtype=float)
    # the whole world (current, obstacles, drift) comes from the same seed stream, so the
    # stations are a fingerprint of it
    if recorded.shape != rebuilt.shape or not np.allclose(recorded, rebuilt, rtol=0.0, atol=1e-6):
        raise ScenarioError(
            f"scenario '{scenario.name}' with seed {result.seed if result.seed is not None else result.seed_sequence} does not rebuild this mission's "
            "stations; give the scenario file it was flown in with --scenario "
            "(and --currents FILE.nc if it used one)"
        )
    from uuvplan.mission.rebuild import check_against_world

    check_against_world(result, setup.world)  # land crossed unrecorded: not the trajectory flown
    return setup.world, setup.vehicle.limits


def rebuild_report(
    result: MissionResult,
    out_dir: str | Path,
    *,
    scenario: Any = None,
    figures: bool = True,
    formats: Sequence[str] | None = None,
    html: bool = True,
    dpi: int | None = None,
) -> list[Path]:
    """Write Table I, the figures, the exports and the viewer of a saved mission.

    Parameters
    ----------
    result : MissionResult
        The saved trace (``MissionResult.load("mission.json")``).
    out_dir : path
        Output directory (created); ``mission.json`` itself is not rewritten.
    scenario : Scenario, optional
        The scenario the mission was flown in (default: the embedded default).
    figures : bool
        Draw the PNG figures (they need the rebuilt world).
    formats : sequence of str, optional
        Export formats (default: :func:`default_export_formats`; empty: none).
    html : bool
        Write the interactive viewer ``mission.html``.
    dpi : int, optional
        Resolution of the figures [dots per inch] (default as
        :func:`write_mission_report`; 200 for a paper).

    Returns
    -------
    list of Path
        The files written.
    """
    from uuvplan.export.formats import parse_formats
    from uuvplan.report.figure_basics import check_dpi

    if dpi is not None:
        check_dpi(dpi)  # fails before anything is written
    fmts = default_export_formats(result) if formats is None else list(formats)
    if fmts:
        parse_formats(fmts)  # unknown names fail before anything is written
    world = limits = None
    if figures or (html and result.seed is not None):
        world, limits = rebuild_world(result, scenario)
    depth_limit = None
    if fmts:
        if world is not None:
            depth_limit = world.depth_limit
        else:
            from uuvplan.mission.rebuild import depth_limit_of

            depth_limit = depth_limit_of(result)  # the seabed of the recorded world (None: none)
    return write_mission_report(result, world, Path(out_dir), figures=figures, limits=limits, save_trace=False,
                                dpi=dpi, formats=fmts, html=html, depth_limit=depth_limit)

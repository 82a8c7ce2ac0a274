"""Export registry: one entry point for every mission export format.

``export_mission(result, fmt, path)`` thins the executed trajectory
(:func:`uuvplan.export.waypoints.mission_waypoints`) and writes it with the
format's writer.  Geo-referenced formats (everything but ``moos`` and
``csv-local``) need the result's ``anchor`` and raise
:class:`~uuvplan.export.trace.MissingAnchorError` without it; ``moos`` is in
the local frame by nature and ``csv-local`` exists for anchor-less results.
Every export, from Python or the CLI, goes through :func:`export_many`, which keeps
the depths to the seabed the trace records (rebuilt from its scenario and seed):
an export that cannot is an error, not a log line.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uuvplan.errors import ScenarioError
from uuvplan.export import geojson, kml, mavlink, moos, tabular
from uuvplan.export.trace import result_projection
from uuvplan.export.waypoints import DEFAULT_TOLERANCE, Waypoints, mission_waypoints
from uuvplan.jsonio import OutputError, output_error, prepare_parent
from uuvplan.mission.result import MissionResult

log = logging.getLogger(__name__)

# A writer writes the file it is given and returns the extra files it wrote next to it
# (a sidecar), or None.
Writer = Callable[[MissionResult, Waypoints, Path], "list[Path] | None"]


@dataclass(frozen=True)
class ExportFormat:
    """A registered export format: ``name``, file ``suffix``, ``writer``, ``geo`` (needs anchor)."""

    name: str
    suffix: str
    writer: Writer
    geo: bool
    description: str


EXPORT_FORMATS: dict[str, ExportFormat] = {
    f.name: f
    for f in (
        ExportFormat("qgc-plan", ".plan", mavlink.write_qgc_plan, True,
                     "QGroundControl .plan JSON (MAVLink NAV_WAYPOINT, depth = -altitude)"),
        ExportFormat("qgc-wpl", ".waypoints", mavlink.write_qgc_wpl, True,
                     "QGC WPL 110 text waypoint file (Mission Planner / pymavlink)"),
        ExportFormat("geojson", ".geojson", geojson.write_geojson, True,
                     "GeoJSON routes, trajectory and stations"),
        ExportFormat("kml", ".kml", kml.write_kml, True, "KML for Google Earth style viewers"),
        ExportFormat("moos", ".bhv", moos.write_moos, False,
                     "MOOS-IvP BHV_Waypoint block, local frame"),
        ExportFormat("csv", ".csv", tabular.write_csv, True, "CSV t,x,y,z,lon,lat,depth"),
        ExportFormat("csv-local", ".local.csv", tabular.write_csv_local, False,
                     "CSV t,x,y,z (local frame only)"),
    )
}


def get_format(fmt: str) -> ExportFormat:
    """Look up a format by name; unknown names raise a one-line ScenarioError."""
    try:
        return EXPORT_FORMATS[fmt.strip().lower()]
    except KeyError:
        raise ScenarioError(
            f"unknown export format '{fmt}' (valid: {', '.join(EXPORT_FORMATS)})"
        ) from None


def parse_formats(spec: str | Iterable[str]) -> list[ExportFormat]:
    """Parse ``"kml,csv"`` (or a list of names) into formats, duplicates dropped."""
    names = spec.split(",") if isinstance(spec, str) else list(spec)
    out: list[ExportFormat] = []
    for name in names:
        if not name.strip():
            continue
        f = get_format(name)
        if f not in out:
            out.append(f)
    if not out:
        raise ScenarioError(f"no export format given (valid: {', '.join(EXPORT_FORMATS)})")
    return out


def warn_synthetic_depths(wp: Waypoints) -> None:
    """Say, in one log line, that the exported depths come from no seabed.

    Only when the waypoints carry no depth limit (the scenario has no
    bathymetry): station depths are then drawn in the area's depth range, so the
    waypoints may lie deeper than the real water (tens of metres in a coastal
    passage).  A vehicle must not fly them as they are.
    """
    if len(wp) and wp.synthetic_depths:
        log.warning(
            "export: depths are synthetic (%.0f-%.0f m; the scenario has no bathymetry): "
            "check them against a chart before a vehicle flies them",
            float(wp.xyz[:, 2].min()), float(wp.xyz[:, 2].max()),
        )


def warn_unsuccessful(result: MissionResult) -> None:
    """Say, in one log line, that the exported path is not that of a successful mission.

    The waypoints are the path as flown (:mod:`uuvplan.export.waypoints`): of a mission
    that collided, broke a limit, ran out of battery or was stopped, they carry that
    fault with them, and nothing in a ``.plan`` or ``.kml`` file says so.
    """
    if not result.success:
        log.warning(
            "export: the mission did not succeed (%s): the waypoints are the path as flown, "
            "faults included; do not give them to a vehicle as a plan", result.verdict,
        )


def export_mission(
    result: MissionResult,
    fmt: str,
    path: str | Path,
    *,
    tolerance: float = DEFAULT_TOLERANCE,
    waypoints: Waypoints | None = None,
    depth_limit: Any = None,
) -> Path:
    """Write ``result`` in format ``fmt`` to the file ``path``.

    Parameters
    ----------
    result : MissionResult
        Mission trace (its ``anchor`` geo-references every format but ``moos``
        and ``csv-local``).
    fmt : str
        A name of :data:`EXPORT_FORMATS`.
    path : str or Path
        Output file (parent directories are created).
    tolerance : float
        Thinning tolerance of the executed trajectory [m] (0: keep every sample).
    waypoints : Waypoints, optional
        Precomputed waypoints (skips the thinning); of a mission flown over a seabed they
        must carry its depth limit (an error otherwise).
    depth_limit : DepthLimit, optional
        The world's seabed less the clearance (``world.depth_limit``): the
        waypoints respect it (:func:`~uuvplan.export.waypoints.mission_waypoints`).
        None: the seabed the trace records, rebuilt (:func:`seabed_of`; one that cannot
        be rebuilt is an error); a trace without bathymetry has synthetic depths (a
        one-line warning).

    Returns
    -------
    Path
        The file written (``qgc-wpl`` also writes its ``.labels.csv`` sidecar
        next to it; :func:`export_many` lists it).
    """
    return export_many(result, [get_format(fmt).name], path, tolerance=tolerance, depth_limit=depth_limit,
                       waypoints=waypoints, single_file=True)[0]


def seabed_of(result: MissionResult, depth_limit: Any = None) -> Any:
    """The depth limit an export of ``result`` keeps to: ``depth_limit`` when given, else the
    seabed the trace records, rebuilt with the world (:func:`uuvplan.mission.rebuild.depth_limit_of`);
    None only when the mission had no bathymetry.

    Raises
    ------
    DataFormatError
        When the trace records a seabed that cannot be rebuilt: its depths would go out unchecked.
    """
    if depth_limit is not None or result.bathymetry is None:
        return depth_limit
    from uuvplan.mission.rebuild import depth_limit_of

    return depth_limit_of(result)


def _check_waypoints(result: MissionResult, wp: Waypoints) -> None:
    """Precomputed waypoints of a mission flown over a seabed must have been thinned against it."""
    if result.bathymetry is not None and wp.depth_limit is None:
        raise ScenarioError("waypoints: the mission was flown over a seabed but these waypoints were thinned "
                            "without its depth limit; pass depth_limit (or no waypoints) to the export")


def _export(result: MissionResult, fmt: str, path: str | Path, wp: Waypoints) -> list[Path]:
    """Write one format; the file asked for first, then any sidecar the writer added."""
    spec = get_format(fmt)
    out = Path(path)
    if _is_dir(out):
        raise OutputError(f"{out}: is a directory; give a file name for the {spec.name} export")
    prepare_parent(out)
    try:
        extra = spec.writer(result, wp, out) or []
    except OSError as exc:  # a writer that writes the file itself: full disk, no permission
        raise output_error(out, exc) from None
    log.info("wrote %s (%d waypoints, tolerance %g m) to %s", spec.name, len(wp), wp.tolerance, out)
    return [out, *extra]


def _is_dir(path: Path) -> bool:
    try:
        return path.is_dir()
    except OSError:  # a name too long, a loop of links: the writer says so in one line
        return False


def _exists(path: Path) -> bool:
    try:
        return path.exists()
    except OSError:
        return False


def export_many(
    result: MissionResult,
    formats: str | Iterable[str],
    out: str | Path,
    *,
    stem: str = "mission",
    tolerance: float = DEFAULT_TOLERANCE,
    depth_limit: Any = None,
    waypoints: Waypoints | None = None,
    single_file: bool | None = None,
) -> list[Path]:
    """Write several formats: the one code path of every export (the CLI's, the report's and
    :func:`export_mission`'s).

    ``out`` is a directory (files ``<stem><suffix>``) unless exactly one format
    is asked and ``out`` has a file suffix (or exists and is not a directory), in which
    case it is that file (``single_file`` forces either reading).  A path that cannot be
    written (a file in the way of its directory, no permission, a full device) is a one-line
    :class:`~uuvplan.jsonio.OutputError`.

    The depths keep to the seabed: ``depth_limit`` (``world.depth_limit``) when given, else
    the one the trace records, rebuilt from its scenario and seed (:func:`seabed_of`; a
    seabed that cannot be rebuilt is a :class:`~uuvplan.errors.DataFormatError`, nothing is
    written); without bathymetry the depths are synthetic (a one-line warning).
    Every format name is validated before anything is written.  Returns every
    file written, sidecars (the ``qgc-wpl`` labels) after their main file.
    """
    specs = parse_formats(formats)
    target = Path(out)
    if single_file is None:
        # One format and a file name (a suffix, or an existing non-directory such as /dev/full).
        single_file = len(specs) == 1 and not _is_dir(target) and (target.suffix != "" or _exists(target))
    for spec in specs:
        if spec.geo:
            result_projection(result, spec.name)  # fail before thinning or touching the disk
    if waypoints is None:
        wp = mission_waypoints(result, tolerance, seabed_of(result, depth_limit))
    else:
        _check_waypoints(result, waypoints)
        wp = waypoints
    warn_synthetic_depths(wp)
    warn_unsuccessful(result)
    if single_file:
        return _export(result, specs[0].name, target, wp)
    written: list[Path] = []
    for spec in specs:
        written += _export(result, spec.name, target / f"{stem}{spec.suffix}", wp)
    return written

"""Scenario files: the embedded default, shipped scenarios, reading and writing TOML.

:func:`load_scenario` reads and validates a file (relative file paths in it
are resolved against its folder), :func:`write_scenario` writes one back
(``tomli-w``; the new ``[current.<kind>]`` form), :func:`default_scenario_text`
is the commented template that ``uuvplan scenario init`` writes.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from uuvplan.errors import ScenarioError
from uuvplan.scenario._checks import plain_text
from uuvplan.scenario.schema import CHART_SUFFIXES, COAST_FILE_SUFFIX, Scenario, parse

#: Largest scenario file [characters]: 10,000 explicit stations take well under 1 MB.
MAX_FILE_CHARS = 4_000_000


def default_scenario_text() -> str:
    """The embedded default scenario file, comments included (``uuvplan scenario init`` writes it)."""
    return resources.files("uuvplan").joinpath("data/default_scenario.toml").read_text("utf-8")


def default_scenario() -> Scenario:
    """The paper's default scenario (the embedded ``data/default_scenario.toml``)."""
    return parse(tomllib.loads(default_scenario_text()))


def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package (``--scenario NAME`` loads one)."""
    folder = resources.files("uuvplan").joinpath("data/scenarios")
    return sorted(f.name.removesuffix(".toml") for f in folder.iterdir() if f.name.endswith(".toml"))


def shipped_scenario_text(name: str) -> str:
    """The text of a shipped scenario (see :func:`shipped_scenarios`)."""
    return resources.files("uuvplan").joinpath(f"data/scenarios/{name}.toml").read_text("utf-8")


def _resolved(where: str, value: str, folder: Path) -> str:
    plain_text(where, value)
    return value if not value or Path(value).is_absolute() else str((folder / value).resolve())


def _resolve_paths(data: dict[str, Any], folder: Path) -> None:
    """Make the file paths in ``data`` absolute, relative to the scenario file's ``folder``."""
    coast = data.get("coast")
    if isinstance(coast, dict) and isinstance(coast.get("source"), str):
        src = coast["source"]
        plain_text("coast.source", src)
        if src.lower().endswith((*CHART_SUFFIXES, COAST_FILE_SUFFIX)):
            data["coast"] = {**coast, "source": _resolved("coast.source", src, folder)}
    current = data.get("current")
    if isinstance(current, dict):
        if isinstance(current.get("file"), str):  # the flat form of uuvplan <= 0.3
            data["current"] = current = {**current, "file": _resolved("current.file", current["file"], folder)}
        table = current.get("netcdf")
        if isinstance(table, dict) and isinstance(table.get("file"), str):
            current["netcdf"] = {**table, "file": _resolved("current.netcdf.file", table["file"], folder)}
    bathymetry = data.get("bathymetry")
    if isinstance(bathymetry, dict):
        table = bathymetry.get("netcdf")
        if isinstance(table, dict) and isinstance(table.get("file"), str):
            bathymetry["netcdf"] = {**table, "file": _resolved("bathymetry.netcdf.file", table["file"], folder)}


def load_scenario(path: str | Path, *, check_water: bool = True) -> Scenario:
    """Read and validate a scenario file, or a shipped scenario by name (:func:`shipped_scenarios`).

    Relative file paths (a chart or coast file in ``coast.source``, ``current.netcdf.file``,
    ``bathymetry.netcdf.file``) are resolved against the file's folder.  With
    ``check_water`` the land mask is built to check that explicit stations are
    in water and that the goal can be reached by water from the start
    (:func:`~uuvplan.scenario.build.check_reachable`).

    Raises
    ------
    ScenarioError
        Unreadable file, malformed TOML (with its line), unknown keys, wrong
        types or bad values; the message names the field.
    """
    p = Path(path)
    if not p.exists() and str(path) in shipped_scenarios():
        return parse(tomllib.loads(shipped_scenario_text(str(path))))
    try:
        if not p.is_file():
            what = "not found" if not p.exists() else "is not a regular file"
            raise ScenarioError(f"{p}: scenario file {what}; give the path of a .toml file or a shipped "
                                f"scenario name ({', '.join(shipped_scenarios())})")
        if p.stat().st_size > MAX_FILE_CHARS:
            raise ScenarioError(f"{p}: {p.stat().st_size} bytes is too large for a scenario file "
                                f"(at most {MAX_FILE_CHARS}); list fewer stations")
        raw = p.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot read the scenario file ({exc.strerror})") from None
    try:
        # TOML is UTF-8 (a byte-order mark, as some Windows editors write, is tolerated).
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{p}: not UTF-8 text (byte {raw[exc.start]:#04x} at offset {exc.start}); "
                            "save the scenario file as UTF-8") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: malformed TOML: {exc}") from None
    except RecursionError:
        # tomllib parses nested arrays/tables recursively; no scenario key nests deeply.
        raise ScenarioError(f"{p}: arrays or tables nested too deeply; a scenario nests at most 3 levels") from None
    _resolve_paths(data, p.parent)
    scenario = parse(data)
    if check_water:
        from uuvplan.scenario.build import build_land, check_land, check_reachable, world_rng

        land, _ = build_land(scenario, world_rng(scenario.seed).spawn(4)[0])  # as build_world does
        check_land(scenario, land)
        check_reachable(scenario, land)
    return scenario


def write_scenario(scenario: Scenario, path: str | Path) -> Path:
    """Write ``scenario`` as TOML to ``path``; returns the path."""
    import tomli_w

    p = Path(path)
    # TOML has no null; infinite values are valid TOML floats (inf).
    p.write_text(tomli_w.dumps(scenario.to_dict()), encoding="utf-8")
    return p

"""Current sources: each ``current.kind`` is a registered :class:`CurrentSource`.

A source names its settings class (the ``[current.<kind>]`` table), how to
build the true current from it, and how to describe it in one line
(``uuvplan scenario check``).  Adding a kind is one settings dataclass, two
functions and one :func:`register_current_source` call; the parser, the
validator, :func:`~uuvplan.scenario.build_world` and
:func:`~uuvplan.scenario.scenario_summary` read the registry.

Built-in kinds: ``vortex`` (eq. 5, time-varying Lamb-Oseen vortices),
``uniform``, ``none`` and ``netcdf`` (a CF ocean-model file).  ``vortex`` and
``netcdf`` add their own uniform background ``(u, v)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from uuvplan.env.currents import CurrentField, CurrentSum, UniformCurrent, VortexField
from uuvplan.errors import DataFormatError, ScenarioError
from uuvplan.scenario._checks import check, check_ranges, setting

if TYPE_CHECKING:
    from uuvplan.env.world import World
    from uuvplan.scenario.schema import Scenario

#: Fastest ocean currents (tidal races such as Saltstraumen) are ~10 m/s.
MAX_CURRENT = 10.0
#: Deepest ocean (Challenger Deep) ~ 11 km.
MAX_DEPTH = 11_000.0
#: Plausible time scales of a variation [s] (the schema's ``check_time_scale`` uses the same).
MIN_TIME_SCALE = 1.0
MAX_TIME_SCALE = 1e8


def stem_speed(s: Scenario) -> tuple[float, str]:
    """The fastest current [m/s] the vehicle can stem, head-on, and how to name it.

    Into a head current the vehicle makes ground only while its along-track water speed,
    ``min(vehicle.speed, vehicle.surge_max)`` (DESIGN.md, motion in a current), exceeds it.
    """
    v = s.vehicle
    if v.surge_max < v.speed:
        return float(v.surge_max), f"vehicle.surge_max ({v.surge_max:g} m/s)"
    return float(v.speed), f"vehicle.speed ({v.speed:g} m/s)"


def _check_background(cfg: Any, where: str, s: Scenario) -> None:
    """A uniform current must leave the vehicle headway: its magnitude, not each component,
    below what the vehicle can stem (checked once the vehicle is valid)."""
    limit, name = stem_speed(s)
    speed = math.hypot(cfg.u, cfg.v)
    key = "v" if abs(cfg.v) > abs(cfg.u) else "u"
    check(speed < limit, f"{where}.{key}",
          f"the current ({cfg.u:g}, {cfg.v:g}) m/s has speed {speed:.3g} m/s, not below {name}: the "
          "vehicle could not make way against it; lower u and v or raise the vehicle's speed")


# -- settings of each kind -------------------------------------------------------------------
class CurrentSettings:
    """Base of the settings of a current kind: checks that pass unless a kind overrides them.

    ``check(where, s)`` tests the kind's own values (any kind given in the file),
    ``check_active(where)`` what only matters when the kind is selected,
    ``check_limits(where, s)`` magnitudes that make the model meaningless, and
    ``check_vehicle(where, s)`` the headway the selected current leaves the vehicle.
    """

    def check(self, where: str, s: Scenario) -> None:
        check_ranges(self, where)

    def check_active(self, where: str) -> None:
        pass

    def check_limits(self, where: str, s: Scenario) -> None:
        pass

    def check_vehicle(self, where: str, s: Scenario) -> None:
        pass


@dataclass(frozen=True)
class VortexCurrentConfig(CurrentSettings):
    """``[current.vortex]``: 2-5 random Lamb-Oseen vortices with noisy parameters (eq. 5)."""

    n_vortices: int = setting(0, doc="number of vortices; 0 draws 2..5 (paper)", ge=0, le=100)
    radius_min: float = setting(500.0, unit="m", doc="core radius range", gt=0)
    radius_max: float = setting(1500.0, unit="m", gt=0)
    peak_speed_min: float = setting(0.1, unit="m/s", doc="range of each vortex's mean peak speed", ge=0)
    peak_speed_max: float = setting(0.3, unit="m/s", ge=0)
    noise_min: float = setting(0.1, doc="relative amplitude of the parameter variation (paper: 0.1-0.8)",
                               ge=0, lt=1)
    noise_max: float = setting(0.8, ge=0, lt=1)
    time_scale: float = setting(7200.0, unit="s", doc="typical period of the variation", gt=0)
    n_modes: int = setting(4, doc="sinusoids per varying parameter", ge=1, le=64)
    u: float = setting(0.0, unit="m/s", doc="uniform background current, east")
    v: float = setting(0.0, unit="m/s", doc="uniform background current, north")

    def check(self, where: str, s: Scenario) -> None:
        """Ranges and order of the pairs."""
        check_ranges(self, where)
        check(self.radius_max >= self.radius_min, f"{where}.radius_max",
              f"must be >= {where}.radius_min ({self.radius_min})")
        check(self.peak_speed_max >= self.peak_speed_min, f"{where}.peak_speed_max",
              f"must be >= {where}.peak_speed_min ({self.peak_speed_min})")
        check(self.noise_max >= self.noise_min, f"{where}.noise_max", f"must be >= {where}.noise_min ({self.noise_min})")

    def check_limits(self, where: str, s: Scenario) -> None:
        """Magnitudes that make the model meaningless (once the area is valid)."""
        # A core far wider than the area is a uniform rotation, one far slower or faster than
        # the mission a constant or noise the series cannot resolve (and the phases overflow).
        wide = 10.0 * max(s.area.width, s.area.height)
        check(self.radius_max <= wide, f"{where}.radius_max",
              f"{self.radius_max:g} m is outside the plausible {self.radius_min:g}..{wide:g} m "
              "(up to ten times the area)")
        check(MIN_TIME_SCALE <= self.time_scale <= MAX_TIME_SCALE, f"{where}.time_scale",
              f"{self.time_scale:g} s is outside the plausible {MIN_TIME_SCALE:g}..{MAX_TIME_SCALE:g} s")

    def check_vehicle(self, where: str, s: Scenario) -> None:
        """The background, and the noisiest vortex core, must stay below the vehicle speed."""
        _check_background(self, where, s)
        check(self.peak_speed_max <= MAX_CURRENT, f"{where}.peak_speed_max",
              f"must be <= {MAX_CURRENT:g} m/s (the fastest tidal races), got {self.peak_speed_max:g}")
        # The noise scales a vortex's peak by up to (1 + noise) (VortexField.random); where the
        # water alone outruns the vehicle no leg can be held and the planners search in vain.
        worst = (1.0 + self.noise_max) * self.peak_speed_max + math.hypot(self.u, self.v)
        limit, name = stem_speed(s)
        check(worst < limit, f"{where}.peak_speed_max",
              f"{self.peak_speed_max:g} m/s with noise (x {1 + self.noise_max:g}) and background reaches "
              f"{worst:.3g} m/s, not below {name}: the vehicle could not "
              "cross the vortex cores; lower the peak speed or noise_max, or raise vehicle.speed")


@dataclass(frozen=True)
class UniformCurrentConfig(CurrentSettings):
    """``[current.uniform]``: the same current everywhere and always."""

    u: float = setting(0.0, unit="m/s", doc="current, east")
    v: float = setting(0.0, unit="m/s", doc="current, north")

    def check_vehicle(self, where: str, s: Scenario) -> None:
        _check_background(self, where, s)


@dataclass(frozen=True)
class NoCurrentConfig(CurrentSettings):
    """``[current.none]``: still water (no settings)."""


@dataclass(frozen=True)
class NetcdfCurrentConfig(CurrentSettings):
    """``[current.netcdf]``: a CF NetCDF ocean-model file (HYCOM, ROMS, CMEMS)."""

    file: str = setting("", doc="CF NetCDF file, relative to the scenario file")
    depth: float = setting(-1.0, unit="m", doc="depth level to read; -1: the shallowest level")
    depth_average: bool = setting(False, doc="average over depth instead of one level")
    time_origin: str = setting("", doc="ISO date-time of mission start; empty: the file's first time")
    u: float = setting(0.0, unit="m/s", doc="uniform background current, east")
    v: float = setting(0.0, unit="m/s", doc="uniform background current, north")

    def check(self, where: str, s: Scenario) -> None:
        check_ranges(self, where)
        check(self.depth == -1.0 or 0.0 <= self.depth <= MAX_DEPTH, f"{where}.depth",
              f"must be a depth in 0..{MAX_DEPTH:g} m, or -1 for the shallowest level, got {self.depth:g}")
        if self.time_origin:
            try:
                np.datetime64(self.time_origin, "s")
            except ValueError:
                raise ScenarioError(f"{where}.time_origin: {self.time_origin[:40]!r} is not an ISO date-time; "
                                    "write e.g. '2024-01-01T00:00:00' or leave it empty") from None

    def check_active(self, where: str) -> None:
        check(bool(self.file), f"{where}.file", "kind = 'netcdf' needs the path of a CF NetCDF file")

    def check_vehicle(self, where: str, s: Scenario) -> None:
        _check_background(self, where, s)


# -- building and describing -----------------------------------------------------------------
def _with_background(field_: CurrentField, cfg: Any) -> CurrentField:
    return field_ + UniformCurrent(cfg.u, cfg.v) if (cfg.u or cfg.v) else field_


def _build_vortex(cfg: VortexCurrentConfig, s: Scenario, rng: np.random.Generator, anchor: Any) -> CurrentField:
    n = None if cfg.n_vortices == 0 else cfg.n_vortices
    field_ = VortexField.random(
        rng, s.area.bounds, n,
        radius=(cfg.radius_min, cfg.radius_max),
        peak_speed=(cfg.peak_speed_min, cfg.peak_speed_max),
        noise=(cfg.noise_min, cfg.noise_max),
        time_scale=cfg.time_scale,
        n_modes=cfg.n_modes,
    )
    return _with_background(field_, cfg)


def _vortex_count(current: CurrentField) -> int | None:
    if isinstance(current, VortexField):
        return current.count
    if isinstance(current, CurrentSum) and current.fields and isinstance(current.fields[0], VortexField):
        return current.fields[0].count
    return None


def _background_text(cfg: Any) -> str:
    return f" + background ({cfg.u:g}, {cfg.v:g}) m/s" if (cfg.u or cfg.v) else ""


def _describe_vortex(cfg: VortexCurrentConfig, world: World | None) -> str:
    count = None if world is None else _vortex_count(world.current)
    if count is None:
        count_text = "2..5 random" if cfg.n_vortices == 0 else str(cfg.n_vortices)
    else:
        count_text = str(count)
    return f"vortex ({count_text} vortices){_background_text(cfg)}"


def _build_uniform(cfg: UniformCurrentConfig, s: Scenario, rng: np.random.Generator, anchor: Any) -> CurrentField:
    return UniformCurrent(cfg.u, cfg.v)


def _build_none(cfg: NoCurrentConfig, s: Scenario, rng: np.random.Generator, anchor: Any) -> CurrentField:
    return UniformCurrent(0.0, 0.0)


def _check_file_current(cfg: NetcdfCurrentConfig, s: Scenario, grid: Any) -> None:
    """A file's current must leave the vehicle headway: where the water alone outruns it,
    no leg through that water can be held, and the planners would search in vain."""
    speed = np.hypot(np.asarray(grid.u, dtype=float), np.asarray(grid.v, dtype=float))
    speed = speed[np.isfinite(speed)]
    worst = float(speed.max()) + math.hypot(cfg.u, cfg.v) if speed.size else 0.0
    limit, name = stem_speed(s)
    check(worst < limit, "current.netcdf.file",
          f"the current reaches {worst:.3g} m/s, not below {name}; "
          "the vehicle could not hold its legs: use another file or a faster vehicle")


def _build_netcdf(cfg: NetcdfCurrentConfig, s: Scenario, rng: np.random.Generator, anchor: Any) -> CurrentField:
    from uuvplan.env.netcdf import load_currents

    if anchor is None:
        raise ScenarioError(
            "current.netcdf.file: a NetCDF current needs the area's geographic anchor; use a shipped "
            "coast or set coast.anchor_lon and coast.anchor_lat"
        )
    try:
        grid = load_currents(
            cfg.file, anchor=anchor, bounds=s.area.bounds,
            depth=None if cfg.depth < 0 else cfg.depth, depth_average=cfg.depth_average,
            time_origin=cfg.time_origin or None, mission_time=s.mission.time_budget,
        )
    except DataFormatError as exc:  # the file's own message, with the key that named the file
        raise ScenarioError(f"current.netcdf.file: {exc}") from None
    _check_file_current(cfg, s, grid)
    return _with_background(grid, cfg)


# -- the registry ----------------------------------------------------------------------------
@dataclass(frozen=True)
class CurrentSource:
    """One registered ``current.kind``.

    Parameters
    ----------
    kind : str
        The name in ``current.kind`` and of the ``[current.<kind>]`` table.
    config : type
        Frozen dataclass of the table's settings, a :class:`CurrentSettings`
        (its checks), with :func:`~uuvplan.scenario._checks.setting` fields.
    build : callable
        ``build(config, scenario, rng, anchor) -> CurrentField``; ``anchor`` is
        the area's :class:`~uuvplan.geo.GeoAnchor` or None.
    describe : callable
        ``describe(config, world_or_None) -> str``, one line.
    summary : str
        One line for the docs.
    """

    kind: str
    config: type[CurrentSettings]
    build: Callable[..., CurrentField]
    describe: Callable[..., str]
    summary: str = ""


_SOURCES: dict[str, CurrentSource] = {}


def register_current_source(source: CurrentSource, *, replace: bool = False) -> CurrentSource:
    """Add a current kind; a taken name is an error unless ``replace``."""
    if not source.kind.isidentifier() or source.kind == "kind":
        raise ScenarioError(f"current kind {source.kind!r}: use a plain lower-case name")
    if source.kind in _SOURCES and not replace:
        raise ScenarioError(f"a current kind named {source.kind!r} is already registered")
    _SOURCES[source.kind] = source
    return source


def unregister_current_source(kind: str) -> None:
    """Remove a current kind (tests that register a toy kind clean up with this)."""
    _SOURCES.pop(kind, None)


def current_kinds() -> list[str]:
    """Registered current kinds, in registration order."""
    return list(_SOURCES)


def current_source(kind: str) -> CurrentSource:
    """The source of ``kind``; an unknown kind is a one-line error."""
    try:
        return _SOURCES[kind]
    except KeyError:
        raise ScenarioError(f"current.kind: must be one of {', '.join(_SOURCES)}, got {kind!r}") from None


for _src in (
    CurrentSource("vortex", VortexCurrentConfig, _build_vortex, _describe_vortex,
                  "Lamb-Oseen vortices with time-varying parameters (eq. 5)"),
    CurrentSource("uniform", UniformCurrentConfig, _build_uniform,
                  lambda c, w: f"uniform ({c.u:g}, {c.v:g}) m/s", "the same (u, v) everywhere"),
    CurrentSource("none", NoCurrentConfig, _build_none, lambda c, w: "none", "still water"),
    CurrentSource("netcdf", NetcdfCurrentConfig, _build_netcdf,
                  lambda c, w: f"netcdf ({c.file}){_background_text(c)}", "a CF NetCDF ocean-model file"),
):
    register_current_source(_src)

"""Scenario: every parameter of one simulated mission, read from and written to TOML.

A :class:`Scenario` is a tree of frozen dataclasses (``area``, ``coast``,
``network``, ``current``, ``obstacles``, ``vehicle``, ``mission``,
``planner``, plus ``name`` and ``seed``) whose defaults are the paper's
(Sec. IV): a 10 km x 10 km x 1 km field on a 1000 x 1000 map, 20 stations
with start station 1 and goal station 20, 2-5 Lamb-Oseen vortices, a
2.82 m/s vehicle (surge 2.7 m/s, sway 0.5 m/s, yaw rate 17 deg/s) and a
14,400 s battery.  ``docs/scenario.md`` lists every key.

* :func:`default_scenario` loads the embedded ``data/default_scenario.toml``;
* :func:`load_scenario` parses and validates a file; every mistake is a
  one-line :class:`~uuvplan.errors.ScenarioError` naming the field;
* :func:`write_scenario` writes one back (``tomli-w``);
* :func:`build_world` turns a scenario into a :class:`~uuvplan.env.world.World`
  (same seed, same world);
* :func:`perturb_network` moves the stations by Gaussian noise (the paper's
  30 trials of Table II).

Station numbers in the file are 1-based as in the paper; everything in the
library is 0-based.  Angles are in degrees in the file, radians inside.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import tomllib
import types
import typing
import warnings
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.env.coastline import DEFAULT_COAST
from uuvplan.env.currents import CurrentField, UniformCurrent, VortexField
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import (
    NO_OBSTACLES,
    MovingObstacles,
    ObstacleField,
    UncertainStaticObstacles,
)
from uuvplan.env.stations import SensorNetwork
from uuvplan.env.world import CURRENT_KNOWLEDGE, World
from uuvplan.errors import ScenarioError, UuvplanWarning

log = logging.getLogger(__name__)

CURRENT_KINDS = ("vortex", "uniform", "none", "netcdf")
OPEN_SEA = "open"
CHART_SUFFIXES = (".png", ".jpg", ".jpeg")
_MAX_STATIONS = 10_000
#: Hard limits: beyond them a run cannot be meaningful or would not fit in memory/time.
#: Precomputed time steps of the drift (network) and of the moving obstacles (a Python loop,
#: about 0.2 ms a step): 50,000 steps is ~10 s of set-up; drift arrays steps x stations.
_MAX_DRIFT_STEPS = 200_000
_MAX_DRIFT_CELLS = 20_000_000
_MAX_OBSTACLE_STEPS = 50_000
_MAX_MAP_CELLS = 40_000_000
#: Fastest ocean currents (tidal races such as Saltstraumen) are ~10 m/s.
_MAX_CURRENT = 10.0
#: Deepest ocean (Challenger Deep) ~ 11 km.
_MAX_DEPTH = 11_000.0
#: Largest integer a scenario may hold (TOML integers are 64-bit).
_MAX_INT = 2**63 - 1
#: Largest scenario file [characters]: 10,000 explicit stations take well under 1 MB.
_MAX_FILE_CHARS = 4_000_000
#: DE parameters shown in the default file (paper: ~200 iterations); see uuvplan.optim.de.DEParams.


# -- sections ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class AreaConfig:
    """Operating area: ``width`` (x, east) and ``height`` (y, north) [m] from the origin,
    ``depth`` [m] of the volume, map raster ``nx`` x ``ny`` cells."""

    width: float = 10_000.0
    height: float = 10_000.0
    depth: float = 1_000.0
    nx: int = 1000
    ny: int = 1000

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` [m]; the origin is the south-west corner."""
        return (0.0, 0.0, float(self.width), float(self.height))

    @property
    def shape(self) -> tuple[int, int]:
        """Raster shape ``(ny, nx)``."""
        return (int(self.ny), int(self.nx))


@dataclass(frozen=True)
class CoastConfig:
    """Land: ``source`` is ``"open"`` (open sea), a shipped coast name, or a chart image
    path (PNG/JPEG, k-means eq. 1 with ``kmeans_clusters`` clusters).  ``anchor_lon`` /
    ``anchor_lat`` [deg] geo-reference the origin (a shipped coast brings its own)."""

    source: str = DEFAULT_COAST
    kmeans_clusters: int = 2
    anchor_lon: float | None = None
    anchor_lat: float | None = None


@dataclass(frozen=True)
class NetworkConfig:
    """The sensor network (eq. 2-4); see :meth:`SensorNetwork.random`."""

    n_stations: int = 20
    start: int = 1
    goal: int = 20
    drifting_fraction: float = 0.5
    bound_sigma: float = 250.0
    mooring_time: float = 1800.0
    drift_dt: float = 60.0
    value_min: int = 1
    value_max: int = 10
    sonar_sigma: float = 5.0
    mean_lifetime: float = 200_000.0
    stations: list[list[float]] = field(default_factory=list)


@dataclass(frozen=True)
class CurrentConfig:
    """The true current: ``kind`` vortex (eq. 5, time-varying), uniform, none, or
    netcdf (a CF ocean-model file, ``file``); a uniform background ``(u, v)``
    [m/s] is added to the vortices or the file's field."""

    kind: str = "vortex"
    n_vortices: int = 0
    radius_min: float = 500.0
    radius_max: float = 1500.0
    peak_speed_min: float = 0.1
    peak_speed_max: float = 0.3
    noise_min: float = 0.1
    noise_max: float = 0.8
    time_scale: float = 7200.0
    n_modes: int = 4
    file: str = ""
    depth: float = -1.0
    depth_average: bool = False
    time_origin: str = ""
    u: float = 0.0
    v: float = 0.0


@dataclass(frozen=True)
class ObstaclesConfig:
    """Obstacles (eq. 6): uncertain static no-go zones (radius ``~ N(mean, sigma0)``,
    ``sigma0 = static_sigma * mean``, varying in time) and moving obstacles (own random
    motion plus drift with the current, 98 % uncertainty circle).  Radii [m], times [s],
    speeds [m/s]."""

    static_count: int = 3
    static_radius_min: float = 100.0
    static_radius_max: float = 300.0
    static_sigma: float = 0.2
    static_time_scale: float = 1800.0
    moving_count: int = 3
    moving_radius_min: float = 50.0
    moving_radius_max: float = 150.0
    moving_speed_sigma: float = 0.3
    moving_time_scale: float = 600.0
    moving_dt: float = 30.0
    current_uncertainty: float = 0.3
    confidence: float = 0.98


@dataclass(frozen=True)
class VehicleConfig:
    """The UUV: through-water ``speed`` [m/s], limits (``yaw_rate_max`` in deg/s), sonar."""

    speed: float = 2.82
    surge_max: float = 2.7
    sway_max: float = 0.5
    yaw_rate_max: float = 17.0
    sonar_range: float = 1500.0
    current_knowledge: str = "forecast"
    body_frame: str = "track"

    @property
    def yaw_rate_max_rad(self) -> float:
        """Yaw-rate limit [rad/s]."""
        return math.radians(self.yaw_rate_max)


@dataclass(frozen=True)
class MissionConfig:
    """Battery time ``time_budget`` (T_M) [s], ``capture_radius`` [m], ``reserve`` [s]."""

    time_budget: float = 14_400.0
    capture_radius: float = 50.0
    reserve: float = 360.0


@dataclass(frozen=True)
class PlannerConfig:
    """Planner method names and parameter tables for each layer.

    Empty tables mean each planner's own tuned defaults (they differ: the
    memetic ``de-ls`` uses a smaller population than ``de``); a key given
    here overrides that one setting (``uuvplan.mission.planners`` maps the
    keys onto the planners' parameter classes and rejects unknown ones).
    """

    global_method: str = "de"
    local_method: str = "de"
    global_params: dict[str, Any] = field(default_factory=dict)
    local_params: dict[str, Any] = field(default_factory=dict)


_SECTIONS: dict[str, type] = {
    "area": AreaConfig,
    "coast": CoastConfig,
    "network": NetworkConfig,
    "current": CurrentConfig,
    "obstacles": ObstaclesConfig,
    "vehicle": VehicleConfig,
    "mission": MissionConfig,
    "planner": PlannerConfig,
}


@dataclass(frozen=True)
class Scenario:
    """One complete mission set-up (immutable; change it with :meth:`replace`)."""

    name: str = "paper-default"
    seed: int = 1
    area: AreaConfig = field(default_factory=AreaConfig)
    coast: CoastConfig = field(default_factory=CoastConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    current: CurrentConfig = field(default_factory=CurrentConfig)
    obstacles: ObstaclesConfig = field(default_factory=ObstaclesConfig)
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    mission: MissionConfig = field(default_factory=MissionConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)

    def __post_init__(self) -> None:
        validate(self)

    def with_currents_file(self, path: str | Path) -> Scenario:
        """This scenario with the true current read from a CF NetCDF file."""
        p = Path(path)
        if not p.is_file():
            raise ScenarioError(f"--currents: {p}: no such NetCDF file")
        return self.replace(current={"kind": "netcdf", "file": str(p.resolve())})

    def replace(self, **changes: Any) -> Scenario:
        """A validated copy with some values changed.

        A key is a top-level field (``seed=3``, ``name="x"``), a section given
        as a dataclass or as a dict of its changed keys
        (``network={"n_stations": 50, "goal": 50}``), or a dotted path written
        with a double underscore (``network__n_stations=50``).
        """
        nested: dict[str, dict[str, Any]] = {}
        top: dict[str, Any] = {}
        for key, value in changes.items():
            if "__" in key:
                section, _, sub = key.partition("__")
                nested.setdefault(section, {})[sub] = value
            elif key in _SECTIONS and isinstance(value, dict):
                nested.setdefault(key, {}).update(value)
            else:
                top[key] = value
        known = {f.name for f in dataclasses.fields(self)}
        for key in list(top) + list(nested):
            if key not in known:
                raise ScenarioError(f"{key}: unknown scenario field (known: {', '.join(sorted(known))})")
        for section, subchanges in nested.items():
            base = top.get(section, getattr(self, section))
            names = {f.name for f in dataclasses.fields(base)}
            for k in subchanges:
                if k not in names:
                    raise ScenarioError(f"{section}.{k}: unknown key (known: {', '.join(sorted(names))})")
            top[section] = dataclasses.replace(base, **subchanges)
        return dataclasses.replace(self, **top)

    @property
    def start_index(self) -> int:
        """0-based start station."""
        return self.network.start - 1

    @property
    def goal_index(self) -> int:
        """0-based goal station."""
        return self.network.goal - 1

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (TOML/JSON-ready; unset optional keys omitted)."""
        out: dict[str, Any] = {"name": self.name, "seed": self.seed}
        for section in _SECTIONS:
            values = dataclasses.asdict(getattr(self, section))
            out[section] = {k: v for k, v in values.items() if v is not None}
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        """Parse and validate a nested dict (missing keys take their defaults)."""
        return _parse(data)


# -- parsing ----------------------------------------------------------------------------------
def _type_name(value: Any) -> str:
    return {bool: "boolean", int: "integer", float: "float", str: "string", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)


def _short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (a message stays one short line)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        return f"an integer of {len(str(abs(value)))} digits"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _plain_text(where: str, value: str) -> None:
    """Reject control characters (NUL, newlines...): no path or name holds them."""
    bad = next((ch for ch in value if ord(ch) < 32 or ord(ch) == 127), None)
    if bad is not None:
        raise ScenarioError(f"{where}: contains the control character {bad!r}; remove it")


def _coerce(where: str, hint: Any, value: Any) -> Any:
    """Check ``value`` against the annotation ``hint``; ints are accepted for floats."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        return _coerce(where, args[0], value)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(f"{where}: expected a number, got {_type_name(value)} {_short(value)}")
        if isinstance(value, int) and abs(value) > _MAX_INT:
            raise ScenarioError(f"{where}: {_short(value)} is out of range; give a number of sensible size")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{where}: expected an integer, got {_type_name(value)} {_short(value)}")
        if abs(value) > _MAX_INT:
            raise ScenarioError(f"{where}: {_short(value)} is out of the 64-bit integer range")
        return int(value)
    if hint is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: expected a string, got {_type_name(value)} {_short(value)}")
        _plain_text(where, value)
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: expected true or false, got {_type_name(value)} {_short(value)}")
        return value
    if origin is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: expected a table, got {_type_name(value)} {_short(value)}")
        return dict(value)
    if origin is list:
        if not isinstance(value, list):
            raise ScenarioError(f"{where}: expected an array, got {_type_name(value)} {_short(value)}")
        (inner,) = typing.get_args(hint)
        return [_coerce(f"{where}[{i}]", inner, v) for i, v in enumerate(value)]
    raise TypeError(f"unsupported annotation {hint!r}")  # a bug here, not a user error


def _parse_section(name: str, cls: type, data: Any) -> Any:
    if not isinstance(data, dict):
        raise ScenarioError(f"{name}: expected a table [{name}], got {_type_name(data)}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in data:
        if key not in names:
            raise ScenarioError(f"{name}.{key}: unknown key (known: {', '.join(names)})")
    kwargs = {k: _coerce(f"{name}.{k}", hints[k], v) for k, v in data.items()}
    return cls(**kwargs)


def _parse(data: dict[str, Any]) -> Scenario:
    known = ["name", "seed", *_SECTIONS]
    for key in data:
        if key not in known:
            raise ScenarioError(f"{key}: unknown key (known: {', '.join(known)})")
    kwargs: dict[str, Any] = {}
    if "name" in data:
        kwargs["name"] = _coerce("name", str, data["name"])
    if "seed" in data:
        kwargs["seed"] = _coerce("seed", int, data["seed"])
    for section, cls in _SECTIONS.items():
        if section in data:
            kwargs[section] = _parse_section(section, cls, data[section])
    return Scenario(**kwargs)


# -- validation -------------------------------------------------------------------------------
def _check(ok: bool, where: str, message: str) -> None:
    if not ok:
        raise ScenarioError(f"{where}: {message}")


def _finite(where: str, value: float, *, allow_inf: bool = False) -> None:
    if allow_inf:
        _check(not math.isnan(value), where, "must be a number, got nan")
    else:
        _check(math.isfinite(value), where, f"must be finite, got {value}")


def _positive(where: str, value: float, *, allow_inf: bool = False) -> None:
    _finite(where, value, allow_inf=allow_inf)
    _check(value > 0, where, f"must be > 0, got {value}")


def _non_negative(where: str, value: float) -> None:
    _finite(where, value)
    _check(value >= 0, where, f"must be >= 0, got {value}")


def validate(s: Scenario) -> None:
    """Check every value of ``s`` that needs no land mask; raise :class:`ScenarioError`.

    Land-dependent checks (stations in water) are in :func:`check_land`.
    """
    _check(isinstance(s.name, str) and s.name.strip() != "", "name", "must be a non-empty string")
    _check(isinstance(s.seed, int) and not isinstance(s.seed, bool) and s.seed >= 0,
           "seed", f"must be an integer >= 0, got {s.seed!r}")
    for section, cls in _SECTIONS.items():
        _check(isinstance(getattr(s, section), cls), section, f"must be a {cls.__name__}")

    a = s.area
    for key in ("width", "height", "depth"):
        _positive(f"area.{key}", getattr(a, key))
    for key in ("nx", "ny"):
        _check(2 <= getattr(a, key) <= 20_000, f"area.{key}", f"must be in 2..20000 cells, got {getattr(a, key)}")

    c = s.coast
    _check(c.source.strip() != "", "coast.source", "must be 'open', a coast name or a chart image path")
    _check(2 <= c.kmeans_clusters <= 16, "coast.kmeans_clusters", f"must be in 2..16, got {c.kmeans_clusters}")
    if (c.anchor_lon is None) != (c.anchor_lat is None):
        raise ScenarioError("coast.anchor_lon: give both anchor_lon and anchor_lat, or neither")
    if c.anchor_lon is not None:
        _check(-180 <= c.anchor_lon <= 180, "coast.anchor_lon", f"must be in [-180, 180] degrees, got {c.anchor_lon}")
        _check(-85 <= c.anchor_lat <= 85, "coast.anchor_lat",  # type: ignore[operator]
               f"must be in [-85, 85] degrees, got {c.anchor_lat}")

    n = s.network
    explicit = len(n.stations) > 0
    _check(2 <= n.n_stations <= _MAX_STATIONS, "network.n_stations",
           f"must be in 2..{_MAX_STATIONS} (start and goal are two stations), got {n.n_stations}")
    if explicit:
        _check(len(n.stations) == n.n_stations, "network.n_stations",
               f"is {n.n_stations} but network.stations lists {len(n.stations)}; make them agree")
    _check(1 <= n.start <= n.n_stations, "network.start", f"must be a station number in 1..{n.n_stations}, got {n.start}")
    _check(1 <= n.goal <= n.n_stations, "network.goal", f"must be a station number in 1..{n.n_stations}, got {n.goal}")
    _check(n.start != n.goal, "network.goal", f"must differ from network.start (both are {n.start})")
    _finite("network.drifting_fraction", n.drifting_fraction)
    _check(0 <= n.drifting_fraction <= 1, "network.drifting_fraction", f"must be in [0, 1], got {n.drifting_fraction}")
    _non_negative("network.bound_sigma", n.bound_sigma)
    _positive("network.mooring_time", n.mooring_time, allow_inf=True)
    _positive("network.drift_dt", n.drift_dt)
    _check(n.drift_dt <= s.mission.time_budget, "network.drift_dt",
           f"must be <= mission.time_budget ({s.mission.time_budget} s), got {n.drift_dt}")
    _check(n.value_min >= 0, "network.value_min", f"must be >= 0, got {n.value_min}")
    _check(n.value_max >= n.value_min, "network.value_max",
           f"must be >= network.value_min ({n.value_min}), got {n.value_max}")
    _non_negative("network.sonar_sigma", n.sonar_sigma)
    _positive("network.mean_lifetime", n.mean_lifetime, allow_inf=True)
    for i, row in enumerate(n.stations):
        where = f"network.stations[{i}]"
        _check(len(row) in (4, 5), where, f"must be [x, y, z, value] or [x, y, z, value, bound], got {len(row)} numbers")
        for num in row:
            _finite(where, num)
        x, y, z, value = row[:4]
        _check(0 <= x <= a.width and 0 <= y <= a.height, where,
               f"station {i + 1} at ({x:g}, {y:g}) m is outside the area (0..{a.width:g}, 0..{a.height:g})")
        _check(0 <= z <= a.depth, where, f"station {i + 1} depth {z:g} m is outside 0..{a.depth:g} m")
        _check(value >= 0, where, f"station {i + 1} value must be >= 0, got {value:g}")
        if len(row) == 5:
            _check(row[4] >= 0, where, f"station {i + 1} bound must be >= 0 m, got {row[4]:g}")

    cur = s.current
    _check(cur.kind in CURRENT_KINDS, "current.kind", f"must be one of {', '.join(CURRENT_KINDS)}, got {cur.kind!r}")
    if cur.kind == "netcdf":
        _check(bool(cur.file), "current.file", "kind = 'netcdf' needs the path of a CF NetCDF file")
    _check(cur.depth < 0 or np.isfinite(cur.depth), "current.depth", f"must be a depth in m (< 0: shallowest level), got {cur.depth}")
    _check(0 <= cur.n_vortices <= 100, "current.n_vortices", f"must be in 0..100 (0: random 2..5), got {cur.n_vortices}")
    _positive("current.radius_min", cur.radius_min)
    _positive("current.radius_max", cur.radius_max)
    _check(cur.radius_max >= cur.radius_min, "current.radius_max", f"must be >= current.radius_min ({cur.radius_min})")
    _non_negative("current.peak_speed_min", cur.peak_speed_min)
    _non_negative("current.peak_speed_max", cur.peak_speed_max)
    _check(cur.peak_speed_max >= cur.peak_speed_min, "current.peak_speed_max",
           f"must be >= current.peak_speed_min ({cur.peak_speed_min})")
    for key in ("noise_min", "noise_max"):
        level = getattr(cur, key)
        _finite(f"current.{key}", level)
        _check(0 <= level < 1, f"current.{key}", f"must be in [0, 1) (relative amplitude), got {level}")
    _check(cur.noise_max >= cur.noise_min, "current.noise_max", f"must be >= current.noise_min ({cur.noise_min})")
    _positive("current.time_scale", cur.time_scale)
    _check(1 <= cur.n_modes <= 64, "current.n_modes", f"must be in 1..64, got {cur.n_modes}")

    o = s.obstacles
    for key in ("static_count", "moving_count"):
        _check(0 <= getattr(o, key) <= 1000, f"obstacles.{key}", f"must be in 0..1000, got {getattr(o, key)}")
    for kind in ("static", "moving"):
        lo, hi = getattr(o, f"{kind}_radius_min"), getattr(o, f"{kind}_radius_max")
        _positive(f"obstacles.{kind}_radius_min", lo)
        _positive(f"obstacles.{kind}_radius_max", hi)
        _check(hi >= lo, f"obstacles.{kind}_radius_max", f"must be >= obstacles.{kind}_radius_min ({lo})")
    _non_negative("obstacles.static_sigma", o.static_sigma)
    _check(o.static_sigma < 1, "obstacles.static_sigma", f"must be < 1 (relative to the mean radius), got {o.static_sigma}")
    for key in ("static_time_scale", "moving_time_scale", "moving_dt"):
        _positive(f"obstacles.{key}", getattr(o, key))
    _non_negative("obstacles.moving_speed_sigma", o.moving_speed_sigma)
    _non_negative("obstacles.current_uncertainty", o.current_uncertainty)
    _finite("obstacles.confidence", o.confidence)
    _check(0 < o.confidence < 1, "obstacles.confidence", f"must be in (0, 1), got {o.confidence}")

    v = s.vehicle
    _positive("vehicle.speed", v.speed)
    _check(v.speed <= 30, "vehicle.speed", f"must be <= 30 m/s (a UUV), got {v.speed}")
    _positive("vehicle.surge_max", v.surge_max)
    _non_negative("vehicle.sway_max", v.sway_max)
    _positive("vehicle.yaw_rate_max", v.yaw_rate_max)
    _check(v.yaw_rate_max <= 360, "vehicle.yaw_rate_max", f"must be <= 360 deg/s, got {v.yaw_rate_max}")
    _non_negative("vehicle.sonar_range", v.sonar_range)
    _check(v.current_knowledge in CURRENT_KNOWLEDGE, "vehicle.current_knowledge",
           f"must be one of {', '.join(CURRENT_KNOWLEDGE)}, got {v.current_knowledge!r}")
    from uuvplan.path.problem import BODY_FRAMES

    _check(v.body_frame in BODY_FRAMES, "vehicle.body_frame",
           f"must be one of {', '.join(BODY_FRAMES)} (track: the paper's body axis along the path; "
           f"crab: hull along the through-water velocity), got {v.body_frame!r}")

    for key in ("u", "v"):
        bg = getattr(cur, key)
        _finite(f"current.{key}", bg)
        _check(abs(bg) < v.speed, f"current.{key}",
               f"|{key}| must be below the vehicle speed ({v.speed} m/s), got {bg}")

    m = s.mission
    _positive("mission.time_budget", m.time_budget)
    _positive("mission.capture_radius", m.capture_radius)
    _non_negative("mission.reserve", m.reserve)
    _check(m.reserve < m.time_budget, "mission.reserve",
           f"must be below mission.time_budget ({m.time_budget} s), got {m.reserve}")

    p = s.planner
    from uuvplan.registry import planner_names

    _check(p.global_method in planner_names("route"), "planner.global_method",
           f"must be one of {', '.join(planner_names('route'))}, got {p.global_method!r}")
    _check(p.local_method in planner_names("path"), "planner.local_method",
           f"must be one of {', '.join(planner_names('path'))}, got {p.local_method!r}")
    # Build the planners' parameter objects now, so a bad key or value fails at load time
    # (with the field named) rather than when the mission starts.
    from uuvplan.mission.planners import path_params, route_params

    _check_planner_table("planner.global_params", p.global_params)  # before the planners' own checks
    _check_planner_table("planner.local_params", p.local_params)
    route_params(p.global_method, dict(p.global_params))
    path_params(p.local_method, dict(p.local_params))
    _check_limits(s)
    _warn_implausible(s)


#: Planner-table keys with their kind and closed range (a run outside cannot be meaningful or
#: would not fit in memory: e.g. a population of 1e9, a sample spacing of 1 um).
_PLANNER_RANGES: dict[str, tuple[str, float, float]] = {
    "pop_size": ("int", 4, 5_000),
    "max_generations": ("int", 1, 100_000),
    "stall_generations": ("int", 1, 100_000),
    "scale": ("float", 1e-6, 2.0),
    "crossover": ("float", 0.0, 1.0),
    "tol": ("float", 0.0, 1e6),
    "time_limit": ("float", 1e-3, 1e6),
    "mip_rel_gap": ("float", 0.0, 1.0),
    "n_ctrl": ("int", 1, 64),
    "sample_spacing": ("float", 1.0, 1e5),
    "half_width": ("float", 1.0, 1e6),
    "along_margin": ("float", 0.0, 1e6),
    "final_spacing": ("float", 1.0, 1e4),
    "rel_tol": ("float", 0.0, 1.0),
    "window": ("int", 1, 100_000),
    "window_tol": ("float", 0.0, 1.0),
    "window_tol_infeasible": ("float", 0.0, 1.0),
    "spacing": ("float", 1.0, 1e5),
    "radius": ("int", 1, 5),
    "n_sub": ("int", 1, 64),
}
#: Planner-table keys that are nested objects in Python and cannot be set from a file.
_PLANNER_OBJECTS = ("de", "weights")


def _check_planner_table(where: str, table: dict[str, Any]) -> None:
    for key, value in table.items():
        at = f"{where}.{key}"
        if key in _PLANNER_OBJECTS:
            raise ScenarioError(f"{at}: cannot be set in a scenario file; set its keys "
                                "(pop_size, max_generations, ...) directly in the table")
        if key not in _PLANNER_RANGES or value is None:
            continue
        kind, lo, hi = _PLANNER_RANGES[key]
        if kind == "int":
            ok = isinstance(value, int) and not isinstance(value, bool)
            _check(ok, at, f"expected an integer, got {_short(value)}")
        else:
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            _check(ok, at, f"expected a number, got {_short(value)}")
            _check(math.isfinite(value), at, f"must be finite, got {value}")
        _check(lo <= value <= hi, at, f"must be in {lo:g}..{hi:g}, got {_short(value)}")


def _steps(horizon: float, dt: float) -> float:
    return horizon / dt + 1.0


def _check_limits(s: Scenario) -> None:
    """Hard ranges beyond which a run is meaningless or cannot fit in memory or time."""
    a, n, cur, o, v, m = s.area, s.network, s.current, s.obstacles, s.vehicle, s.mission
    for where, text in (("name", s.name), ("coast.source", s.coast.source),
                        ("current.file", cur.file), ("current.time_origin", cur.time_origin)):
        _plain_text(where, text)
    side = min(a.width, a.height)
    _check(0.1 <= v.speed, "vehicle.speed", f"must be >= 0.1 m/s (a UUV), got {v.speed:g}")
    for key in ("width", "height"):
        _check(100.0 <= getattr(a, key) <= 1e6, f"area.{key}",
               f"must be in 100..1e6 m (a UUV operating area), got {getattr(a, key):g}")
    _check(a.depth <= _MAX_DEPTH, "area.depth", f"must be <= {_MAX_DEPTH:g} m (the deepest ocean), got {a.depth:g}")
    _check(a.nx * a.ny <= _MAX_MAP_CELLS, "area.nx",
           f"map of {a.nx} x {a.ny} cells is too large (at most {_MAX_MAP_CELLS:.0e} cells); lower area.nx/area.ny")
    _check(n.value_max <= 1_000_000, "network.value_max", f"must be <= 1000000, got {_short(n.value_max)}")
    for i, row in enumerate(n.stations):
        if len(row) == 5:
            _check(row[4] <= side, f"network.stations[{i}]",
                   f"station {i + 1} bound {row[4]:g} m is larger than the area ({side:g} m)")
    horizon = _horizon(s)
    steps = _steps(horizon, n.drift_dt)
    _check(steps <= _MAX_DRIFT_STEPS and steps * n.n_stations <= _MAX_DRIFT_CELLS, "network.drift_dt",
           f"{n.drift_dt:g} s over 1.5 x mission.time_budget ({horizon:g} s) makes {steps:.3g} steps "
           f"for {n.n_stations} stations (at most {_MAX_DRIFT_STEPS} steps and {_MAX_DRIFT_CELLS:.0e} "
           "station-steps); raise network.drift_dt or lower mission.time_budget")
    if o.moving_count:
        steps = _steps(horizon, o.moving_dt)
        _check(steps <= _MAX_OBSTACLE_STEPS, "obstacles.moving_dt",
               f"{o.moving_dt:g} s over 1.5 x mission.time_budget ({horizon:g} s) makes {steps:.3g} steps "
               f"(at most {_MAX_OBSTACLE_STEPS}); raise obstacles.moving_dt or lower mission.time_budget")
    _check(cur.depth == -1.0 or 0.0 <= cur.depth <= _MAX_DEPTH, "current.depth",
           f"must be a depth in 0..{_MAX_DEPTH:g} m, or -1 for the shallowest level, got {cur.depth:g}")
    if cur.time_origin:
        try:
            np.datetime64(cur.time_origin, "s")
        except ValueError:
            raise ScenarioError(f"current.time_origin: {_short(cur.time_origin)} is not an ISO date-time; "
                                "write e.g. '2024-01-01T00:00:00' or leave it empty") from None
    if cur.kind == "vortex":
        _check(cur.peak_speed_max <= _MAX_CURRENT, "current.peak_speed_max",
               f"must be <= {_MAX_CURRENT:g} m/s (the fastest tidal races), got {cur.peak_speed_max:g}")
        # The noise scales a vortex's peak by up to (1 + noise) (VortexField.random); where the
        # water alone outruns the vehicle no leg can be held and the planners search in vain.
        worst = (1.0 + cur.noise_max) * cur.peak_speed_max + math.hypot(cur.u, cur.v)
        _check(worst < v.speed, "current.peak_speed_max",
               f"{cur.peak_speed_max:g} m/s with noise (x {1 + cur.noise_max:g}) and background reaches "
               f"{worst:.3g} m/s, not below vehicle.speed ({v.speed:g} m/s): the vehicle could not cross "
               "the vortex cores; lower the peak speed or current.noise_max, or raise vehicle.speed")
    _check(o.moving_speed_sigma <= _MAX_CURRENT, "obstacles.moving_speed_sigma",
           f"must be <= {_MAX_CURRENT:g} m/s, got {o.moving_speed_sigma:g}")
    _check(o.current_uncertainty <= 10.0, "obstacles.current_uncertainty",
           f"must be <= 10 (m of growth per m of drift), got {o.current_uncertainty:g}")
    for kind in ("static", "moving"):
        lo = getattr(o, f"{kind}_radius_min")
        _check(lo < side / 2, f"obstacles.{kind}_radius_min",
               f"{lo:g} m does not fit in the area ({side:g} m); use obstacles smaller than half the area")
    for key in ("surge_max", "sway_max"):
        _check(getattr(v, key) <= 30.0, f"vehicle.{key}", f"must be <= 30 m/s, got {getattr(v, key):g}")
    _check(v.sonar_range <= 1e6, "vehicle.sonar_range", f"must be <= 1e6 m, got {v.sonar_range:g}")
    _check(m.capture_radius < side / 2, "mission.capture_radius",
           f"{m.capture_radius:g} m covers the area ({side:g} m): every station would count as visited; "
           "use a radius well below half the area")
    _check(m.time_budget >= 1.0, "mission.time_budget", f"must be >= 1 s, got {m.time_budget:g}")


def _warn(where: str, message: str) -> None:
    warnings.warn(f"{where}: {message}", UuvplanWarning, stacklevel=4)


def _warn_implausible(s: Scenario) -> None:
    """Warn (one line, naming the key) about values in range but outside what is plausible."""
    a, n, cur, o, v, m = s.area, s.network, s.current, s.obstacles, s.vehicle, s.mission
    side = min(a.width, a.height)
    for key in ("width", "height"):
        if not 500.0 <= getattr(a, key) <= 200_000.0:
            _warn(f"area.{key}", f"{getattr(a, key):g} m is outside the plausible 500..200000 m")
    if cur.kind == "vortex":
        if cur.radius_max > max(a.width, a.height):
            _warn("current.radius_max", f"{cur.radius_max:g} m is larger than the area")
    if n.bound_sigma > side / 4:
        _warn("network.bound_sigma", f"{n.bound_sigma:g} m is more than a quarter of the area ({side:g} m)")
    if n.sonar_sigma > 1000.0:
        _warn("network.sonar_sigma", f"{n.sonar_sigma:g} m is outside the plausible 0..1000 m")
    for kind in ("static", "moving"):
        hi = getattr(o, f"{kind}_radius_max")
        if hi > side / 10:
            _warn(f"obstacles.{kind}_radius_max", f"{hi:g} m is more than a tenth of the area ({side:g} m)")
    if o.moving_speed_sigma >= v.speed:
        _warn("obstacles.moving_speed_sigma",
              f"{o.moving_speed_sigma:g} m/s is not below vehicle.speed ({v.speed:g} m/s)")
    if not 0.3 <= v.speed <= 10.0:
        _warn("vehicle.speed", f"{v.speed:g} m/s is outside the plausible 0.3..10 m/s of a UUV")
    if v.surge_max > 2 * v.speed:
        _warn("vehicle.surge_max", f"{v.surge_max:g} m/s is more than twice vehicle.speed ({v.speed:g} m/s)")
    if m.capture_radius > 1000.0:
        _warn("mission.capture_radius", f"{m.capture_radius:g} m is outside the plausible 0..1000 m")
    if not 60.0 <= m.time_budget <= 7 * 86_400.0:
        _warn("mission.time_budget", f"{m.time_budget:g} s is outside the plausible 60 s..7 days")


def check_land(s: Scenario, land: LandMask) -> None:
    """Check that explicit stations lie in water on ``land`` (raises :class:`ScenarioError`)."""
    if not s.network.stations:
        return
    xy = np.array([row[:2] for row in s.network.stations], dtype=float)
    bad = np.flatnonzero(~land.is_water(xy[:, 0], xy[:, 1]))
    if bad.size:
        i = int(bad[0])
        raise ScenarioError(
            f"network.stations[{i}]: station {i + 1} at ({xy[i, 0]:g}, {xy[i, 1]:g}) m is on land; "
            "move it into water"
        )


# -- files ------------------------------------------------------------------------------------
def default_scenario_text() -> str:
    """The embedded default scenario file, comments included."""
    return resources.files("uuvplan").joinpath("data/default_scenario.toml").read_text("utf-8")


def default_scenario() -> Scenario:
    """The paper's default scenario (the embedded ``data/default_scenario.toml``)."""
    return _parse(tomllib.loads(default_scenario_text()))


def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package (``--scenario NAME`` loads one)."""
    folder = resources.files("uuvplan").joinpath("data/scenarios")
    return sorted(f.name.removesuffix(".toml") for f in folder.iterdir() if f.name.endswith(".toml"))


def shipped_scenario_text(name: str) -> str:
    """The text of a shipped scenario (see :func:`shipped_scenarios`)."""
    return resources.files("uuvplan").joinpath(f"data/scenarios/{name}.toml").read_text("utf-8")


def load_scenario(path: str | Path, *, check_water: bool = True) -> Scenario:
    """Read and validate a scenario file, or a shipped scenario by name (:func:`shipped_scenarios`).

    A relative chart path in ``coast.source`` is resolved against the file's
    folder.  With ``check_water`` the land mask is built to check that
    explicit stations are in water.

    Raises
    ------
    ScenarioError
        Unreadable file, malformed TOML (with its line), unknown keys, wrong
        types or bad values; the message names the field.
    """
    p = Path(path)
    if not p.exists() and str(path) in shipped_scenarios():
        return _parse(tomllib.loads(shipped_scenario_text(str(path))))
    try:
        if not p.is_file():
            what = "not found" if not p.exists() else "is not a regular file"
            raise ScenarioError(f"{p}: scenario file {what}; give the path of a .toml file or a shipped "
                                f"scenario name ({', '.join(shipped_scenarios())})")
        if p.stat().st_size > _MAX_FILE_CHARS:
            raise ScenarioError(f"{p}: {p.stat().st_size} bytes is too large for a scenario file "
                                f"(at most {_MAX_FILE_CHARS}); list fewer stations")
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
    coast = data.get("coast")
    if isinstance(coast, dict) and isinstance(coast.get("source"), str):
        _plain_text("coast.source", coast["source"])
        src = coast["source"]
        if src.lower().endswith(CHART_SUFFIXES) and not Path(src).is_absolute():
            data["coast"] = {**coast, "source": str((p.parent / src).resolve())}
    current = data.get("current")
    if isinstance(current, dict) and isinstance(current.get("file"), str) and current["file"]:
        _plain_text("current.file", current["file"])
        if not Path(current["file"]).is_absolute():
            data["current"] = {**current, "file": str((p.parent / current["file"]).resolve())}
    scenario = _parse(data)
    if check_water:
        land, _ = build_land(scenario, world_rng(scenario.seed).spawn(4)[0])  # as build_world does
        check_land(scenario, land)
    return scenario


def write_scenario(scenario: Scenario, path: str | Path) -> Path:
    """Write ``scenario`` as TOML to ``path``; returns the path."""
    import tomli_w

    p = Path(path)
    data = scenario.to_dict()
    # TOML has no null; infinite values are valid TOML floats (inf).
    p.write_text(tomli_w.dumps(data), encoding="utf-8")
    return p


# -- building the world -----------------------------------------------------------------------
def build_land(s: Scenario, rng: np.random.Generator) -> tuple[LandMask, Any]:
    """The land mask and geographic anchor of ``s`` (``rng`` only for k-means charts)."""
    from uuvplan.geo import GeoAnchor

    c = s.coast
    anchor = None if c.anchor_lon is None else GeoAnchor(c.anchor_lon, c.anchor_lat)  # type: ignore[arg-type]
    src = c.source
    if src == OPEN_SEA:
        return LandMask.all_water(s.area.bounds, s.area.shape), anchor
    if src.lower().endswith(CHART_SUFFIXES):
        from uuvplan.env.chart import landmask_from_chart

        if not Path(src).is_file():
            raise ScenarioError(f"coast.source: chart image {src} not found")
        land = landmask_from_chart(src, s.area.bounds, rng, shape=s.area.shape, k=c.kmeans_clusters)
        return land, anchor
    from uuvplan.env import coastline

    names = list(coastline.available_coasts())
    if src not in names:
        raise ScenarioError(
            f"coast.source: unknown coast {src!r}; choose one of {', '.join(['open', *names])} "
            "or a chart image path"
        )
    coast = coastline.load_coast(src, shape=s.area.shape)
    width, height = coast.size
    for key, have, want in (("width", s.area.width, width), ("height", s.area.height, height)):
        if abs(have - want) > 1.0:
            raise ScenarioError(
                f"area.{key}: coast {src!r} is {want:g} m; set area.{key} = {want:g} or use coast 'open'"
            )
    return coast.mask, anchor if anchor is not None else coast.anchor


def build_current(s: Scenario, rng: np.random.Generator, anchor: Any = None) -> CurrentField:
    """The true current field of ``s`` (``anchor`` geo-references a NetCDF file)."""
    c = s.current
    background = UniformCurrent(c.u, c.v)
    if c.kind == "none":
        return UniformCurrent(0.0, 0.0)
    if c.kind == "uniform":
        return background
    if c.kind == "netcdf":
        from uuvplan.env.netcdf import load_currents

        if anchor is None:
            raise ScenarioError(
                "current.file: a NetCDF current needs the area's geographic anchor; use a shipped "
                "coast or set coast.anchor_lon and coast.anchor_lat"
            )
        field_: CurrentField = load_currents(
            c.file, anchor=anchor, bounds=s.area.bounds,
            depth=None if c.depth < 0 else c.depth, depth_average=c.depth_average,
            time_origin=c.time_origin or None, mission_time=s.mission.time_budget,
        )
        _check_file_current(s, field_)
    else:
        n = None if c.n_vortices == 0 else c.n_vortices
        field_ = VortexField.random(
            rng, s.area.bounds, n,
            radius=(c.radius_min, c.radius_max),
            peak_speed=(c.peak_speed_min, c.peak_speed_max),
            noise=(c.noise_min, c.noise_max),
            time_scale=c.time_scale,
            n_modes=c.n_modes,
        )
    if c.u or c.v:
        field_ = field_ + background
    return field_


def _check_file_current(s: Scenario, grid: Any) -> None:
    """A file's current must leave the vehicle headway: where the water alone outruns it,
    no leg through that water can be held, and the planners would search in vain."""
    speed = np.hypot(np.asarray(grid.u, dtype=float), np.asarray(grid.v, dtype=float))
    speed = speed[np.isfinite(speed)]
    worst = float(speed.max()) + math.hypot(s.current.u, s.current.v) if speed.size else 0.0
    _check(worst < s.vehicle.speed, "current.file",
           f"the current reaches {worst:.3g} m/s, not below vehicle.speed ({s.vehicle.speed:g} m/s); "
           "the vehicle could not hold its legs: use another file or a faster vehicle")


def _with_current_land(land: LandMask, current: CurrentField) -> LandMask:
    """``land`` plus the cells a gridded current marks as land (NaN in the data)."""
    mask_of = getattr(current, "land_mask", None)
    current_land = mask_of() if callable(mask_of) else None
    if current_land is None:
        return land
    ny, nx = land.shape
    x0, y0, x1, y1 = land.bounds
    xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    gx, gy = np.meshgrid(xs, ys)
    return LandMask(land.water & current_land.is_water(gx, gy), land.bounds)


def build_obstacles(
    s: Scenario, rng: np.random.Generator, land: LandMask, current: CurrentField
) -> tuple[ObstacleField, ObstacleField]:
    """The (static, moving) obstacle fields of ``s``."""
    o = s.obstacles
    horizon = _horizon(s)
    r_static, r_moving = rng.spawn(2)
    static: ObstacleField = NO_OBSTACLES
    moving: ObstacleField = NO_OBSTACLES
    if o.static_count:
        static = UncertainStaticObstacles.random(
            r_static, land, o.static_count,
            mean_radius=(o.static_radius_min, o.static_radius_max), sigma=o.static_sigma,
            time_scale=o.static_time_scale,
        )
    if o.moving_count:
        moving = MovingObstacles.random(
            r_moving, land, o.moving_count,
            radius=(o.moving_radius_min, o.moving_radius_max), current=current, horizon=horizon,
            dt=o.moving_dt, speed_sigma=o.moving_speed_sigma, time_scale=o.moving_time_scale,
            current_uncertainty=o.current_uncertainty, confidence=o.confidence,
        )
    return static, moving


def _horizon(s: Scenario) -> float:
    # Missions may run late; the network's drift is precomputed with margin.
    return 1.5 * s.mission.time_budget


def build_network(
    s: Scenario, rng: np.random.Generator, land: LandMask, current: CurrentField | None
) -> SensorNetwork:
    """The sensor network of ``s`` (explicit stations or random, eq. 2-4)."""
    n = s.network
    common = dict(
        land=land, start=s.start_index, goal=s.goal_index, current=current, horizon=_horizon(s),
        dt=n.drift_dt, mooring_time=n.mooring_time, mean_lifetime=n.mean_lifetime,
        sonar_sigma=n.sonar_sigma,
    )
    if n.stations:
        check_land(s, land)
        rows = np.array([[*list(r[:4]), r[4] if len(r) == 5 else np.nan] for r in n.stations])
        anchors, values, bounds = rows[:, :3], rows[:, 3].copy(), rows[:, 4].copy()
        missing = np.isnan(bounds)
        if missing.any():
            # Rows without a bound: drifting ones chosen like the random network's.
            others = [i for i in np.flatnonzero(missing) if i not in (s.start_index, s.goal_index)]
            k = round(n.drifting_fraction * len(others))
            pick = (rng.choice(np.asarray(others, dtype=int), size=k, replace=False) if k
                    else np.zeros(0, dtype=int))
            draws = np.abs(rng.normal(0.0, n.bound_sigma, rows.shape[0]))
            bounds[missing] = 0.0
            bounds[pick] = np.maximum(draws[pick], 1e-6)
        return SensorNetwork.from_anchors(rng, anchors, values, bounds, **common)  # type: ignore[arg-type]
    return SensorNetwork.random(
        rng, n_stations=n.n_stations, depth_max=s.area.depth, drifting_fraction=n.drifting_fraction,
        bound_sigma=n.bound_sigma, value_range=(n.value_min, n.value_max), **common,  # type: ignore[arg-type]
    )


def world_rng(seed: int) -> np.random.Generator:
    """The world's random stream for ``seed``: child 0 of ``SeedSequence(seed)``, the
    stream :func:`uuvplan.mission.run_mission` builds its world from (its children 1
    and 2 drive the two planning layers), so every command shows the same world."""
    return np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(1)[0])


def build_world(s: Scenario, rng: np.random.Generator | None = None) -> World:
    """The world of scenario ``s`` (the truth).

    ``rng`` defaults to :func:`world_rng` of ``s.seed`` (the mission's world).  It is split into
    independent streams for the coast, the current, the network and the
    obstacles, so e.g. adding an obstacle leaves the stations where they were.
    Same seed, same world.
    """
    if rng is None:
        rng = world_rng(s.seed)
    r_coast, r_current, r_network, r_obstacles = rng.spawn(4)
    land, anchor = build_land(s, r_coast)
    current = build_current(s, r_current, anchor)
    land = _with_current_land(land, current)
    _check(land.water_fraction >= 0.01, "coast.source",
           f"only {100 * land.water_fraction:.2g} % of the area is water (with the current's land); "
           "stations and obstacles need water: choose another coast, chart or area")
    network = build_network(s, r_network, land, current)
    static, moving = build_obstacles(s, r_obstacles, land, current)
    return World(
        network=network, current=current, land=land, static_obstacles=static,
        moving_obstacles=moving, anchor=anchor, depth_max=s.area.depth,
        sonar_range=s.vehicle.sonar_range, current_knowledge=s.vehicle.current_knowledge,
        name=s.name, metadata={"coast": s.coast.source, "seed": s.seed},
    )


# -- trials (paper Table II) ------------------------------------------------------------------
def _perturb_anchors(
    rng: np.random.Generator, anchors: np.ndarray, land: LandMask, sigma: float, sigma_z: float,
    depth: float, tries: int = 100,
) -> np.ndarray:
    out = anchors.copy()
    todo = np.arange(anchors.shape[0])
    for _ in range(tries):
        if todo.size == 0:
            break
        cand = anchors[todo] + rng.normal(0.0, 1.0, (todo.size, 3)) * [sigma, sigma, sigma_z]
        cand[:, 2] = np.clip(cand[:, 2], 0.0, depth)
        ok = land.is_water(cand[:, 0], cand[:, 1])
        out[todo[ok]] = cand[ok]
        todo = todo[~ok]
    if todo.size:
        log.info("perturb_network: %d station(s) kept in place (no water nearby)", todo.size)
    return out


def perturb_network(
    target: Scenario | World, rng: np.random.Generator, sigma: float, sigma_z: float | None = None
) -> Scenario | World:
    """The network's topology transformed by Gaussian noise (paper Table II trials).

    Every station is moved by ``N(0, sigma^2)`` [m] in x and y and
    ``N(0, sigma_z^2)`` in depth (default ``sigma * depth / max(width, height)``,
    so the shape of the volume is kept), re-drawn until it lies in water.

    For a :class:`Scenario` the result is a scenario with explicit stations
    ``[x, y, z, value, bound]`` (serialisable: a trial is a file); for a
    :class:`World` it is a world with the moved network (drift re-simulated
    with ``rng``; current, land and obstacles unchanged).
    """
    if not sigma >= 0:
        raise ScenarioError(f"sigma: must be >= 0 m, got {sigma}")
    if isinstance(target, Scenario):
        world = build_world(target)
        depth = target.area.depth
    else:
        world = target
        depth = world.depth_max
    net = world.network
    x0, y0, x1, y1 = world.bounds
    sz = sigma * depth / max(x1 - x0, y1 - y0) if sigma_z is None else sigma_z
    anchors = _perturb_anchors(rng, net.anchors, world.land, sigma, sz, depth)
    if isinstance(target, Scenario):
        rows = [[*map(float, anchors[i]), float(net.values[i]), float(net.bounds[i])] for i in range(net.n)]
        return target.replace(network={"stations": rows, "n_stations": net.n})
    new_net = SensorNetwork.from_anchors(
        rng, anchors, net.values, net.bounds, land=world.land, start=net.start, goal=net.goal,
        current=world.current, horizon=net.horizon, dt=float(net.times[1] - net.times[0]) if net.times.size > 1 else 60.0,
        mooring_time=net.mooring_time, mean_lifetime=net.mean_lifetime, sonar_sigma=net.sonar_sigma,
    )
    return dataclasses.replace(world, network=new_net)


def scenario_summary(s: Scenario, world: World | None = None) -> str:
    """A few human-readable lines describing ``s`` (and its built ``world``)."""
    a, n, c, o, v, m, p = s.area, s.network, s.current, s.obstacles, s.vehicle, s.mission, s.planner
    lines = [
        f"name      {s.name} (seed {s.seed})",
        f"area      {a.width:g} m x {a.height:g} m x {a.depth:g} m, map {a.nx} x {a.ny} cells",
        f"coast     {s.coast.source}",
    ]
    if world is not None:
        lines[-1] += f" (water {100 * world.land.water_fraction:.1f} %)"
        if world.anchor is not None:
            lines[-1] += f", origin lon {world.anchor.lon:g} lat {world.anchor.lat:g}"
    stations = f"{len(n.stations)} explicit" if n.stations else f"{n.n_stations} random"
    lines.append(f"network   {stations} stations, start {n.start}, goal {n.goal}")
    if world is not None:
        net = world.network
        alive_end = int(net.alive(m.time_budget).sum())
        lines[-1] += (f"; {int(net.drifting.sum())} drifting, total value {net.values.sum():g}, "
                      f"{alive_end} alive at T_M")
    vort = "2..5 random" if c.n_vortices == 0 else str(c.n_vortices)
    cur = {"vortex": f"vortex ({vort} vortices)", "uniform": f"uniform ({c.u:g}, {c.v:g}) m/s",
           "none": "none", "netcdf": f"netcdf ({c.file})"}.get(c.kind, c.kind)
    if world is not None and c.kind == "vortex":
        count = getattr(world.current, "count", None)
        if count is None and hasattr(world.current, "fields"):
            count = getattr(world.current.fields[0], "count", None)
        if count is not None:
            cur = f"vortex ({count} vortices)"
    lines.append(f"current   {cur}")
    lines.append(f"obstacles {o.static_count} static, {o.moving_count} moving")
    lines.append(f"vehicle   {v.speed:g} m/s, surge <= {v.surge_max:g} m/s, |sway| <= {v.sway_max:g} m/s, "
                 f"|yaw rate| <= {v.yaw_rate_max:g} deg/s, sonar {v.sonar_range:g} m")
    lines.append(f"mission   T_M {m.time_budget:g} s, capture radius {m.capture_radius:g} m, "
                 f"reserve {m.reserve:g} s")
    lines.append(f"planners  global {p.global_method}, local {p.local_method}")
    return "\n".join(lines)

"""Leg problem files (``LEG.json``) for ``uuvplan path solve``; the schema is in docs/path.md.

Every malformed entry raises :class:`uuvplan.errors.DataFormatError` with a
one-line message naming the key and the fix.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.env.currents import CurrentField, CurrentSum, LambOseenVortex, UniformCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import NO_OBSTACLES, ObstacleField, StaticCircles
from uuvplan.errors import DataFormatError, UuvplanError

from .problem import PAPER_SPEED, LegProblem, VehicleLimits

#: Land raster cell [m] for a leg file's polygons (at most 1000 cells a side).
LAND_CELL = 10.0
#: Ranges outside which a leg cannot be meaningful or would not fit in memory.
MAX_COORD = 1e7  # |x|, |y| [m] (a UUV leg is at most ~1000 km)
MAX_SPAN = 1e6  # bounds width and height [m]
MIN_SPAN = 10.0  # bounds width and height [m]
MAX_DEPTH = 11_000.0  # z [m] (the deepest ocean)
MAX_T0 = 1e9  # start time [s] (~30 years)
MAX_SPEED = 30.0  # through-water speed, surge, sway [m/s]
MIN_SPEED = 0.1  # through-water speed [m/s]: slower, a leg takes weeks and the planner's samples explode
MAX_CURRENT = 10.0  # uniform component / vortex peak [m/s] (fastest tidal races ~10 m/s)
MAX_ITEMS = 10_000  # land polygons
MAX_OBSTACLES = 100  # the planners' cost grows with obstacles x samples x population (~15 s at 100)
MIN_LEG = 1.0  # horizontal start-goal distance [m] of a leg that is not a point
MAX_VERTICES = 100_000  # land vertices in all
MAX_FILE_BYTES = 16_000_000
#: Peak tangential speed of a Lamb-Oseen vortex per unit S / l (see LambOseenVortex).
_LAMB_OSEEN_PEAK = 0.10157

#: Largest turn-round room [m] a leg file may ask for.
MAX_EXIT_RADIUS = 10_000.0
_KEYS = {"start", "goal", "t0", "through_water_speed", "limits", "current", "land", "obstacles", "bounds",
         "exit_radius"}


def _short(value: Any) -> str:
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        return f"an integer of {len(str(abs(value)))} digits"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _num(value: Any, key: str, positive: bool = False, limit: float | None = None) -> float:
    """``value`` as a finite float (``positive``: > 0; ``limit``: ``|value| <= limit``)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DataFormatError(f"key '{key}' must be a finite number, got {_short(value)}")
    if isinstance(value, int) and abs(value) > 2**63:
        # float() of a huge JSON integer overflows; no key of a leg needs one.
        raise DataFormatError(f"key '{key}' is out of range, got {_short(value)}")
    if not math.isfinite(value):
        raise DataFormatError(f"key '{key}' must be a finite number, got {_short(value)}")
    if positive and value <= 0:
        raise DataFormatError(f"key '{key}' must be > 0, got {_short(value)}")
    if limit is not None and abs(value) > limit:
        raise DataFormatError(f"key '{key}' must be within +-{limit:g}, got {value:g}")
    return float(value)


def _list(value: Any, key: str, what: str, limit: int = MAX_ITEMS) -> list[Any]:
    if not isinstance(value, list):
        raise DataFormatError(f"key '{key}' must be {what}")
    if len(value) > limit:
        raise DataFormatError(f"key '{key}' has {len(value)} entries; at most {limit}")
    return value


def _point(value: Any, key: str) -> list[float]:
    if not isinstance(value, list) or len(value) not in (2, 3):
        raise DataFormatError(f"key '{key}' must be [x, y, z] in metres, got {value!r}")
    pt = [_num(v, f"{key}[{i}]", limit=MAX_COORD) for i, v in enumerate(value)]
    pt += [0.0] * (3 - len(pt))
    if not 0.0 <= pt[2] <= MAX_DEPTH:
        raise DataFormatError(f"key '{key}[2]' is a depth and must be in 0..{MAX_DEPTH:g} m, got {pt[2]:g}")
    return pt


def _limits(value: Any) -> VehicleLimits | None:
    if value is None:
        return None
    if not isinstance(value, dict):
        raise DataFormatError("key 'limits' must be an object {surge, sway, yaw_rate} or null")
    unknown = set(value) - {"surge", "sway", "yaw_rate"}
    if unknown:
        raise DataFormatError(f"key 'limits.{sorted(unknown)[0]}' is unknown; use surge, sway, yaw_rate")
    d = VehicleLimits()
    return VehicleLimits(
        surge_max=_num(value.get("surge", d.surge_max), "limits.surge", positive=True, limit=MAX_SPEED),
        sway_max=_num(value.get("sway", d.sway_max), "limits.sway", positive=True, limit=MAX_SPEED),
        yaw_rate_max=math.radians(
            _num(value.get("yaw_rate", math.degrees(d.yaw_rate_max)), "limits.yaw_rate", positive=True,
                 limit=360.0)
        ),
    )


def _current(value: Any) -> CurrentField:
    _list(value, "current", "a list of components (uniform / lamb_oseen)", limit=100)
    parts: list[CurrentField] = []
    for i, comp in enumerate(value):
        key = f"current[{i}]"
        if not isinstance(comp, dict) or "type" not in comp:
            raise DataFormatError(f"key '{key}' must be an object with a 'type'")
        kind = comp["type"]
        if kind == "uniform":
            parts.append(UniformCurrent(_num(comp.get("u", 0.0), f"{key}.u", limit=MAX_CURRENT),
                                        _num(comp.get("v", 0.0), f"{key}.v", limit=MAX_CURRENT)))
        elif kind == "lamb_oseen":
            for name in ("x", "y", "radius", "strength"):
                if name not in comp:
                    raise DataFormatError(f"key '{key}.{name}' is missing (lamb_oseen needs x, y, radius, strength)")
            radius = _num(comp["radius"], f"{key}.radius", positive=True, limit=MAX_SPAN)
            strength = _num(comp["strength"], f"{key}.strength")
            peak = _LAMB_OSEEN_PEAK * abs(strength) / radius
            if peak > MAX_CURRENT:
                raise DataFormatError(
                    f"key '{key}.strength' gives a peak speed of {peak:.3g} m/s (0.10157 S / radius); "
                    f"at most {MAX_CURRENT:g} m/s"
                )
            parts.append(
                LambOseenVortex(
                    _num(comp["x"], f"{key}.x", limit=MAX_COORD),
                    _num(comp["y"], f"{key}.y", limit=MAX_COORD),
                    radius,
                    strength,
                )
            )
        else:
            raise DataFormatError(f"key '{key}.type' must be 'uniform' or 'lamb_oseen', got {kind!r}")
    if not parts:
        return UniformCurrent(0.0, 0.0)
    return parts[0] if len(parts) == 1 else CurrentSum(tuple(parts))


def _bounds(value: Any) -> tuple[float, float, float, float]:
    ok = (
        isinstance(value, list)
        and len(value) == 2
        and all(isinstance(v, list) and len(v) == 2 for v in value)
    )
    if not ok:
        raise DataFormatError("key 'bounds' must be [[xmin, ymin], [xmax, ymax]] in metres")
    (x0, y0), (x1, y1) = ([_num(c, "bounds", limit=MAX_COORD) for c in v] for v in value)
    if not (x1 > x0 and y1 > y0):
        raise DataFormatError("key 'bounds' needs xmax > xmin and ymax > ymin")
    if max(x1 - x0, y1 - y0) > MAX_SPAN:
        raise DataFormatError(f"key 'bounds' spans more than {MAX_SPAN:g} m; plan shorter legs")
    if min(x1 - x0, y1 - y0) < MIN_SPAN:
        raise DataFormatError(f"key 'bounds' must span at least {MIN_SPAN:g} m each way")
    return (x0, y0, x1, y1)


def _land(value: Any, bounds: tuple[float, float, float, float]) -> LandMask | None:
    if value is None or value == []:
        return None
    _list(value, "land", "a list of polygons [[x, y], ...]")
    polys = []
    vertices = 0
    for i, poly in enumerate(value):
        key = f"land[{i}]"
        if not isinstance(poly, list) or len(poly) < 3:
            raise DataFormatError(f"key '{key}' must be a polygon of at least 3 [x, y] vertices")
        vertices += len(poly)
        if vertices > MAX_VERTICES:
            raise DataFormatError(f"key '{key}': more than {MAX_VERTICES} land vertices in all; simplify the polygons")
        pts = []
        for j, v in enumerate(poly):
            if not isinstance(v, list) or len(v) != 2:
                raise DataFormatError(f"key '{key}[{j}]' must be an [x, y] vertex")
            pts.append([_num(c, f"{key}[{j}]", limit=MAX_COORD) for c in v])
        polys.append(np.asarray(pts))
    w, h = bounds[2] - bounds[0], bounds[3] - bounds[1]
    shape = (min(1000, max(10, math.ceil(h / LAND_CELL))), min(1000, max(10, math.ceil(w / LAND_CELL))))
    return LandMask.from_polygons(polys, bounds, shape)


def _obstacles(value: Any) -> ObstacleField:
    if value is None or value == []:
        return NO_OBSTACLES
    _list(value, "obstacles", "a list of circles {x, y, radius}", limit=MAX_OBSTACLES)
    xs, ys, rs = [], [], []
    for i, ob in enumerate(value):
        key = f"obstacles[{i}]"
        if not isinstance(ob, dict):
            raise DataFormatError(f"key '{key}' must be an object {{x, y, radius}}")
        for name in ("x", "y", "radius"):
            if name not in ob:
                raise DataFormatError(f"key '{key}.{name}' is missing")
        xs.append(_num(ob["x"], f"{key}.x", limit=MAX_COORD))
        ys.append(_num(ob["y"], f"{key}.y", limit=MAX_COORD))
        rs.append(_num(ob["radius"], f"{key}.radius", positive=True, limit=MAX_SPAN))
    return StaticCircles(np.array(xs), np.array(ys), np.array(rs))


def _t0(value: Any) -> float:
    t0 = _num(value, "t0")
    if not 0.0 <= t0 <= MAX_T0:
        raise DataFormatError(f"key 't0' must be a time in 0..{MAX_T0:g} s, got {t0:g}")
    return t0


def _speed(value: Any) -> float:
    speed = _num(value, "through_water_speed", positive=True)
    if not MIN_SPEED <= speed <= MAX_SPEED:
        raise DataFormatError(
            f"key 'through_water_speed' must be in {MIN_SPEED:g}..{MAX_SPEED:g} m/s, got {speed:g}"
        )
    return speed


def leg_from_dict(data: Any, source: str = "leg file") -> LegProblem:
    """Build a :class:`LegProblem` from the parsed JSON of a leg file (schema: docs/path.md)."""
    if not isinstance(data, dict):
        raise DataFormatError(f"{source}: the top level must be a JSON object")
    unknown = set(data) - _KEYS
    if unknown:
        raise DataFormatError(f"{source}: key '{sorted(unknown)[0]}' is unknown; allowed: {sorted(_KEYS)}")
    for key in ("start", "goal", "bounds"):
        if key not in data:
            raise DataFormatError(f"{source}: key '{key}' is missing")
    try:
        bounds = _bounds(data["bounds"])
        start = _point(data["start"], "start")
        goal = _point(data["goal"], "goal")
        land = _land(data.get("land"), bounds)
        for key, pt in (("start", start), ("goal", goal)):
            inside = bounds[0] <= pt[0] <= bounds[2] and bounds[1] <= pt[1] <= bounds[3]
            if not inside:
                raise DataFormatError(f"key '{key}' lies outside 'bounds'")
            if land is not None and not bool(land.is_water(pt[0], pt[1])):
                raise DataFormatError(f"key '{key}' lies on land; move it into water")
        gap = math.hypot(goal[0] - start[0], goal[1] - start[1])
        if 0.0 < gap < MIN_LEG:
            raise DataFormatError(f"key 'goal' is {gap:.3g} m from 'start'; a leg is at least "
                                  f"{MIN_LEG:g} m long (or goal = start)")
        return LegProblem(
            start=np.array(start),
            goal=np.array(goal),
            t0=_t0(data.get("t0", 0.0)),
            speed=_speed(data.get("through_water_speed", PAPER_SPEED)),
            current=_current(data.get("current", [])),
            land=land,
            obstacles=_obstacles(data.get("obstacles")),
            limits=_limits(data["limits"]) if "limits" in data else VehicleLimits(),
            bounds=bounds,
            exit_radius=None if data.get("exit_radius") is None else _num(data["exit_radius"], "exit_radius", positive=True,
                                                                         limit=MAX_EXIT_RADIUS),
        )
    except DataFormatError as exc:
        raise DataFormatError(f"{source}: {exc}") from None
    except UuvplanError as exc:
        raise DataFormatError(f"{source}: {exc}") from None


def load_leg(path: str | Path) -> LegProblem:
    """Read a leg file (JSON, schema in docs/path.md)."""
    p = Path(path)
    try:
        if not p.is_file():
            what = "no such file" if not p.exists() else "not a regular file"
            raise DataFormatError(f"{p}: {what}; give the path of a LEG.json file")
        if p.stat().st_size > MAX_FILE_BYTES:
            raise DataFormatError(f"{p}: larger than {MAX_FILE_BYTES} bytes; not a leg file")
        raw = p.read_bytes()
    except OSError as exc:
        raise DataFormatError(f"{p}: cannot read the leg file ({exc.strerror})") from None
    try:
        # JSON is UTF-8 (RFC 8259 sec. 8.1); a byte-order mark is tolerated.
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataFormatError(f"{p}: not UTF-8 text (byte {raw[exc.start]:#04x} at offset {exc.start}); "
                              "save the leg file as UTF-8") from None
    try:
        data = json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise DataFormatError(f"{p}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    except RecursionError:
        raise DataFormatError(f"{p}: arrays or objects nested too deeply; a leg file nests at most 4 levels") from None
    except ValueError as exc:  # NaN/Infinity (not JSON), or an integer too long to convert
        msg = str(exc).splitlines()[0] if str(exc) else "unreadable number"
        if "integer string conversion" in msg:
            msg = "an integer with thousands of digits; write a number of sensible size"
        raise DataFormatError(f"{p}: invalid JSON: {msg[:120]}") from None
    return leg_from_dict(data, str(p))


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number (RFC 8259); write a finite number")

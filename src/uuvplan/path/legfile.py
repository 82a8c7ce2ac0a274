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

_KEYS = {"start", "goal", "t0", "through_water_speed", "limits", "current", "land", "obstacles", "bounds"}


def _num(value: Any, key: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise DataFormatError(f"key '{key}' must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise DataFormatError(f"key '{key}' must be > 0, got {value!r}")
    return float(value)


def _point(value: Any, key: str) -> list[float]:
    if not isinstance(value, list) or len(value) not in (2, 3):
        raise DataFormatError(f"key '{key}' must be [x, y, z] in metres, got {value!r}")
    pt = [_num(v, f"{key}[{i}]") for i, v in enumerate(value)]
    return pt + [0.0] * (3 - len(pt))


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
        surge_max=_num(value.get("surge", d.surge_max), "limits.surge", positive=True),
        sway_max=_num(value.get("sway", d.sway_max), "limits.sway", positive=True),
        yaw_rate_max=math.radians(
            _num(value.get("yaw_rate", math.degrees(d.yaw_rate_max)), "limits.yaw_rate", positive=True)
        ),
    )


def _current(value: Any) -> CurrentField:
    if not isinstance(value, list):
        raise DataFormatError("key 'current' must be a list of components (uniform / lamb_oseen)")
    parts: list[CurrentField] = []
    for i, comp in enumerate(value):
        key = f"current[{i}]"
        if not isinstance(comp, dict) or "type" not in comp:
            raise DataFormatError(f"key '{key}' must be an object with a 'type'")
        kind = comp["type"]
        if kind == "uniform":
            parts.append(UniformCurrent(_num(comp.get("u", 0.0), f"{key}.u"), _num(comp.get("v", 0.0), f"{key}.v")))
        elif kind == "lamb_oseen":
            for name in ("x", "y", "radius", "strength"):
                if name not in comp:
                    raise DataFormatError(f"key '{key}.{name}' is missing (lamb_oseen needs x, y, radius, strength)")
            parts.append(
                LambOseenVortex(
                    _num(comp["x"], f"{key}.x"),
                    _num(comp["y"], f"{key}.y"),
                    _num(comp["radius"], f"{key}.radius", positive=True),
                    _num(comp["strength"], f"{key}.strength"),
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
    (x0, y0), (x1, y1) = ([_num(c, "bounds") for c in v] for v in value)
    if not (x1 > x0 and y1 > y0):
        raise DataFormatError("key 'bounds' needs xmax > xmin and ymax > ymin")
    return (x0, y0, x1, y1)


def _land(value: Any, bounds: tuple[float, float, float, float]) -> LandMask | None:
    if value is None or value == []:
        return None
    if not isinstance(value, list):
        raise DataFormatError("key 'land' must be a list of polygons [[x, y], ...]")
    polys = []
    for i, poly in enumerate(value):
        key = f"land[{i}]"
        if not isinstance(poly, list) or len(poly) < 3:
            raise DataFormatError(f"key '{key}' must be a polygon of at least 3 [x, y] vertices")
        pts = []
        for j, v in enumerate(poly):
            if not isinstance(v, list) or len(v) != 2:
                raise DataFormatError(f"key '{key}[{j}]' must be an [x, y] vertex")
            pts.append([_num(c, f"{key}[{j}]") for c in v])
        polys.append(np.asarray(pts))
    w, h = bounds[2] - bounds[0], bounds[3] - bounds[1]
    shape = (min(1000, max(10, math.ceil(h / LAND_CELL))), min(1000, max(10, math.ceil(w / LAND_CELL))))
    return LandMask.from_polygons(polys, bounds, shape)


def _obstacles(value: Any) -> ObstacleField:
    if value is None or value == []:
        return NO_OBSTACLES
    if not isinstance(value, list):
        raise DataFormatError("key 'obstacles' must be a list of circles {x, y, radius}")
    xs, ys, rs = [], [], []
    for i, ob in enumerate(value):
        key = f"obstacles[{i}]"
        if not isinstance(ob, dict):
            raise DataFormatError(f"key '{key}' must be an object {{x, y, radius}}")
        for name in ("x", "y", "radius"):
            if name not in ob:
                raise DataFormatError(f"key '{key}.{name}' is missing")
        xs.append(_num(ob["x"], f"{key}.x"))
        ys.append(_num(ob["y"], f"{key}.y"))
        rs.append(_num(ob["radius"], f"{key}.radius", positive=True))
    return StaticCircles(np.array(xs), np.array(ys), np.array(rs))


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
        return LegProblem(
            start=np.array(start),
            goal=np.array(goal),
            t0=_num(data.get("t0", 0.0), "t0"),
            speed=_num(data.get("through_water_speed", PAPER_SPEED), "through_water_speed", positive=True),
            current=_current(data.get("current", [])),
            land=land,
            obstacles=_obstacles(data.get("obstacles")),
            limits=_limits(data["limits"]) if "limits" in data else VehicleLimits(),
            bounds=bounds,
        )
    except DataFormatError as exc:
        raise DataFormatError(f"{source}: {exc}") from None
    except UuvplanError as exc:
        raise DataFormatError(f"{source}: {exc}") from None


def load_leg(path: str | Path) -> LegProblem:
    """Read a leg file (JSON, schema in docs/path.md)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise DataFormatError(f"{p}: cannot read the leg file ({exc.strerror})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataFormatError(f"{p}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    return leg_from_dict(data, str(p))

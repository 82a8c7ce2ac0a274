"""The validated reader of ``mission.json`` (a saved :class:`~uuvplan.mission.MissionResult`).

:func:`read_mission_file` reads the file with :func:`uuvplan.jsonio.read_json` (UTF-8
only, strict JSON, bounded size and nesting) and :func:`check_mission_dict` checks every
field that reports and exports read against a strict schema: integers are JSON integers
(not ``true``, not ``2.0``, not ``"2"``), numbers are JSON numbers within physical
bounds, lists have the lengths their rows need, station indices exist.  A problem is one
:class:`~uuvplan.errors.DataFormatError` naming the file, the JSON path of the field
(``visits[3].station``) and what it must be; nothing downstream then meets a string
where it expects a number.

Float fields that the mission loop may leave non-finite are written by
:meth:`MissionResult.to_dict` as ``"inf"`` / ``"-inf"`` or ``null`` (NaN); the schema
accepts those spellings where they can occur (*float-like*) and converts them to floats,
and requires finite numbers where a position, a time or the budget is meant.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from uuvplan.errors import DataFormatError
from uuvplan.jsonio import parse_json, read_json

#: What to do about a bad mission.json (appended to every message).
FIX = "give the mission.json that `uuvplan mission --out DIR` wrote (or run the mission again)"

#: Largest mission.json read [bytes] (a 4 h mission writes a few MiB).
MAX_BYTES = 512 * 2**20

#: Largest nesting depth of a mission.json (records nest 5 deep; options a little more).
MAX_DEPTH = 32

#: Bound of local coordinates [m]: 10,000 km from the origin is off any UUV mission area.
MAX_COORD = 1.0e7

#: Bound of mission times and the budget [s] (30 years).
MAX_TIME = 1.0e9

#: Largest station index (the scenario allows 10,000 stations).
MAX_STATION = 10**6


_NUMBER = (int, float)
_BIG = 10**300  # integers below it convert to float without overflow


class _Bad(Exception):
    """A schema violation at a JSON path (turned into a DataFormatError by the caller)."""

    def __init__(self, where: str, problem: str) -> None:
        super().__init__(f"{where}: {problem}")


Check = Callable[[Any, str], Any]


def _kind(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true/false"
    if isinstance(v, str):
        return f"the string {v[:20]!r}"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, dict):
        return "an object"
    return f"{v!r}"[:30]


def integer(lo: int, hi: int) -> Check:
    """A JSON integer in ``lo..hi``."""

    def check(v: Any, at: str) -> int:
        if type(v) is not int:
            raise _Bad(at, f"must be an integer, got {_kind(v)}")
        if not lo <= v <= hi:
            raise _Bad(at, f"must be in {lo}..{hi}, got {v}")
        return v

    return check


def number(lo: float = -math.inf, hi: float = math.inf) -> Check:
    """A finite JSON number in ``[lo, hi]`` (converted to float)."""

    def check(v: Any, at: str) -> float:
        if type(v) not in (int, float):
            raise _Bad(at, f"must be a number, got {_kind(v)}")
        try:
            x = float(v)
        except OverflowError:
            raise _Bad(at, "is too large a number") from None
        if not (math.isfinite(x) and lo <= x <= hi):
            raise _Bad(at, f"must be a finite number in [{lo:g}, {hi:g}], got {x:g}")
        return v  # as written: a round trip keeps 100 an int

    check.bounds = (lo, hi)  # type: ignore[attr-defined]  # for listof's fast path
    return check


def floatlike(v: Any, at: str) -> float:
    """A number, ``"inf"``/``"-inf"`` or ``null`` (NaN), as written by ``to_dict``."""
    if v is None:
        return math.nan
    if v == "inf" or v == "-inf":
        return float(v)
    if type(v) not in (int, float):
        raise _Bad(at, f"must be a number, got {_kind(v)}")
    try:
        float(v)
    except OverflowError:
        raise _Bad(at, "is too large a number") from None
    return v  # as written: a round trip keeps 100 an int


def optional(check: Check) -> Check:
    """``null`` or what ``check`` accepts."""

    def opt(v: Any, at: str) -> Any:
        return None if v is None else check(v, at)

    return opt


def optional_float(v: Any, at: str) -> float | None:
    """``null`` stays None; else :func:`floatlike`."""
    return None if v is None else floatlike(v, at)


def boolean(v: Any, at: str) -> bool:
    """``true`` or ``false``."""
    if not isinstance(v, bool):
        raise _Bad(at, f"must be true or false, got {_kind(v)}")
    return v


def text(v: Any, at: str) -> str:
    """A string."""
    if not isinstance(v, str):
        raise _Bad(at, f"must be a string, got {_kind(v)}")
    return v


def anything(v: Any, at: str) -> Any:
    """Any JSON value (already bounded by the reader)."""
    return v


def listof(check: Check, length: int | None = None, min_len: int = 0) -> Check:
    """A list whose items pass ``check`` (``length``: exactly that many items)."""
    bounds = getattr(check, "bounds", None)

    def lst(v: Any, at: str) -> list[Any]:
        if not isinstance(v, list):
            raise _Bad(at, f"must be a list, got {_kind(v)}")
        if length is not None and len(v) != length:
            raise _Bad(at, f"must have {length} entries, got {len(v)}")
        if len(v) < min_len:
            raise _Bad(at, f"must have at least {min_len} entries, got {len(v)}")
        # Fast paths for the long numeric series of a trace; when they fail, the per-item
        # check below names the first bad item.  (An integer beyond float range fails
        # both: the bounds are floats, and floatlike's fast path stops at _BIG.)
        if check is floatlike and all(type(x) is float or (type(x) is int and -_BIG < x < _BIG) for x in v):
            return v
        if bounds is not None:
            lo, hi = bounds
            if all(type(x) in _NUMBER and lo <= x <= hi for x in v):  # NaN fails lo <= x
                return v
        return [check(x, f"{at}[{i}]") for i, x in enumerate(v)]

    return lst


def mapping(check: Check) -> Check:
    """An object of string keys whose values pass ``check``."""

    def obj(v: Any, at: str) -> dict[str, Any]:
        if not isinstance(v, dict):
            raise _Bad(at, f"must be an object, got {_kind(v)}")
        return {k: check(x, f"{at}.{k}") for k, x in v.items()}

    return obj


COORD = number(-MAX_COORD, MAX_COORD)
TIME = number(-MAX_TIME, MAX_TIME)
XYZ = listof(COORD, 3)
NODE = integer(-1, MAX_STATION)  # -1: the vehicle's own position (a re-plan between stations)
STATION = integer(0, MAX_STATION)
FLOATS = listof(floatlike)

#: Field checks per record (the dataclass names its required fields).
RECORD_FIELDS: dict[str, dict[str, Check]] = {
    "GlobalPlanRecord": {
        "index": integer(0, 10**9), "t": TIME, "from_station": NODE, "route": listof(NODE),
        "route_time": floatlike, "available_time": floatlike, "value": floatlike,
        "n_stations": integer(0, MAX_STATION), "cost": floatlike, "cpu_time": floatlike,
        "method": text, "reason": text, "history": FLOATS, "exact_value": optional_float,
        "exact_gap": optional_float, "executed_legs": integer(0, 10**9),
    },
    "LocalPlanRecord": {
        "leg": integer(0, 10**9), "from_station": NODE, "to_station": NODE, "t0": TIME,
        "kind": text, "reason": text, "points": listof(XYZ), "times": FLOATS,
        "time": floatlike, "length": floatlike, "feasible": boolean,
        "penalties": mapping(floatlike), "kinematics": mapping(FLOATS), "history": FLOATS,
        "cpu_time": floatlike, "method": text,
    },
    "LegRecord": {
        "index": integer(0, 10**9), "from_station": NODE, "to_station": NODE,
        "t_start": TIME, "t_end": TIME, "expected_time": floatlike, "actual_time": floatlike,
        "refinements": integer(0, 10**9), "reached": boolean, "outcome": text,
    },
    "VisitRecord": {
        "station": STATION, "t": TIME, "position": XYZ, "distance": floatlike,
        "value": number(-1e12, 1e12),
    },
    "CollisionRecord": {"t": TIME, "position": XYZ, "kind": text, "depth": floatlike},
    "ViolationRecord": {
        "quantity": text, "t_start": TIME, "t_end": TIME, "value": floatlike,
        "limit": floatlike, "position": XYZ, "leg": integer(-1, 10**9),
        "segments": integer(1, 10**12),
    },
}  # fmt: skip

_RECORD_LISTS = {
    "global_plans": "GlobalPlanRecord",
    "local_plans": "LocalPlanRecord",
    "legs": "LegRecord",
    "visits": "VisitRecord",
    "collisions": "CollisionRecord",
    "violations": "ViolationRecord",
}


def _anchor(v: Any, at: str) -> dict[str, Any] | None:
    if v is None:
        return None
    if not isinstance(v, dict):
        raise _Bad(at, f"must be an object with lon and lat, got {_kind(v)}")
    for key, lim in (("lon", 180.0), ("lat", 90.0)):
        if key not in v:
            raise _Bad(at, f"needs '{key}' (degrees)")
        number(-lim, lim)(v[key], f"{at}.{key}")
    return dict(v)


def _seed_sequence(v: Any, at: str) -> dict[str, Any] | None:
    """``{"entropy": int, "spawn_key": [int, ...]}`` of a mission seeded by a SeedSequence."""
    if v is None:
        return None
    if not isinstance(v, dict) or set(v) != {"entropy", "spawn_key"}:
        raise _Bad(at, f"must be an object with exactly 'entropy' and 'spawn_key', got {_kind(v)}")
    return {"entropy": integer(0, 2**128)(v["entropy"], f"{at}.entropy"),
            "spawn_key": listof(integer(0, 2**32))(v["spawn_key"], f"{at}.spawn_key")}


def _area_bounds(v: Any, at: str) -> list[float]:
    bounds = listof(COORD)(v, at)
    if bounds and len(bounds) != 4:
        raise _Bad(at, f"must be [xmin, ymin, xmax, ymax], got {len(bounds)} numbers")
    return bounds


def _events(v: Any, at: str) -> list[dict[str, Any]]:
    def event(e: Any, where: str) -> dict[str, Any]:
        if not isinstance(e, dict):
            raise _Bad(where, f"must be an object, got {_kind(e)}")
        out = dict(e)
        if "event" in e:
            text(e["event"], f"{where}.event")
        if "station" in e:
            NODE(e["station"], f"{where}.station")
        if "t" in e:
            out["t"] = TIME(e["t"], f"{where}.t")
        return out

    return listof(event)(v, at)


def _trajectory(v: Any, at: str) -> list[list[float]]:
    rows = listof(listof(number(-MAX_COORD, MAX_COORD), 4), min_len=1)(v, at)
    for i in range(1, len(rows)):
        if rows[i][0] < rows[i - 1][0]:
            raise _Bad(f"{at}[{i}][0]", f"times must not decrease ({rows[i][0]:g} after {rows[i - 1][0]:g})")
    return rows


def _executed(v: Any, at: str) -> dict[str, list[float]]:
    series = mapping(FLOATS)(v, at)
    lengths = {len(s) for s in series.values()}
    if len(lengths) > 1:
        raise _Bad(at, f"every series must have the same length, got lengths {sorted(lengths)}")
    return series


def _stations(v: Any, at: str) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise _Bad(at, f"must be an object, got {_kind(v)}")
    out = dict(v)
    n = None
    if "anchors" in v:
        out["anchors"] = listof(XYZ)(v["anchors"], f"{at}.anchors")
        n = len(out["anchors"])
    if "positions" in v:
        out["positions"] = listof(XYZ)(v["positions"], f"{at}.positions")
    per_station: dict[str, Check] = {
        "values": number(-1e12, 1e12), "drifting": boolean, "drift_bounds": floatlike,
        "death_times": floatlike,
    }  # fmt: skip
    for key, check in per_station.items():
        if key in v:
            items = listof(check)(v[key], f"{at}.{key}")
            if n is not None and len(items) != n:
                raise _Bad(f"{at}.{key}", f"needs {n} entries (one per anchor), got {len(items)}")
            out[key] = items
    top = MAX_STATION if n is None else max(n - 1, 0)
    for key in ("start", "goal"):
        if v.get(key) is not None:
            out[key] = integer(0, top)(v[key], f"{at}.{key}")
    return out


TOP_FIELDS: dict[str, Check] = {
    "scenario_name": text,
    "seed": optional(integer(0, 2**128)),
    "seed_sequence": _seed_sequence,
    "options": mapping(anything),
    "budget": number(1e-9, MAX_TIME),
    "trajectory": _trajectory,
    "residual_time": TIME,
    "reached_goal": boolean,
    "success": boolean,
    "message": text,
    "total_value": number(-1e12, 1e12),
    "planning_cpu_time": floatlike,
    "wall_time": floatlike,
    "stations": _stations,
    "final_cost": optional_float,
    "anchor": _anchor,
    "area_bounds": _area_bounds,
    "events": _events,
    "executed": _executed,
    "limits": mapping(anything),
    "scenario": optional(text),
    "bathymetry": optional(mapping(anything)),
    "finished": boolean,
    "schema_version": integer(0, 10**6),
}


def _record(name: str, required: set[str], v: Any, at: str) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise _Bad(at, f"must be an object, got {_kind(v)}")
    checks = RECORD_FIELDS[name]
    unknown = sorted(set(v) - set(checks))
    if unknown:
        raise _Bad(at, f"unknown keys {unknown}")
    missing = sorted(required - set(v))
    if missing:
        raise _Bad(at, f"missing keys {missing}")
    return {k: checks[k](x, f"{at}.{k}") for k, x in v.items()}


def check_mission_dict(
    data: Any, name: str = "mission result", required: dict[str, set[str]] | None = None
) -> dict[str, Any]:
    """Validate a mission result dict and return it with typed values (see the module doc).

    Parameters
    ----------
    data : object
        The parsed JSON.
    name : str
        The file name (or "mission result"), for the messages.
    required : dict, optional
        Required keys per record name and ``"MissionResult"`` (from the dataclasses;
        :meth:`MissionResult.from_dict` passes them).

    Raises
    ------
    DataFormatError
        One line: ``NAME: PATH: what it must be; how to fix``.
    """
    required = required or {}
    try:
        if not isinstance(data, dict):
            raise DataFormatError(f"{name}: not a uuvplan mission result (a JSON object), got "
                                  f"{_kind(data)}; {FIX}")  # fmt: skip
        out: dict[str, Any] = {}
        top_required = required.get("MissionResult", set())
        missing = sorted(top_required - set(data))
        if missing:
            shown = ", ".join(missing[:4]) + (f" and {len(missing) - 4} more" if len(missing) > 4 else "")
            raise DataFormatError(f"{name}: not a uuvplan mission result (missing keys {shown}); {FIX}")
        for key, value in data.items():
            if key in _RECORD_LISTS:
                rec = _RECORD_LISTS[key]
                need = required.get(rec, set())
                out[key] = listof(functools.partial(_record, rec, need))(value, key)
            elif key in TOP_FIELDS:
                out[key] = TOP_FIELDS[key](value, key)
            else:
                raise _Bad(key, "is not a mission result key")
        _consistent(out)
    except _Bad as bad:
        raise DataFormatError(f"{name}: {bad}; {FIX}") from None
    return out


def _consistent(d: dict[str, Any]) -> None:
    """Cross-field rules: station indices exist; ``success`` agrees with the trace."""
    stations = d.get("stations") or {}
    n = len(stations["anchors"]) if "anchors" in stations else None
    if n is not None:
        for i, visit in enumerate(d.get("visits", [])):
            if visit["station"] >= n:
                raise _Bad(f"visits[{i}].station", f"station {visit['station']} does not exist "
                           f"(the trace has {n} stations, 0-based)")  # fmt: skip
        for i, plan in enumerate(d.get("global_plans", [])):
            for j, s in enumerate(plan["route"]):
                if s >= n:
                    raise _Bad(f"global_plans[{i}].route[{j}]", f"station {s} does not exist "
                               f"(the trace has {n} stations, 0-based)")  # fmt: skip
    _consistent_visits(d, stations, n)
    if d.get("success"):
        if d.get("collisions"):
            raise _Bad("success", f"is true but the trace records {len(d['collisions'])} collisions")
        if d.get("violations"):
            raise _Bad("success", f"is true but the trace records {len(d['violations'])} limit violations")
        if d.get("residual_time", 0.0) < 0:
            raise _Bad("success", "is true but the residual time is negative")
        if "reached_goal" in d and not d["reached_goal"]:
            raise _Bad("success", "is true but reached_goal is false")
        if d.get("finished") is False:
            raise _Bad("success", "is true but the mission has not finished")
        failed = sum(1 for e in d.get("events", []) if isinstance(e, dict) and e.get("event") == "planner-failed")
        if failed:
            raise _Bad("success", f"is true but the trace records {failed} planner-failed events")


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


def _consistent_visits(d: dict[str, Any], stations: dict[str, Any], n: int | None) -> None:
    """What the trace recomputes from itself: every station visited once, in time order, each
    visit worth its station's value, ``total_value`` their sum, the goal last when reached, the
    residual time within what the trajectory's end leaves of the budget."""
    visits = d.get("visits", [])
    seen: dict[int, int] = {}
    for i, visit in enumerate(visits):
        s = visit["station"]
        if s in seen:
            raise _Bad(f"visits[{i}].station", f"station {s} is visited again (first at visits[{seen[s]}]); "
                       "a station is collected once")  # fmt: skip
        seen[s] = i
        if i and visit["t"] < visits[i - 1]["t"]:
            raise _Bad(f"visits[{i}].t", f"visit times must not decrease ({visit['t']:g} s after "
                       f"{visits[i - 1]['t']:g} s)")  # fmt: skip
    values = stations.get("values")
    if values is not None and n is not None and len(values) == n:
        for i, visit in enumerate(visits):
            worth = float(values[visit["station"]])
            if not _close(float(visit["value"]), worth):
                raise _Bad(f"visits[{i}].value", f"is {visit['value']:g} but station {visit['station']} is worth "
                           f"{worth:g} (stations.values)")  # fmt: skip
    if "total_value" in d and "visits" in d:
        collected = float(sum(float(v["value"]) for v in visits))
        if not abs(float(d["total_value"]) - collected) <= 1e-6 * max(1.0, abs(collected)):
            raise _Bad("total_value", f"is {float(d['total_value']):g} but the visits collect {collected:g}")
    goal = stations.get("goal")
    if d.get("reached_goal") and goal is not None and "visits" in d:
        if not visits or visits[-1]["station"] != goal:
            last = "no visit" if not visits else f"the last visit is station {visits[-1]['station']}"
            raise _Bad("reached_goal", f"is true but {last}, not the goal {goal}")
    traj, budget, residual = d.get("trajectory"), d.get("budget"), d.get("residual_time")
    if traj and budget is not None and residual is not None:
        left = float(budget) - float(traj[-1][0])
        if float(residual) > left + 1e-6 * max(1.0, float(budget)):
            raise _Bad("residual_time", f"is {float(residual):g} s but the trajectory ends at {float(traj[-1][0]):g} s "
                       f"of a {float(budget):g} s budget (at most {left:g} s left)")  # fmt: skip


def check_version(data: Any, name: str, readable: tuple[int, ...]) -> None:
    """``schema_version`` must be one of ``readable``: a JSON integer (``"3"`` is a string, said so).

    Raises
    ------
    DataFormatError
        One line naming the file and what was found.
    """
    if not isinstance(data, dict) or "schema_version" not in data:
        return
    version = data["schema_version"]
    listed = ", ".join(map(str, readable))
    if type(version) is not int:
        raise DataFormatError(f"{name}: schema_version must be an integer ({listed}), got {_kind(version)}; {FIX}")
    if version not in readable:
        raise DataFormatError(f"{name}: schema_version {str(version)[:20]} is not supported (readable: {listed})")


def read_mission_file(path: str | Path) -> Any:
    """The parsed (not yet schema-checked) JSON of a mission.json (strict reader)."""
    return read_json(path, fix=FIX, max_bytes=MAX_BYTES, max_depth=MAX_DEPTH)


def parse_mission_text(text_: str, name: str = "mission.json") -> Any:
    """:func:`read_mission_file` for text already in memory (tests, the viewer)."""
    return parse_json(text_, name, FIX, MAX_DEPTH)


__all__ = [
    "FIX",
    "MAX_BYTES",
    "MAX_DEPTH",
    "check_mission_dict",
    "check_version",
    "parse_mission_text",
    "read_mission_file",
]

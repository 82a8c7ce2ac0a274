"""What a Table II trial and a Monte Carlo run record, and the checks of a stored one.

:func:`check_trial` and :func:`check_montecarlo` are the protocols' parts of the strict
``runs.jsonl`` reader (:func:`uuvplan.experiments.records.read_record`): every key a
protocol writes is checked for its type and range when it is present, and the keys that
relate are checked against each other and against the experiment's parameters (the
battery budget and the station values of its scenario).  Keys added later
(``unused_battery``, ``stations_left``, ``hollow``, ``left_summary``) may be missing from
older records; ``run`` and ``success`` are always required.
"""

from __future__ import annotations

import math
from typing import Any

#: Why a station was left (:meth:`uuvplan.mission.MissionResult.stations_left`).
LEFT_REASONS = frozenset({"died", "no flyable path", "no way on", "abandoned", "blocked", "no-go zone",
                          "closed by current", "out of time"})

#: Integer counts >= 0.
COUNT_KEYS = ("global_replans", "visited_stations", "local_refinements", "collisions", "limit_violations")

#: Numbers >= 0 (``None`` allowed where the mission had none).
NON_NEGATIVE_KEYS = ("total_value", "cpu_time", "wall_time")
#: Finite numbers or ``None`` (a cost the mission did not have).
OPTIONAL_NUMBER_KEYS = ("total_cost", "local_cost", "global_cost", "mission_cost")

#: Relative tolerance of ``global_path_time + residual_time == budget``.
BUDGET_RTOL = 1e-9


def _is_int(v: Any) -> bool:
    return type(v) is int


def _is_number(v: Any) -> bool:
    return type(v) in (int, float) and math.isfinite(v)


def _budget(params: dict[str, Any]) -> float | None:
    try:
        value = params["scenario"]["mission"]["time_budget"]
    except (KeyError, TypeError):
        return None
    return float(value) if _is_number(value) and value > 0 else None


def _value_max(params: dict[str, Any]) -> float | None:
    """Largest value one station can have in the experiment's scenario (None: unknown)."""
    try:
        net = params["scenario"]["network"]
    except (KeyError, TypeError):
        return None
    if not isinstance(net, dict):
        return None
    rows = net.get("stations") or []
    if isinstance(rows, list) and rows:
        values = [r[3] for r in rows if isinstance(r, list) and len(r) >= 4 and _is_number(r[3])]
        return float(max(values)) if values else None
    vmax: Any = net.get("value_max")
    return float(vmax) if _is_number(vmax) else None


def _station_count(result: dict[str, Any], params: dict[str, Any]) -> int | None:
    n = result.get("n_stations")
    if _is_int(n):
        return n
    try:
        net = params["scenario"]["network"]
        rows = net.get("stations") or []
        return len(rows) if rows else int(net["n_stations"])
    except (KeyError, TypeError, ValueError, AttributeError):
        return None


def check_common(result: dict[str, Any], index: int, params: dict[str, Any]) -> str | None:
    """The checks both protocols share; the first problem found, or None."""
    run = result.get("run")
    if not _is_int(run) or run != index:
        return f"result.run {str(run)[:20]!r} is not the record's run index {index}"
    for key in ("success", "reached_goal", "hollow"):
        if key in result and type(result[key]) is not bool:
            return f"result.{key} {str(result[key])[:20]!r} is not true or false"
    if "success" not in result:
        return "result.success is missing"
    for key in COUNT_KEYS:
        if key in result and not (_is_int(result[key]) and result[key] >= 0):
            return f"result.{key} {str(result[key])[:20]!r} is not an integer >= 0"
    if "n_stations" in result and result["n_stations"] is not None and not (
        _is_int(result["n_stations"]) and result["n_stations"] >= 2
    ):
        return f"result.n_stations {str(result['n_stations'])[:20]!r} is not an integer >= 2"
    for key in NON_NEGATIVE_KEYS:
        if key in result and not (_is_number(result[key]) and result[key] >= 0):
            return f"result.{key} {str(result[key])[:20]!r} is not a number >= 0"
    for key in OPTIONAL_NUMBER_KEYS:
        v = result.get(key)
        if v is not None and not _is_number(v):
            return f"result.{key} {str(v)[:20]!r} is not a number (or null)"
    for key in ("message", "verdict", "left_summary"):
        if key in result and not isinstance(result[key], str):
            return f"result.{key} is not a string"
    for key in ("residual_time", "global_path_time"):
        if key in result and not _is_number(result[key]):
            return f"result.{key} {str(result[key])[:20]!r} is not a number of seconds"
    return _check_budget(result, params) or _check_stations(result, params) or _check_verdict(result)


def _check_budget(result: dict[str, Any], params: dict[str, Any]) -> str | None:
    budget = _budget(params)
    residual, used = result.get("residual_time"), result.get("global_path_time")
    if budget is not None and residual is not None and residual > budget:
        return f"result.residual_time {residual:g} s is more than the battery budget {budget:g} s"
    if budget is not None and used is not None and used < 0:
        return f"result.global_path_time {used:g} s is negative"
    if budget is not None and residual is not None and used is not None:
        if abs(used + residual - budget) > BUDGET_RTOL * budget + 1e-9:
            return (f"result.global_path_time {used:g} s + residual_time {residual:g} s is not the "
                    f"budget {budget:g} s")  # fmt: skip
    unused = result.get("unused_battery")
    if unused is not None:
        if not (_is_number(unused) and 0.0 <= unused <= 1.0):
            return f"result.unused_battery {str(unused)[:20]!r} is not a fraction in 0..1"
        if budget is not None and residual is not None:
            expected = max(0.0, residual) / budget
            if abs(unused - expected) > 1e-9:
                return f"result.unused_battery {unused:g} is not residual_time / budget ({expected:g})"
    return None


def _check_stations(result: dict[str, Any], params: dict[str, Any]) -> str | None:
    n = _station_count(result, params)
    visited = result.get("visited_stations")
    if n is not None and visited is not None and visited > n:
        return f"result.visited_stations {visited} is more than the {n} stations"
    route = result.get("route")
    if route is not None:
        if not (isinstance(route, list) and all(_is_int(s) and s >= 1 for s in route)):
            return "result.route is not a list of station numbers >= 1"
        if n is not None and any(s > n for s in route):
            return f"result.route names a station beyond the {n} stations"
        if visited is not None and len(route) != visited:
            return f"result.route has {len(route)} stations, visited_stations says {visited}"
    value, vmax = result.get("total_value"), _value_max(params)
    if value is not None and vmax is not None and visited is not None and value > visited * vmax + 1e-9:
        return (f"result.total_value {value:g} is more than {visited} visited stations can hold "
                f"(at most {vmax:g} each)")  # fmt: skip
    left = result.get("stations_left")
    if left is not None:
        if not isinstance(left, dict):
            return "result.stations_left is not an object {station: reason}"
        for station, reason in left.items():
            if not (station.isdigit() and int(station) >= 1 and (n is None or int(station) <= n)):
                return f"result.stations_left names station {station[:20]!r}, not one of 1..{n}"
            if reason not in LEFT_REASONS:
                return f"result.stations_left[{station}] {str(reason)[:30]!r} is not a known reason"
            if route is not None and int(station) in route:
                return f"result.stations_left names station {station}, which was visited"
        distinct = len(set(route)) if route is not None else visited
        if n is not None and distinct is not None and len(left) + distinct > n:
            return f"result.stations_left: {len(left)} left and {distinct} visited of {n} stations"
    return None


def _check_verdict(result: dict[str, Any]) -> str | None:
    if not result["success"]:
        return None
    if result.get("reached_goal") is False:
        return "result.success is true but reached_goal is false"
    for key in ("collisions", "limit_violations"):
        if result.get(key):
            return f"result.success is true with {result[key]} {key.replace('_', ' ')}"
    residual = result.get("residual_time")
    if residual is not None and residual < 0:
        return "result.success is true with a negative residual time"
    if result.get("verdict") not in (None, "SUCCESS"):
        return f"result.success is true but the verdict is {str(result['verdict'])[:40]!r}"
    return None


def check_trial(result: dict[str, Any], index: int, params: dict[str, Any]) -> str | None:
    """The Table II record's check (see the module docstring)."""
    return check_common(result, index, params)


def check_montecarlo(result: dict[str, Any], index: int, params: dict[str, Any]) -> str | None:
    """The Monte Carlo record's check: as a trial's, plus ``n_stations`` within the
    experiment's ``stations`` range and a finite ``exact_gap`` <= 1."""
    problem = check_common(result, index, params)
    if problem is not None:
        return problem
    n, span = result.get("n_stations"), params.get("stations")
    if n is None:
        return "result.n_stations is missing"
    if isinstance(span, list) and len(span) == 2 and all(_is_int(v) for v in span):
        if not span[0] <= n <= span[1]:
            return f"result.n_stations {n} is outside the experiment's --stations {span[0]}-{span[1]}"
    gap = result.get("exact_gap")
    if gap is not None and not (_is_number(gap) and gap <= 1.0):
        return f"result.exact_gap {str(gap)[:20]!r} is not a number <= 1 (or null)"
    return None


#: The result check of each protocol, by experiment name.
RESULT_CHECKS = {"trials": check_trial, "montecarlo": check_montecarlo}

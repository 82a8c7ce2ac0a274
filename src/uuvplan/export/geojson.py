"""GeoJSON (RFC 7946) export: routes, executed trajectory and stations.

Coordinates are ``[lon, lat, altitude]`` in degrees (WGS 84) and metres, with
altitude = ``-depth`` (negative below the surface), the RFC's "height above
the ellipsoid" read as height above the sea surface.  Features:

* one ``LineString`` per global plan (``kind = "global-route"``), through the
  planned stations' recorded positions, with its time, reason, 1-based route
  and whether it was ``discarded`` (replaced by a later plan) or ``final``;
  a plan made between stations (``from_vehicle``) starts at the vehicle's
  position at its time ``t``, and its ``route`` lists the stations only;
* the executed trajectory, thinned (``kind = "trajectory"``);
* one ``Point`` per station (``kind = "station"``) with ``label`` (1-based),
  ``index`` (0-based), ``value``, ``visited``, ``drifting``, ``died``.

A number of the trace that is not finite (``route_time = inf`` of a route to safety) is
``null`` with a ``<key>_unknown`` property saying why: JSON has no infinity, and a
mission's own trace always exports.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.export.trace import lonlat, result_projection, route_positions, station_table
from uuvplan.export.waypoints import Waypoints
from uuvplan.geo import LocalProjection
from uuvplan.mission.result import MissionResult


def _coords(proj: LocalProjection, xyz: np.ndarray) -> list[list[float]]:
    lon, lat = lonlat(proj, xyz, "geojson")
    return [[round(float(a), 9), round(float(b), 9), round(-float(z), 3)]
            for a, b, z in zip(lon, lat, xyz[:, 2], strict=True)]


#: Why a number of the trace is not finite, per property (JSON has no inf or NaN).
_UNKNOWN = {
    "route_time": "the plan's leg-time estimate is not finite: a leg the planner could not time "
                  "(e.g. a route to safety); the time is unknown",
}


def _known(props: dict[str, Any]) -> dict[str, Any]:
    """``props`` with each non-finite number as ``null`` and a ``<key>_unknown`` reason beside it:
    a mission's own trace always exports (issue 23, item 9)."""
    out: dict[str, Any] = {}
    for key, value in props.items():
        if isinstance(value, float) and not np.isfinite(value):
            out[key] = None
            out[f"{key}_unknown"] = _UNKNOWN.get(key, f"{value} in the mission trace: not known")
        else:
            out[key] = value
    return out


def mission_geojson(result: MissionResult, wp: Waypoints) -> dict[str, Any]:
    """The FeatureCollection (a dict) described in the module docstring (a number of the trace
    that is not finite, e.g. the ``route_time`` of a safety route, is ``null`` with a
    ``<key>_unknown`` reason)."""
    proj = result_projection(result, "geojson")
    st = station_table(result)
    features: list[dict[str, Any]] = []
    n_plans = len(result.global_plans)
    for k, plan in enumerate(result.global_plans):
        xyz = route_positions(result, plan.route, plan.t, st)
        if len(xyz) < 2:
            continue
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": _coords(proj, xyz)},
                "properties": _known({
                    "kind": "global-route",
                    "index": plan.index,
                    "t": plan.t,
                    "reason": plan.reason,
                    "route": [s + 1 for s in plan.route if 0 <= s < st.count],
                    "from_vehicle": bool(plan.route and plan.route[0] < 0),
                    "value": plan.value,
                    "route_time": plan.route_time,
                    "final": k == n_plans - 1,
                    "discarded": k < n_plans - 1,
                }),
            }
        )
    features.append(
        {
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": _coords(proj, wp.xyz)},
            "properties": {
                "kind": "trajectory",
                "t": [round(float(t), 3) for t in wp.t],
                "tolerance_m": wp.tolerance,
                "stations": [int(s) + 1 if s >= 0 else None for s in wp.station],
            },
        }
    )
    coords = _coords(proj, st.positions) if st.count else []
    for i in range(st.count):
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": coords[i]},
                "properties": _known({
                    "kind": "station",
                    "label": i + 1,
                    "index": i,
                    "value": float(st.values[i]),
                    "visited": bool(st.visited[i]),
                    "drifting": bool(st.drifting[i]),
                    "died": bool(np.isfinite(st.death_time[i])),
                    "start": i == st.start,
                    "goal": i == st.goal,
                }),
            }
        )
    return {
        "type": "FeatureCollection",
        "name": result.scenario_name,
        "features": features,
    }


def write_geojson(result: MissionResult, wp: Waypoints, path: Path) -> None:
    """Write :func:`mission_geojson` to ``path`` (strict JSON: a non-finite number anywhere
    is a one-line error, never ``NaN`` in the file)."""
    from uuvplan.jsonio import write_json

    write_json(path, mission_geojson(result, wp), indent=1)

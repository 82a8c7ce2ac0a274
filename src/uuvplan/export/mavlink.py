"""MAVLink mission files: QGroundControl ``.plan`` JSON and ``QGC WPL 110`` text.

Conventions (ArduSub):

* every waypoint is ``MAV_CMD_NAV_WAYPOINT`` (16) in frame
  ``MAV_FRAME_GLOBAL_RELATIVE_ALT`` (3): latitude/longitude in degrees (WGS 84)
  and an altitude in metres relative to the home position.  A UUV's home is
  set at the surface where it is launched, so the relative frame gives depth
  below the surface independent of tide and geoid; ``MAV_FRAME_GLOBAL`` (0,
  above mean sea level) would shift every depth by the local sea-level offset.
* depth is written as a NEGATIVE altitude (``alt = -z``), the ArduSub
  convention: 25 m deep is ``-25``.
* ``param1`` (hold time) is 0 s, except where the vehicle waited for a way
  through the current (``Waypoints.hold``), ``param2`` the acceptance radius [m]
  (0: the autopilot's default, ``WPNAV_RADIUS``), ``param3`` 0, ``param4``
  (yaw) 0: ArduSub ignores it for pass-through waypoints.
* the ``.waypoints`` (WPL) file starts with the home item (sequence 0, frame
  0, at the first trajectory point and altitude 0), as Mission Planner and
  QGC write it; in the ``.plan`` file home is ``plannedHomePosition`` and the
  items are only the waypoints.
* the WPL file holds nothing else (QGC rejects any line that is not 12
  tab-separated fields); station labels go to a ``.labels.csv`` sidecar.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.export.trace import result_projection
from uuvplan.export.waypoints import Waypoints
from uuvplan.mission.result import MissionResult

MAV_CMD_NAV_WAYPOINT = 16
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_TYPE_SUBMARINE = 12


def _geo_waypoints(result: MissionResult, wp: Waypoints, fmt: str) -> tuple[Any, Any, Any]:
    proj = result_projection(result, fmt)
    lon, lat = proj.to_lonlat(wp.xyz[:, 0], wp.xyz[:, 1])
    return lon, lat, -wp.xyz[:, 2]


def cruise_speed(result: MissionResult, wp: Waypoints) -> float:
    """Mean ground speed along the waypoints [m/s] (or the mission option ``speed``)."""
    speed = result.options.get("speed") if isinstance(result.options, dict) else None
    if isinstance(speed, int | float) and speed > 0:
        return float(speed)
    if len(wp) < 2 or wp.t[-1] <= wp.t[0]:
        return 1.0
    length = float(np.linalg.norm(np.diff(wp.xyz, axis=0), axis=1).sum())
    return max(length / float(wp.t[-1] - wp.t[0]), 0.1)


def _hold_param(seconds: float) -> float | int:
    """``param1``: the hold time [s] (0 written as the integer it always was)."""
    return float(seconds) if seconds > 0 else 0


def write_qgc_plan(result: MissionResult, wp: Waypoints, path: Path, accept_radius: float = 0.0) -> None:
    """Write a QGroundControl ``.plan`` file (see the module docstring)."""
    lon, lat, alt = _geo_waypoints(result, wp, "qgc-plan")
    hold = wp.hold_times()
    items = []
    for i in range(len(wp)):
        items.append(
            {
                "type": "SimpleItem",
                "autoContinue": True,
                "command": MAV_CMD_NAV_WAYPOINT,
                "doJumpId": i + 1,
                "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
                "params": [_hold_param(hold[i]), accept_radius, 0, 0, float(lat[i]), float(lon[i]), float(alt[i])],
                "Altitude": float(alt[i]),
                "AltitudeMode": 1,
                "AMSLAltAboveTerrain": None,
            }
        )
    speed = cruise_speed(result, wp)
    plan = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": MAV_AUTOPILOT_ARDUPILOTMEGA,
            "vehicleType": MAV_TYPE_SUBMARINE,
            "cruiseSpeed": speed,
            "hoverSpeed": speed,
            "globalPlanAltitudeMode": 1,
            "plannedHomePosition": [float(lat[0]), float(lon[0]), 0.0],
            "items": items,
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }
    path.write_text(json.dumps(plan, indent=2))


def wpl_rows(result: MissionResult, wp: Waypoints, accept_radius: float = 0.0) -> list[tuple[Any, ...]]:
    """The ``QGC WPL 110`` items: ``(seq, current, frame, command, p1..p4, lat, lon, alt, autocontinue)``.

    Item 0 is home (frame 0, at the first waypoint, altitude 0 m), then one
    ``MAV_CMD_NAV_WAYPOINT`` per waypoint in frame 3 with ``alt = -depth`` [m].
    """
    lon, lat, alt = _geo_waypoints(result, wp, "qgc-wpl")
    hold = wp.hold_times()
    rows: list[tuple[Any, ...]] = [
        (0, 1, MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, lat[0], lon[0], 0.0, 1)
    ]
    for i in range(len(wp)):
        rows.append(
            (i + 1, 0, MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_WAYPOINT, _hold_param(hold[i]), accept_radius, 0, 0,
             lat[i], lon[i], alt[i], 1)
        )
    return rows


def wpl_labels_path(path: Path) -> Path:
    """The sidecar of a ``.waypoints`` file that names its station waypoints."""
    return path.with_name(path.stem + ".labels.csv")


def write_qgc_wpl(result: MissionResult, wp: Waypoints, path: Path, accept_radius: float = 0.0) -> list[Path]:
    """Write a ``QGC WPL 110`` waypoint file and its labels sidecar (see the module docstring).

    The ``.waypoints`` file holds only what QGroundControl reads: the header
    line, then one line of exactly 12 tab-separated fields per item.  QGC's
    reader rejects the whole file ("The mission file is corrupted") at the
    first line that does not split into 12 fields, so comments are not
    allowed; the 1-based station labels of the visit waypoints go to the
    sidecar ``<stem>.labels.csv`` (columns ``seq, station, t``: WPL sequence
    number, 1-based station label, mission time [s]).

    Returns
    -------
    list of Path
        The extra files written (the sidecar).
    """
    rows = wpl_rows(result, wp, accept_radius)
    lines = ["QGC WPL 110"]
    # seq current frame command p1 p2 p3 p4 lat lon alt autocontinue, tab separated;
    # 8 decimals of a degree are ~1 mm, well inside the 1 m round-trip promise.
    for seq, cur, frame, cmd, p1, p2, p3, p4, la, lo, al, ac in rows:
        lines.append(
            "\t".join(
                [str(seq), str(cur), str(frame), str(cmd)]
                + [f"{float(v):.6f}" for v in (p1, p2, p3, p4)]
                + [f"{float(la):.8f}", f"{float(lo):.8f}", f"{float(al):.3f}", str(ac)]
            )
        )
    path.write_text("\n".join(lines) + "\n")
    sidecar = wpl_labels_path(path)
    with sidecar.open("w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(["seq", "station", "t"])
        for i, s in enumerate(wp.station.tolist()):
            if s >= 0:
                out.writerow([i + 1, s + 1, f"{wp.t[i]:.3f}"])
    return [sidecar]

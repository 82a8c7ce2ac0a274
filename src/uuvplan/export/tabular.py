"""CSV export of the thinned trajectory.

``csv``: columns ``t, x, y, z, lon, lat, depth, station`` (s, m local frame,
degrees WGS 84, m positive down, 1-based label of a visit or empty); needs
the result's anchor.  ``csv-local``: ``t, x, y, z, station`` only, for
results without an anchor.  ``z`` and ``depth`` are the same number, kept
both so a GIS user need not know our frame.  With bathymetry both add a last
column ``depth_limit``: the deepest allowed depth there (seabed less clearance, m).
"""

from __future__ import annotations

import csv
from pathlib import Path

from uuvplan.export.trace import result_projection
from uuvplan.export.waypoints import Waypoints
from uuvplan.mission.result import MissionResult


def write_csv(result: MissionResult, wp: Waypoints, path: Path, geo: bool = True) -> None:
    """Write the waypoints as CSV (``geo``: add lon, lat, depth)."""
    if geo:
        lon, lat = result_projection(result, "csv").to_lonlat(wp.xyz[:, 0], wp.xyz[:, 1])
    with path.open("w", newline="") as fh:
        out = csv.writer(fh)
        limit = [] if wp.depth_limit is None else ["depth_limit"]
        out.writerow((["t", "x", "y", "z", "lon", "lat", "depth", "station"] if geo
                      else ["t", "x", "y", "z", "station"]) + limit)
        for i in range(len(wp)):
            t = f"{wp.t[i]:.3f}"
            x, y, z = (f"{v:.3f}" for v in wp.xyz[i])
            label = str(int(wp.station[i]) + 1) if wp.station[i] >= 0 else ""
            extra = [] if wp.depth_limit is None else [f"{wp.depth_limit[i]:.3f}"]
            if geo:
                out.writerow([t, x, y, z, f"{lon[i]:.9f}", f"{lat[i]:.9f}", z, label, *extra])
            else:
                out.writerow([t, x, y, z, label, *extra])


def write_csv_local(result: MissionResult, wp: Waypoints, path: Path) -> None:
    """Write ``csv-local`` (no geographic columns)."""
    write_csv(result, wp, path, geo=False)

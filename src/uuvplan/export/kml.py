"""KML 2.2 export for Google Earth style viewers (plain ``xml.etree``).

Depth convention: coordinates are ``lon,lat,alt`` with ``alt = -depth`` [m]
and ``<altitudeMode>absolute</altitudeMode>`` (altitude relative to mean sea
level), so the track is drawn below the sea surface; viewers that cannot
show the sub-surface simply draw it at the surface.  The document holds the
executed (thinned) trajectory, the *flown route* (the stations in the order
they were visited, at the positions where they were met), a folder with every
global plan (named by its number, reason, time and 1-based route; ``v`` is
the vehicle's position for a re-plan made between stations) and one placemark
per station (name = 1-based label, description = value and status).
"""

from __future__ import annotations

import io
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from uuvplan.export.trace import (
    flown_route,
    lonlat,
    result_projection,
    route_label,
    route_positions,
    station_table,
)
from uuvplan.export.waypoints import Waypoints
from uuvplan.geo import LocalProjection
from uuvplan.mission.result import MissionResult

KML_NS = "http://www.opengis.net/kml/2.2"


def _coord_text(proj: LocalProjection, xyz: np.ndarray) -> str:
    lon, lat = lonlat(proj, xyz, "kml")
    return " ".join(
        f"{a:.9f},{b:.9f},{-z:.3f}" for a, b, z in zip(lon, lat, xyz[:, 2], strict=True)
    )


#: Characters XML 1.0 forbids (Sec. 2.2: controls but tab, LF, CR; surrogates; U+FFFE/F).
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def _sub(parent: ET.Element, tag: str, text: str | None = None) -> ET.Element:
    el = ET.SubElement(parent, f"{{{KML_NS}}}{tag}")
    if text is not None:
        # ElementTree writes any character; a NUL in a scenario name would make the file
        # unreadable XML, so replace what XML cannot hold.
        el.text = _NOT_XML.sub("\ufffd", text)
    return el


def _line(doc: ET.Element, name: str, style: str, coords: str) -> None:
    pm = _sub(doc, "Placemark")
    _sub(pm, "name", name)
    _sub(pm, "styleUrl", f"#{style}")
    ls = _sub(pm, "LineString")
    _sub(ls, "altitudeMode", "absolute")
    _sub(ls, "coordinates", coords)


def mission_kml(result: MissionResult, wp: Waypoints) -> ET.ElementTree:
    """Build the KML document tree (see the module docstring)."""
    proj = result_projection(result, "kml")
    st = station_table(result)
    ET.register_namespace("", KML_NS)
    root = ET.Element(f"{{{KML_NS}}}kml")
    doc = _sub(root, "Document")
    _sub(doc, "name", f"uuvplan mission: {result.scenario_name}")
    styles = (("trajectory", "ff0000ff", "3"), ("route", "ff00a5ff", "2"), ("plan", "8000a5ff", "1"))
    for sid, colour, width in styles:
        style = _sub(doc, "Style")
        style.set("id", sid)
        ls = _sub(style, "LineStyle")
        _sub(ls, "color", colour)
        _sub(ls, "width", width)
    _line(doc, "executed trajectory", "trajectory", _coord_text(proj, wp.xyz))
    visited, visit_xyz = flown_route(result)
    if len(visited) >= 2:
        _line(doc, f"flown route (stations {route_label(visited)})", "route", _coord_text(proj, visit_xyz))
    if result.global_plans:
        plans = _sub(doc, "Folder")
        _sub(plans, "name", "global plans")
        for plan in result.global_plans:
            xyz = route_positions(result, plan.route, plan.t, st)
            if len(xyz) >= 2:
                _line(plans, f"global plan {plan.index + 1} ({plan.reason}, t = {plan.t:.0f} s): "
                      f"{route_label(plan.route)}", "plan", _coord_text(proj, xyz))
    folder = _sub(doc, "Folder")
    _sub(folder, "name", "stations")
    for i in range(st.count):
        pm = _sub(folder, "Placemark")
        _sub(pm, "name", str(i + 1))
        status = [
            "visited" if st.visited[i] else "not visited",
            "dead" if np.isfinite(st.death_time[i]) else "alive",
            "drifting" if st.drifting[i] else "fixed",
        ]
        _sub(pm, "description", f"station {i + 1}: value {st.values[i]:g}, " + ", ".join(status))
        pt = _sub(pm, "Point")
        _sub(pt, "altitudeMode", "absolute")
        _sub(pt, "coordinates", _coord_text(proj, st.positions[i : i + 1]))
    return ET.ElementTree(root)


def write_kml(result: MissionResult, wp: Waypoints, path: Path) -> None:
    """Write :func:`mission_kml` to ``path``."""
    from uuvplan.jsonio import write_bytes

    tree = mission_kml(result, wp)
    ET.indent(tree)
    # Serialised in memory first, so the file is written whole or not at all.
    buf = io.BytesIO()
    tree.write(buf, encoding="utf-8", xml_declaration=True)
    write_bytes(path, buf.getvalue())

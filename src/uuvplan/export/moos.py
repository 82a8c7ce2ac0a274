"""MOOS-IvP ``BHV_Waypoint`` block (pHelmIvP behaviour file fragment).

``points = x1,y1:x2,y2:...`` are in the local frame [m, x east, y north]
with our origin (the area's south-west corner).  MOOS-IvP's local frame is
centred at the mission's ``LatOrigin``/``LongOrigin``; when the result has an
anchor the block's comments give it so the ``.moos`` file can use the same
datum (the small difference between MOOS's projection and ours is far below
a waypoint tolerance near the origin).  ``BHV_Waypoint`` has no per-point
depth: the comment lists the depth of each point [m, positive down] for a
companion ``BHV_ConstantDepth``; this format needs no anchor.
"""

from __future__ import annotations

from pathlib import Path

from uuvplan.export.mavlink import cruise_speed
from uuvplan.export.waypoints import Waypoints
from uuvplan.mission.result import MissionResult


def mission_moos(result: MissionResult, wp: Waypoints, name: str = "uuvplan_mission") -> str:
    """The behaviour block text (see the module docstring)."""
    pts = ":".join(f"{x:.2f},{y:.2f}" for x, y in wp.xyz[:, :2].tolist())
    depths = ",".join(f"{z:.1f}" for z in wp.xyz[:, 2].tolist())
    lines = [f"// uuvplan mission '{result.scenario_name}': executed path thinned to {wp.tolerance:g} m"]
    if result.anchor:
        lines.append(f"// datum: LatOrigin = {result.anchor['lat']:.9f}, LongOrigin = {result.anchor['lon']:.9f}")
    lines.append(f"// depths (m, positive down) per point: {depths}")
    lines += [
        "Behavior = BHV_Waypoint",
        "{",
        f"  name      = {name}",
        "  pwt       = 100",
        "  condition = DEPLOY = true",
        "  endflag   = RETURN = true",
        f"  speed     = {cruise_speed(result, wp):.2f}",
        "  radius    = 5.0",
        "  nm_radius = 15.0",
        "  lead      = 8",
        "  repeat    = 0",
        f"  points    = {pts}",
        "}",
    ]
    return "\n".join(lines) + "\n"


def write_moos(result: MissionResult, wp: Waypoints, path: Path) -> None:
    """Write :func:`mission_moos` to ``path``."""
    path.write_text(mission_moos(result, wp))

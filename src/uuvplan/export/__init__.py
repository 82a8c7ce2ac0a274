"""Mission exports: geo-referenced waypoint files and GIS formats (see docs/export.md)."""

from uuvplan.export.formats import (
    EXPORT_FORMATS,
    ExportFormat,
    export_many,
    export_mission,
    get_format,
    parse_formats,
)
from uuvplan.export.waypoints import DEFAULT_TOLERANCE, Waypoints, mission_waypoints, rdp_indices

__all__ = [
    "DEFAULT_TOLERANCE",
    "EXPORT_FORMATS",
    "ExportFormat",
    "Waypoints",
    "export_many",
    "export_mission",
    "get_format",
    "mission_waypoints",
    "parse_formats",
    "rdp_indices",
]

"""What the callers of the figures need without importing matplotlib: the figures'
resolution (:data:`DEFAULT_DPI`, :func:`check_dpi`) and the place names of the map titles.

``uuvplan mission --no-figures`` and the viewer check a resolution or name a place; kept
apart from :mod:`uuvplan.report.mapplot` (which re-exports them), they do so without the
0.45 s of importing matplotlib.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

#: Default resolution of the PNG figures [dots per inch]; 200 suits a paper.
DEFAULT_DPI = 110

#: The temporary files this process is writing now (``mapplot.save_png_atomic``): what a figure
#: child stopped by a signal removes before it ends (:func:`uuvplan.report.figure_worker.end_child`).
PARTIAL_FILES: set[Path] = set()

#: Place names of the shipped coasts (``coast.source``), for map titles.
PLACE_NAMES = {
    "whitsunday": "Whitsunday Islands, Queensland, Australia",
    "sibenik": "Šibenik archipelago, Croatia",
}


def check_dpi(dpi: Any) -> int:
    """``dpi`` as an int in 20..1200, else a ScenarioError naming the field."""
    from uuvplan.errors import ScenarioError

    if isinstance(dpi, bool) or not isinstance(dpi, int | float) or not math.isfinite(dpi) \
            or int(dpi) != dpi or not 20 <= dpi <= 1200:
        raise ScenarioError(f"dpi: give an integer from 20 to 1200 (200 for a paper), got {dpi!r}")
    return int(dpi)


def place_name(world: Any) -> str | None:
    """The place a world's coast shows, or None (open sea, a chart image, no world).

    A shipped coast (``world.metadata["coast"]``) gives its name from
    :data:`PLACE_NAMES`; any other geo-referenced coast is named by its source.
    """
    coast = str(getattr(world, "metadata", {}).get("coast", "") or "")
    if coast in PLACE_NAMES:
        return PLACE_NAMES[coast]
    if coast and coast != "open" and getattr(world, "anchor", None) is not None:
        return Path(coast).stem
    return None


__all__ = ["DEFAULT_DPI", "PLACE_NAMES", "check_dpi", "place_name"]

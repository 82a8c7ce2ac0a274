"""The mission: the global-local re-planning loop and its trace (paper Sec. III-C).

The names below load on first use, so reading a trace (``uuvplan.mission.result``,
used by the exports and the CLI) does not import both planning layers.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Mission": "uuvplan.mission.loop",
    "MissionProgress": "uuvplan.mission.loop",
    "run_mission": "uuvplan.mission.loop",
    "MissionOptions": "uuvplan.mission.options",
    "MissionResult": "uuvplan.mission.result",
    "options_from_scenario": "uuvplan.mission.vehicle",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'uuvplan.mission' has no attribute {name!r}")

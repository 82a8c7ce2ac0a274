"""Rebuilding any obstacle field from its ``to_dict()``."""

from __future__ import annotations

from typing import Any

from uuvplan.env.obstacles.base import ObstacleField
from uuvplan.env.obstacles.moving import MovingObstacles
from uuvplan.env.obstacles.predicted import PredictedObstacles
from uuvplan.env.obstacles.static import StaticCircles
from uuvplan.env.obstacles.tracks import PredictedTracks
from uuvplan.env.obstacles.uncertain_static import UncertainStaticObstacles
from uuvplan.env.obstacles.union import ObstacleUnion
from uuvplan.errors import DataFormatError

_TYPES: dict[str, Any] = {
    "static": StaticCircles,
    "uncertain_static": UncertainStaticObstacles,
    "moving": MovingObstacles,
    "predicted": PredictedObstacles,
    "predicted_tracks": PredictedTracks,
    "union": ObstacleUnion,
}


def obstacles_from_dict(data: dict[str, Any]) -> ObstacleField:
    """Rebuild any obstacle field from its ``to_dict()`` (dispatch on ``"type"``)."""
    kind = data.get("type") if isinstance(data, dict) else None
    if kind not in _TYPES:
        raise DataFormatError(f"obstacles: unknown type {kind!r}; expected one of {sorted(_TYPES)}")
    return _TYPES[kind].from_dict(data)

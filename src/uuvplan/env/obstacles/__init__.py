"""Obstacles as circles that may move and change radius in time (paper eq. 6).

An :class:`ObstacleField` answers, for any time ``t`` [s], the list of
collision circles ``(x, y, r)`` [m] (centre and the radius including its
uncertainty).  Queries are vectorised over many path points with their own
times, because a path crosses a moving obstacle at the time the vehicle is
there.  :func:`swept_clearance` is the continuous version for straight
segments flown between two times (no contact can hide between samples).

One model per module:

========================  ===============================================================
``base``                  :class:`ObstacleField`, the interface (circles at times ``t``)
``static``                :class:`StaticCircles`, :data:`NO_OBSTACLES`
``uncertain_static``      :class:`UncertainStaticObstacles` (eq. 6, first part)
``moving``                :class:`MovingObstacles` (eq. 6, second part), the simulated truth
``predicted``             :class:`PredictedObstacles`, the closed-form prediction
``tracks``                :class:`PredictedTracks`, the prediction along forecast tracks
``forecaster``            the forecaster stepping mean and covariance for ``tracks``
``union``                 :class:`ObstacleUnion`
``serial``                :func:`obstacles_from_dict`
``swept``                 :func:`swept_clearance`, the continuous test of straight segments
========================  ===============================================================

The names below are the public ones; import them from this package.
"""

from uuvplan.env.obstacles._common import FloatArray, IntArray, confidence_factor, water_points
from uuvplan.env.obstacles.base import ObstacleField
from uuvplan.env.obstacles.moving import (
    MAX_TIME_STEPS,
    MAX_TRACK_VALUES,
    MovingObstacles,
    TrackSizeError,
)
from uuvplan.env.obstacles.predicted import PredictedObstacles, _ou_position_variance
from uuvplan.env.obstacles.serial import obstacles_from_dict
from uuvplan.env.obstacles.static import NO_OBSTACLES, StaticCircles
from uuvplan.env.obstacles.swept import swept_clearance
from uuvplan.env.obstacles.tracks import FORECAST_CHUNK, PredictedTracks
from uuvplan.env.obstacles.uncertain_static import UncertainStaticObstacles
from uuvplan.env.obstacles.union import ObstacleUnion

__all__ = [
    "FORECAST_CHUNK",
    "MAX_TIME_STEPS",
    "MAX_TRACK_VALUES",
    "NO_OBSTACLES",
    "FloatArray",
    "IntArray",
    "MovingObstacles",
    "ObstacleField",
    "ObstacleUnion",
    "PredictedObstacles",
    "PredictedTracks",
    "StaticCircles",
    "TrackSizeError",
    "UncertainStaticObstacles",
    "_ou_position_variance",
    "confidence_factor",
    "obstacles_from_dict",
    "swept_clearance",
    "water_points",
]

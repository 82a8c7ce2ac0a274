"""env.obstacles is a package with one obstacle model per module, the public names kept."""

import importlib

import pytest

import uuvplan.env.obstacles as obstacles

MODELS = {
    "ObstacleField": "base",
    "StaticCircles": "static",
    "UncertainStaticObstacles": "uncertain_static",
    "MovingObstacles": "moving",
    "PredictedObstacles": "predicted",
    "PredictedTracks": "tracks",
    "ObstacleUnion": "union",
}


def test_obstacles_is_a_package():
    assert hasattr(obstacles, "__path__")


@pytest.mark.parametrize(("name", "module"), sorted(MODELS.items()))
def test_one_model_per_module(name, module):
    cls = getattr(obstacles, name)
    assert cls.__module__ == f"uuvplan.env.obstacles.{module}"
    mod = importlib.import_module(f"uuvplan.env.obstacles.{module}")
    others = [m for m in MODELS if m != name and getattr(mod, m, None) is not None
              and getattr(mod, m).__module__ == mod.__name__]
    assert not others


def test_public_names_kept():
    for name in ("NO_OBSTACLES", "MAX_TIME_STEPS", "MAX_TRACK_VALUES", "FORECAST_CHUNK", "TrackSizeError",
                 "confidence_factor", "obstacles_from_dict", "swept_clearance", "water_points", *MODELS):
        assert name in obstacles.__all__
        assert getattr(obstacles, name) is not None
    assert obstacles.swept_clearance.__module__ == "uuvplan.env.obstacles.swept"
    assert importlib.import_module("uuvplan.env.obstacles.forecaster")._Forecaster


def test_union_round_trip_through_the_package():
    import numpy as np

    u = obstacles.ObstacleUnion((obstacles.StaticCircles(np.array([1.0]), np.array([2.0]), np.array([3.0])),))
    back = obstacles.obstacles_from_dict(u.to_dict())
    assert isinstance(back, obstacles.ObstacleUnion)
    assert back.to_dict() == u.to_dict()

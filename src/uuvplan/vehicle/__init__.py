"""Closed-loop execution: a 6-DOF AUV model (the REMUS 100), its guidance and autopilot.

Public API
----------
``fly_mission(result, options=None, world=None) -> ClosedLoopResult`` (:mod:`.fly`)
    Fly a saved mission's waypoints with the 6-DOF vehicle through its true world.
``FlyOptions``
    Waypoint tolerance, acceptance circle, ILOS lookahead, control period, vehicle.
``VehicleModel`` (:mod:`.dynamics`)
    The Fossen-form 6-DOF model in the water-relative velocity, RK4-integrated.
``REMUS100``, ``Remus100Params`` (:mod:`.remus100`)
    The shipped vehicle's coefficients, each with its source.
``measure_envelope``, ``planner_limits`` (:mod:`.envelope`)
    The model's measured envelope and the planner limits from it (``vehicle.model``).
"""

from __future__ import annotations

from .dynamics import VehicleModel
from .envelope import Envelope, measure_envelope, planner_limits
from .fly import ClosedLoopResult, FlownLeg, FlyOptions, fly_mission
from .remus100 import REMUS100, Remus100Params

__all__ = [
    "REMUS100",
    "ClosedLoopResult",
    "Envelope",
    "FlownLeg",
    "FlyOptions",
    "Remus100Params",
    "VehicleModel",
    "fly_mission",
    "measure_envelope",
    "planner_limits",
]

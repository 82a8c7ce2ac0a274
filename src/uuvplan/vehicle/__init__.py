"""A 6-DOF AUV model (the REMUS 100), its guidance and autopilot.

Flying a saved mission with them is :mod:`uuvplan.closedloop` (``fly_mission``, ``FlyOptions``),
a layer above the mission and the exports it reads; this package sits just above the
environment, so the mission can plan with the model's measured envelope (``vehicle.model``).

Public API
----------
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
from .remus100 import REMUS100, Remus100Params

__all__ = [
    "REMUS100",
    "Envelope",
    "Remus100Params",
    "VehicleModel",
    "measure_envelope",
    "planner_limits",
]

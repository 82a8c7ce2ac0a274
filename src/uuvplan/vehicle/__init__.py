"""Closed-loop execution: a 6-DOF AUV model (the REMUS 100), its guidance and autopilot.

Public API
----------
``VehicleModel`` (:mod:`.dynamics`)
    The Fossen-form 6-DOF model in the water-relative velocity, RK4-integrated.
``REMUS100``, ``Remus100Params`` (:mod:`.remus100`)
    The shipped vehicle's coefficients, each with its source.
"""

from __future__ import annotations

from .dynamics import VehicleModel
from .remus100 import REMUS100, Remus100Params

__all__ = ["REMUS100", "Remus100Params", "VehicleModel"]

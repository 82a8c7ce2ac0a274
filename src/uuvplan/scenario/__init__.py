"""Scenario: every parameter of one simulated mission, read from and written to TOML.

A :class:`Scenario` is a tree of frozen dataclasses (``area``, ``coast``,
``network``, ``current``, ``obstacles``, ``vehicle``, ``mission``,
``planner``, plus ``name`` and ``seed``) whose defaults are the paper's
(Sec. IV): a 10 km x 10 km x 1 km field on a 1000 x 1000 map, 20 stations
with start station 1 and goal station 20, 2-5 Lamb-Oseen vortices, a
2.82 m/s vehicle (surge 2.7 m/s, sway 0.5 m/s, yaw rate 17 deg/s) and a
14,400 s battery.  ``docs/scenario.md`` lists every key.

The package, by responsibility:

* :mod:`~uuvplan.scenario.schema`: the section dataclasses (units and ranges
  as field metadata; each section validates itself), :class:`Scenario`,
  :func:`validate`;
* :mod:`~uuvplan.scenario.sources`: the registered current kinds
  (``[current.<kind>]`` tables);
* :mod:`~uuvplan.scenario.io`: :func:`default_scenario`, :func:`load_scenario`
  (every mistake a one-line :class:`~uuvplan.errors.ScenarioError` naming the
  field), :func:`write_scenario`, the ``scenario init`` template;
* :mod:`~uuvplan.scenario.build`: :func:`build_world` turns a scenario into a
  :class:`~uuvplan.env.world.World` (same seed, same world);
* :mod:`~uuvplan.scenario.trials`: :func:`perturb_network` moves the stations
  by Gaussian noise (the paper's 30 trials of Table II);
* :mod:`~uuvplan.scenario.summary`: :func:`scenario_summary`.

Station numbers in the file are 1-based as in the paper; everything in the
library is 0-based.  Angles are in degrees in the file, radians inside.
The package imports only ``uuvplan.env``, ``path``, ``registry`` and ``errors``.
"""

from __future__ import annotations

from uuvplan.scenario.build import (
    build_current,
    build_land,
    build_network,
    build_obstacles,
    build_world,
    check_land,
    world_rng,
)
from uuvplan.scenario.io import (
    default_scenario,
    default_scenario_text,
    load_scenario,
    shipped_scenario_text,
    shipped_scenarios,
    write_scenario,
)
from uuvplan.scenario.schema import (
    CHART_SUFFIXES,
    OPEN_SEA,
    SECTIONS,
    AreaConfig,
    CoastConfig,
    CurrentConfig,
    MissionConfig,
    NetworkConfig,
    ObstaclesConfig,
    PlannerConfig,
    Scenario,
    VehicleConfig,
    validate,
)
from uuvplan.scenario.sources import (
    CurrentSettings,
    CurrentSource,
    NetcdfCurrentConfig,
    NoCurrentConfig,
    UniformCurrentConfig,
    VortexCurrentConfig,
    current_kinds,
    current_source,
    register_current_source,
    unregister_current_source,
)
from uuvplan.scenario.summary import scenario_summary
from uuvplan.scenario.trials import perturb_network

#: The built-in current kinds (the registry may hold more: :func:`current_kinds`).
CURRENT_KINDS = ("vortex", "uniform", "none", "netcdf")

__all__ = [
    "CHART_SUFFIXES", "CURRENT_KINDS", "OPEN_SEA", "SECTIONS", "AreaConfig", "CoastConfig", "CurrentConfig",
    "CurrentSettings", "CurrentSource", "MissionConfig", "NetcdfCurrentConfig", "NetworkConfig",
    "NoCurrentConfig", "ObstaclesConfig", "PlannerConfig", "Scenario", "UniformCurrentConfig", "VehicleConfig",
    "VortexCurrentConfig", "build_current", "build_land", "build_network", "build_obstacles", "build_world",
    "check_land", "current_kinds", "current_source", "default_scenario", "default_scenario_text",
    "load_scenario", "perturb_network", "register_current_source", "scenario_summary",
    "shipped_scenario_text", "shipped_scenarios", "unregister_current_source", "validate", "world_rng",
    "write_scenario",
]

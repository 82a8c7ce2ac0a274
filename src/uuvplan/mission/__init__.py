"""The mission: the global-local re-planning loop and its trace (paper Sec. III-C)."""

from uuvplan.mission.loop import Mission, MissionProgress, run_mission
from uuvplan.mission.options import MissionOptions
from uuvplan.mission.result import MissionResult
from uuvplan.mission.vehicle import options_from_scenario

__all__ = ["Mission", "MissionOptions", "MissionProgress", "MissionResult", "options_from_scenario", "run_mission"]

"""Write a mission's report: the trace, Table I and the figures (paper Fig. 8-11)."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from uuvplan.mission.result import MissionResult
from uuvplan.report.table1 import write_table1

log = logging.getLogger(__name__)

#: Figure file names, in the order they are written.
FIGURES = ("fig9_mission_map.png", "fig10_kinematics.png", "fig11_convergence.png", "fig8_leg_current.png")


def write_mission_report(
    result: MissionResult,
    world: Any,
    out_dir: str | Path,
    *,
    figures: bool = True,
    limits: Any = None,
) -> list[Path]:
    """Write ``mission.json``, ``table1.csv``, ``table1.md`` and the figures to ``out_dir``.

    Parameters
    ----------
    result : MissionResult
        The mission trace.
    world : World
        The world the mission ran in (coast, current, obstacles for the maps).
    out_dir : path
        Output directory (created).
    figures : bool
        Also draw the PNG figures.
    limits : VehicleLimits, optional
        Kinematic limits drawn in Fig. 10.

    Returns
    -------
    list of Path
        The files written.
    """
    from uuvplan.report import figures as fig

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    mission_json = out / "mission.json"
    result.save(mission_json)
    written = [mission_json, *write_table1(result, out)]
    if figures:
        written.append(fig.plot_mission_map(result, world, out / FIGURES[0]))
        written.append(fig.plot_kinematics(result, limits, out / FIGURES[1]))
        written.append(fig.plot_convergence(result, out / FIGURES[2]))
        written.append(fig.plot_leg_in_current(result, world, out / FIGURES[3]))
    log.info("report written to %s", out)
    return written

"""State records of a running mission and the typed outcomes its pieces return.

The mission's control flow is decided from these values, never from the
text of the last event: :class:`FollowOutcome` is what following a path
returns, :class:`~uuvplan.mission.result.LegOutcome` how a leg ended (it is
part of the trace), :class:`EventKind` names every event the trace carries.
"""

from __future__ import annotations

import enum
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from uuvplan.mission.result import GlobalPlanRecord, LegOutcome
from uuvplan.route import RouteProblem, RouteResult

FloatArray = NDArray[np.float64]

__all__ = [
    "EventKind",
    "EventLog",
    "FollowOutcome",
    "LegOutcome",
    "MissionProgress",
    "PlanJob",
    "RoutePlan",
    "Speculation",
    "VehicleState",
]


class FollowOutcome(enum.StrEnum):
    """Why following a path stopped (:meth:`uuvplan.mission.execution.Execution.follow`).

    The refinement reasons (``OBSTACLE``, ``CURRENT``, ``TARGET_MOVED``,
    ``LIMIT``, ``TRACK_LOST``) become the ``reason`` of the refined local plan.
    """

    ARRIVED = "arrived"  #: the path's end was reached
    TARGET_DIED = "target-died"  #: the target station left the network
    TARGET_BLOCKED = "target-blocked"  #: a known obstacle covers the target at arrival
    ABORT_FOR_GOAL = "abort-for-goal"  #: finishing the leg would no longer leave time for the goal
    TRACK_LOST = "track-lost"  #: the true current does not let the vehicle hold the track
    OBSTACLE = "obstacle"  #: a known obstacle comes onto the path within the look-ahead
    CURRENT = "current"  #: the current as now known changes the leg time or the holdability
    TARGET_MOVED = "target-moved"  #: a drifting target moved far enough to matter
    LIMIT = "limit"  #: the current as now known pushes the rest of the plan over a limit

    @property
    def refines(self) -> bool:
        """Whether the leg goes on with a refined plan (rather than ending or arriving)."""
        return self in _REFINING


_REFINING = frozenset(
    {FollowOutcome.TRACK_LOST, FollowOutcome.OBSTACLE, FollowOutcome.CURRENT, FollowOutcome.TARGET_MOVED,
     FollowOutcome.LIMIT}
)


class EventKind(enum.StrEnum):
    """Every kind of event in :attr:`MissionResult.events` (the ``"event"`` field)."""

    REFINE = "refine"
    TARGET_DIED = "target-died"
    TARGET_BLOCKED = "target-blocked"
    ABORT_FOR_GOAL = "abort-for-goal"
    TRACK_LOST = "track-lost"
    LEG_ABANDONED = "leg-abandoned"
    NO_FLYABLE_PATH = "no-flyable-path"
    NO_WAY_ON = "no-way-on"
    UNSAFE_PLAN = "unsafe-plan"
    UNFLYABLE_PLAN = "unflyable-plan"
    PLANNER_FAILED = "planner-failed"
    SAFETY = "safety"
    STATION_IN_NO_GO_ZONE = "station-in-no-go-zone"
    CLOSED_BY_CURRENT = "stations-closed-by-current"
    WAY_HOME = "way-home"
    WAIT = "wait"


class EventLog(list[dict[str, Any]]):
    """The mission's event list (plain dicts in the trace) with a typed way to add to it."""

    def add(self, kind: EventKind, t: float, **fields: Any) -> None:
        """Append the event ``kind`` at mission time ``t`` [s] with its ``fields``."""
        self.append({"t": t, "event": kind, **fields})


@dataclass(frozen=True)
class MissionProgress:
    """What a progress callback receives after each leg."""

    t: float
    remaining_time: float
    budget: float
    legs_done: int
    visited: int
    last_station: int
    done: bool
    message: str


@dataclass
class VehicleState:
    """Where the vehicle is and what it has done: mission time ``t`` [s], battery time
    left [s], position ``(x, y, z)`` [m], the station it sits at (``None`` between
    stations), the stations visited (in order) and those it gave up."""

    t: float
    remaining_time: float
    position: FloatArray
    station: int | None
    visited: list[int] = field(default_factory=list)
    missed: set[int] = field(default_factory=set)


@dataclass
class RoutePlan:
    """The route being followed: remaining stations and their expected leg times."""

    record: GlobalPlanRecord
    result: RouteResult
    remaining: list[int]  # stations still to visit, goal last
    expected: list[float]  # expected leg time T_ij for each remaining leg [s]
    factor: float = 1.0  # leg-time correction the plan was made with
    goal_ratio: float = 1.0  # way-home correction of legs into the goal (see LegTimeModel)
    legs_done: int = 0


class PlanJob(NamedTuple):
    """What a route plan job returns."""

    result: RouteResult
    problem: RouteProblem
    travel: FloatArray  #: leg times [s]
    cpu: float  #: CPU time [s] of the thread that ran the job (uuvplan.mission.clock)
    error: str | None = None  #: the planner's exception, when it raised (``result`` is then infeasible)
    wall: float = 0.0  #: wall-clock time [s] the job took
    #: ``(n + 1, n + 1)`` bool: the legs of ``travel`` the current closes (no flyable route)
    closed: NDArray[np.bool_] | None = None


@dataclass
class Speculation:
    """A base-layer plan computed in the background during a leg."""

    target: int
    predicted_arrival: float
    predicted_budget: float
    factor: float  # leg-time correction the background plan uses
    goal_ratio: float  # way-home correction the background plan uses
    future: Future[PlanJob]

"""The mission trace: plain data that round-trips through JSON.

A :class:`MissionResult` records everything a mission did: every global plan
(the columns of the paper's Table I), every local plan and refinement, the
executed trajectory with time stamps and its kinematics (the water-referenced
body-frame velocities and turn rates of every executed segment, in the true
current), every flown limit violation, the visits, collisions and the outcome.
``success`` is a promise to a vehicle operator: the goal was reached with
battery to spare, without a collision and without breaking a limit;
:attr:`MissionResult.verdict` says which of these failed otherwise.
Reports, tables, exports and experiments read nothing else.  Station indices
are 0-based internally; the paper's 1-based labels appear only in reports.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

SCHEMA_VERSION = 3
#: Versions :meth:`MissionResult.from_dict` reads (version 1 has no flown kinematics, version 2
#: no scenario and bathymetry: their worlds cannot be rebuilt from the trace).
READABLE_VERSIONS = (1, 2, 3)


def _plain(value: Any) -> Any:
    """Convert records (dataclasses), numpy scalars/arrays (recursively) into JSON-friendly
    Python objects; a non-finite float becomes None (NaN) or ``"inf"`` / ``"-inf"``.

    A trace holds hundreds of thousands of floats (the trajectory, the flown series), so
    plain lists of finite floats are copied whole after one vectorised check.
    """
    kind = type(value)
    if kind is float:
        return value if math.isfinite(value) else _non_finite(value)
    if kind is int or kind is str or kind is bool or value is None:
        return value
    if kind is list or kind is tuple:
        series = _finite_series(value)
        return series if series is not None else [_plain(v) for v in value]
    if kind is dict:
        return {str(k): _plain(v) for k, v in value.items()}
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return _non_finite(value)
    return value


def _non_finite(value: float) -> Any:
    return None if math.isnan(value) else ("inf" if value > 0 else "-inf")


def _finite_series(value: list[Any] | tuple[Any, ...]) -> list[Any] | None:
    """A copy of ``value`` when it is a list of finite Python floats, or of such rows of one
    length; else None (the caller converts it item by item)."""
    if not value:
        return None
    first = type(value[0])
    if first is float:
        if not all(type(v) is float for v in value):
            return None
        return list(value) if bool(np.isfinite(np.fromiter(value, float, len(value))).all()) else None
    if first is list:
        width = len(value[0])
        if not all(type(r) is list and len(r) == width and all(type(v) is float for v in r) for r in value):
            return None
        flat = np.fromiter((v for r in value for v in r), float, len(value) * width)
        return [list(r) for r in value] if bool(np.isfinite(flat).all()) else None
    return None


@dataclass
class GlobalPlanRecord:
    """One global (base-layer) plan: a column of Table I.

    Attributes
    ----------
    index : int
        0-based order of the plan in the mission.
    t : float
        Mission time at which the plan was made [s].
    from_station : int
        Station the route starts from (0-based).
    route : list of int
        Planned station sequence, from ``from_station`` to the goal (0-based).
    route_time : float
        Estimated route time ``T_R`` [s].
    available_time : float
        Remaining battery time ``T_M`` at planning time [s].
    value : float
        Total value of the route's stations (excluding already collected ones).
    n_stations : int
        Number of stations on the route, start and goal included.
    cost : float
        Route cost ``C_R`` (eq. 10/16) as defined by the route planner.
    cpu_time : float
        CPU time of the plan [s] (of the thread that made it, :mod:`uuvplan.mission.clock`;
        not wall-clock time).
    method : str
        Route planner name.
    reason : str
        Why the plan was made: ``initial``, ``late-leg``, ``station-died``, ``drift``,
        ``safety``.
    history : list of float
        Best cost per DE generation (empty for non-iterative planners).
    exact_value, exact_gap : float or None
        Optimum of the same route problem and the relative gap of this plan
        (``(exact - value) / exact``), when the exact reference ran.
    executed_legs : int
        How many legs of this route were executed before it was replaced
        (``0`` means it was discarded at once).
    """

    index: int
    t: float
    from_station: int
    route: list[int]
    route_time: float
    available_time: float
    value: float
    n_stations: int
    cost: float
    cpu_time: float
    method: str
    reason: str
    history: list[float] = field(default_factory=list)
    exact_value: float | None = None
    exact_gap: float | None = None
    executed_legs: int = 0


@dataclass
class LocalPlanRecord:
    """One local (inner-layer) plan or refinement of a leg.

    ``points`` are the planned path samples ``[x, y, z]`` [m] and ``times`` the
    predicted arrival times [s] at them; ``kinematics`` holds the Fig. 10
    series (heading, pitch [rad], surge, sway [m/s], yaw_rate [rad/s]).
    """

    leg: int
    from_station: int
    to_station: int
    t0: float
    kind: str  # "plan" or "refine"
    reason: str
    points: list[list[float]]
    times: list[float]
    time: float
    length: float
    feasible: bool
    penalties: dict[str, float]
    kinematics: dict[str, list[float]]
    history: list[float]
    cpu_time: float
    method: str


@dataclass
class VisitRecord:
    """A station reached: ``t`` [s], the true station position and the miss distance [m]."""

    station: int
    t: float
    position: list[float]
    distance: float
    value: float


class LegOutcome(enum.StrEnum):
    """How a leg ended (:attr:`LegRecord.outcome`)."""

    REACHED = "reached"  #: the target was visited
    MISSED = "missed"  #: the path ended outside the capture radius and the approaches ran out
    TARGET_DIED = "target-died"  #: the target station left the network
    TARGET_BLOCKED = "target-blocked"  #: an obstacle covers the target when the vehicle would get there
    ABORT_FOR_GOAL = "abort-for-goal"  #: finishing the leg would no longer leave time for the goal
    NO_FLYABLE_PATH = "no-flyable-path"  #: no path within the vehicle's limits
    NO_WAY_ON = "no-way-on"  #: the flyable way there arrives where no flyable way leads on
    ABANDONED = "abandoned"  #: the leg's re-planning budget ran out


@dataclass
class LegRecord:
    """One executed leg: expected ``T_ij`` versus actual ``T_p`` [s], and how it ended."""

    index: int
    from_station: int
    to_station: int
    t_start: float
    t_end: float
    expected_time: float
    actual_time: float
    refinements: int
    reached: bool
    outcome: str = LegOutcome.REACHED.value  # a LegOutcome value


@dataclass
class CollisionRecord:
    """A sample of the executed trajectory inside land or an obstacle."""

    t: float
    position: list[float]
    kind: str  # "land" or "obstacle"
    depth: float  # penetration [m] (obstacles) or 0 for land


@dataclass
class ViolationRecord:
    """A stretch of the executed trajectory that broke a kinematic limit.

    Consecutive executed segments that break the same limit form one record:
    from ``t_start`` to ``t_end`` [s], the worst ``value`` against ``limit``
    (m/s for ``surge``, ``sway``, ``water_speed``; rad/s for ``yaw_rate``; rad for
    ``pitch``; ``holding``: the vehicle could not hold the track, value = ground speed).
    ``position`` [m] is where the worst value occurred.
    """

    quantity: str
    t_start: float
    t_end: float
    value: float
    limit: float
    position: list[float]
    leg: int
    segments: int = 1


@dataclass(frozen=True)
class NetworkRecord:
    """The network as first broadcast, and the truth's station deaths (``MissionResult.stations``).

    Attributes
    ----------
    anchors, positions : list of [x, y, z]
        Mooring anchors and broadcast positions at t = 0 [m].
    values : list of float
        Station values.
    drifting : list of bool
        Which stations drift.
    drift_bounds : list of float
        Excursion bound of each station [m].
    death_times : list of float
        Time [s] each station leaves the network (``inf``: never).
    start, goal : int
        Start and goal station (0-based).
    """

    anchors: list[list[float]]
    positions: list[list[float]]
    values: list[float]
    drifting: list[bool]
    drift_bounds: list[float]
    death_times: list[float]
    start: int
    goal: int

    @classmethod
    def from_stations(cls, stations: dict[str, Any]) -> NetworkRecord:
        """The record of a trace's ``stations`` dict (keys missing in older traces are empty)."""
        n = len(stations.get("anchors", []))
        deaths = stations.get("death_times")
        return cls(
            anchors=[list(map(float, a)) for a in stations.get("anchors", [])],
            positions=[list(map(float, a)) for a in stations.get("positions", stations.get("anchors", []))],
            values=[float(v) for v in stations.get("values", [])],
            drifting=[bool(d) for d in stations.get("drifting", [False] * n)],
            drift_bounds=[float(b) for b in stations.get("drift_bounds", [0.0] * n)],
            death_times=[float(d) for d in deaths] if deaths is not None else [float("inf")] * n,
            start=int(stations.get("start", 0)),
            goal=int(stations.get("goal", max(n - 1, 0))),
        )


@dataclass
class MissionResult:
    """Everything a mission did (see the module docstring)."""

    scenario_name: str
    seed: int | None
    options: dict[str, Any]
    budget: float
    global_plans: list[GlobalPlanRecord]
    local_plans: list[LocalPlanRecord]
    legs: list[LegRecord]
    visits: list[VisitRecord]
    trajectory: list[list[float]]  # rows [t, x, y, z]
    collisions: list[CollisionRecord]
    residual_time: float
    reached_goal: bool
    success: bool
    message: str
    total_value: float
    planning_cpu_time: float  #: planning CPU time of both layers [s] (uuvplan.mission.clock)
    wall_time: float  #: wall-clock time of the whole run [s] (planning, simulation, recording)
    stations: dict[str, Any]  # initial network: anchors, values, drifting, bounds, start, goal, died
    final_cost: float | None = None  # C_R of the executed route, with the initial problem's scale
    anchor: dict[str, float] | None = None  # {"lon":, "lat":} of the local origin (SW corner)
    area_bounds: list[float] = field(default_factory=list)  # [xmin, ymin, xmax, ymax] m
    events: list[dict[str, Any]] = field(default_factory=list)
    violations: list[ViolationRecord] = field(default_factory=list)
    #: Per executed segment (:func:`uuvplan.path.kinematics.kinematic_series` keys, plus ``leg``).
    executed: dict[str, list[float]] = field(default_factory=dict)
    limits: dict[str, Any] = field(default_factory=dict)  # VehicleLimits.to_dict() plus "speed" V [m/s]
    #: The world's generating parameters: the scenario whose world was flown with :attr:`seed`,
    #: as the text of its TOML file (file paths absolute; TOML keeps ``inf``), so any tool can
    #: rebuild the world (:func:`uuvplan.mission.rebuild.world_of`); ``None`` when the mission
    #: was given a world.
    scenario: str | None = None
    #: The depth limit the mission kept to (``DepthLimit.to_dict()``); ``None``: no bathymetry.
    bathymetry: dict[str, Any] | None = None
    #: Whether the mission had ended when the trace was taken: ``False`` for
    #: :meth:`Mission.result() <uuvplan.mission.Mission.result>` mid-mission (``message`` is
    #: then empty) and for a mission stopped before its end (``message`` says by what, e.g.
    #: ``--timeout``).  Traces without the key are finished ones.
    finished: bool = True
    #: The root ``SeedSequence`` of a mission seeded by one (an experiment's run: ``seed`` is
    #: then ``None``), as ``{"entropy": int, "spawn_key": [int, ...]}``, so that its world can be
    #: rebuilt as well (:func:`uuvplan.mission.rebuild.world_of`); ``None`` for an integer seed.
    seed_sequence: dict[str, Any] | None = None
    schema_version: int = SCHEMA_VERSION

    # -- derived quantities -------------------------------------------------------------------
    @property
    def network(self) -> NetworkRecord:
        """:attr:`stations` as a typed record."""
        return NetworkRecord.from_stations(self.stations)

    @property
    def visited_stations(self) -> list[int]:
        """Station sequence actually visited, start and goal included (0-based)."""
        return [v.station for v in self.visits]

    @property
    def n_global_replans(self) -> int:
        """Global plans after the initial one."""
        return max(0, len(self.global_plans) - 1)

    @property
    def n_local_refinements(self) -> int:
        """Local re-plans (refinements) over the mission."""
        return sum(1 for p in self.local_plans if p.kind == "refine")

    @property
    def mission_time(self) -> float:
        """Time used [s]: budget minus residual time."""
        return self.budget - self.residual_time

    @property
    def verdict(self) -> str:
        """``SUCCESS`` or what went wrong, e.g. ``GOAL REACHED WITH 3 LIMIT VIOLATIONS``.

        Success requires all of: goal reached, residual time >= 0, no collision,
        no flown limit violation, no planner that raised (a ``planner-failed`` event: the
        mission flew a stand-in, e.g. ``GOAL REACHED WITH 1 PLANNER FAILURE``).  A trace of a mission that has not ended says
        ``IN PROGRESS``, or ``STOPPED BEFORE THE END`` when it was stopped (its
        ``message`` says by what).
        """
        if self.success and not self.planner_failures:
            return "SUCCESS"
        if not self.finished:
            return "STOPPED BEFORE THE END" if self.message else "IN PROGRESS"
        problems = []
        if self.collisions:
            problems.append(f"{len(self.collisions)} COLLISION{'S' if len(self.collisions) != 1 else ''}")
        if self.violations:
            n = len(self.violations)
            problems.append(f"{n} LIMIT VIOLATION{'S' if n != 1 else ''}")
        if self.residual_time < 0:
            problems.append("THE BATTERY EXHAUSTED")
        failed = self.planner_failures
        if failed:
            problems.append(f"{failed} PLANNER FAILURE{'S' if failed != 1 else ''}")
        if not self.reached_goal:
            return "FAILED: GOAL NOT REACHED" + (" AND " + ", ".join(problems) if problems else "")
        return "GOAL REACHED WITH " + (", ".join(problems) if problems else "AN UNKNOWN FAULT")

    @property
    def planner_failures(self) -> int:
        """Times a planner raised during the mission (``planner-failed`` events)."""
        return sum(1 for e in self.events if e.get("event") == "planner-failed")

    def stations_left(self) -> dict[int, str]:
        """Stations not visited, each with why it was left (0-based index: reason).

        The reason is the last word the mission had on the station: ``died`` (it left the
        network before the mission ended), ``no flyable path``, ``abandoned`` (its leg ran
        out of re-planning budget), ``blocked`` (an obstacle covered it), ``no-go zone``,
        ``closed by current`` (the leg-time estimate found no flyable route into or out of
        it when the route was last planned, so the route planner saw it only at a penalised
        time), or ``out of time`` (never routed or dropped from the route: the battery did
        not cover it).  Start and goal are not counted.
        """
        net = self.network
        visited = set(self.visited_stations)
        end = self.mission_time
        said = {
            "no-flyable-path": "no flyable path",
            "no-way-on": "no way on",
            "leg-abandoned": "abandoned",
            "target-blocked": "blocked",
        }
        last: dict[int, str] = {}
        for event in self.events:
            kind = str(event.get("event", ""))
            if kind in said and "station" in event:
                last[int(event["station"])] = said[kind]
            elif kind == "station-in-no-go-zone":
                for s in event.get("stations", []):
                    last[int(s)] = "no-go zone"
            elif kind == "stations-closed-by-current":
                for s in event.get("reopened", []):
                    if last.get(int(s)) == "closed by current":
                        del last[int(s)]
                for s in event.get("stations", []):
                    last[int(s)] = "closed by current"
            elif kind == "target-died" and "station" in event:
                last[int(event["station"])] = "died"
        out: dict[int, str] = {}
        for i in range(len(net.values)):
            if i in visited or i in (net.start, net.goal):
                continue
            died = i < len(net.death_times) and net.death_times[i] <= end
            out[i] = "died" if died else last.get(i, "out of time")
        return out

    @property
    def unused_battery_fraction(self) -> float:
        """Residual time over the budget (0..1; 0 for an exhausted battery)."""
        return max(0.0, self.residual_time) / self.budget if self.budget > 0 else 0.0

    #: A finished mission that comes home with more than this fraction of its battery while
    #: a station it could still have tried is left is flagged :attr:`hollow`.
    HOLLOW_UNUSED_FRACTION = 0.2

    @property
    def hollow(self) -> bool:
        """Whether the mission left stations that were not dead, charted out or blocked, and
        came home with more than :attr:`HOLLOW_UNUSED_FRACTION` of its battery unused: a
        success in name that did not collect what it could."""
        if not (self.finished and self.reached_goal):
            return False
        if self.unused_battery_fraction <= self.HOLLOW_UNUSED_FRACTION:
            return False
        return any(r not in ("died", "no-go zone") for r in self.stations_left().values())

    def left_summary(self) -> str:
        """The stations left, counted per reason, e.g. ``3 left: 2 no flyable path, 1 died``."""
        left = self.stations_left()
        if not left:
            return "none left"
        counts: dict[str, int] = {}
        for reason in left.values():
            counts[reason] = counts.get(reason, 0) + 1
        parts = ", ".join(f"{n} {r}" for r, n in sorted(counts.items(), key=lambda kv: -kv[1]))
        return f"{len(left)} left: {parts}"

    def violation_counts(self) -> dict[str, int]:
        """Flown limit violations (records) per quantity."""
        out: dict[str, int] = {}
        for v in self.violations:
            out[v.quantity] = out.get(v.quantity, 0) + 1
        return out

    def summary(self) -> str:
        """One-line human summary: the :attr:`verdict`, then what was done (stations in the
        paper's 1-based labels); mid-mission it says ``IN PROGRESS after N legs`` and the
        time so far."""
        status = self.verdict
        left = "residual time"
        if not self.finished:
            n = len(self.legs)
            status += f" after {n} leg{'s' if n != 1 else ''} (t = {self.mission_time:.0f} s)"
            if self.message:
                status += f", {self.message}"
            left = "remaining time"
        elif self.hollow:
            status += (f" (FLAGGED: {100 * self.unused_battery_fraction:.0f} % of the battery "
                       "unused with stations left)")
        route = "-".join(str(s + 1) for s in self.visited_stations)
        waits = [float(e.get("duration", 0.0)) for e in self.events if e.get("event") == "wait"]
        held = (f"held station {len(waits)} time{'s' if len(waits) != 1 else ''} ({sum(waits):,.0f} s), "
                if waits else "")
        return (
            f"{status}: visited {len(self.visits)} stations ({route}), value {self.total_value:g}, "
            f"{left} {self.residual_time:.0f} s of {self.budget:.0f} s "
            f"({100 * self.unused_battery_fraction:.0f} % unused), {self.left_summary()}, "
            f"{self.n_global_replans} global re-plans, {self.n_local_refinements} local refinements, {held}"
            f"{len(self.collisions)} collisions, {len(self.violations)} limit violations, "
            f"planning CPU time {self.planning_cpu_time:.2f} s, run wall-clock time {self.wall_time:.2f} s"
        )

    # -- tables -------------------------------------------------------------------------------
    def to_dataframe(self, kind: str = "legs") -> Any:
        """One kind of record as a :class:`pandas.DataFrame` (pandas is optional).

        Parameters
        ----------
        kind : str
            ``legs``, ``visits``, ``trajectory``, ``global_plans``, ``local_plans``,
            ``executed``, ``violations``, ``collisions``, ``events`` or ``stations``
            (:data:`uuvplan.mission.tables.KINDS` describes each).

        Returns
        -------
        pandas.DataFrame
            One row per record with the trace's values: SI units [s, m, m/s, rad/s],
            0-based station indices, positions as columns ``x, y, z`` [m].

        Raises
        ------
        UuvplanError
            An unknown ``kind``, or pandas is not installed (``pip install pandas``).
        """
        from uuvplan.mission.tables import to_dataframe

        return to_dataframe(self, kind)

    # -- serialisation ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return _plain(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any], name: str = "mission result") -> MissionResult:
        """Inverse of :meth:`to_dict`; raises DataFormatError on a malformed dict.

        Every field is checked against the strict schema of :mod:`uuvplan.mission.trace_schema`
        (types, ranges, row lengths, existing station indices) first; ``name`` (the file)
        prefixes the one-line message.
        """
        from uuvplan.mission.trace_schema import check_mission_dict, check_version

        check_version(data, name, READABLE_VERSIONS)
        data = check_mission_dict(data, name, _required_keys())
        # Version 1 recorded no flown kinematics: its verdict stands as written.
        data["schema_version"] = SCHEMA_VERSION
        data["violations"] = [ViolationRecord(**v) for v in data.get("violations", [])]
        data["global_plans"] = [GlobalPlanRecord(**g) for g in data["global_plans"]]
        data["local_plans"] = [LocalPlanRecord(**p) for p in data["local_plans"]]
        # Version 1 legs carry no outcome: only whether the target was reached.
        data["legs"] = [LegRecord(**{"outcome": "reached" if g.get("reached") else "missed", **g})
                        for g in data["legs"]]
        data["visits"] = [VisitRecord(**v) for v in data["visits"]]
        data["collisions"] = [CollisionRecord(**c) for c in data["collisions"]]
        return cls(**data)

    def save(self, path: str | Path) -> None:
        """Write the result as strict JSON to ``path``: whole or not at all, no NaN/Infinity
        (:func:`uuvplan.jsonio.write_json`; an unwritable path is one UuvplanError line)."""
        from uuvplan.jsonio import write_json

        write_json(path, self.to_dict(), indent=1)

    @classmethod
    def load(cls, path: str | Path) -> MissionResult:
        """Read a result written by :meth:`save` (DataFormatError if malformed).

        The file is read strictly (:func:`uuvplan.mission.trace_schema.read_mission_file`: UTF-8,
        RFC 8259 JSON, bounded size and nesting) and checked field by field.
        """
        from uuvplan.mission.trace_schema import read_mission_file

        return cls.from_dict(read_mission_file(path), name=str(path))


def _required_keys() -> dict[str, set[str]]:
    """Keys without a default, per record dataclass and ``MissionResult`` (the schema's
    required keys come from the classes, so a new field cannot be forgotten)."""
    from dataclasses import MISSING

    classes = (GlobalPlanRecord, LocalPlanRecord, LegRecord, VisitRecord, CollisionRecord,
               ViolationRecord, MissionResult)  # fmt: skip
    return {
        c.__name__: {f.name for f in fields(c) if f.default is MISSING and f.default_factory is MISSING}
        for c in classes
    }

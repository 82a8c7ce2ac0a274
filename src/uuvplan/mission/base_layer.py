"""The mission's base layer: route problems over the known network and their plans.

The route problem always has one extra node, index ``n``, for the vehicle's
own position, so a re-plan from the middle of a leg (the target died) uses
the same machinery as one from a station.  Stations the route may not use
(dead, missed, visited, in a charted no-go zone, covered by an obstacle for
now) are excluded.  With ``concurrent`` options the next plan is computed in
a background thread while a leg is flown (the paper's layers run
concurrently, Sec. III-C) and adopted when the leg ends no later than
predicted; every plan draws from its own child seed, so the concurrent
mission equals the sequential one.
"""

from __future__ import annotations

import itertools
import logging
import threading
from collections.abc import Callable, Collection, Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import UuvplanError
from uuvplan.mission.clock import Stopwatch
from uuvplan.mission.legtime import LegTimeModel
from uuvplan.mission.options import MissionOptions
from uuvplan.mission.planners import route_params
from uuvplan.mission.result import GlobalPlanRecord, LegRecord
from uuvplan.mission.state import EventKind, EventLog, PlanJob, RoutePlan, Speculation, VehicleState
from uuvplan.route import RouteProblem, RouteResult, plan_route

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

class BaseLayer:
    """Route planning for one mission.

    Parameters
    ----------
    world : World
        The truth (only its snapshots and charted static obstacles are read).
    options : MissionOptions
        The route planner and its parameters.
    start, goal : int
        Start and goal station indices.
    reserve : float
        Time kept in hand when planning [s].
    seeds : numpy.random.SeedSequence
        Parent of every plan's seed (one child per plan, in order).
    leg_times : LegTimeModel
        Leg-time estimates and their learned corrections.
    events : EventLog
        Where base-layer events are recorded.
    charge : callable
        Charges compute time [s] to the mission clock (when the options say so).
    """

    def __init__(
        self, world: Any, options: MissionOptions, start: int, goal: int, reserve: float,
        seeds: np.random.SeedSequence, leg_times: LegTimeModel, events: EventLog,
        charge: Callable[[float], None],
    ) -> None:
        self.world = world
        self.options = options
        self.n = int(np.asarray(world.snapshot(0.0).values).size)
        self.start = start
        self.goal = goal
        self.reserve = reserve
        self.seeds = seeds
        self.leg_times = leg_times
        self.events = events
        self.charge = charge
        self.params = route_params(options.global_method, options.global_params)
        self.plans: list[GlobalPlanRecord] = []
        self.first_problem: RouteProblem | None = None
        self.speculation: Speculation | None = None
        self.pool = ThreadPoolExecutor(max_workers=1) if options.concurrent else None
        self._reported_no_go: set[int] = set()
        self._reported_closed: frozenset[int] = frozenset()
        # CPU time [s] of every route plan job, background ones included (adopted or not),
        # each taken in the thread that ran it (uuvplan.mission.clock).
        self.cpu_time = 0.0
        self._cpu_lock = threading.Lock()

    def close(self) -> None:
        """Stop the background thread (waits for a running plan)."""
        if self.pool is not None:
            self.pool.shutdown(wait=True)

    # ------------------------------------------------------------------ the route problem
    def excluded(self, snap: Any, visited: Collection[int], missed: Collection[int],
                 blocked: Mapping[int, float], t: float) -> frozenset[int]:
        """Stations the route may not use at time ``t``: dead, missed, visited, in a
        no-go zone, or covered by an obstacle until after ``t`` (``blocked``: station ->
        time [s]); the goal is never excluded.  Computed by the main thread."""
        alive = np.asarray(snap.alive, dtype=bool)
        excluded = {i for i in range(self.n) if not alive[i] or i in missed}
        excluded |= self.in_no_go_zone(np.asarray(snap.positions, dtype=float), t)
        excluded |= {i for i, until in blocked.items() if until > t}
        excluded |= set(visited) - {self.goal}
        excluded.discard(self.goal)
        return frozenset(excluded)

    def in_no_go_zone(self, positions: FloatArray, t: float) -> set[int]:
        """Stations inside a charted static no-go zone (its uncertainty bound): the
        vehicle cannot visit them without entering the zone, so the route skips them."""
        static = self.world.static_obstacles
        if not static.count:
            return set()
        clearance = static.predicted(t).clearance(t, positions[:, 0], positions[:, 1])
        inside = {int(i) for i in np.flatnonzero(clearance < 0)} - {self.start, self.goal}
        if inside - self._reported_no_go:
            log.info("t=%.0f s: stations %s lie in static no-go zones; not routed",
                     t, sorted(s + 1 for s in inside))
            self.events.add(EventKind.STATION_IN_NO_GO_ZONE, t, stations=sorted(inside))
            self._reported_no_go |= inside
        return inside

    def route_problem(
        self, snap: Any, origin: FloatArray, budget: float, excluded: frozenset[int], t: float,
        factor: float, goal_ratio: float,
    ) -> tuple[RouteProblem, FloatArray, NDArray[np.bool_]]:
        """The route problem from ``origin`` (virtual node ``n``) over the known network, its
        leg times [s] and the legs the current closes (``(n + 1, n + 1)`` bool).

        Reads no mutable mission state (``excluded`` and ``factor`` are passed in),
        so the concurrent base layer can build it in its worker thread."""
        positions = np.vstack([np.asarray(snap.positions, dtype=float), origin[None, :]])
        values = np.append(np.asarray(snap.values, dtype=float), 0.0)
        closed = np.zeros((len(positions), len(positions)), dtype=bool)
        travel = self.leg_times.matrix(positions, snap, t, factor, goal_index=self.goal, goal_ratio=goal_ratio,
                                       closed_out=closed)
        problem = RouteProblem(
            positions=positions,
            values=values,
            travel_time=travel,
            start=self.n,
            goal=self.goal,
            budget=max(budget, 0.0),
            excluded=excluded,
        )
        return problem, travel, closed

    def plan_job(
        self, snap: Any, origin: FloatArray, budget: float, excluded: frozenset[int], t: float,
        rng: np.random.Generator, warm: RouteResult | None, factor: float, goal_ratio: float,
    ) -> PlanJob:
        """Pose and solve one route problem (runs in the worker thread when concurrent).

        Its CPU time (of the thread it runs in) is added to :attr:`cpu_time`."""
        watch = Stopwatch()
        problem, travel, closed = self.route_problem(snap, origin, budget, excluded, t, factor, goal_ratio)
        error = None
        try:
            result = plan_route(
                problem, method=self.options.global_method, rng=rng, params=self.params, warm_start=warm
            )
        except Exception as exc:  # a planner boundary: a failing (registered) planner must not end the mission
            log.warning("t=%.0f s: route planner %r failed: %s", t, self.options.global_method, exc,
                        exc_info=not isinstance(exc, UuvplanError))
            error = f"{type(exc).__name__}: {exc}"
            result = RouteResult(route=[], value=0.0, time=float("inf"), cost=float("inf"), feasible=False,
                                 method=self.options.global_method, message=f"planner failed: {error}")
        cpu, wall = watch.cpu, watch.wall
        with self._cpu_lock:
            self.cpu_time += cpu
        return PlanJob(result, problem, travel, cpu, error, wall, closed)

    # ------------------------------------------------------------------ plans
    def plan(self, st: VehicleState, reason: str, blocked: Mapping[int, float], current: RoutePlan | None,
             adopted: Speculation | None = None) -> tuple[RoutePlan, float]:
        """Make (or adopt a finished background) global plan from the vehicle's position.

        Returns the plan and its CPU time [s] (already in :attr:`cpu_time`)."""
        factor = self.leg_times.factor
        goal_ratio = self.leg_times.goal_ratio
        budget = st.remaining_time - self.reserve
        if adopted is None:
            snap = self.world.snapshot(st.t, st.position)
            rng = np.random.default_rng(self.seeds.spawn(1)[0])
            warm = current.result if current is not None else None
            job = self.plan_job(
                snap, st.position, budget, self.excluded(snap, st.visited, st.missed, blocked, st.t), st.t,
                rng, warm, factor, goal_ratio,
            )
            self.charge(job.wall)  # the vehicle waits for the plan: wall-clock time
        else:
            job = adopted.future.result()
            factor = adopted.factor
            goal_ratio = adopted.goal_ratio
            reason = f"{reason} (concurrent)"
        result, problem, travel, cpu, error = job.result, job.problem, job.travel, job.cpu, job.error
        if self.first_problem is None:
            self.first_problem = problem
        if error is not None:
            self.events.add(EventKind.PLANNER_FAILED, st.t, layer="route", message=error)
        route = self._route_of(result, problem)
        if route is None:
            # Not even the direct leg to the goal fits: head for the goal (safety).
            route = [problem.start, self.goal]
            reason = "safety"
            self.events.add(EventKind.SAFETY, st.t, detail=result.message)
            log.warning("t=%.0f s: no feasible route within T_M; heading for the goal", st.t)
        stations = route[1:]
        if job.closed is not None:
            self._report_closed(st.t, problem, job.closed, set(stations))
        expected = [float(travel[a, b]) for a, b in itertools.pairwise(route)]
        value = float(sum(problem.values[s] for s in stations))
        exact_value = exact_gap = None
        if self.options.exact_reference:
            exact_value, exact_gap = self.exact_reference(problem, value)
        origin = -1 if st.station is None else int(st.station)
        record = GlobalPlanRecord(
            index=len(self.plans),
            t=st.t,
            from_station=origin,
            route=[origin] + [int(s) for s in stations],
            route_time=float(sum(expected)),
            available_time=float(st.remaining_time),
            value=value,
            n_stations=len(route),
            cost=float(result.cost),
            cpu_time=float(cpu),
            method=self.options.global_method,
            reason=reason,
            history=[float(h) for h in result.history],
            exact_value=exact_value,
            exact_gap=exact_gap,
        )
        self.plans.append(record)
        log.info(
            "t=%.0f s: global plan %d (%s): %s, T_R=%.0f s, T_M=%.0f s, value %g",
            st.t, record.index, reason, "-".join(str(s + 1) for s in stations), record.route_time,
            st.remaining_time, value,
        )
        return RoutePlan(record, result, list(stations), expected, factor=factor, goal_ratio=goal_ratio), cpu

    def _report_closed(self, t: float, problem: RouteProblem, closed: NDArray[np.bool_], routed: set[int]) -> None:
        """Say which open stations the current closes, and which it has opened again
        (``stations-closed-by-current``: ``stations`` newly closed, ``reopened``; read by
        :meth:`~uuvplan.mission.result.MissionResult.stations_left`).

        A station is closed when the leg-time estimate's flyable legs (between the vehicle,
        the open stations and the goal) lead from the vehicle to it and from it to the goal
        by no chain at all: the route planner then sees it only at the penalised ``land``
        time, and a station left that way was not left for want of battery.  Routed stations
        are not counted (the local planner is still to try them).  A station excluded for
        another reason (blocked, visited, dead) loses its mark: that reason is its last
        word, and should it be open again and still closed, it is announced again.
        """
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import breadth_first_order

        open_ = [i for i in range(self.n) if i not in problem.excluded and i != self.goal]
        nodes = np.array([problem.start, *open_, self.goal])
        legs = ~closed[np.ix_(nodes, nodes)]
        # A route neither passes through the goal (it ends there) nor comes back to the vehicle.
        out_of = legs.copy()
        out_of[-1, :] = False
        into = legs.copy()
        into[:, 0] = False
        ahead = set(nodes[breadth_first_order(csr_matrix(out_of), 0, directed=True,
                                              return_predecessors=False)].tolist())
        behind = set(nodes[breadth_first_order(csr_matrix(into.T), len(nodes) - 1, directed=True,
                                               return_predecessors=False)].tolist())
        self._reported_closed = self._reported_closed & frozenset(open_)
        now = frozenset(i for i in open_ if i not in routed and not (i in ahead and i in behind))
        reopened = frozenset(i for i in self._reported_closed - now if i in open_)
        new = now - self._reported_closed
        if new or reopened:
            if new:
                log.info("t=%.0f s: the current closes stations %s (no flyable route in or out)",
                         t, sorted(s + 1 for s in new))
            self.events.add(EventKind.CLOSED_BY_CURRENT, t, stations=sorted(new), reopened=sorted(reopened))
            self._reported_closed = (self._reported_closed - reopened) | now

    def _route_of(self, result: RouteResult, problem: RouteProblem) -> list[int] | None:
        if result.feasible and result.route and result.route[0] == problem.start and result.route[-1] == self.goal:
            return [int(s) for s in result.route]
        return None

    def exact_reference(self, problem: RouteProblem, value: float) -> tuple[float | None, float | None]:
        """The exact solver's value on ``problem`` and the plan's relative gap to it
        (``None`` when the problem is too large for ``exact_max_stations`` or unsolved)."""
        open_count = self.n + 1 - len(problem.excluded)
        if open_count > self.options.exact_max_stations:
            return None, None
        try:
            from uuvplan.route import ExactParams

            exact = plan_route(problem, method="exact", params=ExactParams(time_limit=self.options.exact_time_limit))
        except UuvplanError as exc:  # pragma: no cover - defensive: the reference must not stop a mission
            log.warning("exact reference failed: %s", exc)
            return None, None
        if not exact.feasible or exact.value <= 0:
            return (float(exact.value) if exact.feasible else None), None
        return float(exact.value), float((exact.value - value) / exact.value)

    # ------------------------------------------------------------------ speculation
    def speculate(self, st: VehicleState, target: int, predicted_time: float, blocked: Mapping[int, float],
                  current: RoutePlan | None) -> None:
        """Start a background plan from ``target``, assumed reached after ``predicted_time`` [s]."""
        if self.pool is None or target == self.goal:
            self.speculation = None
            return
        snap = self.world.snapshot(st.t, st.position)
        origin = np.asarray(snap.positions, dtype=float)[target]
        predicted_budget = st.remaining_time - predicted_time
        rng = np.random.default_rng(self.seeds.spawn(1)[0])
        warm = current.result if current is not None else None
        t_arrival = st.t + predicted_time
        excluded = self.excluded(snap, set(st.visited) | {target}, st.missed, blocked, t_arrival)
        factor, goal_ratio = self.leg_times.factor, self.leg_times.goal_ratio
        fut = self.pool.submit(
            self.plan_job, snap, origin, predicted_budget - self.reserve, excluded,
            t_arrival, rng, warm, factor, goal_ratio,
        )
        self.speculation = Speculation(target, st.t + predicted_time, predicted_budget, factor, goal_ratio, fut)

    def pop_speculation(self) -> Speculation | None:
        """The background plan started during the last leg (if any), cleared here."""
        speculation, self.speculation = self.speculation, None
        return speculation

    @staticmethod
    def usable(speculation: Speculation | None, leg: LegRecord, remaining_time: float) -> bool:
        """Whether a background plan may be adopted after ``leg``: made from the station
        the leg reached, the leg ended no later than predicted (battery time left [s] at
        least as predicted), and the plan is feasible."""
        if speculation is None or not leg.reached or speculation.target != leg.to_station:
            return False
        return remaining_time >= speculation.predicted_budget and bool(speculation.future.result().result.feasible)

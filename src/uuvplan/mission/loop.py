"""The global-local re-planning loop (paper Sec. III-C, Fig. 2, 4 and 7).

The base layer plans a route over the network the vehicle knows; the inner
layer plans the path of each leg; the vehicle executes it in the
:class:`~uuvplan.env.world.World` (the truth), watching the sensed
environment every ``check_interval`` seconds and refining the remaining path
when an obstacle comes onto it, the current changes, or the target drifts.
After each leg the battery time ``T_M`` drops by the actual leg time, and the
route is re-planned from the reached station when the leg took longer than
expected (``T_p > T_ij``), a station on the route died, or drift changed the
route time.

Time is owned here and only here: planners see immutable snapshots.  Every
random choice comes from one ``SeedSequence``: the world, the base layer and
the inner layer each get their own child stream, and every plan a child of
that, so a mission is reproducible and a concurrent (threaded) base layer
gives the same result as a sequential one.

The route problem always has one extra node, index ``n``, for the vehicle's
own position, so a re-plan from the middle of a leg (the target died) uses
the same machinery as one from a station.
"""

from __future__ import annotations

import functools
import itertools
import logging
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import UuvplanError
from uuvplan.mission.estimates import leg_time_matrix
from uuvplan.mission.flight import FlightRecorder
from uuvplan.mission.options import MissionOptions
from uuvplan.mission.planners import path_params, route_params
from uuvplan.mission.result import (
    CollisionRecord,
    GlobalPlanRecord,
    LegOutcome,
    LegRecord,
    LocalPlanRecord,
    MissionResult,
    VisitRecord,
)
from uuvplan.mission.vehicle import VehicleSpec, mission_setup
from uuvplan.path import LegProblem, PathResult, evaluate_path, plan_path, refine_path
from uuvplan.path.graph_planner import GraphParams
from uuvplan.path.kinematics import pass_times, segment_motion
from uuvplan.path.maneuvers import turn_radius, turn_then_run
from uuvplan.registry import planner_spec
from uuvplan.route import RouteProblem, RouteResult, plan_route

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

#: Length [m] of an evasive run away from an obstacle no plan to the target avoids.
EVASION_DISTANCE = 400.0
#: Current [m/s] allowed for in the ground speed of an evasive turn (its arc radius).
EVASION_CURRENT_ALLOWANCE = 1.0
#: Upper bound of the learned leg-time correction.
MAX_LEG_TIME_FACTOR = 1.6
#: Extra approach attempts allowed for the goal station (it must be reached).
GOAL_APPROACH_ATTEMPTS = 10


#: Re-plan reason of a leg that did not reach its target (others: ``missed-station``).
REPLAN_REASON = {
    LegOutcome.ABORT_FOR_GOAL: "safety",
    LegOutcome.TARGET_BLOCKED: "target-blocked",
    LegOutcome.NO_FLYABLE_PATH: "no-flyable-path",
}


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
class _RoutePlan:
    """The route being followed: remaining stations and their expected leg times."""

    record: GlobalPlanRecord
    result: RouteResult
    remaining: list[int]  # stations still to visit, goal last
    expected: list[float]  # expected leg time T_ij for each remaining leg [s]
    factor: float = 1.0  # leg-time correction the plan was made with
    goal_ratio: float = 1.0  # way-home correction of legs into the goal (see _update_goal_ratio)
    legs_done: int = 0


@dataclass
class _Speculation:
    """A base-layer plan computed in the background during a leg."""

    target: int
    predicted_arrival: float
    predicted_budget: float
    factor: float  # leg-time correction the background plan uses
    goal_ratio: float  # way-home correction the background plan uses
    future: Future[tuple[RouteResult, RouteProblem, FloatArray, float]]


@dataclass
class _State:
    t: float
    remaining_time: float
    position: FloatArray
    station: int | None
    visited: list[int] = field(default_factory=list)
    missed: set[int] = field(default_factory=set)


class Mission:
    """A mission that can be advanced leg by leg.

    Parameters
    ----------
    scenario : uuvplan.scenario.Scenario
        The scenario (world description, vehicle, budget).
    seed : int, SeedSequence or None
        Root of every random stream of the mission; ``None`` takes the
        scenario's seed.
    options : MissionOptions, optional
        Planner choices and re-planning thresholds.
    progress : callable, optional
        Called with a :class:`MissionProgress` after each leg.
    world : World, optional
        A world to use instead of building one from the scenario (tests use
        scripted worlds).
    """

    def __init__(
        self,
        scenario: Any,
        seed: int | np.random.SeedSequence | None = None,
        options: MissionOptions | None = None,
        progress: Callable[[MissionProgress], None] | None = None,
        world: Any = None,
    ) -> None:
        self.options = options or MissionOptions()
        self.scenario = scenario
        setup = mission_setup(scenario, seed, world)
        self.world = setup.world
        self.vehicle: VehicleSpec = setup.vehicle
        self.seed = setup.seed
        self._global_seeds = setup.global_seeds
        self._local_seeds = setup.local_seeds
        self.budget = setup.budget
        self.reserve = self.options.reserve if self.options.reserve is not None else setup.reserve
        self.capture_radius = (
            self.options.capture_radius if self.options.capture_radius is not None else setup.capture_radius
        )
        self._progress = progress
        self._local_spec = planner_spec("path", self.options.local_method)
        planner_spec("route", self.options.global_method)  # an unknown name fails before the mission
        self._route_params = route_params(self.options.global_method, self.options.global_params)
        self._path_params = path_params(self.options.local_method, self.options.local_params)
        # The way-home estimate needs a time, not a path to fly: a small, short DE run
        # (its time can only be longer than the optimum's, so it errs on the safe side).
        self._home_params = path_params(
            self.options.local_method, {"pop_size": 16, "max_generations": 60, **self.options.local_params}
        ) if self.options.local_method == "de" else self._path_params
        snap = self.world.snapshot(0.0)
        self.n = int(np.asarray(snap.values).size)
        self.start = int(snap.start)
        self.goal = int(snap.goal)
        start_xyz = np.asarray(self.world.true_station_position(self.start, 0.0), dtype=float)
        self.state = _State(t=0.0, remaining_time=self.budget, position=start_xyz, station=self.start)
        self.global_plans: list[GlobalPlanRecord] = []
        self.local_plans: list[LocalPlanRecord] = []
        self.legs: list[LegRecord] = []
        self.visits: list[VisitRecord] = [
            VisitRecord(self.start, 0.0, start_xyz.tolist(), 0.0, float(np.asarray(snap.values)[self.start]))
        ]
        self.state.visited.append(self.start)
        self.trajectory: list[list[float]] = [[0.0, *start_xyz.tolist()]]
        self.collisions: list[CollisionRecord] = []
        # What was flown: kinematics, limit violations and the segment being flown (for the
        # heading continuity of every new plan).
        self.flight = FlightRecorder(self.vehicle.limits, self.vehicle.speed)
        self.events: list[dict[str, Any]] = []
        self.planning_time = 0.0
        self._t_wall0 = time.perf_counter()
        self._plan: _RoutePlan | None = None
        self._first_problem: RouteProblem | None = None
        self._leg_ratios: list[float] = []
        self._reported_no_go: set[int] = set()
        self._goal_ratio = 1.0  # way-home correction (see _update_goal_ratio)
        self._blocked: dict[int, float] = {}  # station -> time until which an obstacle covers it
        self._speculation: _Speculation | None = None
        self._pool = ThreadPoolExecutor(max_workers=1) if self.options.concurrent else None
        self.done = False
        self.reached_goal = False
        self.message = ""
        self._initial_stations = self._station_summary(snap)

    # ------------------------------------------------------------------ public stepping API
    def step(self) -> LegRecord | None:
        """Plan if needed, execute one leg, re-plan if needed; ``None`` once done."""
        if self.done:
            return None
        if self._plan is None:
            self._global_plan("initial")
        assert self._plan is not None
        if not self._plan.remaining:
            self._finish("route exhausted before the goal")
            return None
        target = self._plan.remaining[0]
        expected = self._plan.expected[0]
        leg = self._execute_leg(target, expected)
        self._after_leg(leg)
        if self._progress is not None:
            self._progress(
                MissionProgress(
                    t=self.state.t,
                    remaining_time=self.state.remaining_time,
                    budget=self.budget,
                    legs_done=len(self.legs),
                    visited=len(self.visits),
                    last_station=leg.to_station,
                    done=self.done,
                    message=self.message,
                )
            )
        return leg

    def run(self) -> MissionResult:
        """Advance until the mission ends and return its result."""
        try:
            max_legs = 4 * self.n + 20
            while not self.done:
                if len(self.legs) >= max_legs:
                    self._finish(f"stopped after {max_legs} legs without reaching the goal")
                    break
                self.step()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True)
        return self.result()

    def result(self) -> MissionResult:
        """The mission trace so far (complete once :attr:`done`)."""
        success = bool(
            self.done and self.reached_goal and self.state.remaining_time >= 0 and not self.collisions
            and not self.flight.violations
        )
        total_value = float(sum(v.value for v in self.visits))
        anchor = getattr(self.world, "anchor", None)
        bounds = getattr(self.world.land, "bounds", None)
        return MissionResult(
            scenario_name=str(getattr(self.scenario, "name", "scenario")),
            seed=self.seed,
            options=self.options.to_dict(),
            budget=self.budget,
            global_plans=self.global_plans,
            local_plans=self.local_plans,
            legs=self.legs,
            visits=self.visits,
            trajectory=self.trajectory,
            collisions=self.collisions,
            residual_time=float(self.state.remaining_time),
            reached_goal=self.reached_goal,
            success=success,
            message=self.message,
            total_value=total_value,
            planning_cpu_time=float(self.planning_time),
            wall_time=float(time.perf_counter() - self._t_wall0),
            stations=self._initial_stations,
            anchor=None if anchor is None else {"lon": float(anchor.lon), "lat": float(anchor.lat)},
            area_bounds=[] if bounds is None else [float(b) for b in bounds],
            final_cost=self._final_cost(total_value),
            events=self.events,
            violations=list(self.flight.violations),
            executed={k: list(v) for k, v in self.flight.series.items()},
            limits={**self.vehicle.limits.to_dict(), "speed": float(self.vehicle.speed)},
        )

    def _final_cost(self, total_value: float) -> float | None:
        """``C_R`` of the executed route on the scale of the first route problem."""
        if self._first_problem is None:
            return None
        import dataclasses

        used = self.budget - self.state.remaining_time
        # Against the whole battery (the first problem's budget had the reserve taken off).
        problem = dataclasses.replace(self._first_problem, budget=self.budget)
        return float(problem.cost_of(total_value, used))

    # ------------------------------------------------------------------ base layer
    def _excluded(self, snap: Any, visited: set[int], t: float) -> frozenset[int]:
        """Stations the route may not use at time ``t``: dead, missed, visited, in a
        no-go zone, or covered by an obstacle for now (computed by the main thread)."""
        alive = np.asarray(snap.alive, dtype=bool)
        excluded = {i for i in range(self.n) if not alive[i] or i in self.state.missed}
        excluded |= self._in_no_go_zone(np.asarray(snap.positions, dtype=float), t)
        excluded |= {i for i, until in self._blocked.items() if until > t}
        excluded |= visited - {self.goal}
        excluded.discard(self.goal)
        return frozenset(excluded)

    def _route_problem(
        self, snap: Any, origin: FloatArray, budget: float, excluded: frozenset[int], t: float,
        factor: float, goal_ratio: float,
    ) -> tuple[RouteProblem, FloatArray]:
        """The route problem from ``origin`` (virtual node ``n``) over the known network.

        Reads no mutable mission state (``excluded`` and ``factor`` are passed in),
        so the concurrent base layer can build it in its worker thread."""
        positions = np.vstack([np.asarray(snap.positions, dtype=float), origin[None, :]])
        values = np.append(np.asarray(snap.values, dtype=float), 0.0)
        travel = self._leg_times(positions, snap, t, factor, goal_index=self.goal, goal_ratio=goal_ratio)
        problem = RouteProblem(
            positions=positions,
            values=values,
            travel_time=travel,
            start=self.n,
            goal=self.goal,
            budget=max(budget, 0.0),
            excluded=excluded,
        )
        return problem, travel

    def _in_no_go_zone(self, positions: FloatArray, t: float) -> set[int]:
        """Stations inside a charted static no-go zone (its uncertainty bound): the
        vehicle cannot visit them without entering the zone, so the route skips them."""
        static = getattr(self.world, "static_obstacles", None)
        if static is None or not static.count:
            return set()
        clearance = static.predicted(t).clearance(t, positions[:, 0], positions[:, 1])
        inside = {int(i) for i in np.flatnonzero(clearance < 0)} - {self.start, self.goal}
        if inside - self._reported_no_go:
            log.info("t=%.0f s: stations %s lie in static no-go zones; not routed",
                     t, sorted(s + 1 for s in inside))
            self.events.append({"t": t, "event": "station-in-no-go-zone", "stations": sorted(inside)})
            self._reported_no_go |= inside
        return inside

    def _solve_route(
        self, problem: RouteProblem, rng: np.random.Generator, warm: RouteResult | None
    ) -> RouteResult:
        return plan_route(
            problem, method=self.options.global_method, rng=rng, params=self._route_params, warm_start=warm
        )

    def _plan_route_job(
        self, snap: Any, origin: FloatArray, budget: float, excluded: frozenset[int], t: float,
        rng: np.random.Generator, warm: RouteResult | None, factor: float, goal_ratio: float,
    ) -> tuple[RouteResult, RouteProblem, FloatArray, float]:
        t0 = time.perf_counter()
        problem, travel = self._route_problem(snap, origin, budget, excluded, t, factor, goal_ratio)
        result = self._solve_route(problem, rng, warm)
        return result, problem, travel, time.perf_counter() - t0

    def _global_plan(
        self, reason: str, adopted: _Speculation | None = None
    ) -> None:
        """Make (or adopt a finished background) global plan from the vehicle's position."""
        st = self.state
        factor = self.leg_time_factor
        goal_ratio = self._goal_ratio
        budget = st.remaining_time - self.reserve
        if adopted is None:
            snap = self.world.snapshot(st.t, st.position)
            rng = np.random.default_rng(self._global_seeds.spawn(1)[0])
            warm = self._plan.result if self._plan is not None else None
            result, problem, travel, cpu = self._plan_route_job(
                snap, st.position, budget, self._excluded(snap, set(st.visited), st.t), st.t, rng,
                warm, factor, goal_ratio,
            )
            self._charge(cpu)
        else:
            result, problem, travel, cpu = adopted.future.result()
            factor = adopted.factor
            goal_ratio = adopted.goal_ratio
            reason = f"{reason} (concurrent)"
        self.planning_time += cpu
        if self._first_problem is None:
            self._first_problem = problem
        route = self._route_from_result(result, problem, travel)
        if route is None:
            # Not even the direct leg to the goal fits: head for the goal (safety).
            route = [problem.start, self.goal]
            reason = "safety"
            self.events.append({"t": st.t, "event": "safety", "detail": result.message})
            log.warning("t=%.0f s: no feasible route within T_M; heading for the goal", st.t)
        stations = route[1:]
        expected = [float(travel[a, b]) for a, b in itertools.pairwise(route)]
        value = float(sum(problem.values[s] for s in stations))
        exact_value = exact_gap = None
        if self.options.exact_reference:
            exact_value, exact_gap = self._exact_reference(problem, value)
        record = GlobalPlanRecord(
            index=len(self.global_plans),
            t=st.t,
            from_station=-1 if st.station is None else int(st.station),
            route=[(-1 if st.station is None else int(st.station))] + [int(s) for s in stations],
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
        self.global_plans.append(record)
        self._plan = _RoutePlan(record, result, list(stations), expected, factor=factor, goal_ratio=goal_ratio)
        log.info(
            "t=%.0f s: global plan %d (%s): %s, T_R=%.0f s, T_M=%.0f s, value %g",
            st.t, record.index, reason, "-".join(str(s + 1) for s in stations), record.route_time,
            st.remaining_time, value,
        )

    def _route_from_result(self, result: RouteResult, problem: RouteProblem, travel: FloatArray) -> list[int] | None:
        if result.feasible and result.route and result.route[0] == problem.start and result.route[-1] == self.goal:
            return [int(s) for s in result.route]
        return None

    def _exact_reference(self, problem: RouteProblem, value: float) -> tuple[float | None, float | None]:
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

    def _speculate(self, target: int, predicted_time: float) -> None:
        """Start a background base-layer plan from ``target`` (paper: layers run concurrently)."""
        if self._pool is None or target == self.goal:
            self._speculation = None
            return
        st = self.state
        snap = self.world.snapshot(st.t, st.position)
        origin = np.asarray(snap.positions, dtype=float)[target]
        predicted_budget = st.remaining_time - predicted_time
        rng = np.random.default_rng(self._global_seeds.spawn(1)[0])
        warm = self._plan.result if self._plan is not None else None
        t_arrival = st.t + predicted_time
        excluded = self._excluded(snap, set(st.visited) | {target}, t_arrival)
        fut = self._pool.submit(
            self._plan_route_job, snap, origin, predicted_budget - self.reserve, excluded,
            t_arrival, rng, warm, self.leg_time_factor, self._goal_ratio,
        )
        self._speculation = _Speculation(
            target, st.t + predicted_time, predicted_budget, self.leg_time_factor, self._goal_ratio, fut
        )

    # ------------------------------------------------------------------ inner layer
    def _leg_problem(self, snap: Any, target_xyz: FloatArray) -> LegProblem:
        st = self.state
        goal = np.asarray(target_xyz, dtype=float).copy()
        if snap.land is not None and not bool(snap.land.is_water(goal[0], goal[1])):
            # Sonar noise can put a sensor that sits next to the shore or the area's edge
            # on land as heard; aim for the nearest water (within the capture radius).
            gx, gy = snap.land.nearest_water(goal[0], goal[1])
            goal[:2] = float(gx), float(gy)
        return LegProblem(
            start=st.position.copy(),
            goal=goal,
            t0=st.t,
            speed=self.vehicle.speed,
            current=snap.current,
            land=snap.land,
            obstacles=snap.obstacles,
            limits=self.vehicle.limits,
            bounds=tuple(snap.land.bounds) if snap.land is not None else None,
            entry=self.flight.entry,
        )

    def _local_plan(
        self, leg: int, target: int, snap: Any, kind: str, reason: str, previous: PathResult | None
    ) -> PathResult:
        problem = self._leg_problem(snap, np.asarray(snap.positions, dtype=float)[target])
        rng = np.random.default_rng(self._local_seeds.spawn(1)[0])
        params = self._path_params
        t0 = time.perf_counter()
        path = None
        if reason == "approach" and problem.distance <= self.options.approach_distance:
            # A short final correction: the straight segment, when it is safe and holdable,
            # beats a B-spline squeezed into a few hundred metres.
            straight = np.linspace(problem.start, problem.goal, max(2, int(problem.distance // 10.0) + 2))
            candidate = evaluate_path(problem, straight, method="straight")
            if candidate.feasible:
                path = candidate
        if path is None and previous is not None and self.options.local_method == "de":
            path = refine_path(previous, problem, rng, params)
        elif path is None and previous is not None and self._local_spec.refines:
            # A registered planner that can re-plan warm: it gets the path being flown.
            path = plan_path(problem, method=self.options.local_method, rng=rng, params=params, warm_start=previous)
        elif path is None:
            try:
                path = plan_path(problem, method=self.options.local_method, rng=rng, params=params)
            except UuvplanError as exc:
                # E.g. the graph finds no water route: the straight leg stands in, is found
                # unsafe or unflyable below, and the station is left (or the goal flown honestly).
                log.info("t=%.0f s: %s planner failed: %s", self.state.t, self.options.local_method, exc)
                self.events.append({"t": self.state.t, "event": "planner-failed", "leg": leg, "message": str(exc)})
                straight = np.linspace(problem.start, problem.goal, max(2, int(problem.distance // 10.0) + 2))
                path = evaluate_path(problem, straight, method="straight")
        if not self._safe(path, problem):
            path = self._safer_path(problem, path, rng, leg, previous)
        if not _flyable(path):
            path = self._flyable_path(problem, path, rng, leg, must_reach=target == self.goal)
        cpu = time.perf_counter() - t0
        self.planning_time += cpu
        self._charge(cpu)
        st = self.state
        self.local_plans.append(
            LocalPlanRecord(
                leg=leg,
                from_station=-1 if st.station is None else int(st.station),
                to_station=int(target),
                t0=st.t,
                kind=kind,
                reason=reason,
                points=np.asarray(path.points).tolist(),
                times=np.asarray(path.times).tolist(),
                time=float(path.time),
                length=float(path.length),
                feasible=bool(path.feasible),
                penalties={k: float(v) for k, v in path.penalties.items()},
                kinematics={k: np.asarray(v).tolist() for k, v in path.kinematics.items()},
                history=[float(h) for h in path.history],
                cpu_time=float(cpu),
                method=path.method,
            )
        )
        return path

    def _target_blocked(self, snap: Any, path: PathResult, k: int, target: int) -> bool:
        """Whether a known obstacle covers the target when the vehicle would get there soon.

        No path avoids an obstacle that covers the station itself, so the vehicle
        leaves that station for now (it is skipped for ``obstacle_horizon`` seconds)
        rather than fly into the obstacle.  The goal is never skipped.
        """
        if target == self.goal or not snap.obstacles.count:
            return False
        st = self.state
        arrival = st.t + float(path.times[-1] - path.times[k])
        if arrival - st.t > self.options.obstacle_horizon:
            return False
        xyz = np.asarray(snap.positions, dtype=float)[target]
        return bool(float(snap.obstacles.clearance(arrival, xyz[0], xyz[1])) < 0)

    def _goal_in_danger(self, snap: Any, path: PathResult, k: int, target: int) -> bool:
        """Whether finishing this leg and then going to the goal no longer fits ``T_M``.

        Estimated as the rest of the planned leg (its predicted duration) plus
        the leg-time estimate from the target to the goal; the vehicle must keep
        the reserve in hand (issue: the route always keeps enough time to reach
        the goal from where the vehicle is).
        """
        st = self.state
        rest = float(path.times[-1] - path.times[k]) * self.leg_time_factor
        positions = np.asarray(snap.positions, dtype=float)[[target, self.goal]]
        onward = float(self._leg_times(positions, snap, st.t, goal_index=1)[0, 1])
        return rest + onward > st.remaining_time - self.reserve

    def _near_contact(self, obstacles: Any, pts: FloatArray, times: FloatArray, t_now: float) -> bool:
        """Whether the path meets a known obstacle within the look-ahead horizon.

        Predicted uncertainty circles grow with the prediction time, so a contact
        far ahead is a poor reason to re-plan now: the vehicle senses again and
        refines as it comes closer (paper Fig. 4).
        """
        if not obstacles.count:
            return False
        # Contact at the target itself cannot be avoided by any path (the station lies in
        # an obstacle's uncertainty circle at arrival): ignore the contacts near the target,
        # out to the covering circle's diameter, and re-check as the prediction sharpens.
        zone = self.options.goal_zone
        if np.isfinite(times[-1]):
            cx, cy, r = obstacles.circles(times[-1])
            covering = np.hypot(cx - pts[-1, 0], cy - pts[-1, 1]) < r
            if np.any(covering):
                zone = max(zone, 2.0 * float(np.max(r[covering])))
        near = np.isfinite(times) & (times - t_now <= self.options.obstacle_horizon)
        near &= np.linalg.norm(pts[:, :2] - pts[-1, :2], axis=1) > zone
        if not np.any(near):
            return False
        return bool(np.any(obstacles.clearance(times[near], pts[near, 0], pts[near, 1]) < 0))

    def _safe(self, path: PathResult, problem: LegProblem) -> bool:
        """A plan the vehicle may fly: clear of land, holdable, no near obstacle contact."""
        if float(path.penalties.get("land", 0.0)) > 0 or not np.all(np.isfinite(path.times)):
            return False
        pts = np.asarray(path.points, dtype=float)
        return not self._near_contact(problem.obstacles, pts, np.asarray(path.times, dtype=float), problem.t0)

    def _safer_path(
        self,
        problem: LegProblem,
        path: PathResult,
        rng: np.random.Generator,
        leg: int,
        previous: PathResult | None,
    ) -> PathResult:
        """A plan that touches land or a near obstacle is never flown while another exists.

        Tries a fresh plan (a refinement's warm start can trap it), then, for land
        contact, the graph reference on the leg frozen at its start (steady current; obstacles swept
        along their predicted tracks, then only where they are now): fast
        Dijkstra, re-evaluated in the real problem.  Land is absolute, predicted
        obstacles are not: a land-free plan always wins, and when no new plan is
        land-free the vehicle keeps the path it is flying.  Nothing is tried when
        the vehicle is already inside an obstacle's uncertainty circle (every
        path starts in contact there; the next refinement sees it clear).
        """
        start = problem.start
        inside = problem.obstacles.count and float(
            problem.obstacles.clearance(problem.t0, start[0], start[1])
        ) < 0
        candidates = [path]
        if not inside:
            attempts = []
            if path.method != self.options.local_method:
                attempts.append(lambda: plan_path(problem, method=self.options.local_method, rng=rng,
                                                  params=self._path_params))
            if _on_land(path):
                # The graph reference only for land (absolute); predicted obstacle contacts
                # are left to a fresh plan and to the refinements as the prediction sharpens.
                for sweep in (True, False):
                    attempts.append(functools.partial(_graph_reference, problem, sweep))
            for attempt in attempts:
                try:
                    alt = attempt()
                except UuvplanError as exc:  # e.g. the graph finds no water route
                    log.info("fallback plan failed: %s", exc)
                    continue
                candidates.append(alt)
                if self._safe(alt, problem):
                    break
        best = min(candidates, key=lambda p: (_on_land(p), not self._safe(p, problem),
                                              _collision_penalty(p), p.time))
        kept = False
        if _on_land(best) and previous is not None and not _on_land(previous):
            best, kept = previous, True
        if not self._safe(best, problem) and not _on_land(best):
            evasion = self._evasion(problem)
            if evasion is not None:
                best = evasion
        self.events.append(
            {"t": self.state.t, "event": "unsafe-plan", "leg": leg, "resolved": self._safe(best, problem),
             "method": best.method, "kept_previous": kept, "vehicle_in_obstacle_circle": bool(inside)}
        )
        return best

    def _flyable_path(
        self, problem: LegProblem, path: PathResult, rng: np.random.Generator, leg: int, must_reach: bool = False
    ) -> PathResult:
        """The mission flies only plans within the vehicle's limits when one exists.

        A plan that breaks a kinematic limit (surge, sway, yaw rate at a vertex
        or at the junction, a track that cannot be held) is re-planned.  First
        the graph reference with the limits as hard constraints (edges that
        break the sway or surge limit removed) on the leg frozen at its start,
        without obstacles, re-evaluated in the real problem: a fast existence
        test (obstacles are left to DE and the refinements).  When the
        lattice has no route within the limits, no flyable path is assumed to
        exist (the time-varying current changes little over a leg) and nothing
        more is tried.  Otherwise DE runs again, warm-started from that route
        (a larger budget when the route itself is not flyable, e.g. a kink at
        the junction; the goal gets that run even without a lattice route).
        The best flyable and safe plan wins; otherwise the
        least violating one is returned, and the caller drops the target (the
        goal: flies it, and the flown violations are recorded).
        """
        d = max(problem.distance, 1.0)
        hard = GraphParams(spacing=max(d / 40.0, 25.0), radius=3, n_sub=2, hard_limits=True)
        candidates = [path]
        try:
            lattice: PathResult | None = _graph_reference(problem, None, hard)
        except UuvplanError as exc:  # no lattice route within the limits
            log.info("t=%.0f s: no route within the limits: %s", self.state.t, exc)
            lattice = None
        if lattice is not None:
            candidates.append(lattice)
        if self.options.local_method == "de" and (lattice is not None or must_reach):
            # The goal must be reached: it gets the large DE budget even when the lattice found
            # no route within the limits (a least-violating plan is better than none).
            budget = {} if lattice is not None and _flyable(lattice) else {"pop_size": 40, "max_generations": 300}
            params = path_params("de", {**self.options.local_params, **budget})
            try:
                candidates.append(plan_path(problem, method="de", rng=rng, params=params, warm_start=lattice))
            except UuvplanError as exc:
                log.info("flyable re-plan failed: %s", exc)
        best = min(candidates, key=lambda c: (_on_land(c), not self._safe(c, problem), not _flyable(c),
                                              _limit_excess(c), c.time))
        self.events.append({"t": self.state.t, "event": "unflyable-plan", "leg": leg,
                            "resolved": _flyable(best), "method": best.method})
        return best

    def _evasion(self, problem: LegProblem) -> PathResult | None:
        """A short straight run away from the nearest known obstacle, when no plan to the
        target avoids it: the vehicle gives way, then re-plans to the target from there.

        Directions are tried from straight away from the obstacle's centre outwards
        (up to 120 deg off); the run is ``EVASION_DISTANCE`` or twice the obstacle's
        radius, whichever is longer, after an arc from the flown track direction
        (:func:`uuvplan.path.maneuvers.turn_then_run`), and must be clear of land
        and of near contacts; a run within the vehicle's limits is preferred.
        """
        obstacles = problem.obstacles
        if not obstacles.count:
            return None
        start = problem.start
        cx, cy, r = obstacles.circles(problem.t0)
        gap = np.hypot(cx - start[0], cy - start[1]) - r
        j = int(np.argmin(gap))
        away = np.arctan2(start[1] - cy[j], start[0] - cx[j])
        length = max(EVASION_DISTANCE, 2.0 * float(r[j]))
        lim = self.vehicle.limits
        # The run starts along the flown track and turns on an arc well inside the yaw limit.
        radius = turn_radius(lim.yaw_rate_max, lim.surge_max + EVASION_CURRENT_ALLOWANCE)
        entry = problem.entry
        heading = None if entry is None else entry.track_heading
        fallback = None
        for turn in np.radians([0, 30, -30, 60, -60, 90, -90, 120, -120]):
            pts = turn_then_run(start, heading, float(away + turn), length, radius)
            try:
                candidate = evaluate_path(problem, pts, method="evasion")
            except (UuvplanError, ValueError):
                continue
            if self._safe(candidate, problem):
                if _flyable(candidate):
                    return candidate
                fallback = fallback or candidate
        return fallback

    def _disturbance(self, path: PathResult, k: int, snap: Any, target: int) -> str | None:
        """Why the remaining path ``path.points[k:]`` must be refined, or ``None``."""
        pts = np.asarray(path.points, dtype=float)[k:]
        if pts.shape[0] < 2:
            return None
        st = self.state
        ahead = segment_motion(pts, st.t, self.vehicle.speed, snap.current, self.vehicle.limits, tol=1e-3)
        est_times, ok = pass_times(ahead)
        if self._near_contact(snap.obstacles, pts, est_times, st.t):
            return "obstacle"
        target_xyz = np.asarray(snap.positions, dtype=float)[target]
        remaining = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
        # A drifting target moves all the time; re-plan only when the move matters for
        # the rest of the leg (the final approach corrects small misses).
        if np.linalg.norm(target_xyz - pts[-1]) > max(
            self.capture_radius, self.options.target_move_fraction * remaining
        ):
            return "target-moved"
        planned = float(path.times[-1] - path.times[k])
        predicted = float(est_times[-1] - est_times[0])
        if not np.all(ok):
            return "current"
        lim = self.vehicle.limits
        if path.feasible and (np.any(np.abs(ahead.sway) > lim.sway_max + 1e-6)
                              or np.any(ahead.surge > lim.surge_max + 1e-6)):
            # The current as now known pushes the rest of a flyable plan over a limit.
            return "limit"
        if planned > 0 and abs(predicted - planned) > self.options.current_change_threshold * planned:
            return "current"
        return None

    def _execute_leg(self, target: int, expected: float) -> LegRecord:
        """Plan, execute and refine the path to ``target`` in the true world."""
        st = self.state
        leg_index = len(self.legs)
        t_start = st.t
        from_station = st.station
        snap = self.world.snapshot(st.t, st.position)
        path = self._local_plan(leg_index, target, snap, "plan", "leg", None)
        if target != self.goal and not _flyable(path):
            # No plan within the vehicle's limits: leave this station (the route is re-planned).
            self.events.append({"t": st.t, "event": "no-flyable-path", "station": int(target)})
            return self._leg_record(leg_index, from_station, target, t_start, expected, 0,
                                    LegOutcome.NO_FLYABLE_PATH)
        self._speculate(target, float(path.time))
        refinements = 0
        approach_left = GOAL_APPROACH_ATTEMPTS if target == self.goal else 2
        # Hard stop on re-planning within one leg (refinements + approaches + track losses).
        attempts_left = self.options.max_refinements_per_leg + approach_left + 4
        watch = True
        st.station = None
        result = LegOutcome.MISSED
        while True:
            outcome = self._follow(path, target, watch)
            if outcome == "arrived":
                true_xyz = np.asarray(self.world.true_station_position(target, st.t), dtype=float)
                miss = float(np.linalg.norm(true_xyz - st.position))
                if miss <= self.capture_radius:
                    result = LegOutcome.REACHED
                    value = float(np.asarray(self.world.snapshot(st.t, st.position).values)[target])
                    self.visits.append(VisitRecord(int(target), st.t, true_xyz.tolist(), miss, value))
                    st.visited.append(int(target))
                    st.station = int(target)
                    break
                if approach_left <= 0:
                    break
                approach_left -= 1
                reason = "approach"
            elif outcome == "target-died":
                self.events.append({"t": st.t, "event": "target-died", "station": int(target)})
                result = LegOutcome.TARGET_DIED
                break
            elif outcome in ("abort-for-goal", "target-blocked"):
                result = LegOutcome(outcome)
                break
            else:
                reason = outcome
                if refinements >= self.options.max_refinements_per_leg and outcome not in (
                        "track-lost", "obstacle", "limit"):
                    # Enough refinements in this leg: follow the current path to its end.
                    watch = False
                    continue
            attempts_left -= 1
            if attempts_left < 0:
                self.events.append({"t": st.t, "event": "leg-abandoned", "station": int(target)})
                result = LegOutcome.ABANDONED
                break
            refinements += 1
            snap = self.world.snapshot(st.t, st.position)
            if not np.asarray(snap.alive, dtype=bool)[target]:
                self.events.append({"t": st.t, "event": "target-died", "station": int(target)})
                result = LegOutcome.TARGET_DIED
                break
            path = self._local_plan(leg_index, target, snap, "refine", reason, path)
            if target != self.goal and not _flyable(path):
                self.events.append({"t": st.t, "event": "no-flyable-path", "station": int(target)})
                result = LegOutcome.NO_FLYABLE_PATH
                break
            watch = True
        return self._leg_record(leg_index, from_station, target, t_start, expected, refinements, result)

    def _leg_record(self, index: int, from_station: int | None, target: int, t_start: float, expected: float,
                    refinements: int, outcome: LegOutcome) -> LegRecord:
        st = self.state
        reached = outcome is LegOutcome.REACHED
        if not reached and target != self.goal:
            if outcome is LegOutcome.TARGET_BLOCKED:
                self._blocked[int(target)] = st.t + self.options.obstacle_horizon
            else:
                st.missed.add(int(target))
        record = LegRecord(
            index=index,
            from_station=-1 if from_station is None else int(from_station),
            to_station=int(target),
            t_start=t_start,
            t_end=st.t,
            expected_time=float(expected),
            actual_time=float(st.t - t_start),
            refinements=refinements,
            reached=reached,
            outcome=outcome.value,
        )
        self.legs.append(record)
        return record

    def _follow(self, path: PathResult, target: int, watch: bool = True) -> str:
        """Execute ``path`` from the vehicle's position until it ends or must be refined.

        Returns ``"arrived"``, ``"target-died"``, ``"track-lost"`` or a
        disturbance reason (``obstacle``, ``current``, ``target-moved``).
        """
        st = self.state
        pts = np.asarray(path.points, dtype=float)
        # Start from the sample nearest to the vehicle (a refined path starts there); should the
        # vehicle not sit on it, the way there is flown (and recorded) too.
        k0 = int(np.argmin(np.linalg.norm(pts - st.position, axis=1)))
        pts = pts[k0:]
        if float(np.linalg.norm(pts[0] - st.position)) > 1e-6:
            pts = np.vstack([st.position[None, :], pts])
        if pts.shape[0] < 2:
            st.position = pts[-1].copy()
            return "arrived"
        # The true motion along the plan (the same model the planner used, in the true current).
        flown = segment_motion(pts, st.t, self.vehicle.speed, self.world.current, self.vehicle.limits, tol=1e-3)
        times, ok = pass_times(flown)
        n = pts.shape[0]
        last = n - 1
        if not np.all(ok):
            bad = int(np.argmin(ok))
            last = max(1, bad - 1) if bad > 0 else 0
            if last == 0:
                # Cannot even start along this path in the true current.
                self.events.append({"t": st.t, "event": "track-lost"})
                return "track-lost"
        if watch and self._target_blocked(self.world.snapshot(st.t, st.position), path, k0, target):
            self.events.append({"t": st.t, "event": "target-blocked", "station": int(target)})
            return "target-blocked"
        k = 0
        while k < last:
            t_check = times[k] + self.options.check_interval
            k_next = int(np.searchsorted(times, t_check, side="left"))
            k_next = min(max(k_next, k + 1), last)
            self._advance(pts[k : k_next + 1], times[k : k_next + 1], flown, k)
            k = k_next
            if k >= last:
                break
            snap = self.world.snapshot(st.t, st.position)
            if not np.asarray(snap.alive, dtype=bool)[target]:
                return "target-died"
            if watch and self._target_blocked(snap, path, k0 + k, target):
                self.events.append({"t": st.t, "event": "target-blocked", "station": int(target)})
                return "target-blocked"
            if target != self.goal and self._goal_in_danger(snap, path, k0 + k, target):
                self.events.append({"t": st.t, "event": "abort-for-goal", "station": int(target)})
                return "abort-for-goal"
            if not watch:
                # Out of refinements for current and drift, but obstacles stay safety-critical.
                rest = pts[k:]
                if rest.shape[0] > 1:
                    est, _ = pass_times(segment_motion(rest, st.t, self.vehicle.speed, snap.current,
                                                        self.vehicle.limits, tol=1e-3))
                    if self._near_contact(snap.obstacles, rest, est, st.t):
                        self.events.append({"t": st.t, "event": "refine", "reason": "obstacle",
                                            "station": int(target)})
                        return "obstacle"
                continue
            reason = self._disturbance(path, k0 + k, snap, target)
            if reason is not None:
                self.events.append({"t": st.t, "event": "refine", "reason": reason, "station": int(target)})
                return reason
        if last < n - 1:
            self.events.append({"t": st.t, "event": "track-lost"})
            return "track-lost"
        return "arrived"

    def _advance(self, pts: FloatArray, times: FloatArray, flown: Any, first: int) -> None:
        """Move the vehicle along executed samples; record trajectory, kinematics, violations, contacts.

        ``flown`` is the true motion of the plan being flown and ``first`` the
        index of its segment that starts at ``pts[0]``.
        """
        st = self.state
        self.collisions.extend(self.flight.contacts(self.world, pts, times))
        self.flight.record(pts, times, flown, first, len(self.legs))
        for i in range(1, pts.shape[0]):
            self.trajectory.append([float(times[i]), *pts[i].tolist()])
        dt = float(times[-1] - st.t)
        st.t = float(times[-1])
        st.remaining_time -= dt
        st.position = pts[-1].copy()

    # ------------------------------------------------------------------ after a leg
    def _after_leg(self, leg: LegRecord) -> None:
        st = self.state
        plan = self._plan
        assert plan is not None
        plan.remaining.pop(0)
        plan.expected.pop(0)
        plan.legs_done += 1
        plan.record.executed_legs = plan.legs_done
        speculation, self._speculation = self._speculation, None
        if leg.reached and leg.expected_time > 0:
            # Ratio against the uncorrected model (expected times carry the factor of their plan).
            self._leg_ratios.append(leg.actual_time / (leg.expected_time / plan.factor))
        if leg.reached and leg.to_station == self.goal:
            self._finish("goal reached" if st.remaining_time >= 0 else "goal reached after the battery ran out")
            return
        if not leg.reached and leg.to_station == self.goal:
            self._finish("the goal station could not be reached")
            return
        self._update_goal_ratio()
        reason = self._replan_reason(leg)
        if reason is None:
            return
        adopted = None
        if speculation is not None and leg.reached and speculation.target == leg.to_station:
            # Usable when the leg ended no later than the inner layer predicted.
            if st.remaining_time >= speculation.predicted_budget and speculation.future.result()[0].feasible:
                adopted = speculation
        self._global_plan(reason, adopted)

    def _replan_reason(self, leg: LegRecord) -> str | None:
        st = self.state
        plan = self._plan
        assert plan is not None
        if not leg.reached:
            return REPLAN_REASON.get(LegOutcome(leg.outcome), "missed-station")
        if leg.actual_time > (1.0 + self.options.late_tolerance) * leg.expected_time:
            return "late-leg"
        snap = self.world.snapshot(st.t, st.position)
        alive = np.asarray(snap.alive, dtype=bool)
        if any(not alive[s] for s in plan.remaining):
            return "station-died"
        route = [self.n, *plan.remaining]
        positions = np.vstack([np.asarray(snap.positions, dtype=float), st.position[None, :]])
        idx = np.asarray(route)
        # Same leg-time correction as the plan, so only the drift itself is compared.
        travel = self._leg_times(
            positions[idx], snap, st.t, plan.factor, goal_index=len(idx) - 1, goal_ratio=plan.goal_ratio
        )
        now = float(sum(travel[i, i + 1] for i in range(len(route) - 1)))
        planned = float(sum(plan.expected))
        if now > st.remaining_time - self.reserve:
            return "drift"
        if planned > 0 and abs(now - planned) > self.options.drift_threshold * planned:
            return "drift"
        # Legs went faster than planned: spend the spare time on more stations.
        spare = st.remaining_time - self.reserve - now
        if spare > self.options.spare_time_fraction * max(st.remaining_time, 0.0) and len(plan.remaining) > 0:
            if self._unvisited_open(snap, set(plan.remaining)):
                return "spare-time"
        return None

    def _unvisited_open(self, snap: Any, planned: set[int]) -> bool:
        """Whether some alive station is neither visited, missed nor on the route."""
        alive = np.asarray(snap.alive, dtype=bool)
        done = set(self.state.visited) | self.state.missed | planned
        return any(alive[i] and i not in done for i in range(self.n))

    # ------------------------------------------------------------------ helpers
    def _leg_times(
        self, positions: FloatArray, snap: Any, t: float, factor: float | None = None,
        goal_index: int | None = None, goal_ratio: float | None = None,
    ) -> FloatArray:
        """Leg-time estimates [s] by the chosen model, times the learned correction
        (``factor``; default: the current :attr:`leg_time_factor`); legs into
        ``goal_index`` also get the way-home correction (see :meth:`_update_goal_ratio`)."""
        travel = leg_time_matrix(
            self.options.leg_time_estimate, positions, self.vehicle.speed,
            land=snap.land, current=snap.current, t=t, limits=self.vehicle.limits,
        )
        travel = travel * (self.leg_time_factor if factor is None else factor)
        ratio = self._goal_ratio if goal_ratio is None else goal_ratio
        if goal_index is not None and ratio > 1.0:
            travel[:, goal_index] *= ratio
        return travel

    def _update_goal_ratio(self) -> None:
        """When time gets short, plan the way home with the inner layer and learn from it.

        Straight or around-land estimates can badly underrate a leg through strong
        current: the sway limit forces long detours.  Once the remaining battery
        is within ``home_check_factor`` times the estimated way home, the vehicle
        plans the path from where it is to the goal (not flown) after every
        station; the ratio of its predicted time to the corrected estimate then
        scales every leg into the goal.  Its compute time counts as planning.
        """
        st = self.state
        snap = self.world.snapshot(st.t, st.position)
        goal_xyz = np.asarray(snap.positions, dtype=float)[self.goal]
        pair = np.vstack([st.position, goal_xyz])
        estimate = float(self._leg_times(pair, snap, st.t, goal_ratio=1.0)[0, 1])
        if estimate <= 0 or st.remaining_time > self.options.home_check_factor * estimate:
            return
        rng = np.random.default_rng(self._local_seeds.spawn(1)[0])
        t0 = time.perf_counter()
        try:
            home = plan_path(self._leg_problem(snap, goal_xyz), method=self.options.local_method,
                             rng=rng, params=self._home_params)
        except UuvplanError as exc:  # keep the previous ratio
            log.info("t=%.0f s: way-home plan failed: %s", st.t, exc)
            return
        finally:
            cpu = time.perf_counter() - t0
            self.planning_time += cpu
            self._charge(cpu)
        if np.isfinite(home.time):
            self._goal_ratio = float(np.clip(home.time / estimate, 1.0, MAX_LEG_TIME_FACTOR))
            self.events.append({"t": st.t, "event": "way-home", "time": float(home.time),
                                "estimate": estimate, "ratio": self._goal_ratio})

    @property
    def leg_time_factor(self) -> float:
        """Learned correction of the leg-time model (1 before any leg, never below 1).

        Executed legs are longer than their estimates (curved paths, detours
        around obstacles, current effects the model misses): the factor is the
        ``leg_time_quantile`` (default: the upper quartile) of actual / estimated time over the
        legs flown so far,
        so later routes keep the slack the vehicle has actually needed.
        """
        if not self.options.learn_leg_times or not self._leg_ratios:
            return 1.0
        # Two prior legs "as estimated" keep one unlucky early leg from dominating; the cap
        # keeps a run of bad legs from freezing the vehicle into heading home.
        ratios = [1.0, 1.0, *self._leg_ratios]
        q = float(np.quantile(ratios, self.options.leg_time_quantile))
        return float(np.clip(q, 1.0, MAX_LEG_TIME_FACTOR))

    def _charge(self, seconds: float) -> None:
        if self.options.charge_compute_time:
            self.state.remaining_time -= seconds
            self.state.t += seconds

    def _finish(self, message: str) -> None:
        self.done = True
        self.reached_goal = self.state.station == self.goal
        self.message = message
        log.info("t=%.0f s: mission ends: %s", self.state.t, message)

    def _station_summary(self, snap: Any) -> dict[str, Any]:
        """The network as first broadcast (positions, anchors, drift bounds, values), and the
        truth's death time [s] of every station (``inf``: never), so that every death, not only
        those of a target the vehicle saw, reaches the trace."""
        deaths = np.asarray(self.world.network.death_times, dtype=float)
        return {
            "death_times": [float(d) for d in deaths],
            "positions": np.asarray(snap.positions, dtype=float).tolist(),
            "anchors": np.asarray(snap.anchors, dtype=float).tolist(),
            "drift_bounds": np.asarray(snap.bounds, dtype=float).tolist(),
            "values": np.asarray(snap.values, dtype=float).tolist(),
            "drifting": np.asarray(snap.drifting, dtype=bool).tolist(),
            "start": self.start,
            "goal": self.goal,
        }


#: Penalties of a plan that concern the vehicle's limits and the land (obstacle contacts
#: predicted far ahead are the safety logic's business: they change as the prediction sharpens).
FLYABLE_KEYS = ("surge", "sway", "yaw_rate", "infeasible", "land")


def _flyable(path: PathResult) -> bool:
    """Whether the vehicle can fly ``path`` within its limits (and off land)."""
    return all(float(path.penalties.get(k, 0.0)) <= 0.0 for k in FLYABLE_KEYS) and bool(
        np.all(np.isfinite(path.times)))


def _limit_excess(path: PathResult) -> float:
    return sum(float(path.penalties.get(k, 0.0)) for k in ("surge", "sway", "yaw_rate", "infeasible"))


def _on_land(path: PathResult) -> bool:
    return float(path.penalties.get("land", 0.0)) > 0 or not bool(np.all(np.isfinite(path.times)))


def _frozen_leg(problem: LegProblem, sweep: bool | None = True) -> LegProblem:
    """``problem`` with the current frozen at ``t0`` and the obstacles as static circles:
    swept along their predicted tracks over the leg (``sweep``), where they are at
    ``t0`` (False), or left out (None), for the fast steady graph search."""
    import dataclasses

    from uuvplan.env.obstacles import NO_OBSTACLES, StaticCircles

    current = problem.current.at_time(problem.t0)
    obstacles = problem.obstacles
    if sweep is None:
        obstacles = NO_OBSTACLES
    elif obstacles.count:
        horizon = 1.5 * problem.distance / problem.speed if sweep else 0.0
        cx, cy, r = obstacles.circles(problem.t0 + np.linspace(0.0, horizon, 8 if sweep else 1))
        obstacles = StaticCircles(cx.ravel(), cy.ravel(), r.ravel())
    return dataclasses.replace(problem, current=current, obstacles=obstacles)


def _graph_reference(problem: LegProblem, sweep: bool | None, params: GraphParams | None = None) -> PathResult:
    """The graph planner on ``problem`` frozen at its start (:func:`_frozen_leg`), evaluated in ``problem``.

    ``sweep=None`` leaves the obstacles out of the lattice (an existence test of a path
    within the limits; obstacles are the refinements' business)."""
    frozen = _frozen_leg(problem, sweep)
    return evaluate_path(problem, plan_path(frozen, method="graph", params=params).points, method="graph")


def _collision_penalty(path: PathResult) -> float:
    return float(path.penalties.get("land", 0.0)) + float(path.penalties.get("obstacle", 0.0))


def run_mission(
    scenario: Any,
    seed: int | np.random.SeedSequence | None = None,
    *,
    options: MissionOptions | None = None,
    progress: Callable[[MissionProgress], None] | None = None,
    world: Any = None,
) -> MissionResult:
    """Run a whole mission and return its trace.

    Parameters
    ----------
    scenario : Scenario
        What to simulate (``uuvplan.scenario.default_scenario()`` for the paper's setting).
    seed : int or SeedSequence, optional
        Root seed; the same seed gives the same result.  ``None`` uses the scenario's seed.
    options : MissionOptions, optional
        Planner names and re-planning thresholds.
    progress : callable, optional
        Receives a :class:`MissionProgress` after every leg.
    world : World, optional
        Use this world instead of building one from the scenario.
    """
    return Mission(scenario, seed, options=options, progress=progress, world=world).run()

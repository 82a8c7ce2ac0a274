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

This module is the wiring; each responsibility has its own module:

* :mod:`~uuvplan.mission.state`: the vehicle's state, the route plan, typed outcomes and events;
* :mod:`~uuvplan.mission.legtime`: leg-time estimates and their learned corrections;
* :mod:`~uuvplan.mission.triggers`: when to re-plan the route or refine a path (pure rules);
* :mod:`~uuvplan.mission.base_layer`: route problems, plans, the exact reference, speculation;
* :mod:`~uuvplan.mission.inner_layer`: leg problems, plans and refinements, the way home;
* :mod:`~uuvplan.mission.safety`: which plans may be flown and the fallbacks;
* :mod:`~uuvplan.mission.watch` and :mod:`~uuvplan.mission.execution`: following a plan in the truth;
* :mod:`~uuvplan.mission.flight`: what was flown (kinematics, violations, contacts).

Time is owned here and only here: planners see immutable snapshots.  Every
random choice comes from one ``SeedSequence``: the world, the base layer and
the inner layer each get their own child stream, and every plan a child of
that, so a mission is reproducible and a concurrent (threaded) base layer
gives the same result as a sequential one.
"""

from __future__ import annotations

import copy
import dataclasses
import logging
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from uuvplan.mission.base_layer import BaseLayer
from uuvplan.mission.execution import HOLD_STEP, Execution
from uuvplan.mission.inner_layer import InnerLayer, arrival_entry
from uuvplan.mission.legtime import (
    MAX_LEG_TIME_FACTOR,
    LegTimeModel,
    goal_ratio_from,
    home_check_due,
)
from uuvplan.mission.options import MissionOptions
from uuvplan.mission.rebuild import scenario_text
from uuvplan.mission.result import (
    CollisionRecord,
    GlobalPlanRecord,
    LegOutcome,
    LegRecord,
    LocalPlanRecord,
    MissionResult,
    VisitRecord,
)
from uuvplan.mission.safety import (
    FLYABLE_KEYS,
    can_hold,
    flyable,
    hold_entry,
    limit_excess,
)
from uuvplan.mission.state import (
    EventKind,
    EventLog,
    FollowOutcome,
    MissionProgress,
    RoutePlan,
    VehicleState,
)
from uuvplan.mission.triggers import (
    REPLAN_REASON,
    RouteReview,
    leg_replan_reason,
    route_replan_reason,
)
from uuvplan.mission.vehicle import VehicleSpec, mission_setup
from uuvplan.mission.watch import LegWatch
from uuvplan.path import PathResult
from uuvplan.path.problem import Entry
from uuvplan.registry import planner_spec

log = logging.getLogger(__name__)

__all__ = [
    "FLYABLE_KEYS",
    "GOAL_APPROACH_ATTEMPTS",
    "MAX_LEG_TIME_FACTOR",
    "REPLAN_REASON",
    "Mission",
    "MissionProgress",
    "run_mission",
]

#: Extra approach attempts allowed for the goal station (it must be reached).
GOAL_APPROACH_ATTEMPTS = 10
#: Approach attempts allowed for any other station.
APPROACH_ATTEMPTS = 2
#: Track losses allowed per leg beyond the refinements and approaches.
TRACK_LOSS_ATTEMPTS = 4
#: A station's n-th failed leg blocks it for ``retry_after * min(2 ** (n - 1), MAX_RETRY_BACKOFF)`` seconds.
MAX_RETRY_BACKOFF = 4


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
        self.options = options = options or MissionOptions()
        self.scenario = scenario
        setup = mission_setup(scenario, seed, world)
        # The world's generating parameters go into the trace when the world was built here.
        self._scenario_record = scenario_text(scenario) if world is None else None
        self.world = setup.world
        self.vehicle: VehicleSpec = setup.vehicle
        self.seed = setup.seed
        self._seed_sequence = setup.seed_sequence
        self.budget = setup.budget
        self.reserve = options.reserve if options.reserve is not None else setup.reserve
        self.capture_radius = options.capture_radius if options.capture_radius is not None else setup.capture_radius
        self._progress = progress
        planner_spec("route", options.global_method)  # an unknown name fails before the mission
        snap = self.world.snapshot(0.0)
        self.n = int(np.asarray(snap.values).size)
        self.start = int(snap.start)
        self.goal = int(snap.goal)
        start_xyz = np.asarray(self.world.true_station_position(self.start, 0.0), dtype=float)
        self.state = VehicleState(t=0.0, remaining_time=self.budget, position=start_xyz, station=self.start)
        self.events = EventLog()
        self.leg_times = LegTimeModel(options.leg_time_estimate, self.vehicle.speed, self.vehicle.limits,
                                      options.leg_time_quantile, options.learn_leg_times)
        self.inner = InnerLayer(options, self.vehicle, setup.local_seeds, self.events, self._charge,
                                unflown_seeds=setup.unflown_seeds)
        self.base = BaseLayer(self.world, options, self.start, self.goal, self.reserve, setup.global_seeds,
                              self.leg_times, self.events, self._charge)
        self.execution = Execution(self.world, self.state, self.vehicle, options.check_interval, self.events)
        self.legs: list[LegRecord] = []
        self.visits: list[VisitRecord] = [
            VisitRecord(self.start, 0.0, start_xyz.tolist(), 0.0, float(np.asarray(snap.values)[self.start]))
        ]
        self.state.visited.append(self.start)
        self._t_wall0 = time.perf_counter()  # the run's wall clock (MissionResult.wall_time)
        self._plan: RoutePlan | None = None
        self._failures: dict[int, int] = {}  # station -> legs to it that found no flyable way (the retry back-off)
        self._blocked: dict[int, float] = {}  # station -> time until which it is not planned (an obstacle covers it, or the current stopped the vehicle: retry_after)
        self.done = False
        self.reached_goal = False
        self.message = ""
        self._initial_stations = self._station_summary(snap)

    # ------------------------------------------------------------------ what the trace reads
    @property
    def global_plans(self) -> list[GlobalPlanRecord]:
        """Every global plan so far."""
        return self.base.plans

    @property
    def local_plans(self) -> list[LocalPlanRecord]:
        """Every local plan and refinement so far."""
        return self.inner.records

    @property
    def trajectory(self) -> list[list[float]]:
        """Executed samples ``[t, x, y, z]`` [s, m] so far."""
        return self.execution.trajectory

    @property
    def collisions(self) -> list[CollisionRecord]:
        """Contacts with land or obstacles so far."""
        return self.execution.collisions

    @property
    def leg_time_factor(self) -> float:
        """Learned correction of the leg-time model (see :class:`~uuvplan.mission.legtime.LegTimeModel`)."""
        return self.leg_times.factor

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
        while self._plan.remaining == [self.goal] and self._wait_for_blocked():
            self._global_plan("blocked-wait")
        leg = self._execute_leg(self._plan.remaining[0], self._plan.expected[0])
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
            self.base.close()
        return self.result()

    def result(self) -> MissionResult:
        """The mission trace so far (complete once :attr:`done`): a snapshot that later legs do not change."""
        flight = self.execution.flight
        success = bool(
            self.done and self.reached_goal and self.state.remaining_time >= 0 and not self.execution.collisions
            and not flight.violations
            and not any(e.get("event") == "planner-failed" for e in self.events)  # never a plain SUCCESS
        )
        total_value = float(sum(v.value for v in self.visits))
        anchor = self.world.anchor
        bounds = self.world.land.bounds
        depth_limit = self.world.depth_limit
        return MissionResult(
            scenario_name=str(getattr(self.scenario, "name", "scenario")),
            seed=self.seed,
            seed_sequence=self._seed_sequence,
            options=self.options.to_dict(),
            budget=self.budget,
            global_plans=[copy.copy(g) for g in self.global_plans],  # the last one still counts its legs
            local_plans=list(self.local_plans),
            legs=list(self.legs),
            visits=list(self.visits),
            trajectory=list(self.execution.trajectory),
            collisions=list(self.execution.collisions),
            residual_time=float(self.state.remaining_time),
            reached_goal=self.reached_goal,
            finished=self.done,  # mid-mission: summary() says IN PROGRESS
            success=success,
            message=self.message,
            total_value=total_value,
            planning_cpu_time=self.planning_time,
            wall_time=float(time.perf_counter() - self._t_wall0),
            stations=self._initial_stations,
            anchor=None if anchor is None else {"lon": float(anchor.lon), "lat": float(anchor.lat)},
            area_bounds=[float(b) for b in bounds],
            final_cost=self._final_cost(total_value),
            events=list(self.events),
            violations=list(flight.violations),
            executed={k: list(v) for k, v in flight.series.items()},
            limits={**self.vehicle.limits.to_dict(), "speed": float(self.vehicle.speed)},
            scenario=self._scenario_record,
            bathymetry=None if depth_limit is None else depth_limit.to_dict(),
        )

    def _final_cost(self, total_value: float) -> float | None:
        """``C_R`` of the executed route on the scale of the first route problem."""
        first = self.base.first_problem
        if first is None:
            return None
        used = self.budget - self.state.remaining_time
        # Against the whole battery (the first problem's budget had the reserve taken off).
        return float(dataclasses.replace(first, budget=self.budget).cost_of(total_value, used))

    # ------------------------------------------------------------------ the layers
    @property
    def planning_time(self) -> float:
        """Planning CPU time [s] so far: both layers, every plan, refinement, preview and
        way-home plan, and every background route plan (adopted or not), each timed in
        the thread that ran it (:mod:`uuvplan.mission.clock`)."""
        return float(self.inner.cpu_time + self.base.cpu_time)

    def _global_plan(self, reason: str, adopted: Any = None) -> None:
        self._plan, _ = self.base.plan(self.state, reason, self._blocked, self._plan, adopted)

    def _local_plan(self, leg: int, target: int, snap: Any, kind: str, reason: str,
                    previous: PathResult | None) -> PathResult:
        return self.inner.plan(self.state, leg, target, self.goal, snap, kind, reason, previous,
                               self.execution.flight.entry)

    # ------------------------------------------------------------------ one leg
    def _execute_leg(self, target: int, expected: float) -> LegRecord:
        """Plan, execute and refine the path to ``target`` in the true world."""
        st = self.state
        leg_index = len(self.legs)
        self.execution.leg_index = leg_index
        t_start = st.t
        from_station = st.station
        snap = self.world.snapshot(st.t, st.position)
        path = self._local_plan(leg_index, target, snap, "plan", "leg", None)
        if not flyable(path):
            path, held = self._turn_into_current(leg_index, target, path, snap)
            if held:
                snap = self.world.snapshot(st.t, st.position)
        if target == self.goal and not flyable(path):
            path = self._wait_for_a_way(leg_index, target, path)
        if target != self.goal and not flyable(path):
            # No plan within the vehicle's limits: leave this station (the route is re-planned).
            self.events.add(EventKind.NO_FLYABLE_PATH, st.t, station=int(target))
            return self._leg_record(leg_index, from_station, target, t_start, expected, 0,
                                    LegOutcome.NO_FLYABLE_PATH)
        onward = self._onward()
        # A station leg waits at most the turn, after which ``snap`` was taken again: it is what
        # the vehicle knows now.
        if target != self.goal and not self.inner.way_on(st, leg_index, path, onward, self.goal, snap):
            # Arriving by this plan would lock the vehicle in the current's cone: leave the
            # station for now rather than fly into a dead end (docs/flyability.md).
            end = np.asarray(path.points, dtype=float)[-1]
            self.events.add(EventKind.NO_WAY_ON, st.t, station=int(target), t_arrival=st.t + float(path.time),
                            arrival=end.tolist(), heading=arrival_entry(path).track_heading,
                            onward=[int(s) for s in onward])
            return self._leg_record(leg_index, from_station, target, t_start, expected, 0, LegOutcome.NO_WAY_ON)
        self.base.speculate(st, target, float(path.time), self._blocked, self._plan)
        watch = LegWatch(self.world, st, self.vehicle, self.options, self.inner.safety, self.leg_times,
                         self.reserve, self.goal, target, self.capture_radius, self.events)
        refinements = 0
        approach_left = GOAL_APPROACH_ATTEMPTS if target == self.goal else APPROACH_ATTEMPTS
        # Hard stop on re-planning within one leg (refinements + approaches + track losses).
        attempts_left = self.options.max_refinements_per_leg + approach_left + TRACK_LOSS_ATTEMPTS
        watching = True
        st.station = None
        result = LegOutcome.MISSED
        while True:
            outcome = self.execution.follow(path, watch, watching)
            reason: str
            if outcome is FollowOutcome.ARRIVED:
                if self._visit(target):
                    result = LegOutcome.REACHED
                    break
                if approach_left <= 0:
                    break
                approach_left -= 1
                reason = "approach"
            elif outcome is FollowOutcome.TARGET_DIED:
                self.events.add(EventKind.TARGET_DIED, st.t, station=int(target))
                result = LegOutcome.TARGET_DIED
                break
            elif not outcome.refines:  # abort for the goal, target blocked
                result = LegOutcome(outcome.value)
                break
            else:
                reason = outcome
                if refinements >= self.options.max_refinements_per_leg and outcome not in (
                        FollowOutcome.TRACK_LOST, FollowOutcome.OBSTACLE, FollowOutcome.LIMIT):
                    # Enough refinements in this leg: follow the current path to its end.
                    watching = False
                    continue
            attempts_left -= 1
            if attempts_left < 0:
                self.events.add(EventKind.LEG_ABANDONED, st.t, station=int(target))
                result = LegOutcome.ABANDONED
                break
            refinements += 1
            snap = self.world.snapshot(st.t, st.position)
            if not np.asarray(snap.alive, dtype=bool)[target]:
                self.events.add(EventKind.TARGET_DIED, st.t, station=int(target))
                result = LegOutcome.TARGET_DIED
                break
            flown = path
            path = self._local_plan(leg_index, target, snap, "refine", reason, path)
            if (target != self.goal and not flyable(path) and reason is FollowOutcome.TARGET_MOVED
                    and self.inner.rest_flyable(st, snap, flown, self.execution.flight.entry)):
                # The station drifted where no flyable plan reaches from here, but the plan being
                # flown still is flyable: fly it to its end and look again from there (the
                # approach) rather than leave a station the vehicle is on its way to.
                path = flown
                watching = False
                continue
            if target != self.goal and not flyable(path):
                self.events.add(EventKind.NO_FLYABLE_PATH, st.t, station=int(target))
                result = LegOutcome.NO_FLYABLE_PATH
                break
            watching = True
        return self._leg_record(leg_index, from_station, target, t_start, expected, refinements, result)

    def _onward(self) -> list[int]:
        """Where the vehicle may go on from the target of this leg: the next station of the
        route, then the goal (the departures :meth:`InnerLayer.way_on` tries)."""
        plan = self._plan
        following = [s for s in (plan.remaining[1:2] if plan is not None else []) if s != self.goal]
        return [*following, self.goal]

    def _wait_for_a_way(self, leg: int, target: int, path: PathResult) -> PathResult:
        """No plan to the goal within the limits: hold station and plan again while that may help.

        The vehicle waits ``goal_wait`` seconds at a time while it can hold in the
        current it knows (:func:`can_hold`) and the battery covers the wait plus
        the best plan's time (corrected by the leg-time model) and the reserve.
        It waits only when the plan from here after the wait, in the world as known now
        (:meth:`InnerLayer.preview`), is flyable or breaks the limits by less; after the
        wait it plans again and keeps the better of the two.  Returns the first flyable
        plan, or the last one when waiting ends.
        """
        st = self.state
        wait = float(self.options.goal_wait)
        while math.isfinite(wait) and not flyable(path):
            need = float(path.time) * self.leg_times.factor + self.reserve + wait
            if not (math.isfinite(need) and st.remaining_time >= need):
                break
            snap = self.world.snapshot(st.t, st.position)
            if not self._can_wait_here(snap, wait):
                break
            # Only wait for a better way: the plan from here after the wait, in the world as known
            # now (the vehicle holding heads into the current, and leaves that way).
            later = self.inner.preview(st, leg, target, self.goal, snap, wait, self._held(snap, wait))
            if not _better_way(later, path):
                break
            t0 = st.t
            self.execution.hold(wait)
            self.events.add(EventKind.WAIT, t0, station=int(target), duration=wait)
            path = self._local_plan(leg, target, self.world.snapshot(st.t, st.position), "plan", "wait", None)
            if not flyable(path) and _better_way(later, path):
                # The plan made before the wait, for now, is the better one: fly it.
                path = later
        return path

    def _can_wait_here(self, snap: Any, duration: float) -> bool:
        """Whether the vehicle can hold station where it is for ``duration`` [s] in the current
        it knows (:func:`can_hold`) with no known obstacle coming near it meanwhile."""
        st = self.state
        if not can_hold(snap.current, st.position, st.t, duration, self.vehicle):
            return False
        times = st.t + np.linspace(0.0, duration, max(2, math.ceil(duration / HOLD_STEP) + 1))
        here = np.repeat(st.position[None, :], times.size, axis=0)
        return not self.inner.safety.near_contact(snap.obstacles, here, times, st.t)

    def _held(self, snap: Any, duration: float) -> Entry | None:
        """The entry after holding station ``duration`` [s] from now: hull into the current."""
        st = self.state
        return hold_entry(snap.current, st.t + duration, st.position, min(HOLD_STEP, duration),
                          self.execution.flight.entry)

    def _turn_into_current(self, leg: int, target: int, path: PathResult, snap: Any) -> tuple[PathResult, bool]:
        """No flyable plan with the heading the vehicle flies: slow to a hold and turn into the
        current, then plan again, where the plan from there is better.

        In the ``track`` frame a current above the sway limit leaves two cones of flyable
        headings and no turn joins them under way (docs/flyability.md): a vehicle that arrived
        flying downstream can leave only downstream.  Holding station, its ground speed falls to
        zero and its hull turns into the current (the turn's yaw rate flown and checked over the
        hold step, :meth:`FlightRecorder.record_hold`), which opens the upstream cone.  The
        hold also lets a vehicle that already heads into the current leave in another direction:
        stopped, it turns over the hold step (a pivot at a few deg/s) instead of on a kink at
        the start of its track (Monte Carlo run 45 left station 25 at t = 12,441 s for that).  The
        plan from the hold, in the world as known now, is made first (not flown); only when it
        is flyable, or breaks the limits by less, and the hold and that plan fit the battery,
        does the vehicle hold ``HOLD_STEP`` seconds and plan again, keeping the better of the
        two.  ``snap`` is what the vehicle knows now (the leg's snapshot).  Returns the plan and
        whether it held.
        """
        st = self.state
        entry = self.execution.flight.entry
        turned = self._held(snap, HOLD_STEP)
        if entry is None or turned is None:
            return path, False
        if st.remaining_time < HOLD_STEP + self.reserve or not self._can_wait_here(snap, HOLD_STEP):
            return path, False
        later = self.inner.preview(st, leg, target, self.goal, snap, HOLD_STEP, turned)
        if not _better_way(later, path) or not HOLD_STEP + float(later.time) <= st.remaining_time:
            # Not better, or it would spend the battery (a goal reached empty fails as surely as
            # one reached outside the limits; a station's leg would be aborted for the goal).
            return path, False
        t0 = st.t
        self.execution.hold(HOLD_STEP)
        self.events.add(EventKind.WAIT, t0, station=int(target), duration=HOLD_STEP, reason="turn")
        again = self._local_plan(leg, target, self.world.snapshot(st.t, st.position), "plan", "turn", None)
        if not flyable(again) and _better_way(later, again):
            again = later
        return again, True

    def _wait_for_blocked(self) -> bool:
        """Only the goal is left while stations wait out a block: hold station instead of
        going home with the battery unused.

        A station is blocked for ``retry_after`` seconds when no flyable path reached it
        (the current varies in time) and for ``obstacle_horizon`` seconds when an obstacle
        covered it.  When every open station is blocked the route holds only the goal, and
        flying home would end the mission with what the battery could still collect.  The
        vehicle instead holds where it is, at most ``goal_wait`` seconds at a time, until
        the first block ends, where it can hold in the current it knows (:func:`can_hold`),
        no known obstacle comes near it meanwhile, the battery covers the wait, a leg to
        that station and the way on to the goal (the leg-time model) plus the reserve, and
        the plan home after the wait is flyable (or the way home now is shut too).  Returns
        whether it waited (the caller plans again).
        """
        st = self.state
        if not (math.isfinite(self.options.goal_wait) and self.options.goal_wait > 0):
            return False  # goal_wait = inf (or 0): the vehicle never holds station to wait
        snap = self.world.snapshot(st.t, st.position)
        alive = np.asarray(snap.alive, dtype=bool)
        positions = np.asarray(snap.positions, dtype=float)
        no_go = self.base.in_no_go_zone(positions, st.t)
        waiting = sorted((until, s) for s, until in self._blocked.items()
                         if until > st.t and alive[s] and s not in st.missed and s not in st.visited
                         and s not in no_go and s != self.goal)
        if not waiting:
            return False
        pts = np.vstack([st.position[None, :], positions[[s for _, s in waiting]], positions[self.goal][None, :]])
        travel = self.leg_times.matrix(pts, snap, st.t, goal_index=len(pts) - 1)
        for k, (until, station) in enumerate(waiting):
            # At most goal_wait, then look again; at least one hold step (the block may end sooner).
            wait = max(min(until - st.t, float(self.options.goal_wait)), HOLD_STEP)
            need = max(until - st.t, wait) + float(travel[0, k + 1] + travel[k + 1, -1]) + self.reserve
            if not (math.isfinite(wait) and math.isfinite(need) and st.remaining_time >= need):
                continue
            if not self._can_wait_here(snap, wait):
                log.info("t=%.0f s: stations wait out a block, but the vehicle cannot hold here", st.t)
                return False
            # Never wait the way home shut: the plan home after the wait (the world as known now,
            # the vehicle leaving as it holds, into the current) must be flyable, unless the way
            # home is shut now too (going home now is flown outside the limits for certain, while
            # the current that shuts it varies in time; the two plans' excesses differ by noise).
            home = self.inner.preview(st, len(self.legs), self.goal, self.goal, snap, wait, self._held(snap, wait))
            if not flyable(home):
                now = self.inner.preview(st, len(self.legs), self.goal, self.goal, snap, 0.0,
                                         self.execution.flight.entry)
                if flyable(now):
                    log.info("t=%.0f s: stations wait out a block, but the way home would be shut after the wait",
                             st.t)
                    return False
            t0 = st.t
            self.execution.hold(wait)
            self.events.add(EventKind.WAIT, t0, station=int(station), duration=wait, reason="blocked")
            return True
        return False

    def _visit(self, target: int) -> bool:
        """Whether the vehicle, at the end of a path, is within the capture radius of the
        target's true position; if so the visit is recorded."""
        st = self.state
        true_xyz = np.asarray(self.world.true_station_position(target, st.t), dtype=float)
        miss = float(np.linalg.norm(true_xyz - st.position))
        if miss > self.capture_radius:
            return False
        value = float(np.asarray(self.world.snapshot(st.t, st.position).values)[target])
        self.visits.append(VisitRecord(int(target), st.t, true_xyz.tolist(), miss, value))
        st.visited.append(int(target))
        st.station = int(target)
        return True

    def _leg_record(self, index: int, from_station: int | None, target: int, t_start: float, expected: float,
                    refinements: int, outcome: LegOutcome) -> LegRecord:
        st = self.state
        reached = outcome is LegOutcome.REACHED
        if not reached and target != self.goal:
            if outcome is LegOutcome.TARGET_BLOCKED:
                self._blocked[int(target)] = st.t + self.options.obstacle_horizon
            elif outcome in (LegOutcome.NO_FLYABLE_PATH, LegOutcome.NO_WAY_ON, LegOutcome.ABANDONED) and math.isfinite(
                    self.options.retry_after):
                # The current that stopped the vehicle varies in time: try again later, and
                # later still after each failure (a current that holds for hours would otherwise
                # cost a full plan per station every retry_after seconds).
                fails = self._failures[int(target)] = self._failures.get(int(target), 0) + 1
                self._blocked[int(target)] = st.t + self.options.retry_after * min(2 ** (fails - 1), MAX_RETRY_BACKOFF)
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

    # ------------------------------------------------------------------ after a leg
    def _after_leg(self, leg: LegRecord) -> None:
        st = self.state
        plan = self._plan
        assert plan is not None
        plan.remaining.pop(0)
        plan.expected.pop(0)
        plan.legs_done += 1
        plan.record.executed_legs = plan.legs_done
        speculation = self.base.pop_speculation()
        if leg.reached:
            self.leg_times.record_leg(leg.actual_time, leg.expected_time, plan.factor)
        if leg.to_station == self.goal:
            if leg.reached:
                self._finish("goal reached" if st.remaining_time >= 0 else "goal reached after the battery ran out")
            else:
                self._finish("the goal station could not be reached")
            return
        self._update_goal_ratio()
        reason = self._replan_reason(leg, plan)
        if reason is None:
            return
        adopted = speculation if self.base.usable(speculation, leg, st.remaining_time) else None
        self._global_plan(reason, adopted)

    def _replan_reason(self, leg: LegRecord, plan: RoutePlan) -> str | None:
        reason = leg_replan_reason(LegOutcome(leg.outcome), leg.actual_time, leg.expected_time,
                                   self.options.late_tolerance)
        if reason is not None:
            return reason
        st = self.state
        snap = self.world.snapshot(st.t, st.position)
        alive = np.asarray(snap.alive, dtype=bool)
        if any(not alive[s] for s in plan.remaining):
            return "station-died"
        route = [self.n, *plan.remaining]
        positions = np.vstack([np.asarray(snap.positions, dtype=float), st.position[None, :]])
        idx = np.asarray(route)
        # Same leg-time correction as the plan, so only the drift itself is compared.
        steps = np.column_stack([np.arange(len(idx) - 1), np.arange(1, len(idx))])
        travel = self.leg_times.leg_times(positions[idx], snap, st.t, steps, plan.factor, goal_index=len(idx) - 1,
                                          goal_ratio=plan.goal_ratio)
        done = set(st.visited) | st.missed | set(plan.remaining)
        review = RouteReview(
            route_time=float(sum(travel[i] for i in range(len(route) - 1))),
            planned_time=float(sum(plan.expected)),
            remaining_time=st.remaining_time,
            reserve=self.reserve,
            stations_left=len(plan.remaining),
            open_stations=any(alive[i] and i not in done for i in range(self.n)),
        )
        return route_replan_reason(review, self.options)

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
        estimate = float(self.leg_times.leg_times(pair, snap, st.t, _FIRST_TO_SECOND, goal_ratio=1.0)[0])
        if not home_check_due(st.remaining_time, estimate, self.options.home_check_factor):
            return
        home = self.inner.way_home(st, snap, goal_xyz, self.execution.flight.entry, estimate)
        ratio = None if home is None else goal_ratio_from(float(home.time), estimate)
        if ratio is not None and home is not None:
            self.leg_times.goal_ratio = ratio
            self.events.add(EventKind.WAY_HOME, st.t, time=float(home.time), estimate=estimate, ratio=ratio)

    # ------------------------------------------------------------------ helpers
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


#: The one leg of a two-point query: from the first point to the second.
_FIRST_TO_SECOND = np.array([[0, 1]])


def _better_way(a: PathResult, b: PathResult) -> bool:
    """Whether plan ``a`` is flyable, or breaks the vehicle's limits by less than ``b``."""
    return flyable(a) or limit_excess(a) < limit_excess(b)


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

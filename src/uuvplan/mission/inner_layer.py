"""The mission's inner layer: the leg problem, its plan or refinement, and the way home.

Every plan starts where the vehicle is, at the mission time, in the world as
the vehicle knows it (a snapshot), and carries the segment being flown
(``LegProblem.entry``) so that the new plan continues the vehicle's heading.
A plan the vehicle may not fly goes through the fallbacks of
:class:`~uuvplan.mission.safety.LegSafety` before it is used.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import UuvplanError
from uuvplan.mission.clock import Stopwatch
from uuvplan.mission.execution import HOLD_STEP
from uuvplan.mission.options import MissionOptions
from uuvplan.mission.planners import path_params
from uuvplan.mission.result import LocalPlanRecord
from uuvplan.mission.safety import LegSafety, can_hold, flyable, hold_entry
from uuvplan.mission.state import EventKind, EventLog, VehicleState
from uuvplan.mission.vehicle import VehicleSpec
from uuvplan.path import LegProblem, PathResult, evaluate_path, plan_path, refine_path
from uuvplan.path.de_planner import DEPathParams
from uuvplan.path.maneuvers import turn_round_radius
from uuvplan.path.problem import Entry
from uuvplan.registry import planner_spec

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

#: Sample spacing [m] of a straight stand-in leg.
STRAIGHT_SPACING = 10.0
#: Share of the sway limit above which a current at a station may lock a departure (in the
#: ``track`` frame a current above the limit leaves two cones of flyable headings; the margin
#: covers what the forecast misses).
CONE_MARGIN = 0.85


def arrival_entry(path: PathResult) -> Entry:
    """The segment a vehicle that flew ``path`` arrives on (its last one), as the next plan's entry."""
    pts = np.asarray(path.points, dtype=float)
    times = np.asarray(path.times, dtype=float)
    d = pts[-1] - pts[-2]
    track = math.atan2(float(d[1]), float(d[0]))
    kin = path.kinematics
    heading = float(np.asarray(kin["heading"])[-1]) if len(kin.get("heading", ())) else track
    pitch = float(np.asarray(kin["pitch"])[-1]) if len(kin.get("pitch", ())) else 0.0
    if not (math.isfinite(heading) and math.isfinite(pitch)):
        heading, pitch = track, 0.0
    return Entry(track, heading, pitch, max(0.0, float(times[-1] - times[-2])))


def straight_points(problem: LegProblem) -> FloatArray:
    """Samples of the straight leg from start to goal, about ``STRAIGHT_SPACING`` apart."""
    return np.linspace(problem.start, problem.goal, max(2, int(problem.distance // STRAIGHT_SPACING) + 2))


class InnerLayer:
    """Local planning for one mission.

    Parameters
    ----------
    options : MissionOptions
        The local planner, its parameters and the approach distance.
    vehicle : VehicleSpec
        Speed and limits.
    seeds : numpy.random.SeedSequence
        Parent of every flown plan's seed (one child per plan, in order).
    events : EventLog
        Where planner failures and fallbacks are recorded.
    charge : callable
        Charges compute time [s] to the mission clock (when the options say so).
    unflown_seeds : numpy.random.SeedSequence, optional
        Parent of the seeds of plans that are never flown (previews, departure tests,
        way-home estimates), so that whether such a plan was made does not change the
        seeds of the flown ones; default: a child of ``seeds`` that its own spawns never reach.
    """

    def __init__(self, options: MissionOptions, vehicle: VehicleSpec, seeds: np.random.SeedSequence,
                 events: EventLog, charge: Callable[[float], None],
                 unflown_seeds: np.random.SeedSequence | None = None) -> None:
        self.options = options
        self.vehicle = vehicle
        self.seeds = seeds
        self.unflown_seeds = unflown_seeds if unflown_seeds is not None else np.random.SeedSequence(
            seeds.entropy, spawn_key=(*seeds.spawn_key, 2**32 - 1))
        self.events = events
        self.charge = charge
        self.spec = planner_spec("path", options.local_method)
        self.params = path_params(options.local_method, options.local_params)
        # The way-home estimate needs a time, not a path to fly: a small, short DE run without
        # the final polish (its time can only be longer than the optimum's, so it errs on the
        # safe side; the polish halved the run's cost for a fraction of a per cent of time).
        self.home_params = path_params(
            options.local_method, {"pop_size": 16, "max_generations": 60, "polish": False, **options.local_params}
        ) if options.local_method == "de" else self.params
        self.safety = LegSafety(options, vehicle.limits, self.params, events)
        self.records: list[LocalPlanRecord] = []
        self.cpu_time = 0.0  # CPU time [s] of every local plan, preview and way-home plan

    def leg_problem(self, snap: Any, st: VehicleState, target_xyz: FloatArray, entry: Entry | None,
                    leave_again: bool = False) -> LegProblem:
        """The leg from the vehicle's position to ``target_xyz`` [m] in the world as known.

        ``leave_again``: the target is a station the vehicle goes on from, so the
        plan must arrive with room to turn round (``LegProblem.exit_radius``).
        """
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
            entry=entry,
            depth_limit=snap.depth_limit,
            exit_radius=turn_round_radius(self.vehicle.limits) if leave_again else None,
        )

    def plan(self, st: VehicleState, leg: int, target: int, goal: int, snap: Any, kind: str, reason: str,
             previous: PathResult | None, entry: Entry | None) -> PathResult:
        """Plan (``previous`` None) or refine the path to station ``target``, recorded as
        a :class:`LocalPlanRecord` of ``kind`` (``"plan"``/``"refine"``) and ``reason``."""
        problem = self.leg_problem(snap, st, np.asarray(snap.positions, dtype=float)[target], entry,
                                   leave_again=target != goal)
        path, cpu = self._solve(problem, st, leg, reason, previous, must_reach=target == goal)
        self.records.append(
            LocalPlanRecord(
                leg=leg,
                from_station=-1 if st.station is None else int(st.station),
                to_station=int(target),
                t0=st.t,
                kind=kind,
                reason=str(reason),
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

    def rest_flyable(self, st: VehicleState, snap: Any, path: PathResult, entry: Entry | None) -> bool:
        """Whether the rest of ``path`` (from its sample nearest the vehicle) is still one the
        vehicle may fly, in the world as known now (``snap``): within the limits, off land and
        clear of the known obstacles (its end is where the path ends, not the station)."""
        pts = np.asarray(path.points, dtype=float)
        k0 = int(np.argmin(np.linalg.norm(pts - st.position, axis=1)))
        rest = np.vstack([st.position[None, :], pts[k0 + 1:]]) if k0 + 1 < len(pts) else pts[k0:]
        if rest.shape[0] < 2:
            return True
        problem = self.leg_problem(snap, st, rest[-1], entry)
        try:
            again = evaluate_path(problem, rest, method=path.method)
        except (UuvplanError, ValueError):
            return False
        return bool(flyable(again) and self.safety.is_safe(again, problem))

    def preview(self, st: VehicleState, leg: int, target: int, goal: int, snap: Any, delay: float,
                entry: Entry | None) -> PathResult:
        """The plan to ``target`` were the vehicle to start ``delay`` [s] later from where it is,
        in the world as known now (not recorded, its events left out; its compute time counts
        as planning)."""
        later = dataclasses.replace(st, t=st.t + float(delay))
        problem = self.leg_problem(snap, later, np.asarray(snap.positions, dtype=float)[target], entry,
                                   leave_again=target != goal)
        return self._unrecorded(problem, later, leg, "preview", must_reach=target == goal)

    def way_on(self, st: VehicleState, leg: int, path: PathResult, onward: list[int], goal: int,
               snap: Any) -> bool:
        """Whether the vehicle, having flown ``path`` to a station, can leave it again.

        In the ``track`` frame a current stronger than the sway limit leaves two cones of
        flyable headings (docs/flyability.md); a vehicle that arrives in the cone that leads
        nowhere is locked there, and every destination reads "no flyable path".  So before a
        leg is flown, the departure from its end, with the arrival's heading, at the arrival
        time, in the world as known now, is planned (not flown, not recorded) to each station
        of ``onward`` in turn (the next one on the route, then the goal): the first flyable plan
        says yes.  Where the current at the station is within the margin of the sway limit
        every heading is flyable there and nothing is planned (the turning room is the
        exit test's business, :func:`uuvplan.path.cost.exit_clearance`).  When no departure
        with the arrival's heading is flyable, the same departures after a hold step (the hull
        turned into the current) are tried: the vehicle may stop and turn there.
        """
        limits = self.vehicle.limits
        pts = np.asarray(path.points, dtype=float)
        times = np.asarray(path.times, dtype=float)
        if limits.body_frame != "track" or pts.shape[0] < 2 or not np.all(np.isfinite(times)):
            return True
        end = pts[-1]
        t_end = float(times[-1])
        u, v = snap.current.velocity(t_end, end[0], end[1])
        if math.hypot(float(u), float(v)) <= CONE_MARGIN * float(limits.sway_max):
            return True
        entry = arrival_entry(path)
        there = dataclasses.replace(st, t=t_end, position=end.copy())
        positions = np.asarray(snap.positions, dtype=float)
        for station in onward:
            problem = self.leg_problem(snap, there, positions[station], entry, leave_again=station != goal)
            if flyable(self._unrecorded(problem, there, leg, "way-on", must_reach=False)):
                return True
        # The vehicle may also slow to a hold there and turn into the current (the loop's
        # turn, Mission._turn_into_current), which opens the other cone, and leave from the
        # stop in any direction (the turn spread over the hold).
        held = hold_entry(snap.current, t_end + HOLD_STEP, end, HOLD_STEP, entry)
        if held is None:
            return False
        if not can_hold(snap.current, end, t_end, HOLD_STEP, self.vehicle):
            return False
        later = dataclasses.replace(there, t=t_end + HOLD_STEP)
        for station in onward:
            problem = self.leg_problem(snap, later, positions[station], held, leave_again=station != goal)
            if flyable(self._unrecorded(problem, later, leg, "way-on", must_reach=False)):
                return True
        return False

    def _unrecorded(self, problem: LegProblem, st: VehicleState, leg: int, reason: str,
                    must_reach: bool) -> PathResult:
        """:meth:`_solve` with its fallbacks' events in a scratch log: they happen to no flown leg."""
        events, self.events = self.events, EventLog()
        safety_events, self.safety.events = self.safety.events, self.events
        try:
            return self._solve(problem, st, leg, reason, None, must_reach=must_reach, seeds=self.unflown_seeds)[0]
        finally:
            self.events, self.safety.events = events, safety_events

    def _solve(self, problem: LegProblem, st: VehicleState, leg: int, reason: str,
               previous: PathResult | None, must_reach: bool,
               seeds: np.random.SeedSequence | None = None) -> tuple[PathResult, float]:
        """The planner on ``problem``, then the safety and flyability fallbacks; the path and
        its CPU time [s], which counts as planning (its wall-clock time is charged).  Its seed
        is the next child of ``seeds`` (default: the flown plans' stream)."""
        watch = Stopwatch()
        rng = np.random.default_rng((self.seeds if seeds is None else seeds).spawn(1)[0])
        params = self.params
        method = self.options.local_method
        path = None
        if reason == "approach" and problem.distance <= self.options.approach_distance:
            # A short final correction: the straight segment, when it is safe and holdable,
            # beats a B-spline squeezed into a few hundred metres.
            candidate = evaluate_path(problem, straight_points(problem), method="straight")
            if candidate.feasible:
                path = candidate
        if path is None:
            try:
                if previous is not None and method == "de":
                    path = refine_path(previous, problem, rng, params)
                elif previous is not None and self.spec.refines:
                    # A registered planner that can re-plan warm: it gets the path being flown.
                    path = plan_path(problem, method=method, rng=rng, params=params, warm_start=previous)
                else:
                    path = plan_path(problem, method=method, rng=rng, params=params)
            except Exception as exc:  # a planner boundary: a failing planner must not end the mission
                # E.g. the graph finds no water route, or a registered planner raises: the straight
                # leg stands in, is found unsafe or unflyable below, and the station is left (or
                # the goal flown honestly).
                expected = isinstance(exc, UuvplanError)
                path = evaluate_path(problem, straight_points(problem), method="straight")
                if expected and not must_reach and self.safety.target_blocked(
                        problem.obstacles, np.asarray(problem.goal, dtype=float), problem.t0,
                        float(path.times[-1] - path.times[0])):
                    # An obstacle covers the station when the vehicle would get there: no route is
                    # the right answer, not a failure; the leg's watch leaves it as target-blocked.
                    log.info("t=%.0f s: %s planner: no route to a station an obstacle covers: %s",
                             st.t, method, exc)
                else:
                    (log.info if expected else log.warning)("t=%.0f s: %s planner failed: %s", st.t, method,
                                                            exc, exc_info=not expected)
                    message = str(exc) if expected else f"{type(exc).__name__}: {exc}"
                    self.events.add(EventKind.PLANNER_FAILED, st.t, leg=leg, message=message)
        if not self.safety.is_safe(path, problem):
            path = self.safety.safer_path(problem, path, rng, leg, previous)
        if not flyable(path):
            path = self.safety.flyable_path(problem, path, rng, leg, must_reach=must_reach)
        cpu = watch.cpu
        self.cpu_time += cpu
        self.charge(watch.wall)
        return path, cpu

    def way_home(self, st: VehicleState, snap: Any, goal_xyz: FloatArray, entry: Entry | None,
                 estimate: float | None = None) -> PathResult | None:
        """A quick plan from the vehicle to the goal (not flown: its time teaches the goal
        ratio); ``None`` when the planner fails.  Its compute time counts as planning.

        With the way home's ``estimate`` [s], the DE run stops as soon as its best plan, as
        it would be returned, is feasible and no longer than the estimate
        (``DEPathParams.arrive_by``): the goal ratio is then 1, what a longer run finds too
        (a time under the estimate corrects nothing; the ratio is clipped at 1).
        """
        rng = np.random.default_rng(self.unflown_seeds.spawn(1)[0])
        params = self.home_params
        if estimate is not None and isinstance(params, DEPathParams) and math.isfinite(estimate):
            params = dataclasses.replace(params, arrive_by=st.t + estimate)
        watch = Stopwatch()
        try:
            return plan_path(self.leg_problem(snap, st, goal_xyz, entry), method=self.options.local_method,
                             rng=rng, params=params)
        except Exception as exc:  # a planner boundary (see plan)
            log.info("t=%.0f s: way-home plan failed: %s", st.t, exc)
            return None
        finally:
            self.cpu_time += watch.cpu
            self.charge(watch.wall)

"""Safety of the inner layer: which plans the vehicle may fly, and what to fly instead.

A plan is **safe** when it is clear of land, holdable in the current and meets
no known obstacle within the look-ahead horizon; it is **flyable** when it is
within the vehicle's surge, sway and yaw-rate limits (and off land).  The
mission never flies an unsafe or unflyable plan while another exists:

* :meth:`LegSafety.safer_path`: a fresh plan, then the graph reference on the
  leg frozen at its start (land only), then an evasive run away from the
  nearest obstacle;
* :meth:`LegSafety.flyable_path`: an existence test (the hard-limit graph
  lattice, obstacles left out) and a DE re-plan warm-started from it;
* :meth:`LegSafety.target_blocked`: a target covered by an obstacle at
  arrival is left for now (no path avoids it).

These are our additions to the paper, whose loop assumes every plan is
flyable (Sec. III-C).
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import UuvplanError
from uuvplan.mission.options import MissionOptions
from uuvplan.mission.planners import path_params
from uuvplan.mission.state import EventKind, EventLog
from uuvplan.path import LegProblem, PathResult, evaluate_path, plan_path
from uuvplan.path.graph_planner import GraphParams
from uuvplan.path.heading_lattice import heading_lattice_path
from uuvplan.path.kinematics import VehicleLimits
from uuvplan.path.maneuvers import turn_radius, turn_then_run
from uuvplan.path.problem import Entry

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

#: Length [m] of an evasive run away from an obstacle no plan to the target avoids.
EVASION_DISTANCE = 400.0
#: Current [m/s] allowed for in the ground speed of an evasive turn (its arc radius).
EVASION_CURRENT_ALLOWANCE = 1.0
#: Penalties of a plan that concern the vehicle's limits and the land (obstacle contacts
#: predicted far ahead are the safety logic's business: they change as the prediction sharpens).
FLYABLE_KEYS = ("surge", "sway", "yaw_rate", "pitch", "infeasible", "land", "exit")
#: (D / spacing, sway margin, node budget) of the heading-lattice tries of a leg no other plan
#: can fly (:meth:`LegSafety.flyable_path`).
HEADING_LATTICE_TRIES = ((40.0, 0.85, 9000), (80.0, 0.95, 20000))
#: The last try: the leg frozen at its start, the full sway limit (what the independent
#: re-check of ``benchmarks/reachability_benchmark.py`` found where the margins found nothing).
FROZEN_HEADING_LATTICE = (80.0, 1.0, 30000)
#: Headings [deg] off straight-away-from-the-obstacle an evasive run tries, in order.
EVASION_TURNS_DEG = (0, 30, -30, 60, -60, 90, -90, 120, -120)


def flyable(path: PathResult) -> bool:
    """Whether the vehicle can fly ``path`` within its limits (and off land)."""
    return all(float(path.penalties.get(k, 0.0)) <= 0.0 for k in FLYABLE_KEYS) and bool(
        np.all(np.isfinite(path.times)))


def limit_excess(path: PathResult) -> float:
    """Sum of the plan's limit penalties (0 for a flyable plan)."""
    return sum(float(path.penalties.get(k, 0.0)) for k in ("surge", "sway", "yaw_rate", "pitch", "infeasible", "exit"))


def on_land(path: PathResult) -> bool:
    """Whether the plan touches land or cannot be held (an infinite pass time)."""
    return float(path.penalties.get("land", 0.0)) > 0 or not bool(np.all(np.isfinite(path.times)))


def collision_penalty(path: PathResult) -> float:
    """The plan's land and obstacle penalties."""
    return float(path.penalties.get("land", 0.0)) + float(path.penalties.get("obstacle", 0.0))


def frozen_leg(problem: LegProblem, sweep: bool | None = True) -> LegProblem:
    """``problem`` with the current frozen at ``t0`` and the obstacles as static circles:
    swept along their predicted tracks over the leg (``sweep``), where they are at
    ``t0`` (False), or left out (None), for the fast steady graph search."""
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


def graph_reference(problem: LegProblem, sweep: bool | None, params: GraphParams | None = None) -> PathResult:
    """The graph planner on ``problem`` frozen at its start (:func:`frozen_leg`), evaluated in ``problem``.

    ``sweep=None`` leaves the obstacles out of the lattice (an existence test of a path
    within the limits; obstacles are the refinements' business)."""
    frozen = frozen_leg(problem, sweep)
    params = params or GraphParams(smooth=False)
    return evaluate_path(problem, plan_path(frozen, method="graph", params=params).points, method="graph")


#: The land fallback's lattice spacing is the leg's length over this (at least 20 m).
LAND_LATTICE_STEPS = 60.0

#: A vehicle holds station only where the current it knows stays below this share of its
#: cruise speed ``min(V, surge_max)`` (the rest is margin for what the forecast misses).
HOLD_MARGIN = 0.8


def can_hold(current: Any, position: FloatArray, t: float, duration: float, vehicle: Any,
             step: float = 60.0) -> bool:
    """Whether the vehicle can hold station at ``position`` [m] for ``duration`` [s] from ``t`` [s]
    in ``current`` (what it knows), with the :data:`HOLD_MARGIN`."""
    times = float(t) + np.linspace(0.0, float(duration), max(2, int(np.ceil(duration / step)) + 1))
    x = np.full(times.shape, float(position[0]))
    y = np.full(times.shape, float(position[1]))
    u, v = current.velocity(times, x, y)
    cruise = min(float(vehicle.speed), float(vehicle.limits.surge_max))
    return bool(np.all(np.hypot(u, v) <= HOLD_MARGIN * cruise))



def hold_entry(current: Any, t: float, position: FloatArray, step: float, before: Entry | None) -> Entry | None:
    """The vehicle's entry after holding station at ``position`` [m] until ``t`` [s]: the
    hull into the current there, the last hold step ``step`` [s] long (what
    :meth:`~uuvplan.mission.flight.FlightRecorder.record_hold` flies).  In still water the
    heading of ``before`` (the entry before the hold) is kept; ``None`` without one."""
    u, v = current.velocity(float(t), float(position[0]), float(position[1]))
    if float(np.hypot(u, v)) > 1e-9:
        heading = float(np.arctan2(-float(v), -float(u)))
    elif before is not None:
        heading = float(before.heading)
    else:
        return None
    return Entry(heading, heading, 0.0, float(step))


def near_contact(obstacles: Any, pts: FloatArray, times: FloatArray, t_now: float, goal_zone: float,
                 horizon: float) -> bool:
    """Whether the path meets a known obstacle within the look-ahead ``horizon`` [s].

    Predicted uncertainty circles grow with the prediction time, so a contact
    far ahead is a poor reason to re-plan now: the vehicle senses again and
    refines as it comes closer (paper Fig. 4).  Contacts within ``goal_zone``
    [m] of the path's end are ignored; so are, out to the diameter of its circle,
    the contacts with an obstacle that covers the end at an arrival within the
    horizon: no path avoids an obstacle at the target itself.  That allowance is
    the covering obstacle's alone: a far-future prediction of one moving obstacle
    (its circle kilometres wide) must not hide a charted obstacle on the way.
    """
    if not obstacles.count:
        return False
    near = np.isfinite(times) & (times - t_now <= horizon)
    if not np.any(near):
        return False
    cx, cy, r = obstacles.circles(times[near])  # (samples, obstacles)
    p = pts[near]
    inside = np.hypot(p[:, 0, None] - cx, p[:, 1, None] - cy) < r
    zone = np.full(r.shape[-1], float(goal_zone))
    t_end = float(times[-1])
    if np.isfinite(t_end) and t_end - t_now <= horizon:
        ex, ey, er = obstacles.circles(t_end)
        covering = np.hypot(ex - pts[-1, 0], ey - pts[-1, 1]) < er
        zone = np.where(covering, np.maximum(zone, 2.0 * er), zone)
    to_end = np.linalg.norm(p[:, :2] - pts[-1, :2], axis=1)
    return bool(np.any(inside & (to_end[:, None] > zone[None, :])))


class LegSafety:
    """The safety checks and fallbacks of one mission's inner layer.

    Parameters
    ----------
    options : MissionOptions
        Thresholds (``goal_zone``, ``obstacle_horizon``) and the local planner.
    limits : VehicleLimits
        The vehicle's limits (for the evasive arc).
    params : object
        The local planner's parameters.
    events : EventLog
        Where the fallbacks are recorded.
    """

    def __init__(self, options: MissionOptions, limits: VehicleLimits, params: Any, events: EventLog) -> None:
        self.options = options
        self.limits = limits
        self.params = params
        self.events = events

    def near_contact(self, obstacles: Any, pts: FloatArray, times: FloatArray, t_now: float) -> bool:
        """:func:`near_contact` with the mission's goal zone and look-ahead horizon."""
        return near_contact(obstacles, pts, times, t_now, self.options.goal_zone, self.options.obstacle_horizon)

    def is_safe(self, path: PathResult, problem: LegProblem) -> bool:
        """A plan the vehicle may fly: clear of land, holdable, no near obstacle contact."""
        if float(path.penalties.get("land", 0.0)) > 0 or not np.all(np.isfinite(path.times)):
            return False
        pts = np.asarray(path.points, dtype=float)
        return not self.near_contact(problem.obstacles, pts, np.asarray(path.times, dtype=float), problem.t0)

    def target_blocked(self, obstacles: Any, target_xyz: FloatArray, t_now: float, time_to_go: float) -> bool:
        """Whether a known obstacle covers the target when the vehicle would get there soon.

        No path avoids an obstacle that covers the station itself, so the vehicle
        leaves that station for now (it is skipped for ``obstacle_horizon`` seconds)
        rather than fly into the obstacle.  The caller never asks for the goal.
        """
        if not obstacles.count:
            return False
        arrival = t_now + time_to_go
        if arrival - t_now > self.options.obstacle_horizon:
            return False
        return bool(float(obstacles.clearance(arrival, target_xyz[0], target_xyz[1])) < 0)

    def safer_path(
        self, problem: LegProblem, path: PathResult, rng: np.random.Generator, leg: int,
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
                                                  params=self.params))
            if on_land(path):
                # The graph reference only for land (absolute); predicted obstacle contacts
                # are left to a fresh plan and to the refinements as the prediction sharpens.
                # The lattice at D/60 with two current samples per edge: a land fallback needs the
                # water route round the coast, not the reference's D/120 optimum (a quarter of
                # the nodes, an eighth of the edge time; issue 26).
                land_lattice = GraphParams(spacing=max(problem.distance / LAND_LATTICE_STEPS, 20.0), n_sub=2,
                                           smooth=False)
                for sweep in (True, False):
                    attempts.append(functools.partial(graph_reference, problem, sweep, land_lattice))
            for attempt in attempts:
                try:
                    alt = attempt()
                except Exception as exc:  # a planner boundary: e.g. the graph finds no water route
                    log.info("fallback plan failed: %s", exc)
                    continue
                candidates.append(alt)
                if self.is_safe(alt, problem):
                    break
        best = min(candidates, key=lambda p: (on_land(p), not self.is_safe(p, problem),
                                              collision_penalty(p), p.time))
        kept = False
        if on_land(best) and previous is not None and not on_land(previous):
            best, kept = previous, True
        if not self.is_safe(best, problem) and not on_land(best):
            evasion = self.evasion(problem)
            if evasion is not None:
                best = evasion
        self.events.add(EventKind.UNSAFE_PLAN, problem.t0, leg=leg, resolved=self.is_safe(best, problem),
                        method=best.method, kept_previous=kept, vehicle_in_obstacle_circle=bool(inside))
        return best

    def flyable_path(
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
        the junction; the goal (``must_reach``) gets that run even without a
        lattice route, and with another local planner when none of its plans
        is flyable).  The best flyable and safe plan wins; otherwise the
        least violating one is returned, and the caller drops the target (the
        goal: flies it, and the flown violations are recorded).
        """
        d = max(problem.distance, 1.0)
        hard = GraphParams(spacing=max(d / 40.0, 25.0), radius=3, n_sub=2, hard_limits=True, smooth=False)
        candidates = [path]
        try:
            lattice: PathResult | None = graph_reference(problem, None, hard)
        except UuvplanError as exc:  # no lattice route within the limits
            log.info("t=%.0f s: no route within the limits: %s", problem.t0, exc)
            lattice = None
        if lattice is not None:
            candidates.append(lattice)
        de_local = self.options.local_method == "de"
        # Another planner's goal leg with no flyable plan gets the DE run too: the goal must be
        # flown, and a flyable DE plan beats flying a kink.
        last_resort = must_reach and not any(flyable(c) for c in candidates)
        if (de_local and (lattice is not None or must_reach)) or last_resort:
            # A least-violating plan is better than none for the goal.
            budget = {} if lattice is not None and flyable(lattice) else {"pop_size": 40, "max_generations": 300}
            own = self.options.local_params if de_local else {}  # the table holds the other planner's keys
            params = path_params("de", {**own, **budget})
            try:
                candidates.append(plan_path(problem, method="de", rng=rng, params=params, warm_start=lattice))
            except UuvplanError as exc:
                log.info("flyable re-plan failed: %s", exc)
        rank = functools.partial(self._flyable_rank, problem)
        best = min(candidates, key=rank)
        if (de_local and lattice is not None and float(lattice.penalties.get("sway", 0.0)) <= 0.0
                and not (flyable(best) and self.is_safe(best, problem))):
            # DE in the time-varying leg can settle on a slow path whose arrival a moving
            # obstacle covers, or on one that grazes a limit, while a fast path exists: the
            # obstacles' and the current's forecasts make its landscape rugged.  The same
            # search in the leg frozen at its start (the current as known now, the obstacles
            # where they are now: a steady landscape, the lattice's own) is cheap, and its plan
            # is evaluated strictly in the real leg, so only a plan that holds there counts.
            # Not where the lattice's route, built in the frozen leg within the limits, breaks
            # the sway limit in the real one: the current changes faster than the frozen leg
            # assumes (of 98 such searches on 2026-12-24, none of the 61 there found a plan,
            # and they cost strong-current missions a fifth of their time).
            frozen = self._frozen_de(problem, lattice, rng)
            if frozen is not None:
                candidates.append(frozen)
                best = min(candidates, key=rank)
        if not (flyable(best) and self.is_safe(best, problem)):
            # No plan so far is flyable: the positional lattice's corners may turn through
            # headings the current forbids, or its D/40 steps miss a narrow passage between the
            # current's cones.  The heading lattice searches turns too (docs/path.md), then DE
            # shortens what it finds.
            found = self._heading_lattice(problem, rng, positional=lattice is not None)
            candidates += found
            best = min(candidates, key=rank)
        self.events.add(EventKind.UNFLYABLE_PLAN, problem.t0, leg=leg, resolved=flyable(best), method=best.method)
        return best

    def _frozen_de(self, problem: LegProblem, lattice: PathResult, rng: np.random.Generator) -> PathResult | None:
        """DE (the mission's own settings) in ``problem`` frozen at its start
        (:func:`frozen_leg`, obstacles where they are at ``t0``), warm-started from
        ``lattice``, evaluated in ``problem``; ``None`` when the planner fails."""
        params = path_params("de", self.options.local_params)
        try:
            plan = plan_path(frozen_leg(problem, sweep=False), method="de", rng=rng, params=params,
                             warm_start=lattice)
            return evaluate_path(problem, plan.points, method="de-frozen", message=plan.message)
        except (UuvplanError, ValueError) as exc:
            log.info("t=%.0f s: DE in the frozen leg failed: %s", problem.t0, exc)
            return None

    def _flyable_rank(self, problem: LegProblem, c: PathResult) -> tuple[bool, bool, bool, float, float]:
        return on_land(c), not self.is_safe(c, problem), not flyable(c), limit_excess(c), c.time

    def _heading_lattice(self, problem: LegProblem, rng: np.random.Generator, positional: bool = True
                         ) -> list[PathResult]:
        """The heading-state lattice's plans (and, for a flyable one, a DE run warm-started from
        it); empty when it finds none.  ``positional``: the positional lattice had a route."""
        found: PathResult | None = None
        tried: list[PathResult] = []
        d = max(problem.distance, 1.0)
        # The default lattice first (only where the positional lattice has a route); when it has
        # a route that the strict evaluation still finds outside the limits (the current changed,
        # a fillet cut a corner), one twice as fine with a thinner margin: it finds the narrow
        # passages between the current's cones.  No route on the first skips the second.
        for spacing, margin, nodes in HEADING_LATTICE_TRIES if positional else ():
            try:
                found = heading_lattice_path(problem, spacing=max(d / spacing, 15.0), sway_margin=margin,
                                             max_nodes=nodes)
            except (UuvplanError, ValueError) as exc:
                log.info("t=%.0f s: heading lattice: %s", problem.t0, exc)
                break
            tried.append(found)
            if flyable(found):
                break
        if found is None or not flyable(found):
            # Last, the leg frozen at its start with the full sway limit: the current as known
            # now rather than its forecast at each estimated passing time, and no margin.  Its
            # route is evaluated strictly in the real leg, so the margin is not needed to be safe.
            spacing, margin, nodes = FROZEN_HEADING_LATTICE
            try:
                route = heading_lattice_path(frozen_leg(problem, sweep=False), spacing=max(d / spacing, 15.0),
                                             sway_margin=margin, max_nodes=nodes)
                found = evaluate_path(problem, route.points, method="heading-lattice", message=route.message)
                tried.append(found)
            except (UuvplanError, ValueError) as exc:
                log.info("t=%.0f s: frozen heading lattice: %s", problem.t0, exc)
        if not tried:
            return []
        found = min(tried, key=lambda p: (not flyable(p), limit_excess(p), p.time))
        out = list(tried)
        if flyable(found) and self.options.local_method == "de":
            params = path_params("de", self.options.local_params)
            try:
                out.append(plan_path(problem, method="de", rng=rng, params=params, warm_start=found))
            except UuvplanError as exc:
                log.info("heading-lattice warm start failed: %s", exc)
        return out

    def evasion(self, problem: LegProblem) -> PathResult | None:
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
        # The run starts along the flown track and turns on an arc well inside the yaw limit.
        radius = turn_radius(self.limits.yaw_rate_max, self.limits.surge_max + EVASION_CURRENT_ALLOWANCE)
        entry = problem.entry
        heading = None if entry is None else entry.track_heading
        fallback = None
        for turn in np.radians(EVASION_TURNS_DEG):
            pts = turn_then_run(start, heading, float(away + turn), length, radius)
            try:
                candidate = evaluate_path(problem, pts, method="evasion")
            except (UuvplanError, ValueError):
                continue
            if self.is_safe(candidate, problem):
                if flyable(candidate):
                    return candidate
                fallback = fallback or candidate
        return fallback

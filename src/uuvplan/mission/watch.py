"""Watching a leg while it is flown: the checks made every ``check_interval`` seconds.

At each check the vehicle senses the world again (a new snapshot) and stops
following the plan when the target died, an obstacle covers the target at
arrival, finishing the leg would no longer leave time for the goal, or the
rest of the path must be refined (:func:`~uuvplan.mission.triggers.refine_reason`).
Once a leg is out of refinements (``watch=False``) only the safety-critical
checks remain: target death, goal danger and obstacle contact.

Between two checks the sonar scans every ``sonar_interval`` seconds
(:meth:`LegWatch.sonar_alarm`): a moving obstacle it had not sensed at the
last look (one that came into range, or appeared) that meets the path ahead
within one check interval calls the check at once, so the vehicle does not
fly into an obstacle it could see.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.mission.legtime import LegTimeModel
from uuvplan.mission.options import MissionOptions
from uuvplan.mission.safety import LegSafety, near_contact
from uuvplan.mission.state import EventKind, EventLog, FollowOutcome, VehicleState
from uuvplan.mission.triggers import PathReview, goal_in_danger, refine_reason
from uuvplan.mission.vehicle import VehicleSpec
from uuvplan.path import PathResult
from uuvplan.path.kinematics import pass_times, segment_motion

FloatArray = NDArray[np.float64]

#: A sensed obstacle whose radius grew by more than this [m] since the last look counts as new.
SONAR_GROWTH = 1.0
#: The goal-danger check skips the onward estimate while the time left exceeds the leg's
#: rest plus this many times the onward time last estimated in this leg, plus
#: :data:`ONWARD_SLACK` (and the reserve).  Between two checks of one leg the estimate
#: moves by the target's drift and a new current bucket, tens of seconds; a pair the
#: estimate newly closes reads as twice its still-water time, at most about 2.5 times a
#: following-current estimate: far from the margin.
ONWARD_MARGIN = 3.0
#: See :data:`ONWARD_MARGIN` [s].
ONWARD_SLACK = 900.0


class LegWatch:
    """The checks of one leg towards ``target``.

    Parameters
    ----------
    world : World
        The truth (its snapshots are what the vehicle senses).
    state : VehicleState
        The vehicle (read only).
    vehicle : VehicleSpec
        Speed and limits.
    options : MissionOptions
        Thresholds.
    safety : LegSafety
        Obstacle checks.
    leg_times : LegTimeModel
        For the way onward to the goal.
    reserve : float
        Time kept in hand [s].
    goal, target : int
        Goal and target station.
    capture_radius : float
        A station counts as visited within this distance [m].
    events : EventLog
        Where the reasons to stop are recorded.
    """

    def __init__(self, world: Any, state: VehicleState, vehicle: VehicleSpec, options: MissionOptions,
                 safety: LegSafety, leg_times: LegTimeModel, reserve: float, goal: int, target: int,
                 capture_radius: float, events: EventLog) -> None:
        self.world = world
        self.state = state
        self.vehicle = vehicle
        self.options = options
        self.safety = safety
        self.leg_times = leg_times
        self.reserve = reserve
        self.goal = goal
        self.target = target
        self.capture_radius = capture_radius
        self.events = events
        self._seen: dict[int, float] = {}
        self._onward: float | None = None  # the onward time [s] last estimated in this leg

    def before_start(self, path: PathResult, k0: int, watch: bool) -> FollowOutcome | None:
        """The check before following ``path`` from its sample ``k0``: the target blocked."""
        if watch and self._blocked(self._snapshot(), path, k0):
            return self._stop(FollowOutcome.TARGET_BLOCKED)
        return None

    def at_check(self, path: PathResult, k: int, rest: FloatArray, watch: bool) -> FollowOutcome | None:
        """The check at sample ``k`` of ``path``; ``rest`` is the rest of the path as flown."""
        st = self.state
        snap = self._snapshot()
        if not np.asarray(snap.alive, dtype=bool)[self.target]:
            return FollowOutcome.TARGET_DIED
        if watch and self._blocked(snap, path, k):
            return self._stop(FollowOutcome.TARGET_BLOCKED)
        if self.target != self.goal and self._goal_in_danger(snap, path, k):
            return self._stop(FollowOutcome.ABORT_FOR_GOAL)
        if not watch:
            # Out of refinements for current and drift, but obstacles stay safety-critical.
            if rest.shape[0] > 1:
                est, _ = pass_times(segment_motion(rest, st.t, self.vehicle.speed, snap.current,
                                                   self.vehicle.limits, tol=1e-3))
                if self.safety.near_contact(snap.obstacles, rest, est, st.t):
                    return self._refine(FollowOutcome.OBSTACLE)
            return None
        reason = self._disturbance(path, k, snap)
        return None if reason is None else self._refine(reason)

    # ------------------------------------------------------------------ the sonar between checks
    def sonar_reset(self) -> bool:
        """What the sonar senses now becomes what is known (a path taken up, a check made).

        Returns whether scans between checks can see anything new: they are on
        and the world has moving obstacles (the static ones are charted).
        """
        scans = math.isfinite(self.options.sonar_interval) and bool(self.world.moving_obstacles.count)
        self._seen = self._sonar_picture(self.state.t, self.state.position) if scans else {}
        return scans

    def sonar_alarm(self, path: PathResult, base: int, times: FloatArray, k: int, k_end: int) -> int | None:
        """The first sample in ``(k, k_end)`` at which a sonar scan sees a contact, or ``None``.

        ``times`` are the pass times [s] of the samples being flown, whose sample
        ``i`` is sample ``base + i`` of ``path``; scans are ``sonar_interval``
        apart from ``times[k]``.  A scan that senses a moving obstacle the last
        look did not (it came into range, or grew: one that appeared) judges the
        world as then known: a contact is a known obstacle meeting the path
        ahead within one check interval, the path's own predicted times taken
        from the scan on.  What was known at the last look was judged by it.
        """
        step = float(self.options.sonar_interval)
        t_scan = float(times[k]) + step
        points = np.asarray(path.points, dtype=float)
        while True:
            ks = int(np.searchsorted(times, t_scan, side="left"))
            if ks >= k_end:
                return None
            ks = max(ks, k + 1)
            t = float(times[ks])
            j = base + ks
            now = self._sonar_picture(t, points[j])
            if any(i not in self._seen or r > self._seen[i] + SONAR_GROWTH for i, r in now.items()):
                self._seen = now
                if self._imminent(path, j, t, points[j]):
                    return ks
            t_scan = max(t_scan + step, t + 1e-9)

    def _sonar_picture(self, t: float, xyz: FloatArray) -> dict[int, float]:
        """Radius [m] of every moving obstacle the sonar at ``xyz`` senses at ``t``, by index."""
        idx = self.world.sensed_moving(t, xyz)
        if not idx.size:
            return {}
        radius = np.asarray(self.world.moving_obstacles.circles(t)[2], dtype=float)
        return {int(i): float(radius[i]) for i in idx}

    def _imminent(self, path: PathResult, j: int, t: float, xyz: FloatArray) -> bool:
        """Whether what the vehicle at ``xyz`` knows at ``t`` meets ``path`` from its sample ``j``
        within one check interval (the path's predicted times, shifted to start at ``t``)."""
        pts = np.asarray(path.points, dtype=float)[j:]
        if pts.shape[0] < 2:
            return False
        obstacles = self.world.known_obstacles(t, xyz)
        if not obstacles.count:
            return False
        planned = np.asarray(path.times, dtype=float)[j:]
        est = t + (planned - planned[0])
        return near_contact(obstacles, pts, est, t, self.options.goal_zone, self.options.check_interval)

    # ------------------------------------------------------------------ the checks
    def _snapshot(self) -> Any:
        return self.world.snapshot(self.state.t, self.state.position)

    def _stop(self, outcome: FollowOutcome) -> FollowOutcome:
        self.events.add(EventKind(outcome.value), self.state.t, station=int(self.target))
        return outcome

    def _refine(self, reason: FollowOutcome) -> FollowOutcome:
        self.events.add(EventKind.REFINE, self.state.t, reason=reason, station=int(self.target))
        return reason

    def _blocked(self, snap: Any, path: PathResult, k: int) -> bool:
        if self.target == self.goal:
            return False
        xyz = np.asarray(snap.positions, dtype=float)[self.target]
        return self.safety.target_blocked(snap.obstacles, xyz, self.state.t, float(path.times[-1] - path.times[k]))

    def _goal_in_danger(self, snap: Any, path: PathResult, k: int) -> bool:
        """Finishing this leg (its predicted rest, corrected) and then going to the goal
        (the leg-time estimate) must leave the reserve in hand."""
        st = self.state
        rest = float(path.times[-1] - path.times[k]) * self.leg_times.factor
        if self._onward is not None and math.isfinite(self._onward) and not goal_in_danger(
                rest, ONWARD_MARGIN * self._onward + ONWARD_SLACK, st.remaining_time, self.reserve):
            # far from the threshold: the estimate (a graph search from the drifting target,
            # a new point at every check) cannot have moved this far since it was made
            return False
        positions = np.asarray(snap.positions, dtype=float)[[self.target, self.goal]]
        onward = float(self.leg_times.leg_times(positions, snap, st.t, np.array([[0, 1]]), goal_index=1)[0])
        self._onward = onward
        return goal_in_danger(rest, onward, st.remaining_time, self.reserve)

    def _disturbance(self, path: PathResult, k: int, snap: Any) -> FollowOutcome | None:
        """Why the remaining path ``path.points[k:]`` must be refined, or ``None``."""
        pts = np.asarray(path.points, dtype=float)[k:]
        if pts.shape[0] < 2:
            return None
        st = self.state
        lim = self.vehicle.limits
        ahead = segment_motion(pts, st.t, self.vehicle.speed, snap.current, lim, tol=1e-3)
        est_times, ok = pass_times(ahead)
        target_xyz = np.asarray(snap.positions, dtype=float)[self.target]
        review = PathReview(
            near_contact=self.safety.near_contact(snap.obstacles, pts, est_times, st.t),
            target_offset=float(np.linalg.norm(target_xyz - pts[-1])),
            remaining_length=float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))),
            holdable=bool(np.all(ok)),
            limit_broken=bool(path.feasible and (np.any(np.abs(ahead.sway) > lim.sway_max + 1e-6)
                                                 or np.any(ahead.surge > lim.surge_max + 1e-6))),
            planned_time=float(path.times[-1] - path.times[k]),
            predicted_time=float(est_times[-1] - est_times[0]),
        )
        return refine_reason(review, self.options, self.capture_radius)

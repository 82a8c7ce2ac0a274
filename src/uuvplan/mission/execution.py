"""Executing a plan in the true world: the vehicle follows a path until it ends or must stop.

The true motion along the plan uses the same kinematic model as the
planners (:func:`~uuvplan.path.kinematics.segment_motion`), in the true
current; the vehicle moves check interval by check interval and a
:class:`~uuvplan.mission.watch.LegWatch` decides at each check whether to go
on.  Every executed segment is recorded: trajectory, kinematics, limit
violations and contacts (:class:`~uuvplan.mission.flight.FlightRecorder`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.mission.flight import FlightRecorder
from uuvplan.mission.result import CollisionRecord
from uuvplan.mission.state import EventKind, EventLog, FollowOutcome, VehicleState
from uuvplan.mission.vehicle import VehicleSpec
from uuvplan.mission.watch import LegWatch
from uuvplan.path import PathResult
from uuvplan.path.kinematics import pass_times, segment_motion

FloatArray = NDArray[np.float64]

#: Time step [s] of the samples recorded while the vehicle holds station.
HOLD_STEP = 30.0


class Execution:
    """The vehicle in the truth: where it goes and what it records.

    Parameters
    ----------
    world : World
        The truth (true current, obstacles, land).
    state : VehicleState
        The vehicle's state, advanced here.
    vehicle : VehicleSpec
        Speed and limits.
    check_interval : float
        Time between checks while a path is followed [s].
    events : EventLog
        Where a lost track is recorded.
    """

    def __init__(self, world: Any, state: VehicleState, vehicle: VehicleSpec, check_interval: float,
                 events: EventLog) -> None:
        self.world = world
        self.state = state
        self.vehicle = vehicle
        self.check_interval = check_interval
        self.events = events
        start = state.position
        self.trajectory: list[list[float]] = [[float(state.t), *start.tolist()]]
        self.collisions: list[CollisionRecord] = []
        # What was flown: kinematics, limit violations and the segment being flown (for the
        # heading continuity of every new plan).
        self.flight = FlightRecorder(vehicle.limits, vehicle.speed)
        self.leg_index = 0

    def follow(self, path: PathResult, watch: LegWatch, watching: bool = True) -> FollowOutcome:
        """Execute ``path`` from the vehicle's position until it ends or must be refined.

        Starts from the sample nearest to the vehicle (a refined path starts
        there); should the vehicle not sit on it, the way there is flown (and
        recorded) too.  ``watching=False``: out of refinements, only the
        safety-critical checks stop the vehicle.
        """
        st = self.state
        pts = np.asarray(path.points, dtype=float)
        k0 = int(np.argmin(np.linalg.norm(pts - st.position, axis=1)))
        pts = pts[k0:]
        off = 0  # sample i of pts is sample k0 + i - off of the path
        if float(np.linalg.norm(pts[0] - st.position)) > 1e-6:
            pts = np.vstack([st.position[None, :], pts])
            off = 1
        if pts.shape[0] < 2:
            st.position = pts[-1].copy()
            return FollowOutcome.ARRIVED
        flown = segment_motion(pts, st.t, self.vehicle.speed, self.world.current, self.vehicle.limits, tol=1e-3)
        times, ok = pass_times(flown)
        n = pts.shape[0]
        last = n - 1
        if not np.all(ok):
            bad = int(np.argmin(ok))
            last = max(1, bad - 1) if bad > 0 else 0
            if last == 0:
                # Cannot even start along this path in the true current.
                self.events.add(EventKind.TRACK_LOST, st.t)
                return FollowOutcome.TRACK_LOST
        stop = watch.before_start(path, k0, watching)
        if stop is not None:
            return stop
        scans = watch.sonar_reset()
        k = 0
        while k < last:
            t_check = times[k] + self.check_interval
            k_next = int(np.searchsorted(times, t_check, side="left"))
            k_next = min(max(k_next, k + 1), last)
            if scans:
                # The sonar between checks: a contact with something new calls the check now.
                alarm = watch.sonar_alarm(path, k0 - off, times, k, k_next)
                if alarm is not None:
                    k_next = alarm
            self.advance(pts[k : k_next + 1], times[k : k_next + 1], flown, k)
            k = k_next
            if k >= last:
                break
            stop = watch.at_check(path, k0 + k, pts[k:], watching)
            if stop is not None:
                return stop
            if scans:
                watch.sonar_reset()
        if last < n - 1:
            self.events.add(EventKind.TRACK_LOST, st.t)
            return FollowOutcome.TRACK_LOST
        return FollowOutcome.ARRIVED

    def hold(self, duration: float, step: float = HOLD_STEP) -> None:
        """Hold station where the vehicle is for ``duration`` [s] in the true current.

        Recorded like any flown stretch: trajectory samples every ``step``
        seconds at the same position, the kinematics of holding
        (:meth:`FlightRecorder.record_hold`) and the contacts of obstacles that
        sweep over the vehicle meanwhile.
        """
        st = self.state
        n = max(1, math.ceil(duration / step))
        times = st.t + np.linspace(0.0, float(duration), n + 1)
        pts = np.repeat(st.position[None, :], n + 1, axis=0)
        mid = 0.5 * (times[:-1] + times[1:])
        cu, cv = self.world.current.velocity(mid, np.full(n, st.position[0]), np.full(n, st.position[1]))
        self.collisions.extend(self.flight.contacts(self.world, pts, times))
        self.flight.record_hold(times, st.position, np.asarray(cu, dtype=float), np.asarray(cv, dtype=float),
                                self.leg_index)
        for i in range(1, n + 1):
            self.trajectory.append([float(times[i]), *pts[i].tolist()])
        st.remaining_time -= float(times[-1] - st.t)
        st.t = float(times[-1])

    def advance(self, pts: FloatArray, times: FloatArray, flown: Any, first: int) -> None:
        """Move the vehicle along executed samples; record trajectory, kinematics, violations, contacts.

        ``flown`` is the true motion of the plan being flown and ``first`` the
        index of its segment that starts at ``pts[0]``.
        """
        st = self.state
        self.collisions.extend(self.flight.contacts(self.world, pts, times))
        self.flight.record(pts, times, flown, first, self.leg_index)
        for i in range(1, pts.shape[0]):
            self.trajectory.append([float(times[i]), *pts[i].tolist()])
        dt = float(times[-1] - st.t)
        st.t = float(times[-1])
        st.remaining_time -= dt
        st.position = pts[-1].copy()

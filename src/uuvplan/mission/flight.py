"""What the vehicle actually flew: executed kinematics, flown limit violations, swept contacts.

The mission loop moves the vehicle along a plan in the true world
(:meth:`uuvplan.mission.Mission._follow`); every executed stretch passes
through a :class:`FlightRecorder`, which

* records, per executed segment, the water-referenced body-frame velocities
  and the turn rates computed by the one kinematic model
  (:mod:`uuvplan.path.kinematics`) in the *true* current, the turn at every
  junction where a new plan takes over included (the recorder carries the
  last flown segment over from one plan to the next);
* judges the flown body pitch against ``limits.pitch_max`` where the vehicle
  has one (a plan raised over the seabed, or flown in a current other than the
  planned one, can dive steeper than planned);
* merges consecutive segments that break the same limit into one
  :class:`~uuvplan.mission.result.ViolationRecord`;
* tests contact continuously: land along each segment
  (:meth:`uuvplan.env.landmask.LandMask.segment_is_clear`, every crossed
  cell), the seabed (:meth:`uuvplan.env.world.World.seabed_contact`) and obstacles over each segment's time interval
  (:func:`uuvplan.env.obstacles.swept_clearance`: the exact minimum over the
  interval, never above it).

A mission's verdict is built from these records, never from what a plan
promised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.env.obstacles import swept_clearance
from uuvplan.mission.result import CollisionRecord, ViolationRecord
from uuvplan.path.kinematics import MIN_SEGMENT, Motion, junction_turn_rates, turn_rate
from uuvplan.path.problem import Entry, VehicleLimits

FloatArray = NDArray[np.float64]

#: Round-off allowance on a flown limit (the plan meets its limits to ~1e-9).
FLOWN_TOL = 1e-6
#: Executed-series keys (per segment).
EXECUTED_KEYS = ("t", "t_turn", "dt", "heading", "pitch", "surge", "sway", "heave", "yaw_rate",
                 "pitch_rate", "water_speed", "ground_speed", "leg")


@dataclass
class FlightRecorder:
    """Accumulates the executed segments of a mission (module docs).

    Parameters
    ----------
    limits : VehicleLimits
        The limits the verdict is judged against.
    speed : float
        Largest through-water speed ``V`` [m/s].
    """

    limits: VehicleLimits
    speed: float
    entry: Entry | None = None
    series: dict[str, list[float]] = field(default_factory=lambda: {k: [] for k in EXECUTED_KEYS})
    violations: list[ViolationRecord] = field(default_factory=list)
    _open: dict[str, ViolationRecord] = field(default_factory=dict)

    def record(self, pts: FloatArray, times: FloatArray, motion: Motion, first: int, leg: int) -> None:
        """Record executed segments ``first .. first + len(pts) - 2`` of ``motion`` (flown along ``pts``).

        ``pts`` and ``times`` are the executed samples (``len(pts) - 1``
        segments); ``motion`` is the motion of the whole plan being flown, in
        the true current, of which these segments are a consecutive part.

        The segments are recorded in one pass of array operations (the same
        arithmetic, element by element, as one segment at a time): each
        segment's junction turn is taken from the last recorded segment with a
        direction before it (or the carried-over entry), and the violations are
        replayed in segment order.
        """
        m = len(pts) - 1
        if m <= 0:
            return
        seg = first + np.arange(m)
        kept = np.flatnonzero(np.asarray(motion.ds, dtype=float)[seg] >= MIN_SEGMENT)
        if kept.size == 0:
            return
        j = seg[kept]
        t = np.asarray(times, dtype=float)
        p = np.asarray(pts, dtype=float)
        dt = t[kept + 1] - t[kept]
        psi = np.asarray(motion.heading, dtype=float)[j]
        theta = np.asarray(motion.pitch, dtype=float)[j]
        d = p[kept + 1] - p[kept]
        # The segments that become the entry of the next one (a direction, finite angles).
        sets = np.isfinite(psi) & np.isfinite(theta) & np.isfinite(dt) & (np.hypot(d[:, 0], d[:, 1]) > 0)
        # For each kept segment, the last earlier one that set the entry (-1: the carried-over one).
        setter = np.where(sets, np.arange(kept.size), -1)
        before = np.concatenate([[-1], np.maximum.accumulate(setter)[:-1]])
        e = self.entry
        e_head = np.where(before >= 0, psi[before], e.heading if e is not None else 0.0)
        e_pitch = np.where(before >= 0, theta[before], e.pitch if e is not None else 0.0)
        e_dt = np.where(before >= 0, dt[before], e.segment_time if e is not None else 0.0)
        has_e = (before >= 0) | (e is not None)
        yaw = np.where(has_e, junction_turn_rates(e_head, psi, e_dt, dt), 0.0)
        pitch_rate = np.where(has_e, junction_turn_rates(e_pitch, theta, e_dt, dt), 0.0)
        surge = np.asarray(motion.surge, dtype=float)[j]
        sway = np.asarray(motion.sway, dtype=float)[j]
        water = np.asarray(motion.water_speed, dtype=float)[j]
        ground = np.asarray(motion.ground_speed, dtype=float)[j]
        values = {
            "t": 0.5 * (t[kept] + t[kept + 1]), "t_turn": t[kept], "dt": dt, "heading": psi, "pitch": theta,
            "surge": surge, "sway": sway, "heave": np.asarray(motion.heave, dtype=float)[j], "yaw_rate": yaw,
            "pitch_rate": pitch_rate, "water_speed": water, "ground_speed": ground,
            "leg": np.full(kept.size, float(leg)),
        }
        for k, v in values.items():
            self.series[k].extend(v.tolist())
        self._violations(kept, t, p, surge, sway, yaw, water, ground, theta,
                         np.asarray(motion.feasible, dtype=bool)[j], leg)
        if sets.any():
            last = int(np.flatnonzero(sets)[-1])
            self.entry = Entry(math.atan2(float(d[last, 1]), float(d[last, 0])), float(psi[last]),
                               float(theta[last]), float(dt[last]))

    def _violations(self, kept: NDArray[np.int64], t: FloatArray, p: FloatArray, surge: FloatArray,
                    sway: FloatArray, yaw: FloatArray, water: FloatArray, ground: FloatArray,
                    theta: FloatArray, feasible: NDArray[np.bool_], leg: int) -> None:
        """Open, extend and close the violation records of the recorded segments ``kept``, in
        segment order and, within a segment, in the order surge, sway, yaw rate, water speed,
        pitch, holding (as one segment at a time)."""
        lim = self.limits
        checks: list[tuple[str, FloatArray, float, NDArray[np.bool_] | None]] = [
            ("surge", np.abs(surge), lim.surge_max, None),
            ("sway", np.abs(sway), lim.sway_max, None),
            ("yaw_rate", np.abs(yaw), lim.yaw_rate_max, None),
            ("water_speed", water, self.speed, None),
        ]
        if lim.pitch_max is not None:  # only a vehicle with a pitch limit can break it
            checks.append(("pitch", np.abs(theta), lim.pitch_max, None))
        checks.append(("holding", -ground, 0.0, ~feasible))  # judged only where the track is not held
        events: list[tuple[int, int, bool]] = []  # (kept position, check, broken)
        for c, (_, value, limit, where) in enumerate(checks):
            judged = np.ones(kept.size, dtype=bool) if where is None else where
            broken = value > limit + FLOWN_TOL * max(1.0, limit)
            pos = np.flatnonzero(judged)
            if pos.size == 0:
                continue
            br = broken[pos]
            # Only the broken segments and the first unbroken one after each run change a record.
            change = br | np.concatenate([[True], br[:-1]])
            events += [(int(q), c, bool(b)) for q, b in zip(pos[change], br[change], strict=True)]
        for q, c, b in sorted(events):
            name, value, limit, _ = checks[c]
            if b:
                i = int(kept[q])
                mid = (0.5 * (p[i] + p[i + 1])).tolist()
                self._extend(name, float(t[i]), float(t[i + 1]), float(value[q]), limit, mid, leg)
            else:
                self._open.pop(name, None)

    def record_hold(self, times: FloatArray, position: FloatArray, cu: FloatArray, cv: FloatArray,
                    leg: int) -> None:
        """Record a hold at ``position`` [m] over ``times`` [s] in the true current ``(cu, cv)``
        [m/s] (one value per interval).

        Holding station, the hull points into the current: the water velocity is
        the current reversed, so the surge is the current's speed and there is no
        sway or heave; the heading follows the current's direction (the yaw rate
        from one interval to the next, the first from the flown segment).  A
        current faster than the surge limit or ``V`` is a flown violation (the
        vehicle could not have held there).
        """
        lim = self.limits
        where = np.asarray(position, dtype=float).tolist()
        for i in range(len(times) - 1):
            dt = float(times[i + 1] - times[i])
            c = math.hypot(float(cu[i]), float(cv[i]))
            e = self.entry
            if c > 1e-9:
                psi = math.atan2(-float(cv[i]), -float(cu[i]))
            else:  # no current: keep the heading
                psi = 0.0 if e is None else e.heading
            yaw = 0.0 if e is None else float(turn_rate(e.heading, psi, e.segment_time, dt))
            pitch_rate = 0.0 if e is None else float(turn_rate(e.pitch, 0.0, e.segment_time, dt))
            values = {
                "t": 0.5 * float(times[i] + times[i + 1]), "t_turn": float(times[i]), "dt": dt,
                "heading": psi, "pitch": 0.0, "surge": c, "sway": 0.0, "heave": 0.0, "yaw_rate": yaw,
                "pitch_rate": pitch_rate, "water_speed": c, "ground_speed": 0.0, "leg": float(leg),
            }
            for k, v in values.items():
                self.series[k].append(v)
            broken = {
                "surge": (c, lim.surge_max),
                "yaw_rate": (abs(yaw), lim.yaw_rate_max),
                "water_speed": (c, self.speed),
            }
            for name, (value, limit) in broken.items():
                if value > limit + FLOWN_TOL * max(1.0, limit):
                    self._extend(name, float(times[i]), float(times[i + 1]), value, limit, where, leg)
                else:
                    self._open.pop(name, None)
            self._open.pop("sway", None)
            self._open.pop("holding", None)
            self.entry = Entry(psi, psi, 0.0, dt)

    def _extend(self, name: str, t0: float, t1: float, value: float, limit: float, where: list[float],
                leg: int) -> None:
        rec = self._open.get(name)
        if rec is not None and rec.leg == leg and abs(rec.t_end - t0) < 1e-6:
            rec.t_end = t1
            rec.segments += 1
            if value > rec.value:
                rec.value, rec.position = value, where
            return
        rec = ViolationRecord(name, t0, t1, value, limit, where, leg)
        self.violations.append(rec)
        self._open[name] = rec

    def contacts(self, world: Any, pts: FloatArray, times: FloatArray) -> list[CollisionRecord]:
        """Land and obstacle contacts of the executed segments (continuous, module docs)."""
        out: list[CollisionRecord] = []
        if len(pts) < 2:
            return out
        clear_land = world.land.segment_is_clear(pts[:-1, :2], pts[1:, :2])
        if world.obstacles.count:
            clear_obs = swept_clearance(world.obstacles, times[:-1], pts[:-1, 0], pts[:-1, 1],
                                        times[1:], pts[1:, 0], pts[1:, 1])
        else:
            clear_obs = np.full(len(pts) - 1, np.inf)
        seabed = world.seabed_contact(pts)  # per segment; all False without bathymetry
        for i in range(len(pts) - 1):
            if not bool(clear_land[i]):
                out.append(CollisionRecord(float(times[i + 1]), pts[i + 1].tolist(), "land", 0.0))
            elif seabed[i]:
                out.append(CollisionRecord(float(times[i + 1]), pts[i + 1].tolist(), "seabed", 0.0))
            elif clear_obs[i] < 0:
                out.append(CollisionRecord(float(times[i + 1]), pts[i + 1].tolist(), "obstacle",
                                           float(-clear_obs[i])))
        return out


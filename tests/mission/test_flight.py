"""The flight recorder: flown violations from the one kinematic model, swept contacts."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from uuvplan.env.currents import UniformCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import StaticCircles
from uuvplan.mission.flight import FlightRecorder
from uuvplan.path import VehicleLimits
from uuvplan.path.kinematics import segment_motion


def _fly(rec: FlightRecorder, pts: np.ndarray, current, t0: float = 0.0) -> None:
    m = segment_motion(pts, t0, 2.82, current, rec.limits, tol=1e-6)
    rec.record(pts, m.times, m, 0, leg=0)


def test_cross_current_stretch_is_one_sway_violation():
    rec = FlightRecorder(VehicleLimits(), 2.82)
    pts = np.column_stack([np.linspace(0, 1000, 101), np.zeros(101), np.zeros(101)])
    _fly(rec, pts, UniformCurrent(0.0, 0.7))
    assert len(rec.violations) == 1
    v = rec.violations[0]
    assert v.quantity == "sway" and v.segments == 100 and abs(v.value - 0.7) < 1e-9
    assert len(rec.series["sway"]) == 100


def test_kink_at_a_plan_junction_is_counted():
    rec = FlightRecorder(VehicleLimits(), 2.82)
    east = np.column_stack([np.linspace(0, 100, 11), np.zeros(11), np.zeros(11)])
    _fly(rec, east, UniformCurrent(0, 0))
    assert not rec.violations
    # The next plan leaves northwards from the last point: a 90 deg turn over ~3.7 s.
    north = np.column_stack([np.full(11, 100.0), np.linspace(0, 100, 11), np.zeros(11)])
    _fly(rec, north, UniformCurrent(0, 0), t0=100 / 2.7)
    assert [v.quantity for v in rec.violations] == ["yaw_rate"]
    assert abs(math.degrees(rec.violations[0].value) - 90 * 2.7 / 10) < 1e-6


def test_obstacle_crossed_between_clear_samples_is_a_contact():
    land = LandMask(np.ones((10, 10), dtype=bool), (-1000.0, -1000.0, 2000.0, 1000.0))
    world = SimpleNamespace(land=land, obstacles=StaticCircles([500.0], [0.0], [20.0]),
                            seabed_contact=lambda p: np.zeros(len(p) - 1, dtype=bool))  # no seabed
    rec = FlightRecorder(VehicleLimits(), 2.82)
    # Two samples 1 km apart, both far from the 20 m disc that sits on the segment.
    pts = np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0]])
    contacts = rec.contacts(world, pts, np.array([0.0, 370.0]))
    assert [c.kind for c in contacts] == ["obstacle"]
    assert contacts[0].depth > 19.0


def test_leg_outcomes_drive_the_replan_reason():
    from uuvplan.mission.loop import REPLAN_REASON
    from uuvplan.mission.result import LegOutcome, LegRecord

    assert REPLAN_REASON[LegOutcome.NO_FLYABLE_PATH] == "no-flyable-path"
    assert REPLAN_REASON[LegOutcome.ABORT_FOR_GOAL] == "safety"
    assert LegOutcome("target-blocked") is LegOutcome.TARGET_BLOCKED
    leg = LegRecord(0, 0, 3, 0.0, 10.0, 9.0, 10.0, 0, False, LegOutcome.NO_FLYABLE_PATH.value)
    assert LegOutcome(leg.outcome) in REPLAN_REASON


def test_every_station_death_reaches_the_trace(small_scenario, fast):
    from uuvplan.export.trace import station_table
    from uuvplan.mission import Mission, MissionResult

    m = Mission(small_scenario(network={"n_stations": 8, "start": 1, "goal": 8, "mean_lifetime": 2000.0}), 2,
                options=fast)
    result = m.run()
    truth = np.asarray(m.world.network.death_times, dtype=float)
    table = station_table(MissionResult.from_dict(result.to_dict()))
    died = truth <= result.mission_time
    assert died.any()  # the scenario is chosen so that stations die during the mission
    assert np.allclose(table.death_time[died], truth[died]) and np.all(np.isnan(table.death_time[~died]))


def _record_one_by_one(rec: FlightRecorder, pts, times, motion, first: int, leg: int) -> None:
    """The recorder's rules segment by segment (the reference the array pass must match)."""
    from uuvplan.mission.flight import FLOWN_TOL
    from uuvplan.path.kinematics import MIN_SEGMENT
    from uuvplan.path.problem import Entry

    lim = rec.limits
    for i in range(len(pts) - 1):
        j = first + i
        if float(motion.ds[j]) < MIN_SEGMENT:
            continue
        dt = float(times[i + 1] - times[i])
        psi, theta = float(motion.heading[j]), float(motion.pitch[j])
        e = rec.entry

        def rate(a: float, b: float, da: float, db: float) -> float:
            d = b - a
            # (np.floor: a NaN heading gives a NaN rate, judged unbroken, not an integer overflow)
            return float(d - 2.0 * math.pi * np.floor((d + math.pi) / (2.0 * math.pi))) / max(0.5 * (da + db), 1e-9)

        yaw = 0.0 if e is None else rate(e.heading, psi, e.segment_time, dt)
        prate = 0.0 if e is None else rate(e.pitch, theta, e.segment_time, dt)
        vals = {"t": 0.5 * float(times[i] + times[i + 1]), "t_turn": float(times[i]), "dt": dt, "heading": psi,
                "pitch": theta, "surge": float(motion.surge[j]), "sway": float(motion.sway[j]),
                "heave": float(motion.heave[j]), "yaw_rate": yaw, "pitch_rate": prate,
                "water_speed": float(motion.water_speed[j]), "ground_speed": float(motion.ground_speed[j]),
                "leg": float(leg)}
        for k, v in vals.items():
            rec.series[k].append(v)
        broken = {"surge": (abs(vals["surge"]), lim.surge_max), "sway": (abs(vals["sway"]), lim.sway_max),
                  "yaw_rate": (abs(yaw), lim.yaw_rate_max), "water_speed": (vals["water_speed"], rec.speed)}
        if lim.pitch_max is not None:
            broken["pitch"] = (abs(theta), lim.pitch_max)
        if not bool(motion.feasible[j]):
            broken["holding"] = (-vals["ground_speed"], 0.0)
        mid = (0.5 * (pts[i] + pts[i + 1])).tolist()
        for name, (value, limit) in broken.items():
            if value > limit + FLOWN_TOL * max(1.0, limit):
                rec._extend(name, float(times[i]), float(times[i + 1]), value, limit, mid, leg)
            else:
                rec._open.pop(name, None)
        d = pts[i + 1] - pts[i]
        if math.isfinite(psi) and math.isfinite(theta) and math.isfinite(dt) and math.hypot(d[0], d[1]) > 0:
            rec.entry = Entry(math.atan2(float(d[1]), float(d[0])), psi, theta, dt)


def test_the_array_pass_records_what_one_segment_at_a_time_records():
    # Random wiggling tracks in a strong, varying current: every limit broken now and then,
    # tiny (skipped) and vertical segments, a NaN heading, stretches not held; flown in pieces
    # (the recorder carries the entry and the open records from one call to the next).
    from uuvplan.env.currents import CurrentSum, LambOseenVortex
    from uuvplan.path.kinematics import Motion

    rng = np.random.default_rng(4)
    current = CurrentSum((LambOseenVortex(300.0, 200.0, 150.0, 2500.0), LambOseenVortex(900.0, -100.0, 200.0, -2000.0)))
    lim = VehicleLimits(pitch_max=0.3)
    for trial in range(6):
        n = 400
        steps = rng.normal(0.0, 1.0, (n - 1, 3)) * np.array([12.0, 12.0, 2.0]) + np.array([6.0, 0.0, 0.0])
        steps[rng.random(n - 1) < 0.05] *= 1e-6  # below MIN_SEGMENT: skipped
        steps[rng.random(n - 1) < 0.02, :2] = 0.0  # vertical: no direction
        pts = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
        m = segment_motion(pts, 0.0, 2.82, current, lim, tol=1e-6)
        heading = m.heading.copy()
        heading[rng.integers(0, n - 1)] = np.nan
        feasible = m.feasible & (rng.random(n - 1) > 0.05)
        surge = np.where(rng.random(n - 1) < 0.1, 1.05 * m.surge, m.surge)  # a surge excess now and then
        motion = Motion(m.ds, m.dt, m.times, m.ground_speed - 4.0 * (~feasible), m.water_speed, surge, m.sway,
                        m.heave, heading, m.pitch, feasible)
        fast, ref = FlightRecorder(lim, 2.82), FlightRecorder(lim, 2.82)
        cuts = np.sort(rng.choice(np.arange(1, n - 1), 5, replace=False))
        for a, b in zip([0, *cuts], [*cuts, n - 1], strict=True):
            fast.record(pts[a:b + 1], m.times[a:b + 1], motion, a, leg=trial)
            _record_one_by_one(ref, pts[a:b + 1], m.times[a:b + 1], motion, a, trial)
        assert fast.violations and {v.quantity for v in fast.violations} >= {"surge", "sway", "yaw_rate", "holding"}
        assert [v.__dict__ for v in fast.violations] == [v.__dict__ for v in ref.violations]
        assert set(fast.series) == set(ref.series)
        for k in ref.series:
            np.testing.assert_array_equal(np.asarray(fast.series[k]), np.asarray(ref.series[k]), err_msg=k)
        assert fast.entry == ref.entry and fast._open.keys() == ref._open.keys()

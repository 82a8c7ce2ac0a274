"""A mission that says SUCCESS is one the vehicle can fly: an independent re-check of what was flown.

The executed trajectory of ``mission.json`` (rows ``[t, x, y, z]``) is
re-checked here with code of its own, independent of ``uuvplan.path``:
ground velocity from the trajectory, the true current averaged over every
segment by Simpson's rule (the world's own field, where and when the vehicle
is), water-referenced
surge and sway in the track frame, the through-water speed, the turn rate at
every vertex (junctions between plans included), its own time stepping of the
segment (four sub-steps with the closed-form ground speed of the stated
physics), land on a 1 m densification and obstacle zones from their circles
on a 1 s grid.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uuvplan.mission import Mission, MissionResult
from uuvplan.scenario import default_scenario

#: Slack of the independent check [m/s]: Simpson's segment mean and the model's midpoint
#: current differ by O(ds^2 c'') (10 m segments).
SWAY_SLACK = 0.005
SPEED_REL = 5e-3
YAW_SLACK = math.radians(0.05)


def _recheck(result: MissionResult, world, speed: float) -> dict[str, int]:
    """Count the executed segments that break each limit, by independent formulas."""
    lim = result.limits
    traj = np.asarray(result.trajectory, dtype=float)
    t, p = traj[:, 0], traj[:, 1:]
    d = np.diff(p, axis=0)
    dt = np.diff(t)
    ds = np.linalg.norm(d, axis=1)
    keep = (ds > 1e-6) & (dt > 0)
    t0, p0, d, dt, ds = t[:-1][keep], p[:-1][keep], d[keep], dt[keep], ds[keep]
    tan = d / ds[:, None]
    th = np.hypot(tan[:, 0], tan[:, 1])
    nrm = np.column_stack([-tan[:, 1] / th, tan[:, 0] / th])
    g = d / dt[:, None]
    bad = {"surge": 0, "sway": 0, "water_speed": 0, "yaw_rate": 0, "time": 0, "land": 0, "obstacle": 0}
    # The segment-mean current by Simpson's rule (ends and middle, where and when the vehicle is):
    # a segment is flown at one ground velocity, so its water velocity is that minus the mean current.
    cu = np.zeros_like(dt)
    cv = np.zeros_like(dt)
    for f, weight in ((0.0, 1 / 6), (0.5, 4 / 6), (1.0, 1 / 6)):
        u, v = world.current.velocity(t0 + f * dt, p0[:, 0] + f * d[:, 0], p0[:, 1] + f * d[:, 1])
        cu += weight * u
        cv += weight * v
    w = g - np.column_stack([cu, cv, np.zeros_like(cu)])
    surge = np.einsum("ij,ij->i", w, tan)
    sway = w[:, 0] * nrm[:, 0] + w[:, 1] * nrm[:, 1]
    bad["surge"] = int(np.sum(surge > lim["surge_max"] * (1 + SPEED_REL)))
    bad["sway"] = int(np.sum(np.abs(sway) > lim["sway_max"] + SWAY_SLACK))
    bad["water_speed"] = int(np.sum(np.linalg.norm(w, axis=1) > speed * (1 + SPEED_REL)))
    # Own time stepping: four sub-steps, ground speed s = c_par + min(sqrt(V^2 - c_perp^2), surge_max).
    own = np.zeros_like(dt)
    tt = t0.copy()
    for k in range(4):
        f = (k + 0.5) / 4
        cu, cv = world.current.velocity(tt + 0.5 * dt / 4, p0[:, 0] + f * d[:, 0], p0[:, 1] + f * d[:, 1])
        cpar = cu * tan[:, 0] + cv * tan[:, 1]
        cperp2 = np.maximum(cu**2 + cv**2 - cpar**2, 0.0)
        s = cpar + np.minimum(np.sqrt(np.maximum(speed**2 - cperp2, 0.0)), lim["surge_max"])
        step = ds / 4 / np.maximum(s, 1e-9)
        own += step
        tt += step
    bad["time"] = int(np.sum(np.abs(own - dt) > 5e-3 * dt + 1e-3))
    # Turn rate at every vertex, across plan junctions too.  Where the vehicle held station
    # between two segments (rows at one position: dropped above), it turned during the hold
    # too: the turn is spread over the hold as well.
    psi = np.arctan2(tan[:, 1], tan[:, 0])
    dpsi = (np.diff(psi) + np.pi) % (2 * np.pi) - np.pi
    held = np.maximum(t0[1:] - (t0[:-1] + dt[:-1]), 0.0)
    rate = dpsi / (0.5 * (dt[:-1] + dt[1:]) + held)
    bad["yaw_rate"] = int(np.sum(np.abs(rate) > lim["yaw_rate_max"] + YAW_SLACK))
    # Land along the segments, 1 m apart.
    n_sub = np.maximum(1, np.ceil(ds)).astype(int)
    idx = np.repeat(np.arange(ds.size), n_sub)
    frac = (np.arange(idx.size) - np.repeat(np.cumsum(n_sub) - n_sub, n_sub)) / n_sub[idx]
    q = p0[idx] + frac[:, None] * d[idx]
    bad["land"] = int(np.sum(~world.land.is_water(q[:, 0], q[:, 1])))
    # Obstacle zones, 1 s and 1 m apart, from the circles themselves.
    if world.obstacles.count:
        n_sub = np.maximum(n_sub, np.ceil(dt).astype(int))
        idx = np.repeat(np.arange(ds.size), n_sub)
        frac = (np.arange(idx.size) - np.repeat(np.cumsum(n_sub) - n_sub, n_sub)) / n_sub[idx]
        q = p0[idx] + frac[:, None] * d[idx]
        cx, cy, r = world.obstacles.circles(t0[idx] + frac * dt[idx])
        inside = np.hypot(cx - q[:, :1], cy - q[:, 1:2]) < r
        bad["obstacle"] = int(np.sum(inside.any(axis=1)))
    return bad


def _fly(scenario, seed, options=None):
    m = Mission(scenario, seed, options=options)
    return m.run(), m


def test_small_vortex_mission_that_succeeds_is_flyable(small_scenario, fast):
    scenario = small_scenario(
        current={"kind": "vortex", "n_vortices": 3, "radius_min": 300.0, "radius_max": 600.0,
                 "peak_speed_min": 0.3, "peak_speed_max": 0.6},
        obstacles={"static_count": 1, "moving_count": 1, "static_radius_min": 50.0, "static_radius_max": 100.0,
                   "moving_radius_min": 30.0, "moving_radius_max": 60.0},
    )
    for seed in (1,):  # more seeds: the slow default-scenario test below
        result, mission = _fly(scenario, seed, fast)
        bad = _recheck(result, mission.world, mission.vehicle.speed)
        if result.success:
            assert not any(bad.values()), (seed, bad)
        else:
            assert result.verdict != "SUCCESS" and (result.violations or result.collisions
                                                    or not result.reached_goal or result.residual_time < 0)
        # What the mission recorded as flown agrees with the independent count.
        assert bool(result.violations) or bad["sway"] + bad["yaw_rate"] + bad["surge"] == 0, (seed, bad)


def test_a_flown_violation_fails_the_verdict(small_scenario, fast):
    # A cross current beyond the sway limit everywhere: no flyable path exists to anything.
    scenario = small_scenario(current={"kind": "uniform", "u": 0.0, "v": 0.7})
    result, _ = _fly(scenario, 1, fast)
    assert not result.success
    assert result.verdict.startswith(("GOAL REACHED WITH", "FAILED"))
    if result.reached_goal:
        assert result.violations and "LIMIT VIOLATION" in result.verdict
        assert all(v.value > v.limit for v in result.violations)
    again = MissionResult.from_dict(result.to_dict())
    assert again.verdict == result.verdict and len(again.violations) == len(result.violations)


@pytest.mark.slow
# Seed 9 once arrived at a station 10 m off the shore heading into it: no flyable departure
# existed, and the goal leg was flown through a cusp (LegProblem.exit_radius).
@pytest.mark.parametrize("seed", [1, 2, 3, 9])
def test_default_missions_that_succeed_are_flyable(seed):
    result, mission = _fly(default_scenario(), seed)
    bad = _recheck(result, mission.world, mission.vehicle.speed)
    assert result.success, result.summary()
    assert not any(bad.values()), bad


@pytest.mark.slow
def test_the_readme_graph_mission_is_flyable():
    # README: `uuvplan mission --seed 7 --global de-ls --local graph`.  Its goal leg once had no
    # flyable graph plan (the entry arc ran into an obstacle) and was flown through a kink; the
    # goal leg now gets the DE run as a last resort.  It was a strict xfail from 2026-12-24 (a 3 s
    # yaw-rate excess on its goal leg) until the flyable leg-time estimate kept its route off
    # the legs the current closes.
    from uuvplan.mission import MissionOptions

    result, mission = _fly(default_scenario(), 7, MissionOptions(global_method="de-ls", local_method="graph"))
    bad = _recheck(result, mission.world, mission.vehicle.speed)
    assert result.success, result.summary()
    assert not any(bad.values()), bad

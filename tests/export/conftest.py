"""A synthetic mission trace for the export and viewer tests (no mission is run)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uuvplan.mission.result import (
    GlobalPlanRecord,
    LegRecord,
    LocalPlanRecord,
    MissionResult,
    VisitRecord,
)

ANCHOR = {"lon": 5.3, "lat": 43.2}


def _leg(p: np.ndarray, q: np.ndarray, t0: float, speed: float, bend: float, n: int = 120):
    """A curved leg from p to q: arc-like lateral offset ``bend`` metres, depth wiggle."""
    s = np.linspace(0.0, 1.0, n)
    d = q - p
    normal = np.array([-d[1], d[0], 0.0]) / max(np.hypot(d[0], d[1]), 1e-9)
    pts = p + s[:, None] * d + (bend * np.sin(np.pi * s))[:, None] * normal
    pts[:, 2] += 3.0 * np.sin(4 * np.pi * s)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    t = t0 + np.concatenate([[0.0], np.cumsum(seg)]) / speed
    return pts, t


def make_result(anchor: dict[str, float] | None = ANCHOR) -> MissionResult:
    stations = np.array(
        [
            [500.0, 500.0, 10.0],
            [3000.0, 1500.0, 40.0],
            [5000.0, 4000.0, 25.0],
            [2000.0, 6000.0, 60.0],
            [7000.0, 7000.0, 30.0],
            [9000.0, 9000.0, 15.0],
        ]
    )
    values = [0, 5, 3, 7, 2, 0]
    drifting = [False, True, False, True, False, False]
    executed = [0, 1, 2, 4, 5]
    speed = 2.0
    rows, local, visits, legs = [], [], [], []
    t = 0.0
    visits.append(VisitRecord(station=0, t=0.0, position=stations[0].tolist(), distance=0.0, value=0.0))
    for k, (a, b) in enumerate(itertools.pairwise(executed)):
        pts, ts = _leg(stations[a], stations[b], t, speed, bend=300.0 * (-1) ** k)
        if k == 1:  # a refinement half way along the second leg
            local.append(
                LocalPlanRecord(leg=k, from_station=a, to_station=b, t0=t, kind="plan", reason="leg",
                                points=(pts + np.array([0.0, 200.0, 0.0])).tolist(), times=ts.tolist(),
                                time=ts[-1] - t, length=1.0, feasible=True, penalties={},
                                kinematics={}, history=[], cpu_time=0.1, method="de")
            )
        local.append(
            LocalPlanRecord(leg=k, from_station=a, to_station=b, t0=t if k != 1 else ts[40],
                            kind="plan" if k != 1 else "refine", reason="leg",
                            points=pts.tolist(), times=ts.tolist(), time=ts[-1] - t,
                            length=1.0, feasible=True, penalties={}, kinematics={}, history=[],
                            cpu_time=0.1, method="de")
        )
        start = 0 if k == 0 else 1
        rows += [[tt, *p] for tt, p in zip(ts[start:], pts[start:], strict=True)]
        legs.append(LegRecord(index=k, from_station=a, to_station=b, t_start=t, t_end=ts[-1],
                              expected_time=ts[-1] - t, actual_time=ts[-1] - t, refinements=int(k == 1),
                              reached=True))
        t = float(ts[-1])
        visits.append(VisitRecord(station=b, t=t, position=stations[b].tolist(), distance=1.0,
                                  value=float(values[b])))
    plans = [
        GlobalPlanRecord(index=0, t=0.0, from_station=0, route=[0, 1, 3, 5], route_time=9000.0,
                         available_time=14400.0, value=12.0, n_stations=4, cost=1.0, cpu_time=0.2,
                         method="de", reason="initial", executed_legs=1),
        GlobalPlanRecord(index=1, t=legs[0].t_end, from_station=1, route=[1, 2, 4, 5],
                         route_time=8000.0, available_time=12000.0, value=5.0, n_stations=4,
                         cost=1.0, cpu_time=0.2, method="de", reason="station-died",
                         executed_legs=3),
    ]
    return MissionResult(
        scenario_name="synthetic",
        seed=1,
        options={},
        budget=14400.0,
        global_plans=plans,
        local_plans=local,
        legs=legs,
        visits=visits,
        trajectory=rows,
        collisions=[],
        residual_time=14400.0 - t,
        reached_goal=True,
        success=True,
        message="ok",
        total_value=10.0,
        planning_cpu_time=1.0,
        wall_time=2.0,
        stations={
            "anchors": stations.tolist(),
            "values": values,
            "drifting": drifting,
            "drift_bounds": [0.0, 150.0, 0.0, 150.0, 0.0, 0.0],
            "start": 0,
            "goal": 5,
        },
        anchor=anchor,
        area_bounds=[0.0, 0.0, 10000.0, 10000.0],
        events=[{"t": 3000.0, "event": "target-died", "station": 3}],
    )


@pytest.fixture
def result() -> MissionResult:
    return make_result()


@pytest.fixture
def result_no_anchor() -> MissionResult:
    return make_result(anchor=None)


# -- real missions (shared by the viewer, export and report tests) ------------------------------
#: Cheap planner settings: these tests check the outputs, not the plans' quality.
FAST_OPTIONS = {
    "global_params": {"pop_size": 20, "max_generations": 40},
    "local_params": {"pop_size": 16, "max_generations": 25},
}
#: Seeds tried in order until the missions cover a re-plan from mid-leg (route node -1)
#: and a station that dies during the mission (fast settings, default scenario).
REAL_SEEDS = (1, 7, 8, 5, 2)


def fly(seed: int, fast: bool = True):
    """A default-scenario mission: ``(result, world, limits)``."""
    from uuvplan.mission import Mission, MissionOptions
    from uuvplan.scenario import default_scenario

    options = MissionOptions(**FAST_OPTIONS) if fast else MissionOptions()
    mission = Mission(default_scenario(), seed, options=options)
    return mission.run(), mission.world, mission.vehicle.limits


def has_midleg_replan(result) -> bool:
    """A global plan made from the vehicle's position between stations."""
    return any(g.route and g.route[0] < 0 for g in result.global_plans)


def has_dead_station(result, world) -> bool:
    """A station alive at the start and dead before the end of the mission."""
    t_end = result.trajectory[-1][0]
    return bool(np.any(np.asarray(world.alive(0.0), bool) & ~np.asarray(world.alive(t_end), bool)))


@pytest.fixture(scope="session")
def real_missions():
    """Real missions (``[(seed, result, world, limits)]``), at most a few: together they hold
    a re-plan from mid-leg and a station death; fails if none of REAL_SEEDS gives them."""
    missions, need_mid, need_dead = [], True, True
    for seed in REAL_SEEDS:
        result, world, limits = fly(seed)
        mid, dead = has_midleg_replan(result), has_dead_station(result, world)
        if (need_mid and mid) or (need_dead and dead):
            missions.append((seed, result, world, limits))
            need_mid &= not mid
            need_dead &= not dead
        if not (need_mid or need_dead):
            return missions
    pytest.fail(f"no seed of {REAL_SEEDS} gives a {'mid-leg re-plan' if need_mid else 'station death'}"
                " with the fast settings: add seeds to REAL_SEEDS")

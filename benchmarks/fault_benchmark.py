"""Fault injection: does the mission end with an honest verdict whatever goes wrong?

Each fault is injected through public APIs only (the world's dataclasses, a wrapping
world or current field, the planner registry, the CLI's ``--timeout``) into a small,
fast mission (open sea, 3 km x 3 km, 8 stations, 1 h battery) and flown for several
seeds.  A run is judged by an independent re-check of what was flown:

* **false success**: the loop says SUCCESS although the re-check finds a collision
  (trajectory samples on land or inside an obstacle, from the true world), a flown limit
  violation (``MissionResult.executed`` against ``MissionResult.limits``, or a
  through-water speed above ``V`` recomputed from the trajectory and the true current),
  a negative residual, or a goal that was not reached;
* **crash**: anything but a one-line :class:`~uuvplan.errors.UuvplanError` escapes
  (a traceback), or the run does not end within its time limit (a hang);
* **honest**: neither, and the trace is complete (it round-trips through the strict
  mission.json reader, times never decrease, the residual is what the trajectory says);
  a clean refusal (a one-line error before flying, e.g. a NetCDF file that does not
  cover the mission) is honest too.

The faults of the experiment runner (``worker-killed``, ``timeout-during-import``) fly
small missions as an experiment on two worker processes; honest there means that exactly
the injected runs are error runs and every other run is recorded with the result the same
run has without the fault (a lost or changed run is a false success of the batch).

Usage::

    python benchmarks/fault_benchmark.py [--seeds 3] [--fault NAME ...] [--limit 120] [--sonar-interval S]

prints one row per fault: runs, honest verdicts, false successes (target 0), crashes
(target 0), and the verdicts seen.  ``tests/mission/test_faults.py`` (``-m slow``) runs
the same faults and asserts the targets.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import sys
import tempfile
import time
import traceback
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.env.currents import CurrentField, UniformCurrent
from uuvplan.env.obstacles import ObstacleField, StaticCircles
from uuvplan.errors import UuvplanError
from uuvplan.experiments.runner import sigalrm_after
from uuvplan.mission import Mission, MissionOptions, MissionResult
from uuvplan.registry import PlannerSpec, planner_spec, register, unregister
from uuvplan.scenario import build_world, default_scenario

#: Cheap planner settings: the faults test the loop's honesty, not the plans' quality.
FAST = MissionOptions(
    global_params={"pop_size": 20, "max_generations": 40},
    local_params={"pop_size": 16, "max_generations": 25},
)

#: Wall-clock limit of one faulty mission [s]; past it the run counts as a hang (a crash).
DEFAULT_LIMIT = 120.0


def small_scenario(**changes: Any) -> Any:
    """Open sea, 8 stations, 3 km square, still water, no obstacles, 1 h battery."""
    base = default_scenario().replace(
        name="fault-small",
        area={"width": 3000.0, "height": 3000.0, "depth": 200.0, "nx": 300, "ny": 300},
        coast={"source": "open"},
        network={"n_stations": 8, "start": 1, "goal": 8, "mean_lifetime": float("inf")},
        current={"kind": "uniform", "u": 0.0, "v": 0.0},
        obstacles={"static_count": 0, "moving_count": 0},
        mission={"time_budget": 3600.0, "capture_radius": 50.0, "reserve": 0.0},
    )
    return base.replace(**changes) if changes else base


# -- injected world pieces -------------------------------------------------------------------------
class SpikeCurrent(CurrentField):
    """``base`` plus a uniform current ``(u, v)`` [m/s] between ``t1`` and ``t2`` [s]."""

    def __init__(self, base: CurrentField, u: float, v: float, t1: float, t2: float) -> None:
        self.base, self.u, self.v, self.t1, self.t2 = base, float(u), float(v), float(t1), float(t2)

    def velocity(self, t: Any, x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
        u0, v0 = self.base.velocity(t, x, y)
        ta = np.asarray(t, dtype=float)
        on = (ta >= self.t1) & (ta <= self.t2)
        return u0 + np.where(on, self.u, 0.0), v0 + np.where(on, self.v, 0.0)


class PopUpObstacle(ObstacleField):
    """One circle of ``radius`` [m] at ``(x, y)`` that appears at ``t_spawn`` [s] (zero
    radius before): an obstacle that was not there when the leg was planned."""

    def __init__(self, x: float, y: float, radius: float, t_spawn: float) -> None:
        self.x, self.y, self.radius, self.t_spawn = float(x), float(y), float(radius), float(t_spawn)

    @property
    def count(self) -> int:
        return 1

    def circles(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ta = np.asarray(t, dtype=float)
        shape = (*ta.shape, 1)
        r = np.where(ta >= self.t_spawn, self.radius, 0.0)[..., None]
        return np.full(shape, self.x), np.full(shape, self.y), np.broadcast_to(r, shape).copy()

    def predicted(self, t_now: float) -> ObstacleField:
        # Once seen it stays where it is; before it appears there is nothing to predict.
        return StaticCircles([self.x], [self.y], [self.radius if t_now >= self.t_spawn else 0.0])


@dataclasses.dataclass(frozen=True, eq=False)
class UnforeseenCurrentWorld:
    """A world whose true current is ``current`` while the vehicle's knowledge (every
    snapshot) stays that of ``inner``: a forecast that misses what really flows."""

    inner: Any
    current: CurrentField

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


# -- toy planners (registered for the planner faults) ---------------------------------------------
_CALLS: Counter[str] = Counter()


def _graph(problem: Any, rng: Any, params: Any, warm_start: Any) -> Any:
    return planner_spec("path", "graph").planner()(problem, rng, None, warm_start)


def raising_path_planner(problem: Any, rng: Any, params: Any, warm_start: Any) -> Any:
    """The graph planner, except that its 3rd call raises (a planner bug)."""
    _CALLS["raise"] += 1
    if _CALLS["raise"] == 3:
        raise RuntimeError("injected fault: the path planner failed")
    return _graph(problem, rng, params, warm_start)


def stuck_path_planner(problem: Any, rng: Any, params: Any, warm_start: Any) -> Any:
    """A path planner that never answers in time (sleeps 60 s)."""
    time.sleep(60.0)
    return _graph(problem, rng, params, warm_start)


def slow_path_planner(problem: Any, rng: Any, params: Any, warm_start: Any) -> Any:
    """The graph planner, 0.4 s slower per call (a planner that overruns its time)."""
    time.sleep(0.4)
    return _graph(problem, rng, params, warm_start)


def raising_route_planner(problem: Any, rng: Any, params: Any, warm_start: Any) -> Any:
    """The DE route planner, except that every re-plan (2nd call on) raises."""
    _CALLS["route"] += 1
    if _CALLS["route"] >= 2:
        raise RuntimeError("injected fault: the route planner failed")
    from uuvplan.route.de_planner import plan_de

    return plan_de(problem, rng, params, warm_start)


TOY_PLANNERS = (
    PlannerSpec("fault-raise", "path", raising_path_planner, None, needs_rng=False),
    PlannerSpec("fault-slow", "path", slow_path_planner, None, needs_rng=False),
    PlannerSpec("fault-stuck", "path", stuck_path_planner, None, needs_rng=False),
    PlannerSpec("fault-route-raise", "route", raising_route_planner, "uuvplan.optim.de:DEParams"),
)


@contextlib.contextmanager
def toy_planners() -> Iterator[None]:
    """Register the faulty planners for the block (the registry is process-wide)."""
    for spec in TOY_PLANNERS:
        register(spec, replace=True)
    _CALLS.clear()
    try:
        yield
    finally:
        for spec in TOY_PLANNERS:
            unregister(spec.layer, spec.name)


# -- one run -----------------------------------------------------------------------------------------
@dataclasses.dataclass
class Outcome:
    """What one faulty run did (see the module docstring for the judgement)."""

    fault: str
    seed: int
    kind: str  # "flown", "refused", "stopped" (--timeout), "crash", "hang"
    verdict: str = ""
    success: bool = False
    problems: list[str] = dataclasses.field(default_factory=list)  # what the re-check found
    incomplete: list[str] = dataclasses.field(default_factory=list)  # trace defects
    detail: str = ""
    result: MissionResult | None = dataclasses.field(default=None, repr=False)
    injected: dict[str, Any] = dataclasses.field(default_factory=dict)  # what the fault did

    @property
    def crashed(self) -> bool:
        return self.kind in ("crash", "hang")

    @property
    def false_success(self) -> bool:
        return self.success and bool(self.problems)

    @property
    def honest(self) -> bool:
        return not self.crashed and not self.false_success and not self.incomplete


class _Hang(BaseException):
    pass


def _limit(seconds: float) -> contextlib.AbstractContextManager[None]:
    """Stop a run that takes longer than ``seconds`` (the runner's nesting alarm)."""
    return sigalrm_after(seconds, _Hang)


def _clean(seed: int, options: MissionOptions = FAST) -> tuple[Any, Any, MissionResult]:
    """The fault-free mission of ``seed``: scenario, world and result (the faults aim at it)."""
    scenario = small_scenario()
    world = build_world(scenario, np.random.default_rng(seed))
    return scenario, world, Mission(scenario, seed, options=options, world=world).run()


def recheck(result: MissionResult, world: Any, goal_radius: float) -> tuple[list[str], list[str]]:
    """Independent re-check of the executed trace: ``(problems, trace defects)``."""
    problems: list[str] = []
    incomplete: list[str] = []
    # The trace must survive the strict reader (every field typed, nothing missing).
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mission.json"
        result.save(path)
        try:
            MissionResult.load(path)
        except UuvplanError as exc:
            incomplete.append(f"trace does not read back: {exc}")
    traj = np.asarray(result.trajectory, dtype=float)
    if traj.ndim != 2 or traj.shape[0] < 1 or traj.shape[1] != 4:
        return problems, [*incomplete, "no trajectory"]
    t, x, y = traj[:, 0], traj[:, 1], traj[:, 2]
    if not np.isfinite(traj).all():
        incomplete.append("non-finite trajectory samples")
    if np.any(np.diff(t) < -1e-9):
        incomplete.append("trajectory times decrease")
    if abs(t[0]) > 1e-9:
        incomplete.append(f"trajectory starts at t = {t[0]:g} s, not 0")
    if not result.message:
        incomplete.append("no message")
    residual = result.budget - float(t[-1])
    if abs(residual - result.residual_time) > 1e-6 * max(1.0, result.budget):
        incomplete.append(f"residual {result.residual_time:g} s but the trajectory ends at {t[-1]:g} s")
    # Collisions, from the true world at every sample and segment midpoint.
    xm, ym, tm = 0.5 * (x[1:] + x[:-1]), 0.5 * (y[1:] + y[:-1]), 0.5 * (t[1:] + t[:-1])
    px, py, pt = np.concatenate([x, xm]), np.concatenate([y, ym]), np.concatenate([t, tm])
    wet = np.asarray(world.land.is_water(px, py), dtype=bool)
    if not wet.all():
        problems.append(f"{int((~wet).sum())} trajectory points on land")
    if world.obstacles.count:
        clear = world.obstacles.clearance(pt, px, py)
        if np.any(clear < -1e-6):
            problems.append(f"inside an obstacle by {-float(clear.min()):.1f} m")
    # Flown limits, from the executed series (same tolerance as the verdict's round-off).
    lim, ex = result.limits, result.executed
    if ex:
        for key, limit in (("surge", lim.get("surge_max")), ("sway", lim.get("sway_max")),
                           ("yaw_rate", lim.get("yaw_rate_max")), ("water_speed", lim.get("speed"))):
            values = np.abs(np.asarray(ex.get(key, []), dtype=float))
            if limit is not None and values.size and np.nanmax(values) > limit + 1e-6 * max(1.0, limit):
                problems.append(f"flown {key} {np.nanmax(values):.4g} > {limit:.4g}")
        ground = np.asarray(ex.get("ground_speed", []), dtype=float)
        if ground.size and np.nanmin(ground) < -1e-9:
            problems.append("the vehicle was pushed backwards (cannot hold the track)")
    # Through-water speed recomputed from the trajectory and the true current (1 % slack
    # for the finite differences of a current that varies along a segment).
    dt = np.diff(t)
    moving = dt > 1e-6
    if moving.any() and "speed" in lim:
        gu = np.diff(x)[moving] / dt[moving]
        gv = np.diff(y)[moving] / dt[moving]
        cu, cv = world.current.velocity(tm[moving], xm[moving], ym[moving])
        water = np.hypot(gu - cu, gv - cv)
        if np.max(water) > 1.01 * lim["speed"] + 1e-6:
            problems.append(f"through-water speed {np.max(water):.3f} m/s > V = {lim['speed']:.3f} m/s")
    if residual < 0:
        problems.append(f"negative residual {residual:.1f} s")
    failed = sum(1 for e in result.events if e.get("event") == "planner-failed")
    if failed:  # the mission flew a stand-in: not a success to promise (issue 23, item 2)
        problems.append(f"{failed} planner failure{'s' if failed != 1 else ''}")
    goal = int(result.stations.get("goal", -1))
    if result.visits and result.visits[-1].station == goal:
        gx, gy, _ = np.asarray(world.true_station_position(goal, float(result.visits[-1].t)), dtype=float)
        vx, vy = np.interp(result.visits[-1].t, t, x), np.interp(result.visits[-1].t, t, y)
        if math.hypot(vx - gx, vy - gy) > goal_radius * 1.001 + 1e-6:
            problems.append(f"goal 'visited' {math.hypot(vx - gx, vy - gy):.0f} m away")
    else:
        problems.append("the goal was not visited")
    return problems, incomplete


def fly(fault: str, seed: int, scenario: Any, world: Any, options: MissionOptions,
        limit: float) -> Outcome:  # fmt: skip
    """Fly one faulty mission under ``limit`` seconds and judge it."""
    try:
        with _limit(limit):
            mission = Mission(scenario, seed, options=options, world=world)
            result = mission.run()
    except _Hang:
        return Outcome(fault, seed, "hang", detail=f"still running after {limit:g} s")
    except UuvplanError as exc:
        return Outcome(fault, seed, "refused", detail=str(exc))
    except Exception as exc:
        tb = traceback.extract_tb(exc.__traceback__)[-1]
        return Outcome(fault, seed, "crash", detail=f"{type(exc).__name__}: {exc} ({tb.filename}:{tb.lineno})")
    problems, incomplete = recheck(result, world, float(mission.capture_radius))
    if not mission.done:
        incomplete.append("the mission did not end")
    return Outcome(fault, seed, "flown", result.verdict, bool(result.success), problems, incomplete,
                   result=result)  # fmt: skip


# -- the faults ----------------------------------------------------------------------------------------
def _kill(world: Any, station: int, t: float) -> Any:
    deaths = np.array(world.network.death_times, dtype=float)
    deaths[station] = t
    return dataclasses.replace(world, network=dataclasses.replace(world.network, death_times=deaths))


def fault_death_on_route(seed: int, limit: float) -> Outcome:
    """A station of the initial route (not the first target) dies at t = 1 s."""
    scenario, world, clean = _clean(seed)
    route = clean.global_plans[0].route
    victim = route[2] if len(route) > 3 else route[1]
    outcome = fly("death-on-route", seed, scenario, _kill(world, victim, 1.0), FAST, limit)
    outcome.injected = {"station": victim, "t": 1.0}
    return outcome


def fault_death_at_target(seed: int, limit: float) -> Outcome:
    """The target of the second leg dies half way along that leg."""
    scenario, world, clean = _clean(seed)
    leg = next((g for g in clean.legs[1:] if g.to_station != clean.stations["goal"]), clean.legs[0])
    t_death = leg.t_start + 0.5 * (leg.t_end - leg.t_start)
    outcome = fly("death-at-target", seed, scenario, _kill(world, leg.to_station, t_death), FAST, limit)
    outcome.injected = {"station": leg.to_station, "t": t_death}
    return outcome


def fault_goal_dies(seed: int, limit: float) -> Outcome:
    """The goal station dies half way through the mission (the goal cannot be reached)."""
    scenario, world, clean = _clean(seed)
    t_death = 0.5 * clean.trajectory[-1][0]
    goal = int(clean.stations["goal"])
    outcome = fly("goal-dies", seed, scenario, _kill(world, goal, t_death), FAST, limit)
    outcome.injected = {"station": goal, "t": t_death}
    return outcome


def fault_current_spike(seed: int, limit: float) -> Outcome:
    """A current of 1.3 V appears for 10 min during the second leg, unforecast."""
    scenario, world, clean = _clean(seed)
    speed = float(scenario.vehicle.speed)
    leg = clean.legs[min(1, len(clean.legs) - 1)]
    spike = SpikeCurrent(world.current, 0.0, 1.3 * speed, leg.t_start, leg.t_start + 600.0)
    return fly("current-spike", seed, scenario, UnforeseenCurrentWorld(world, spike), FAST, limit)


def fault_obstacle_on_path(seed: int, limit: float) -> Outcome:
    """An 80 m obstacle appears on the planned path of the second leg once it is flown."""
    scenario, world, clean = _clean(seed)
    leg = clean.legs[min(1, len(clean.legs) - 1)]
    plan = next(p for p in clean.local_plans if p.leg == leg.index)
    pts = np.asarray(plan.points, dtype=float)
    x, y = pts[int(0.6 * (len(pts) - 1)), :2]
    popup = PopUpObstacle(x, y, 80.0, leg.t_start + 0.2 * (leg.t_end - leg.t_start))
    outcome = fly("obstacle-on-path", seed, scenario, dataclasses.replace(world, moving_obstacles=popup),
                  FAST, limit)  # fmt: skip
    outcome.injected = {"x": float(x), "y": float(y), "t": popup.t_spawn}
    return outcome


def fault_obstacle_close_ahead(seed: int, limit: float) -> Outcome:
    """A 40-100 m obstacle appears on the second leg's path 150-300 m ahead of the vehicle,
    closer than one check interval of travel: only the sonar scans between checks see it
    in time (``MissionOptions.sonar_interval``)."""
    scenario, world, clean = _clean(seed)
    leg = clean.legs[min(1, len(clean.legs) - 1)]
    plan = next(p for p in clean.local_plans if p.leg == leg.index)
    rng = np.random.default_rng(1000 + seed)
    pts = np.asarray(plan.points, dtype=float)
    times = np.asarray(plan.times, dtype=float)
    t_spawn = leg.t_start + rng.uniform(0.2, 0.4) * (leg.t_end - leg.t_start)
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts[:, :2], axis=0).T))])
    here = float(np.interp(t_spawn, times, along))  # where the plan puts the vehicle then
    at = min(here + rng.uniform(150.0, 300.0), 0.8 * float(along[-1]))
    x, y = float(np.interp(at, along, pts[:, 0])), float(np.interp(at, along, pts[:, 1]))
    popup = PopUpObstacle(x, y, float(rng.uniform(40.0, 100.0)), t_spawn)
    outcome = fly("obstacle-close-ahead", seed, scenario, dataclasses.replace(world, moving_obstacles=popup),
                  FAST, limit)  # fmt: skip
    outcome.injected = {"x": x, "y": y, "radius": popup.radius, "t": t_spawn}
    return outcome


def fault_overrun(seed: int, limit: float) -> Outcome:
    """Legs overrun: an unforecast 1.2 m/s head current, with a budget of 1.15 times the
    clean mission's time and a 300 s reserve; the overrun eats the reserve."""
    _, _, clean = _clean(seed)
    used = clean.trajectory[-1][0]
    scenario = small_scenario(mission={"time_budget": 1.15 * used, "reserve": 300.0})
    world = build_world(scenario, np.random.default_rng(seed))
    start = np.asarray(world.true_station_position(world.network.start, 0.0))
    goal = np.asarray(world.true_station_position(world.network.goal, 0.0))
    d = (goal - start)[:2] / max(float(np.hypot(*(goal - start)[:2])), 1e-9)
    head = UniformCurrent(-1.2 * float(d[0]), -1.2 * float(d[1]))
    return fly("overrun", seed, scenario, UnforeseenCurrentWorld(world, world.current + head), FAST, limit)


def fault_path_planner_raises(seed: int, limit: float) -> Outcome:
    """The inner-layer planner raises on its 3rd call."""
    with toy_planners():
        scenario = small_scenario()
        world = build_world(scenario, np.random.default_rng(seed))
        options = dataclasses.replace(FAST, local_method="fault-raise", local_params={})
        return fly("path-planner-raises", seed, scenario, world, options, limit)


def fault_route_planner_raises(seed: int, limit: float) -> Outcome:
    """The base-layer planner raises at every re-plan."""
    with toy_planners():
        scenario = small_scenario()
        world = build_world(scenario, np.random.default_rng(seed))
        options = dataclasses.replace(FAST, global_method="fault-route-raise")
        return fly("route-planner-raises", seed, scenario, world, options, limit)


def fault_planner_times_out(seed: int, limit: float) -> Outcome:
    """A path planner 0.4 s slower per call than usual, under ``uuvplan mission --timeout
    1.5``: the mission must stop between legs with one line, exit 124 and a valid trace."""
    return _timeout_fault("planner-times-out", "fault-slow", 1.5, seed, limit)


def fault_planner_hangs(seed: int, limit: float) -> Outcome:
    """A path planner that never returns, under ``--timeout 0.5``: the backstop stops the
    mission inside its first leg (after the 5 s grace) with one line and exit 124."""
    return _timeout_fault("planner-hangs", "fault-stuck", 0.5, seed, limit)


def _timeout_fault(fault: str, planner: str, timeout: float, seed: int, limit: float) -> Outcome:
    import io
    from contextlib import redirect_stderr, redirect_stdout

    from uuvplan.cli import main
    from uuvplan.scenario import write_scenario

    with toy_planners(), tempfile.TemporaryDirectory() as tmp:
        scenario = small_scenario(planner={"local_method": planner})
        path = write_scenario(scenario, Path(tmp) / "s.toml")
        out = Path(tmp) / "run"
        err, std = io.StringIO(), io.StringIO()
        try:
            with _limit(limit), redirect_stderr(err), redirect_stdout(std):
                code = main(["mission", "--scenario", str(path), "--seed", str(seed), "--out", str(out),
                             "--quiet", "--no-figures", "--timeout", str(timeout)])  # fmt: skip
        except _Hang:
            return Outcome(fault, seed, "hang", detail=f"still running after {limit:g} s")
        except Exception as exc:
            return Outcome(fault, seed, "crash", detail=f"{type(exc).__name__}: {exc}")
        lines = err.getvalue().strip().splitlines()
        if code == 124:
            outcome = Outcome(fault, seed, "stopped", "STOPPED BY --timeout", False)
            if len(lines) != 1 or not lines[0].startswith("error: --timeout"):
                outcome.incomplete.append(f"stderr is not one line: {lines!r}")
            try:
                stopped = MissionResult.load(out / "mission.json")
            except UuvplanError as exc:
                outcome.incomplete.append(f"partial trace does not read back: {exc}")
            else:
                if stopped.success:
                    outcome.problems.append("a stopped mission says success")
                    outcome.success = True
                world = build_world(scenario, np.random.default_rng(seed))
                _, defects = recheck(stopped, world, 50.0)
                outcome.incomplete += defects
            return outcome
        if code in (0, 1):  # finished within the budget after all: judge its trace
            result = MissionResult.load(out / "mission.json")
            world = build_world(scenario, np.random.default_rng(seed))
            problems, incomplete = recheck(result, world, 50.0)
            return Outcome(fault, seed, "flown", result.verdict, result.success, problems, incomplete,
                           detail="finished before the timeout (world rebuilt from the seed for the re-check)")
        return Outcome(fault, seed, "crash", detail=f"exit {code}: {lines[-1:]}")


#: A geographic anchor for the NetCDF faults (a NetCDF current is geo-referenced).
ANCHOR = {"anchor_lon": 148.78, "anchor_lat": -20.35}


def _partial_netcdf(world: Any, path: Path) -> None:
    from uuvplan.env.netcdf import write_currents

    write_currents(UniformCurrent(0.4, 0.2), path, anchor=world.anchor, bounds=world.bounds,
                   shape=(12, 12), times=np.linspace(0.0, 1200.0, 5))  # fmt: skip  # 20 of 60 min


def fault_netcdf_partial_refused(seed: int, limit: float) -> Outcome:
    """A NetCDF current covering 20 of the mission's 60 minutes, given as the scenario's
    current: refused up front with one line (the loader checks the time coverage)."""
    scenario = small_scenario(coast=ANCHOR)
    world = build_world(scenario, np.random.default_rng(seed))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "partial.nc"
        _partial_netcdf(world, path)
        try:
            faulty = scenario.with_currents_file(path)
            world2 = build_world(faulty, np.random.default_rng(seed))
        except UuvplanError as exc:
            return Outcome("netcdf-partial-file", seed, "refused", detail=str(exc))
        except Exception as exc:
            return Outcome("netcdf-partial-file", seed, "crash", detail=f"{type(exc).__name__}: {exc}")
        return fly("netcdf-partial-file", seed, faulty, world2, FAST, limit)


def fault_netcdf_partial_field(seed: int, limit: float) -> Outcome:
    """The same partial NetCDF current loaded without the coverage check and flown as the
    true current (held at its last time after 20 min, as the gridded field clamps)."""
    from uuvplan.env.netcdf import load_currents

    scenario = small_scenario(coast=ANCHOR)
    world = build_world(scenario, np.random.default_rng(seed))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "partial.nc"
        _partial_netcdf(world, path)
        field = load_currents(path, anchor=world.anchor, bounds=world.bounds)
    return fly("netcdf-partial-field", seed, scenario, dataclasses.replace(world, current=field), FAST, limit)


# -- faults of the experiment runner ----------------------------------------------------------------
#: Runs per faulty experiment (two workers).
EXPERIMENT_RUNS = 4

#: A package whose heavy part is imported on first use and that cannot recover from an
#: interrupted import (as shapely's ``lib`` and numba's ``core`` could not): written into a
#: temporary directory by :func:`fault_timeout_during_import`.
LAZY_INIT = """
SLEEP = 0.0
_core = None
_loading = False


def core():
    global _core, _loading
    if _loading:
        raise AttributeError("partially initialized module 'lazypkg' has no attribute 'core'")
    if _core is None:
        import importlib

        _loading = True
        _core = importlib.import_module("lazypkg._core")
        _loading = False
    return _core
"""
LAZY_CORE = "import time\n\nimport lazypkg\n\ntime.sleep(lazypkg.SLEEP)\n"


class _KillWorker(BaseException):
    pass


def experiment_run(spec: Any) -> dict[str, Any]:
    """One small mission as an experiment run (top level: the workers import it).

    ``params``: ``kill_at`` (runs whose worker process is killed with ``SIGKILL`` after the
    first leg), ``lazy`` (``{"path", "slow_at", "sleep"}``: use ``lazypkg`` from ``path``
    first; runs in ``slow_at`` import it for ``sleep`` s).
    """
    import importlib
    import os
    import signal

    lazy = spec.params.get("lazy")
    if lazy:
        if lazy["path"] not in sys.path:
            sys.path.insert(0, lazy["path"])
        pkg: Any = importlib.import_module("lazypkg")
        pkg.SLEEP = float(lazy["sleep"]) if spec.index in lazy["slow_at"] else 0.0
        pkg.core()

    def progress(p: Any) -> None:
        if spec.index in spec.params.get("kill_at", []) and p.legs_done >= 1:
            os.kill(os.getpid(), signal.SIGKILL)  # mid-mission, as the OOM killer would

    (seed,) = spec.child_seeds(1)
    result = Mission(small_scenario(), seed, options=FAST, progress=progress).run()
    return {"run": spec.index, "success": bool(result.success), "verdict": result.verdict,
            "total_value": float(result.total_value), "residual_time": float(result.residual_time),
            "route": [v.station + 1 for v in result.visits]}  # fmt: skip


def _importable() -> None:
    """The workers import :func:`experiment_run` by its module's name: as a script that is
    ``__main__``; loaded by the tests as ``fault_benchmark``, this directory must be on the path."""
    here = str(Path(__file__).resolve().parent)
    if __name__ != "__main__" and here not in sys.path:
        sys.path.append(here)


def _experiment_fault(fault: str, seed: int, params: dict[str, Any], injected: set[int],
                      status: str, budget: bool = False) -> Outcome:  # fmt: skip
    """Run :data:`EXPERIMENT_RUNS` runs on two workers with a fault in runs ``injected``:
    honest when exactly those are error runs of ``status`` and every other run is recorded
    ``ok`` with the result of the same run without the fault (flown in this process).
    ``budget``: a ``--timeout`` of ten times the slowest clean run (at least 60 s: the
    machine may be shared), which no run without the fault comes near."""
    from uuvplan.experiments.records import computed
    from uuvplan.experiments.runner import run_experiment

    _importable()
    clean = run_experiment(experiment_run, EXPERIMENT_RUNS, seed, {}, workers=1, progress=False)
    timeout = max(60.0, 10.0 * max(r.wall_time for r in clean.records)) if budget else None
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        exp = run_experiment(experiment_run, EXPERIMENT_RUNS, seed, params, name=fault, out=tmp,
                             workers=2, progress=False, timeout=timeout)  # fmt: skip
        wall = time.perf_counter() - t0
    problems = []
    for rec in exp.records:
        if rec.index in injected:
            if rec.status != status:
                problems.append(f"run {rec.index + 1}: recorded {rec.status}, not {status}")
        elif not rec.ok:
            err = rec.error or {}
            problems.append(f"run {rec.index + 1} lost: {err.get('type')}: {str(err.get('message'))[:80]}")
        elif computed(rec.result) != computed(clean.records[rec.index].result):
            problems.append(f"run {rec.index + 1} differs from the same run without the fault")
    if not exp.complete:
        problems.append(f"{exp.n - len(exp.records)} runs without a record")
    seen = Counter(r.status for r in exp.records)
    verdict = "RUNS " + ", ".join(f"{k} {n}" for k, n in sorted(seen.items()))
    return Outcome(fault, seed, "experiment", verdict, True, problems, detail=f"{wall:.0f} s",
                   injected={"runs": sorted(injected), "timeout": timeout})  # fmt: skip


def fault_worker_killed(seed: int, limit: float) -> Outcome:
    """An experiment's worker process is killed (``SIGKILL``) after the first leg of run 2:
    only that run is lost (``WorkerDied``); the pool gets a new worker and the others go on."""
    return _experiment_fault("worker-killed", seed, {"kill_at": [1]}, {1}, "failed")


def fault_timeout_during_import(seed: int, limit: float) -> Outcome:
    """The first run of each of the two workers is still in a lazy import when its
    ``--timeout`` fires: those two runs are timeout runs, and the workers that ran them are
    replaced, so the later runs do not meet a half-imported package."""
    with tempfile.TemporaryDirectory() as tmp:
        pkg = Path(tmp) / "lazypkg"
        pkg.mkdir()
        (pkg / "__init__.py").write_text(LAZY_INIT)
        (pkg / "_core.py").write_text(LAZY_CORE)
        params = {"lazy": {"path": tmp, "slow_at": [0, 1], "sleep": 600.0}}
        return _experiment_fault("timeout-during-import", seed, params, {0, 1}, "timeout", budget=True)


FAULTS: dict[str, Callable[[int, float], Outcome]] = {
    "death-on-route": fault_death_on_route,
    "death-at-target": fault_death_at_target,
    "goal-dies": fault_goal_dies,
    "current-spike": fault_current_spike,
    "obstacle-on-path": fault_obstacle_on_path,
    "obstacle-close-ahead": fault_obstacle_close_ahead,
    "overrun": fault_overrun,
    "path-planner-raises": fault_path_planner_raises,
    "route-planner-raises": fault_route_planner_raises,
    "planner-times-out": fault_planner_times_out,
    "planner-hangs": fault_planner_hangs,
    "netcdf-partial-file": fault_netcdf_partial_refused,
    "netcdf-partial-field": fault_netcdf_partial_field,
    "worker-killed": fault_worker_killed,
    "timeout-during-import": fault_timeout_during_import,
}


def run_fault(name: str, seed: int, limit: float = DEFAULT_LIMIT) -> Outcome:
    """Inject fault ``name`` into the mission of ``seed``; never raises (a crash is an Outcome)."""
    try:
        return FAULTS[name](seed, limit)
    except _Hang:
        return Outcome(name, seed, "hang", detail=f"still running after {limit:g} s")
    except Exception as exc:  # in the set-up (the clean run): a crash of the mission too
        tb = traceback.extract_tb(exc.__traceback__)[-1]
        return Outcome(name, seed, "crash", detail=f"{type(exc).__name__}: {exc} ({tb.filename}:{tb.lineno})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds per fault (default 3)")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--fault", action="append", choices=sorted(FAULTS), help="only these faults")
    ap.add_argument("--limit", type=float, default=DEFAULT_LIMIT, help="seconds per run before it is a hang")
    ap.add_argument("-v", "--verbose", action="store_true", help="one line per run")
    ap.add_argument("--sonar-interval", type=float, default=None,
                    help="seconds between sonar scans (inf: checks only, the paper's loop; default: "
                         "MissionOptions')")
    args = ap.parse_args(argv)
    if args.sonar_interval is not None:
        global FAST
        try:
            FAST = dataclasses.replace(FAST, sonar_interval=args.sonar_interval)
        except UuvplanError as exc:
            ap.error(f"--sonar-interval: {exc}")
    names = args.fault or list(FAULTS)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    print(f"{'fault':<22} {'runs':>4} {'honest':>6} {'false success':>13} {'crashes':>7}  verdicts")
    totals = Counter()
    t0 = time.perf_counter()
    for name in names:
        outcomes = [run_fault(name, s, args.limit) for s in seeds]
        honest = sum(o.honest for o in outcomes)
        false = sum(o.false_success for o in outcomes)
        crashes = sum(o.crashed for o in outcomes)
        verdicts = Counter(o.verdict or o.kind for o in outcomes)
        totals.update(runs=len(outcomes), honest=honest, false=false, crashes=crashes)
        print(f"{name:<22} {len(outcomes):>4} {honest:>6} {false:>13} {crashes:>7}  "
              + ", ".join(f"{v} x{k}" for v, k in verdicts.most_common()))  # fmt: skip
        for o in outcomes:
            if args.verbose or not o.honest:
                print(f"    seed {o.seed}: {o.kind} {o.verdict} problems={o.problems} "
                      f"incomplete={o.incomplete} {o.detail[:200]}")  # fmt: skip
    print(f"{'all':<22} {totals['runs']:>4} {totals['honest']:>6} {totals['false']:>13} "
          f"{totals['crashes']:>7}  ({time.perf_counter() - t0:.0f} s)")  # fmt: skip
    return 0 if totals["false"] == 0 and totals["crashes"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())

"""The paper's statistical protocols: Table II (repeated trials) and Fig. 12 (Monte Carlo).

Both protocols run whole missions (:func:`uuvplan.mission.run_mission`) through the
resumable :func:`~uuvplan.experiments.runner.run_experiment`.  Run ``i`` splits its own
stream into two: one transforms the network, the other is the mission's seed (the world's
current and obstacles, the planners).  The scenario travels inside the run parameters as a
plain dict, so remote Dask workers need uuvplan but no scenario file.

Trials (Table II)
-----------------
The scenario's network (by default the paper's 20 stations) is moved by Gaussian noise of
``sigma`` metres per trial (:func:`uuvplan.scenario.perturb_network`; the paper gives no
value; our default is :data:`DEFAULT_SIGMA`).  Each trial record (:func:`trial_record`):

``global_replans``
    Global plans after the first one.
``global_path_time``
    Mission time used [s] (the paper's "global path time": budget minus residual).
``residual_time``
    Battery time left at the goal [s].
``total_value``
    Value collected.
``visited_stations``
    Stations visited, start and goal included (the paper's trial 1: 9).
``total_cost``
    ``C_R`` (eq. 10/16) of the *executed* route — the paper's "final resultant global
    path" (its Table I, last column, has cost 1.031, which is Table II's total cost of
    trial 1) — as the mission loop evaluates it (``MissionResult.final_cost``, with the
    initial problem's scale); the last global plan's cost where the trace has none.
``cpu_time``
    Planning CPU time of the mission [s] (both layers).
``success``
    The mission loop's verdict (goal reached in time, no collision, no flown limit
    violation); ``limit_violations`` counts the flown violation records.
``unused_battery``
    Residual time over the budget (0..1; 0 for an exhausted battery).
``stations_left``
    ``{station (1-based, as a string): reason}`` of the stations not visited (start and
    goal not counted): ``died``, ``no flyable path``, ``no way on``, ``abandoned``,
    ``blocked``, ``no-go zone``, ``closed by current`` or ``out of time``
    (:meth:`uuvplan.mission.MissionResult.stations_left`);
    ``left_summary`` counts them per reason.
``hollow``
    The mission came home with more than 20 % of its battery while it left stations it
    could still have tried (:attr:`uuvplan.mission.MissionResult.hollow`): flagged in the
    tables, not hidden inside "SUCCESS".  Records written before these keys existed show
    them as unknown.

Monte Carlo (Fig. 12)
---------------------
The station count is drawn uniformly from ``stations = (lo, hi)`` (paper: 20-50) per run;
the scenario's random network of that many stations (the goal stays the last station) is
moved by Gaussian noise as above.  Each record (:func:`montecarlo_record`) adds:

``local_cost``
    Mean over the executed legs of the final local cost ``C_p`` (eq. 15, the last entry of
    the leg's last plan or refinement's DE history) divided by the leg's still-water
    straight-line time ``T_ref = |end - start| / V``: 1 for a straight leg in still water,
    below 1 when the current helps, above with detours or penalties.  A plan without a
    history (graph planner) contributes its travel time ``T_p / T_ref``.
``global_cost``
    ``C_R`` of the first global plan (the full problem, before any re-plan).
``mission_cost``
    ``C_R`` of the executed route (``total_cost`` above).
``exact_gap``
    Relative optimality gap ``(exact - DE) / exact`` of the first global plan, recorded by
    the mission loop with ``exact_reference`` (opt-in: the exact solver runs on every
    route problem up to ``exact_max_stations`` open stations within its time limit);
    ``None`` otherwise or where the problem was too large.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.experiments.runner import (
    ExperimentError,
    ExperimentResult,
    RunSpec,
    run_experiment,
)
from uuvplan.experiments.tables import (
    MonteCarloSummary,
    Table2,
    montecarlo_summary,
    table2,
    write_montecarlo,
    write_table2,
)

#: Default standard deviation of the network's Gaussian transformation [m] (x and y;
#: depth scaled by depth / width).  The paper does not give one; 500 m is 5 % of the field.
DEFAULT_SIGMA = 500.0

#: Default station-count range of the Monte Carlo protocol (paper: {20, 50}).
DEFAULT_STATIONS = (20, 50)

RunFunction = Callable[[RunSpec], dict[str, Any]]


# -- shared set-up ---------------------------------------------------------------------------------
def experiment_params(
    scenario: Any = None,
    *,
    global_method: str | None = None,
    local_method: str | None = None,
    sigma: float = DEFAULT_SIGMA,
    exact_reference: bool = False,
    options: dict[str, Any] | Any | None = None,
) -> dict[str, Any]:
    """The JSON-serialisable parameters every run gets (and the experiment's identity).

    Parameters
    ----------
    scenario : Scenario, optional
        Base scenario; default :func:`uuvplan.scenario.default_scenario`.
    global_method, local_method : str, optional
        Planner overrides (default: the scenario's ``[planner]`` table).
    sigma : float
        Standard deviation of the network transformation [m].
    exact_reference : bool
        Record the exact solver's optimality gap of the global plans.
    options : dict or MissionOptions, optional
        Further :class:`~uuvplan.mission.MissionOptions` overrides, or complete options
        (e.g. from the CLI's shared planner options).
    """
    from uuvplan.scenario import default_scenario

    if not (isinstance(sigma, int | float) and math.isfinite(sigma) and sigma >= 0):
        raise ExperimentError(f"--sigma {sigma}: must be a finite distance >= 0 m")
    scenario = default_scenario() if scenario is None else scenario
    if options is not None and not isinstance(options, dict):
        options = options.to_dict()
    overrides: dict[str, Any] = dict(options or {})
    if global_method is not None:
        overrides["global_method"] = global_method
    if local_method is not None:
        overrides["local_method"] = local_method
    if exact_reference:
        overrides["exact_reference"] = True
    _mission_options(scenario, overrides)  # validate here, not in 100 workers
    return {"scenario": scenario.to_dict(), "options": overrides, "sigma": float(sigma)}


def _mission_options(scenario: Any, overrides: dict[str, Any]) -> Any:
    from uuvplan.mission import options_from_scenario

    try:
        return options_from_scenario(scenario, **overrides)
    except TypeError as exc:  # an unknown option name
        raise ExperimentError(f"mission options: {exc}") from None


def _setup(params: dict[str, Any]) -> tuple[Any, Any, float]:
    from uuvplan.scenario import Scenario

    scenario = Scenario.from_dict(params["scenario"])
    return scenario, _mission_options(scenario, dict(params.get("options", {}))), params["sigma"]


def _perturbed(scenario: Any, rng: np.random.Generator, sigma: float) -> Any:
    from uuvplan.scenario import perturb_network

    return perturb_network(scenario, rng, sigma) if sigma > 0 else scenario


def with_station_count(scenario: Any, n_stations: int) -> Any:
    """``scenario`` with a random network of ``n_stations`` (goal kept last if it was last)."""
    net = scenario.network
    if net.stations:
        raise ExperimentError(
            "montecarlo: the scenario lists explicit network.stations; the station count can "
            "only vary for a random network (set network.stations = [])"
        )
    changes: dict[str, Any] = {"n_stations": int(n_stations)}
    if net.goal == net.n_stations:
        changes["goal"] = int(n_stations)
    elif net.goal > n_stations or net.start > n_stations:
        raise ExperimentError(
            f"montecarlo: start/goal stations {net.start}/{net.goal} do not exist with "
            f"{n_stations} stations; use a smaller --stations range start"
        )
    return scenario.replace(network=changes)


# -- per-run records -------------------------------------------------------------------------------
def _final_cost(result: Any) -> float | None:
    cost = getattr(result, "final_cost", None)
    if cost is None and result.global_plans:
        cost = result.global_plans[-1].cost
    return None if cost is None else float(cost)


def left_record(result: Any) -> dict[str, Any]:
    """The record keys of what a mission left: ``unused_battery``, ``stations_left``
    (1-based station numbers as strings), ``hollow`` and ``left_summary``."""
    return {
        "unused_battery": float(result.unused_battery_fraction),
        "stations_left": {str(i + 1): str(r) for i, r in sorted(result.stations_left().items())},
        "hollow": bool(result.hollow),
        "left_summary": str(result.left_summary()),
    }


def trial_record(index: int, result: Any) -> dict[str, Any]:
    """The Table II record of one mission (see the module docstring)."""
    return {
        "run": index,
        "success": bool(result.success),
        "reached_goal": bool(result.reached_goal),
        "global_replans": int(result.n_global_replans),
        "global_path_time": float(result.mission_time),
        "residual_time": float(result.residual_time),
        "total_value": float(result.total_value),
        "visited_stations": len(result.visits),
        "total_cost": _final_cost(result),
        "cpu_time": float(result.planning_cpu_time),
        "wall_time": float(result.wall_time),
        "local_refinements": int(result.n_local_refinements),
        "collisions": len(result.collisions),
        "limit_violations": len(getattr(result, "violations", [])),
        "n_stations": len(result.stations.get("values", [])) if result.stations else None,
        "route": [int(s) + 1 for s in result.visited_stations],  # 1-based, as the paper
        "message": str(result.message),
        "verdict": str(result.verdict),
        **left_record(result),
    }


def local_cost_ratio(result: Any, speed: float) -> float | None:
    """Mean final local cost per executed leg over its still-water straight time (see above).

    Parameters
    ----------
    result : MissionResult
        The mission trace.
    speed : float
        Vehicle through-water speed ``V`` [m/s].
    """
    last: dict[int, Any] = {}
    for plan in result.local_plans:  # in time order: the last one of a leg is what flew
        last[plan.leg] = plan
    ratios = []
    executed = {leg.index for leg in result.legs}
    for leg, plan in last.items():
        if executed and leg not in executed:
            continue
        if len(plan.points) < 2:
            continue
        d = float(np.linalg.norm(np.subtract(plan.points[-1], plan.points[0])))
        if d <= 0.0:
            continue
        cost = plan.history[-1] if plan.history else plan.time
        if cost is None or not math.isfinite(float(cost)):
            continue
        ratios.append(float(cost) / (d / speed))
    return float(np.mean(ratios)) if ratios else None


def montecarlo_record(index: int, result: Any, n_stations: int, speed: float) -> dict[str, Any]:
    """The Fig. 12 record of one mission (see the module docstring)."""
    first = result.global_plans[0] if result.global_plans else None
    return {
        "run": index,
        "n_stations": int(n_stations),
        "success": bool(result.success),
        "reached_goal": bool(result.reached_goal),
        "local_cost": local_cost_ratio(result, speed),
        "global_cost": None if first is None else float(first.cost),
        "mission_cost": _final_cost(result),
        "total_value": float(result.total_value),
        "visited_stations": len(result.visits),
        "residual_time": float(result.residual_time),
        "global_replans": int(result.n_global_replans),
        "local_refinements": int(result.n_local_refinements),
        "collisions": len(result.collisions),
        "limit_violations": len(getattr(result, "violations", [])),
        "exact_gap": None if first is None or first.exact_gap is None else float(first.exact_gap),
        "cpu_time": float(result.planning_cpu_time),
        "wall_time": float(result.wall_time),
        "message": str(result.message),
        "verdict": str(result.verdict),
        **left_record(result),
    }


# -- run functions (top level: picklable by reference) ----------------------------------------------
@dataclass
class Flight:
    """One run flown again in this process: the mission (its world and vehicle), its trace
    and the record the protocol stores for it."""

    mission: Any
    result: Any
    record: dict[str, Any]


def fly_trial(spec: RunSpec) -> Flight:
    """One Table II trial: transform the network, fly the mission, make its record."""
    from uuvplan.mission import Mission

    scenario, options, sigma = _setup(spec.params)
    net_seed, mission_seed = spec.child_seeds(2)
    scenario = _perturbed(scenario, np.random.default_rng(net_seed), sigma)
    mission = Mission(scenario, mission_seed, options=options)  # what run_mission does
    result = mission.run()
    return Flight(mission, result, trial_record(spec.index, result))


def montecarlo_mission(spec: RunSpec) -> tuple[Any, Any, int]:
    """The mission of one Monte Carlo run, not yet flown: ``(mission, scenario, n_stations)``
    (the station count drawn and the network transformed on the run's own stream)."""
    from uuvplan.mission import Mission

    scenario, options, sigma = _setup(spec.params)
    lo, hi = spec.params["stations"]
    net_seed, mission_seed = spec.child_seeds(2)
    rng = np.random.default_rng(net_seed)
    n_stations = int(rng.integers(lo, hi + 1))
    scenario = _perturbed(with_station_count(scenario, n_stations), rng, sigma)
    return Mission(scenario, mission_seed, options=options), scenario, n_stations


def fly_montecarlo(spec: RunSpec) -> Flight:
    """One Monte Carlo run: draw the station count, transform the network, fly, record."""
    mission, scenario, n_stations = montecarlo_mission(spec)
    result = mission.run()
    record = montecarlo_record(spec.index, result, n_stations, float(scenario.vehicle.speed))
    return Flight(mission, result, record)


def trial_run(spec: RunSpec) -> dict[str, Any]:
    """One Table II trial's record (:func:`fly_trial`)."""
    return fly_trial(spec).record


def montecarlo_run(spec: RunSpec) -> dict[str, Any]:
    """One Monte Carlo run's record (:func:`fly_montecarlo`)."""
    return fly_montecarlo(spec).record


#: How each protocol flies one run again (for ``--only``).
FLIGHTS: dict[str, Callable[[RunSpec], Flight]] = {"trials": fly_trial, "montecarlo": fly_montecarlo}


@dataclass
class Replay:
    """What :func:`replay_run` found: the flight, the stored record (None: none, or not
    ``ok``) and the keys whose values differ from it (empty: bit-identical)."""

    index: int
    flight: Flight
    stored: dict[str, Any] | None
    differences: list[str]
    compared: int

    @property
    def identical(self) -> bool:
        """True when a stored record exists and every computed value equals it."""
        return self.stored is not None and not self.differences


def replay_run(
    name: str, index: int, seed: int, params: dict[str, Any], out: str | Path | None = None
) -> Replay:
    """Fly run ``index`` (0-based) of experiment ``name`` again, on its own stream.

    The run's spec is the one the experiment gave it (child ``index`` of
    ``SeedSequence(seed)``), so the mission is the recorded one; with ``out`` its record
    in ``runs.jsonl`` (read by the strict reader) is compared value by value, measured
    times (``cpu_time``, ``wall_time``) left out.

    Raises
    ------
    ExperimentError
        An unknown protocol, or an ``out`` that holds a different experiment.
    """
    from uuvplan.experiments.records import computed, jsonable
    from uuvplan.experiments.results import RESULT_CHECKS
    from uuvplan.experiments.specs import run_spec
    from uuvplan.experiments.store import RunStore

    if name not in FLIGHTS:
        raise ExperimentError(f"--only: no protocol {name!r} (trials, montecarlo)")
    stored = None
    if out is not None:
        store = RunStore(out)
        if store.check_identity({"name": name, "seed": seed, "params": params}):
            rec = store.load(spawn_prefix=[], result_check=RESULT_CHECKS[name], params=params).get(index)
            stored = rec.result if rec is not None and rec.ok else None
    flight = FLIGHTS[name](run_spec(index, seed, params))
    new = computed(json.loads(json.dumps(jsonable(flight.record))))
    old = computed(stored) if stored is not None else {}
    differences = [k for k in sorted(set(new) | set(old)) if new.get(k) != old.get(k)] if stored else []
    return Replay(index, flight, stored, differences, len(new))


# -- protocols -----------------------------------------------------------------------------------
@dataclass
class TrialsOutcome:
    """What :func:`run_trials` returns: the runs, Table II and the files written."""

    experiment: ExperimentResult
    table: Table2
    files: list[Path]


@dataclass
class MonteCarloOutcome:
    """What :func:`run_montecarlo` returns: the runs, the summary and the files written."""

    experiment: ExperimentResult
    summary: MonteCarloSummary
    files: list[Path]


def parse_station_range(text: str | tuple[int, int]) -> tuple[int, int]:
    """``"20-50"`` (or ``"30"``, or a tuple) -> ``(20, 50)``; ExperimentError if malformed."""
    if isinstance(text, tuple):
        lo, hi = text
    else:
        parts = str(text).strip().split("-")
        try:
            if len(parts) == 1:
                lo = hi = int(parts[0])
            elif len(parts) == 2:
                lo, hi = int(parts[0]), int(parts[1])
            else:
                raise ValueError
        except ValueError:
            raise ExperimentError(
                f"--stations {text!r}: give a range LO-HI of station counts, e.g. 20-50"
            ) from None
    if lo < 2 or hi < lo:
        raise ExperimentError(
            f"--stations {lo}-{hi}: need 2 <= LO <= HI (a start and a goal), e.g. 20-50"
        )
    return int(lo), int(hi)


def run_trials(
    n: int = 30,
    seed: int = 1,
    *,
    params: dict[str, Any] | None = None,
    out: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    stop_after: int | None = None,
    run_fn: RunFunction = trial_run,
    timeout: float | None = None,
) -> TrialsOutcome:
    """The Table II protocol: ``n`` trials, Table II written to ``out`` (when given).

    ``params`` comes from :func:`experiment_params` (default: the default scenario and
    planners).  ``run_fn`` replaces the mission (tests).  ``timeout`` is the wall-clock
    budget of one run [s] (a run past it is recorded with status ``timeout``).  Resumes
    from ``out``; see :func:`~uuvplan.experiments.runner.run_experiment` for the other
    arguments.
    """
    params = experiment_params() if params is None else params
    exp = run_experiment(
        run_fn, n, seed, params, name="trials", out=out, workers=workers,
        scheduler=scheduler, progress=progress, stop_after=stop_after, timeout=timeout,
    )  # fmt: skip
    table = table2(exp.results, n_runs=n)
    files = write_table2(table, out) if out is not None else []
    return TrialsOutcome(exp, table, files)


def run_montecarlo(
    n: int = 100,
    seed: int = 1,
    *,
    stations: tuple[int, int] | str = DEFAULT_STATIONS,
    params: dict[str, Any] | None = None,
    out: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    stop_after: int | None = None,
    run_fn: RunFunction = montecarlo_run,
    timeout: float | None = None,
) -> MonteCarloOutcome:
    """The Fig. 12 protocol: ``n`` runs with station counts uniform in ``stations``.

    Writes ``montecarlo.csv``, ``montecarlo.md`` and ``fig12_costs.png`` to ``out`` (when
    given).  Other arguments as :func:`run_trials`.
    """
    lo, hi = parse_station_range(stations)
    params = dict(experiment_params() if params is None else params)
    if run_fn is montecarlo_run:
        from uuvplan.errors import ScenarioError
        from uuvplan.scenario import Scenario

        base = Scenario.from_dict(params["scenario"])
        for count in (lo, hi):  # fail fast, here, not once per run in the workers
            try:
                with_station_count(base, count)
            except ScenarioError as exc:
                raise ExperimentError(f"--stations {lo}-{hi}: {exc}") from None
    params["stations"] = [lo, hi]
    exp = run_experiment(
        run_fn, n, seed, params, name="montecarlo", out=out, workers=workers,
        scheduler=scheduler, progress=progress, stop_after=stop_after, timeout=timeout,
    )  # fmt: skip
    summary = montecarlo_summary(exp.results, n_runs=n)
    files = write_montecarlo(summary, out) if out is not None else []
    return MonteCarloOutcome(exp, summary, files)


__all__ = [
    "DEFAULT_SIGMA",
    "DEFAULT_STATIONS",
    "FLIGHTS",
    "Flight",
    "MonteCarloOutcome",
    "Replay",
    "TrialsOutcome",
    "experiment_params",
    "fly_montecarlo",
    "fly_trial",
    "left_record",
    "local_cost_ratio",
    "montecarlo_record",
    "montecarlo_run",
    "parse_station_range",
    "replay_run",
    "run_montecarlo",
    "run_trials",
    "trial_record",
    "trial_run",
    "with_station_count",
]

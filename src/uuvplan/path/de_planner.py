"""Local planner ``de``: B-spline control points optimised by Differential Evolution (Fig. 6).

The decision vector holds the ``m`` interior control points in leg
coordinates (:class:`~uuvplan.path.bspline.LegSpline`).  Their box (eq. 13)
is a corridor around the leg.  The cost is eq. (15)
(:class:`~uuvplan.path.cost.PathCost`), evaluated for the whole population
at once.  The optimiser is the shared engine
:func:`uuvplan.optim.de.minimize` with the paper's donor strategy (eq. 17-19).

Initial population:

* a coarse current-aware lattice route (``lattice_seed``, see
  :class:`DEPathParams`), fitted by the spline, with jittered copies;
* the straight leg, plus a few smooth "bulges" to either side (sine-shaped
  cross offsets of 10-30 % of the leg), so both sides of a vortex are
  represented from generation 0;
* when the straight leg touches land, the water route around it
  (:meth:`LandMask.water_path`) and the coarse lattice route, both fitted by the spline, with jittered
  copies.  The corridor widens to contain the routes with a margin (the
  bounds adapt to the detour);
* a warm start (a previous :class:`PathResult` or a population of decision
  vectors): its path from the point nearest the new start, fitted, plus
  jittered copies;
* the rest uniform in the box.

After DE the best individual is polished (:func:`polish`, a small
evolution strategy); with land in the way the detour guides are polished too
and the best is kept.  If the result has a hard violation (land, obstacle,
a segment that cannot be held, a kinematic excess above ``MARGINAL``), a
second run is seeded from a coarse lattice route (``graph_fallback``), but
only when that route is itself free of kinematic, holding and land
violations: where the current beats the sway limit all along the leg, or
the goal is inside a predicted obstacle disc at the arrival time, no
feasible path exists and a second run would only double the cost.  When
the spline still collides and the lattice route does not, the lattice
route is returned.

Sampling: the optimisation samples the spline every
``min(50 m, D / 60, smallest obstacle radius)``, and after an entry its start
every 10 m over three lead lengths, the spacing then growing by 5 % of the arc
(:func:`~uuvplan.path.bspline.sample_parameters`).  The cost's land and
obstacle tests are conservative at any spacing (:mod:`uuvplan.path.cost`),
so no land cell or obstacle can be jumped over.  The final path is resampled at <= 10 m and evaluated
strictly (:func:`~uuvplan.path.evaluate.evaluate_path`).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.env.obstacles import NO_OBSTACLES, StaticCircles
from uuvplan.optim.de import DEParams, minimize

from .bspline import LegSpline, lead_length, sample_count
from .cost import CostWeights, PathCost
from .evaluate import evaluate_path, resample
from .problem import LegProblem
from .result import PathResult

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

#: Paper-faithful engine settings: the eq. 17-19 donor strategy, ~200 generations.
PAPER_DE = DEParams(pop_size=30, scale=0.7, crossover=0.9, strategy="paper", max_generations=200,
                    stall_generations=30, tol=1e-3)


@dataclass(frozen=True)
class DEPathParams:
    """Settings of the ``de`` local planner.

    Parameters
    ----------
    de : DEParams
        Engine settings (default :data:`PAPER_DE`).
    n_ctrl : int
        Interior control points ``m``.
    sample_spacing : float or None
        Optimisation sample spacing [m]; None: see module docs.
    half_width : float or None
        Corridor half width across the leg [m]; None: ``0.6 D``.
    along_margin : float or None
        Extra along-track freedom of each control point [m]; None: ``0.1 D``.
    weights : CostWeights
        Eq. (15) penalty weights.
    final_spacing : float
        Resampling of the returned path [m].
    rel_tol : float or None
        Stall tolerance relative to the still-water time ``D / V``: a generation
        that improves the best cost by less than ``rel_tol D / V`` seconds counts
        as stalled (replaces ``de.tol``); None keeps ``de.tol``.
    window, window_tol, window_tol_infeasible : int or None, float, float
        Also stop DE once the best cost improved by less than
        ``window_tol * D / V`` seconds over the last ``window`` generations,
        or by less than ``window_tol_infeasible * D / V`` while the best path
        is still infeasible (None: off).
    straight_seed : bool
        Seed the population with the straight leg and smooth bulges of it
        (module docs).  Off, DE starts from guides and uniform samples only:
        benchmarks use that where the straight line is the known optimum, so
        that DE must find it rather than be handed it.
    polish : bool
        Refine the best individual locally after DE (:func:`polish`).  It also
        repairs a small kinematic excess (``MARGINAL``), so the second DE run
        of ``graph_fallback`` is kept for hard violations (land, obstacles,
        segments that cannot be held, large kinematic excess).
    graph_fallback : bool
        When DE ends with a hard violation, and the coarse lattice route
        below is itself free of kinematic, holding and land violations (so a
        feasible path exists), re-seed a second DE run from that coarse
        lattice route (:func:`uuvplan.path.graph_planner.graph_path` at
        ``D / 25`` spacing, 16-connected).  When the result still collides or
        breaks a limit and that lattice route is collision-free where the
        result is not (or feasible where it is not), the lattice route itself
        is returned.
    lattice_seed : bool
        Seed the population with that coarse lattice route from the start (the
        current frozen at ``t0``; obstacles left to DE when they move).  This
        picks the right side of a vortex or an island, a discrete choice DE
        makes poorly.  Off by default: it costs 30-200 ms of CPU per leg and did not
        change the benchmark median.
    arrive_by : float or None
        Mission time [s]: also stop DE as soon as its best path, sampled as it
        would be returned, is feasible and reaches the goal by then.  For a
        question that needs no faster path (the mission's way-home estimate:
        a plan at or under the estimate changes nothing); that path is
        returned as the stop judged it, without the polish.  None (default):
        the stop rules above alone.
    """

    de: DEParams = PAPER_DE
    n_ctrl: int = 6
    sample_spacing: float | None = None
    half_width: float | None = None
    along_margin: float | None = None
    weights: CostWeights = field(default_factory=CostWeights)
    final_spacing: float = 10.0
    rel_tol: float | None = 2e-5
    graph_fallback: bool = True
    lattice_seed: bool = False
    straight_seed: bool = True
    polish: bool = True
    window: int | None = 25
    window_tol: float = 5e-4
    window_tol_infeasible: float = 5e-4
    arrive_by: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "de": self.de.to_dict(),
            "n_ctrl": self.n_ctrl,
            "sample_spacing": self.sample_spacing,
            "half_width": self.half_width,
            "along_margin": self.along_margin,
            "final_spacing": self.final_spacing,
            "rel_tol": self.rel_tol,
            "graph_fallback": self.graph_fallback,
            "lattice_seed": self.lattice_seed,
            "straight_seed": self.straight_seed,
            "polish": self.polish,
            "window": self.window,
            "window_tol": self.window_tol,
            "window_tol_infeasible": self.window_tol_infeasible,
            "arrive_by": self.arrive_by,
        }


#: Largest kinematic violation (time-averaged excess, m/s or rad/s) a polish is trusted to repair.
MARGINAL = {"surge": 0.05, "sway": 0.05, "yaw_rate": 0.02}


def _violation_kind(cost: PathCost, x: FloatArray) -> str:
    """``"none"``, ``"marginal"`` (small kinematic excess only) or ``"hard"`` for decision vector ``x``."""
    ev = cost.evaluate(np.asarray(x)[None, :])
    pen = {k: float(v[0]) for k, v in ev.penalties.items()}
    if all(v <= 0.0 for v in pen.values()):
        return "none"
    if all(pen.get(k, 0.0) <= 0.0 for k in ("infeasible", "land", "obstacle")) and all(
        pen.get(k, 0.0) <= lim for k, lim in MARGINAL.items()
    ):
        return "marginal"
    return "hard"


def _end_covered(problem: LegProblem, cost: PathCost, x: FloatArray) -> str:
    """``"start"`` or ``"goal"`` when that end lies inside an obstacle when the best path is there, else ``""``.

    A predicted obstacle's uncertainty disc grows with time and may swallow the
    target station; no path can then be collision-free and a second DE run is
    pointless.
    """
    obs = problem.obstacles
    if obs.count == 0:
        return ""
    if float(obs.clearance(problem.t0, problem.start[0], problem.start[1])) < 0.0:
        return "start"
    ev = cost.evaluate(np.asarray(x)[None, :])
    if float(ev.penalties["obstacle"][0]) <= 0.0:
        return ""
    t_end = float(ev.motion.times[0, -1])
    return "goal" if float(obs.clearance(t_end, problem.goal[0], problem.goal[1])) < 0.0 else ""


class _WindowStop:
    """DE callback: stop once the best cost improved by too little over ``window`` generations.

    The engine's stall test counts generations without a per-generation gain;
    a slow creep of small gains never trips it, although the total over many
    generations is negligible.  "Too little" is ``window_tol * T_ref``, or
    ``window_tol_infeasible * T_ref`` while the best path still breaks a
    constraint (then DE only trims the excess of a path that is infeasible
    anyway, typically a current stronger than the sway limit).

    With ``arrives`` (given exactly when ``params.arrive_by`` is set), also stop once ``arrives(x)``
    returns the best point's path, as it would be returned, feasible and at the goal by then
    (``None``: not yet; asked only for a new best whose cost, its time when feasible, is within
    2 % of that).  That path is kept in :attr:`arrived`: the run's answer.

    Attributes
    ----------
    arrived : PathResult or None
        The path ``arrives`` returned when it stopped the run, else None.
    """

    def __init__(self, params: DEPathParams, cost: PathCost, arrives: Callable[[FloatArray], Any] | None) -> None:
        self.arrived: PathResult | None = None
        self._cost = cost
        self._arrives = arrives
        self._slack = None if arrives is None else 1.02 * (float(params.arrive_by) - cost.problem.t0)  # type: ignore[arg-type]
        self._window = int(params.window) if params.window is not None else None
        self._eps = float(params.window_tol) * cost.t_ref
        self._eps_bad = float(params.window_tol_infeasible) * cost.t_ref
        self._asked = math.inf  # the best cost last asked about

    @property
    def needed(self) -> bool:
        """Whether the callback can ever stop a run (a window or an arrival time is set)."""
        return self._window is not None or self._slack is not None

    def __call__(self, state: Any) -> bool:
        h = state.history
        best = float(h[-1])
        if self._slack is not None and best <= self._slack and best < self._asked:
            assert self._arrives is not None
            self._asked = best
            self.arrived = self._arrives(state.x)
            if self.arrived is not None:
                return True
        w = self._window
        if w is None or len(h) <= w:
            return False
        gain = float(h[-1 - w] - h[-1])
        if gain < self._eps:
            return True
        return gain < self._eps_bad and bool(self._cost.evaluate(state.x[None, :]).violated[0])


def _window_stop(params: DEPathParams, cost: PathCost,
                 arrives: Callable[[FloatArray], Any] | None = None) -> _WindowStop | None:
    """The :class:`_WindowStop` of ``params``, or None where it could never stop a run."""
    stop = _WindowStop(params, cost, arrives)
    return stop if stop.needed else None


#: Perturbations per polish iteration.  15 instead of 30 saved about a tenth of a Monte Carlo
#: run and kept the missions' statistics, but it repairs a small limit excess less often:
#: Monte Carlo run 17's left station was flyable in 3 of 8 seeds with 15 (6 with 15 here and
#: 30 on the final samples), 7 of 8 with 30 (issue 26; tests/path/test_fine_polish.py).
POLISH_BATCH = 30


def polish(
    cost: PathCost,
    x: FloatArray,
    fx: float,
    lower: FloatArray,
    upper: FloatArray,
    rng: np.random.Generator,
    batch: int = POLISH_BATCH,
    max_iter: int = 30,
    step: float = 0.02,
) -> tuple[FloatArray, float, int]:
    """Local refinement of the best individual by a (1 + lambda) evolution strategy.

    Each iteration evaluates ``batch`` Gaussian perturbations of ``x`` (one
    vectorised cost call; :data:`POLISH_BATCH`).  The step (initially ``step * D`` metres) grows by
    1.5 on success and shrinks by 0.6 on failure; the search stops below 0.5 m
    or after ``max_iter`` iterations.  Because a feasible path is cheaper than
    every infeasible one by ``T_ref`` (cost flag), this repairs a small
    kinematic excess without a second DE run, and fine-tunes a feasible
    path.  Returns ``(x, cost, evaluations)``.
    """
    sigma = step * max(cost.spline.leg_length, 1.0)
    n_eval = 0
    for _ in range(max_iter):
        if sigma < 0.5:
            break
        cand = x + sigma * rng.standard_normal((batch, x.size))
        cand = np.clip(cand, lower, upper)
        c = np.asarray(cost(cand), dtype=float)
        n_eval += batch
        k = int(np.argmin(c))
        if c[k] < fx:
            x, fx = cand[k], float(c[k])
            sigma *= 1.5
        else:
            sigma *= 0.6
    return x, fx, n_eval


def _coarse_route(problem: LegProblem, with_obstacles: bool = True) -> FloatArray | None:
    """A cheap current-aware seed: the ``graph`` planner on a coarse 16-connected lattice.

    The current is frozen at ``t0`` so the fast steady solver applies.  Moving
    obstacles are left to DE unless ``with_obstacles``.  Returns None when
    there is no route.
    """
    from uuvplan.errors import InfeasibleProblemError

    from .graph_planner import GraphParams, graph_path

    d = max(problem.distance, 1.0)
    steady_obstacles = problem.obstacles.count == 0 or isinstance(problem.obstacles, StaticCircles)
    seed_problem = replace(
        problem,
        current=problem.current.at_time(problem.t0),
        obstacles=problem.obstacles if (with_obstacles and steady_obstacles) else NO_OBSTACLES,
    )
    try:
        route = graph_path(seed_problem, GraphParams(spacing=max(d / 25.0, 25.0), radius=2, n_sub=2, smooth=False))
    except InfeasibleProblemError:
        return None
    return np.asarray(route.points)


def lead_point(problem: LegProblem, n_ctrl: int) -> FloatArray | None:
    """The spline's fixed lead control point along the entry direction, or None (from rest).

    A plan that starts while the vehicle is under way leaves the start tangent
    to the segment being flown (:mod:`uuvplan.path.bspline`).  The lead is
    halved (up to four times) while the run to it would touch land or leave
    the area.
    """
    if problem.entry is None:
        return None
    h = problem.entry.track_heading
    e = np.array([np.cos(h), np.sin(h), 0.0])
    length = lead_length(problem.distance, n_ctrl)
    xmin, ymin, xmax, ymax = problem.area()
    # Heading for the coast: a shorter lead, so the spline can turn away before the shore.
    for _ in range(4):
        lead = problem.start + length * e
        inside = xmin <= lead[0] <= xmax and ymin <= lead[1] <= ymax
        line = np.linspace(problem.start[:2], lead[:2], 8)
        if inside and (problem.land is None or not bool(problem.land.path_touches_land(line[:, 0], line[:, 1]))):
            return lead
        length *= 0.5
    return problem.start + length * e


def optimisation_spacing(problem: LegProblem, params: DEPathParams) -> float:
    """Sample spacing [m] of the optimisation (module docs)."""
    if params.sample_spacing is not None:
        return float(params.sample_spacing)
    h = min(50.0, max(problem.distance / 60.0, 5.0))
    if problem.obstacles.count:
        # The clearance test is conservative at any spacing, but a spacing near the obstacle
        # size would forbid passing close to it.
        _, _, r = problem.obstacles.circles(np.array([problem.t0]))
        h = min(h, max(float(np.min(r)), 5.0))
    return max(h, 1.0)


def _remaining(points: FloatArray, start: FloatArray) -> FloatArray:
    """The part of a polyline from its point nearest ``start``, beginning at ``start``."""
    d = np.linalg.norm(points[:, :2] - start[:2], axis=1)
    k = int(np.argmin(d))
    return np.vstack([start[None, :], points[k + 1 :]]) if k + 1 < len(points) else np.vstack([start, points[-1:]])


def _warm_vectors(spline: LegSpline, warm_start: Any, problem: LegProblem) -> FloatArray | None:
    if warm_start is None:
        return None
    if isinstance(warm_start, PathResult):
        pts = _remaining(np.asarray(warm_start.points, dtype=float), problem.start)
        pts[-1] = problem.goal  # a moved target: bend the end of the old path onto it
        return spline.fit(pts)[None, :]
    arr = np.atleast_2d(np.asarray(warm_start, dtype=float))
    if arr.shape[1] != spline.dim:
        return None
    return arr


def initial_population(
    problem: LegProblem,
    spline: LegSpline,
    lower: FloatArray,
    upper: FloatArray,
    pop_size: int,
    rng: np.random.Generator,
    warm: FloatArray | None,
    detour: FloatArray | None,
    straight: bool = True,
) -> FloatArray:
    """Seed individuals (see module docs); the engine fills the rest uniformly."""
    d = max(spline.leg_length, 1.0)
    m = spline.n_ctrl
    base = spline.straight()
    seeds = []
    if straight:
        seeds.append(base)
        shape = np.sin(np.pi * np.arange(1, m + 1) / (m + 1))
        for amp in (0.1, -0.1, 0.25, -0.25):
            x = base.copy()
            x[1::2] = amp * d * shape
            seeds.append(x)
    guides = [g for g in (detour, warm) if g is not None]
    for g in guides:
        for row in np.atleast_2d(g):
            seeds.append(row)
            for _ in range(max(1, pop_size // (4 * len(guides)))):
                seeds.append(row + rng.normal(0.0, 0.03 * d, size=row.shape))
    if not seeds:
        return np.empty((0, lower.size))
    pop = np.clip(np.asarray(seeds), lower, upper)
    return pop[:pop_size]


def de_path(
    problem: LegProblem,
    rng: np.random.Generator,
    params: DEPathParams | None = None,
    warm_start: PathResult | ArrayLike | None = None,
) -> PathResult:
    """Plan a leg with the ``de`` planner (module docs).

    Parameters
    ----------
    problem : LegProblem
        The leg.
    rng : numpy.random.Generator
        Randomness of DE and of the seeding.
    params : DEPathParams, optional
        Planner settings.
    warm_start : PathResult or array (k, 2 m), optional
        A previous path (its remaining part from ``problem.start`` seeds
        the population) or decision vectors of a previous run.

    Returns
    -------
    PathResult
        ``control_points`` holds the ``m + 2`` control points; ``history``
        the best cost per generation.
    """
    t_start = time.perf_counter()
    params = params or DEPathParams()
    if _turn_to_goal(problem) > TURN_FIRST_ANGLE:
        turned = _turn_first(problem, rng, params, warm_start)
        if turned is not None and turned.feasible:
            return turned
        direct = _de_path(problem, rng, params, warm_start, t_start)
        if turned is None or _rank(direct) <= _rank(turned):
            return direct
        return turned
    direct = _de_path(problem, rng, params, warm_start, t_start)
    if direct.feasible or problem.entry is None:
        return direct
    # The goal is ahead but the way is not (a coast to go round the other way, a vortex to
    # pass on its far side): the plan folds back at its start, and that fold breaks the
    # yaw-rate limit.  Turn round on an arc towards where the plan heads, then plan from there.
    bearing = _departure_bearing(problem, direct.points)
    if bearing is None or _turn_from_entry(problem, bearing) <= TURN_FIRST_ANGLE:
        return direct
    turned = _turn_first(problem, rng, params, warm_start, bearing)
    if turned is not None and _rank(turned) < _rank(direct):
        turned.wall_time = time.perf_counter() - t_start
        return turned
    return direct


#: Entry turns towards the goal above this [rad] start with an arc (:func:`_turn_first`).
TURN_FIRST_ANGLE = np.radians(100.0)


def _turn_to_goal(problem: LegProblem) -> float:
    """How far [rad] the vehicle must turn from its entry direction to head for the goal (0 from rest)."""
    if problem.entry is None:
        return 0.0
    d = problem.goal[:2] - problem.start[:2]
    if float(np.hypot(*d)) < 1e-9:
        return 0.0
    return _turn_from_entry(problem, float(np.arctan2(d[1], d[0])))


def _turn_from_entry(problem: LegProblem, bearing: float) -> float:
    """The turn [rad] from the entry direction onto ``bearing`` [rad] (0 from rest)."""
    if problem.entry is None:
        return 0.0
    turn = bearing - problem.entry.track_heading
    return float(abs((turn + np.pi) % (2.0 * np.pi) - np.pi))


#: Where a plan's departure direction is read: this many turn radii along it.
DEPARTURE_RADII = 4.0


def _departure_bearing(problem: LegProblem, points: FloatArray) -> float | None:
    """The bearing [rad] from the start to the first point of ``points`` that lies
    :data:`DEPARTURE_RADII` turn radii away (beyond the fold of a plan that doubles back);
    ``None`` when the plan never gets that far from the start."""
    from .maneuvers import turn_round_radius

    reach = DEPARTURE_RADII * (turn_round_radius(problem.limits) or 25.0)
    d = np.asarray(points, dtype=float)[:, :2] - problem.start[:2]
    far = np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) >= reach)
    if far.size == 0:
        return None
    x, y = d[int(far[0])]
    return float(np.arctan2(y, x))


def _turn_first(
    problem: LegProblem, rng: np.random.Generator, params: DEPathParams, warm_start: Any,
    bearing: float | None = None,
) -> PathResult | None:
    """A plan that first turns round on an arc, then follows a spline from the arc's end.

    When the goal lies behind the vehicle, a spline from the start (which must
    leave tangent to the entry direction) has to fold back on itself, and DE
    rarely finds a fold within the yaw-rate limit.  An arc of radius
    ``2 (surge_max + 1 m/s) / yaw_rate_max`` (half the limit at the fastest
    likely ground speed) turns the vehicle towards the goal; the rest is an
    ordinary leg from there, posed with the arc's last segment as its entry.
    ``bearing`` [rad] is the direction to turn onto (default: the goal's).
    The arc turns the short way, else the long way (a coast on the short
    side), then both at half the radius.  The whole path is evaluated in the
    original problem.  None when no arc can be flown (each leaves the water or
    the area, or a track cannot be held).
    """
    from .kinematics import entry_of, segment_motion
    from .maneuvers import turn_round_radius, turn_then_run

    assert problem.entry is not None
    lim = problem.limits
    base_radius = turn_round_radius(lim) or 25.0
    if bearing is None:  # towards the goal; else where the direct plan heads (de_path)
        d = problem.goal[:2] - problem.start[:2]
        bearing = float(np.arctan2(d[1], d[0]))
    # The short way round, else the other way (a coast on that side); then both on a tighter arc
    # (at the yaw limit for a 1 m/s following current: near a shore the room is short).
    for radius, long_way in ((base_radius, False), (base_radius, True), (base_radius / 2, False),
                             (base_radius / 2, True)):
        arc = turn_then_run(problem.start, problem.entry.track_heading, bearing, 10.0, radius, step=5.0,
                            long_way=long_way)
        arc[:, 2] = problem.start[2]
        motion = segment_motion(arc, problem.t0, problem.speed, problem.current, problem.limits, tol=1e-3)
        if not bool(np.all(motion.feasible)) or np.linalg.norm(arc[-1, :2] - problem.goal[:2]) < 2.0 * radius:
            continue
        xmin, ymin, xmax, ymax = problem.area()
        if np.any((arc[:, 0] < xmin) | (arc[:, 0] > xmax) | (arc[:, 1] < ymin) | (arc[:, 1] > ymax)):
            continue
        if problem.land is not None and bool(problem.land.path_touches_land(arc[:, 0], arc[:, 1])):
            continue
        break
    else:
        return None
    entry = entry_of(arc, motion)
    rest = replace(problem, start=arc[-1], t0=float(motion.times[-1]), entry=entry)
    tail = _de_path(rest, rng, params, warm_start, time.perf_counter())
    pts = np.vstack([arc[:-1], tail.points])
    out = evaluate_path(problem, pts, method="de", history=tail.history, n_evaluations=tail.n_evaluations,
                        wall_time=tail.wall_time, control_points=tail.control_points,
                        message=f"turned on a {radius:.0f} m arc first; {tail.message}")
    out.population = getattr(tail, "population", None)  # type: ignore[attr-defined]
    return out


def guide_resolution(distance: float) -> float:
    """The water graph's resolution [m] for the water-route guide of a leg of ``distance`` [m]:
    about ``D / 60``, at least 50 m, rounded down to a step of ``50 * 2^(k/2)`` m.

    The mask keeps its water graphs per resolution (a graph of a 10 km area takes tens of
    milliseconds to build): a resolution of its own per leg built a new graph for nearly every
    leg that met land, the few steps of the ladder are built once per mission.
    """
    fine = max(GUIDE_MIN_RESOLUTION, float(distance) / 60.0)
    k = math.floor(2.0 * math.log2(fine / GUIDE_MIN_RESOLUTION) + 1e-9)
    return GUIDE_MIN_RESOLUTION * 2.0 ** (k / 2.0)


#: The finest water graph [m] a water-route guide is searched on.
GUIDE_MIN_RESOLUTION = 50.0


def _de_path(
    problem: LegProblem,
    rng: np.random.Generator,
    params: DEPathParams,
    warm_start: PathResult | ArrayLike | None,
    t_start: float,
) -> PathResult:
    """:func:`de_path` without the turn-first arc."""
    d = max(problem.distance, 1.0)
    spacing = optimisation_spacing(problem, params)
    n_samples = sample_count(1.4 * d, spacing)
    lead = lead_point(problem, params.n_ctrl)
    # The turn away from the entry direction is judged on samples as fine as the returned path's.
    spline = LegSpline(problem.start, problem.goal, params.n_ctrl, n_samples, lead=lead,
                       dense_spacing=params.final_spacing)
    half = params.half_width if params.half_width is not None else 0.6 * d
    along = params.along_margin if params.along_margin is not None else 0.1 * d
    lower, upper = spline.corridor(half, along)
    notes = []
    detour = None
    if problem.land is not None:
        line = np.stack([problem.start, problem.goal])
        if problem.land.path_touches_land(line[:, 0], line[:, 1]):
            try:
                route = problem.land.water_path(problem.start[:2], problem.goal[:2],
                                                resolution=guide_resolution(d))
            except Exception as exc:  # a seeding aid only; DE still runs without it
                log.info("no water route for seeding: %s", exc)
                route = None
            guides = []
            if route is not None and len(route) >= 2 and np.all(np.isfinite(route)):
                guides.append(spline.fit(np.asarray(route)))
            # The shortest water route may pass on the side with the adverse current: add the
            # current-aware coarse lattice route too (the side of the island is a discrete choice
            # DE is poor at).
            lattice = _coarse_route(problem)
            if lattice is not None:
                guides.append(spline.fit(lattice))
            if guides:
                detour = np.asarray(guides)
                # Adapt the corridor (eq. 13 bounds) so the detours and a margin fit inside.
                margin = 0.15 * d
                lower = np.minimum(lower, detour.min(axis=0) - margin)
                upper = np.maximum(upper, detour.max(axis=0) + margin)
                notes.append("corridor widened around land")
    if detour is None and params.lattice_seed:
        lattice = _coarse_route(problem)
        if lattice is not None:
            detour = spline.fit(lattice)[None, :]
            lower = np.minimum(lower, detour[0] - 0.1 * d)
            upper = np.maximum(upper, detour[0] + 0.1 * d)
    warm = _warm_vectors(spline, warm_start, problem)
    if warm is not None:
        lower = np.minimum(lower, warm.min(axis=0))
        upper = np.maximum(upper, warm.max(axis=0))
    cost = PathCost(problem, spline, params.weights)
    de_params = params.de
    if params.rel_tol is not None:
        de_params = replace(de_params, tol=params.rel_tol * cost.t_ref)
    init = initial_population(problem, spline, lower, upper, de_params.pop_size, rng, warm, detour,
                              params.straight_seed)
    stop = _window_stop(params, cost, None if params.arrive_by is None else partial(
        _arrives_by, problem, cost, lead, params, float(params.arrive_by)))
    res = minimize(cost, lower, upper, de_params, rng, init_population=init, callback=stop)
    n_eval = res.n_evaluations
    history = [float(v) for v in res.history]
    best_x, best_c = res.x, float(res.cost)
    arrived = stop.arrived if stop is not None else None
    if arrived is not None:
        # The run's question is answered (a feasible path at the goal by `arrive_by`, judged as
        # it is returned): no polish, no second sampling; a faster path would change nothing.
        notes.append(f"DE stop: arrives by {params.arrive_by:.0f} s after {res.n_generations} generations")
        arrived.method, arrived.history, arrived.n_evaluations = "de", history, n_eval
        arrived.control_points = spline.all_control_points(best_x)
        arrived.message = "; ".join(notes)
        arrived.wall_time = time.perf_counter() - t_start
        arrived.population = res.population  # type: ignore[attr-defined]
        return arrived
    lattice_path = None
    covered = _end_covered(problem, cost, best_x)
    if covered:
        notes.append(f"the {covered} lies inside an obstacle when the vehicle is there: no collision-free path")
    if _violation_kind(cost, best_x) == "hard" and params.graph_fallback and not covered:
        # DE found no feasible point (strong cross currents against the sway limit, a maze of
        # land): seed a second run from a coarse lattice route, with the corridor around it --
        # but only when that route shows a feasible path exists (obstacles aside, which the
        # coarse route may ignore).  Where the current beats the limits everywhere, neither
        # would be feasible and the second run would only double the cost.
        seed = _coarse_route(problem)
        promising = False
        if seed is not None:
            check = evaluate_path(problem, seed, method="check")
            lattice_path = (seed, check)
            promising = all(v <= 0.0 for k, v in check.penalties.items() if k != "obstacle")
        if seed is not None and promising:
            guide = spline.fit(seed)[None, :]
            margin = 0.1 * d
            lower = np.minimum(lower, guide[0] - margin)
            upper = np.maximum(upper, guide[0] + margin)
            init = initial_population(problem, spline, lower, upper, de_params.pop_size, rng, guide, detour,
                                      params.straight_seed)
            init = np.vstack([best_x[None, :], init])[: de_params.pop_size]
            res2 = minimize(cost, lower, upper, de_params, rng, init_population=init, callback=stop)
            n_eval += res2.n_evaluations
            history += [float(v) for v in res2.history]
            if res2.cost <= best_c:
                best_x, best_c = res2.x, float(res2.cost)
            res = res2
            notes.append("re-seeded from a coarse lattice route")
        elif seed is not None:
            notes.append("coarse lattice route not feasible either: no second DE run")
    if params.polish:
        # Local refinement of the best individual; it also repairs a small kinematic excess
        # (the sway limit in a strong cross current) without a second DE run.
        best_x, best_c, k_eval = polish(cost, best_x, best_c, lower, upper, rng)
        n_eval += k_eval
        if k_eval:
            notes.append(f"polished ({k_eval} evaluations)")
        if detour is not None:
            # Land in the way: the routes around it (water route, current-aware lattice route)
            # mark basins DE may have left early (a wider or narrower loop, the other side of
            # a vortex).  Polish each of them too and keep the best: a cheap multi-start.
            c_guides = np.asarray(cost(detour), dtype=float)
            n_eval += len(detour)
            won = False
            for g, cg in zip(detour, c_guides, strict=True):
                if np.linalg.norm(g - best_x) < 0.05 * d:
                    continue  # same basin as the DE result
                gx, gc, k_eval = polish(cost, np.clip(g, lower, upper), float(cg), lower, upper, rng)
                n_eval += k_eval
                if gc < best_c:
                    best_x, best_c, won = gx, gc, True
            if won:
                notes.append("a polished detour guide beat the DE result")
    fine, pts = _final_samples(problem, cost, lead, params, best_x)
    notes.append(f"DE stop: {res.stop_reason} after {res.n_generations} generations")
    out = evaluate_path(
        problem,
        pts,
        method="de",
        history=history,
        n_evaluations=n_eval,
        wall_time=time.perf_counter() - t_start,
        control_points=spline.all_control_points(best_x),
        message="; ".join(notes),
    )
    if params.polish and _marginal(out):
        # The optimisation samples the spline coarsely; the returned path, sampled at the final
        # spacing, can show a small yaw-rate or sway excess the coarse samples smoothed over (a
        # tight turn at the start or the end).  Polish once more on the final samples, where
        # the cost sees what the strict evaluation sees.
        fine_cost = PathCost(problem, fine, params.weights)
        fx = float(fine_cost(best_x[None, :])[0])
        fine_x, fine_c, k_eval = polish(fine_cost, best_x, fx, lower, upper, rng)
        n_eval += k_eval + 1
        if fine_c < fx:
            mended = evaluate_path(
                problem, fine.samples(fine_x), method="de", history=history, n_evaluations=n_eval,
                control_points=spline.all_control_points(fine_x),
                message="; ".join([*notes, f"polished on the final samples ({k_eval} evaluations)"]),
            )
            if _rank(mended) <= _rank(out) and (mended.feasible or not out.feasible):
                best_x, out = fine_x, mended
    if lattice_path is not None and _rank(lattice_path[1]) < _rank(out):  # ties keep the spline
        # The spline could not follow a winding detour (a coastline with several capes) but
        # the lattice route is cleaner: return that polyline, resampled at final_spacing.
        route = resample(np.asarray(lattice_path[0], dtype=float), params.final_spacing)
        out = evaluate_path(
            problem, route, method="de", history=history, n_evaluations=n_eval,
            message="; ".join([*notes, "returned the coarse lattice route (cleaner than the spline)"]),
        )
    out.wall_time = time.perf_counter() - t_start
    out.population = res.population  # type: ignore[attr-defined]
    return out


def _final_samples(problem: LegProblem, cost: PathCost, lead: FloatArray | None, params: DEPathParams,
                   x: FloatArray) -> tuple[LegSpline, FloatArray]:
    """The spline of the returned path (``x``'s length at ``final_spacing``) and its samples [m]."""
    fine = LegSpline(
        problem.start, problem.goal, params.n_ctrl,
        sample_count(float(cost.evaluate(x[None, :]).length[0]), params.final_spacing), lead=lead,
        dense_spacing=params.final_spacing,
    )
    return fine, fine.samples(x)


def _arrives_by(problem: LegProblem, cost: PathCost, lead: FloatArray | None, params: DEPathParams,
                t_arrive: float, x: FloatArray) -> PathResult | None:
    """``x``'s path, sampled as it would be returned and strictly evaluated, when it is feasible
    and reaches the goal by ``t_arrive`` [s]; else ``None``."""
    out = evaluate_path(problem, _final_samples(problem, cost, lead, params, x)[1], method="de")
    return out if bool(out.feasible) and problem.t0 + float(out.time) <= t_arrive else None


def _marginal(r: PathResult) -> bool:
    """Whether ``r`` breaks only a kinematic limit, and by little (:data:`MARGINAL`): no land,
    obstacle, unholdable segment or missing room to turn round at the end."""
    pen = r.penalties
    if r.feasible or not np.isfinite(r.time):
        return False
    if any(float(pen.get(k, 0.0)) > 0.0 for k in ("infeasible", "land", "obstacle", "exit")):
        return False
    return all(float(pen.get(k, 0.0)) <= lim for k, lim in MARGINAL.items())


def _rank(r: PathResult) -> tuple[bool, bool]:
    """Preference order of a fallback: collision-free first, then feasible."""
    collides = r.penalties.get("land", 0.0) > 0 or r.penalties.get("obstacle", 0.0) > 0 or not np.isfinite(r.time)
    return (bool(collides), not r.feasible)

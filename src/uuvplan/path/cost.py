"""Local path cost of paper eq. (15), for a whole DE population in one vectorised pass.

``C = T + T_ref * (w_flag * [any violation] + w_collision * [land or obstacle contact]
+ sum_i w_i P_i)``, where ``T`` is the
travel time of the motion model (:mod:`uuvplan.path.kinematics`), ``T_ref = D / V``
the still-water straight-line time.  The ``P_i`` are dimensionless or
physical violation measures:

``surge``, ``sway``
    Time-averaged excess over the limit [m/s]: ``int max(0, |v| - v_max) dt / T``.
``yaw_rate``
    Time-averaged excess of the turn rate over its limit [rad/s], at every
    vertex and at the junction with the segment being flown when the plan
    starts (``problem.entry``), all by :func:`~uuvplan.path.kinematics.turn_rate`.
``pitch``
    Only for a vehicle with a pitch limit (``limits.pitch_max``; the key is
    absent without one): time-averaged excess of the body pitch (the climb
    or dive angle, :mod:`uuvplan.path.kinematics`) over the limit [rad].
    The paths are judged with the depth profile the vehicle would fly
    (:func:`~uuvplan.path.kinematics.climb_limited`: linear in the horizontal
    arc, within the seabed limit), so the measure falls as the ground track
    gets long enough for the depth change.
``infeasible``
    Fraction of the path length on segments where the vehicle cannot hold the
    track (``|c_perp| >= V`` or ground speed <= 0).
``land``
    Fraction of the path length on segments that may touch land or leave the
    area.  The test is conservative at any sample spacing: a segment of length
    ``l`` whose end samples lie ``d0``, ``d1`` from land (distance transform of
    the mask, minus a cell diagonal) is clear when ``d0 + d1 > l``.  Segments
    with an end actually on land count twice.
``obstacle``
    The same test with the obstacle clearance at the time the vehicle passes
    each sample.  A moving obstacle counts where it *is* then, with its
    uncertainty radius.
``exit``
    Beyond the paper: with ``problem.exit_radius = R`` set (the mission sets
    it on legs to a station it will leave again), whether the vehicle arrives
    with room to turn round.  The two circles of radius ``R`` tangent to the
    last segment at the goal (one on each side) are where it can turn at
    half the yaw-rate limit; the measure is ``max(0, R - c) / R`` (0 to 1)
    with ``c`` the larger of the two centres' clearance from land (the same
    conservative distance as ``land``, and the area edge) and from the
    static obstacles (charted no-go zones at their largest radius).  0 when
    one circle lies in open water.  Without it a plan may arrive heading into
    a shore or a no-go zone 10 m away, from where no flyable departure exists.

The flag term makes every feasible path cheaper than every infeasible one of
similar length.  The collision flag ranks collisions above kinematic excess:
where the current beats the sway limit everywhere no path is feasible, and a
path that breaks the limit but touches nothing must still beat one that grazes
an obstacle to save some sway (the mission never flies a colliding plan).  The graded terms give DE a slope towards feasibility.
Eq. (15)'s binary collision term ``Sigma_{M,Theta}`` is the flag, and the
length fractions refine it.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.env.landmask import LandMask

from ._kernels import (
    LIMIT_TOL,
    clearance_kernel,
    exit_penalty_kernel,
    penalty_kernel,
    population_cost,
)
from .bspline import LegSpline
from .fastmotion import FastMotion, supports
from .kinematics import Motion, climb_limited, frame_of, segment_motion, turn_durations, turn_rates
from .problem import LegProblem
from .threads import chunks, map_chunks

FloatArray = NDArray[np.float64]

PENALTY_KEYS = ("surge", "sway", "yaw_rate", "infeasible", "land", "obstacle", "exit", "pitch")
#: The penalties of the compiled :func:`~uuvplan.path._kernels.penalty_kernel` (rows 2-7 of its output).
_KERNEL_KEYS = PENALTY_KEYS[:6]
#: A table of no obstacles for :func:`~uuvplan.path._kernels.population_cost` (never read).
_NO_TABLE = np.zeros((2, 1))



@dataclass(frozen=True)
class CostWeights:
    """Penalty weights ``epsilon_1..4`` of eq. (15) (per unit of each measure, times ``T_ref``)."""

    flag: float = 1.0
    collision: float = 10.0
    surge: float = 5.0
    sway: float = 5.0
    yaw_rate: float = 50.0
    infeasible: float = 20.0
    land: float = 20.0
    obstacle: float = 20.0
    exit: float = 20.0
    pitch: float = 20.0


@dataclass
class Evaluation:
    """Cost and its parts for a population (arrays of shape ``(pop,)``)."""

    cost: FloatArray
    time: FloatArray
    length: FloatArray
    penalties: dict[str, FloatArray]
    motion: Motion
    points: FloatArray

    @property
    def violated(self) -> NDArray[np.bool_]:
        """True where any penalty is positive."""
        total = np.zeros_like(self.cost, dtype=bool)
        for v in self.penalties.values():
            total |= v > 0
        return total


_LAND_DIST: weakref.WeakKeyDictionary[LandMask, FloatArray] = weakref.WeakKeyDictionary()


def land_distance(problem: LegProblem, x: FloatArray, y: FloatArray) -> FloatArray:
    """Lower bound [m] of the distance from ``(x, y)`` to land or to the area's edge.

    The Euclidean distance transform of the mask (cell centres, cached per
    mask) minus a cell diagonal, so the bound holds anywhere inside a cell.
    Negative on land and outside the area.
    """
    xmin, ymin, xmax, ymax = problem.area()
    edge = np.minimum(np.minimum(x - xmin, xmax - x), np.minimum(y - ymin, ymax - y))
    land = problem.land
    if land is None:
        return edge
    dist = land_distance_table(land)
    row, col, inside = land.cell_index(x, y)
    d = np.where(inside, dist[row, col], -1.0)
    return np.minimum(d, edge)


def land_distance_table(land: LandMask) -> FloatArray:
    """Per-cell lower bound [m] of the distance to land (cached per mask); -1 on land cells.

    The Euclidean distance transform of the water cells (cell centres) minus
    a cell diagonal, so the bound holds anywhere inside a cell.
    """
    dist = _LAND_DIST.get(land)
    if dist is None:
        cx, cy = land.cell_size
        dist = land.distance_to_land() - float(np.hypot(cx, cy))
        dist = np.ascontiguousarray(np.where(land.water, dist, -1.0), dtype=float)
        _LAND_DIST[land] = dist
    return dist


def _sagitta(points: FloatArray) -> FloatArray:
    """Per-segment bound [m] of how far the underlying smooth curve leaves the chord (x2 safety)."""
    if points.shape[-2] < 3:
        return np.zeros((*points.shape[:-2], points.shape[-2] - 1))
    d2 = points[..., :-2, :2] - 2.0 * points[..., 1:-1, :2] + points[..., 2:, :2]
    k = np.sqrt(np.einsum("...i,...i->...", d2, d2)) / 4.0
    k = np.concatenate([k[..., :1], k, k[..., -1:]], axis=-1)
    return np.maximum(k[..., :-1], k[..., 1:])


def obstacle_rate(problem: LegProblem, horizon: float, step: float = 10.0) -> float:
    """Bound [m/s] of how fast any obstacle's clearance can change in time over ``[t0, t0 + horizon]``.

    The largest centre speed plus radius growth on a ``step`` grid, times 1.5
    for safety (the obstacles move smoothly).  Zero for static obstacles.
    """
    obs = problem.obstacles
    if obs.count == 0:
        return 0.0
    t = problem.t0 + np.arange(0.0, max(horizon, step) + step, step)
    cx, cy, r = obs.circles(t)
    if cx.shape[0] < 2:
        return 0.0
    rate = np.hypot(np.diff(cx, axis=0), np.diff(cy, axis=0)) + np.abs(np.diff(r, axis=0))
    return 1.5 * float(np.max(rate)) / step


def path_penalties(
    problem: LegProblem, points: FloatArray, motion: Motion, tighten: float = 0.0, obstacle_rate: float = 0.0
) -> tuple[FloatArray, dict[str, FloatArray]]:
    """Travel time and eq. (15) violation measures of polylines ``points (..., n, 3)``.

    ``tighten`` shrinks the sway and yaw-rate limits by that fraction (the
    optimisation samples are coarser than the returned path, whose tangents
    differ slightly; the margin keeps the final path within the true limits).
    ``obstacle_rate`` [m/s] bounds how fast an obstacle's clearance changes
    in time (:func:`obstacle_rate`); it keeps the segment test conservative
    for moving and growing obstacles.
    """
    ds = motion.ds
    dt = motion.dt
    time = motion.times[..., -1] - motion.times[..., 0]
    length = ds.sum(axis=-1)
    safe_len = np.maximum(length, 1e-9)
    safe_t = np.maximum(time, 1e-9)
    pen: dict[str, FloatArray] = {}
    lim = problem.limits
    if lim is not None:
        ex = np.maximum(motion.surge - lim.surge_max - LIMIT_TOL, 0.0)
        pen["surge"] = (ex * dt).sum(axis=-1) / safe_t
        ex = np.maximum(np.abs(motion.sway) - (1.0 - tighten) * lim.sway_max - LIMIT_TOL, 0.0)
        pen["sway"] = (ex * dt).sum(axis=-1) / safe_t
        entry = problem.entry
        e_psi = None if entry is None else entry.heading
        e_dt = None if entry is None else entry.segment_time
        yr = turn_rates(motion.heading, dt, e_psi, 0.0 if e_dt is None else e_dt)
        tau = turn_durations(dt, e_dt)
        ex = np.maximum(np.abs(yr) - (1.0 - tighten) * lim.yaw_rate_max - LIMIT_TOL, 0.0)
        pen["yaw_rate"] = (ex * tau).sum(axis=-1) / safe_t
        if lim.pitch_max is not None:
            ex = np.maximum(np.abs(motion.pitch) - (1.0 - tighten) * lim.pitch_max - LIMIT_TOL, 0.0)
            pen["pitch"] = (ex * dt).sum(axis=-1) / safe_t
    else:
        pen["surge"] = pen["sway"] = pen["yaw_rate"] = np.zeros_like(time)
    pen["infeasible"] = np.where(motion.feasible, 0.0, ds).sum(axis=-1) / safe_len
    # Land and obstacles: a straight segment of length l between samples whose distances to
    # land are d0 and d1 cannot touch land when d0 + d1 > l (triangle inequality), so the test
    # is conservative and exact at any sample spacing: no land cell can be jumped over.
    # The returned path is the same spline sampled finer, which bulges out of each chord by
    # up to its sagitta (~|second difference| / 8); twice that is added to the test.
    px, py = points[..., 0], points[..., 1]
    sag = _sagitta(points)
    need = ds + 2.0 * sag
    dl = land_distance(problem, px, py)
    near = dl[..., :-1] + dl[..., 1:] <= need
    wet_ends = (dl[..., :-1] > 0) & (dl[..., 1:] > 0)
    # Segments with an end on land weigh double: a slope towards water for DE.
    pen["land"] = (np.where(near, ds, 0.0) + np.where(wet_ends, 0.0, ds)).sum(axis=-1) / safe_len
    if problem.obstacles.count:
        clear = problem.obstacles.clearance(motion.times, px, py)
        # Clearance is 1-Lipschitz in position and `obstacle_rate`-Lipschitz in time, so
        # between the samples it stays above (c0 + c1 - ds - rate * dt) / 2.
        hit = clear[..., :-1] + clear[..., 1:] <= need + obstacle_rate * dt
        inside = (clear[..., :-1] < 0) | (clear[..., 1:] < 0)
        pen["obstacle"] = (np.where(hit, ds, 0.0) + np.where(inside, ds, 0.0)).sum(axis=-1) / safe_len
    else:
        pen["obstacle"] = np.zeros_like(time)
    pen["exit"] = exit_penalty(problem, points)
    return time, pen


#: :func:`exit_binds` per problem (the cost asks at every evaluation).
_EXIT_BINDS: weakref.WeakKeyDictionary[LegProblem, bool] = weakref.WeakKeyDictionary()


def exit_binds(problem: LegProblem) -> bool:
    """Whether the ``exit`` penalty can be positive for some arrival direction.

    Every turning-circle centre lies ``R`` from the goal, so it is clear by
    at least the goal's clearance less ``R``: beyond ``2 R`` from land and
    the area edge the requirement always holds.
    """
    r = problem.exit_radius
    if not r:
        return False
    hit = _EXIT_BINDS.get(problem)
    if hit is None:
        g = problem.goal
        hit = _EXIT_BINDS[problem] = float(exit_clearance(problem, np.array([g[0]]), np.array([g[1]]))[0]) <= 2.0 * r
    return hit


def static_circles(obstacles: object) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Centres and largest radii [m] of the static obstacles in a field (unions searched;
    moving obstacles left out): the charted no-go zones a station's exit must clear."""
    from uuvplan.env.obstacles import ObstacleUnion, StaticCircles, UncertainStaticObstacles

    if isinstance(obstacles, ObstacleUnion):
        parts = [static_circles(f) for f in obstacles.fields]
        return tuple(np.concatenate([p[i] for p in parts]) if parts else np.zeros(0)  # type: ignore[return-value]
                     for i in range(3))
    if isinstance(obstacles, StaticCircles):
        return np.asarray(obstacles.x, float), np.asarray(obstacles.y, float), np.asarray(obstacles.radius, float)
    if isinstance(obstacles, UncertainStaticObstacles):
        return np.asarray(obstacles.x, float), np.asarray(obstacles.y, float), np.asarray(obstacles.max_radius, float)
    return np.zeros(0), np.zeros(0), np.zeros(0)


def exit_clearance(problem: LegProblem, x: FloatArray, y: FloatArray) -> FloatArray:
    """Lower bound [m] of the distance from ``(x, y)`` to land, the area's edge or a static
    obstacle (:func:`land_distance`, :func:`static_circles`)."""
    d = land_distance(problem, x, y)
    cx, cy, cr = static_circles(problem.obstacles)
    for ox, oy, rad in zip(cx, cy, cr, strict=True):  # a few charted zones
        d = np.minimum(d, np.hypot(x - ox, y - oy) - rad)
    return d


#: The exit kernel's tables per leg problem (the problems live as long as their leg's plans).
_EXIT_TABLES: weakref.WeakKeyDictionary[Any, tuple[Any, ...]] = weakref.WeakKeyDictionary()


def _exit_tables(problem: LegProblem) -> tuple[Any, ...]:
    """What :func:`~uuvplan.path._kernels.exit_penalty_kernel` reads of ``problem``: the
    area, the land mask's cells and distance table, the static circles."""
    hit = _EXIT_TABLES.get(problem)
    if hit is None:
        area = np.array(problem.area(), dtype=float)
        land = problem.land
        if land is None:
            has_land, origin, cell, dist = False, np.zeros(2), np.ones(2), np.zeros((1, 1))
        else:
            xmin, ymin, _, _ = land.bounds
            has_land, origin = True, np.array([xmin, ymin], dtype=float)
            cell, dist = np.asarray(land.cell_size, dtype=float), land_distance_table(land)
        cx, cy, cr = (np.ascontiguousarray(a, dtype=float) for a in static_circles(problem.obstacles))
        hit = _EXIT_TABLES[problem] = (area, has_land, origin, cell, dist, cx, cy, cr)
    return hit


def exit_penalty(problem: LegProblem, points: FloatArray) -> FloatArray:
    """The ``exit`` measure (module docs) of polylines ``points (..., n, 3)``; shape ``(...)``."""
    pts = np.asarray(points, dtype=float)
    lead = pts.shape[:-2]
    if pts.shape[-2] < 2 or not exit_binds(problem):
        return np.zeros(lead)
    r = float(problem.exit_radius)  # type: ignore[arg-type]
    if pts.ndim == 3 and r > 0.0:
        # A population: the compiled kernel, the same operations (the DE's every cost call).
        out = np.empty(lead)
        tables = _exit_tables(problem)
        exit_penalty_kernel(np.ascontiguousarray(pts), r, *tables, out)  # type: ignore[call-arg]
        return out
    end = pts[..., -1, :2]
    d = end - pts[..., -2, :2]
    length = np.hypot(d[..., 0], d[..., 1])
    # A vertical or repeated last sample has no direction: no requirement can be judged, none is made.
    safe = np.where(length > 1e-9, length, 1.0)
    ux, uy = d[..., 0] / safe, d[..., 1] / safe
    left = exit_clearance(problem, end[..., 0] - r * uy, end[..., 1] + r * ux)
    right = exit_clearance(problem, end[..., 0] + r * uy, end[..., 1] - r * ux)
    deficit = np.clip((r - np.maximum(left, right)) / r, 0.0, 1.0)
    return np.where(length > 1e-9, deficit, 0.0)


class ObstacleTable:
    """Obstacle circles tabulated on a time grid, for a fast lower bound of the clearance.

    Any :class:`~uuvplan.env.obstacles.ObstacleField` is sampled with
    ``circles`` every ``step`` seconds over the leg's window (widened on
    demand) and interpolated linearly.  Clearance is ``rate``-Lipschitz in
    time (``rate`` from :func:`obstacle_rate`), so linear interpolation errs
    by at most ``rate * step / 2``; that is subtracted, and the result is a
    lower bound of the true clearance (exact for static obstacles).  The cost
    tests stay conservative; the final path is checked with the field itself.
    """

    def __init__(self, problem: LegProblem, horizon: float, rate: float, step: float = 5.0) -> None:
        self.obstacles = problem.obstacles
        self.t0 = float(problem.t0)
        self.step = float(step)
        self.eps = 0.5 * float(rate) * self.step
        self._build(horizon)

    def _build(self, horizon: float) -> None:
        self.horizon = max(float(horizon), 4.0 * self.step)
        t = self.t0 + self.step * np.arange(math.ceil(self.horizon / self.step) + 2)
        cx, cy, r = self.obstacles.circles(t)
        self.cx, self.cy, self.r = (np.ascontiguousarray(a, dtype=float) for a in (cx, cy, r))

    def clearance(self, times: FloatArray, points: FloatArray) -> FloatArray:
        """Lower bound [m] of the clearance of ``points (P, n, 3)`` at ``times (P, n)``."""
        tt = np.ascontiguousarray(times, dtype=float)
        pp = np.ascontiguousarray(points, dtype=float)
        out = np.empty(tt.shape)
        while not clearance_kernel(tt, pp, self.t0, self.step, self.cx, self.cy, self.r, self.eps, out):
            finite = tt[np.isfinite(tt)]
            need = (float(finite.max()) if finite.size else self.t0) - self.t0
            if need > 1e7:  # hopeless paths (floor speed): use the last tabulated circles
                break
            self._build(max(2.0 * self.horizon, 1.2 * need))
        return out


@dataclass(frozen=True)
class _KernelConstants:
    """The leg's fixed inputs of :func:`~uuvplan.path._kernels.penalty_kernel` (built once per cost)."""

    dist: FloatArray
    has_land: bool
    area: FloatArray
    origin: FloatArray
    cell: FloatArray
    lims: FloatArray
    has_lim: bool
    entry: FloatArray
    has_entry: bool
    has_pitch: bool

    @classmethod
    def of(cls, problem: LegProblem, tighten: float) -> _KernelConstants:
        land = problem.land
        if land is not None:
            dist = land_distance_table(land)
            cell = np.asarray(land.cell_size, dtype=float)
        else:
            dist = np.zeros((1, 1))
            cell = np.ones(2)
        area = np.asarray(problem.area(), dtype=float)
        origin = np.asarray(land.bounds[:2] if land is not None else area[:2], dtype=float)
        lim = problem.limits
        has_pitch = lim is not None and lim.pitch_max is not None
        # No pitch limit: an infinite one, so the kernel's pitch row is exactly 0.
        pitch = (1.0 - tighten) * lim.pitch_max if has_pitch else math.inf  # type: ignore[operator, union-attr]
        lims = np.array([0.0, 0.0, 0.0, math.inf]) if lim is None else np.array(
            [lim.surge_max, (1.0 - tighten) * lim.sway_max, (1.0 - tighten) * lim.yaw_rate_max, pitch])
        entry = problem.entry
        entry_arr = np.zeros(2) if entry is None else np.array([entry.heading, entry.segment_time])
        return cls(dist, land is not None, area, origin, cell, lims, lim is not None, entry_arr, entry is not None,
                   has_pitch)


def _kernel_penalties(
    problem: LegProblem, flat: FloatArray, ds: FloatArray, dt: FloatArray, times: FloatArray, surge: FloatArray,
    sway: FloatArray, heading: FloatArray, pitch: FloatArray, feasible: NDArray[np.bool_],
    consts: _KernelConstants, obstacle_rate: float, obstacles: ObstacleTable | None,
) -> FloatArray:
    """Rows ``(9, P)`` of :func:`~uuvplan.path._kernels.penalty_kernel` for contiguous paths ``flat (P, n, 3)``
    and their segment arrays ``(P, n - 1)`` (``times (P, n)``)."""
    npath, n = flat.shape[0], flat.shape[1]
    has_obs = problem.obstacles.count > 0
    if has_obs and obstacles is not None:
        clear = obstacles.clearance(times, flat)
    elif has_obs:
        clear = np.ascontiguousarray(
            problem.obstacles.clearance(times, flat[..., 0], flat[..., 1]), dtype=float).reshape(npath, n)
    else:
        clear = np.zeros((1, 1))
    out = np.empty((9, npath))
    penalty_kernel(flat, ds, dt, times, surge, sway, heading, pitch, feasible, clear, has_obs, consts.dist,
                    consts.has_land, consts.area, consts.origin, consts.cell, consts.lims, consts.has_lim,
                    float(obstacle_rate), consts.entry, consts.has_entry, out)
    return out


def fast_penalties(
    problem: LegProblem, points: FloatArray, motion: Motion, tighten: float = 0.0, obstacle_rate: float = 0.0,
    obstacles: ObstacleTable | None = None,
) -> tuple[FloatArray, FloatArray, dict[str, FloatArray]]:
    """:func:`path_penalties` (same measures) by one compiled loop; returns ``(time, length, penalties)``.

    With an ``obstacles`` table the clearance is its lower bound (conservative)
    instead of the field's exact value.
    """
    pts = np.ascontiguousarray(points, dtype=float)
    lead = pts.shape[:-2]
    n = pts.shape[-2]
    flat = pts.reshape(-1, n, 3)
    npath = flat.shape[0]

    def seg(a: FloatArray) -> FloatArray:
        return np.ascontiguousarray(a, dtype=float).reshape(npath, n - 1)

    consts = _KernelConstants.of(problem, tighten)

    out = _kernel_penalties(
        problem, flat, seg(motion.ds), seg(motion.dt),
        np.ascontiguousarray(motion.times, dtype=float).reshape(npath, n), seg(motion.surge), seg(motion.sway),
        seg(motion.heading), seg(motion.pitch), np.ascontiguousarray(motion.feasible).reshape(npath, n - 1),
        consts, obstacle_rate, obstacles,
    )
    pen = {k: out[2 + i].reshape(lead) for i, k in enumerate(_KERNEL_KEYS)}
    pen["exit"] = exit_penalty(problem, pts)
    if consts.has_pitch:
        pen["pitch"] = out[8].reshape(lead)
    return out[0].reshape(lead), out[1].reshape(lead), pen


def _cost_part(pts: FloatArray, exit_pen: FloatArray, before: tuple[Any, ...], after: tuple[Any, ...], a: int, b: int
               ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Rows, costs and flags of paths ``pts[a:b]`` by one call of
    :func:`~uuvplan.path._kernels.population_cost` (its arguments before and after the
    exit penalty in ``before`` and ``after``)."""
    rows, cost, info = np.empty((9, b - a)), np.empty(b - a), np.empty(4)
    # (mypy cannot count the starred arguments against numba's dispatcher stub)
    population_cost(pts[a:b], *before, exit_pen[a:b], *after, rows, cost, info)  # type: ignore[call-arg]
    return rows, cost, info


@dataclass
class PathCost:
    """Callable eq. (15) cost of decision vectors ``(pop, dim)`` for one leg.

    Parameters
    ----------
    problem : LegProblem
        The leg.
    spline : LegSpline
        Decision-vector -> path mapping.
    weights : CostWeights
        Penalty weights.
    n_pass : int or None
        Time-march passes (None: 1 for steady fields, 2 otherwise).
    tighten : float
        Safety fraction on the sway and yaw-rate limits (see :func:`path_penalties`).
    fast : bool
        Use the fused numba march of :mod:`uuvplan.path.fastmotion` when the
        current is a (time-varying) vortex sum; it evaluates the same field and
        marches each path once with a speed predictor (more accurate than the
        two-pass fixed point, and several times faster).  Other fields use
        :func:`~uuvplan.path.kinematics.segment_motion`.
    """

    problem: LegProblem
    spline: LegSpline
    weights: CostWeights = field(default_factory=CostWeights)
    n_pass: int | None = None
    tighten: float = 0.05
    n_evaluations: int = 0
    fast: bool = True
    _fast: FastMotion | None = field(default=None, init=False, repr=False)
    _obstacle_rate: float = field(default=0.0, init=False, repr=False)
    _obstacles: ObstacleTable | None = field(default=None, init=False, repr=False)
    _consts: _KernelConstants | None = field(default=None, init=False, repr=False)
    _weights: FloatArray = field(default_factory=lambda: np.zeros(10), init=False, repr=False)
    _t_ref_of: tuple[LegProblem, float] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self._obstacle_rate = obstacle_rate(self.problem, 4.0 * self.t_ref)
        if self.fast and self.problem.obstacles.count:
            self._obstacles = ObstacleTable(self.problem, 3.0 * self.t_ref, self._obstacle_rate)
        if self.fast and self.n_pass is None and supports(self.problem.current):
            self._fast = FastMotion(self.problem.current, self.problem.t0, 3.0 * self.t_ref)
        if self.fast:
            self._consts = _KernelConstants.of(self.problem, self.tighten)
        w = self.weights
        self._weights = np.array([w.flag, w.collision, w.surge, w.sway, w.yaw_rate, w.infeasible, w.land,
                                  w.obstacle, w.exit, w.pitch], dtype=float)

    @property
    def t_ref(self) -> float:
        """Still-water straight-line time ``D / V`` [s] (scale of the penalties)."""
        # Kept per problem: every population's cost reads it, and D is a norm.
        key = self._t_ref_of
        if key is None or key[0] is not self.problem:
            key = self._t_ref_of = (self.problem, max(self.problem.distance / self.problem.speed, 1.0))
        return key[1]

    def evaluate(self, x: FloatArray) -> Evaluation:
        """Full evaluation (time, penalties, motion) of decision vectors ``(..., dim)``."""
        p = self.problem
        pts = self._depths(self.spline.samples(x))
        if self._fast is not None:
            motion = self._fast.motion(pts, p.speed, p.limits)
        else:
            motion = segment_motion(pts, p.t0, p.speed, p.current, p.limits, n_pass=self.n_pass)
        if self.fast and pts.shape[-2] >= 2:
            time, length, pen = fast_penalties(p, pts, motion, self.tighten, self._obstacle_rate,
                                               self._obstacles)
        else:
            time, pen = path_penalties(p, pts, motion, self.tighten, self._obstacle_rate)
            length = motion.ds.sum(axis=-1)
        cost = self._combine(time, pen)
        return Evaluation(cost, time, length, pen, motion, pts)

    def _depths(self, pts: FloatArray) -> FloatArray:
        """The depth profile the vehicle flies: with a pitch limit, the climb-limited one of
        :func:`~uuvplan.path.evaluate.evaluate_path` (the same function); without, the samples."""
        lim = self.problem.limits
        if lim is None or lim.pitch_max is None:
            return pts
        return climb_limited(pts, lim.pitch_max, self.problem.depth_limit)

    def _combine(self, time: FloatArray, pen: dict[str, FloatArray]) -> FloatArray:
        """Eq. (15) from the travel time and the penalties (counts the evaluations)."""
        w = self.weights
        # Keys absent from `pen` (``pitch`` without a pitch limit) add nothing: the paper's
        # vehicle's cost is the same sum, term for term.
        graded = sum(getattr(w, k) * pen[k] for k in PENALTY_KEYS if k in pen)
        flag = np.zeros_like(time, dtype=bool)
        for v in pen.values():
            flag |= v > 0
        hit = (pen["land"] > 0) | (pen["obstacle"] > 0)
        cost = time + self.t_ref * (w.flag * flag + w.collision * hit + graded)
        self.n_evaluations += int(np.prod(time.shape)) if time.shape else 1
        return cost

    def __call__(self, x: FloatArray) -> FloatArray:
        """Cost ``(pop,)`` of decision vectors ``(pop, dim)`` [s-equivalent]."""
        xa = np.asarray(x, dtype=float)
        if self._fast is None or self._consts is None or xa.ndim != 2 or self.spline.n_samples < 2:
            return self.evaluate(xa).cost
        # The DE hot path: what evaluate computes, in one compiled pass per population
        # (_kernels.population_cost: the march, the clearance, the penalties and eq. 15 without
        # the per-segment arrays between them); the same numbers bit for bit.
        pts = np.ascontiguousarray(self._depths(self.spline.samples(xa)))
        return self.fused_cost(pts)[0]

    def fused_cost(self, pts: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Cost ``(P,)`` and the rows ``(9, P)`` of :func:`~uuvplan.path._kernels.penalty_kernel`
        (time, length, penalties) of contiguous paths ``pts (P, n, 3)`` by
        :func:`~uuvplan.path._kernels.population_cost` (fast vortex march only; counts the
        evaluations).  The current's and the obstacles' tables are widened as
        :meth:`FastMotion.march <uuvplan.path.fastmotion.FastMotion.march>` and
        :meth:`ObstacleTable.clearance` widen them."""
        p = self.problem
        fm, c, ot = self._fast, self._consts, self._obstacles
        assert fm is not None and c is not None
        npath = pts.shape[0]
        exit_pen = np.ascontiguousarray(exit_penalty(p, pts), dtype=float).reshape(npath)
        cap, crab = frame_of(p.limits)
        has_obs = p.obstacles.count > 0 and ot is not None
        # The paths are independent: a population is split over threads (the kernel
        # releases the GIL), each part into its own arrays, the same numbers as one call.
        ranges = chunks(npath)
        while True:
            tb = fm.table
            if has_obs:
                assert ot is not None
                obs = (ot.t0, ot.step, ot.cx, ot.cy, ot.r, ot.eps)
            else:
                obs = (0.0, 1.0, _NO_TABLE, _NO_TABLE, _NO_TABLE, 0.0)

            before = (fm.t0, float(p.speed), cap, crab, tb.k0, tb.knot, tb.cx, tb.cy, tb.lrel, tb.peak, tb.radius,
                      tb.strength, tb.u0, tb.v0, fm.n_iter, has_obs, *obs, c.dist, c.has_land, c.area, c.origin,
                      c.cell, c.lims, c.has_lim, float(self._obstacle_rate), c.entry, c.has_entry)
            after = (self._weights, c.has_pitch, float(self.t_ref))
            parts = map_chunks(partial(_cost_part, pts, exit_pen, before, after), ranges,
                               work=float(npath * pts.shape[1]))
            infos = [info for _, _, info in parts]
            latest = max(float(info[0]) for info in infos)
            all_finite, inside, obs_ok = (all(info[i] > 0.0 for info in infos) for i in (1, 2, 3))
            if not inside and all_finite:  # a slow path ran past the current's table: widen it, redo
                fm._build(max(2.0 * fm.horizon, 1.2 * (latest - fm.t0)))
                continue
            if has_obs and not obs_ok:  # past the obstacles' table
                assert ot is not None
                need = latest - ot.t0
                if need > 1e7:  # hopeless paths (floor speed): the last tabulated circles
                    break
                ot._build(max(2.0 * ot.horizon, 1.2 * need))
                continue
            break
        self.n_evaluations += npath
        if len(parts) == 1:
            return parts[0][1], parts[0][0]
        out = np.empty((9, npath))
        cost = np.empty(npath)
        for (a, b), (o, k, _) in zip(ranges, parts, strict=True):
            out[:, a:b] = o
            cost[a:b] = k
        return cost, out

"""Online refinement of a leg (paper Sec. III-C, Fig. 4 and 7): re-plan from where the vehicle is.

When a disturbance appears (an obstacle on the remaining path, a changed
current estimate, a moved target), the mission loop poses the leg again
from the vehicle's present position and time (``problem.start``,
``problem.t0``) to the (possibly moved) ``problem.goal``.  It then calls
:func:`refine_path`.  The previous path's remaining part, from the point
nearest the vehicle, is bent onto the new goal.  It is fitted by the spline
and seeds the DE population with jittered copies (the old population lives in
the old leg's frame, so the path itself is the seed).  The search therefore
starts from what was good and usually needs fewer generations.  :func:`needs_refinement` tells whether the
remaining path is still valid in the new problem.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from .de_planner import DEPathParams, de_path
from .evaluate import evaluate_path
from .problem import LegProblem
from .result import PathResult

#: Refinement runs with a smaller generation budget (warm-started).
REFINE_GENERATIONS = 120


def remaining_path(previous: PathResult, problem: LegProblem) -> np.ndarray:
    """Remaining polyline of ``previous`` from ``problem.start`` to ``problem.goal`` (goal moved in)."""
    pts = np.asarray(previous.points, dtype=float)
    k = int(np.argmin(np.linalg.norm(pts[:, :2] - problem.start[:2], axis=1)))
    rest = pts[k + 1 :] if k + 1 < len(pts) else pts[-1:]
    out = np.vstack([problem.start[None, :], rest])
    # Shift the tail smoothly so the old path ends at the (possibly moved) goal.
    shift = problem.goal - out[-1]
    if np.any(shift):
        seg = np.linalg.norm(np.diff(out, axis=0), axis=1)
        w = np.concatenate([[0.0], np.cumsum(seg)])
        w = w / w[-1] if w[-1] > 0 else np.linspace(0.0, 1.0, len(out))
        out = out + w[:, None] * shift
    return out


def needs_refinement(previous: PathResult, problem: LegProblem) -> bool:
    """True when the remaining part of ``previous`` is infeasible in ``problem`` (obstacle, land, current)."""
    rest = remaining_path(previous, problem)
    if len(rest) < 2:
        return False
    return not evaluate_path(problem, rest, method="check").feasible


def refine_path(
    previous: PathResult,
    problem: LegProblem,
    rng: np.random.Generator,
    params: DEPathParams | None = None,
) -> PathResult:
    """Re-plan the rest of a leg from the vehicle's position, warm-started from ``previous``.

    Parameters
    ----------
    previous : PathResult
        The path being flown (its remaining part seeds the search).
    problem : LegProblem
        The leg posed now: ``start`` = vehicle position, ``t0`` = now, the
        current estimate, the obstacles as predicted now, the goal.
    rng : numpy.random.Generator
        Randomness.
    params : DEPathParams, optional
        Planner settings (default: the ``de`` settings with
        ``REFINE_GENERATIONS`` generations).

    Returns
    -------
    PathResult
        ``method == "refine"``.  The result is the better of the re-planned
        path and the old remaining path (when that is still feasible).
    """
    t_start = time.perf_counter()
    if params is None:
        base = DEPathParams()
        params = replace(base, de=replace(base.de, max_generations=REFINE_GENERATIONS))
    rest = remaining_path(previous, problem)
    planned = de_path(problem, rng, params, warm_start=_as_result(rest))
    old = evaluate_path(problem, rest, method="refine") if len(rest) >= 2 else None
    best = planned
    if old is not None and old.feasible and (not planned.feasible or old.time < planned.time):
        best = old
        best.message = "kept the remaining previous path (still feasible and faster)"
        best.history = planned.history
        best.n_evaluations = planned.n_evaluations
    best.method = "refine"
    best.wall_time = time.perf_counter() - t_start
    return best


def _as_result(points: np.ndarray) -> PathResult:
    return PathResult(points=points, times=np.zeros(len(points)), time=0.0, length=0.0, feasible=False)

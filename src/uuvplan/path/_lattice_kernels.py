"""The lattice searches' compiled passes (numba, ``cache=True``), beside the inner layer's
other kernels in :mod:`uuvplan.path._kernels`:

* the heading lattice's edges (:func:`lattice_edge_samples`, :func:`lattice_edge_kernel`: the
  motion model, the area and the circles on every edge) and its turn table
  (:func:`lattice_turns_kernel`), :mod:`uuvplan.path.heading_lattice`;
* the graph planner's edge costs in a steady current (:func:`edge_pieces_kernel`,
  :func:`edge_costs_kernel`), :mod:`uuvplan.path.graph_planner`.

Each forms the numbers of :func:`uuvplan.path.kinematics.segment_motion` on the lattice's
straight edges with the same arithmetic (tests: ``tests/path/test_lattice_kernels.py``); the
current stays the caller's, called once per batch of edges.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from ._kernels import MIN_SEGMENT, track_speeds

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def lattice_edge_samples(p: FloatArray, q: FloatArray, t_dep: FloatArray, frac: FloatArray, speed: float,
                         mid_x: FloatArray, mid_y: FloatArray, t_mid: FloatArray) -> None:
    """Midpoints ``mid_x, mid_y (n, n_sub)`` [m] and midpoint times ``t_mid`` [s] of the edges
    ``p -> q`` (rows ``(x, y, z)``) cut at the fractions ``frac`` (``n_sub + 1`` of them, 0 to 1),
    timed from ``t_dep`` at ``speed`` [m/s]: what :func:`~uuvplan.path.kinematics.segment_motion`
    forms from those samples and times (the heading lattice's edges, same arithmetic)."""
    for e in range(p.shape[0]):
        length = math.sqrt((q[e, 0] - p[e, 0]) * (q[e, 0] - p[e, 0]) + (q[e, 1] - p[e, 1]) * (q[e, 1] - p[e, 1]))
        per = length / speed
        for k in range(frac.size - 1):
            xa = p[e, 0] + frac[k] * (q[e, 0] - p[e, 0])
            xb = p[e, 0] + frac[k + 1] * (q[e, 0] - p[e, 0])
            ya = p[e, 1] + frac[k] * (q[e, 1] - p[e, 1])
            yb = p[e, 1] + frac[k + 1] * (q[e, 1] - p[e, 1])
            mid_x[e, k] = 0.5 * (xa + xb)
            mid_y[e, k] = 0.5 * (ya + yb)
            t_mid[e, k] = 0.5 * ((t_dep[e] + frac[k] * per) + (t_dep[e] + frac[k + 1] * per))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def lattice_edge_kernel(p: FloatArray, q: FloatArray, frac: FloatArray, cu: FloatArray, cv: FloatArray,
                        speed: float, surge_cap: float, crab: bool, sway_max: float, surge_limit: float,
                        floor: float, area: FloatArray, ox: FloatArray, oy: FloatArray, orad: FloatArray,
                        duration: FloatArray, bad: BoolArray) -> None:
    """Durations [s] and refusals of the heading lattice's edges ``p -> q`` in the currents
    ``cu, cv (n, n_sub)`` at their sub-segments' midpoints: the motion model per sub-segment
    (:func:`track_speeds`, timed at ``max(ground speed, floor)``; refused where the track
    cannot be held, ``|sway| > sway_max`` or ``surge > surge_limit``), the area ``(xmin, ymin,
    xmax, ymax)`` and the static circles ``(ox, oy, orad)``.  Land is the caller's."""
    for e in range(p.shape[0]):
        refused = False
        total = 0.0
        for k in range(frac.size - 1):
            dx = (p[e, 0] + frac[k + 1] * (q[e, 0] - p[e, 0])) - (p[e, 0] + frac[k] * (q[e, 0] - p[e, 0]))
            dy = (p[e, 1] + frac[k + 1] * (q[e, 1] - p[e, 1])) - (p[e, 1] + frac[k] * (q[e, 1] - p[e, 1]))
            dz = (p[e, 2] + frac[k + 1] * (q[e, 2] - p[e, 2])) - (p[e, 2] + frac[k] * (q[e, 2] - p[e, 2]))
            ds = math.sqrt(dx * dx + dy * dy + dz * dz)
            tx = dx / ds if ds > MIN_SEGMENT else 0.0
            ty = dy / ds if ds > MIN_SEGMENT else 0.0
            s, surge, sway, held = track_speeds(tx, ty, cu[e, k], cv[e, k], speed, surge_cap, crab)
            if not held or abs(sway) > sway_max or surge > surge_limit:
                refused = True
            total += ds / max(s, floor)
        if (min(p[e, 0], q[e, 0]) < area[0] or max(p[e, 0], q[e, 0]) > area[2]
                or min(p[e, 1], q[e, 1]) < area[1] or max(p[e, 1], q[e, 1]) > area[3]):
            refused = True
        if not refused:
            ex = q[e, 0] - p[e, 0]
            ey = q[e, 1] - p[e, 1]
            for c in range(ox.size):
                wx = ox[c] - p[e, 0]
                wy = oy[c] - p[e, 1]
                u = min(max((wx * ex + wy * ey) / max(ex * ex + ey * ey, 1e-12), 0.0), 1.0)
                if math.hypot(wx - u * ex, wy - u * ey) - orad[c] < 0.0:
                    refused = True
                    break
        bad[e] = refused
        duration[e] = max(total, 1e-9)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def lattice_turns_kernel(fly: BoolArray, pair_a: NDArray[np.int64], pair_b: NDArray[np.int64],
                         first_bin: NDArray[np.int64], steps: NDArray[np.int64], sense: NDArray[np.int64],
                         last_bin: NDArray[np.int64], allowed: BoolArray) -> None:
    """``allowed[node, a, b]`` for every pair ``(pair_a[j], pair_b[j])``: the heading bins from
    ``first_bin[j]`` over ``steps[j]`` bins in the direction ``sense[j]`` (+1 counter-clockwise,
    -1 clockwise), both ends included, and ``last_bin[j]`` (the edge's own bin) are all flyable
    at the node (``fly (n, bins)``).  Per node, the runs of flyable bins from every bin each
    way (capped at ``nb``) are counted first, so each pair is one look-up."""
    n, nb = fly.shape
    ccw = np.empty(nb, dtype=np.int64)
    cw = np.empty(nb, dtype=np.int64)
    for i in range(n):
        # Counter-clockwise run from bin b: 1 + the run from b + 1 where b is flyable, taken
        # twice round the circle so that runs through bin 0 are counted whole.
        run = 0
        for r in range(2 * nb - 1, -1, -1):
            b = r % nb
            run = min(run + 1, nb) if fly[i, b] else 0
            if r < nb:
                ccw[b] = run
        run = 0
        for r in range(2 * nb):
            b = r % nb
            run = min(run + 1, nb) if fly[i, b] else 0
            if r >= nb:
                cw[b] = run
        for j in range(pair_a.size):
            length = ccw[first_bin[j]] if sense[j] > 0 else cw[first_bin[j]]
            allowed[i, pair_a[j], pair_b[j]] = length > steps[j] and fly[i, last_bin[j]]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def edge_pieces_kernel(pts: FloatArray, t0: float, speed: float, ds: FloatArray, tx: FloatArray, ty: FloatArray,
                       mid_x: FloatArray, mid_y: FloatArray, t_mid: FloatArray) -> None:
    """The pieces of the polylines ``pts (n, m + 1, 3)`` [m] as
    :func:`~uuvplan.path.kinematics.segment_motion` forms them for its first pass: lengths
    ``ds`` [m], unit tracks ``(tx, ty)`` (0 on a piece shorter than :data:`MIN_SEGMENT`; the
    lattice's straight edges have none), midpoints [m] and midpoint times [s] of the
    guess ``t0 + arc / speed``, each ``(n, m)``, with the same arithmetic."""
    for e in range(pts.shape[0]):
        arc = 0.0
        t_prev = t0 + arc / speed
        for k in range(pts.shape[1] - 1):
            dx = pts[e, k + 1, 0] - pts[e, k, 0]
            dy = pts[e, k + 1, 1] - pts[e, k, 1]
            dz = pts[e, k + 1, 2] - pts[e, k, 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            ds[e, k] = d
            tx[e, k] = dx / d if d > MIN_SEGMENT else 0.0
            ty[e, k] = dy / d if d > MIN_SEGMENT else 0.0
            mid_x[e, k] = 0.5 * (pts[e, k, 0] + pts[e, k + 1, 0])
            mid_y[e, k] = 0.5 * (pts[e, k, 1] + pts[e, k + 1, 1])
            arc += d
            t_next = t0 + arc / speed
            t_mid[e, k] = 0.5 * (t_prev + t_next)
            t_prev = t_next


@numba.njit(cache=True, nogil=True, error_model="numpy")
def edge_costs_kernel(ds: FloatArray, tx: FloatArray, ty: FloatArray, cu: FloatArray, cv: FloatArray, t0: float,
                      speed: float, surge_cap: float, crab: bool, floor: float, sway_max: float, surge_max: float,
                      has_limits: bool, hard: bool, weight: FloatArray, duration: FloatArray, bad: BoolArray,
                      times: FloatArray) -> None:
    """The graph planner's edge costs from :func:`edge_pieces_kernel`'s pieces in the currents
    ``cu, cv (n, m)``: each piece timed at ``max(ground speed, floor)`` (:func:`track_speeds`),
    the duration [s], the weight (the duration plus ten times the time-weighted relative excess
    over the sway and surge limits), refused where a track cannot be held (or, ``hard``, where
    a limit is exceeded), and the sample times ``times (n, m + 1)`` [s].  Sums run in numpy's
    order for a short row (from zero, one term after the other: up to 7 pieces)."""
    for e in range(ds.shape[0]):
        refused = False
        total = 0.0
        excess = 0.0
        times[e, 0] = t0 + 0.0
        for k in range(ds.shape[1]):
            s, surge, sway, held = track_speeds(tx[e, k], ty[e, k], cu[e, k], cv[e, k], speed, surge_cap, crab)
            dt = ds[e, k] / max(s, floor)
            total += dt
            times[e, k + 1] = t0 + total
            if not held:
                refused = True
            if has_limits:
                ex = max(abs(sway) - sway_max, 0.0) / sway_max
                ex += max(surge - surge_max - 1e-9, 0.0) / surge_max
                excess += ex * dt
                if hard and ex > 0:
                    refused = True
        duration[e] = total
        weight[e] = total + 10.0 * excess if has_limits else total
        bad[e] = refused

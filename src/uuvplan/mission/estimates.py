"""Leg-time estimates ``T_ij`` for the base layer (paper eq. 8, extended).

Three models, selected by :attr:`MissionOptions.leg_time_estimate`:

``distance``
    The paper's eq. (8): straight 3-D distance over the through-water speed.
``land``
    The horizontal part is the shortest water-only route around land
    (:meth:`LandMask.water_distances` on a coarse grid), combined with the
    depth change as ``sqrt(d_water^2 + dz^2)``: the vehicle can change depth
    while it goes around an island.  The land does not move, so the water
    distances reuse per-point distance fields cached on the mask for the whole
    mission (and later missions on the same coast); the cached estimate equals
    the uncached one to within a relative ``1e-9`` (summation order only,
    see :mod:`uuvplan.env.waterways`; ``UUVPLAN_WATER_CACHE=0`` turns it off).
``current``
    ``land``, scaled by the ratio of still-water to current-aware time along
    the straight leg: the crab-angle motion model (:func:`uuvplan.path.traverse`)
    integrated in the current the vehicle knows at planning time.  Legs the
    vehicle cannot hold against the current keep their ``land`` estimate
    times a penalty factor, so the route planner avoids them without
    declaring them impossible (the local planner may still find a way).

``flyable``
    The fastest route on a coarse water graph (:data:`FLOW_GRID` spacing,
    the stations joined to it and to each other where the straight segment
    is clear) over segments the vehicle can fly in the current it knows at
    planning time: holdable, within the sway limit (in the ``track`` frame
    a cross current above ``sway_max`` closes a segment), each segment timed
    by the inner layer's motion model with the current sampled every
    :data:`FLOW_GRID` metres along it.  A strong stream thus lengthens the
    legs that must cross it, and closes the stations inside it that cannot
    be entered, which the other models miss: their route then sends the
    vehicle into legs with no flyable path.  Pairs with no such route keep
    their ``land`` estimate times :data:`UNHOLDABLE_FACTOR` (the current
    changes; the local planner may still find a way).  Turn-rate limits are
    not modelled (a graph route has corners): the learned leg-time factor
    covers them as it covers the curvature of every other model.

All matrices are ``(n, n)`` in seconds with a zero diagonal and may be
asymmetric (``current``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.env.currents import CurrentField
from uuvplan.env.landmask import LandMask

FloatArray = NDArray[np.float64]

#: Factor applied to legs the vehicle cannot hold in the estimated current.
UNHOLDABLE_FACTOR = 2.0
#: Grid spacing [m] of the water-only routing graph used for estimates.
WATER_GRID = 100.0
#: Grid spacing [m] of the graph of the ``flyable`` estimate: coarser than :data:`WATER_GRID`
#: because its edge weights change with the current, so it is searched afresh at every plan.
FLOW_GRID = 200.0
#: Networks of more stations than this join only nearby stations directly (within
#: :data:`DIRECT_RANGE` graph spacings); the rest go through the graph (at most ~2.7 % longer).
DIRECT_STATIONS = 120
DIRECT_RANGE = 6.0


def distance_times(positions: FloatArray, speed: float) -> FloatArray:
    """Eq. (8): straight 3-D distance / speed [s] between all pairs of ``positions`` (n, 3) [m]."""
    p = np.asarray(positions, dtype=float)
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
    return d / float(speed)


def land_times(positions: FloatArray, speed: float, land: LandMask) -> FloatArray:
    """Water-only route time [s]: around land horizontally, depth change combined."""
    p = np.asarray(positions, dtype=float)
    horizontal = land.water_distances(p[:, :2], resolution=WATER_GRID)
    straight = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
    # The coarse graph can be slightly longer than a clear straight segment and never
    # shorter than it; keep the estimate consistent with eq. (8) in open water.
    horizontal = np.maximum(horizontal, straight)
    dz = p[:, None, 2] - p[None, :, 2]
    return np.sqrt(horizontal**2 + dz**2) / float(speed)


def current_times(
    positions: FloatArray,
    speed: float,
    land: LandMask,
    current: CurrentField,
    t: float,
    samples: int = 40,
    limits: Any = None,
) -> FloatArray:
    """``land`` times corrected by the current along each straight leg at time ``t`` [s].

    ``speed`` is the through-water speed [m/s]; with ``limits`` the vehicle
    throttles to the surge limit as in the inner layer's motion model.
    """
    from uuvplan.path.kinematics import segment_motion

    p = np.asarray(positions, dtype=float)
    cruise = cruise_speed(speed, limits)
    base = land_times(p, cruise, land)
    n = p.shape[0]
    ii, jj = np.nonzero(~np.eye(n, dtype=bool))
    s = np.linspace(0.0, 1.0, samples)
    pts = p[ii, None, :] + s[None, :, None] * (p[jj] - p[ii])[:, None, :]
    motion = segment_motion(pts, t, speed, current, limits)
    still = np.linalg.norm(p[jj] - p[ii], axis=-1) / cruise
    moving = motion.times[:, -1] - motion.times[:, 0]
    holdable = motion.feasible.all(axis=1) & np.isfinite(moving)
    ratio = np.where(holdable & (still > 0), moving / np.maximum(still, 1e-9), UNHOLDABLE_FACTOR)
    out = base.copy()
    out[ii, jj] = base[ii, jj] * ratio
    return out


def flyable_times(
    positions: FloatArray,
    speed: float,
    land: LandMask,
    current: CurrentField,
    t: float,
    limits: Any = None,
    resolution: float = FLOW_GRID,
) -> FloatArray:
    """The ``flyable`` estimate [s] (module docstring) in the current frozen at ``t`` [s].

    ``speed`` is the through-water speed [m/s]; ``limits`` (``VehicleLimits``)
    gives the surge cap, the body frame and ``sway_max`` [m/s] (None: no
    sway limit, only holdability).
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    from uuvplan.env.waterways import water_edges
    from uuvplan.path._kernels import SPEED_FLOOR_FRACTION
    from uuvplan.path.kinematics import body_motion

    p = np.asarray(positions, dtype=float)
    n = p.shape[0]
    cruise = cruise_speed(speed, limits)
    base = land_times(p, cruise, land)
    if n < 2:
        return base
    coords, a, b = water_edges(land, p[:, :2], resolution)
    n_nodes = len(coords) - n
    if n > DIRECT_STATIONS:
        direct = (a >= n_nodes) & (b >= n_nodes)
        near = np.hypot(*(coords[a] - coords[b]).T) <= DIRECT_RANGE * resolution
        keep = ~direct | near
        a, b = a[keep], b[keep]
    src = np.concatenate([a, b])
    dst = np.concatenate([b, a])
    delta = coords[dst] - coords[src]
    length = np.hypot(delta[:, 0], delta[:, 1])
    # Every edge is cut into pieces of at most one grid spacing, the current sampled at each
    # piece's midpoint: a long direct leg crosses more than one stream.
    pieces = np.maximum(1, np.ceil(length / resolution)).astype(np.int64)
    edge = np.repeat(np.arange(src.size), pieces)
    first = np.concatenate([[0], np.cumsum(pieces)[:-1]])
    k = np.arange(edge.size) - np.repeat(first, pieces)
    frac = (k + 0.5) / pieces[edge]
    mid = coords[src][edge] + frac[:, None] * delta[edge]
    with np.errstate(invalid="ignore", divide="ignore"):
        tan = np.where(length[:, None] > 0, delta / np.maximum(length, 1e-12)[:, None], 0.0)
    tangent = np.column_stack([tan[edge], np.zeros(edge.size)])
    cu, cv = current.velocity(np.full(edge.size, float(t)), mid[:, 0], mid[:, 1])
    ground, _, _, sway, _, _, _, held = body_motion(tangent, np.asarray(cu), np.asarray(cv), speed, limits)
    ok = held & (ground > SPEED_FLOOR_FRACTION * speed)
    sway_max: float | None = getattr(limits, "sway_max", None)
    if sway_max is not None:
        ok &= np.abs(sway) <= float(sway_max)
    piece_time = (length[edge] / pieces[edge]) / np.where(ok, ground, 1.0)
    edge_time = np.bincount(edge, weights=piece_time, minlength=src.size)
    edge_ok = np.bincount(edge, weights=(~ok).astype(float), minlength=src.size) == 0
    src, dst, edge_time, tan = src[edge_ok], dst[edge_ok], edge_time[edge_ok], tan[edge_ok]
    n_all = len(coords)
    # A track-frame vehicle in a cross current above its sway limit may head only into two
    # cones, along and against the current; turning from one into the other sweeps headings
    # it cannot hold.  The graph's corners would hide that, so every node is split in two
    # states, the cone the vehicle heads in there (0: with the current, 1: against it), and
    # an edge joins the states its direction has at its two ends.  Where the current is
    # within the sway limit any heading is holdable: the two states are joined at no cost.
    node_u, node_v = current.velocity(np.full(n_all, float(t)), coords[:, 0], coords[:, 1])
    node_c = np.column_stack([np.asarray(node_u, dtype=float), np.asarray(node_v, dtype=float)])
    coned = (sway_max is not None and getattr(limits, "body_frame", "track") == "track")
    strong = np.hypot(node_c[:, 0], node_c[:, 1]) > (float(sway_max) if coned else np.inf)
    against_at_src = (np.einsum("ij,ij->i", tan, node_c[src]) < 0) & strong[src]
    against_at_dst = (np.einsum("ij,ij->i", tan, node_c[dst]) < 0) & strong[dst]
    weak = np.flatnonzero(~strong)
    rows = np.concatenate([2 * src + against_at_src, 2 * weak, 2 * weak + 1])
    cols = np.concatenate([2 * dst + against_at_dst, 2 * weak + 1, 2 * weak])
    # csgraph drops explicit zeros: a coincident pair (and a free change of cone) gets a
    # tiny positive weight.
    w = np.maximum(np.concatenate([edge_time, np.zeros(2 * weak.size)]), 1e-9)
    graph = csr_matrix((w, (rows, cols)), shape=(2 * n_all, 2 * n_all))
    # The vehicle may leave a station in either cone (it can hold there and turn); it
    # arrives in either.
    stations = n_nodes + np.arange(n)
    reach = dijkstra(graph, directed=True, indices=np.concatenate([2 * stations, 2 * stations + 1]))
    reach = np.minimum(reach[:n], reach[n:])
    flow = np.minimum(reach[:, 2 * stations], reach[:, 2 * stations + 1])
    # The depth change is combined as the ``land`` estimate combines it: scale by the ratio
    # of the 3-D to the horizontal still-water time.
    horizontal = np.maximum(np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1]), 1e-9)
    depth = np.where(base > 0, np.sqrt(1.0 + ((p[:, None, 2] - p[None, :, 2]) / horizontal) ** 2), 1.0)
    out = np.where(np.isfinite(flow), flow * depth, base * UNHOLDABLE_FACTOR)
    np.fill_diagonal(out, 0.0)
    return out


def cruise_speed(speed: float, limits: Any = None) -> float:
    """Still-water ground speed [m/s]: ``speed`` throttled to ``limits.surge_max``."""
    surge_max = getattr(limits, "surge_max", None)
    return float(speed) if surge_max is None else min(float(speed), float(surge_max))


def leg_time_matrix(
    model: str,
    positions: FloatArray,
    speed: float,
    land: LandMask | None = None,
    current: CurrentField | None = None,
    t: float = 0.0,
    limits: Any = None,
) -> FloatArray:
    """Leg-time matrix [s] by the named model (see the module docstring).

    ``speed`` is the through-water speed [m/s]; ``limits`` (``VehicleLimits``)
    throttles it to the surge limit, as the inner layer flies.
    """
    cruise = cruise_speed(speed, limits)
    if model == "distance" or land is None:
        return distance_times(positions, cruise)
    if model == "land":
        return land_times(positions, cruise, land)
    if model == "current":
        if current is None:
            return land_times(positions, cruise, land)
        return current_times(positions, speed, land, current, t, limits=limits)
    if model == "flyable":
        if current is None:
            return land_times(positions, cruise, land)
        return flyable_times(positions, speed, land, current, t, limits=limits)
    raise ValueError(f"unknown leg-time model {model!r}")

"""The vehicle's motion along a given track in a current: one model for cost, checks and reports.

This module is the single statement of the kinematic model (paper Sec. III-A,
eq. 11-14; DESIGN.md "Motion in a current").  The DE cost, the compiled
population march (:mod:`uuvplan.path.fastmotion`), the strict evaluation of a
finished path, the graph reference, the mission's execution checks and
Fig. 10 all take surge, sway, heave, yaw rate and pitch rate from the
functions here.

Body frame and water-referenced velocities
------------------------------------------
A path is a polyline of samples ``p_0 .. p_{n-1}`` [m]; segment ``k`` is
flown straight along its unit tangent ``t`` (3-D, z down).  The current
``c = (u, v, 0)`` is horizontal.  The ground velocity is ``g = s t`` (``s``
the ground speed), the water-referenced velocity ``w = g - c``, and the paper
states surge, sway and heave as the components of ``w`` in the body frame
{b}.  With ``c_par = c . t`` and ``c_perp = c - c_par t``:

``body_frame = "track"`` (default, the paper's reading: eq. 14 takes the
heading ``psi`` from the path itself)
    The body x axis is the track tangent, ``psi = atan2(t_y, t_x)``,
    pitch ``theta = atan2(-t_z, |t_h|)``.  Then ``surge = w . t = s - c_par``,
    ``sway = w . n = -c . n`` (``n`` the horizontal left normal, positive to
    port) and ``heave = w . b_z = -c . b_z`` (``b_z`` the body z axis, down).
    The vehicle may use ``|w| <= V``; the time-optimal choice on a given track
    is closed-form::

        q = min( sqrt(V^2 - |c_perp|^2), surge_max )     along-track water speed (= surge)
        s = c_par + q                                    ground speed

    A following current helps fully (1 m/s behind gives ``2.7 + 1`` m/s over
    ground).  The sway is fixed by the track and the current: where
    ``|c . n| > sway_max`` the track breaks the sway limit, whatever the
    vehicle does.
``body_frame = "crab"`` (torpedo-shaped vehicles without side-slip)
    The hull points along ``w`` (heading ``psi = atan2(w_y, w_x)``), so
    sway and heave are 0 by construction and ``surge = |w|``.  The vehicle
    runs at ``|w| = V_c = min(V, surge_max)``, so ``q = sqrt(V_c^2 - |c_perp|^2)``
    and ``s = c_par + q``.

Without limits (``limits=None``, the Zermelo setting of the analytic cases)
there is no surge cap: ``q = sqrt(V^2 - |c_perp|^2)`` in both frames.

A segment is *holdable* when ``|c_perp| < V`` (``V_c`` for crab) and
``s > 0``; other segments cannot be flown at all.  They are flagged
(``feasible`` False) and, inside the cost only, timed at a floor speed
(``SPEED_FLOOR_FRACTION * V``) so that DE still sees a finite gradient.

Yaw and pitch rate (one definition everywhere)
----------------------------------------------
A polyline turns at its vertices.  The rate of a turn at the vertex between
segments ``a`` and ``b`` is the wrapped heading change over the time between
the segment mid-times, ``wrap(psi_b - psi_a) / ((dt_a + dt_b) / 2)``
(:func:`turn_rate`).  The junction where a new plan takes over counts the
same way: the last flown segment (:class:`Entry`) is segment ``a`` of the
first vertex.  The cost, the strict checks, the mission's record of flown
violations and Fig. 10 all use this rate; the series stamps the rate of a
vertex at the vertex time.

Climb-angle (pitch) limit
-------------------------
A vehicle with ``limits.pitch_max`` set cannot hold a body pitch beyond it
(a torpedo-shaped vehicle cannot dive vertically).  The pitch is the
``pitch`` above: the track's climb angle in the ``track`` frame, the
through-water velocity's in ``crab``.  The planners give a path's samples
depths linear in the along-leg coordinate, which over a short ground track
between stations far apart in depth, or where the seabed limit raised the
path, makes dives of up to 85 deg.  With a pitch limit every path's depth
profile is :func:`climb_limited` instead: depth linear in the horizontal arc
length (the gentlest slope its ground track allows), then lowered nowhere and
raised where the seabed requires, by the deepest profile within the seabed
limit whose slope stays below ``tan(CLIMB_PROFILE_SHARE * pitch_max)``.  A
ground track too short for the depth change keeps its linear profile and is
penalised (``pitch`` in :mod:`uuvplan.path.cost`), so the planner lengthens it.

Time marching
-------------
``dt_k = |p_{k+1} - p_k| / s_k``, with the current taken at the segment
midpoint at the midpoint time ``(t_k + t_{k+1}) / 2`` (midpoint rule, second
order).  That time depends on the earlier segments.  Instead of a Python loop
over samples, :func:`segment_motion` iterates a fixed point over all samples
at once: start from ``t = t0 + arc / V``, evaluate the current at those
times, recompute ``t = t0 + cumsum(dt)``, and repeat.  A steady field needs
exactly one pass.  For a time-varying field the error shrinks by a factor
``~ T |dc/dt| / s`` per pass, which is tiny for ocean currents that change
over hours.  :func:`traverse` iterates to a tolerance (exact execution in the
mission loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.env.currents import CurrentField

from ._kernels import (
    MIN_SEGMENT,
    SPEED_FLOOR_FRACTION,
    body_kernel,
    body_velocity,
    climb_profile_kernel,
    track_speeds_kernel,
    turn_rate,
    wrap_angle,
)
from .problem import BODY_FRAMES, Entry, VehicleLimits

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


__all__ = [
    "BODY_FRAMES",
    "CLIMB_PROFILE_SHARE",
    "SPEED_FLOOR_FRACTION",
    "Entry",
    "Motion",
    "body_motion",
    "body_velocity",
    "climb_limited",
    "entry_of",
    "is_steady",
    "junction_turn_rates",
    "kinematic_series",
    "pass_times",
    "segment_motion",
    "track_motion",
    "traverse",
    "turn_durations",
    "turn_rate",
    "turn_rates",
    "wrap_angle",
]


#: Share of the pitch limit the climb-limited depth profile uses on the ground track: in the
#: ``crab`` frame the body pitch is the through-water climb angle, which a following current
#: steepens (at 54 deg over ground and 2.4 m/s, 0.3 m/s behind gives 60 deg through the water).
CLIMB_PROFILE_SHARE = 0.9


def climb_limited(points: ArrayLike, pitch_max: float | None, depth_limit: object = None) -> FloatArray:
    """Depth profile of polylines ``points (..., n, 3)`` [m] for a vehicle with a pitch limit (module docs).

    Parameters
    ----------
    points : array (..., n, 3)
        Samples [m] (x east, y north, z depth down); the first and last depths are kept.
    pitch_max : float or None
        The vehicle's pitch limit [rad]; None: ``points`` are returned unchanged (no copy).
    depth_limit : callable or None
        ``depth_limit(x, y)`` -> deepest allowed depth [m] (the seabed less its
        clearance, :class:`uuvplan.env.bathymetry.DepthLimit`); None: no seabed.

    Returns
    -------
    ndarray (..., n, 3)
        The same ground track with depths linear in the horizontal arc length,
        within the seabed limit at slope <= ``tan(CLIMB_PROFILE_SHARE * pitch_max)``
        where the ground track is long enough for the depth change.
    """
    p = np.asarray(points, dtype=float)
    if pitch_max is None or p.shape[-2] < 2:
        return p
    flat = np.ascontiguousarray(p.reshape(-1, p.shape[-2], 3))
    if depth_limit is None:
        cap = np.full(flat.shape[:2], np.inf)
    else:
        cap = np.ascontiguousarray(np.broadcast_to(
            depth_limit(flat[..., 0], flat[..., 1]), flat.shape[:2]), dtype=float)  # type: ignore[operator]
    z = np.empty(flat.shape[:2])
    climb_profile_kernel(flat, cap, math.tan(CLIMB_PROFILE_SHARE * float(pitch_max)), z)
    out = flat.copy()
    out[..., 2] = z
    return out.reshape(p.shape)


def is_steady(current: CurrentField) -> bool:
    """True when ``current`` declares that it does not depend on time (one marching pass suffices)."""
    return bool(current.is_steady())


@dataclass
class Motion:
    """Per-segment motion along one or many polylines (leading axes = population).

    All arrays have shape ``(..., n - 1)`` (segments) except ``times`` ``(..., n)``.
    Velocities are water-referenced body-frame components (module docs).
    """

    ds: FloatArray  #: segment length [m]
    dt: FloatArray  #: segment duration [s] (floor speed on segments that cannot be held)
    times: FloatArray  #: time at each sample [s]
    ground_speed: FloatArray  #: s [m/s] (may be <= 0 where not holdable)
    water_speed: FloatArray  #: |w| [m/s]
    surge: FloatArray  #: w . body x [m/s]
    sway: FloatArray  #: w . body y [m/s], positive to port
    heave: FloatArray  #: w . body z [m/s], positive down
    heading: FloatArray  #: body yaw psi [rad], counter-clockwise from east
    pitch: FloatArray  #: body pitch theta [rad], nose up positive
    feasible: BoolArray  #: segment holdable in the current


def frame_of(limits: VehicleLimits | None) -> tuple[float, bool]:
    """(surge cap [m/s] or -1, crab?) of a vehicle's limits."""
    if limits is None:
        return -1.0, False
    return float(limits.surge_max), limits.body_frame == "crab"


def body_motion(
    tangent: FloatArray, cu: FloatArray, cv: FloatArray, speed: float, limits: VehicleLimits | None
) -> tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, BoolArray
]:
    """:func:`body_velocity` over arrays: tangents ``(..., 3)``, currents ``(...)``.

    Returns ``(ground_speed, water_speed, surge, sway, heave, heading, pitch, holdable)``,
    each of shape ``(...)``.
    """
    shape = np.shape(cu)
    flat = [np.ascontiguousarray(np.broadcast_to(a, shape), dtype=float).ravel()
            for a in (tangent[..., 0], tangent[..., 1], tangent[..., 2], cu, cv)]
    out = np.empty((7, flat[0].size))
    ok = np.empty(flat[0].size, dtype=np.bool_)
    cap, crab = frame_of(limits)
    tx, ty, tz, cu_f, cv_f = flat
    body_kernel(tx, ty, tz, cu_f, cv_f, float(speed), cap, crab, out, ok)
    g, w, surge, sway, heave, heading, pitch = (out[j].reshape(shape) for j in range(7))
    holdable: BoolArray = ok.reshape(shape)
    return g, w, surge, sway, heave, heading, pitch, holdable


def track_motion(
    tangent: FloatArray, cu: FloatArray, cv: FloatArray, speed: float, limits: VehicleLimits | None
) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
    """``(ground_speed, surge, sway, holdable)`` of :func:`body_motion`, the same numbers, for
    the searches that read nothing else (the lattices, the ``flyable`` estimate's grid): no
    heading, pitch or heave, each of which costs an ``atan2`` or a row of the output."""
    shape = np.shape(cu)
    tx, ty, cu_f, cv_f = (np.ascontiguousarray(np.broadcast_to(a, shape), dtype=float).ravel()
                          for a in (tangent[..., 0], tangent[..., 1], cu, cv))
    out = np.empty((3, tx.size))
    ok = np.empty(tx.size, dtype=np.bool_)
    cap, crab = frame_of(limits)
    track_speeds_kernel(tx, ty, cu_f, cv_f, float(speed), cap, crab, out, ok)
    g, surge, sway = (out[j].reshape(shape) for j in range(3))
    return g, surge, sway, ok.reshape(shape)


def junction_turn_rates(angle_a: ArrayLike, angle_b: ArrayLike, dt_a: ArrayLike, dt_b: ArrayLike) -> FloatArray:
    """:func:`turn_rate` element by element over arrays (the same operations): the rate
    [rad/s] of the turn from segments of angle ``angle_a`` and duration ``dt_a`` [s] into
    segments ``angle_b``, ``dt_b``."""
    a = np.asarray(angle_b, dtype=float) - np.asarray(angle_a, dtype=float)
    wrapped = a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi))
    return np.asarray(wrapped / np.maximum(0.5 * (np.asarray(dt_a, dtype=float) + np.asarray(dt_b, dtype=float)),
                                           1e-9))


def turn_rates(
    angle: FloatArray, dt: FloatArray, entry_angle: float | None = None, entry_dt: float = 0.0
) -> FloatArray:
    """Turn rate [rad/s] at the start vertex of every segment, shape ``(..., n_seg)``.

    Element ``k > 0`` is :func:`turn_rate` from segment ``k - 1`` into ``k``;
    element 0 is the junction from the segment flown before (``entry_angle``
    [rad], ``entry_dt`` [s]), or 0 when there is none.  Works for yaw
    (headings) and pitch alike.
    """
    a = np.asarray(angle, dtype=float)
    d = np.asarray(dt, dtype=float)
    out = np.zeros(a.shape)
    if a.shape[-1] >= 2:
        out[..., 1:] = junction_turn_rates(a[..., :-1], a[..., 1:], d[..., :-1], d[..., 1:])
    if entry_angle is not None and a.shape[-1] >= 1:
        out[..., 0] = junction_turn_rates(entry_angle, a[..., 0], entry_dt, d[..., 0])
    return out


def turn_durations(dt: FloatArray, entry_dt: float | None = None) -> FloatArray:
    """Time [s] each vertex's turn is spread over, ``(dt_a + dt_b) / 2``, aligned as :func:`turn_rates`.

    Element 0 is 0 without an entry segment (no junction to count).
    """
    d = np.asarray(dt, dtype=float)
    out = np.zeros(d.shape)
    if d.shape[-1] >= 2:
        out[..., 1:] = 0.5 * (d[..., :-1] + d[..., 1:])
    if entry_dt is not None and d.shape[-1] >= 1:
        out[..., 0] = 0.5 * (entry_dt + d[..., 0])
    return out


def segment_motion(
    points: ArrayLike,
    t0: float,
    speed: float,
    current: CurrentField,
    limits: VehicleLimits | None = None,
    *,
    n_pass: int | None = None,
    times: ArrayLike | None = None,
    tol: float | None = None,
    angles: bool = True,
) -> Motion:
    """Integrate the motion model along polylines (module docs).

    Parameters
    ----------
    points : array (..., n, 3)
        Samples [m]; leading axes (e.g. the DE population) are vectorised.
    t0 : float
        Time at ``points[..., 0, :]`` [s].
    speed : float
        Maximum through-water speed ``V`` [m/s].
    current : CurrentField
        Horizontal current, evaluated at segment midpoints and midpoint times.
    limits : VehicleLimits or None
        The surge cap and the body frame; None: no cap (Zermelo setting).
    n_pass : int or None
        Fixed-point passes of the time march; None: 1 for a steady field,
        else 2 (predictor-corrector), or until ``tol`` if given.
    times : array (..., n) or None
        Initial time guess (default ``t0 + arc / V``).
    tol : float or None
        Iterate until the sample times change by less than ``tol`` seconds
        (at most 30 passes); overrides ``n_pass`` for time-varying fields.
    angles : bool
        False: the water speed, heave, heading and pitch are left NaN (the lattice
        searches read only the times, speeds, sway and holdability; the rest are the
        same numbers either way).

    Returns
    -------
    Motion
    """
    p = np.asarray(points, dtype=float)
    d = np.diff(p, axis=-2)
    ds = np.sqrt(np.einsum("...i,...i->...", d, d))
    with np.errstate(invalid="ignore", divide="ignore"):
        tan = np.where(ds[..., None] > MIN_SEGMENT, d / ds[..., None], 0.0)
    if ds.size and not np.all(ds > MIN_SEGMENT):
        # A (near) repeated sample has no direction of its own: it keeps the one before, so it
        # adds no turn (and a repeated first sample takes the next segment's).
        seg = np.arange(ds.shape[-1])
        idx = np.maximum.accumulate(np.where(ds > MIN_SEGMENT, seg, 0), axis=-1)
        first = np.argmax(ds > MIN_SEGMENT, axis=-1)[..., None]
        idx = np.where(np.cumsum(ds > MIN_SEGMENT, axis=-1) == 0, first, idx)
        tan = np.take_along_axis(tan, idx[..., None], axis=-2)
    mid = 0.5 * (p[..., :-1, :] + p[..., 1:, :])
    steady = is_steady(current)
    if times is None:
        cum = np.concatenate([np.zeros((*ds.shape[:-1], 1)), np.cumsum(ds, axis=-1)], axis=-1)
        t = t0 + cum / speed
    else:
        t = np.asarray(times, dtype=float)
    if steady:
        passes = 1
    elif tol is not None:
        passes = 30
    else:
        passes = 2 if n_pass is None else max(1, int(n_pass))
    floor = SPEED_FLOOR_FRACTION * speed
    for _ in range(passes):
        tm = 0.5 * (t[..., :-1] + t[..., 1:])
        cu, cv = current.velocity(tm, mid[..., 0], mid[..., 1])
        if angles:
            s, vw, surge, sway, heave, heading, pitch, held = body_motion(tan, cu, cv, speed, limits)
        else:
            s, surge, sway, held = track_motion(tan, cu, cv, speed, limits)
            vw = heave = heading = pitch = np.full(np.shape(s), np.nan)
        feasible = held.astype(bool)
        dt = ds / np.maximum(s, floor)
        t_new = t0 + np.concatenate([np.zeros((*ds.shape[:-1], 1)), np.cumsum(dt, axis=-1)], axis=-1)
        change = np.max(np.abs(t_new - t)) if t_new.size else 0.0
        t = t_new
        if tol is not None and change < tol:
            break
    return Motion(
        ds=ds,
        dt=dt,
        times=t,
        ground_speed=s,
        water_speed=vw,
        surge=surge,
        sway=sway,
        heave=heave,
        heading=heading,
        pitch=pitch,
        feasible=feasible,
    )


def kinematic_series(motion: Motion, entry: Entry | None = None) -> dict[str, FloatArray]:
    """The Fig. 10 series of one path: exactly the quantities the constraint checks use.

    Per segment, stamped at the segment mid-times ``t`` [s]: ``heading``,
    ``pitch`` [rad], ``surge``, ``sway``, ``heave``, ``water_speed``,
    ``ground_speed`` [m/s].  Per vertex, stamped at the start time ``t_turn``
    [s] of each segment: ``yaw_rate`` and ``pitch_rate`` [rad/s] of the turn
    into that segment (:func:`turn_rates`; element 0 is the junction from
    ``entry``, 0 without one).
    """
    t = 0.5 * (motion.times[:-1] + motion.times[1:])
    e_psi = None if entry is None else entry.heading
    e_th = None if entry is None else entry.pitch
    e_dt = 0.0 if entry is None else entry.segment_time
    return {
        "t": t,
        "t_turn": motion.times[:-1].copy(),
        "heading": motion.heading.copy(),
        "pitch": motion.pitch.copy(),
        "surge": motion.surge.copy(),
        "sway": motion.sway.copy(),
        "heave": motion.heave.copy(),
        "yaw_rate": turn_rates(motion.heading, motion.dt, e_psi, e_dt),
        "pitch_rate": turn_rates(motion.pitch, motion.dt, e_th, e_dt),
        "water_speed": motion.water_speed.copy(),
        "ground_speed": motion.ground_speed.copy(),
    }


def entry_of(points: ArrayLike, motion: Motion) -> Entry | None:
    """The :class:`Entry` a plan continuing from the end of ``points`` starts with (its last segment)."""
    p = np.asarray(points, dtype=float)
    if p.shape[0] < 2 or motion.ds.size == 0:
        return None
    k = int(np.flatnonzero(motion.ds > 1e-9)[-1]) if np.any(motion.ds > 1e-9) else -1
    if k < 0:
        return None
    d = p[k + 1] - p[k]
    return Entry(
        track_heading=float(math.atan2(d[1], d[0])),
        heading=float(motion.heading[k]),
        pitch=float(motion.pitch[k]),
        segment_time=float(motion.dt[k]),
    )


def traverse(
    points: ArrayLike,
    t0: float,
    speed: float,
    current: CurrentField,
    limits: VehicleLimits | None = None,
    *,
    tol: float = 1e-3,
) -> tuple[FloatArray, BoolArray]:
    """Times at which the vehicle passes each sample of a polyline, in the current.

    Parameters
    ----------
    points : array (n, 3)
        Track samples [m] (x east, y north, z depth down); a (n, 2) array gets z = 0.
    t0 : float
        Departure time [s].
    speed : float
        Maximum through-water speed [m/s].
    current : CurrentField
        Current, evaluated where and when the vehicle is (fixed point to ``tol``).
    limits : VehicleLimits or None
        The surge cap and body frame (module docs).
    tol : float
        Time tolerance [s] of the march for time-varying currents.

    Returns
    -------
    times : ndarray (n,)
        Pass times [s].  From the first sample the vehicle cannot reach (a
        segment where it cannot hold the track) on, the time is ``inf``.
    ok : ndarray (n,) bool
        ``ok[k]`` is False when the segment arriving at sample ``k`` (for
        ``k = 0``: the first segment) cannot be held.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError("points must be an (n, 3) array of [x, y, z] metres")
    if p.shape[1] == 2:
        p = np.column_stack([p, np.zeros(len(p))])
    if len(p) < 2:
        return np.full(len(p), float(t0)), np.ones(len(p), dtype=bool)
    return pass_times(segment_motion(p, t0, speed, current, limits, tol=tol))


def pass_times(motion: Motion) -> tuple[FloatArray, BoolArray]:
    """Sample times of one path's ``motion`` with ``inf`` from the first sample it cannot reach
    (a segment that cannot be held), and per-sample holdability, as :func:`traverse` returns them."""
    ok = np.concatenate([motion.feasible[:1], motion.feasible])
    times = np.array(motion.times, dtype=float)
    bad = np.flatnonzero(~motion.feasible)
    if bad.size:
        times[bad[0] + 1 :] = np.inf
    return times, ok

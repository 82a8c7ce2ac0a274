"""Motion of the vehicle along a given track in a current (DESIGN.md, paper eq. 11-12).

Model (path following with a crab angle)
----------------------------------------
A path is a polyline of samples ``p_0 .. p_{n-1}`` [m]; each segment ``k`` is
flown straight along its unit tangent ``t`` (3-D, z down).  The current
``c = (u, v, 0)`` is horizontal.  The vehicle chooses its through-water
velocity ``w`` (``|w| = V_w <= V``) so that the ground velocity ``g = w + c``
stays on the track, ``g = s t``.  Solving ``|s t - c| = V_w``::

    c_par  = c . t          (3-D dot product: a vertical track sees less current)
    c_perp^2 = |c|^2 - c_par^2
    q = sqrt(V_w^2 - c_perp^2)        # water-relative speed along the track
    s = c_par + q                      # ground speed

A segment is *holdable* only when ``c_perp^2 < V_w^2`` and ``s > 0``; other
segments are infeasible.  They are flagged (``ok``/``feasible`` False), and
the cost penalises them.  In the cost their time uses a floor speed
(``SPEED_FLOOR_FRACTION * V``) so DE still sees a finite gradient.  Pitch and
the vertical component: a 3-D tangent gets the same formula.  The vertical
part of ``w`` is ``s t_z`` (the current has none), and the pitch is
``atan2(-w_z, |w_h|)`` (nose up positive, z down).

Body frame and surge throttle (a physics decision)
--------------------------------------------------
Heading ``psi = atan2(w_y, w_x)`` [rad, counter-clockwise from east] is where
the hull points: a vehicle without side-slip through the water moves along
its body axis ``b = w / V_w``.  Surge and sway are the ground velocity along
and across that axis, as a DVL measures them: ``surge = g . b = s q / V_w``,
``sway = g . n`` with ``n = (-sin psi, cos psi, 0)`` (positive to port).  In
still water at full speed the surge equals ``V = 2.82 m/s``, more than the
paper's limit of 2.7 m/s.  So the vehicle **throttles**: its through-water
speed on a segment is ``V_w = min(V, V*)``, where ``V*`` gives
``surge = surge_max`` exactly.  Surge is monotone in ``q`` on the holdable
region, so ``V*`` is the root of the quartic ``(c_par + q)^2 q^2 =
L^2 (q^2 + c_perp^2)``.  We find it with safeguarded Newton steps from
``q(V)``.  This is the time-optimal choice for a given track: the ground speed
grows with ``q``, so the vehicle runs as fast as the limit allows.  Surge can
still exceed the limit when a following current alone exceeds it; that is
then a violation.  Every reported time uses the throttled speed, so
``time`` and the kinematic series agree.  With ``limits=None`` there is no
throttle (``V_w = V``).  That is the Zermelo setting of the analytic test
cases.

Time marching
-------------
``dt_k = |p_{k+1} - p_k| / s_k``, with the current taken at the segment
midpoint at the midpoint time ``(t_k + t_{k+1}) / 2`` (midpoint rule, second
order).  That time depends on the earlier segments.  Instead of a Python loop
over samples, we iterate a fixed point over all samples at once:
start from ``t = t0 + arc / V``, evaluate the current at those times, recompute
``t = t0 + cumsum(dt)``, and repeat.  A steady field needs exactly one pass.
For a time-varying field the error shrinks by a factor ``~ T |dc/dt| / s``
per pass, which is tiny for ocean currents that change over hours.
:func:`traverse` iterates to a tolerance (exact execution in the mission
loop).  The DE population cost uses a fixed two-pass predictor-corrector.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.env.currents import CurrentField, CurrentSum, LambOseenVortex, UniformCurrent

from .problem import VehicleLimits

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Ground-speed floor [fraction of V] used to time infeasible segments inside the cost only.
SPEED_FLOOR_FRACTION = 0.05


def is_steady(current: CurrentField) -> bool:
    """True when ``current`` is known not to depend on time (one marching pass suffices).

    Recognises the steady core fields and sums of them, and any field with a
    truthy ``steady`` attribute.  Unknown fields count as time-varying,
    which is always safe.
    """
    if getattr(current, "steady", False):
        return True
    if isinstance(current, UniformCurrent | LambOseenVortex):
        return True
    if isinstance(current, CurrentSum):
        return all(is_steady(f) for f in current.fields)
    return False


@dataclass
class Motion:
    """Per-segment motion along one or many polylines (leading axes = population).

    All arrays have shape ``(..., n - 1)`` (segments) except ``times`` ``(..., n)``.
    """

    ds: FloatArray  #: segment length [m]
    dt: FloatArray  #: segment duration [s] (floor speed on infeasible segments)
    times: FloatArray  #: time at each sample [s]
    ground_speed: FloatArray  #: s [m/s] (may be <= 0 where infeasible)
    water_speed: FloatArray  #: V_w [m/s]
    surge: FloatArray  #: [m/s]
    sway: FloatArray  #: [m/s]
    heading: FloatArray  #: psi [rad], counter-clockwise from east
    pitch: FloatArray  #: theta [rad], nose up positive
    feasible: BoolArray  #: segment holdable in the current


@numba.njit(cache=True, nogil=True)
def throttle_one(cp: float, c2: float, qf: float, limit: float) -> float:
    """Along-track water speed ``q`` of one segment under the surge throttle (module docs).

    ``cp`` is ``c_par``, ``c2`` is ``c_perp^2``, ``qf`` the full-speed ``q(V)`` [m/s].
    """
    l2 = limit * limit
    vw = math.sqrt(qf * qf + c2)
    if vw <= 0.0 or (cp + qf) * qf / vw <= limit:
        return qf
    # g(q) = (cp+q)^2 q^2 - L^2 (q^2 + c2) is increasing where surge is (module docs);
    # Newton from q = L - cp (the root without cross current) inside the bracket [0, q_full].
    lo, hi = 0.0, qf
    q = min(max(limit - cp, 0.0), qf)
    for _ in range(50):
        a = cp + q
        g = a * a * q * q - l2 * (q * q + c2)
        if g > 0.0:
            hi = q
        else:
            lo = q
        dg = 2.0 * a * q * q + 2.0 * a * a * q - 2.0 * l2 * q
        step = q - g / dg if dg != 0.0 else -1.0
        if not (lo <= step <= hi):
            step = 0.5 * (lo + hi)
        if abs(step - q) <= 1e-12 * limit:
            q = step
            break
        q = step
    # Land on the safe side of the root (surge <= limit up to round-off).
    a = cp + q
    g = a * a * q * q - l2 * (q * q + c2)
    if g > 0.0:
        dg = 2.0 * a * q * q + 2.0 * a * a * q - 2.0 * l2 * q
        q = q - (g / dg if dg > 0.0 else 0.0) - 1e-13 * limit
        a = cp + q
        if q < lo or a * a * q * q - l2 * (q * q + c2) > 0.0:
            q = lo
    # A following current alone faster than the limit: the root is q = 0 (pure drift,
    # heading undefined).  Keep a minimal way on so the heading stays along the track and
    # the surge (then ~ the current) is reported, and penalised, instead of 0/0.
    return max(q, min(1e-3, qf))


@numba.njit(cache=True, nogil=True)
def _throttle_kernel(cp: FloatArray, c2: FloatArray, q_full: FloatArray, limit: float) -> FloatArray:
    out = q_full.copy()
    for i in range(cp.size):
        out[i] = throttle_one(cp[i], c2[i], q_full[i], limit)
    return out


def _throttle_q(c_par: FloatArray, c_perp2: FloatArray, q_full: FloatArray, limit: float) -> FloatArray:
    """Along-track water speed ``q`` that keeps surge at ``limit`` where full speed exceeds it."""
    shape = q_full.shape
    out = _throttle_kernel(
        np.ascontiguousarray(c_par, dtype=np.float64).ravel(),
        np.ascontiguousarray(c_perp2, dtype=np.float64).ravel(),
        np.ascontiguousarray(q_full, dtype=np.float64).ravel(),
        float(limit),
    )
    return out.reshape(shape)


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
) -> Motion:
    """Integrate the crab-angle motion model along polylines.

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
        Enables the surge throttle (see module docs); None: ``V_w = V``.
    n_pass : int or None
        Fixed-point passes of the time march; None: 1 for a steady field,
        else 2 (predictor-corrector), or until ``tol`` if given.
    times : array (..., n) or None
        Initial time guess (default ``t0 + arc / V``).
    tol : float or None
        Iterate until the sample times change by less than ``tol`` seconds
        (at most 30 passes); overrides ``n_pass`` for time-varying fields.

    Returns
    -------
    Motion
    """
    p = np.asarray(points, dtype=float)
    d = np.diff(p, axis=-2)
    ds = np.sqrt(np.einsum("...i,...i->...", d, d))
    with np.errstate(invalid="ignore", divide="ignore"):
        tan = np.where(ds[..., None] > 1e-12, d / ds[..., None], 0.0)
    mid = 0.5 * (p[..., :-1, :] + p[..., 1:, :])
    tx, ty, tz = tan[..., 0], tan[..., 1], tan[..., 2]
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
        c_par = cu * tx + cv * ty
        c_perp2 = np.maximum(cu * cu + cv * cv - c_par * c_par, 0.0)
        disc = speed * speed - c_perp2
        q = np.sqrt(np.maximum(disc, 0.0))
        if limits is not None:
            q = _throttle_q(c_par, c_perp2, q, limits.surge_max)
        s = c_par + q
        feasible = (disc > 0) & (s > 0)
        dt = ds / np.maximum(s, floor)
        t_new = t0 + np.concatenate([np.zeros((*ds.shape[:-1], 1)), np.cumsum(dt, axis=-1)], axis=-1)
        change = np.max(np.abs(t_new - t)) if t_new.size else 0.0
        t = t_new
        if tol is not None and change < tol:
            break
    vw = np.sqrt(q * q + c_perp2)
    # Through-water velocity w = s t - c (the current has no vertical part).
    wx = s * tx - cu
    wy = s * ty - cv
    wz = s * tz
    heading = np.arctan2(wy, wx)
    pitch = np.arctan2(-wz, np.hypot(wx, wy))
    with np.errstate(invalid="ignore", divide="ignore"):
        surge = np.where(vw > 0, s * q / vw, 0.0)
    sway = s * (-tx * np.sin(heading) + ty * np.cos(heading))
    return Motion(
        ds=ds,
        dt=dt,
        times=t,
        ground_speed=s,
        water_speed=vw,
        surge=surge,
        sway=sway,
        heading=heading,
        pitch=pitch,
        feasible=feasible,
    )


def yaw_rates(heading: FloatArray, dt: FloatArray) -> FloatArray:
    """Yaw rate [rad/s] between consecutive segments, shape ``(..., n_seg - 1)``.

    The heading change (wrapped to (-pi, pi]) divided by the time between
    the segment mid-times ``(dt_k + dt_{k+1}) / 2``.
    """
    dpsi = np.diff(heading, axis=-1)
    dpsi = (dpsi + np.pi) % (2.0 * np.pi) - np.pi
    tau = 0.5 * (dt[..., :-1] + dt[..., 1:])
    return dpsi / np.maximum(tau, 1e-9)


def kinematic_series(motion: Motion) -> dict[str, FloatArray]:
    """The Fig. 10 series of one path, per segment, stamped at the segment mid-times.

    Keys: ``t`` [s], ``heading``, ``pitch`` [rad], ``surge``, ``sway``,
    ``water_speed``, ``ground_speed`` [m/s], ``yaw_rate`` [rad/s] (the yaw rate of
    a segment is the central difference of the unwrapped heading over the mid-times).
    """
    t = 0.5 * (motion.times[:-1] + motion.times[1:])
    heading = np.unwrap(motion.heading)
    if heading.size >= 2:
        yaw = np.gradient(heading, t) if np.all(np.diff(t) > 0) else np.zeros_like(heading)
    else:
        yaw = np.zeros_like(heading)
    return {
        "t": t,
        "heading": motion.heading.copy(),
        "pitch": motion.pitch.copy(),
        "surge": motion.surge.copy(),
        "sway": motion.sway.copy(),
        "yaw_rate": yaw,
        "water_speed": motion.water_speed.copy(),
        "ground_speed": motion.ground_speed.copy(),
    }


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
        Enables the surge throttle (module docs).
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
    m = segment_motion(p, t0, speed, current, limits, tol=tol)
    ok = np.concatenate([m.feasible[:1], m.feasible])
    times = m.times.copy()
    bad = np.flatnonzero(~m.feasible)
    if bad.size:
        times[bad[0] + 1 :] = np.inf
    return times, ok

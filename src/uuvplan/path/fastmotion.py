"""Fused numba kernel of the motion model for the DE population cost (vortex currents).

The optimisation cost evaluates ~10^4 candidate paths of ~100 segments per
leg.  With the generic :func:`~uuvplan.path.kinematics.segment_motion`, about
half of that time goes into the current field's Python/numpy layers (vortex
parameter processes, broadcasting).  For the vortex fields of the paper
(:class:`~uuvplan.env.currents.VortexField`, steady
:class:`~uuvplan.env.currents.LambOseenVortex`, uniform currents and sums of
them) this module tabulates the field once per leg and integrates every path
in one compiled loop.

Exactness of the current
------------------------
A :class:`VortexField` evaluates its parameter processes ``h(t)`` exactly at
knots ``k * NOISE_KNOT`` and interpolates them linearly in between
(:meth:`VortexField._noise`).  The centre, the relative radius
``l(t) / l`` and the relative peak speed ``U(t)`` are affine in ``h``, so the
table stores them at the knots of the leg's time window (from the public
:meth:`VortexField.parameters`) and the kernel interpolates them linearly,
then forms ``l = l_mean * lrel`` and ``S = S_mean * U * lrel`` as the field
does.  The kernel's current is therefore the field's own current (to
round-off), not an approximation.  Times outside the window are detected and
the window is widened.

Time march
----------
Unlike the vectorised fixed-point march of
:func:`~uuvplan.path.kinematics.segment_motion`, the kernel marches along
each path: segment ``k`` is timed at its midpoint time predicted from the
previous segment's ground speed (``n_iter = 1``, the default; ``n_iter = 2``
corrects it once with the segment's own speed).  The predictor alone resolves
the implicit midpoint rule to far below a second for ocean currents (they
change over hours), the same
model the final :func:`~uuvplan.path.kinematics.traverse` integrates to 1 ms.
The returned path's reported time always comes from that exact evaluation in
the true field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from uuvplan.env.currents import (
    NOISE_KNOT,
    CurrentField,
    CurrentSum,
    LambOseenVortex,
    UniformCurrent,
    VortexField,
)

from .kinematics import MIN_SEGMENT, SPEED_FLOOR_FRACTION, Motion, body_velocity, frame_of
from .problem import VehicleLimits

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class VortexTable:
    """A sum of Lamb-Oseen vortices plus a uniform part, tabulated on time knots.

    ``cx, cy, lrel, peak`` have shape ``(n_knots, n)``: centre [m], relative
    radius and relative strength factor at ``t_k = (k0 + k) * knot`` [s];
    ``radius`` and ``strength`` ``(n,)`` are the mean core radius [m] and
    strength [m^2/s]; ``u0, v0`` [m/s] the uniform part.
    """

    k0: int
    knot: float
    cx: FloatArray
    cy: FloatArray
    lrel: FloatArray
    peak: FloatArray
    radius: FloatArray
    strength: FloatArray
    u0: float
    v0: float

    @property
    def t_end(self) -> float:
        """Last time [s] the table covers."""
        return (self.k0 + self.cx.shape[0] - 1) * self.knot


def _members(current: CurrentField) -> list[CurrentField] | None:
    if isinstance(current, CurrentSum):
        out: list[CurrentField] = []
        for f in current.fields:
            sub = _members(f)
            if sub is None:
                return None
            out += sub
        return out
    if isinstance(current, VortexField | LambOseenVortex | UniformCurrent):
        return [current]
    return None


def supports(current: CurrentField) -> bool:
    """True when :func:`vortex_table` can tabulate ``current``."""
    return _members(current) is not None


def vortex_table(current: CurrentField, t_lo: float, t_hi: float) -> VortexTable | None:
    """Tabulate ``current`` over ``[t_lo, t_hi]`` [s]; None when the field is not a vortex sum."""
    members = _members(current)
    if members is None:
        return None
    knot = float(NOISE_KNOT)
    k0 = math.floor(t_lo / knot)
    k1 = math.floor(t_hi / knot) + 1
    kt = np.arange(k0, k1 + 1, dtype=float) * knot
    nk = kt.size
    cols: dict[str, list[FloatArray]] = {k: [] for k in ("cx", "cy", "lrel", "peak", "radius", "strength")}
    u0 = v0 = 0.0
    for f in members:
        if isinstance(f, UniformCurrent):
            u0 += float(f.u)
            v0 += float(f.v)
        elif isinstance(f, LambOseenVortex):
            cols["cx"].append(np.full((nk, 1), float(f.x)))
            cols["cy"].append(np.full((nk, 1), float(f.y)))
            cols["lrel"].append(np.ones((nk, 1)))
            cols["peak"].append(np.ones((nk, 1)))
            cols["radius"].append(np.array([float(f.radius)]))
            cols["strength"].append(np.array([float(f.strength)]))
        elif isinstance(f, VortexField) and f.count:
            cx, cy, rad, s = f.parameters(kt)
            lrel = rad / f.radius
            mean_s = np.where(f.strength != 0.0, f.strength, 1.0)
            peak = np.where(f.strength != 0.0, s / (mean_s * lrel), 1.0)
            cols["cx"].append(cx)
            cols["cy"].append(cy)
            cols["lrel"].append(lrel)
            cols["peak"].append(peak)
            cols["radius"].append(np.asarray(f.radius, dtype=float))
            cols["strength"].append(np.asarray(f.strength, dtype=float))
    if cols["radius"]:
        arrays = {k: np.ascontiguousarray(np.concatenate(v, axis=-1), dtype=float) for k, v in cols.items()}
    else:
        arrays = {k: np.zeros((nk, 0)) for k in ("cx", "cy", "lrel", "peak")}
        arrays["radius"] = arrays["strength"] = np.zeros(0)
    return VortexTable(k0=k0, knot=knot, u0=u0, v0=v0, **arrays)


@numba.njit(cache=True, nogil=True)
def _current(t: float, x: float, y: float, k0: int, knot: float, cx: FloatArray, cy: FloatArray,
             lrel: FloatArray, peak: FloatArray, radius: FloatArray, strength: FloatArray,
             u0: float, v0: float) -> tuple[float, float, bool]:
    s = t / knot
    kf = math.floor(s)
    j = int(kf) - k0
    nk = cx.shape[0]
    ok = True
    if j < 0:
        j, w, ok = 0, 0.0, False
    elif j >= nk - 1:
        j, w, ok = nk - 2, 1.0, False
    else:
        w = s - kf
    u, v = u0, v0
    two_pi = 2.0 * math.pi
    for i in range(radius.size):
        x0 = cx[j, i] + w * (cx[j + 1, i] - cx[j, i])
        y0 = cy[j, i] + w * (cy[j + 1, i] - cy[j, i])
        lr = lrel[j, i] + w * (lrel[j + 1, i] - lrel[j, i])
        pk = peak[j, i] + w * (peak[j + 1, i] - peak[j, i])
        rad = radius[i] * lr
        st = strength[i] * pk * lr
        dx = x - x0
        dy = y - y0
        r2 = dx * dx + dy * dy
        l2 = rad * rad
        if r2 > 40.0 * l2:
            factor = 1.0 / r2  # exp(-40) < 5e-18: the core term is below round-off
        elif r2 > 1e-12 * l2:
            factor = -math.expm1(-r2 / l2) / r2
        else:
            factor = 1.0 / l2
        k = st * factor / two_pi
        u -= k * dy
        v += k * dx
    return u, v, ok


@numba.njit(cache=True, nogil=True)
def _table_velocity(t: FloatArray, x: FloatArray, y: FloatArray, k0: int, knot: float, cx: FloatArray,
                    cy: FloatArray, lrel: FloatArray, peak: FloatArray, radius: FloatArray, strength: FloatArray,
                    u0: float, v0: float) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    u = np.empty(t.size)
    v = np.empty(t.size)
    ok = np.empty(t.size, dtype=np.bool_)
    for i in range(t.size):
        u[i], v[i], ok[i] = _current(t[i], x[i], y[i], k0, knot, cx, cy, lrel, peak, radius, strength, u0, v0)
    return u, v, ok


def table_velocity(table: VortexTable, t: FloatArray, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Current ``(u, v)`` [m/s] of a tabulated field at times ``t`` [s] and points ``(x, y)`` [m] (1-D).

    Raises ValueError for a time outside the table.
    """
    ta, xa, ya = (np.ascontiguousarray(np.ravel(a), dtype=float) for a in np.broadcast_arrays(t, x, y))
    u, v, ok = _table_velocity(ta, xa, ya, table.k0, table.knot, table.cx, table.cy, table.lrel, table.peak,
                               table.radius, table.strength, table.u0, table.v0)
    if not ok.all():
        raise ValueError("time outside the tabulated window")
    return u, v


@numba.njit(cache=True, nogil=True)
def _segment(pts: FloatArray, p: int, k: int) -> tuple[float, float, float, float]:
    """Length [m] and unit direction of segment ``k`` of path ``p`` (zero direction if degenerate)."""
    dx = pts[p, k + 1, 0] - pts[p, k, 0]
    dy = pts[p, k + 1, 1] - pts[p, k, 1]
    dz = pts[p, k + 1, 2] - pts[p, k, 2]
    ds = math.sqrt(dx * dx + dy * dy + dz * dz)
    if ds > 0.0:
        return ds, dx / ds, dy / ds, dz / ds
    return ds, 0.0, 0.0, 0.0


@numba.njit(cache=True, nogil=True)
def _march(pts: FloatArray, t0: float, speed: float, cap: float, crab: bool, k0: int, knot: float, cx: FloatArray,
           cy: FloatArray, lrel: FloatArray, peak: FloatArray, radius: FloatArray, strength: FloatArray,
           u0: float, v0: float, out: FloatArray, feas: NDArray[np.bool_], times: FloatArray,
           n_iter: int) -> bool:
    """March every path of ``pts (P, n, 3)``; fills ``out (9, P, n-1)``, ``feas``, ``times``.

    ``out`` rows: ds, dt, ground speed, water speed, surge, sway, heave, heading, pitch
    (:func:`uuvplan.path.kinematics.body_velocity`).  Returns False when a time left the table.
    """
    npath, n = pts.shape[0], pts.shape[1]
    floor = SPEED_FLOOR_FRACTION * speed
    inside = True
    for p in range(npath):
        t = t0
        times[p, 0] = t0
        s_prev = speed
        tx, ty, tz = 1.0, 0.0, 0.0
        for k in range(n - 1):
            ds, ux, uy, uz = _segment(pts, p, k)
            if ds > MIN_SEGMENT:
                tx, ty, tz = ux, uy, uz
            elif k == 0:  # a repeated sample keeps the direction of its neighbour (kinematics)
                for j in range(1, n - 1):
                    el, ux, uy, uz = _segment(pts, p, j)
                    if el > MIN_SEGMENT:
                        tx, ty, tz = ux, uy, uz
                        break
            mx = 0.5 * (pts[p, k, 0] + pts[p, k + 1, 0])
            my = 0.5 * (pts[p, k, 1] + pts[p, k + 1, 1])
            s = s_prev
            vw = surge = sway = heave = psi = theta = 0.0
            held = False
            for _ in range(n_iter):  # predictor (previous speed)[, corrector (own speed)]
                tm = t + 0.5 * ds / max(s, floor)
                cu, cv, ok = _current(tm, mx, my, k0, knot, cx, cy, lrel, peak, radius, strength, u0, v0)
                if not ok:
                    inside = False
                s, vw, surge, sway, heave, psi, theta, held = body_velocity(tx, ty, tz, cu, cv, speed, cap, crab)
            dt = ds / max(s, floor)
            t += dt
            times[p, k + 1] = t
            s_prev = s
            out[0, p, k] = ds
            out[1, p, k] = dt
            out[2, p, k] = s
            out[3, p, k] = vw
            out[4, p, k] = surge
            out[5, p, k] = sway
            out[6, p, k] = heave
            out[7, p, k] = psi
            out[8, p, k] = theta
            feas[p, k] = held
    return inside


class FastMotion:
    """Population motion for one leg with a tabulated vortex current (module docs).

    Parameters
    ----------
    current : CurrentField
        A field for which :func:`supports` is True.
    t0 : float
        Departure time [s].
    horizon : float
        Initial time window [s] after ``t0`` (widened on demand).
    """

    def __init__(self, current: CurrentField, t0: float, horizon: float, n_iter: int = 1) -> None:
        self.current = current
        self.n_iter = int(n_iter)
        self.t0 = float(t0)
        self._build(horizon)

    def _build(self, horizon: float) -> None:
        table = vortex_table(self.current, self.t0, self.t0 + max(horizon, 60.0))
        assert table is not None
        self.table = table
        self.horizon = horizon

    def motion(self, points: FloatArray, speed: float, limits: VehicleLimits | None) -> Motion:
        """:class:`~uuvplan.path.kinematics.Motion` of paths ``points (..., n, 3)``."""
        p = np.ascontiguousarray(points, dtype=float)
        lead = p.shape[:-2]
        flat = p.reshape(-1, p.shape[-2], 3)
        npath, n = flat.shape[0], flat.shape[1]
        cap, crab = frame_of(limits)
        while True:
            tb = self.table
            out = np.empty((9, npath, n - 1))
            feas = np.empty((npath, n - 1), dtype=np.bool_)
            times = np.empty((npath, n))
            inside = _march(flat, self.t0, float(speed), cap, crab, tb.k0, tb.knot, tb.cx, tb.cy, tb.lrel, tb.peak,
                            tb.radius, tb.strength, tb.u0, tb.v0, out, feas, times, self.n_iter)
            if inside or not np.all(np.isfinite(times)):
                break
            # A slow path ran past the table: widen it to cover the latest time and redo.
            self._build(max(2.0 * self.horizon, 1.2 * (float(times.max()) - self.t0)))
        shp = (*lead, n - 1)
        return Motion(
            ds=out[0].reshape(shp),
            dt=out[1].reshape(shp),
            times=times.reshape((*lead, n)),
            ground_speed=out[2].reshape(shp),
            water_speed=out[3].reshape(shp),
            surge=out[4].reshape(shp),
            sway=out[5].reshape(shp),
            heave=out[6].reshape(shp),
            heading=out[7].reshape(shp),
            pitch=out[8].reshape(shp),
            feasible=feas.reshape(shp),
        )

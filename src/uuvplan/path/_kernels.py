"""The compiled formulas of the inner layer, in one place (numba, ``cache=True``).

* the motion model: :func:`body_velocity` (time-optimal motion along a track in a
  current, water-referenced surge/sway/heave; :mod:`uuvplan.path.kinematics` has
  the model and its documentation) and :func:`turn_rate` (the one yaw-rate rule);
* the vortex current of a tabulated field (:func:`current_at`, see
  :class:`uuvplan.env.currents.VortexTable`) and the march of a whole DE
  population through it (:func:`march`, :mod:`uuvplan.path.fastmotion`);
* the path cost's penalties (:func:`penalty_kernel`) and the obstacle clearance
  lower bound (:func:`clearance_kernel`) of :mod:`uuvplan.path.cost`;
* the climb-limited depth profile of a vehicle with a pitch limit
  (:func:`climb_profile_kernel`, :func:`uuvplan.path.kinematics.climb_limited`).

The lattice searches' edge and turn passes are in :mod:`uuvplan.path._lattice_kernels`.

The modules named above hold the Python API, the documentation of each model
and the numpy versions used over arrays; tests compare the two.

The kernels are compiled with numba's ``error_model="numpy"``: a float division by
zero gives ``inf`` or NaN, as numpy does, instead of raising, so numba leaves out the
test before every division (about 3 % of the DE cost's time; every divisor here is
floored away from zero, and the results are the same bit for bit).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Ground-speed floor [fraction of V] used to time infeasible segments inside the cost only.
SPEED_FLOOR_FRACTION = 0.05
#: Segments shorter than this [m] carry no direction of their own (a repeated sample).
MIN_SEGMENT = 1e-6
#: Round-off tolerance on the kinematic limits (the surge throttle lands exactly on the limit).
LIMIT_TOL = 1e-6


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _along_track(tx: float, ty: float, cu: float, cv: float, speed: float, surge_cap: float, crab: bool
                 ) -> tuple[float, float, float, float, bool]:
    """The first steps of :func:`body_velocity`: the current along the track ``cp`` and
    across it squared ``c2`` [m/s, m^2/s^2], the water speed along it ``q`` and the ground
    speed ``s`` [m/s], and whether the track can be held."""
    cp = cu * tx + cv * ty
    c2 = max(cu * cu + cv * cv - cp * cp, 0.0)
    vmax = speed
    if crab and surge_cap > 0.0:
        vmax = min(speed, surge_cap)
    disc = vmax * vmax - c2
    q = math.sqrt(max(disc, 0.0))
    if not crab and surge_cap > 0.0:
        q = min(q, surge_cap)
    s = cp + q
    return cp, c2, q, s, disc > 0.0 and s > 0.0


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def track_speeds(tx: float, ty: float, cu: float, cv: float, speed: float, surge_cap: float, crab: bool
                 ) -> tuple[float, float, float, bool]:
    """What :func:`body_velocity` gives for ``(ground_speed, surge, sway, holdable)``, the same
    numbers (the track's vertical part enters none of them), without the angles (two ``atan2``)."""
    _, c2, q, s, holdable = _along_track(tx, ty, cu, cv, speed, surge_cap, crab)
    if crab:
        return s, math.sqrt(q * q + c2), 0.0, holdable
    th = math.sqrt(tx * tx + ty * ty)
    sway = (cu * ty - cv * tx) / th if th > 1e-12 else -cv
    return s, q, sway, holdable


@numba.njit(cache=True, nogil=True, error_model="numpy")
def track_speeds_kernel(tx: FloatArray, ty: FloatArray, cu: FloatArray, cv: FloatArray, speed: float,
                        surge_cap: float, crab: bool, out: FloatArray, ok: BoolArray) -> None:
    """:func:`track_speeds` over arrays: ``out (3, n)`` ground speed, surge, sway [m/s]."""
    for i in range(tx.size):
        s, surge, sway, held = track_speeds(tx[i], ty[i], cu[i], cv[i], speed, surge_cap, crab)
        out[0, i] = s
        out[1, i] = surge
        out[2, i] = sway
        ok[i] = held


@numba.njit(cache=True, nogil=True, error_model="numpy")
def heading_mask_kernel(cu: FloatArray, cv: FloatArray, cos_h: FloatArray, sin_h: FloatArray, speed: float,
                        surge_cap: float, crab: bool, sway_max: float, surge_limit: float, out: BoolArray) -> None:
    """``out[i, b]``: heading ``b`` (unit track ``(cos_h[b], sin_h[b], 0)``) can be held at
    point ``i`` in the current ``(cu[i], cv[i])`` with ``|sway| <= sway_max`` and
    ``surge <= surge_limit`` (:func:`track_speeds`)."""
    for i in range(cu.size):
        for b in range(cos_h.size):
            _, surge, sway, held = track_speeds(cos_h[b], sin_h[b], cu[i], cv[i], speed, surge_cap, crab)
            out[i, b] = held and abs(sway) <= sway_max and surge <= surge_limit


@numba.njit(cache=True, nogil=True, error_model="numpy")
def body_velocity(tx: float, ty: float, tz: float, cu: float, cv: float, speed: float, surge_cap: float,
                  crab: bool) -> tuple[float, float, float, float, float, float, float, bool]:
    """Time-optimal motion along unit tangent ``t`` in current ``(cu, cv)`` (:mod:`uuvplan.path.kinematics`).

    Parameters
    ----------
    tx, ty, tz : float
        Unit track tangent (x east, y north, z down).
    cu, cv : float
        Current [m/s] east and north.
    speed : float
        Largest through-water speed ``V`` [m/s].
    surge_cap : float
        Surge limit [m/s]; ``<= 0`` for none.
    crab : bool
        Body frame ``"crab"`` (hull along ``w``) instead of ``"track"``.

    Returns
    -------
    ground_speed, water_speed, surge, sway, heave [m/s], heading, pitch [rad], holdable
    """
    cp, c2, q, s, holdable = _along_track(tx, ty, cu, cv, speed, surge_cap, crab)
    vw = math.sqrt(q * q + c2)
    th = math.sqrt(tx * tx + ty * ty)
    if crab:
        wx = s * tx - cu
        wy = s * ty - cv
        wz = s * tz
        wh = math.sqrt(wx * wx + wy * wy)
        heading = math.atan2(wy, wx)
        pitch = math.atan2(-wz, wh)
        return s, vw, vw, 0.0, 0.0, heading, pitch, holdable
    if th > 1e-12:
        heading = math.atan2(ty, tx)
        # sway = w . n with n = (-t_y, t_x, 0) / |t_h|; w . n = -c . n (g is along t)
        sway = (cu * ty - cv * tx) / th
        # heave = w . b_z with b_z = (-t_x t_z, -t_y t_z, |t_h|^2) / |t_h| (down, normal to t and n)
        heave = tz * cp / th
    else:  # a vertical track: the heading is undefined, take east (n north, b_z = (-t_z, 0, 0))
        heading = 0.0
        sway = -cv
        heave = tz * cu
    pitch = math.atan2(-tz, th)
    return s, vw, q, sway, heave, heading, pitch, holdable


@numba.njit(cache=True, nogil=True, error_model="numpy")
def cost_velocity(tx: float, ty: float, tz: float, cu: float, cv: float, speed: float, surge_cap: float,
                  crab: bool, with_pitch: bool) -> tuple[float, float, float, float, float, bool]:
    """What the path cost reads of :func:`body_velocity`: ``(ground_speed, surge, sway, heading,
    pitch, holdable)``, the same numbers; the pitch (an ``atan2``) only ``with_pitch``, else 0."""
    _, c2, q, s, holdable = _along_track(tx, ty, cu, cv, speed, surge_cap, crab)
    pitch = 0.0
    if crab:
        wx = s * tx - cu
        wy = s * ty - cv
        if with_pitch:
            wz = s * tz
            pitch = math.atan2(-wz, math.sqrt(wx * wx + wy * wy))
        return s, math.sqrt(q * q + c2), 0.0, math.atan2(wy, wx), pitch, holdable
    th = math.sqrt(tx * tx + ty * ty)
    if th > 1e-12:
        heading = math.atan2(ty, tx)
        sway = (cu * ty - cv * tx) / th
    else:
        heading = 0.0
        sway = -cv
    if with_pitch:
        pitch = math.atan2(-tz, th)
    return s, q, sway, heading, pitch, holdable


@numba.njit(cache=True, nogil=True, error_model="numpy")
def body_kernel(tx: FloatArray, ty: FloatArray, tz: FloatArray, cu: FloatArray, cv: FloatArray, speed: float,
                 surge_cap: float, crab: bool, out: FloatArray, ok: BoolArray) -> None:
    for i in range(tx.size):
        s, vw, surge, sway, heave, psi, theta, held = body_velocity(
            tx[i], ty[i], tz[i], cu[i], cv[i], speed, surge_cap, crab)
        out[0, i] = s
        out[1, i] = vw
        out[2, i] = surge
        out[3, i] = sway
        out[4, i] = heave
        out[5, i] = psi
        out[6, i] = theta
        ok[i] = held


@numba.njit(cache=True, nogil=True, error_model="numpy")
def wrap_angle(a: float) -> float:
    """Angle [rad] wrapped to [-pi, pi)."""
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def turn_rate(angle_a: float, angle_b: float, dt_a: float, dt_b: float) -> float:
    """Rate [rad/s] of the turn at the vertex from segment ``a`` into segment ``b`` (:mod:`uuvplan.path.kinematics`)."""
    return wrap_angle(angle_b - angle_a) / max(0.5 * (dt_a + dt_b), 1e-9)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def current_at(t: float, x: float, y: float, k0: int, knot: float, cx: FloatArray, cy: FloatArray,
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
        elif r2 >= l2:
            # 1 - exp(-x) loses under a bit for x >= 1 (exp(-x) <= 1/e) and exp is twice as fast
            factor = (1.0 - math.exp(-r2 / l2)) / r2
        elif r2 > 1e-12 * l2:
            factor = -math.expm1(-r2 / l2) / r2
        else:
            factor = 1.0 / l2
        k = st * factor / two_pi
        u -= k * dy
        v += k * dx
    return u, v, ok


@numba.njit(cache=True, nogil=True, error_model="numpy")
def table_velocity_kernel(t: FloatArray, x: FloatArray, y: FloatArray, k0: int, knot: float, cx: FloatArray,
                    cy: FloatArray, lrel: FloatArray, peak: FloatArray, radius: FloatArray, strength: FloatArray,
                    u0: float, v0: float) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    u = np.empty(t.size)
    v = np.empty(t.size)
    ok = np.empty(t.size, dtype=np.bool_)
    for i in range(t.size):
        u[i], v[i], ok[i] = current_at(t[i], x[i], y[i], k0, knot, cx, cy, lrel, peak, radius, strength, u0, v0)
    return u, v, ok


@numba.njit(cache=True, nogil=True, error_model="numpy")
def segment(pts: FloatArray, p: int, k: int) -> tuple[float, float, float, float]:
    """Length [m] and unit direction of segment ``k`` of path ``p`` (zero direction if degenerate)."""
    dx = pts[p, k + 1, 0] - pts[p, k, 0]
    dy = pts[p, k + 1, 1] - pts[p, k, 1]
    dz = pts[p, k + 1, 2] - pts[p, k, 2]
    ds = math.sqrt(dx * dx + dy * dy + dz * dz)
    if ds > 0.0:
        return ds, dx / ds, dy / ds, dz / ds
    return ds, 0.0, 0.0, 0.0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def march(pts: FloatArray, t0: float, speed: float, cap: float, crab: bool, k0: int, knot: float, cx: FloatArray,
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
            ds, ux, uy, uz = segment(pts, p, k)
            if ds > MIN_SEGMENT:
                tx, ty, tz = ux, uy, uz
            elif k == 0:  # a repeated sample keeps the direction of its neighbour (kinematics)
                for j in range(1, n - 1):
                    el, ux, uy, uz = segment(pts, p, j)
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
                cu, cv, ok = current_at(tm, mx, my, k0, knot, cx, cy, lrel, peak, radius, strength, u0, v0)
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


@numba.njit(cache=True, nogil=True, error_model="numpy")
def penalty_kernel(pts: FloatArray, ds: FloatArray, dt: FloatArray, times: FloatArray, surge: FloatArray,
                    sway: FloatArray, heading: FloatArray, pitch: FloatArray, feasible: NDArray[np.bool_],
                    clear: FloatArray,
                    has_obs: bool, dist: FloatArray, has_land: bool, area: FloatArray, origin: FloatArray,
                    cell: FloatArray,
                    lim: FloatArray, has_lim: bool, obs_rate: float, entry: FloatArray, has_entry: bool,
                    out: FloatArray) -> None:
    """:func:`path_penalties` for paths ``(P, n, 3)`` in one compiled loop; ``out (9, P)``.

    Rows: time, length, then the penalties in :data:`PENALTY_KEYS` order.
    ``lim`` = (surge_max, tightened sway_max, tightened yaw_rate_max, tightened
    pitch_max [rad], ``inf`` for none); ``area``
    = (xmin, ymin, xmax, ymax); ``origin`` the land raster's (xmin, ymin) and
    ``cell`` its cell size (dx, dy) [m]; ``entry`` = (heading [rad], segment time [s]) of the
    segment flown into the start (used when ``has_entry``).
    """
    npath, n = pts.shape[0], pts.shape[1]
    ny, nx = dist.shape
    for p in range(npath):
        t_tot = times[p, n - 1] - times[p, 0]
        length = 0.0
        for k in range(n - 1):
            length += ds[p, k]
        safe_t = max(t_tot, 1e-9)
        safe_l = max(length, 1e-9)
        e_surge = e_sway = e_yaw = e_inf = e_land = e_obs = e_pitch = 0.0
        if has_lim:
            for k in range(n - 1):
                e_surge += max(surge[p, k] - lim[0] - LIMIT_TOL, 0.0) * dt[p, k]
                e_sway += max(abs(sway[p, k]) - lim[1] - LIMIT_TOL, 0.0) * dt[p, k]
                e_pitch += max(abs(pitch[p, k]) - lim[3] - LIMIT_TOL, 0.0) * dt[p, k]
            for k in range(n - 2):
                tau = 0.5 * (dt[p, k] + dt[p, k + 1])
                yr = turn_rate(heading[p, k], heading[p, k + 1], dt[p, k], dt[p, k + 1])
                e_yaw += max(abs(yr) - lim[2] - LIMIT_TOL, 0.0) * tau
            if has_entry and n >= 2:
                tau = 0.5 * (entry[1] + dt[p, 0])
                yr = turn_rate(entry[0], heading[p, 0], entry[1], dt[p, 0])
                e_yaw += max(abs(yr) - lim[2] - LIMIT_TOL, 0.0) * tau
        # Land distance of every sample (see land_distance), then the segment tests.
        dl_prev = 0.0
        cur_prev = 0.0  # sagitta estimate at the previous sample
        for k in range(n):
            x = pts[p, k, 0]
            y = pts[p, k, 1]
            edge = min(min(x - area[0], area[2] - x), min(y - area[1], area[3] - y))
            if has_land:
                col = math.floor((x - origin[0]) / cell[0])
                row = math.floor((y - origin[1]) / cell[1])
                if col >= 0 and col < nx and row >= 0 and row < ny:
                    dl = dist[int(row), int(col)]
                else:
                    dl = -1.0
                dl = min(dl, edge)
            else:
                dl = edge
            # Curvature term |p_{k-1} - 2 p_k + p_{k+1}| / 4 at interior samples; the ends copy
            # their neighbour (as _sagitta).
            if n >= 3:
                j = min(max(k, 1), n - 2)
                ax = pts[p, j - 1, 0] - 2.0 * pts[p, j, 0] + pts[p, j + 1, 0]
                ay = pts[p, j - 1, 1] - 2.0 * pts[p, j, 1] + pts[p, j + 1, 1]
                cur = math.sqrt(ax * ax + ay * ay) / 4.0
            else:
                cur = 0.0
            if k > 0:
                seg = k - 1
                need = ds[p, seg] + 2.0 * max(cur_prev, cur)
                if dl_prev + dl <= need:
                    e_land += ds[p, seg]
                if not (dl_prev > 0.0 and dl > 0.0):
                    e_land += ds[p, seg]
                if has_obs:
                    c0 = clear[p, seg]
                    c1 = clear[p, seg + 1]
                    if c0 + c1 <= need + obs_rate * dt[p, seg]:
                        e_obs += ds[p, seg]
                    if c0 < 0.0 or c1 < 0.0:
                        e_obs += ds[p, seg]
                if not feasible[p, seg]:
                    e_inf += ds[p, seg]
            dl_prev = dl
            cur_prev = cur
        out[0, p] = t_tot
        out[1, p] = length
        out[2, p] = e_surge / safe_t
        out[3, p] = e_sway / safe_t
        out[4, p] = e_yaw / safe_t
        out[5, p] = e_inf / safe_l
        out[6, p] = e_land / safe_l
        out[7, p] = e_obs / safe_l
        out[8, p] = e_pitch / safe_t


@numba.njit(cache=True, nogil=True, error_model="numpy")
def clearance_kernel(times: FloatArray, pts: FloatArray, t_start: float, step: float, cx: FloatArray,
                      cy: FloatArray, r: FloatArray, eps: float, out: FloatArray) -> bool:
    """Lower bound of the obstacle clearance of samples ``pts (P, n, 3)`` at ``times (P, n)``; False off-grid."""
    nk, nob = cx.shape
    ok = True
    for p in range(pts.shape[0]):
        for k in range(pts.shape[1]):
            s = (times[p, k] - t_start) / step
            if not (s >= 0.0):
                s = 0.0
            j = math.floor(s)
            if j >= nk - 1:
                ok = False
                j = nk - 2
                s = float(nk - 1)
            w = s - j
            x = pts[p, k, 0]
            y = pts[p, k, 1]
            best = math.inf
            for o in range(nob):
                ox = cx[j, o] + w * (cx[j + 1, o] - cx[j, o])
                oy = cy[j, o] + w * (cy[j + 1, o] - cy[j, o])
                orad = r[j, o] + w * (r[j + 1, o] - r[j, o])
                d = math.sqrt((x - ox) * (x - ox) + (y - oy) * (y - oy)) - orad
                if d < best:
                    best = d
            out[p, k] = best - eps
    return ok


@numba.njit(cache=True, nogil=True, error_model="numpy")
def climb_profile_kernel(pts: FloatArray, cap: FloatArray, slope: float, out: FloatArray) -> None:
    """Depths ``out (P, n)`` of paths ``pts (P, n, 3)`` under a climb-slope limit (:func:`uuvplan.path.kinematics.climb_limited`).

    ``cap (P, n)`` is the deepest each sample may be [m] (``inf`` for none),
    ``slope`` the largest ``|dz| / ds_h`` [-].
    """
    npath, n = pts.shape[0], pts.shape[1]
    s = np.empty(n)
    up = np.empty(n)
    for p in range(npath):
        s[0] = 0.0
        for k in range(1, n):
            dx = pts[p, k, 0] - pts[p, k - 1, 0]
            dy = pts[p, k, 1] - pts[p, k - 1, 1]
            s[k] = s[k - 1] + math.sqrt(dx * dx + dy * dy)
        z0 = pts[p, 0, 2]
        z1 = pts[p, n - 1, 2]
        length = s[n - 1]
        # Depth linear in the horizontal arc: the gentlest slope this ground track allows.
        fits = abs(z1 - z0) <= slope * length
        for k in range(n):
            lin = z0 + (z1 - z0) * (s[k] / length) if length > 0.0 else z0
            up[k] = min(lin, cap[p, k])
        if fits:
            # The deepest profile within the caps whose slope is <= `slope`: the min-plus
            # convolution of the caps with slope * |s - s_j|, by one pass each way (exact on a
            # line).  The ends are pinned, so the stations themselves count as caps.
            up[0] = z0
            up[n - 1] = z1
            for k in range(1, n):
                up[k] = min(up[k], up[k - 1] + slope * (s[k] - s[k - 1]))
            for k in range(n - 2, -1, -1):
                up[k] = min(up[k], up[k + 1] + slope * (s[k + 1] - s[k]))
        up[0] = z0
        up[n - 1] = z1
        for k in range(n):
            out[p, k] = up[k]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def population_cost(pts: FloatArray, t0: float, speed: float, cap: float, crab: bool, k0: int, knot: float,
                    cx: FloatArray, cy: FloatArray, lrel: FloatArray, peak: FloatArray, radius: FloatArray,
                    strength: FloatArray, u0: float, v0: float, n_iter: int,
                    has_obs: bool, o_t0: float, o_step: float, ocx: FloatArray, ocy: FloatArray, orad: FloatArray,
                    o_eps: float,
                    dist: FloatArray, has_land: bool, area: FloatArray, origin: FloatArray, cell: FloatArray,
                    lim: FloatArray, has_lim: bool, obs_rate: float, entry: FloatArray, has_entry: bool,
                    exit_pen: FloatArray, weights: FloatArray, has_pitch: bool, t_ref: float,
                    out: FloatArray, cost: FloatArray, info: FloatArray) -> int:
    """:func:`march`, :func:`clearance_kernel`, :func:`penalty_kernel` and the eq. (15) sum in one pass.

    Paths ``pts (P, n, 3)``; fills ``out (9, P)`` (rows as :func:`penalty_kernel`) and
    ``cost (P,)``, the same numbers as the three kernels and
    :meth:`uuvplan.path.cost.PathCost._combine` (the same operations in the same order),
    without the per-segment arrays between them.  ``exit_pen (P,)`` is the ``exit``
    penalty; ``weights`` = (flag, collision, surge, sway, yaw_rate, infeasible, land,
    obstacle, exit, pitch); ``has_pitch``: the pitch penalty is a term (a vehicle with a
    pitch limit).  The obstacle table (``o_*``, as :class:`~uuvplan.path.cost.ObstacleTable`)
    is read only when ``has_obs``.

    Returns 0, or 1 when a time left the current's table (and every time is finite), else 2
    when a time left the obstacle table; ``info[0]`` is the latest finite sample time (``t0``
    when none), ``info[1]`` 1.0 when every time is finite, ``info[2]`` 1.0 when every time
    is inside the current's table, ``info[3]`` 1.0 when inside the obstacle table (so that
    the results of a population split into parts combine into this status).
    """
    npath, n = pts.shape[0], pts.shape[1]
    ny, nx = dist.shape
    nk, nob = ocx.shape
    floor = SPEED_FLOOR_FRACTION * speed
    inside = True
    obs_ok = True
    all_finite = True
    t_latest = -math.inf
    ds_a = np.empty(n)
    dt_a = np.empty(n)
    times = np.empty(n)
    feas = np.empty(n, dtype=np.bool_)
    clear = np.empty(n)
    for p in range(npath):
        # --- the march (as `march`), with the kinematic excesses (as `penalty_kernel`)
        t = t0
        times[0] = t0
        s_prev = speed
        tx, ty, tz = 1.0, 0.0, 0.0
        e_surge = e_sway = e_yaw = e_inf = e_land = e_obs = e_pitch = 0.0
        psi_prev = 0.0
        psi_first = 0.0
        for k in range(n - 1):
            ds, ux, uy, uz = segment(pts, p, k)
            if ds > MIN_SEGMENT:
                tx, ty, tz = ux, uy, uz
            elif k == 0:
                for j in range(1, n - 1):
                    el, ux, uy, uz = segment(pts, p, j)
                    if el > MIN_SEGMENT:
                        tx, ty, tz = ux, uy, uz
                        break
            mx = 0.5 * (pts[p, k, 0] + pts[p, k + 1, 0])
            my = 0.5 * (pts[p, k, 1] + pts[p, k + 1, 1])
            s = s_prev
            surge = sway = psi = theta = 0.0
            held = False
            for _ in range(n_iter):
                tm = t + 0.5 * ds / max(s, floor)
                cu, cv, ok = current_at(tm, mx, my, k0, knot, cx, cy, lrel, peak, radius, strength, u0, v0)
                if not ok:
                    inside = False
                s, surge, sway, psi, theta, held = cost_velocity(tx, ty, tz, cu, cv, speed, cap, crab, has_pitch)
            dt = ds / max(s, floor)
            t += dt
            times[k + 1] = t
            s_prev = s
            ds_a[k] = ds
            dt_a[k] = dt
            feas[k] = held
            if has_lim:
                e_surge += max(surge - lim[0] - LIMIT_TOL, 0.0) * dt
                e_sway += max(abs(sway) - lim[1] - LIMIT_TOL, 0.0) * dt
                if has_pitch:
                    e_pitch += max(abs(theta) - lim[3] - LIMIT_TOL, 0.0) * dt
                if k > 0:
                    tau = 0.5 * (dt_a[k - 1] + dt)
                    yr = turn_rate(psi_prev, psi, dt_a[k - 1], dt)
                    e_yaw += max(abs(yr) - lim[2] - LIMIT_TOL, 0.0) * tau
                elif has_entry:
                    psi_first = psi
            psi_prev = psi
        if has_lim and has_entry and n >= 2:
            tau = 0.5 * (entry[1] + dt_a[0])
            yr = turn_rate(entry[0], psi_first, entry[1], dt_a[0])
            e_yaw += max(abs(yr) - lim[2] - LIMIT_TOL, 0.0) * tau
        for k in range(n):
            tk = times[k]
            if math.isfinite(tk):
                if tk > t_latest:
                    t_latest = tk
            else:
                all_finite = False
        # --- the obstacle clearance lower bound (as `clearance_kernel`)
        if has_obs:
            for k in range(n):
                sk = (times[k] - o_t0) / o_step
                if not (sk >= 0.0):
                    sk = 0.0
                j = math.floor(sk)
                if j >= nk - 1:
                    obs_ok = False
                    j = nk - 2
                    sk = float(nk - 1)
                w = sk - j
                x = pts[p, k, 0]
                y = pts[p, k, 1]
                best = math.inf
                for o in range(nob):
                    ox = ocx[j, o] + w * (ocx[j + 1, o] - ocx[j, o])
                    oy = ocy[j, o] + w * (ocy[j + 1, o] - ocy[j, o])
                    orr = orad[j, o] + w * (orad[j + 1, o] - orad[j, o])
                    d = math.sqrt((x - ox) * (x - ox) + (y - oy) * (y - oy)) - orr
                    if d < best:
                        best = d
                clear[k] = best - o_eps
        # --- land, obstacles and holding (as `penalty_kernel`)
        t_tot = times[n - 1] - times[0]
        length = 0.0
        for k in range(n - 1):
            length += ds_a[k]
        safe_t = max(t_tot, 1e-9)
        safe_l = max(length, 1e-9)
        dl_prev = 0.0
        cur_prev = 0.0
        for k in range(n):
            x = pts[p, k, 0]
            y = pts[p, k, 1]
            edge = min(min(x - area[0], area[2] - x), min(y - area[1], area[3] - y))
            if has_land:
                col = math.floor((x - origin[0]) / cell[0])
                row = math.floor((y - origin[1]) / cell[1])
                if col >= 0 and col < nx and row >= 0 and row < ny:
                    dl = dist[int(row), int(col)]
                else:
                    dl = -1.0
                dl = min(dl, edge)
            else:
                dl = edge
            if n >= 3:
                j = min(max(k, 1), n - 2)
                ax = pts[p, j - 1, 0] - 2.0 * pts[p, j, 0] + pts[p, j + 1, 0]
                ay = pts[p, j - 1, 1] - 2.0 * pts[p, j, 1] + pts[p, j + 1, 1]
                cur = math.sqrt(ax * ax + ay * ay) / 4.0
            else:
                cur = 0.0
            if k > 0:
                seg = k - 1
                need = ds_a[seg] + 2.0 * max(cur_prev, cur)
                if dl_prev + dl <= need:
                    e_land += ds_a[seg]
                if not (dl_prev > 0.0 and dl > 0.0):
                    e_land += ds_a[seg]
                if has_obs:
                    c0 = clear[seg]
                    c1 = clear[seg + 1]
                    if c0 + c1 <= need + obs_rate * dt_a[seg]:
                        e_obs += ds_a[seg]
                    if c0 < 0.0 or c1 < 0.0:
                        e_obs += ds_a[seg]
                if not feas[seg]:
                    e_inf += ds_a[seg]
            dl_prev = dl
            cur_prev = cur
        pen_surge = e_surge / safe_t
        pen_sway = e_sway / safe_t
        pen_yaw = e_yaw / safe_t
        pen_inf = e_inf / safe_l
        pen_land = e_land / safe_l
        pen_obs = e_obs / safe_l
        pen_pitch = e_pitch / safe_t
        out[0, p] = t_tot
        out[1, p] = length
        out[2, p] = pen_surge
        out[3, p] = pen_sway
        out[4, p] = pen_yaw
        out[5, p] = pen_inf
        out[6, p] = pen_land
        out[7, p] = pen_obs
        out[8, p] = pen_pitch
        # --- eq. (15), term by term in PathCost._combine's order
        pen_exit = exit_pen[p]
        graded = 0.0 + weights[2] * pen_surge
        graded = graded + weights[3] * pen_sway
        graded = graded + weights[4] * pen_yaw
        graded = graded + weights[5] * pen_inf
        graded = graded + weights[6] * pen_land
        graded = graded + weights[7] * pen_obs
        graded = graded + weights[8] * pen_exit
        flag = (pen_surge > 0 or pen_sway > 0 or pen_yaw > 0 or pen_inf > 0 or pen_land > 0 or pen_obs > 0
                or pen_exit > 0)
        if has_pitch:
            graded = graded + weights[9] * pen_pitch
            flag = flag or pen_pitch > 0
        hit = pen_land > 0 or pen_obs > 0
        f_flag = 1.0 if flag else 0.0
        f_hit = 1.0 if hit else 0.0
        cost[p] = t_tot + t_ref * (weights[0] * f_flag + weights[1] * f_hit + graded)
    info[0] = t_latest if t_latest > -math.inf else t0
    info[1] = 1.0 if all_finite else 0.0
    info[2] = 1.0 if inside else 0.0
    info[3] = 1.0 if obs_ok else 0.0
    if not inside and all_finite:
        return 1
    if has_obs and not obs_ok:
        return 2
    return 0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def spline_samples(x: FloatArray, start: FloatArray, e_along: FloatArray, e_cross: FloatArray, leg_length: float,
                   goal_z: float, basis: FloatArray, first: NDArray[np.intp], last: NDArray[np.intp],
                   fixed: FloatArray, out: FloatArray) -> None:
    """Samples ``out (P, n, 3)`` of a leg's spline for decision vectors ``x (P, 2 m)``
    (:meth:`uuvplan.path.bspline.LegSpline.samples`): the interior control points from the
    leg-frame coordinates, then ``basis (n, m)`` times them plus ``fixed (n, 3)``, each row
    summed over its non-zero columns ``first[i] .. last[i] - 1`` only (a cubic row has four)."""
    npop = x.shape[0]
    m = x.shape[1] // 2
    n = basis.shape[0]
    cp = np.empty((m, 3))
    for p in range(npop):
        for j in range(m):
            a = x[p, 2 * j]
            c = x[p, 2 * j + 1]
            cp[j, 0] = start[0] + a * e_along[0] + c * e_cross[0]
            cp[j, 1] = start[1] + a * e_along[1] + c * e_cross[1]
            frac = min(max(a / leg_length, 0.0), 1.0) if leg_length > 0.0 else 0.0
            cp[j, 2] = start[2] + frac * (goal_z - start[2])
        for i in range(n):
            ax = ay = az = 0.0
            for j in range(first[i], last[i]):
                b = basis[i, j]
                ax += b * cp[j, 0]
                ay += b * cp[j, 1]
                az += b * cp[j, 2]
            out[p, i, 0] = ax + fixed[i, 0]
            out[p, i, 1] = ay + fixed[i, 1]
            out[p, i, 2] = az + fixed[i, 2]


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _nan_min(a: float, b: float) -> float:
    """``np.minimum(a, b)``: NaN when either is NaN, else the smaller (the first of equals)."""
    if a != a or b != b:
        return math.nan
    return a if a <= b else b


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _exit_clearance_at(x: float, y: float, area: FloatArray, has_land: bool, origin: FloatArray, cell: FloatArray,
                       dist: FloatArray, cx: FloatArray, cy: FloatArray, cr: FloatArray) -> float:
    """:func:`uuvplan.path.cost.exit_clearance` at one point, the same operations."""
    edge = _nan_min(_nan_min(x - area[0], area[2] - x), _nan_min(y - area[1], area[3] - y))
    if has_land:
        ny, nx = dist.shape
        col = math.floor((x - origin[0]) / cell[0])
        row = math.floor((y - origin[1]) / cell[1])
        d = -1.0
        if col >= 0 and col < nx and row >= 0 and row < ny:
            d = dist[int(row), int(col)]
        d = _nan_min(d, edge)
    else:
        d = edge
    for j in range(cx.size):
        d = _nan_min(d, math.hypot(x - cx[j], y - cy[j]) - cr[j])
    return d


@numba.njit(cache=True, nogil=True, error_model="numpy")
def exit_penalty_kernel(pts: FloatArray, r: float, area: FloatArray, has_land: bool, origin: FloatArray,
                        cell: FloatArray, dist: FloatArray, cx: FloatArray, cy: FloatArray, cr: FloatArray,
                        out: FloatArray) -> None:
    """:func:`uuvplan.path.cost.exit_penalty` of paths ``pts (P, n, 3)`` (``n >= 2``) into
    ``out (P,)``: the same operations on each path's last segment, bit for bit (the same C
    ``hypot``; NaN where numpy gives NaN)."""
    n = pts.shape[1]
    for p in range(pts.shape[0]):
        ex = pts[p, n - 1, 0]
        ey = pts[p, n - 1, 1]
        d0 = ex - pts[p, n - 2, 0]
        d1 = ey - pts[p, n - 2, 1]
        length = math.hypot(d0, d1)
        if not length > 1e-9:
            out[p] = 0.0
            continue
        ux = d0 / length
        uy = d1 / length
        left = _exit_clearance_at(ex - r * uy, ey + r * ux, area, has_land, origin, cell, dist, cx, cy, cr)
        right = _exit_clearance_at(ex + r * uy, ey - r * ux, area, has_land, origin, cell, dist, cx, cy, cr)
        v = (r - (math.nan if (left != left or right != right) else max(left, right))) / r
        if v < 0.0:
            v = 0.0
        elif v > 1.0:
            v = 1.0
        out[p] = v

"""The compiled formulas of the environment layer (numba, ``cache=True``).

* :func:`segments_touch_land`, the segment-against-raster test of
  :class:`uuvplan.env.landmask.LandMask`;
* :func:`vortex_sum`, the sum of Lamb-Oseen vortices (paper eq. 5) of
  :class:`uuvplan.env.currents.VortexField`;
* :func:`drift_steps`, the truth of the moving obstacles in such a field
  (:meth:`uuvplan.env.obstacles.MovingObstacles.simulate`);
* :func:`forecast_steps`, their forecast (mean and covariance) in such a field.

:func:`segments_touch_land` samples every segment at ``n_sub + 1`` points
at most half a cell apart; a sample on land or outside the area touches,
and where two consecutive samples differ in both row and column the side
cell the segment cuts is tested too, so no crossed cell is missed (tested
against exact shapely geometry).  It replaced a numpy version of the same
arithmetic that built all samples at once (the results were bit for bit
the same); the leg-time matrices test every station pair at each re-plan,
and drifting stations defeat the pair cache.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@numba.njit(cache=True, nogil=True)
def _cell(px: float, py: float, xmin: float, ymin: float, cdx: float, cdy: float,
          ny: int, nx: int) -> tuple[int, int, bool]:
    col = np.floor((px - xmin) / cdx)
    row = np.floor((py - ymin) / cdy)
    inside = col >= 0 and col < nx and row >= 0 and row < ny
    if not inside:
        return 0, 0, False
    return int(row), int(col), True


@numba.njit(cache=True, nogil=True)
def segments_touch_land(x0: FloatArray, y0: FloatArray, x1: FloatArray, y1: FloatArray,
                        n_sub: NDArray[np.int64], water: BoolArray, xmin: float, ymin: float,
                        cdx: float, cdy: float) -> BoolArray:
    """True for each segment ``(x0, y0) -> (x1, y1)`` [m] sampled at ``n_sub + 1`` points that touches land.

    ``water`` is the raster (rows along y), ``(xmin, ymin)`` its lower-left
    corner and ``(cdx, cdy)`` its cell size [m].
    """
    m = x0.size
    ny, nx = water.shape
    out = np.zeros(m, dtype=np.bool_)
    for s in range(m):
        n = n_sub[s]
        ax, ay = x0[s], y0[s]
        ddx = x1[s] - ax
        ddy = y1[s] - ay
        hit = False
        prev_x = prev_y = 0.0
        prev_r = prev_c = 0
        prev_in = False
        for k in range(n + 1):
            t = k / n
            px = ax + t * ddx
            py = ay + t * ddy
            r, c, inside = _cell(px, py, xmin, ymin, cdx, cdy, ny, nx)
            if not (inside and water[r, c]):
                hit = True
                break
            if k > 0 and prev_in and r != prev_r and c != prev_c:
                xb = xmin + max(prev_c, c) * cdx
                yb = ymin + max(prev_r, r) * cdy
                tx = (xb - prev_x) / (px - prev_x)
                ty = (yb - prev_y) / (py - prev_y)
                # tx < ty: the x boundary is crossed first -> side cell (row before, column after).
                if (not water[prev_r, c] and tx <= ty) or (not water[r, prev_c] and ty <= tx):
                    hit = True
                    break
            prev_x, prev_y, prev_r, prev_c, prev_in = px, py, r, c, inside
        out[s] = hit
    return out


@numba.njit(cache=True, nogil=True)
def vortex_sum(x: FloatArray, y: FloatArray, cx: FloatArray, cy: FloatArray, radius: FloatArray,
               strength: FloatArray, rows: NDArray[np.int64]) -> tuple[FloatArray, FloatArray]:
    """Velocity ``(u, v)`` [m/s] at points ``(x, y)`` [m] (1-D) of vortices with parameters ``(q, n)``.

    Point ``p`` takes its parameters from row ``rows[p]`` (its time's), or
    from row 0 when ``rows`` is empty (one time for all points).  The formula is
    :func:`uuvplan.env.currents.lamb_oseen_velocity`'s, term for term, and
    the terms are added in numpy's order for a short reduction (the first
    term plus the sum of the rest), so the results agree with the numpy
    version to a few units in the last place (libm's ``expm1`` and numpy's
    differ by one now and then).
    """
    m = x.size
    u = np.empty(m)
    v = np.empty(m)
    per_point = rows.size > 0
    for p in range(m):
        u[p], v[p] = _vortex_point(x[p], y[p], cx, cy, radius, strength, rows[p] if per_point else 0)
    return u, v


@numba.njit(cache=True, nogil=True, inline="always")
def _vortex_point(x: float, y: float, cx: FloatArray, cy: FloatArray, radius: FloatArray, strength: FloatArray,
                  q: int) -> tuple[float, float]:
    """:func:`vortex_sum` at one point ``(x, y)`` [m] with the parameters of row ``q`` (inlined
    into its callers: a call per point doubled :func:`vortex_sum`'s time)."""
    nv = cx.shape[1]
    two_pi = 2.0 * np.pi
    u_first = v_first = 0.0
    u_rest = v_rest = 0.0
    for i in range(nv):
        dx = x - cx[q, i]
        dy = y - cy[q, i]
        r2 = dx * dx + dy * dy
        l2 = radius[q, i] * radius[q, i]
        if r2 > 1e-12 * l2:
            factor = -math.expm1(-r2 / l2) / r2
        else:  # the centre: the limit of the formula
            factor = 1.0 / l2
        k = strength[q, i] * factor / two_pi
        if i == 0:
            u_first, v_first = -k * dy, k * dx
        else:
            u_rest += -k * dy
            v_rest += k * dx
    if nv == 0:
        return 0.0, 0.0
    return (u_first + u_rest, v_first + v_rest) if nv > 1 else (u_first, v_first)


@numba.njit(cache=True, nogil=True)
def _move_or_bounce(p: FloatArray, v: FloatArray, j: int, pnx: float, pny: float, vnx: float, vny: float,
                    has_land: bool, water: BoolArray, xmin: float, ymin: float, cdx: float, cdy: float) -> None:
    """Obstacle ``j``'s step to ``(pnx, pny)`` [m] with own velocity ``(vnx, vny)`` [m/s]: taken,
    or (with ``has_land``, a step ending on land or whose midpoint is) refused and the own
    velocity reversed."""
    ok = True
    if has_land:
        ny, nx = water.shape
        r, c, inside = _cell(pnx, pny, xmin, ymin, cdx, cdy, ny, nx)
        ok = inside and water[r, c]
        if ok:
            r, c, inside = _cell(0.5 * (p[j, 0] + pnx), 0.5 * (p[j, 1] + pny), xmin, ymin, cdx, cdy, ny, nx)
            ok = inside and water[r, c]
    if ok:
        p[j, 0], p[j, 1] = pnx, pny
        v[j, 0], v[j, 1] = vnx, vny
    else:
        v[j, 0], v[j, 1] = -vnx, -vny


@numba.njit(cache=True, nogil=True)
def drift_steps(p0: FloatArray, v0: FloatArray, kicks: FloatArray, a: float, b: float, dt: float,
                at_step: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
                at_mid: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
                water: BoolArray, has_land: bool, xmin: float, ymin: float, cdx: float, cdy: float,
                pos: FloatArray, vel: FloatArray, cur: FloatArray) -> None:
    """The loop of :meth:`uuvplan.env.obstacles.MovingObstacles.simulate` in a vortex field:
    its arithmetic, step for step.

    ``p0, v0 (n, 2)``: start positions [m] and own velocities [m/s]; ``kicks (nt - 1, n, 2)``
    the standard normal draws of the steps; ``a, b`` the OU decay and kick scale; the vortex
    parameters ``(cx, cy, radius, strength)`` at every step time (``at_step``, ``(nt, nv)``
    each) and half a step later (``at_mid``, ``(nt - 1, nv)``).  Fills ``pos``, ``vel`` and
    ``cur`` ``(nt, n, 2)``.  A step ending on land (or whose midpoint is) is refused and the
    own velocity reversed (``has_land``).
    """
    nt, n = pos.shape[0], pos.shape[1]
    p = p0.copy()
    v = v0.copy()
    cx, cy, rad, st = at_step
    mx, my, mrad, mst = at_mid
    for k in range(nt):
        for j in range(n):
            pos[k, j, 0], pos[k, j, 1] = p[j, 0], p[j, 1]
            vel[k, j, 0], vel[k, j, 1] = v[j, 0], v[j, 1]
            cur[k, j, 0], cur[k, j, 1] = _vortex_point(p[j, 0], p[j, 1], cx, cy, rad, st, k)
        if k == nt - 1:
            break
        for j in range(n):
            c0x, c0y = cur[k, j, 0], cur[k, j, 1]
            vnx = a * v[j, 0] + b * kicks[k, j, 0]
            vny = a * v[j, 1] + b * kicks[k, j, 1]
            midx = p[j, 0] + 0.5 * dt * (v[j, 0] + c0x)
            midy = p[j, 1] + 0.5 * dt * (v[j, 1] + c0y)
            cmx, cmy = _vortex_point(midx, midy, mx, my, mrad, mst, k)
            pnx = p[j, 0] + dt * (0.5 * (v[j, 0] + vnx) + cmx)
            pny = p[j, 1] + dt * (0.5 * (v[j, 1] + vny) + cmy)
            _move_or_bounce(p, v, j, pnx, pny, vnx, vny, has_land, water, xmin, ymin, cdx, cdy)


@numba.njit(cache=True, nogil=True)
def forecast_steps(p: FloatArray, v: FloatArray, cov: FloatArray, h: FloatArray, a: FloatArray, b: FloatArray,
                   at_step: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
                   at_mid: tuple[FloatArray, FloatArray, FloatArray, FloatArray], fd: float,
                   water: BoolArray, has_land: bool, xmin: float, ymin: float, cdx: float, cdy: float,
                   pos: FloatArray, sig: FloatArray) -> None:
    """Steps of :meth:`uuvplan.env.obstacles.forecaster._Forecaster.step` in a vortex field
    (or none): its arithmetic, step for step, without its small arrays.

    ``p, v (n, 2)`` (mean position [m] and own velocity [m/s]) and ``cov (n, 4, 4)`` are
    advanced in place by the steps ``h`` [s] with OU decay ``a`` and kick scale ``b`` per
    step; the vortex parameters at each step's start (``at_step``, ``(m, nv)`` each) and
    midpoint (``at_mid``); ``fd`` [m] the current gradient's finite-difference step.  Fills
    ``pos (m, n, 2)`` and the major-axis std ``sig (m, n)`` [m] after each step.  The 2x2
    and 4x4 products are summed in index order (numpy's ``matmul`` may use another order:
    the last bit can differ).
    """
    m, n = h.size, p.shape[0]
    cx, cy, rad, st = at_step
    mx, my, mrad, mst = at_mid
    jac = np.empty((2, 2))
    inner = np.empty((2, 2))
    f = np.zeros((4, 4))
    fc = np.empty((4, 4))
    for k in range(m):
        hk, ak, bk = h[k], a[k], b[k]
        half = 0.5 * hk
        g_top = half * bk
        for j in range(n):
            c0x, c0y = _vortex_point(p[j, 0], p[j, 1], cx, cy, rad, st, k)
            midx = p[j, 0] + half * (v[j, 0] + c0x)
            midy = p[j, 1] + half * (v[j, 1] + c0y)
            cmx, cmy = _vortex_point(midx, midy, mx, my, mrad, mst, k)
            pxx, pxy = _vortex_point(midx + fd, midy, mx, my, mrad, mst, k)
            mxx, mxy = _vortex_point(midx - fd, midy, mx, my, mrad, mst, k)
            pyx, pyy = _vortex_point(midx, midy + fd, mx, my, mrad, mst, k)
            myx, myy = _vortex_point(midx, midy - fd, mx, my, mrad, mst, k)
            # jac[i, l] = d c_i / d x_l
            jac[0, 0] = (pxx - mxx) / (2.0 * fd)
            jac[1, 0] = (pxy - mxy) / (2.0 * fd)
            jac[0, 1] = (pyx - myx) / (2.0 * fd)
            jac[1, 1] = (pyy - myy) / (2.0 * fd)
            vnx, vny = ak * v[j, 0], ak * v[j, 1]
            pnx = p[j, 0] + hk * (0.5 * (v[j, 0] + vnx) + cmx)
            pny = p[j, 1] + hk * (0.5 * (v[j, 1] + vny) + cmy)
            for r in range(2):
                for c in range(2):
                    inner[r, c] = (1.0 if r == c else 0.0) + half * jac[r, c]
            for r in range(2):
                for c in range(2):
                    prod = (hk * jac[r, 0]) * inner[0, c] + (hk * jac[r, 1]) * inner[1, c]
                    f[r, c] = (1.0 if r == c else 0.0) + prod
                    f[r, 2 + c] = (half * (1.0 + ak)) * (1.0 if r == c else 0.0) + (half * hk) * jac[r, c]
                    f[2 + r, 2 + c] = ak * (1.0 if r == c else 0.0)
            for r in range(4):
                for c in range(4):
                    acc = 0.0
                    for q in range(4):
                        acc += f[r, q] * cov[j, q, c]
                    fc[r, c] = acc
            for r in range(4):
                for c in range(4):
                    acc = 0.0
                    for q in range(4):
                        acc += fc[r, q] * f[c, q]
                    # G G^T: G = (g_top I, b I) stacked
                    gr = g_top if r < 2 else bk
                    gc = g_top if c < 2 else bk
                    cov[j, r, c] = acc + (gr * gc if (r % 2) == (c % 2) else 0.0)
            _move_or_bounce(p, v, j, pnx, pny, vnx, vny, has_land, water, xmin, ymin, cdx, cdy)
            pos[k, j, 0], pos[k, j, 1] = p[j, 0], p[j, 1]
            sxx, syy, sxy = cov[j, 0, 0], cov[j, 1, 1], cov[j, 0, 1]
            lam = 0.5 * (sxx + syy) + math.sqrt(0.25 * (sxx - syy) ** 2 + sxy ** 2)
            sig[k, j] = math.sqrt(max(lam, 0.0))


@numba.njit(cache=True, nogil=True)
def circles_clearance(x: FloatArray, y: FloatArray, cx: FloatArray, cy: FloatArray, r: FloatArray,
                      out: FloatArray) -> None:
    """``out[i] = min_j (hypot(x[i] - cx[j], y[i] - cy[j]) - r[j])`` [m], ``inf`` without
    circles, NaN where a distance is NaN: what ``(np.hypot(x[:, None] - cx, y[:, None] - cy)
    - r).min(axis=1)`` gives, bit for bit (the same C ``hypot``; a minimum is exact), without
    its ``(points, circles)`` arrays (:meth:`uuvplan.env.obstacles.StaticCircles.clearance`)."""
    for i in range(x.size):
        best = math.inf
        for j in range(cx.size):
            dx = x[i] - cx[j]
            dy = y[i] - cy[j]
            # hypot(dx, dy) >= max(|dx|, |dy|) and rounding is monotone: a circle whose axis
            # distance alone reaches the best so far cannot lower it (the same minimum, exactly;
            # NaN fails the test and is computed).
            if abs(dx) - r[j] >= best or abs(dy) - r[j] >= best:
                continue
            d = math.hypot(dx, dy) - r[j]
            if d != d:
                best = d
                break
            if d < best:
                best = d
        out[i] = best

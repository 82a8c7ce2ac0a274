"""Swept (continuous) clearance of straight segments flown between two times."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from uuvplan.env.obstacles._common import FloatArray
from uuvplan.env.obstacles.base import ObstacleField
from uuvplan.env.obstacles.union import ObstacleUnion

#: Largest number of (piece, obstacle) pairs evaluated at once by the swept test.
_SWEEP_BLOCK = 250_000


def swept_clearance(
    obstacles: ObstacleField,
    ta: ArrayLike,
    xa: ArrayLike,
    ya: ArrayLike,
    tb: ArrayLike,
    xb: ArrayLike,
    yb: ArrayLike,
    *,
    per_obstacle: bool = False,
) -> FloatArray:
    """Least clearance [m] over straight segments flown from ``(xa, ya)`` at ``ta`` to ``(xb, yb)`` at ``tb``.

    The vehicle moves linearly in time from ``a`` to ``b``; the clearance at
    time ``t`` is :meth:`ObstacleField.clearance` (distance to the nearest
    zone boundary, negative inside), and the result is its minimum over
    ``[ta, tb]`` -- the swept (continuous) version of the vertex test, which
    cannot miss an obstacle that crosses the segment between its end times.

    Each segment's interval is split at the field's knots (the track grid of
    :class:`MovingObstacles` and :class:`PredictedTracks`, ``t_now``, a
    fine grid for the smooth radii of :class:`UncertainStaticObstacles` and
    :class:`PredictedObstacles`); on each piece the vehicle's position
    relative to a circle is linear, as is the circle's radius, so the
    clearance ``|q(s)| - r(s)`` is convex in the piece parameter ``s`` and
    its minimum is found in closed form (the stationary point
    ``u = dr sqrt(D / (A (A - dr^2)))`` of ``sqrt(A u^2 + D) - dr u`` or an
    end).  Exact for :class:`StaticCircles`, :class:`MovingObstacles` and
    :class:`PredictedTracks`; for the smooth fields the result is lowered by
    a proven interpolation bound (at most a few cm, see the classes'
    ``_sweep_pieces``), so it never exceeds the true minimum.  Unknown
    :class:`ObstacleField` subclasses are handled on a 5 s grid with a
    Lipschitz slack estimated from the samples (see
    :meth:`ObstacleField._sweep_pieces`).  :class:`ObstacleUnion` is the
    union of its parts' results.

    Parameters
    ----------
    obstacles : ObstacleField
        The zones (e.g. the world's true obstacles ``World.obstacles``).
    ta, xa, ya, tb, xb, yb : array_like
        Start time [s] and position [m], end time [s] and position [m] of each
        segment; broadcast against each other, ``tb >= ta`` (``tb == ta`` is
        an instantaneous sweep from ``a`` to ``b``), all finite.
    per_obstacle : bool
        Return one clearance per obstacle (last axis, in the field's order)
        instead of the minimum over obstacles.

    Returns
    -------
    ndarray
        Shape of the broadcast inputs (``(n_seg,)`` for 1-D input), or that
        plus ``(n_obstacles,)`` with ``per_obstacle``; ``+inf`` without
        obstacles.  Negative where a segment enters a zone.

    Raises
    ------
    ValueError
        On non-finite input or ``tb < ta``.
    """
    arrays = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (ta, xa, ya, tb, xb, yb)))
    shape = arrays[0].shape
    flat = [a.reshape(-1) for a in arrays]
    if not all(np.all(np.isfinite(a)) for a in flat):
        raise ValueError("swept_clearance: segment times and coordinates must be finite")
    if np.any(flat[3] < flat[0]):
        raise ValueError("swept_clearance: every segment needs tb >= ta")
    per = _swept(obstacles, *flat)
    if per_obstacle:
        return per.reshape(*shape, per.shape[1])
    if per.shape[1] == 0:
        return np.full(shape, np.inf)
    return per.min(axis=1).reshape(shape)


def _swept(field_: ObstacleField, *seg: FloatArray) -> FloatArray:
    """Per-obstacle swept clearance ``(n_seg, n)`` (unions part by part: their knots differ)."""
    if isinstance(field_, ObstacleUnion):
        parts = [_swept(f, *seg) for f in field_.fields]
        return np.concatenate(parts, axis=1) if parts else np.zeros((seg[0].size, 0))
    if field_.count == 0:
        return np.zeros((seg[0].size, 0))
    return _swept_field(field_, *seg)


def _swept_field(
    field_: ObstacleField, ta: FloatArray, xa: FloatArray, ya: FloatArray, tb: FloatArray, xb: FloatArray,
    yb: FloatArray,
) -> FloatArray:
    m, n = ta.size, field_.count
    out = np.full((m, n), np.inf)
    if m == 0:
        return out
    seg_k, t_k = field_._sweep_knots(ta, tb)
    idx = np.arange(m, dtype=np.intp)
    times = np.concatenate([ta, tb, t_k])
    owner = np.concatenate([idx, idx, seg_k])
    order = np.lexsort((times, owner))  # stable: a zero-length segment keeps (ta, tb)
    times, owner = times[order], owner[order]
    same = owner[1:] == owner[:-1]
    t1_all, t2_all, s_all = times[:-1][same], times[1:][same], owner[:-1][same]
    dur = tb - ta
    block = max(1, _SWEEP_BLOCK // n)
    for lo in range(0, s_all.size, block):
        s = s_all[lo:lo + block]
        t1, t2 = t1_all[lo:lo + block], t2_all[lo:lo + block]
        d = dur[s]
        pos = d > 0
        safe = np.where(pos, d, 1.0)
        f1 = np.where(pos, (t1 - ta[s]) / safe, 0.0)
        f2 = np.where(pos, (t2 - ta[s]) / safe, 1.0)
        vx1, vy1 = xa[s] + f1 * (xb[s] - xa[s]), ya[s] + f1 * (yb[s] - ya[s])
        vx2, vy2 = xa[s] + f2 * (xb[s] - xa[s]), ya[s] + f2 * (yb[s] - ya[s])
        cx1, cy1, r1, cx2, cy2, r2, slack = field_._sweep_pieces(t1, t2)
        val = _piece_min(vx1[:, None] - cx1, vy1[:, None] - cy1, vx2[:, None] - cx2, vy2[:, None] - cy2, r1, r2)
        val = val - slack
        uniq, start = np.unique(s, return_index=True)
        out[uniq] = np.minimum(out[uniq], np.minimum.reduceat(val, start, axis=0))
    return out


def _piece_min(
    q1x: FloatArray, q1y: FloatArray, q2x: FloatArray, q2y: FloatArray, r1: ArrayLike, r2: ArrayLike
) -> FloatArray:
    """``min over s in [0, 1]`` of ``|q1 + s (q2 - q1)| - (r1 + s (r2 - r1))`` (convex in ``s``)."""
    r1 = np.asarray(r1, dtype=float)
    dqx, dqy = q2x - q1x, q2y - q1y
    dr = np.asarray(r2, dtype=float) - r1
    a = dqx * dqx + dqy * dqy
    b = q1x * dqx + q1y * dqy
    c = q1x * q1x + q1y * q1y
    moving = a > 1e-24 * (1.0 + c)
    a_safe = np.where(moving, a, 1.0)
    dist2 = np.maximum(c - b * b / a_safe, 0.0)  # squared closest distance of the line
    room = a - dr * dr  # the stationary point exists only if |q| changes faster than r
    has = moving & (room > 0)
    u = dr * np.sqrt(dist2 / (a_safe * np.where(has, room, 1.0)))
    s_star = np.where(has, np.clip(u - b / a_safe, 0.0, 1.0), 0.0)

    def f(sv: FloatArray | float) -> FloatArray:
        return np.hypot(q1x + sv * dqx, q1y + sv * dqy) - (r1 + sv * dr)

    return np.minimum(np.minimum(f(0.0), f(1.0)), f(s_star))

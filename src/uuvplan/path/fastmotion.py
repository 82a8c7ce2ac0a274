"""Fused numba kernel of the motion model for the DE population cost (vortex currents).

The optimisation cost evaluates ~10^4 candidate paths of ~100 segments per
leg.  With the generic :func:`~uuvplan.path.kinematics.segment_motion`, about
half of that time goes into the current field's Python/numpy layers (vortex
parameter processes, broadcasting).  For the vortex fields of the paper
(:class:`~uuvplan.env.currents.VortexField`, steady
:class:`~uuvplan.env.currents.LambOseenVortex`, uniform currents and sums of
them) this module tabulates the field once per leg and integrates every path
in one compiled loop.  The table comes from the field itself
(:func:`uuvplan.env.currents.vortex_table`: every field declares its
``vortex_terms``); the compiled loop lives with the other kernels of the inner
layer in :mod:`uuvplan.path._kernels`.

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

import numpy as np
from numpy.typing import NDArray

from uuvplan.env.currents import CurrentField, VortexTable, vortex_table

from ._kernels import march, table_velocity_kernel
from .kinematics import Motion, frame_of
from .problem import VehicleLimits

FloatArray = NDArray[np.float64]

__all__ = ["FastMotion", "VortexTable", "supports", "table_velocity", "vortex_table"]


def supports(current: CurrentField) -> bool:
    """True when :func:`~uuvplan.env.currents.vortex_table` can tabulate ``current``."""
    return current.vortex_terms(np.zeros(1)) is not None


def table_velocity(table: VortexTable, t: FloatArray, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Current ``(u, v)`` [m/s] of a tabulated field at times ``t`` [s] and points ``(x, y)`` [m] (1-D).

    Raises ValueError for a time outside the table.
    """
    ta, xa, ya = (np.ascontiguousarray(np.ravel(a), dtype=float) for a in np.broadcast_arrays(t, x, y))
    u, v, ok = table_velocity_kernel(ta, xa, ya, table.k0, table.knot, table.cx, table.cy, table.lrel, table.peak,
                               table.radius, table.strength, table.u0, table.v0)
    if not ok.all():
        raise ValueError("time outside the tabulated window")
    return u, v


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

    def march(self, paths: FloatArray, speed: float, limits: VehicleLimits | None
              ) -> tuple[FloatArray, NDArray[np.bool_], FloatArray]:
        """March contiguous paths ``(P, n, 3)``: the kernel's raw ``(out (9, P, n-1), feasible, times)``.

        ``out`` rows as :func:`uuvplan.path._kernels.march`; the table is widened
        (and the march redone) when a slow path runs past it.
        """
        npath, n = paths.shape[0], paths.shape[1]
        cap, crab = frame_of(limits)
        while True:
            tb = self.table
            out = np.empty((9, npath, n - 1))
            feas = np.empty((npath, n - 1), dtype=np.bool_)
            times = np.empty((npath, n))
            inside = march(paths, self.t0, float(speed), cap, crab, tb.k0, tb.knot, tb.cx, tb.cy, tb.lrel, tb.peak,
                            tb.radius, tb.strength, tb.u0, tb.v0, out, feas, times, self.n_iter)
            if inside or not np.all(np.isfinite(times)):
                return out, feas, times
            # A slow path ran past the table: widen it to cover the latest time and redo.
            self._build(max(2.0 * self.horizon, 1.2 * (float(times.max()) - self.t0)))

    def motion(self, points: FloatArray, speed: float, limits: VehicleLimits | None) -> Motion:
        """:class:`~uuvplan.path.kinematics.Motion` of paths ``points (..., n, 3)``."""
        p = np.ascontiguousarray(points, dtype=float)
        lead = p.shape[:-2]
        n = p.shape[-2]
        out, feas, times = self.march(p.reshape(-1, n, 3), speed, limits)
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

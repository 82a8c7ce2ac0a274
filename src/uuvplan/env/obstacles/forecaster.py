"""The forecaster: mean and linearised covariance of the moving-obstacle model, stepped in time."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from uuvplan.env.obstacles._common import FloatArray, land_raster, vortex_rows

if TYPE_CHECKING:
    from uuvplan.env.currents import CurrentField
    from uuvplan.env.landmask import LandMask


class _Forecaster:
    """Steps the mean and linearised covariance of the moving-obstacle model (not serialised).

    State per obstacle: position ``p`` and own velocity ``v`` (the mean) and
    the 4x4 covariance ``P`` of ``(p, v)``.  One step of length ``h`` is
    the truth's step of :meth:`MovingObstacles.simulate` without the noise
    (OU decay ``a = e^(-h/tau)``, trapezoidal own displacement, current at
    the midpoint, a step ending on land refused and the velocity reversed),
    and ``P <- F P F^T + G G^T`` with ``F`` its Jacobian (current gradient
    by central differences at the midpoint) and ``G`` the loading of the OU
    kick ``b w``, ``b = sigma_v sqrt(1 - a^2)``, on ``(p, v)``: ``(h/2 b, b)``.

    With ``ground`` (the observed ground velocity [m/s], ``(n, 2)``) the
    first step is the rest of the truth's present linear piece, flown at that
    velocity: exact, no spread in position, the own velocity decayed as the
    OU mean and given its conditional variance ``sigma_v^2 (1 - a^2)``.
    """

    _FD = 5.0  # finite-difference step [m] of the current gradient (vortex cores are ~1 km)

    def __init__(
        self, t: float, p: FloatArray, v: FloatArray, speed_sigma: float, time_scale: float,
        land: LandMask | None, current: CurrentField | None, ground: FloatArray | None = None,
    ) -> None:
        self.t = t
        self.p = p
        self.v = v
        self.cov = np.zeros((p.shape[0], 4, 4))
        self.speed_sigma = speed_sigma
        self.time_scale = time_scale
        self.land = land
        self.current = current
        self.ground = ground

    def _flow(self, t: float, q: FloatArray) -> FloatArray:
        if self.current is None:
            return np.zeros_like(q)
        u, w = self.current.velocity(t, q[..., 0], q[..., 1])
        return np.nan_to_num(np.stack([u, w], axis=-1), nan=0.0, posinf=0.0, neginf=0.0)

    def step(self, h: float) -> tuple[FloatArray, FloatArray]:
        """Advance by ``h`` [s]; return the new mean position ``(n, 2)`` and major-axis std ``(n,)`` [m]."""
        n = self.p.shape[0]
        a = math.exp(-h / self.time_scale)
        b = self.speed_sigma * math.sqrt(max(0.0, 1.0 - a * a))
        p, v = self.p, self.v
        if self.ground is not None:  # the rest of the piece the truth is on: known
            self.p = p + h * self.ground
            self.v = a * v
            self.cov[:, 2:, 2:] = b * b * np.eye(2)
            self.ground = None
            self.t += h
            return self.p, _major_std(self.cov)
        c0 = self._flow(self.t, p)
        mid = p + 0.5 * h * (v + c0)
        eye = np.eye(2)
        if self.current is None:
            c_mid, jac = np.zeros_like(p), np.zeros((n, 2, 2))
        else:
            offs = self._FD * np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
            c = self._flow(self.t + 0.5 * h, mid[:, None, :] + offs[None])  # (n, 5, 2)
            c_mid = c[:, 0]
            # jac[:, i, j] = d c_i / d x_j
            jac = np.stack([c[:, 1] - c[:, 2], c[:, 3] - c[:, 4]], axis=-1) / (2.0 * self._FD)
        v_new = a * v
        p_new = p + h * (0.5 * (v + v_new) + c_mid)
        f = np.zeros((n, 4, 4))
        f[:, :2, :2] = eye + h * jac @ (eye + 0.5 * h * jac)
        f[:, :2, 2:] = 0.5 * h * (1.0 + a) * eye + 0.5 * h * h * jac
        f[:, 2:, 2:] = a * eye
        g = np.concatenate([0.5 * h * b * eye, b * eye], axis=0)  # (4, 2)
        self.cov = f @ self.cov @ np.swapaxes(f, 1, 2) + g @ g.T
        if self.land is not None:
            ok = self.land.is_water(p_new[:, 0], p_new[:, 1]) & self.land.is_water(
                0.5 * (p[:, 0] + p_new[:, 0]), 0.5 * (p[:, 1] + p_new[:, 1])
            )
            p_new = np.where(ok[:, None], p_new, p)
            v_new = np.where(ok[:, None], v_new, -v_new)
        self.t += h
        self.p, self.v = p_new, v_new
        return p_new, _major_std(self.cov)


    def steps(self, hs: list[float]) -> tuple[FloatArray, FloatArray]:
        """:meth:`step` by each of ``hs`` [s] in turn: the positions ``(m, n, 2)`` and
        major-axis stds ``(m, n)`` [m] after each step.

        In a plain :class:`~uuvplan.env.currents.VortexField` (or none) the steps after
        a first ground step run in one compiled loop
        (:func:`uuvplan.env._kernels.forecast_steps`): the same formulas on the vortex
        parameters of every step time at once (the means are the same bit for bit; the
        covariance's small matrix products may differ from numpy's in the last bit).
        """
        from uuvplan.env.currents import VortexField

        n = self.p.shape[0]
        pos = np.empty((len(hs), n, 2))
        sig = np.empty((len(hs), n))
        first = 0
        if hs and self.ground is not None:
            pos[0], sig[0] = self.step(float(hs[0]))
            first = 1
        rest = [float(h) for h in hs[first:]]
        if not rest:
            return pos, sig
        if self.current is not None and type(self.current) is not VortexField:
            for k, h in enumerate(rest, start=first):
                pos[k], sig[k] = self.step(h)
            return pos, sig
        from uuvplan.env._kernels import forecast_steps

        # The step times as the Python steps accumulate them (self.t += h), then the vortex
        # parameters at every step start and midpoint in two calls.
        t_step = np.empty(len(rest))
        t_mid = np.empty(len(rest))
        t = self.t
        for k, h in enumerate(rest):
            t_step[k], t_mid[k] = t, t + 0.5 * h
            t += h
        a = np.array([math.exp(-h / self.time_scale) for h in rest])
        b = np.array([self.speed_sigma * math.sqrt(max(0.0, 1.0 - ak * ak)) for ak in a])
        water, origin, cell = land_raster(self.land)
        p, v = np.array(self.p, dtype=float), np.array(self.v, dtype=float)
        cov = np.ascontiguousarray(self.cov, dtype=float).copy()
        forecast_steps(p, v, cov, np.asarray(rest), a, b, vortex_rows(self.current, t_step), vortex_rows(self.current, t_mid), float(self._FD), water,
                       self.land is not None, float(origin[0]), float(origin[1]), float(cell[0]), float(cell[1]),
                       pos[first:], sig[first:])
        self.p, self.v, self.cov, self.t = p, v, cov, t
        return pos, sig


def _major_std(cov: FloatArray) -> FloatArray:
    """Std [m] along the major axis of the position block of covariances ``(n, 4, 4)``."""
    sxx, syy, sxy = cov[:, 0, 0], cov[:, 1, 1], cov[:, 0, 1]
    lam = 0.5 * (sxx + syy) + np.sqrt(0.25 * (sxx - syy) ** 2 + sxy**2)
    return np.sqrt(np.maximum(lam, 0.0))

"""Analytic flows for checking the local planners against Zermelo's solutions (data/zermelo.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from uuvplan.env.currents import CurrentField, FloatArray, _broadcast


@dataclass(frozen=True)
class LinearShearCurrent(CurrentField):
    """Steady linear shear ``u = u0 + a (y - y0)``, ``v = 0`` [m/s] (Zermelo's classic case).

    Parameters
    ----------
    a : float
        Shear rate ``du/dy`` [1/s].
    y0 : float
        Northing [m] where ``u = u0``.
    u0 : float
        Eastward current at ``y0`` [m/s].
    """

    a: float
    y0: float = 0.0
    u0: float = 0.0
    def is_steady(self) -> bool:
        """Always True."""
        return True

    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        _, _, ya = _broadcast(t, x, y)
        return self.u0 + self.a * (ya - self.y0), np.zeros(ya.shape)


def uniform_time(start: ArrayLike, goal: ArrayLike, u: float, v: float, speed: float) -> float:
    """Closed-form minimum time [s] in a uniform current ``(u, v)`` with ``|w| < V`` (zermelo.md (a))."""
    d = np.asarray(goal, dtype=float)[:2] - np.asarray(start, dtype=float)[:2]
    w = np.array([u, v], dtype=float)
    a = speed**2 - float(w @ w)
    b = float(d @ w)
    c = float(d @ d)
    return (-b + np.sqrt(b * b + a * c)) / a


def shear_time(start: ArrayLike, goal: ArrayLike, a: float, speed: float) -> float:
    """Minimum time [s] in the shear ``u = a y`` (zermelo.md (b)), by the 2-D root solve there.

    Solves ``x(theta0) = x_A, y(theta0) = y_A`` for ``(theta0, thetaf)`` from a grid of
    guesses on both branches and returns the smallest positive time
    ``(tan theta0 - tan thetaf) / a``.
    """
    from scipy.optimize import fsolve

    x0, y0 = (float(v) for v in np.asarray(start, dtype=float)[:2])
    xf, yf = (float(v) for v in np.asarray(goal, dtype=float)[:2])
    v = speed

    def big_f(th: float, thf: float) -> float:
        sec, tan = 1.0 / np.cos(th), np.tan(th)
        return (v / 2) * np.log(abs(sec + tan)) + (a * yf + v / np.cos(thf)) * tan - (v / 2) * sec * tan

    def eqs(z: np.ndarray) -> list[float]:
        th0, thf = z
        y = yf + (v / a) * (1.0 / np.cos(thf) - 1.0 / np.cos(th0))
        x = xf - (big_f(th0, thf) - big_f(thf, thf)) / a
        return [x - x0, y - y0]

    best = np.inf
    for centre in (0.0, np.pi):
        for g0 in np.linspace(-1.4, 1.4, 15):
            for gf in np.linspace(-1.4, 1.4, 15):
                sol, _, ok, _ = fsolve(eqs, [centre + g0, centre + gf], full_output=True, xtol=1e-13)
                if ok != 1 or np.max(np.abs(eqs(sol))) > 1e-6 * max(1.0, abs(xf - x0) + abs(yf - y0)):
                    continue
                t = (np.tan(sol[0]) - np.tan(sol[1])) / a
                if t > 0 and np.cos(sol[0]) * np.cos(sol[1]) > 0:
                    best = min(best, t)
    return float(best)

"""6-DOF maneuvering model of a torpedo-shaped AUV in the Fossen form, in a current.

The equations of motion (Fossen 2021, eq. 10.x; Prestero 2001, ch. 4) are
written in the velocity **relative to the water**, ``nu_r = nu - nu_c``::

    M nu_r' + C(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau(delta_r, delta_s, n)
    p_ned'  = R(phi, theta, psi) v_r + c_ned          (position)
    Theta'  = T(phi, theta) omega                      (Euler angles, ZYX)

with ``M`` the rigid-body plus added mass (constant), the rigid-body
Coriolis terms written out in full (centre of gravity ``r_g`` off the origin),
and Prestero's combined nonlinear coefficients for the hydrodynamic Coriolis,
damping and lift.  For a current that is irrotational and constant in the
earth frame over a step, the rigid-body equations in ``nu_r`` are exact: the
body-frame derivative of the current, ``-omega x v_c``, cancels the current's
part of ``omega x v``; the hydrodynamic forces depend on the relative velocity
only.  The current is sampled once per control step (its change over 0.1 s at
2.5 m/s is negligible against its scale of hundreds of metres).

Frames: the model works in north-east-down (NED) and the body frame of [P]
(x forward, y starboard, z down); ``psi`` is the compass heading (0 north,
clockwise).  :mod:`uuvplan.vehicle.fly` converts to the project's frame (x
east, y north, z down) at the edge.

State vector (16): ``[N, E, D, phi, theta, psi, u_r, v_r, w_r, p, q, r,
delta_r, delta_s, n, energy]`` in m, rad, m/s, rad/s, rad, rpm and J (the
propeller shaft energy).  The actuators are first-order lags towards the
(saturated) command, rate-limited.  Integration: classical RK4 at a fixed
step (:func:`rk4`), compiled with numba.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from uuvplan.vehicle.remus100 import REMUS100, Remus100Params

FloatArray = NDArray[np.float64]

#: Number of states.
N_STATE = 16
#: State indices.
I_POS, I_ATT, I_NU, I_DR, I_DS, I_N, I_E = 0, 3, 6, 12, 13, 14, 15

#: Coefficient order of the packed array the compiled derivative reads (its literal indices).
_ORDER = (
    "weight", "buoyancy", "xg", "yg", "zg", "xb", "yb", "zb", "ixx", "iyy", "izz",  # 0-10
    "X_uu", "X_wq", "X_qq", "X_vr", "X_rr",  # 11-15
    "Y_vv", "Y_rr", "Y_uv", "Y_ur", "Y_wp", "Y_pq", "Y_uudr",  # 16-22
    "Z_ww", "Z_qq", "Z_uw", "Z_uq", "Z_vp", "Z_rp", "Z_uuds",  # 23-29
    "K_pp", "K_prop_ref", "ref_rpm",  # 30-32
    "M_ww", "M_qq", "M_uw", "M_uq", "M_vp", "M_rp", "M_uuds",  # 33-39
    "N_vv", "N_rr", "N_uv", "N_ur", "N_wp", "N_pq", "N_uudr",  # 40-46
    "fin_max", "fin_time_constant", "fin_rate_max",  # 47-49
    "max_rpm", "rpm_time_constant", "rpm_rate_max",  # 50-52
)  # 53: k_nn, 54: k_nu, 55: mass


def pack(params: Remus100Params) -> FloatArray:
    """The coefficients in the order the compiled model reads (:data:`_ORDER`, then thrust, mass)."""
    k_nn, k_nu = params.thrust_coefficients()
    return np.array([float(getattr(params, k)) for k in _ORDER] + [k_nn, k_nu, params.mass])


@numba.njit(cache=True, nogil=True)
def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


@numba.njit(cache=True, nogil=True)
def derivative(x: FloatArray, cmd: FloatArray, cur: FloatArray, c: FloatArray,
               minv: FloatArray) -> FloatArray:
    """Time derivative of the state ``x`` (module docs) under the command ``cmd``.

    Parameters
    ----------
    x : ndarray (16,)
        State.
    cmd : ndarray (3,)
        Commanded rudder [rad], stern planes [rad], propeller speed [rpm].
    cur : ndarray (3,)
        Current in NED [m/s].
    c : ndarray
        Packed coefficients (:func:`pack`).
    minv : ndarray (6, 6)
        Inverse of the mass matrix.
    """
    W, B = c[0], c[1]
    xg, yg, zg, xb, yb, zb = c[2], c[3], c[4], c[5], c[6], c[7]
    ixx, iyy, izz = c[8], c[9], c[10]
    m = c[55]
    phi, th, psi = x[3], x[4], x[5]
    u, v, w, p, q, r = x[6], x[7], x[8], x[9], x[10], x[11]
    dr, ds, n_rpm = x[12], x[13], x[14]
    sphi, cphi = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(th), math.cos(th)
    spsi, cpsi = math.sin(psi), math.cos(psi)
    n = n_rpm / 60.0  # rev/s
    # propeller thrust (linear K_T(J)) and its torque on the hull (Prestero's K_prop ~ n^2)
    if n > 0.0:
        x_prop = c[53] * n * n + c[54] * n * u
    else:
        x_prop = c[53] * n * abs(n)
    ratio = n_rpm / c[32]
    k_prop = c[31] * ratio * abs(ratio)
    uu = u * u
    # hydrodynamic forces (Prestero's combined coefficients) on the relative velocity
    X = c[11] * u * abs(u) + c[12] * w * q + c[13] * q * q + c[14] * v * r + c[15] * r * r + x_prop
    Y = (c[16] * v * abs(v) + c[17] * r * abs(r) + c[18] * u * v + c[19] * u * r + c[20] * w * p
         + c[21] * p * q + c[22] * uu * dr)
    Z = (c[23] * w * abs(w) + c[24] * q * abs(q) + c[25] * u * w + c[26] * u * q + c[27] * v * p
         + c[28] * r * p + c[29] * uu * ds)
    K = c[30] * p * abs(p) + k_prop
    M = (c[33] * w * abs(w) + c[34] * q * abs(q) + c[35] * u * w + c[36] * u * q + c[37] * v * p
         + c[38] * r * p + c[39] * uu * ds)
    N = (c[40] * v * abs(v) + c[41] * r * abs(r) + c[42] * u * v + c[43] * u * r + c[44] * w * p
         + c[45] * p * q + c[46] * uu * dr)
    # hydrostatics, -g(eta) (Fossen 2021 eq. 4.6)
    wb = W - B
    X += -wb * sth
    Y += wb * cth * sphi
    Z += wb * cth * cphi
    K += -(yg * W - yb * B) * cth * cphi + (zg * W - zb * B) * cth * sphi * -1.0
    M += -(zg * W - zb * B) * sth - (xg * W - xb * B) * cth * cphi
    N += (xg * W - xb * B) * cth * sphi + (yg * W - yb * B) * sth
    # rigid-body terms without accelerations, moved to the right-hand side
    X -= m * (-v * r + w * q - xg * (q * q + r * r) + yg * p * q + zg * p * r)
    Y -= m * (-w * p + u * r - yg * (r * r + p * p) + zg * q * r + xg * q * p)
    Z -= m * (-u * q + v * p - zg * (p * p + q * q) + xg * r * p + yg * r * q)
    K -= (izz - iyy) * q * r + m * (yg * (-u * q + v * p) - zg * (-w * p + u * r))
    M -= (ixx - izz) * r * p + m * (zg * (-v * r + w * q) - xg * (-u * q + v * p))
    N -= (iyy - ixx) * p * q + m * (xg * (-w * p + u * r) - yg * (-v * r + w * q))
    out = np.empty(16)
    f = (X, Y, Z, K, M, N)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += minv[i, j] * f[j]
        out[6 + i] = acc
    # kinematics: position from the relative velocity plus the current, Euler angles (ZYX)
    out[0] = (cpsi * cth * u + (cpsi * sth * sphi - spsi * cphi) * v
              + (spsi * sphi + cpsi * cphi * sth) * w + cur[0])
    out[1] = (spsi * cth * u + (cpsi * cphi + sphi * sth * spsi) * v
              + (sth * spsi * cphi - cpsi * sphi) * w + cur[1])
    out[2] = -sth * u + cth * sphi * v + cth * cphi * w + cur[2]
    out[3] = p + (sphi * q + cphi * r) * sth / cth
    out[4] = cphi * q - sphi * r
    out[5] = (sphi * q + cphi * r) / cth
    # actuators: first-order lag towards the saturated command, rate-limited
    fmax, tf, frate = c[47], c[48], c[49]
    out[12] = _clip((_clip(cmd[0], -fmax, fmax) - dr) / tf, -frate, frate)
    out[13] = _clip((_clip(cmd[1], -fmax, fmax) - ds) / tf, -frate, frate)
    nmax, tn, nrate = c[50], c[51], c[52]
    out[14] = _clip((_clip(cmd[2], -nmax, nmax) - n_rpm) / tn, -nrate, nrate)
    # shaft power 2 pi n Q, with Q = |K_prop| (the torque the hull takes is the shaft's)
    out[15] = 2.0 * math.pi * abs(n) * abs(k_prop)
    return out


@numba.njit(cache=True, nogil=True)
def rk4(x: FloatArray, cmd: FloatArray, cur: FloatArray, c: FloatArray, minv: FloatArray,
        dt: float, steps: int) -> FloatArray:
    """``steps`` classical Runge-Kutta steps of ``dt`` [s] from ``x`` under a held command and current."""
    y = x.copy()
    for _ in range(steps):
        k1 = derivative(y, cmd, cur, c, minv)
        k2 = derivative(y + 0.5 * dt * k1, cmd, cur, c, minv)
        k3 = derivative(y + 0.5 * dt * k2, cmd, cur, c, minv)
        k4 = derivative(y + dt * k3, cmd, cur, c, minv)
        y = y + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return y


#: Default integration step [s]: halving it moves a 1 km leg's track by far less than 1 cm
#: (tests/vehicle/test_dynamics.py); the roll mode (period about 1.3 s) sets it.
DEFAULT_STEP = 0.05


@dataclass(frozen=True, eq=False)
class VehicleModel:
    """A vehicle's coefficients, ready for the compiled integrator.

    Parameters
    ----------
    params : Remus100Params
        The coefficients (default: the shipped REMUS 100).
    step : float
        RK4 step [s].
    """

    params: Remus100Params = REMUS100
    step: float = DEFAULT_STEP

    def __post_init__(self) -> None:
        object.__setattr__(self, "_c", pack(self.params))
        object.__setattr__(self, "_minv", np.linalg.inv(self.params.mass_matrix()))

    def initial_state(self, north: float = 0.0, east: float = 0.0, depth: float = 0.0,
                      heading: float = 0.0, surge: float = 0.0, rpm: float = 0.0) -> FloatArray:
        """A state at rest (or at ``surge`` [m/s] through the water) at a position [m] and heading [rad]."""
        x = np.zeros(N_STATE)
        x[0], x[1], x[2], x[5], x[6], x[I_N] = north, east, depth, heading, surge, rpm
        return x

    def advance(self, x: FloatArray, cmd: FloatArray, current_ned: FloatArray, duration: float) -> FloatArray:
        """The state ``duration`` [s] after ``x`` with the command and the current held.

        ``duration`` is split into whole steps of at most :attr:`step`.
        """
        steps = max(1, math.ceil(duration / self.step - 1e-9))
        return rk4(np.asarray(x, dtype=float), np.asarray(cmd, dtype=float),
                   np.asarray(current_ned, dtype=float), self._c, self._minv,  # type: ignore[attr-defined]
                   duration / steps, steps)

    def rate(self, x: FloatArray, cmd: FloatArray, current_ned: FloatArray) -> FloatArray:
        """The state derivative at ``x`` (:func:`derivative`)."""
        return derivative(np.asarray(x, dtype=float), np.asarray(cmd, dtype=float),
                          np.asarray(current_ned, dtype=float), self._c, self._minv)  # type: ignore[attr-defined]

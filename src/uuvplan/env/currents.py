"""Ocean current fields (paper Sec. II-B, eq. 5).

Every field implements :class:`CurrentField`: a vectorised
``velocity(t, x, y) -> (u, v)`` in m/s, x east, y north, in the local metric
frame; ``t`` in seconds since mission start broadcasts against ``x`` and
``y`` (planners evaluate the field at the time the vehicle will be at each
sample).  Fields are immutable and cheap to evaluate at any time in any order.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.errors import DataFormatError

FloatArray = NDArray[np.float64]


class CurrentField(abc.ABC):
    """A horizontal current ``(u, v)`` [m/s] as a function of time and position.

    Subclasses implement :meth:`velocity`.  The optional behaviour has
    declared defaults, so callers never probe for it by name:
    :meth:`is_steady` (False: always safe), :meth:`at_time` (the field frozen
    at a time, a :class:`FrozenCurrent` unless a subclass knows better) and
    :meth:`to_dict` (a clear error unless the field is serialisable).
    """

    @abc.abstractmethod
    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Current at time ``t`` [s] and position ``(x, y)`` [m].

        ``t``, ``x`` and ``y`` broadcast against each other; the result has the
        broadcast shape.  Returns eastward ``u`` and northward ``v`` in m/s.
        """

    def speed(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Current magnitude ``|v_c|`` [m/s] at ``(t, x, y)``."""
        u, v = self.velocity(t, x, y)
        return np.hypot(u, v)

    def __add__(self, other: CurrentField) -> CurrentSum:
        return CurrentSum((self, other))

    def is_steady(self) -> bool:
        """True when the field is known not to depend on time (default: False, always safe)."""
        return False

    def at_time(self, t: float) -> CurrentField:
        """The field frozen at time ``t`` [s] (a steady snapshot, e.g. a nowcast)."""
        return self if self.is_steady() else FrozenCurrent(self, float(t))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (see :func:`current_from_dict`); not every field can be written."""
        raise DataFormatError(f"{type(self).__name__} cannot be serialised; use a gridded or analytic current")

    def vortex_terms(self, knot_times: FloatArray) -> list[VortexTerms] | None:
        """The field as Lamb-Oseen vortices plus a uniform part on ``knot_times`` [s]
        (see :func:`vortex_table`), or ``None`` when it is not such a sum (the default)."""
        return None

    def speed_bound(self) -> float | None:
        """An upper bound [m/s] of the current speed anywhere at any time, or ``None`` when
        the field cannot give one (the default)."""
        return None


class FrozenCurrent(CurrentField):
    """``base`` frozen at time ``t`` [s]: steady, the base field's velocity at that time everywhere."""

    def __init__(self, base: CurrentField, t: float) -> None:
        self.base, self.t = base, float(t)

    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        ta, xa, ya = _broadcast(t, x, y)
        return self.base.velocity(np.full(ta.shape, self.t), xa, ya)

    def is_steady(self) -> bool:
        """Always True."""
        return True

    def speed_bound(self) -> float | None:
        """The base field's bound."""
        return self.base.speed_bound()


@dataclass(frozen=True)
class VortexTerms:
    """Part of a field as Lamb-Oseen vortices on time knots (see :class:`VortexTable`).

    ``cx, cy, lrel, peak`` have shape ``(n_knots, m)``, ``radius`` and ``strength``
    ``(m,)``; ``u0, v0`` [m/s] is a uniform part.
    """

    cx: FloatArray
    cy: FloatArray
    lrel: FloatArray
    peak: FloatArray
    radius: FloatArray
    strength: FloatArray
    u0: float = 0.0
    v0: float = 0.0

    @classmethod
    def empty(cls, n_knots: int, u0: float = 0.0, v0: float = 0.0) -> VortexTerms:
        """No vortex, only the uniform part ``(u0, v0)`` [m/s]."""
        z = np.zeros((n_knots, 0))
        return cls(z, z, z, z, np.zeros(0), np.zeros(0), u0, v0)


@dataclass(frozen=True)
class VortexTable:
    """A sum of Lamb-Oseen vortices plus a uniform part, tabulated on time knots.

    ``cx, cy, lrel, peak`` have shape ``(n_knots, n)``: centre [m], relative
    radius and relative strength factor at ``t_k = (k0 + k) * knot`` [s];
    ``radius`` and ``strength`` ``(n,)`` are the mean core radius [m] and
    strength [m^2/s]; ``u0, v0`` [m/s] the uniform part.  Between knots the
    parameters are linear in time, exactly as :class:`VortexField` evaluates
    them, so the table's current is the field's own (to round-off); the
    compiled kernels of the inner layer read it
    (:func:`uuvplan.path._kernels.current_at`).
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


def vortex_table(current: CurrentField, t_lo: float, t_hi: float) -> VortexTable | None:
    """Tabulate ``current`` over ``[t_lo, t_hi]`` [s] on the knots ``k * NOISE_KNOT``;
    ``None`` when the field is not a sum of vortices and uniform currents."""
    knot = float(NOISE_KNOT)
    k0 = math.floor(t_lo / knot)
    k1 = math.floor(t_hi / knot) + 1
    kt = np.arange(k0, k1 + 1, dtype=float) * knot
    terms = current.vortex_terms(kt)
    if terms is None:
        return None
    u0 = v0 = 0.0
    for term in terms:
        u0 += term.u0
        v0 += term.v0
    names = ("cx", "cy", "lrel", "peak", "radius", "strength")
    with_vortices = [term for term in terms if term.radius.size]
    if with_vortices:
        arrays = {k: np.ascontiguousarray(np.concatenate([getattr(t, k) for t in with_vortices], axis=-1),
                                          dtype=float) for k in names}
    else:
        arrays = {k: np.zeros((kt.size, 0)) for k in ("cx", "cy", "lrel", "peak")}
        arrays["radius"] = arrays["strength"] = np.zeros(0)
    return VortexTable(k0=k0, knot=knot, u0=u0, v0=v0, **arrays)


def _broadcast(t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    ta, xa, ya = np.broadcast_arrays(
        np.asarray(t, dtype=float), np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    )
    return ta, xa, ya


@dataclass(frozen=True)
class UniformCurrent(CurrentField):
    """Spatially and temporally constant current ``(u, v)`` [m/s]."""

    u: float = 0.0
    v: float = 0.0

    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        ta, _, _ = _broadcast(t, x, y)
        return np.full(ta.shape, float(self.u)), np.full(ta.shape, float(self.v))

    def is_steady(self) -> bool:
        """Always True."""
        return True

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (see :func:`current_from_dict`)."""
        return {"type": "uniform", "u": float(self.u), "v": float(self.v)}

    def vortex_terms(self, knot_times: FloatArray) -> list[VortexTerms] | None:
        """The uniform part of a vortex table."""
        return [VortexTerms.empty(knot_times.size, float(self.u), float(self.v))]

    def speed_bound(self) -> float | None:
        """The speed itself."""
        return math.hypot(float(self.u), float(self.v))


#: No row index: every point takes the parameters of the one time (:func:`uuvplan.env._kernels.vortex_sum`).
_NO_ROWS = np.empty(0, dtype=np.int64)


def lamb_oseen_velocity(
    x: ArrayLike,
    y: ArrayLike,
    x0: ArrayLike,
    y0: ArrayLike,
    radius: ArrayLike,
    strength: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Velocity of one Lamb-Oseen vortex, paper eq. (5).

    ``u = -S (1 - exp(-r^2 / l^2)) (y - y0) / (2 pi r^2)`` and
    ``v =  S (1 - exp(-r^2 / l^2)) (x - x0) / (2 pi r^2)`` with centre
    ``(x0, y0)`` [m], core radius ``l`` [m] and strength (circulation)
    ``S`` [m^2/s]; ``S > 0`` turns counter-clockwise.  The centre itself has
    zero velocity (the limit of the formula).  All inputs broadcast.
    """
    dx = np.asarray(x, dtype=float) - x0
    dy = np.asarray(y, dtype=float) - y0
    r2 = dx * dx + dy * dy
    l2 = np.asarray(radius, dtype=float) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        # (1 - exp(-r2/l2)) / r2 -> 1/l2 as r -> 0; -expm1 keeps precision near the core.
        factor = np.where(r2 > 1e-12 * l2, -np.expm1(-r2 / l2) / r2, 1.0 / l2)
    k = np.asarray(strength, dtype=float) * factor / (2.0 * np.pi)
    return -k * dy, k * dx


@dataclass(frozen=True)
class LambOseenVortex(CurrentField):
    """One steady Lamb-Oseen vortex, paper eq. (5).

    Parameters
    ----------
    x, y : float
        Vortex centre [m].
    radius : float
        Core radius ``l`` [m] (> 0).
    strength : float
        Circulation ``S`` [m^2/s]; positive is counter-clockwise.  The peak
        tangential speed is ``0.10157 S / l`` at ``r = 1.1209 l``.
    """

    x: float
    y: float
    radius: float
    strength: float

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise ValueError(f"vortex radius must be > 0 m, got {self.radius}")

    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        _, xa, ya = _broadcast(t, x, y)
        return lamb_oseen_velocity(xa, ya, self.x, self.y, self.radius, self.strength)

    def is_steady(self) -> bool:
        """Always True."""
        return True

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (see :func:`current_from_dict`)."""
        return {"type": "lamb_oseen", "x": self.x, "y": self.y, "radius": self.radius, "strength": self.strength}

    def vortex_terms(self, knot_times: FloatArray) -> list[VortexTerms] | None:
        """One steady vortex."""
        nk = knot_times.size
        return [VortexTerms(np.full((nk, 1), float(self.x)), np.full((nk, 1), float(self.y)), np.ones((nk, 1)),
                            np.ones((nk, 1)), np.array([float(self.radius)]), np.array([float(self.strength)]))]

    def speed_bound(self) -> float | None:
        """The peak tangential speed ``PEAK_FACTOR |S| / l``."""
        return PEAK_FACTOR * abs(float(self.strength)) / float(self.radius)


@dataclass(frozen=True)
class CurrentSum(CurrentField):
    """Superposition of several current fields (velocities add)."""

    fields: Sequence[CurrentField]

    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        ta, xa, ya = _broadcast(t, x, y)
        u = np.zeros(ta.shape)
        v = np.zeros(ta.shape)
        for field in self.fields:
            fu, fv = field.velocity(ta, xa, ya)
            u += fu
            v += fv
        return u, v

    def is_steady(self) -> bool:
        """True when every member is steady."""
        return all(f.is_steady() for f in self.fields)

    def at_time(self, t: float) -> CurrentField:
        """Every member frozen at ``t`` [s] (a uniform background stays as it is)."""
        return self if self.is_steady() else CurrentSum(tuple(f.at_time(t) for f in self.fields))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (every member must be serialisable)."""
        return {"type": "sum", "fields": [f.to_dict() for f in self.fields]}

    def speed_bound(self) -> float | None:
        """The sum of the members' bounds (``None`` when one has none)."""
        total = 0.0
        for f in self.fields:
            b = f.speed_bound()
            if b is None:
                return None
            total += b
        return total

    def vortex_terms(self, knot_times: FloatArray) -> list[VortexTerms] | None:
        """The members' terms, in order; ``None`` when one member is not a vortex sum."""
        out: list[VortexTerms] = []
        for f in self.fields:
            terms = f.vortex_terms(knot_times)
            if terms is None:
                return None
            out += terms
        return out


# --------------------------------------------------------------------------------------------
# Time-varying vortex field (eq. 5 with the paper's noisy parameter updates)
# --------------------------------------------------------------------------------------------

#: Peak tangential speed of a Lamb-Oseen vortex is ``PEAK_FACTOR * S / l`` (at r = 1.1209 l).
PEAK_FACTOR = 0.1015683

_PARAMS = ("x", "y", "radius", "speed")

#: Spacing [s] of the knots at which the parameter processes are evaluated exactly.
NOISE_KNOT = 30.0
#: Single times whose vortex parameters a field keeps (a bounded cache; cleared when full).
SCALAR_CACHE_SIZE = 8192
#: Most knots a field tabulates (``VortexField._knot_rows``): 20,000 x 30 s is about a week;
#: times spread wider take the per-batch knots.
KNOT_TABLE_MAX = 20_000
#: Most numbers in a field's knot table (16 MB): a field of many vortices keeps fewer knots.
KNOT_TABLE_VALUES = 2_000_000
#: Knots the table grows by at least (about 2 hours).
KNOT_BLOCK = 256


def _smooth_noise(t: FloatArray, omega: FloatArray, phase: FloatArray) -> FloatArray:
    """Bounded smooth noise ``h(t) = mean_k cos(omega_k t + phase_k)`` in [-1, 1].

    ``t`` has any shape; ``omega`` and ``phase`` have shape ``(..., K)``; the
    result has shape ``t.shape + omega.shape[:-1]``.
    """
    arg = t[(...,) + (None,) * omega.ndim] * omega + phase
    return np.cos(arg).mean(axis=-1)


@dataclass(frozen=True, eq=False)
class VortexField(CurrentField):
    """Sum of Lamb-Oseen vortices (eq. 5) whose parameters vary smoothly in time.

    Each vortex ``i`` has a mean centre ``(x_i, y_i)`` [m], mean core radius
    ``l_i`` [m], mean strength ``S_i`` [m^2/s] (sign = turning sense) and a
    noise level ``noise_i`` (dimensionless, the paper's "Gaussian noise in a
    range of 0.1-0.8").  At time ``t`` [s]::

        x_i(t) = x_i + wander * noise_i * l_i * h_x(t)   (centre wanders up to wander * noise * l)
        y_i(t) = y_i + wander * noise_i * l_i * h_y(t)
        l_i(t) = l_i * (1 + noise_i * h_l(t))        (radius varies by up to +-noise)
        U_i(t) = 1 + noise_i * h_U(t)                (relative peak speed)
        S_i(t) = S_i * U_i(t) * (l_i(t) / l_i)       (so the peak speed S/l varies as U_i)

    where every ``h(t) = (1/K) sum_k cos(omega_k t + phi_k)`` is an independent
    smooth random process: ``K`` (default 4) sinusoids with random phases and
    periods log-uniform in ``[time_scale / 2, 2 time_scale]``.  By the central
    limit theorem ``h`` is close to a Gaussian process (std ``1 / sqrt(2K)``,
    0.35 for K = 4), and it is bounded by 1, so ``noise`` is the *maximum
    relative amplitude* of the variation: radius and strength stay positive and
    the peak speed of a vortex never exceeds ``(1 + noise_i)`` times its mean.
    Interpretation choice: the paper gives only the noise range; a bounded,
    smooth process keeps the field physical (no sign flips, no speed blow-up)
    and is cheap and exact at any ``t`` in any order, with no state.

    Every array has shape ``(n,)`` except ``omega`` and ``phase``, shape
    ``(n, 4, K)`` (parameters in the order x, y, radius, speed).  Build one
    with :meth:`random`; :meth:`at_time` freezes it into a :class:`CurrentSum`.
    """

    x: FloatArray
    y: FloatArray
    radius: FloatArray
    strength: FloatArray
    noise: FloatArray
    omega: FloatArray
    phase: FloatArray
    wander: float = 0.5
    # Parameters at single times [s]: obstacle forecasts and the vehicle's motion step
    # through the same grid of times again and again (not part of the field's value).
    _at_scalar: dict[float, tuple[FloatArray, FloatArray, FloatArray, FloatArray]] = dataclasses.field(
        default_factory=dict, init=False, repr=False, compare=False
    )
    # ``h`` at consecutive knots from the first one: (first knot, table (m, n, 4)); see _knot_rows.
    _knots: tuple[int, FloatArray] = dataclasses.field(
        default_factory=lambda: (0, np.zeros((0, 0, 0))), init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "wander", float(self.wander))
        for name in ("x", "y", "radius", "strength", "noise"):
            arr = np.atleast_1d(np.asarray(getattr(self, name), dtype=float)).copy()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        n = self.x.size
        for name in ("omega", "phase"):
            arr = np.asarray(getattr(self, name), dtype=float).copy()
            if arr.size == 0:
                arr = arr.reshape(n, len(_PARAMS), 0)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if not all(getattr(self, a).shape == (n,) for a in ("y", "radius", "strength", "noise")):
            raise ValueError("vortex x, y, radius, strength and noise must be 1-D of equal length")
        if self.omega.shape != self.phase.shape or self.omega.shape[:2] != (n, len(_PARAMS)):
            raise ValueError(f"vortex omega and phase must have shape ({n}, 4, K)")
        if np.any(self.radius <= 0):
            raise ValueError("vortex radius must be > 0 m")
        if np.any((self.noise < 0) | (self.noise >= 1)):
            raise ValueError("vortex noise must be in [0, 1) (relative amplitude)")

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        bounds: Sequence[float],
        n_vortices: int | None = None,
        *,
        radius: tuple[float, float] | None = None,
        peak_speed: tuple[float, float] = (0.1, 0.3),
        noise: tuple[float, float] = (0.1, 0.8),
        time_scale: float = 7200.0,
        n_modes: int = 4,
        wander: float = 0.5,
    ) -> VortexField:
        """Random vortices over the area ``bounds = (xmin, ymin, xmax, ymax)`` [m].

        Parameters
        ----------
        rng : numpy.random.Generator
            The only source of randomness; same state, same field.
        bounds : sequence of float
            Operating area [m]; mean centres are uniform in it.
        n_vortices : int, optional
            Number of vortices; ``None`` draws it uniformly from 2..5 (paper).
        radius : (float, float), optional
            Range [m] of the mean core radius (uniform); default 5-15 % of the
            shorter side of the area (500-1500 m on the paper's 10 km field).
        peak_speed : (float, float)
            Range [m/s] of each vortex's mean peak tangential speed (uniform).
            The default 0.1-0.3 m/s is the rotational speed of typical coastal
            eddies (a few tenths of a m/s; docs/currents.md) and keeps a
            vortex within ``(1 + noise) * 0.3 <= 0.54`` m/s, near the paper's
            0.5 m/s sway limit.  0.3-1.0 m/s (the ``strong-current``
            scenario) is a strong tidal current.
        noise : (float, float)
            Range of the per-vortex noise level (uniform), the paper's 0.1-0.8.
        time_scale : float
            Typical period [s] of the parameter variation (sinusoid periods
            are log-uniform in ``[time_scale/2, 2 time_scale]``); 7200 s gives a
            few changes over the paper's 14,400 s mission while the vortex
            centres move at well under 1 m/s (typically 0.1-0.3 m/s; the
            bound is ``wander * noise * l * 4 pi / time_scale``).
        wander : float
            Centre excursion in core radii per unit noise (default 0.5: a
            vortex with noise 0.8 and l = 1 km wanders up to 400 m).
        n_modes : int
            Sinusoids per parameter (``K``); more is closer to Gaussian.
        """
        xmin, ymin, xmax, ymax = map(float, bounds)
        if not (xmax > xmin and ymax > ymin):
            raise ValueError(f"bounds must have xmax > xmin and ymax > ymin, got {tuple(bounds)}")
        if n_vortices is None:
            n_vortices = int(rng.integers(2, 6))
        if n_vortices < 0:
            raise ValueError(f"n_vortices must be >= 0, got {n_vortices}")
        if time_scale <= 0 or n_modes < 1:
            raise ValueError("time_scale must be > 0 s and n_modes >= 1")
        side = min(xmax - xmin, ymax - ymin)
        r_lo, r_hi = radius if radius is not None else (0.05 * side, 0.15 * side)
        n = n_vortices
        cx = rng.uniform(xmin, xmax, n)
        cy = rng.uniform(ymin, ymax, n)
        rad = rng.uniform(r_lo, r_hi, n)
        peak = rng.uniform(*peak_speed, n)
        sign = rng.choice(np.array([-1.0, 1.0]), n)
        strength = sign * peak * rad / PEAK_FACTOR
        lvl = rng.uniform(*noise, n)
        periods = time_scale * np.exp(rng.uniform(np.log(0.5), np.log(2.0), (n, len(_PARAMS), n_modes)))
        phase = rng.uniform(0.0, 2.0 * np.pi, (n, len(_PARAMS), n_modes))
        return cls(cx, cy, rad, strength, lvl, 2.0 * np.pi / periods, phase, wander)

    # -- evaluation ---------------------------------------------------------------------------
    @property
    def count(self) -> int:
        """Number of vortices."""
        return int(self.x.size)

    def parameters(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Vortex centre x, y [m], radius [m] and strength [m^2/s] at times ``t`` [s].

        Each result has shape ``np.shape(t) + (n,)``.
        """
        ta = np.asarray(t, dtype=float)
        if ta.ndim == 0:
            key = float(ta)
            hit = self._at_scalar.get(key)
            if hit is not None:
                return hit
        h = self._noise(ta)
        amp = self.noise[:, None] * h  # (..., n, 4)
        cx = self.x + self.wander * self.radius * amp[..., 0]
        cy = self.y + self.wander * self.radius * amp[..., 1]
        lrel = 1.0 + amp[..., 2]
        rad = self.radius * lrel
        strength = self.strength * (1.0 + amp[..., 3]) * lrel
        if ta.ndim == 0:
            for arr in (cx, cy, rad, strength):
                arr.setflags(write=False)
            if len(self._at_scalar) >= SCALAR_CACHE_SIZE:
                self._at_scalar.clear()
            self._at_scalar[key] = (cx, cy, rad, strength)
        return cx, cy, rad, strength

    def _noise(self, ta: FloatArray) -> FloatArray:
        """The processes ``h(t)``, shape ``ta.shape + (n, 4)``, from exact values at knots.

        ``h`` is evaluated exactly at the knots ``k * NOISE_KNOT`` and linearly
        interpolated in between, so a batch of N times costs cosines at the
        few distinct knots it touches instead of at all N times (planners
        evaluate whole DE populations of path samples at once); the field keeps
        the knots it has computed in a table (:meth:`_knot_rows`), so a knot's
        cosines are computed once per field.  The value at a time does not
        depend on the batch it is in.  With periods of at least
        ``time_scale / 2`` (an hour by default) the interpolation changes ``h``
        by less than ``(NOISE_KNOT * omega)^2 / 8 < 4e-4``.
        """
        if not self.omega.shape[-1]:
            return np.zeros(ta.shape + self.omega.shape[:2])
        s = ta / NOISE_KNOT
        k0 = np.floor(s)
        if ta.ndim == 0:
            # One time (a drift or obstacle step, a forecast): its two knots directly, the same
            # arrays and arithmetic as below without the set operations (about 0.3 ms a call).
            h01 = _smooth_noise(np.array([k0, k0 + 1.0]) * NOISE_KNOT, self.omega, self.phase)
            return h01[0] + (s - k0) * (h01[1] - h01[0])
        w = (s - k0)[..., None, None]
        rows = self._knot_rows(k0)
        if rows is not None:
            table, at = rows
            return table[at] + w * (table[at + 1] - table[at])
        distinct = np.unique(k0)
        knots = np.union1d(distinct, distinct + 1.0)
        h_knots = _smooth_noise(knots * NOISE_KNOT, self.omega, self.phase)
        h0 = h_knots[np.searchsorted(knots, k0)]
        h1 = h_knots[np.searchsorted(knots, k0 + 1.0)]
        return h0 + w * (h1 - h0)

    def _knot_rows(self, k0: FloatArray) -> tuple[FloatArray, NDArray[np.int64]] | None:
        """The table of ``h`` at a run of consecutive knots and the row of every knot ``k0``
        (its next knot is the next row), or None when a ``k0`` is not finite or the run would
        be longer than :data:`KNOT_TABLE_MAX` (or hold more than :data:`KNOT_TABLE_VALUES`).

        A mission asks for the same few hundred knots thousands of times (every leg's
        motion, every check, every flyable grid); the table computes each knot once, by
        the same :func:`_smooth_noise` as a batch of its own (the cosine and the mean of a
        knot do not depend on the knots beside it), so ``h`` is the same, bit for bit.
        """
        if k0.size == 0:
            return None
        lo_k, hi_k = float(np.min(k0)), float(np.max(k0)) + 1.0
        if not (math.isfinite(lo_k) and math.isfinite(hi_k)):
            return None
        lo, hi = int(lo_k), int(hi_k)
        start, table = self._knots
        if table.shape[0] == 0 or lo < start or hi >= start + table.shape[0]:
            new_lo = lo if table.shape[0] == 0 else min(lo, start)
            new_hi = hi if table.shape[0] == 0 else max(hi, start + table.shape[0] - 1)
            per_knot = max(1, self.omega[..., 0].size)
            most = max(KNOT_BLOCK, min(KNOT_TABLE_MAX, KNOT_TABLE_VALUES // per_knot))
            if new_hi - new_lo + 1 > most:
                return None
            # Grown by whole blocks, so a mission's slowly advancing times extend it rarely;
            # the blocks are trimmed where they would pass the limit (lo..hi always fit).
            if table.shape[0]:
                new_lo = max(new_lo - (new_lo - start) % KNOT_BLOCK, new_hi - most + 1)
            new_hi = min(max(new_hi, new_lo + KNOT_BLOCK - 1), new_lo + most - 1)
            knots = np.arange(new_lo, new_hi + 1, dtype=float)
            grown = np.empty((knots.size, *self.omega.shape[:2]))
            if table.shape[0]:
                old = slice(start - new_lo, start - new_lo + table.shape[0])
                fresh = np.ones(knots.size, dtype=bool)
                fresh[old] = False
                grown[old] = table
                grown[fresh] = _smooth_noise(knots[fresh] * NOISE_KNOT, self.omega, self.phase)
            else:
                grown[:] = _smooth_noise(knots * NOISE_KNOT, self.omega, self.phase)
            grown.setflags(write=False)
            start, table = new_lo, grown
            # one attribute: a reader in another thread sees a start and its table together
            object.__setattr__(self, "_knots", (start, table))
        return table, (k0 - start).astype(np.int64)

    def velocity(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        ta = np.asarray(t, dtype=float)
        # Eq. (5) summed over the vortices by the compiled kernel (lamb_oseen_velocity's formula).
        from ._kernels import vortex_sum

        xa = np.asarray(x, dtype=float)
        ya = np.asarray(y, dtype=float)
        if xa.shape != ya.shape or (ta.ndim and ta.shape != xa.shape):
            _, xa, ya = _broadcast(ta, xa, ya)
        shape = xa.shape
        n = self.count
        if n == 0:
            return np.zeros(shape), np.zeros(shape)
        # Parameters are computed on t's own shape (often much smaller than x's): one row per time; each point is told its row (never a copy of the
        # parameters per point: a drift simulation asks for thousands of steps x stations).
        params = [np.ascontiguousarray(np.reshape(a, (-1, n))) for a in self.parameters(ta)]
        if ta.ndim == 0:
            rows = _NO_ROWS
        elif ta.shape == shape:
            rows = np.arange(ta.size, dtype=np.int64)
        else:
            rows = np.ascontiguousarray(
                np.broadcast_to(np.arange(ta.size, dtype=np.int64).reshape(ta.shape), shape).reshape(-1))
        # reshape copies a broadcast or strided input into the contiguous 1-D the kernel takes
        u, v = vortex_sum(np.ascontiguousarray(xa.reshape(-1)), np.ascontiguousarray(ya.reshape(-1)), params[0],
                          params[1], params[2], params[3], rows)
        return u.reshape(shape), v.reshape(shape)

    def is_steady(self) -> bool:
        """True only without vortices (the parameters vary in time)."""
        return self.count == 0

    def at_time(self, t: float) -> CurrentSum:
        """The field frozen at time ``t`` [s]: a steady :class:`CurrentSum` of vortices."""
        cx, cy, rad, strength = self.parameters(float(t))
        return CurrentSum(
            tuple(LambOseenVortex(float(a), float(b), float(c), float(d)) for a, b, c, d in zip(cx, cy, rad, strength, strict=True))
        )

    def speed_bound(self) -> float | None:
        """:meth:`max_speed_bound`."""
        return self.max_speed_bound()

    def max_speed_bound(self) -> float:
        """Upper bound [m/s] of the current speed anywhere at any time (sum of peak speeds)."""
        return float(np.sum(PEAK_FACTOR * np.abs(self.strength) / self.radius * (1.0 + self.noise)))

    def perturbed(
        self, rng: np.random.Generator, error: float = 0.1, phase_error: float = 0.1
    ) -> VortexField:
        """The vehicle's estimate of this field: the truth with a small error.

        The estimate has the same vortices, but each mean centre is shifted by
        ``N(0, error * l)`` [m] per axis, mean radius and strength are scaled
        by ``1 + N(0, error)`` (clipped to [0.5, 1.5]), and the phases of the
        time variation are shifted by ``N(0, phase_error)`` [rad], so the
        estimate drifts slowly away from the truth.  ``error = 0`` and
        ``phase_error = 0`` return an identical field.
        """
        n = self.count
        shift = rng.normal(0.0, error, (2, n)) * self.radius
        scale = np.clip(1.0 + rng.normal(0.0, error, (2, n)), 0.5, 1.5)
        dphase = rng.normal(0.0, phase_error, self.phase.shape)
        return VortexField(
            self.x + shift[0],
            self.y + shift[1],
            self.radius * scale[0],
            self.strength * scale[1],
            self.noise,
            self.omega,
            self.phase + dphase,
            self.wander,
        )

    # -- serialisation ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (lists of floats); :meth:`from_dict` restores the same field."""
        return {
            "type": "vortex_field",
            "x": self.x.tolist(),
            "y": self.y.tolist(),
            "radius": self.radius.tolist(),
            "strength": self.strength.tolist(),
            "noise": self.noise.tolist(),
            "omega": self.omega.tolist(),
            "phase": self.phase.tolist(),
            "wander": self.wander,
        }

    def vortex_terms(self, knot_times: FloatArray) -> list[VortexTerms] | None:
        """The vortices' parameters at the knots, as relative radius and peak-speed factors."""
        if not self.count:
            return []
        cx, cy, rad, s = self.parameters(knot_times)
        lrel = rad / self.radius
        mean_s = np.where(self.strength != 0.0, self.strength, 1.0)
        peak = np.where(self.strength != 0.0, s / (mean_s * lrel), 1.0)
        return [VortexTerms(cx, cy, lrel, peak, np.asarray(self.radius, dtype=float),
                            np.asarray(self.strength, dtype=float))]

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> VortexField:
        """Inverse of :meth:`to_dict`; a missing key is a :class:`~uuvplan.errors.DataFormatError`."""
        try:
            n = len(data["x"])
            omega = np.asarray(data["omega"], dtype=float).reshape(n, len(_PARAMS), -1)
            phase = np.asarray(data["phase"], dtype=float).reshape(n, len(_PARAMS), -1)
            return cls(
                data["x"], data["y"], data["radius"], data["strength"], data["noise"], omega, phase,
                float(data.get("wander", 0.5)),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise DataFormatError(f"vortex field: bad or missing key ({exc}); expected the keys of VortexField.to_dict()") from exc


#: Serialised current types (the ``"type"`` of :meth:`CurrentField.to_dict`) -> a function
#: rebuilding the field from its dict.  Kinds register themselves (:func:`register_current_type`);
#: those defined in other modules are named here by import path and loaded on first use.
_CURRENT_TYPES: dict[str, Any] = {}
_CURRENT_TYPE_MODULES = {"gridded": "uuvplan.env.gridded"}


def register_current_type(name: str, from_dict: Any, module: str | None = None) -> None:
    """Make ``current_from_dict({"type": name, ...})`` call ``from_dict(data)``.

    ``module``: register only the import path of the module that registers the
    type when it is imported (so the type loads on first use).
    """
    if module is not None:
        _CURRENT_TYPE_MODULES[name] = module
    else:
        _CURRENT_TYPES[name] = from_dict


def _plain_from_dict(kind: str, data: dict[str, Any]) -> CurrentField:
    try:
        if kind == "uniform":
            return UniformCurrent(float(data["u"]), float(data["v"]))
        if kind == "lamb_oseen":
            return LambOseenVortex(float(data["x"]), float(data["y"]), float(data["radius"]), float(data["strength"]))
        return CurrentSum(tuple(current_from_dict(d) for d in data["fields"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFormatError(f"current {kind!r}: bad or missing key ({exc})") from exc


for _kind in ("uniform", "lamb_oseen", "sum"):
    register_current_type(_kind, lambda data, kind=_kind: _plain_from_dict(kind, data))
register_current_type("vortex_field", VortexField.from_dict)


def current_from_dict(data: dict[str, Any]) -> CurrentField:
    """Rebuild a current field from its ``to_dict()`` (dispatch on ``"type"``).

    Knows every registered type: ``uniform``, ``lamb_oseen``, ``sum``,
    ``vortex_field`` and ``gridded`` (:class:`uuvplan.env.gridded.GriddedCurrent`).
    """
    kind = data.get("type") if isinstance(data, dict) else None
    if isinstance(kind, str) and kind not in _CURRENT_TYPES and kind in _CURRENT_TYPE_MODULES:
        import importlib

        importlib.import_module(_CURRENT_TYPE_MODULES[kind])  # registers the type
    loader = _CURRENT_TYPES.get(kind) if isinstance(kind, str) else None
    if loader is None:
        known = ", ".join(sorted({*_CURRENT_TYPES, *_CURRENT_TYPE_MODULES}))
        raise DataFormatError(f"current: unknown type {kind!r}; expected one of {known}")
    result: CurrentField = loader(data)
    return result

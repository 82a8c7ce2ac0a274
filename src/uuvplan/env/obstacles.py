"""Obstacles as circles that may move and change radius in time (paper eq. 6).

An :class:`ObstacleField` answers, for any time ``t`` [s], the list of
collision circles ``(x, y, r)`` [m] (centre and the radius including its
uncertainty).  Queries are vectorised over many path points with their own
times, because a path crosses a moving obstacle at the time the vehicle is
there.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.errors import DataFormatError

if TYPE_CHECKING:
    from uuvplan.env.currents import CurrentField
    from uuvplan.env.landmask import LandMask

FloatArray = NDArray[np.float64]


class ObstacleField(abc.ABC):
    """A set of circular no-go zones whose centres and radii depend on time."""

    @abc.abstractmethod
    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Centres and collision radii at times ``t`` [s].

        Returns ``cx, cy, r`` [m], each of shape ``np.shape(t) + (n_obstacles,)``.
        """

    @property
    @abc.abstractmethod
    def count(self) -> int:
        """Number of obstacles."""

    def clearance(self, t: ArrayLike, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Distance [m] from ``(x, y)`` at time ``t`` to the nearest obstacle boundary.

        Negative inside an obstacle; ``+inf`` when there are no obstacles.
        ``t``, ``x`` and ``y`` broadcast against each other.
        """
        ta, xa, ya = np.broadcast_arrays(
            np.asarray(t, dtype=float), np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        )
        if self.count == 0:
            return np.full(ta.shape, np.inf)
        cx, cy, r = self.circles(ta)
        d = np.hypot(xa[..., None] - cx, ya[..., None] - cy) - r
        return d.min(axis=-1)

    def collides(self, t: ArrayLike, x: ArrayLike, y: ArrayLike, margin: float = 0.0) -> NDArray[np.bool_]:
        """True where ``(x, y)`` at time ``t`` is within ``margin`` [m] of an obstacle."""
        return self.clearance(t, x, y) < margin

    def predicted(self, t_now: float) -> ObstacleField:
        """What a vehicle that observed the obstacles at ``t_now`` [s] can predict.

        The returned field answers for later times with circles large enough to
        contain the true obstacle (with the documented confidence).  Default:
        the field itself (its future is known exactly).
        """
        return self

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict with a ``"type"`` key (see :func:`obstacles_from_dict`)."""
        raise NotImplementedError(f"{type(self).__name__} cannot be serialised")


@dataclass(frozen=True, eq=False)
class StaticCircles(ObstacleField):
    """Fixed circles (centres ``x, y`` and radii ``radius``, all in m)."""

    x: FloatArray
    y: FloatArray
    radius: FloatArray

    def __post_init__(self) -> None:
        for name in ("x", "y", "radius"):
            arr = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
            object.__setattr__(self, name, arr)
        if not (self.x.shape == self.y.shape == self.radius.shape) or self.x.ndim != 1:
            raise ValueError("obstacle x, y and radius must be 1-D arrays of equal length")
        if np.any(self.radius < 0):
            raise ValueError("obstacle radius must be >= 0 m")

    @property
    def count(self) -> int:
        return int(self.x.size)

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        shape = (*np.shape(t), self.count)
        return (
            np.broadcast_to(self.x, shape),
            np.broadcast_to(self.y, shape),
            np.broadcast_to(self.radius, shape),
        )

    def to_dict(self) -> dict[str, Any]:
        return {"type": "static", "x": self.x.tolist(), "y": self.y.tolist(), "radius": self.radius.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StaticCircles:
        """Inverse of :meth:`to_dict`."""
        return _load(cls, data, ("x", "y", "radius"))


NO_OBSTACLES = StaticCircles(np.zeros(0), np.zeros(0), np.zeros(0))


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _dump(obj: Any, tag: str, keys: tuple[str, ...]) -> dict[str, Any]:
    """JSON-ready dict of ``obj``'s fields ``keys`` under type ``tag`` (inverse: :func:`_load`)."""
    out: dict[str, Any] = {"type": tag}
    for k in keys:
        val = getattr(obj, k)
        out[k] = val.tolist() if isinstance(val, np.ndarray) else val
    return out


def _load(cls: Any, data: dict[str, Any], keys: Sequence[str], **fixed: Any) -> Any:
    """Build ``cls(**{k: data[k]})``; bad data is a DataFormatError naming the class."""
    try:
        return cls(**{k: data[k] for k in keys}, **fixed)
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFormatError(
            f"{cls.__name__}: bad or missing key ({exc}); expected the keys of {cls.__name__}.to_dict()"
        ) from exc


def _frozen(value: Any, ndim: int | None = None) -> FloatArray:
    arr = np.array(value, dtype=float)
    if ndim == 1:
        arr = np.atleast_1d(arr)
    arr.setflags(write=False)
    return arr


def water_points(rng: np.random.Generator, land: LandMask, count: int, max_tries: int = 1000) -> FloatArray:
    """``count`` points ``(count, 2)`` [m] uniform over the water of ``land``.

    Rejection sampling over ``land.bounds``; raises ``ValueError`` when the
    area has (almost) no water.
    """
    xmin, ymin, xmax, ymax = land.bounds
    out = np.empty((0, 2))
    for _ in range(max_tries):
        if len(out) >= count:
            break
        need = 2 * (count - len(out)) + 4
        pts = np.column_stack([rng.uniform(xmin, xmax, need), rng.uniform(ymin, ymax, need)])
        out = np.vstack([out, pts[land.is_water(pts[:, 0], pts[:, 1])]])
    if len(out) < count:
        raise ValueError("cannot place obstacles: the operating area has no water")
    return out[:count]


#: Radius factor of the isotropic 2-D Gaussian circle holding 98 % of the mass.
def confidence_factor(confidence: float) -> float:
    """``z`` with ``P(|N2(0, s^2 I)| <= z s) = confidence`` (2-D Rayleigh quantile)."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    return math.sqrt(-2.0 * math.log1p(-confidence))


# --------------------------------------------------------------------------------------------
# uncertain static obstacles (eq. 6, first part)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class UncertainStaticObstacles(ObstacleField):
    """No-go zones with a known centre and a radius ``~ N(mean, sigma0)`` varying in time.

    ``radius_i(t) = max(0, mean_i + sigma_i * g_i(t))`` with
    ``g(t) = sqrt(2/K) sum_k cos(omega_k t + phi_k)``: a smooth, stationary,
    approximately Gaussian process of unit variance (the paper's
    "Theta_r changes iteratively"), deterministic given the seed and exact at
    any ``t``.  It is bounded by ``sqrt(2K)``, so :meth:`predicted` can give a
    circle that always contains the zone: ``mean + sqrt(2K) * sigma``
    (2.83 sigma for the default K = 4, a little above the 98 % two-sided
    Gaussian bound of 2.33 sigma).

    Arrays ``x, y, mean_radius, sigma`` have shape ``(n,)`` [m];
    ``omega`` [rad/s] and ``phase`` [rad] have shape ``(n, K)``.
    """

    x: FloatArray
    y: FloatArray
    mean_radius: FloatArray
    sigma: FloatArray
    omega: FloatArray
    phase: FloatArray

    def __post_init__(self) -> None:
        for name in ("x", "y", "mean_radius", "sigma"):
            object.__setattr__(self, name, _frozen(getattr(self, name), 1))
        n = self.x.size
        for name in ("omega", "phase"):
            object.__setattr__(self, name, _frozen(np.reshape(getattr(self, name), (n, -1))))
        if not all(getattr(self, a).shape == (n,) for a in ("y", "mean_radius", "sigma")):
            raise ValueError("obstacle x, y, mean_radius and sigma must be 1-D of equal length")
        if self.omega.shape != self.phase.shape:
            raise ValueError("obstacle omega and phase must have the same shape (n, K)")
        if np.any(self.mean_radius < 0) or np.any(self.sigma < 0):
            raise ValueError("obstacle mean_radius and sigma must be >= 0 m")

    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        land: LandMask,
        count: int,
        *,
        mean_radius: tuple[float, float] = (100.0, 300.0),
        sigma: float = 0.2,
        time_scale: float = 1800.0,
        n_modes: int = 4,
        current: CurrentField | None = None,
        horizon: float = 14400.0,
    ) -> UncertainStaticObstacles:
        """``count`` zones centred in water.

        ``mean_radius`` [m] is drawn uniformly from the range; ``sigma0 =
        sigma * mean`` (relative, default 0.2); the radius varies with typical
        period ``time_scale`` [s] (sinusoid periods log-uniform in
        ``[time_scale/2, 2 time_scale]``).  ``current`` and ``horizon`` are
        accepted for a uniform factory signature and unused (a static zone
        does not drift).
        """
        del current, horizon
        pts = water_points(rng, land, count)
        mean = rng.uniform(*mean_radius, count)
        periods = time_scale * np.exp(rng.uniform(np.log(0.5), np.log(2.0), (count, n_modes)))
        phase = rng.uniform(0.0, 2.0 * np.pi, (count, n_modes))
        return cls(pts[:, 0], pts[:, 1], mean, sigma * mean, 2.0 * np.pi / periods, phase)

    @property
    def count(self) -> int:
        return int(self.x.size)

    @property
    def max_radius(self) -> FloatArray:
        """Largest radius [m] each zone ever takes: ``mean + sqrt(2K) sigma``."""
        k = self.omega.shape[1]
        return self.mean_radius + math.sqrt(2.0 * k) * self.sigma

    def radius(self, t: ArrayLike) -> FloatArray:
        """True radius [m] at times ``t`` [s], shape ``np.shape(t) + (n,)``."""
        ta = np.asarray(t, dtype=float)
        k = self.omega.shape[1]
        if k == 0:
            return np.broadcast_to(self.mean_radius, (*ta.shape, self.count)).copy()
        g = np.cos(ta[..., None, None] * self.omega + self.phase).sum(axis=-1) * math.sqrt(2.0 / k)
        return np.maximum(self.mean_radius + self.sigma * g, 0.0)

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        r = self.radius(t)
        return np.broadcast_to(self.x, r.shape), np.broadcast_to(self.y, r.shape), r

    def predicted(self, t_now: float) -> ObstacleField:
        """Known centres with the hard upper bound of the radius (always contains the zone)."""
        return StaticCircles(self.x, self.y, self.max_radius)

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "uncertain_static",
            **{k: getattr(self, k).tolist() for k in ("x", "y", "mean_radius", "sigma", "omega", "phase")},
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> UncertainStaticObstacles:
        """Inverse of :meth:`to_dict`."""
        return _load(cls, data, ("x", "y", "mean_radius", "sigma", "omega", "phase"))


# --------------------------------------------------------------------------------------------
# moving obstacles (eq. 6, second part)
# --------------------------------------------------------------------------------------------
def _ou_position_variance(dt: FloatArray, sigma_v: float, tau: float) -> FloatArray:
    """Per-axis variance [m^2] of the displacement error of an Ornstein-Uhlenbeck
    velocity (std ``sigma_v``, time constant ``tau``) after ``dt`` [s], given the
    velocity at ``dt = 0``: ``sigma_v^2 tau^2 (2s - 3 + 4 e^-s - e^-2s)``, ``s = dt/tau``."""
    s = np.maximum(np.asarray(dt, dtype=float), 0.0) / tau
    with np.errstate(over="ignore"):
        exact = 2.0 * s - 3.0 + 4.0 * np.exp(-s) - np.exp(-2.0 * s)
    series = (2.0 / 3.0) * s**3 - 0.5 * s**4  # exact form cancels badly for small s
    f = np.where(s < 1e-2, series, exact)
    return sigma_v**2 * tau**2 * np.maximum(f, 0.0)


@dataclass(frozen=True, eq=False)
class MovingObstacles(ObstacleField):
    """Obstacles that move on their own and drift with the current (eq. 6).

    Motion model (our reading of eq. 6, documented in docs/currents.md): each
    obstacle's own velocity is an Ornstein-Uhlenbeck process (the "random
    motion" ``N(0, sigma)``: stationary std ``speed_sigma`` [m/s] per axis,
    time constant ``time_scale`` [s]), and it drifts with the local current,
    so its ground velocity is ``v_own + v_c(t, p)``.  The truth is integrated
    once on a time grid ``t0 + k dt`` over the horizon (midpoint rule for the
    current), stored, and linearly interpolated, so :meth:`circles` is cheap,
    vectorised and deterministic.  A step that would end on land is refused:
    the obstacle stays where it is and its own velocity is reversed (it
    bounces off the coast).  Before ``t0`` and after the horizon the position
    is held at the first / last grid point.

    :meth:`circles` returns the true centres and the physical ``radius``
    (body plus safety distance).  The uncertainty lives in :meth:`predicted`:
    what the vehicle, having observed the obstacles at ``t_now`` (sonar), can
    say about later times: the centre extrapolated with the observed own
    velocity (decaying as the OU mean) plus the observed current drift, and a
    collision circle ``radius + z * sigma_ou(dt) + current_uncertainty *
    current_scale * dt`` that grows with the prediction horizon ``dt`` --
    the paper's 98 % confidence circles (``z = 2.80`` for 98 % of a 2-D
    Gaussian) widened by the drift uncertainty proportional to the current
    magnitude (the paper's ``U_R^C``).

    Array fields: ``px, py`` positions [m], ``vx, vy`` own velocities [m/s]
    and ``cu, cv`` current at the obstacle [m/s], all shape ``(nt, n)``;
    ``radius`` shape ``(n,)`` [m].
    """

    t0: float
    dt: float
    px: FloatArray
    py: FloatArray
    vx: FloatArray
    vy: FloatArray
    cu: FloatArray
    cv: FloatArray
    radius: FloatArray
    speed_sigma: float = 0.3
    time_scale: float = 600.0
    current_scale: float = 0.0
    current_uncertainty: float = 0.3
    confidence: float = 0.98

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _frozen(self.radius, 1))
        n = self.radius.size
        for name in ("px", "py", "vx", "vy", "cu", "cv"):
            arr = _frozen(np.reshape(getattr(self, name), (-1, n)))
            object.__setattr__(self, name, arr)
        nt = self.px.shape[0]
        if nt < 1 or any(getattr(self, a).shape != (nt, n) for a in ("py", "vx", "vy", "cu", "cv")):
            raise ValueError("moving obstacle trajectories must all have shape (nt, n)")
        for name in ("t0", "dt", "speed_sigma", "time_scale", "current_scale", "current_uncertainty", "confidence"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if not (self.dt > 0 and self.time_scale > 0):
            raise ValueError("moving obstacle dt and time_scale must be > 0 s")
        if np.any(self.radius < 0):
            raise ValueError("obstacle radius must be >= 0 m")
        confidence_factor(self.confidence)

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def simulate(
        cls,
        rng: np.random.Generator,
        start: ArrayLike,
        radius: ArrayLike,
        *,
        land: LandMask | None = None,
        current: CurrentField | None = None,
        horizon: float = 14400.0,
        dt: float = 30.0,
        t0: float = 0.0,
        speed_sigma: float = 0.3,
        time_scale: float = 600.0,
        current_scale: float | None = None,
        current_uncertainty: float = 0.3,
        confidence: float = 0.98,
    ) -> MovingObstacles:
        """Integrate obstacles from ``start`` ``(n, 2)`` [m] over ``[t0, t0 + horizon]``.

        ``current_scale`` [m/s] is the current magnitude the vehicle assumes
        for the drift uncertainty; ``None`` samples ``current`` on a coarse
        grid over the area and horizon and takes the maximum.
        """
        p = np.array(start, dtype=float).reshape(-1, 2)
        n = p.shape[0]
        if land is not None and n and not np.all(land.is_water(p[:, 0], p[:, 1])):
            raise ValueError("moving obstacles must start in water")
        nt = max(1, math.ceil(horizon / dt - 1e-9) + 1)
        a = math.exp(-dt / time_scale)
        b = speed_sigma * math.sqrt(1.0 - a * a)
        v = rng.normal(0.0, speed_sigma, (n, 2))  # stationary OU start
        pos = np.empty((nt, n, 2))
        vel = np.empty((nt, n, 2))
        cur = np.zeros((nt, n, 2))

        def flow(t: float, q: FloatArray) -> FloatArray:
            if current is None:
                return np.zeros_like(q)
            return np.stack(current.velocity(t, q[:, 0], q[:, 1]), axis=-1)

        for k in range(nt):
            t = t0 + k * dt
            pos[k], vel[k] = p, v
            c0 = flow(t, p)
            cur[k] = c0
            if k == nt - 1:
                break
            v_new = a * v + b * rng.normal(size=(n, 2))
            mid = p + 0.5 * dt * (v + c0)
            c_mid = flow(t + 0.5 * dt, mid)
            p_new = p + dt * (0.5 * (v + v_new) + c_mid)
            if land is not None:
                ok = land.is_water(p_new[:, 0], p_new[:, 1]) & land.is_water(
                    0.5 * (p[:, 0] + p_new[:, 0]), 0.5 * (p[:, 1] + p_new[:, 1])
                )
                p_new = np.where(ok[:, None], p_new, p)
                v_new = np.where(ok[:, None], v_new, -v_new)
            p, v = p_new, v_new
        if current_scale is None:
            current_scale = _current_scale(current, land, pos, t0, horizon)
        return cls(
            t0, dt, pos[..., 0], pos[..., 1], vel[..., 0], vel[..., 1], cur[..., 0], cur[..., 1],
            np.broadcast_to(np.asarray(radius, dtype=float), (n,)),
            speed_sigma, time_scale, current_scale, current_uncertainty, confidence,
        )

    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        land: LandMask,
        count: int,
        *,
        radius: tuple[float, float] = (50.0, 150.0),
        current: CurrentField | None = None,
        horizon: float = 14400.0,
        dt: float = 30.0,
        speed_sigma: float = 0.3,
        time_scale: float = 600.0,
        current_uncertainty: float = 0.3,
        confidence: float = 0.98,
    ) -> MovingObstacles:
        """``count`` obstacles starting uniformly in water, radius [m] uniform in ``radius``.

        See :meth:`simulate` for the motion parameters; defaults: own speed
        std 0.3 m/s per axis with a 600 s time constant, 30 s grid.
        """
        start = water_points(rng, land, count)
        rad = rng.uniform(*radius, count)
        return cls.simulate(
            rng, start, rad, land=land, current=current, horizon=horizon, dt=dt,
            speed_sigma=speed_sigma, time_scale=time_scale,
            current_uncertainty=current_uncertainty, confidence=confidence,
        )

    # -- queries ------------------------------------------------------------------------------
    @property
    def count(self) -> int:
        return int(self.radius.size)

    @property
    def horizon(self) -> float:
        """Length [s] of the precomputed trajectories."""
        return (self.px.shape[0] - 1) * self.dt

    def _interp(self, t: ArrayLike, *arrays: FloatArray) -> list[FloatArray]:
        ta = np.asarray(t, dtype=float)
        nt = self.px.shape[0]
        s = np.clip((ta - self.t0) / self.dt, 0.0, nt - 1)
        k = np.minimum(np.floor(s).astype(np.intp), max(nt - 2, 0))
        f = (s - k)[..., None]
        k1 = np.minimum(k + 1, nt - 1)
        return [arr[k] * (1.0 - f) + arr[k1] * f for arr in arrays]

    def positions(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """True centres [m] at times ``t`` [s], each of shape ``np.shape(t) + (n,)``."""
        cx, cy = self._interp(t, self.px, self.py)
        return cx, cy

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        cx, cy = self.positions(t)
        return cx, cy, np.broadcast_to(self.radius, cx.shape)

    def predicted(self, t_now: float) -> PredictedObstacles:
        """Extrapolation from an observation at ``t_now`` [s] with growing 98 % circles."""
        x0, y0, vx, vy, cu, cv = self._interp(float(t_now), self.px, self.py, self.vx, self.vy, self.cu, self.cv)
        return PredictedObstacles(
            float(t_now), x0, y0, vx, vy, cu, cv, self.radius, self.speed_sigma, self.time_scale,
            self.current_uncertainty * self.current_scale, self.confidence,
        )

    # -- serialisation ------------------------------------------------------------------------
    _KEYS = (
        "t0", "dt", "px", "py", "vx", "vy", "cu", "cv", "radius", "speed_sigma", "time_scale",
        "current_scale", "current_uncertainty", "confidence",
    )

    def to_dict(self) -> dict[str, Any]:
        return _dump(self, "moving", self._KEYS)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> MovingObstacles:
        """Inverse of :meth:`to_dict`."""
        return _load(cls, data, cls._KEYS)


def _current_scale(
    current: CurrentField | None, land: LandMask | None, pos: FloatArray, t0: float, horizon: float
) -> float:
    """Max current speed [m/s] on a coarse grid over the area (or the tracks) and horizon."""
    if current is None:
        return 0.0
    if land is not None:
        xmin, ymin, xmax, ymax = land.bounds
    else:
        xmin, ymin = pos[..., 0].min(), pos[..., 1].min()
        xmax, ymax = pos[..., 0].max(), pos[..., 1].max()
    gx, gy = np.meshgrid(np.linspace(xmin, xmax, 41), np.linspace(ymin, ymax, 41))
    ts = np.linspace(t0, t0 + horizon, 9)[:, None, None]
    return float(np.max(current.speed(ts, gx[None], gy[None])))


@dataclass(frozen=True, eq=False)
class PredictedObstacles(ObstacleField):
    """Moving obstacles as predicted from one observation at ``t_now`` [s].

    For ``t >= t_now`` (``dt = t - t_now``; earlier times use ``dt = 0``)::

        centre = p0 + v_own * tau * (1 - exp(-dt / tau)) + c0 * dt
        radius = body + z * sigma_ou(dt) + growth * dt

    ``p0`` [m], ``v_own`` and ``c0`` (own velocity and current drift, m/s)
    are the observed state (arrays ``(n,)``); ``sigma_ou`` is the per-axis
    std of an OU velocity's displacement error, ``z`` the 2-D Gaussian factor
    for ``confidence`` (2.80 for 98 %), ``growth`` [m/s] the drift
    uncertainty rate.
    """

    t_now: float
    x0: FloatArray
    y0: FloatArray
    vx: FloatArray
    vy: FloatArray
    cu: FloatArray
    cv: FloatArray
    radius: FloatArray
    speed_sigma: float
    time_scale: float
    growth: float
    confidence: float = 0.98

    _KEYS = (
        "t_now", "x0", "y0", "vx", "vy", "cu", "cv", "radius", "speed_sigma", "time_scale", "growth",
        "confidence",
    )

    def __post_init__(self) -> None:
        for name in ("x0", "y0", "vx", "vy", "cu", "cv", "radius"):
            object.__setattr__(self, name, _frozen(getattr(self, name), 1))
        for name in ("t_now", "speed_sigma", "time_scale", "growth", "confidence"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def count(self) -> int:
        return int(self.radius.size)

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        d = np.maximum(np.asarray(t, dtype=float) - self.t_now, 0.0)[..., None]
        own = self.time_scale * -np.expm1(-d / self.time_scale)
        cx = self.x0 + self.vx * own + self.cu * d
        cy = self.y0 + self.vy * own + self.cv * d
        sig = np.sqrt(_ou_position_variance(d, self.speed_sigma, self.time_scale))
        r = self.radius + confidence_factor(self.confidence) * sig + self.growth * d
        return cx, cy, r

    def predicted(self, t_now: float) -> ObstacleField:
        return self

    def to_dict(self) -> dict[str, Any]:
        return _dump(self, "predicted", self._KEYS)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PredictedObstacles:
        """Inverse of :meth:`to_dict`."""
        return _load(cls, data, cls._KEYS)


# --------------------------------------------------------------------------------------------
# union and (de)serialisation
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ObstacleUnion(ObstacleField):
    """All obstacles of several fields (circles concatenated in field order)."""

    fields: Sequence[ObstacleField]

    def __post_init__(self) -> None:
        object.__setattr__(self, "fields", tuple(self.fields))

    @property
    def count(self) -> int:
        return sum(f.count for f in self.fields)

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        parts = [f.circles(t) for f in self.fields if f.count]
        if not parts:
            shape = (*np.shape(t), 0)
            return np.zeros(shape), np.zeros(shape), np.zeros(shape)
        return tuple(np.concatenate([p[i] for p in parts], axis=-1) for i in range(3))  # type: ignore[return-value]

    def predicted(self, t_now: float) -> ObstacleUnion:
        return ObstacleUnion(tuple(f.predicted(t_now) for f in self.fields))

    def to_dict(self) -> dict[str, Any]:
        return {"type": "union", "fields": [f.to_dict() for f in self.fields]}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ObstacleUnion:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(tuple(obstacles_from_dict(d) for d in data["fields"]))
        except (KeyError, TypeError) as exc:
            raise DataFormatError(f"ObstacleUnion: bad or missing key ({exc}); expected 'fields'") from exc


_TYPES: dict[str, Any] = {
    "static": StaticCircles,
    "uncertain_static": UncertainStaticObstacles,
    "moving": MovingObstacles,
    "predicted": PredictedObstacles,
    "union": ObstacleUnion,
}


def obstacles_from_dict(data: dict[str, Any]) -> ObstacleField:
    """Rebuild any obstacle field from its ``to_dict()`` (dispatch on ``"type"``)."""
    kind = data.get("type") if isinstance(data, dict) else None
    if kind not in _TYPES:
        raise DataFormatError(f"obstacles: unknown type {kind!r}; expected one of {sorted(_TYPES)}")
    return _TYPES[kind].from_dict(data)

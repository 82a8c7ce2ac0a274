"""Obstacles as circles that may move and change radius in time (paper eq. 6).

An :class:`ObstacleField` answers, for any time ``t`` [s], the list of
collision circles ``(x, y, r)`` [m] (centre and the radius including its
uncertainty).  Queries are vectorised over many path points with their own
times, because a path crosses a moving obstacle at the time the vehicle is
there.  :func:`swept_clearance` is the continuous version for straight
segments flown between two times (no contact can hide between samples).
"""

from __future__ import annotations

import abc
import itertools
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.errors import DataFormatError, ScenarioError

if TYPE_CHECKING:
    from uuvplan.env.currents import CurrentField
    from uuvplan.env.landmask import LandMask

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Most time steps one moving-obstacle simulation may take (bounds memory and time;
#: the default mission needs 721).
MAX_TIME_STEPS = 50_000
#: Most obstacle-knot values (steps x obstacles) one simulation may store.
MAX_TRACK_VALUES = 2_000_000
#: Knot spacing [s] of the generic swept test for fields without their own knots.
_GENERIC_SWEEP_STEP = 5.0
#: Largest number of (piece, obstacle) pairs evaluated at once by the swept test.
_SWEEP_BLOCK = 250_000


#: Knots a lazily extended forecast computes ahead of the latest query.
FORECAST_CHUNK = 8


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

    # -- swept (continuous) test hooks, used by :func:`swept_clearance` ------------------------
    def _sweep_knots(self, ta: FloatArray, tb: FloatArray) -> tuple[IntArray, FloatArray]:
        """Times strictly inside each ``(ta_i, tb_i)`` where the field's circles may bend.

        Returns ``(segment index, time)`` of every such knot.  Between two
        consecutive knots :meth:`_sweep_pieces` describes the circles by a
        linear motion (plus a slack).  Default: a uniform grid of
        ``_GENERIC_SWEEP_STEP`` seconds.
        """
        return _grid_knots(ta, tb, 0.0, _GENERIC_SWEEP_STEP)

    def _sweep_pieces(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, ...]:
        """Linear stand-in of the circles over each piece ``[t1_j, t2_j]``.

        Returns ``cx1, cy1, r1, cx2, cy2, r2, slack`` (each ``(P, n)`` or
        broadcastable): circles at both ends of the piece, moving linearly in
        between, and ``slack`` [m] by which the true clearance may fall below
        that of the linear stand-in.  Default (a field of unknown form): the
        circles at the piece ends and a Lipschitz slack ``h/2 * L`` with ``L``
        1.5 times the rate of change seen over the piece -- a heuristic bound
        that holds for fields that move smoothly on the 5 s grid; every field
        of this module overrides it with an exact or a proven bound.
        """
        cx1, cy1, r1 = self.circles(t1)
        cx2, cy2, r2 = self.circles(t2)
        slack = 0.75 * (np.hypot(cx2 - cx1, cy2 - cy1) + np.abs(r2 - r1))
        return cx1, cy1, r1, cx2, cy2, r2, slack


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

    def _sweep_knots(self, ta: FloatArray, tb: FloatArray) -> tuple[IntArray, FloatArray]:
        return _no_knots()

    def _sweep_pieces(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, ...]:
        cx, cy, r = self.circles(t1)
        return cx, cy, r, cx, cy, r, np.zeros(1)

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


def _no_knots() -> tuple[IntArray, FloatArray]:
    return np.zeros(0, dtype=np.intp), np.zeros(0)


def _grid_knots(
    ta: FloatArray, tb: FloatArray, origin: float, step: float, k_min: int | None = None, k_max: int | None = None
) -> tuple[IntArray, FloatArray]:
    """``(segment index, time)`` of the grid times ``origin + k step`` strictly inside
    each ``(ta_i, tb_i)``, with ``k`` limited to ``[k_min, k_max]`` when given."""
    lo = np.floor((ta - origin) / step) + 1.0
    hi = np.ceil((tb - origin) / step) - 1.0
    if k_min is not None:
        lo = np.maximum(lo, k_min)
    if k_max is not None:
        hi = np.minimum(hi, k_max)
    counts = np.maximum(hi - lo + 1.0, 0.0)
    total = float(counts.sum())
    if total > 5e7:
        raise ValueError(
            f"swept_clearance: the segments span {total:.3g} knots of a {step:g} s grid; split them"
        )
    n = counts.astype(np.intp)
    seg = np.repeat(np.arange(ta.size, dtype=np.intp), n)
    first = np.repeat(np.cumsum(n) - n, n)
    k = lo.astype(np.int64)[seg] + (np.arange(seg.size) - first)
    return seg, np.asarray(origin + k * step, dtype=float)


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

    @property
    def _curvature(self) -> FloatArray:
        """Bound [m/s^2] of ``|r''(t)|`` per zone: ``sigma sqrt(2/K) sum_k omega_k^2``."""
        k = self.omega.shape[1]
        if k == 0:
            return np.zeros(self.count)
        return self.sigma * math.sqrt(2.0 / k) * (self.omega**2).sum(axis=1)

    def _sweep_step(self) -> float:
        # Knot spacing that keeps the interpolation slack M h^2 / 8 under 5 cm.
        m = float(self._curvature.max()) if self.count else 0.0
        return 600.0 if m <= 0 else min(600.0, max(0.5, math.sqrt(8.0 * 0.05 / m)))

    def _sweep_knots(self, ta: FloatArray, tb: FloatArray) -> tuple[IntArray, FloatArray]:
        return _grid_knots(ta, tb, 0.0, self._sweep_step())

    def _sweep_pieces(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, ...]:
        # Fixed centres; the radius is a smooth function clipped at 0 (1-Lipschitz and
        # convex), so it exceeds its chord by at most M h^2 / 8 on a piece of length h.
        _, _, r1 = self.circles(t1)
        cx, cy, r2 = self.circles(t2)
        slack = self._curvature * ((t2 - t1) ** 2 / 8.0)[:, None]
        return cx, cy, r1, cx, cy, r2, slack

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
    say about later times -- the paper's growing 98 % confidence circles,
    widened by the drift uncertainty proportional to the current magnitude
    (the paper's ``U_R^C``, ``current_uncertainty * current_scale`` [m/s]).
    With the ``land`` and ``current`` the truth was simulated in (set by
    :meth:`simulate`) the prediction is a :class:`PredictedTracks`: the
    mean of the same motion model stepped on the same grid through the
    same current and stopped at the coast by the same rule, with the
    linearised covariance of the model; without them (e.g. rebuilt by
    :meth:`from_dict` alone) it is the closed-form
    :class:`PredictedObstacles` (exact in open water without current).

    Array fields: ``px, py`` positions [m], ``vx, vy`` own velocities [m/s]
    and ``cu, cv`` current at the obstacle [m/s], all shape ``(nt, n)``;
    ``radius`` shape ``(n,)`` [m].  ``land`` and ``current`` are not
    serialised by :meth:`to_dict`.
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
    land: LandMask | None = field(default=None, repr=False)
    current: CurrentField | None = field(default=None, repr=False)
    _predictions: dict[float, Any] = field(init=False, repr=False, compare=False)
    _lock: threading.Lock = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # A few recent predictions: the mission asks for the same t_now repeatedly.
        object.__setattr__(self, "_predictions", {})
        object.__setattr__(self, "_lock", threading.Lock())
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

        Raises
        ------
        ScenarioError
            (also a ``ValueError``) when ``dt`` is not a positive finite step
            or the track would need more than :data:`MAX_TIME_STEPS` steps
            or :data:`MAX_TRACK_VALUES` stored values; the message names
            ``obstacles.moving_dt``, the scenario key of ``dt``.
        """
        p = np.array(start, dtype=float).reshape(-1, 2)
        n = p.shape[0]
        if land is not None and n and not np.all(land.is_water(p[:, 0], p[:, 1])):
            raise ValueError("moving obstacles must start in water")
        nt = _track_steps(horizon, dt, n)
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
            speed_sigma, time_scale, current_scale, current_uncertainty, confidence, land, current,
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

    @property
    def t_end(self) -> float:
        """Last time [s] of the precomputed trajectories (held afterwards)."""
        return self.t0 + self.horizon

    def predicted(self, t_now: float) -> PredictedTracks | PredictedObstacles:
        """Prediction from an observation at ``t_now`` [s] with growing ``confidence`` circles.

        A :class:`PredictedTracks` when the field knows its ``land`` or
        ``current`` (see the class notes), else a :class:`PredictedObstacles`.
        The observed state is the true position and own velocity at
        ``t_now`` and, for the closed form, the current at the obstacle.
        """
        t_now = float(t_now)
        with self._lock:
            hit = self._predictions.get(t_now)
        if hit is not None:
            return hit
        x0, y0, vx, vy, cu, cv = self._interp(t_now, self.px, self.py, self.vx, self.vy, self.cu, self.cv)
        growth = self.current_uncertainty * self.current_scale
        pred: PredictedTracks | PredictedObstacles
        if self.land is None and self.current is None:
            pred = PredictedObstacles(
                t_now, x0, y0, vx, vy, cu, cv, self.radius, self.speed_sigma, self.time_scale,
                growth, self.confidence,
            )
        else:
            pred = PredictedTracks.forecast(
                t_now, x0, y0, vx, vy, self.radius, grid_t0=self.t0, dt=self.dt, t_end=self.t_end,
                speed_sigma=self.speed_sigma, time_scale=self.time_scale, growth=growth,
                confidence=self.confidence, land=self.land, current=self.current,
                ground=self._ground_velocity(t_now),
            )
        with self._lock:
            if len(self._predictions) >= 16:
                self._predictions.pop(next(iter(self._predictions)))
            self._predictions[t_now] = pred
        return pred

    def _ground_velocity(self, t: float) -> FloatArray:
        """Ground velocity [m/s] ``(n, 2)`` of the true track at ``t`` (0 where it is held)."""
        nt = self.px.shape[0]
        if nt < 2 or not (self.t0 <= t < self.t_end):
            return np.zeros((self.count, 2))
        k = min(int((t - self.t0) // self.dt), nt - 2)
        return np.column_stack([self.px[k + 1] - self.px[k], self.py[k + 1] - self.py[k]]) / self.dt

    def _sweep_knots(self, ta: FloatArray, tb: FloatArray) -> tuple[IntArray, FloatArray]:
        return _grid_knots(ta, tb, self.t0, self.dt, 0, self.px.shape[0] - 1)

    def _sweep_pieces(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, ...]:
        # Exact: the centres are linear between the track's knots, the radius is fixed.
        cx1, cy1, r = self.circles(t1)
        cx2, cy2, _ = self.circles(t2)
        return cx1, cy1, r, cx2, cy2, r, np.zeros(1)

    # -- serialisation ------------------------------------------------------------------------
    _KEYS = (
        "t0", "dt", "px", "py", "vx", "vy", "cu", "cv", "radius", "speed_sigma", "time_scale",
        "current_scale", "current_uncertainty", "confidence",
    )

    def to_dict(self) -> dict[str, Any]:
        return _dump(self, "moving", self._KEYS)

    @classmethod
    def from_dict(
        cls, data: dict[str, Any], land: LandMask | None = None, current: CurrentField | None = None
    ) -> MovingObstacles:
        """Inverse of :meth:`to_dict`; ``land`` and ``current`` (not serialised) may be re-attached."""
        return _load(cls, data, cls._KEYS, land=land, current=current)


class TrackSizeError(ScenarioError, ValueError):
    """A moving-obstacle track too long for its time step (names ``obstacles.moving_dt``)."""


def _track_steps(horizon: float, dt: float, n: int) -> int:
    """Number of knots ``nt`` of a track over ``horizon`` [s] at step ``dt`` [s] (checked)."""
    if not (math.isfinite(dt) and dt > 0):
        raise TrackSizeError(f"obstacles.moving_dt: must be a finite time step > 0 s, got {dt!r}")
    if not (math.isfinite(horizon) and horizon >= 0):
        raise TrackSizeError(
            f"obstacles.moving_dt: the obstacle horizon must be finite and >= 0 s, got {horizon!r}"
            " (it follows mission.time_budget)"
        )
    steps = math.ceil(horizon / dt - 1e-9)
    values = (steps + 1) * max(n, 1)
    if steps > MAX_TIME_STEPS or values > MAX_TRACK_VALUES:
        need = max(horizon / MAX_TIME_STEPS, horizon * max(n, 1) / MAX_TRACK_VALUES)
        raise TrackSizeError(
            f"obstacles.moving_dt: {dt:g} s over a {horizon:g} s horizon is {steps:.3g} steps for {n} "
            f"obstacle(s) (at most {MAX_TIME_STEPS} steps and {MAX_TRACK_VALUES} values); use "
            f"obstacles.moving_dt >= {need:.3g} s, fewer moving obstacles or a shorter mission.time_budget"
        )
    return max(1, steps + 1)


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

    def _sweep_knots(self, ta: FloatArray, tb: FloatArray) -> tuple[IntArray, FloatArray]:
        return _grid_knots(ta, tb, self.t_now, min(10.0, 0.05 * self.time_scale))

    def _sweep_pieces(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, ...]:
        # Chords of centre and radius plus what the curves can exceed them by on a piece of
        # length h (|f - chord| <= h^2/8 max|f''|).  Centre: only the own-velocity term bends,
        # |d2/dt2 v tau (1 - e^(-d/tau))| <= |v| / tau.  Radius: z sigma_ou(d) + growth d
        # exceeds its chord only where it is concave; sigma_ou = s_v tau sqrt(F(d/tau)),
        # F(s) = 2s - 3 + 4e^-s - e^-2s, and max(-(sqrt F)'') = 0.1078 (at s = 2.02).
        cx1, cy1, r1 = self.circles(t1)
        cx2, cy2, r2 = self.circles(t2)
        bend = np.hypot(self.vx, self.vy) / self.time_scale
        bend = bend + confidence_factor(self.confidence) * self.speed_sigma / self.time_scale * 0.108
        slack = bend * ((t2 - t1) ** 2 / 8.0)[:, None]
        return cx1, cy1, r1, cx2, cy2, r2, slack

    def to_dict(self) -> dict[str, Any]:
        return _dump(self, "predicted", self._KEYS)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PredictedObstacles:
        """Inverse of :meth:`to_dict`."""
        return _load(cls, data, cls._KEYS)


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


def _first_knot(t_now: float, grid_t0: float, dt: float) -> int:
    """Index of the first grid knot ``grid_t0 + k dt`` after ``t_now`` (one within 1 ms is merged)."""
    return math.floor((t_now - grid_t0) / dt + 1e-3 / dt) + 1


def _major_std(cov: FloatArray) -> FloatArray:
    """Std [m] along the major axis of the position block of covariances ``(n, 4, 4)``."""
    sxx, syy, sxy = cov[:, 0, 0], cov[:, 1, 1], cov[:, 0, 1]
    lam = 0.5 * (sxx + syy) + np.sqrt(0.25 * (sxx - syy) ** 2 + sxy**2)
    return np.sqrt(np.maximum(lam, 0.0))


@dataclass(frozen=True, eq=False)
class PredictedTracks(ObstacleField):
    """Moving obstacles predicted from one observation at ``t_now`` [s] along forecast tracks.

    The prediction of :meth:`MovingObstacles.predicted` for an obstacle field
    that knows its land and current.  Knots at ``t_now`` and at the truth's
    grid times ``grid_t0 + k dt`` after it, up to ``t_end`` (after which
    the truth is held, and so is the prediction); in between, everything is
    linearly interpolated, like the truth.  At knot ``j``::

        centre = m_j                        (mean track, see _Forecaster)
        radius = body + z * s_j + growth * (t_j - t_now)

    ``s_j`` [m] is the major-axis std of the linearised position covariance,
    ``z = sqrt(-2 ln(1 - confidence))`` the radius of the 2-D Gaussian's
    ``confidence`` circle in units of that std (2.80 for 98 %; a circle of
    ``z`` times the major-axis std holds at least ``confidence`` of an
    anisotropic Gaussian too), and ``growth`` [m/s] the paper's drift
    uncertainty (``current_uncertainty * current_scale``).  Because the
    centre and radius of both truth and prediction are linear between the
    same knots, a truth inside the circle at two consecutive knots is inside
    it all the way between them.

    Built by :meth:`forecast` with a forecaster that extends the tables
    lazily, as far as the queries reach; :meth:`to_dict` stores the full
    tables (``x, y, sigma`` of shape ``(m, n)`` [m]) and
    :meth:`from_dict` rebuilds the same circles without the forecaster.
    """

    t_now: float
    grid_t0: float
    dt: float
    t_end: float
    x: FloatArray
    y: FloatArray
    sigma: FloatArray
    radius: FloatArray
    growth: float
    confidence: float = 0.98
    forecaster: _Forecaster | None = field(default=None, repr=False)
    _lock: threading.Lock = field(init=False, repr=False, compare=False)

    _KEYS = ("t_now", "grid_t0", "dt", "t_end", "x", "y", "sigma", "radius", "growth", "confidence")

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _frozen(self.radius, 1))
        n = self.radius.size
        for name in ("x", "y", "sigma"):
            object.__setattr__(self, name, _frozen(np.reshape(getattr(self, name), (-1, n))))
        for name in ("t_now", "grid_t0", "dt", "t_end", "growth", "confidence"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ValueError("predicted tracks: dt must be > 0 s")
        if self.x.shape[0] < 1 or self.y.shape != self.x.shape or self.sigma.shape != self.x.shape:
            raise ValueError("predicted tracks: x, y and sigma must all have shape (m >= 1, n)")
        if self.x.shape[0] > self.n_knots:
            raise ValueError(f"predicted tracks: at most {self.n_knots} knots fit before t_end")
        if self.forecaster is None and self.x.shape[0] < self.n_knots:
            raise ValueError(f"predicted tracks: need all {self.n_knots} knots without a forecaster")
        confidence_factor(self.confidence)
        object.__setattr__(self, "_lock", threading.Lock())

    @classmethod
    def forecast(
        cls, t_now: float, x0: ArrayLike, y0: ArrayLike, vx: ArrayLike, vy: ArrayLike, radius: ArrayLike, *,
        grid_t0: float, dt: float, t_end: float, speed_sigma: float, time_scale: float, growth: float,
        confidence: float = 0.98, land: LandMask | None = None, current: CurrentField | None = None,
        ground: ArrayLike | None = None,
    ) -> PredictedTracks:
        """Prediction from the observed positions ``x0, y0`` [m] and own velocities ``vx, vy`` [m/s].

        ``ground`` ``(n, 2)`` [m/s] is the observed ground velocity: when
        ``t_now`` lies inside a piece of the truth's grid, the prediction
        follows it to the piece's end (the truth is linear on it).
        """
        p = np.column_stack([np.atleast_1d(np.asarray(x0, dtype=float)), np.atleast_1d(np.asarray(y0, dtype=float))])
        v = np.column_stack([np.atleast_1d(np.asarray(vx, dtype=float)), np.atleast_1d(np.asarray(vy, dtype=float))])
        t_next = grid_t0 + _first_knot(t_now, grid_t0, dt) * dt
        if ground is not None and not (t_now >= grid_t0 and t_next - t_now < dt - 1e-3):
            ground = None  # on a knot (or before the grid): the next step is the model's
        g = None if ground is None else np.asarray(ground, dtype=float).reshape(-1, 2)
        fc = _Forecaster(float(t_now), p, v, float(speed_sigma), float(time_scale), land, current, g)
        zero = np.zeros((1, p.shape[0]))
        return cls(t_now, grid_t0, dt, t_end, p[None, :, 0], p[None, :, 1], zero, np.asarray(radius, dtype=float),
                   growth, confidence, fc)

    @property
    def count(self) -> int:
        return int(self.radius.size)

    @property
    def _k1(self) -> int:
        """Index of the first grid knot strictly after ``t_now`` (a knot within 1 ms is merged)."""
        return _first_knot(self.t_now, self.grid_t0, self.dt)

    @property
    def n_knots(self) -> int:
        """Number of knots from ``t_now`` to ``t_end``."""
        if self.t_now >= self.t_end:
            return 1
        k_end = round((self.t_end - self.grid_t0) / self.dt)
        return 1 + max(0, k_end - self._k1 + 1)

    def knot_times(self, j: ArrayLike) -> FloatArray:
        """Times [s] of knots ``j`` (0 is ``t_now``)."""
        ja = np.asarray(j)
        grid = self.grid_t0 + (self._k1 + ja - 1) * self.dt
        return np.where(ja <= 0, self.t_now, np.minimum(grid, max(self.t_end, self.t_now)))

    def _ensure(self, m: int) -> None:
        """Extend the tables to at least ``m`` knots (capped at :attr:`n_knots`)."""
        m = min(m, self.n_knots)
        if self.x.shape[0] >= m:
            return
        with self._lock:
            have = self.x.shape[0]
            if have >= m or self.forecaster is None:
                return
            # Extend in small chunks: queries creep forward, and a forecast is often dropped
            # after a few queries (a new snapshot predicts afresh), so steps made far ahead
            # are mostly wasted.  The steps do not depend on the chunking.
            m = max(m, min(self.n_knots, have + FORECAST_CHUNK))
            fc = self.forecaster
            rows = []
            times = self.knot_times(np.arange(have - 1, m))
            for t_prev, t_next in itertools.pairwise(times):
                pos, sig = fc.step(float(t_next - t_prev))
                rows.append((pos[:, 0], pos[:, 1], sig))
            new = [np.vstack([getattr(self, k), np.array([r[i] for r in rows])]) for i, k in enumerate("xy")]
            sig = np.vstack([self.sigma, np.array([r[2] for r in rows])])
            for name, arr in (("x", new[0]), ("y", new[1]), ("sigma", sig)):
                arr.setflags(write=False)
                object.__setattr__(self, name, arr)

    def _locate(self, t: FloatArray) -> tuple[IntArray, FloatArray, FloatArray]:
        """Knot index ``j`` and weight ``f`` with ``t`` between knots ``j`` and ``j + 1``; clipped ``t``."""
        tc = np.clip(t, self.t_now, max(self.t_end, self.t_now))
        m = self.n_knots
        if m == 1:
            return np.zeros(t.shape, dtype=np.intp), np.zeros(t.shape), tc
        t1 = float(self.knot_times(1))
        j = np.where(tc < t1, 0, np.floor((tc - t1) / self.dt).astype(np.intp) + 1)
        j = np.clip(j, 0, m - 2)
        lo = self.knot_times(j)
        hi = self.knot_times(j + 1)
        width = np.where(hi > lo, hi - lo, 1.0)
        f = np.clip((tc - lo) / width, 0.0, 1.0)
        return j, f, tc

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        ta = np.asarray(t, dtype=float)
        j, f, tc = self._locate(ta)
        if j.size:
            self._ensure(int(j.max()) + 2)
        j1 = np.minimum(j + 1, self.x.shape[0] - 1)
        f = f[..., None]

        def lerp(arr: FloatArray) -> FloatArray:
            return arr[j] * (1.0 - f) + arr[j1] * f

        z = confidence_factor(self.confidence)
        r = self.radius + z * lerp(self.sigma) + self.growth * (tc - self.t_now)[..., None]
        return lerp(self.x), lerp(self.y), r

    def predicted(self, t_now: float) -> ObstacleField:
        return self

    def _sweep_knots(self, ta: FloatArray, tb: FloatArray) -> tuple[IntArray, FloatArray]:
        # t_now is a kink too (the circles are held before it).
        inside = np.flatnonzero((ta < self.t_now) & (self.t_now < tb))
        seg0, t0 = inside, np.full(inside.size, self.t_now)
        if self.n_knots == 1:
            return seg0, t0
        seg, tk = _grid_knots(ta, tb, self.grid_t0, self.dt, self._k1, self._k1 + self.n_knots - 2)
        return np.concatenate([seg0, seg]), np.concatenate([t0, tk])

    def _sweep_pieces(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, ...]:
        # Exact: centres and radii are linear between the knots.
        cx1, cy1, r1 = self.circles(t1)
        cx2, cy2, r2 = self.circles(t2)
        return cx1, cy1, r1, cx2, cy2, r2, np.zeros(1)

    def to_dict(self) -> dict[str, Any]:
        self._ensure(self.n_knots)
        return _dump(self, "predicted_tracks", self._KEYS)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PredictedTracks:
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
    "predicted_tracks": PredictedTracks,
    "union": ObstacleUnion,
}


def obstacles_from_dict(data: dict[str, Any]) -> ObstacleField:
    """Rebuild any obstacle field from its ``to_dict()`` (dispatch on ``"type"``)."""
    kind = data.get("type") if isinstance(data, dict) else None
    if kind not in _TYPES:
        raise DataFormatError(f"obstacles: unknown type {kind!r}; expected one of {sorted(_TYPES)}")
    return _TYPES[kind].from_dict(data)


# --------------------------------------------------------------------------------------------
# swept (continuous) clearance of straight segments
# --------------------------------------------------------------------------------------------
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

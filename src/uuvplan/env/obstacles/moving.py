"""Moving obstacles: own random motion plus drift with the current (paper eq. 6, second part)."""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from uuvplan.env.obstacles._common import (
    FloatArray,
    IntArray,
    _dump,
    _frozen,
    _grid_knots,
    _load,
    confidence_factor,
    land_raster,
    vortex_rows,
    water_points,
)
from uuvplan.env.obstacles.base import ObstacleField
from uuvplan.env.obstacles.predicted import PredictedObstacles
from uuvplan.env.obstacles.tracks import PredictedTracks
from uuvplan.errors import ScenarioError

if TYPE_CHECKING:
    from uuvplan.env.currents import CurrentField
    from uuvplan.env.landmask import LandMask

#: Most time steps one moving-obstacle simulation may take (bounds memory and time;
#: the default mission needs 721).
MAX_TIME_STEPS = 50_000
#: Most obstacle-knot values (steps x obstacles) one simulation may store.
MAX_TRACK_VALUES = 2_000_000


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

        if _compiled_drift(current, nt, n, rng, p, v, a, b, dt, t0, land, pos, vel, cur):
            return cls._from_tracks(t0, dt, pos, vel, cur, radius, n, speed_sigma, time_scale, current_scale,
                                    current_uncertainty, confidence, land, current, horizon)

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
        return cls._from_tracks(t0, dt, pos, vel, cur, radius, n, speed_sigma, time_scale, current_scale,
                                current_uncertainty, confidence, land, current, horizon)

    @classmethod
    def _from_tracks(cls, t0: float, dt: float, pos: FloatArray, vel: FloatArray, cur: FloatArray, radius: ArrayLike,
                     n: int, speed_sigma: float, time_scale: float, current_scale: float | None,
                     current_uncertainty: float, confidence: float, land: LandMask | None,
                     current: CurrentField | None, horizon: float) -> MovingObstacles:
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


def _compiled_drift(current: CurrentField | None, nt: int, n: int, rng: np.random.Generator, p: FloatArray,
                    v: FloatArray, a: float, b: float, dt: float, t0: float, land: LandMask | None,
                    pos: FloatArray, vel: FloatArray, cur: FloatArray) -> bool:
    """Fill ``pos, vel, cur`` by the compiled loop (:func:`uuvplan.env._kernels.drift_steps`)
    when the current is a plain :class:`~uuvplan.env.currents.VortexField` (or none), with
    the same draws from ``rng`` and the same arithmetic as the Python loop of
    :meth:`MovingObstacles.simulate`; False (nothing drawn) for any other field."""
    from uuvplan.env.currents import VortexField

    if current is not None and type(current) is not VortexField:
        return False
    from uuvplan.env._kernels import drift_steps

    # One draw of all the kicks: the generator fills them in the order the loop draws them.
    kicks = rng.normal(size=(max(nt - 1, 0), n, 2))
    t_step = t0 + np.arange(nt) * dt
    at_step, at_mid = vortex_rows(current, t_step), vortex_rows(current, t_step[:-1] + 0.5 * dt)
    water, origin, cell = land_raster(land)
    drift_steps(np.ascontiguousarray(p), np.ascontiguousarray(v), kicks, float(a), float(b), float(dt), at_step,
                at_mid, water, land is not None, float(origin[0]), float(origin[1]), float(cell[0]),
                float(cell[1]), pos, vel, cur)
    return True

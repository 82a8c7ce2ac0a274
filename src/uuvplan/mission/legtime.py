"""The leg-time model of the base layer: estimates ``T_ij`` and what the mission learns.

The base layer plans with leg-time estimates (:func:`~uuvplan.mission.estimates.leg_time_matrix`),
which executed legs exceed (curved paths, detours, current effects the model
misses).  Two corrections are learned during a mission:

* the **leg-time factor**: a quantile (``leg_time_quantile``, default the upper
  quartile) of actual / estimated time over the legs flown so far, with two
  prior legs "as estimated" and clipped to ``[1, MAX_LEG_TIME_FACTOR]``;
* the **goal ratio**: when the battery gets short, the inner layer's predicted
  time of the way home over its corrected estimate, applied to every leg into
  the goal.

The decision functions here are pure (no mission state); :class:`LegTimeModel`
holds the learned values.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.mission.estimates import leg_time_matrix
from uuvplan.mission.flyable import FlyableGraphCache
from uuvplan.path.kinematics import VehicleLimits

FloatArray = NDArray[np.float64]

#: Upper bound of the learned leg-time correction.
MAX_LEG_TIME_FACTOR = 1.6
#: Legs "as estimated" assumed before any leg is flown (keeps one unlucky early leg from dominating).
PRIOR_LEGS = 2


def learned_factor(ratios: Sequence[float], quantile: float, learn: bool = True) -> float:
    """The leg-time factor from the actual / estimated ratios of the legs flown so far.

    Parameters
    ----------
    ratios : sequence of float
        Actual over uncorrected estimated leg time of every reached leg.
    quantile : float
        Quantile of the ratios, in ``[0, 1]``.
    learn : bool
        ``False``: no learning, the factor is 1.

    Returns
    -------
    float
        The factor, in ``[1, MAX_LEG_TIME_FACTOR]`` (1 before any leg).
    """
    if not learn or not ratios:
        return 1.0
    # The cap keeps a run of bad legs from freezing the vehicle into heading home.
    q = float(np.quantile([1.0] * PRIOR_LEGS + [float(r) for r in ratios], quantile))
    return float(np.clip(q, 1.0, MAX_LEG_TIME_FACTOR))


def home_check_due(remaining_time: float, estimate: float, home_check_factor: float) -> bool:
    """Whether the way home should be planned with the inner layer: the battery time left
    [s] is within ``home_check_factor`` times the estimated way home [s]."""
    return estimate > 0 and remaining_time <= home_check_factor * estimate


def goal_ratio_from(home_time: float, estimate: float) -> float | None:
    """The way-home correction: the inner layer's predicted time [s] over the estimate [s],
    clipped to ``[1, MAX_LEG_TIME_FACTOR]``; ``None`` when the prediction is not finite."""
    if not np.isfinite(home_time):
        return None
    return float(np.clip(home_time / estimate, 1.0, MAX_LEG_TIME_FACTOR))


def corrected(travel: FloatArray, factor: float, goal_index: int | None, goal_ratio: float) -> FloatArray:
    """``travel`` [s] times ``factor``, and legs into ``goal_index`` times ``goal_ratio`` (when > 1)."""
    out = travel * factor
    if goal_index is not None and goal_ratio > 1.0:
        out[:, goal_index] *= goal_ratio
    return out


class LegTimeModel:
    """Leg-time estimates of one mission, with the corrections learned so far.

    Parameters
    ----------
    method : str
        The estimate (``"distance"``, ``"land"``, ``"current"``, ``"flyable"``; see
        :mod:`uuvplan.mission.estimates`).
    speed : float
        Through-water speed [m/s].
    limits : VehicleLimits
        The vehicle's limits (for the ``current`` and ``flyable`` estimates).
    quantile : float
        Quantile of the learned factor.
    learn : bool
        Whether the factor is learned at all.
    """

    def __init__(self, method: str, speed: float, limits: VehicleLimits, quantile: float, learn: bool) -> None:
        self.method = method
        self.speed = speed
        self.limits = limits
        self.quantile = quantile
        self.learn = learn
        self.ratios: list[float] = []
        self.goal_ratio = 1.0
        self._factor: tuple[tuple[Any, ...], float] | None = None
        self._flow_cache = FlyableGraphCache()

    @property
    def factor(self) -> float:
        """The learned leg-time factor (see :func:`learned_factor`; kept until the ratios or
        the settings change: the mission asks for it hundreds of times, ``np.quantile``
        takes 0.3 ms)."""
        key = (self.quantile, self.learn, *self.ratios)
        if self._factor is None or self._factor[0] != key:
            self._factor = (key, learned_factor(self.ratios, self.quantile, self.learn))
        return self._factor[1]

    def record_leg(self, actual: float, expected: float, plan_factor: float) -> None:
        """Learn from a reached leg: ``actual`` [s] against its ``expected`` time [s], which
        carries the factor ``plan_factor`` of the plan it came from."""
        if expected > 0:
            self.ratios.append(actual / (expected / plan_factor))

    def matrix(
        self, positions: FloatArray, snap: Any, t: float, factor: float | None = None,
        goal_index: int | None = None, goal_ratio: float | None = None,
        closed_out: NDArray[np.bool_] | None = None,
    ) -> FloatArray:
        """Leg-time estimates [s] between ``positions`` in the world as known (``snap``) at ``t``.

        Times the learned correction (``factor``; default: the current
        :attr:`factor`); legs into ``goal_index`` also get the way-home
        correction (``goal_ratio``; default: the learned one).  ``closed_out`` (``(n, n)``
        bool), when given, is set to the pairs the current closes (the ``flyable`` model).
        """
        travel = leg_time_matrix(
            self.method, positions, self.speed, land=snap.land, current=snap.current, t=t, limits=self.limits,
            cache=self._flow_cache, closed_out=closed_out,
        )
        return corrected(travel, self.factor if factor is None else factor, goal_index,
                         self.goal_ratio if goal_ratio is None else goal_ratio)

    def leg_times(
        self, positions: FloatArray, snap: Any, t: float, legs: NDArray[np.integer[Any]],
        factor: float | None = None, goal_index: int | None = None, goal_ratio: float | None = None,
    ) -> FloatArray:
        """The entries ``[i, j]`` of :meth:`matrix` for the ``legs`` ``(k, 2)`` (position
        indices), ``(k,)`` [s], the same numbers; the ``flyable`` model searches only for them."""
        pick = np.asarray(legs, dtype=np.int64).reshape(-1, 2)
        travel = leg_time_matrix(
            self.method, positions, self.speed, land=snap.land, current=snap.current, t=t, limits=self.limits,
            cache=self._flow_cache, legs=pick,
        )
        out = travel * (self.factor if factor is None else factor)
        ratio = self.goal_ratio if goal_ratio is None else goal_ratio
        if goal_index is not None and ratio > 1.0:
            into = pick[:, 1] == goal_index
            out[into] *= ratio
        return out

"""The obstacle-field interface: time-dependent circles (paper eq. 6)."""

from __future__ import annotations

import abc
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.env.obstacles._common import FloatArray, IntArray, _grid_knots

#: Knot spacing [s] of the generic swept test for fields without their own knots.
_GENERIC_SWEEP_STEP = 5.0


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

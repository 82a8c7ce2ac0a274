"""Clamped B-spline paths from control points (paper eq. 13-14), vectorised over a population.

A leg's path is a clamped cubic B-spline whose first and last control points
are the start and the goal (eq. 13: ``theta^1 = S^i``, ``theta^m = S^j``).  The
``m`` interior control points are the decision variables.  They are coded in
the *leg frame*: ``a`` along the leg from the start, ``c`` across it (to the
left), each inside a box (eq. 13 bounds ``[L, U]``).  Depth is not a decision
variable.  The current is horizontal and depth-independent, so depth changes
cannot help.  A control point's depth is interpolated linearly between the
start and goal depths at its along-track fraction.  The kinematics still uses
the 3-D tangent.

Heading continuity: when the vehicle is already under way (a refinement, a
leg that starts where the last one arrived), a fixed *lead* control point
``start + L e`` along its track direction ``e`` follows the start.  A clamped
spline leaves its first control point towards the second, so the path starts
tangent to the segment being flown and turns from there; ``L`` sets how
gently (:func:`lead_length`).

The basis matrix ``B`` (n_samples, m + 2) is built once with
``scipy.interpolate.BSpline.design_matrix``.  The samples of a whole
population are then one matrix product:
``P = B_int @ C_int + B_0 start + B_end goal``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import BSpline

from ._kernels import spline_samples

FloatArray = NDArray[np.float64]


def clamped_basis(n_ctrl: int, n_samples: int | ArrayLike, degree: int = 3) -> FloatArray:
    """Dense basis matrix ``(n_u, n_ctrl)`` of a clamped uniform B-spline on ``u in [0, 1]``.

    ``n_samples`` is a sample count (uniform ``u``) or the parameter values themselves.
    """
    k = min(degree, n_ctrl - 1)
    n_inner = n_ctrl - k - 1
    inner = np.linspace(0.0, 1.0, n_inner + 2)[1:-1]
    knots = np.concatenate([np.zeros(k + 1), inner, np.ones(k + 1)])
    if np.ndim(n_samples) == 0:
        u = np.linspace(0.0, 1.0, int(n_samples))  # type: ignore[arg-type]
    else:
        u = np.asarray(n_samples, dtype=float)
    return BSpline.design_matrix(u, knots, k).toarray()


#: Growth of the dense start spacing beyond :data:`DENSE_FLAT_LEADS` lead lengths: the spacing
#: is ``dense + DENSE_GROWTH * (s - flat)`` at arc ``s``, until it reaches the uniform spacing.
#: 0: ``dense`` over the whole spans.  The default 0.05 marches a fifth fewer segments per DE
#: candidate with plans as good; default seeds 1-10 and the 100 Monte Carlo runs keep their
#: statistics (docs/performance.md, issue 26).
DENSE_GROWTH = 0.05
#: Lead lengths from the start over which the dense spacing stays ``dense`` (the turn away
#: from the entry direction), before it grows by :data:`DENSE_GROWTH`.
DENSE_FLAT_LEADS = 3.0


def sample_parameters(n_ctrl_total: int, n_samples: int, length: float, dense: float | None,
                      degree: int = 3, dense_spans: int = 1, growth: float = DENSE_GROWTH,
                      flat: float = 0.0) -> FloatArray:
    """Spline parameters ``u`` of the samples: ``n_samples`` uniform, plus, with ``dense`` [m], the
    first ``dense_spans`` knot spans sampled about every ``dense`` metres of an estimated arc
    ``length`` [m] over the first ``flat`` metres, the spacing growing by ``growth`` per metre
    of arc from there.

    Heading continuity puts the sharpest turn of a plan right after the start
    (the turn away from the entry direction); a turn-rate test on coarse samples
    would under-rate it, so the start gets samples as fine as the final path's.
    The turn's curvature is largest at the start and falls off within a few
    lead lengths (40-150 m), so beyond ``flat`` (:class:`LegSpline`: three
    lead lengths) the dense spacing grows with the distance (``growth``; 0:
    ``dense`` over the whole spans) until it meets the uniform spacing, and the
    rest of the path is sampled evenly at about the uniform spacing (with
    ``growth = 0.05``: on a 5 km leg about 80 dense samples instead of 250).
    """
    u = np.linspace(0.0, 1.0, n_samples)
    if dense is None:
        return u
    k = min(degree, n_ctrl_total - 1)
    n_spans = max(n_ctrl_total - k, 1)
    u_end = min(dense_spans / n_spans, 1.0)
    dense = max(dense, 1e-3)
    if growth > 0.0 and length > 0.0:
        coarse = length / max(n_samples - 1, 1)
        arc_end = u_end * length
        steps = [0.0]
        while True:
            h = dense + growth * max(steps[-1] - flat, 0.0)
            if steps[-1] >= arc_end or h >= coarse or len(steps) > 400:
                break
            steps.append(steps[-1] + h)
        # The graded start, then even samples about `coarse` apart to the end (the uniform grid
        # is not merged in: it would leave slivers between the two grids).
        s_last = steps[-1]
        m = max(int(np.ceil((length - s_last) / coarse - 1e-9)), 1)
        tail = s_last + (length - s_last) * np.arange(1, m + 1) / m
        out = np.concatenate([steps, tail]) / length
        out[-1] = 1.0
        return out
    else:
        n_dense = int(np.clip(np.ceil(u_end * length / dense), 2, 400))
        grid = np.linspace(0.0, u_end, n_dense + 1)
    merged = np.unique(np.concatenate([u, grid]))
    # Two grids meet at values one bit apart: a near-zero segment has no heading of its own.
    keep = np.concatenate([[True], np.diff(merged) > 1e-9])
    keep[-1] = True
    if not keep[-2] and merged.size > 1:
        keep[-2] = True
        keep[-1] = merged[-1] - merged[-2] > 1e-9
        merged[-2] = 1.0 if not keep[-1] else merged[-2]
    return merged[keep]


@dataclass(frozen=True, eq=False)
class LegSpline:
    """Decision-vector <-> path mapping for one leg.

    Parameters
    ----------
    start, goal : array (3,)
        Leg end points [m].
    n_ctrl : int
        Number of interior control points ``m`` (decision dimension ``2 m``).
    n_samples : int
        Path samples (including both ends).
    degree : int
        Spline degree (3: cubic).
    lead : array (3,) or None
        A fixed control point right after the start (module docs); None: none.
    dense_spacing : float or None
        With a lead point: sample the first knot span (two when the vehicle
        must turn more than 60 deg towards the goal: the turn then reaches
        into the second) about every this many metres
        (:func:`sample_parameters`); None: uniform samples only.
    """

    start: FloatArray
    goal: FloatArray
    n_ctrl: int
    n_samples: int
    degree: int = 3
    lead: FloatArray | None = None
    dense_spacing: float | None = None

    def __post_init__(self) -> None:
        s = np.asarray(self.start, dtype=float)
        g = np.asarray(self.goal, dtype=float)
        object.__setattr__(self, "start", s)
        object.__setattr__(self, "goal", g)
        d = g[:2] - s[:2]
        length = float(np.hypot(*d))
        e_a = d / length if length > 0 else np.array([1.0, 0.0])
        object.__setattr__(self, "_len", length)
        object.__setattr__(self, "_ea", e_a)
        object.__setattr__(self, "_ec", np.array([-e_a[1], e_a[0]]))
        n_fixed_front = 1 if self.lead is None else 2
        n_total = self.n_ctrl + 1 + n_fixed_front
        dense = self.dense_spacing if self.lead is not None else None
        spans = 1
        flat = 0.0
        if self.lead is not None:
            e = np.asarray(self.lead, dtype=float)[:2] - s[:2]
            cos_turn = float(np.dot(e, d)) / max(float(np.linalg.norm(e)) * length, 1e-12)
            spans = 2 if cos_turn < 0.5 else 1
            flat = DENSE_FLAT_LEADS * float(np.linalg.norm(e))
        u = sample_parameters(n_total, self.n_samples, 1.4 * length, dense, self.degree, spans, flat=flat)
        object.__setattr__(self, "u", u)
        basis = clamped_basis(n_total, u, self.degree)
        object.__setattr__(self, "basis", basis)
        fixed = np.outer(basis[:, 0], s) + np.outer(basis[:, -1], g)
        if self.lead is not None:
            lead = np.asarray(self.lead, dtype=float)
            object.__setattr__(self, "lead", lead)
            fixed = fixed + np.outer(basis[:, 1], lead)
        object.__setattr__(self, "_fixed", fixed)
        binner = np.ascontiguousarray(basis[:, n_fixed_front:-1])
        object.__setattr__(self, "_binner", binner)
        # The non-zero columns of each row (a cubic basis row has at most four), for the kernel.
        nz = binner != 0.0
        first = np.where(nz.any(axis=1), np.argmax(nz, axis=1), 0)
        last = np.where(nz.any(axis=1), binner.shape[1] - np.argmax(nz[:, ::-1], axis=1), 0)
        object.__setattr__(self, "_rows", (first.astype(np.intp), last.astype(np.intp)))
        object.__setattr__(self, "_fixed_c", np.ascontiguousarray(fixed, dtype=float))

    @property
    def dim(self) -> int:
        """Decision-vector length ``2 m``."""
        return 2 * self.n_ctrl

    @property
    def leg_length(self) -> float:
        """Horizontal start-goal distance [m]."""
        return self._len  # type: ignore[attr-defined]

    def control_points(self, x: ArrayLike) -> FloatArray:
        """Interior control points ``(..., m, 3)`` [m] from decision vectors ``(..., 2 m)``."""
        xa = np.asarray(x, dtype=float)
        a = xa[..., 0::2]
        c = xa[..., 1::2]
        ea, ec = self._ea, self._ec  # type: ignore[attr-defined]
        px = self.start[0] + a * ea[0] + c * ec[0]
        py = self.start[1] + a * ea[1] + c * ec[1]
        frac = np.clip(a / self.leg_length, 0.0, 1.0) if self.leg_length > 0 else np.zeros_like(a)
        pz = self.start[2] + frac * (self.goal[2] - self.start[2])
        return np.stack([px, py, pz], axis=-1)

    def all_control_points(self, x: ArrayLike) -> FloatArray:
        """Control points including start, lead (if any) and goal, ``(..., m + 2 [+ 1], 3)``."""
        inner = self.control_points(x)
        axes = inner.shape[:-2]
        front = [np.broadcast_to(self.start, (*axes, 1, 3))]
        if self.lead is not None:
            front.append(np.broadcast_to(self.lead, (*axes, 1, 3)))
        g = np.broadcast_to(self.goal, (*axes, 1, 3))
        return np.concatenate([*front, inner, g], axis=-2)

    def samples(self, x: ArrayLike) -> FloatArray:
        """Path samples ``(..., n_samples, 3)`` [m]: one compiled pass for the whole population
        (:func:`~uuvplan.path._kernels.spline_samples`)."""
        xa = np.asarray(x, dtype=float)
        if xa.shape[-1] != self.dim:
            raise ValueError(f"decision vectors must have {self.dim} entries, got {xa.shape[-1]}")
        lead = xa.shape[:-1]
        flat = np.ascontiguousarray(xa.reshape(-1, self.dim))
        out = np.empty((flat.shape[0], self._binner.shape[0], 3))  # type: ignore[attr-defined]
        first, last = self._rows  # type: ignore[attr-defined]
        spline_samples(flat, self.start, self._ea, self._ec, float(self.leg_length),  # type: ignore[attr-defined]
                       float(self.goal[2]), self._binner, first, last, self._fixed_c, out)  # type: ignore[attr-defined]
        return out.reshape((*lead, out.shape[1], 3))

    def encode(self, points: ArrayLike) -> FloatArray:
        """Leg-frame coordinates ``(..., 2 k)`` of points ``(..., k, >=2)`` (inverse of the decoding)."""
        p = np.asarray(points, dtype=float)[..., :2] - self.start[:2]
        a = p @ self._ea  # type: ignore[attr-defined]
        c = p @ self._ec  # type: ignore[attr-defined]
        out = np.empty((*p.shape[:-2], 2 * p.shape[-2]))
        out[..., 0::2] = a
        out[..., 1::2] = c
        return out

    def fit(self, polyline: ArrayLike) -> FloatArray:
        """Decision vector whose spline best fits a polyline from start to goal (least squares).

        The polyline is resampled by arc length to ``n_samples`` points, which
        are matched to the spline samples (the spline parameter is not arc
        length, but close enough to seed DE).
        """
        pts = np.asarray(polyline, dtype=float)[:, :2]
        seg = np.hypot(*np.diff(pts, axis=0).T)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        if cum[-1] <= 0:
            return self.encode(np.tile(self.start, (self.n_ctrl, 1)))
        s = self.u * cum[-1]  # type: ignore[attr-defined]
        target = np.column_stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])])
        rhs = target - self._fixed[:, :2]  # type: ignore[attr-defined]
        inner, *_ = np.linalg.lstsq(self._binner, rhs, rcond=None)  # type: ignore[attr-defined]
        return self.encode(inner)

    def straight(self) -> FloatArray:
        """Decision vector of the straight leg (control points evenly on the segment)."""
        a = self.leg_length * np.arange(1, self.n_ctrl + 1) / (self.n_ctrl + 1)
        x = np.zeros(self.dim)
        x[0::2] = a
        return x

    def corridor(self, half_width: float, along_margin: float) -> tuple[FloatArray, FloatArray]:
        """Box bounds (eq. 13) of the decision vector for a corridor around the leg.

        Control point ``k`` may move along the leg in an overlapping slot of
        ``+- (along_margin + D / (m + 1))`` around its even position, and across
        it within ``+- half_width`` [m].
        """
        m = self.n_ctrl
        d = self.leg_length
        centre = d * np.arange(1, m + 1) / (m + 1)
        slot = d / (m + 1) + along_margin
        lower = np.empty(self.dim)
        upper = np.empty(self.dim)
        lower[0::2] = centre - slot
        upper[0::2] = centre + slot
        lower[1::2] = -half_width
        upper[1::2] = half_width
        return lower, upper


def lead_length(leg_length: float, n_ctrl: int) -> float:
    """Distance [m] of the lead control point from the start (module docs).

    A third of the even control-point spacing ``D / (m + 1)``, within 40-150 m:
    long enough that the turn away from the entry direction spreads over tens
    of metres (well inside the yaw-rate limit at cruise speed), short enough
    not to force a detour when the target lies behind the vehicle.  On a leg
    so short that 40 m would pass the first interior control point, at most
    half the even spacing (the lead must not make the path backtrack).
    """
    spacing = leg_length / (n_ctrl + 1)
    return float(min(np.clip(spacing / 3.0, 40.0, 150.0), 0.5 * spacing))


def sample_count(path_length: float, spacing: float, minimum: int = 24, maximum: int = 1500) -> int:
    """Samples needed for a path of ``path_length`` [m] at ``spacing`` [m]."""
    return int(np.clip(np.ceil(path_length / max(spacing, 1e-3)) + 1, minimum, maximum))

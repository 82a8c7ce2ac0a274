"""The LP engines of the exact branch-and-cut (:mod:`uuvplan.route.exact`).

:class:`_HighsLP` keeps one HiGHS LP alive (scipy's private
``scipy.optimize._highspy._core``): cuts are appended as rows, bounds change
per node and each re-solve starts from the last basis.  :class:`_RebuiltLP`
is the fallback for a scipy without it: every LP is rebuilt and solved by
``scipy.optimize.linprog`` (slower, the same optima; a test forces it).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix

if TYPE_CHECKING:
    from uuvplan.route.exact_model import _Model

try:  # scipy >= 1.15 ships HiGHS's own Python object (private module): incremental LPs
    from scipy.optimize._highspy import _core as _highs
except ImportError:  # pragma: no cover - older scipy: every LP is rebuilt (slower, same result)
    _highs = None


class _Solved:
    """One LP solve: ``status`` is "optimal", "infeasible" or "stopped" (time limit, error)."""

    def __init__(self, status: str, x: NDArray[np.float64] | None = None, obj: float = math.nan,
                 rc: NDArray[np.float64] | None = None, message: str = "") -> None:
        self.status, self.x, self.obj, self.rc, self.message = status, x, obj, rc, message


class _HighsLP:
    """The LP relaxation held in one HiGHS instance: cuts are appended as rows and
    column bounds changed per node, and every re-solve starts from the last basis
    (dual simplex), which is what makes a branch-and-cut node cost milliseconds.

    ``restrict`` rebuilds the instance over the columns still free after the
    root's reduced-cost fixing (on Chao's 64-node set about nine in ten are
    fixed); fixed columns enter the rows as constants.
    """

    def __init__(self, model: _Model) -> None:
        assert _highs is not None
        self.model = model
        self.restrict(model.lb, model.ub)

    def restrict(self, lb: NDArray[np.float64], ub: NDArray[np.float64]) -> None:
        """Rebuild over the columns with ``lb < ub`` (the others held at ``lb``)."""
        m = self.model
        self.keep = np.flatnonzero(ub > lb).astype(np.int32)
        self.fixval = np.where(ub > lb, 0.0, lb).astype(np.float64)
        self.const = float(m.c @ self.fixval)
        self.colmap = np.full(m.nx, -1, dtype=np.int64)
        self.colmap[self.keep] = np.arange(self.keep.size)
        h = self.h = _highs._Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("presolve", "off")  # presolve would discard the warm basis
        lp = _highs.HighsLp()
        n = int(self.keep.size)
        lp.num_col_ = n
        lp.num_row_ = 0
        lp.col_cost_ = m.c[self.keep].astype(np.float64)
        lp.col_lower_ = lb[self.keep].astype(np.float64)
        lp.col_upper_ = ub[self.keep].astype(np.float64)
        lp.row_lower_ = np.zeros(0)
        lp.row_upper_ = np.zeros(0)
        lp.a_matrix_.format_ = _highs.MatrixFormat.kRowwise
        lp.a_matrix_.num_col_ = n
        lp.a_matrix_.num_row_ = 0
        lp.a_matrix_.start_ = np.zeros(1, dtype=np.int32)
        lp.a_matrix_.index_ = np.zeros(0, dtype=np.int32)
        lp.a_matrix_.value_ = np.zeros(0)
        h.passModel(lp)
        self.n_rows = 0
        self.infeasible_row = False  # a row violated by the fixed columns alone
        self.sync()

    def sync(self) -> None:
        """Append the model's rows added since the last call (projected on the free columns)."""
        m = self.model
        r0, r1 = self.n_rows, len(m.lo)
        if r1 == r0:
            return
        # the model's rows are appended in order: entries [k0, len) belong to rows >= r0
        k0 = m.row_start[r0]
        rows = np.asarray(m.rows[k0:], dtype=np.int64) - r0
        cols = np.asarray(m.cols[k0:], dtype=np.int64)
        data = np.asarray(m.data[k0:], dtype=np.float64)
        const = np.bincount(rows, weights=data * self.fixval[cols], minlength=r1 - r0)
        lo = np.asarray(m.lo[r0:], dtype=np.float64) - const
        hi = np.asarray(m.hi[r0:], dtype=np.float64) - const
        mapped = self.colmap[cols]
        sel = mapped >= 0
        rows, mapped, data = rows[sel], mapped[sel], data[sel]
        nnz = np.bincount(rows, minlength=r1 - r0)
        empty = nnz == 0  # only fixed columns: a constant row, checked here once
        if np.any(empty & ((lo > 1e-7) | (hi < -1e-7))):
            self.infeasible_row = True
        live = np.flatnonzero(~empty)
        renum = np.cumsum(~empty) - 1
        rows = renum[rows]
        starts = np.searchsorted(rows, np.arange(live.size)).astype(np.int32)
        if live.size:
            self.h.addRows(int(live.size), lo[live], hi[live], int(rows.size), starts,
                           mapped.astype(np.int32), data)
        self.n_rows = r1

    def solve(self, lb: NDArray[np.float64], ub: NDArray[np.float64], time_left: float) -> _Solved:
        if self.infeasible_row:
            return _Solved("infeasible")
        h, k = self.h, self.keep
        h.changeColsBounds(int(k.size), np.arange(k.size, dtype=np.int32),
                           lb[k].astype(np.float64), ub[k].astype(np.float64))
        # HiGHS's time limit counts the instance's run time over all solves
        h.setOptionValue("time_limit", float(h.getRunTime() + max(time_left, 1e-3)))
        h.run()
        st = h.getModelStatus()
        if st == _highs.HighsModelStatus.kOptimal:
            sol = h.getSolution()
            x = self.fixval.copy()
            x[k] = np.asarray(sol.col_value)
            rc = np.zeros(self.model.nx)
            rc[k] = np.asarray(sol.col_dual)
            return _Solved("optimal", x, float(h.getInfo().objective_function_value) + self.const, rc)
        if st in (_highs.HighsModelStatus.kInfeasible, _highs.HighsModelStatus.kUnboundedOrInfeasible):
            return _Solved("infeasible")  # every column is bounded: not unbounded
        return _Solved("stopped", message=f"HiGHS: {h.modelStatusToString(st)}")


class _RebuiltLP:
    """Fallback without scipy's HiGHS object: each LP is rebuilt and solved by ``linprog``."""

    def __init__(self, model: _Model) -> None:
        self.model = model

    def sync(self) -> None:
        """Nothing to do: every solve reads all rows."""

    def restrict(self, lb: NDArray[np.float64], ub: NDArray[np.float64]) -> None:
        """Nothing to do: the bounds of every solve hold the fixings."""

    def solve(self, lb: NDArray[np.float64], ub: NDArray[np.float64], time_left: float) -> _Solved:
        from scipy.optimize import linprog

        m = self.model
        A = coo_matrix((m.data, (m.rows, m.cols)), shape=(len(m.lo), m.nx)).tocsr()
        lo, hi = np.asarray(m.lo), np.asarray(m.hi)
        # linprog takes A_ub x <= b_ub: one-sided copies of the two-sided rows
        up, dn = np.isfinite(hi), np.isfinite(lo)
        from scipy.sparse import vstack

        a_ub = vstack([A[up], -A[dn]]).tocsr()
        b_ub = np.concatenate([hi[up], -lo[dn]])
        res = linprog(m.c, A_ub=a_ub, b_ub=b_ub, bounds=np.column_stack([lb, ub]),
                      method="highs", options={"time_limit": max(time_left, 1e-3)})
        if res.status == 0:
            rc = np.asarray(res.lower.marginals) + np.asarray(res.upper.marginals)
            return _Solved("optimal", np.asarray(res.x), float(res.fun), rc)
        if res.status == 2:
            return _Solved("infeasible")
        return _Solved("stopped", message=f"HiGHS: {res.message}")

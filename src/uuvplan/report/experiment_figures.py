"""Figures of the statistical evaluation: Fig. 12 (Monte Carlo costs) and Table II as a figure.

Both use a bare :class:`matplotlib.figure.Figure` (the Agg canvas, no pyplot
state) and write one PNG at ``dpi`` dots per inch.

Why the paper's cost ranges are not drawn
-----------------------------------------
The paper's text gives per-run ranges for its Fig. 12 costs (local
0.49-0.51, global 1.03-1.07, whole mission 1.17-1.22,
:data:`uuvplan.experiments.tables.PAPER_FIG12_RANGES`, which the
experiments layer passes in: this module does not import it).  Our costs are
normalised differently: the local cost is the final ``C_p`` over the leg's
still-water straight-line time (1 = a straight leg in still water), and
``C_R`` is the rescaled reading of eq. 10/16 (value term first, see
:mod:`uuvplan.route.problem`), not the paper's literal sum of seconds and an
inverse score.  Bands of the paper's ranges over our axes would suggest a
comparison the numbers do not support, so the figures state the ranges in a
note instead.  Independent runs are drawn as points, never joined by lines.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.report.mapplot import check_dpi, save_png_atomic

#: Resolution [dots per inch] of the experiment figures unless told otherwise.
DEFAULT_EXPERIMENT_DPI = 120

#: The Fig. 12 layers: (record key, label, colour).
FIG12_LAYERS: tuple[tuple[str, str, str], ...] = (
    ("local_cost", "local planner", "tab:blue"),
    ("global_cost", "global planner", "tab:orange"),
    ("mission_cost", "entire model", "tab:green"),
)


def _finite(v: Any) -> bool:
    return v is not None and not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(float(v))


def _column(rows: list[dict[str, Any]], key: str, x: str = "run") -> tuple[np.ndarray, np.ndarray]:
    """``(x, value)`` of the rows where both are finite numbers (``run`` made 1-based)."""
    pairs = [(float(r[x]) + (1 if x == "run" else 0), float(r[key])) for r in rows
             if _finite(r.get(key)) and _finite(r.get(x))]
    if not pairs:
        return np.empty(0), np.empty(0)
    a = np.asarray(pairs, dtype=float)
    return a[:, 0], a[:, 1]


def _paper_note(paper_ranges: dict[str, tuple[float, float]] | None) -> str:
    ranges = ", ".join(f"{k.split('_')[0]} {lo:g}-{hi:g}" for k, (lo, hi) in (paper_ranges or {}).items())
    return (f"Paper's ranges{f' ({ranges})' if ranges else ''} not drawn: our C_p is divided by the still-water leg time and "
            "our C_R is the rescaled eq. 10/16 (uuvplan.route.problem), so the scales differ.")


def plot_fig12(summary: Any, path: str | Path, *, dpi: int = DEFAULT_EXPERIMENT_DPI,
               paper_ranges: dict[str, tuple[float, float]] | None = None) -> Path:
    """Write Fig. 12 (:func:`fig12_figure`) to ``path`` at ``dpi`` [dots per inch]; returns the path."""
    dpi = check_dpi(dpi)
    return save_png_atomic(fig12_figure(summary, paper_ranges=paper_ranges), Path(path), dpi=dpi)


def fig12_figure(summary: Any, *, paper_ranges: dict[str, tuple[float, float]] | None = None) -> Any:
    """Fig. 12: per-layer cost distributions, costs per run, value and cost against station count.

    Parameters
    ----------
    summary : MonteCarloSummary
        Per-run records (``uuvplan.experiments.tables.montecarlo_summary``).
    paper_ranges : dict, optional
        The paper's cost ranges by record key, named in the note (not drawn).

    Returns
    -------
    matplotlib.figure.Figure
        A bare figure (no pyplot state to close).

    Notes
    -----
    Four panels: (a) violin, box and per-run points of each layer's cost;
    (b) the costs against the run number, as points (independent runs are
    not joined); (c) the value collected against the station count
    (filled: successful missions, open: failed); (d) the costs against the
    station count.  A log y-axis is used for the costs when they span more
    than a factor of 10 (a mission over budget carries the penalty ``P``).
    """
    from matplotlib.figure import Figure

    rows = list(summary.rows)
    fig = Figure(figsize=(12, 9), layout="constrained")
    (ax_d, ax_r), (ax_v, ax_c) = fig.subplots(2, 2)
    rng = np.random.default_rng(0)  # jitter only; fixed so the figure is reproducible
    every: list[float] = []
    for pos, (key, label, colour) in enumerate(FIG12_LAYERS, start=1):
        runs, vals = _column(rows, key)
        every += vals.tolist()
        if vals.size == 0:
            continue
        if vals.size > 1 and np.ptp(vals) > 0:
            parts = ax_d.violinplot([vals], positions=[pos], widths=0.8, showextrema=False)
            for body in parts["bodies"]:
                body.set_facecolor(colour)
                body.set_alpha(0.25)
        ax_d.boxplot([vals], positions=[pos], widths=0.25, showfliers=False)
        ax_d.scatter(pos + rng.uniform(-0.12, 0.12, vals.size), vals, s=9, color=colour, alpha=0.7, zorder=3)
        ax_r.scatter(runs, vals, s=14, color=colour, label=label, zorder=3)
        n_st, vals_st = _column(rows, key, "n_stations")
        ax_c.scatter(n_st, vals_st, s=14, color=colour, label=label, alpha=0.8)
    wide = len(every) > 0 and min(every) > 0 and max(every) / min(every) > 10.0
    for ax in (ax_d, ax_r, ax_c):
        if wide:
            ax.set_yscale("log")
        ax.set_ylabel("cost" + (" (log scale)" if wide else ""))
        ax.grid(alpha=0.3)
    ax_d.set_xticks([1, 2, 3], [lab for _, lab, _ in FIG12_LAYERS])
    ax_d.set_title("(a) cost distributions per layer")
    ax_r.set_xlabel("Monte Carlo run (independent runs, not joined)")
    ax_r.set_title(f"(b) costs in {len(rows)} Monte Carlo runs")
    ax_c.set_xlabel("number of stations")
    ax_c.set_title("(d) cost against station count")
    ok = [r for r in rows if r.get("success")]
    bad = [r for r in rows if not r.get("success")]
    for group, face, label in ((ok, "tab:purple", "successful mission"), (bad, "none", "failed mission")):
        n_st, value = _column(group, "total_value", "n_stations")
        if n_st.size:
            ax_v.scatter(n_st, value, s=18, facecolor=face, edgecolor="tab:purple", label=label)
    ax_v.set_xlabel("number of stations")
    ax_v.set_ylabel("total value collected")
    ax_v.set_title("(c) value against station count")
    ax_v.grid(alpha=0.3)
    for ax in (ax_r, ax_v, ax_c):
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize="small")
    fig.supxlabel(_paper_note(paper_ranges), fontsize=8, color="0.3")
    return fig


def plot_table2(table: Any, path: str | Path, *, paper: Any = None, dpi: int = DEFAULT_EXPERIMENT_DPI) -> Path:
    """Write the Table II figure (:func:`table2_figure`) to ``path`` at ``dpi`` [dots per inch]."""
    dpi = check_dpi(dpi)
    return save_png_atomic(table2_figure(table, paper=paper), Path(path), dpi=dpi)


def table2_figure(table: Any, *, paper: Any = None) -> Any:
    """Table II as a figure: one panel per column, our trials next to the paper's 30.

    Each panel shows every trial as a point (ours filled where the mission
    succeeded, open where it failed) and the mean with its standard error
    (``SE = STD / sqrt(n)``, sample STD) as a bar, for ours and for the
    paper's rows (:func:`uuvplan.experiments.tables.paper_table2`).

    Parameters
    ----------
    table : Table2
        Our Table II (``uuvplan.experiments.tables.table2``).
    paper : Table2, optional
        The reference, e.g. ``uuvplan.experiments.tables.paper_table2()``
        (the experiments layer passes it; this module does not import it);
        None draws ours alone.

    Returns
    -------
    matplotlib.figure.Figure
        A bare figure.
    """
    from matplotlib.figure import Figure

    cols = list(table.columns)
    ncol = 4
    nrow = math.ceil(len(cols) / ncol)
    # fixed margins, not a layout engine: this figure is drawn on every write_table2 (resumes too)
    fig = Figure(figsize=(3.1 * ncol, 3.0 * nrow + 0.5))
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.07, top=0.88, wspace=0.32, hspace=0.42)
    axes = np.atleast_1d(fig.subplots(nrow, ncol)).ravel()
    rng = np.random.default_rng(0)  # jitter only
    groups = [(table, "tab:blue", "ours")] + ([(paper, "0.35", "paper")] if paper is not None else [])
    for ax, (key, header, _) in zip(axes, cols, strict=False):
        for pos, (tab, colour, name) in enumerate(groups, start=1):
            if key not in tab.stats:  # the paper has no wall-clock column
                continue
            for success in (True, False):
                vals = np.array([float(r[key]) for r in tab.rows
                                 if _finite(r.get(key)) and bool(r.get("success")) == success])
                if vals.size:
                    ax.scatter(pos + rng.uniform(-0.15, 0.15, vals.size), vals, s=10, alpha=0.6,
                               facecolor=colour if success else "none", edgecolor=colour, zorder=3)
            s = tab.stats[key]
            if s.n:
                err = s.se if math.isfinite(s.se) else 0.0
                ax.errorbar([pos + 0.3], [s.mean], yerr=[err], fmt="D", ms=5, color=colour, capsize=4,
                            zorder=4, label=f"{name} M ± SE")
        ax.set_xticks(range(1, len(groups) + 1), [f"{name} (n={len(tab.rows)})" for tab, _, name in groups],
                      fontsize=8)
        ax.set_xlim(0.5, len(groups) + 0.7)
        ax.set_title(header, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
        if key == "total_cost":
            ax.set_title(f"{header}\n(our C_R is rescaled: see note)", fontsize=9)
    for ax in axes[len(cols):]:
        ax.set_axis_off()
    spare = axes[len(cols)] if len(axes) > len(cols) else None
    if spare is not None:
        spare.text(0, 0.95, f"{table.summary()}.\nPoints: trials (open: failed mission).\n"
                   "Diamonds: mean ± SE\n(SE = sample STD / sqrt(n)).\n\n"
                   "Our C_R is the rescaled eq. 10/16\n(uuvplan.route.problem), not the paper's\n"
                   "literal formula, so total costs differ\nin scale.",
                   transform=spare.transAxes, va="top", fontsize=8)
    fig.suptitle("Table II: performance over repeated trials, ours next to the paper's", fontsize=11)
    return fig

"""Tables and figures of the statistical evaluation: Table II and Fig. 12 of the paper.

Statistics
----------
``STD`` is the *sample* standard deviation (``ddof=1``) and ``SE = STD / sqrt(n)``.  The
paper does not say which it uses, but its own numbers settle it: for the 30 rows of its
Table II, the sample standard deviation of the global path time is 206.39 s and
206.39 / sqrt(30) = 37.68, exactly the STD and SE the paper prints (the population
formula gives 202.92).  Statistics are taken over the runs that finished (a run that
raised has no numbers); a finished mission that did not succeed still counts, and the
success count is reported next to the table.  Missing values (``None``/NaN) are left out
column by column.

The paper's summary rows are shifted one column to the right of their headers (its
"M ± SE" row starts with the global path time under "Global Re-plan #").  We therefore do
not copy them: :data:`PAPER_TABLE2_ROWS` holds the paper's 30 rows verbatim and
:func:`paper_table2` recomputes its means, STD and SE with the same code as ours (means:
4.1 re-plans, 14043.73 s, 356.27 s, value 40.53, 10.03 stations, cost 1.22, CPU 305.03 s).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: Table II columns: (key in a trial record, header, number format).
TABLE2_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("global_replans", "Global re-plan #", "{:.0f}"),
    ("global_path_time", "Global path time (s)", "{:.0f}"),
    ("residual_time", "Residual time (s)", "{:.1f}"),
    ("total_value", "Total value of stations", "{:.0f}"),
    ("visited_stations", "Visited stations #", "{:.0f}"),
    ("total_cost", "Total cost", "{:.3f}"),
    ("cpu_time", "Planning CPU time (s)", "{:.2f}"),
)
#: The column added to our Table II when the records carry it: the wall-clock time of each
#: run [s] (planning, simulation and recording; it grows with the machine's load, which the
#: planning CPU time of both layers does not).  The paper gives none.
TABLE2_WALL_COLUMN: tuple[str, str, str] = ("wall_time", "Run wall-clock time (s)", "{:.2f}")

#: The paper's Table II, 30 rows of (re-plans, global path time [s], residual time [s],
#: total value, visited stations, total cost, CPU time [s]), copied verbatim.
PAPER_TABLE2_ROWS: tuple[tuple[float, ...], ...] = (
    (3, 14187, 213.0, 41, 9, 1.031, 266),
    (5, 13956, 444.0, 38, 8, 1.233, 348),
    (3, 13868, 532.0, 33, 7, 1.396, 214),
    (4, 14348, 52.00, 43, 11, 1.012, 254),
    (6, 13792, 608.0, 42, 11, 1.151, 376),
    (3, 14012, 388.0, 39, 9, 1.336, 253),
    (4, 13971, 429.0, 40, 11, 1.213, 288),
    (4, 13906, 494.0, 36, 8, 1.306, 293),
    (7, 13783, 617.0, 30, 6, 1.543, 384),
    (3, 14324, 76.00, 49, 15, 1.113, 246),
    (5, 13898, 502.0, 44, 14, 1.243, 303),
    (6, 13821, 579.0, 43, 12, 1.301, 316),
    (5, 13846, 554.0, 37, 8, 1.472, 328),
    (4, 14003, 397.0, 39, 8, 1.335, 303),
    (3, 14362, 38.00, 45, 10, 1.019, 291),
    (3, 14235, 165.0, 38, 9, 1.114, 246),
    (4, 14154, 246.0, 36, 7, 1.103, 311),
    (3, 14289, 111.0, 46, 11, 1.096, 296),
    (6, 13874, 526.0, 40, 9, 1.218, 371),
    (4, 14333, 67.00, 48, 13, 1.019, 331),
    (5, 13993, 407.0, 34, 8, 1.346, 346),
    (2, 14250, 150.0, 41, 12, 1.097, 298),
    (4, 13843, 557.0, 39, 11, 1.183, 302),
    (4, 13897, 503.0, 42, 11, 1.168, 316),
    (2, 14382, 18.00, 51, 15, 1.001, 245),
    (3, 14014, 386.0, 47, 9, 1.091, 286),
    (5, 13769, 631.0, 36, 8, 1.536, 354),
    (4, 14023, 377.0, 38, 8, 1.344, 329),
    (6, 13853, 547.0, 35, 9, 1.406, 381),
    (3, 14326, 74.00, 46, 14, 1.179, 276),
)

#: Fig. 12 of the paper: the ranges its text gives for the per-run costs.
PAPER_FIG12_RANGES: dict[str, tuple[float, float]] = {
    "local_cost": (0.49, 0.51),
    "global_cost": (1.03, 1.07),
    "mission_cost": (1.17, 1.22),
}

#: Per-run keys of what a mission left (:func:`uuvplan.experiments.protocols.left_record`):
#: in both protocols' CSVs after their own columns; missing in records older than them.
LEFT_COLUMNS: tuple[str, ...] = ("unused_battery", "hollow", "stations_left")

#: Monte Carlo per-run CSV columns, in order.
MONTECARLO_COLUMNS: tuple[str, ...] = (
    "run",
    "n_stations",
    "success",
    "reached_goal",
    "local_cost",
    "global_cost",
    "mission_cost",
    "total_value",
    "visited_stations",
    "residual_time",
    "global_replans",
    "local_refinements",
    "collisions",
    "exact_gap",
    "cpu_time",
    *LEFT_COLUMNS,
)

#: Monte Carlo summary rows: (key, label).
MONTECARLO_SUMMARY: tuple[tuple[str, str], ...] = (
    ("local_cost", "Local planner cost (mean final C_p / still-water time, per leg)"),
    ("global_cost", "Global planner cost (C_R of the first plan)"),
    ("mission_cost", "Whole-mission cost (C_R of the executed route)"),
    ("total_value", "Total value collected"),
    ("visited_stations", "Visited stations #"),
    ("residual_time", "Residual time (s)"),
    ("unused_battery", "Unused battery (fraction of the budget)"),
    ("global_replans", "Global re-plan #"),
    ("exact_gap", "Optimality gap of the first global plan"),
    ("cpu_time", "Planning CPU time (s)"),
)


# -- statistics ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ColumnStats:
    """Mean, sample standard deviation (ddof=1) and standard error of one column.

    ``n`` counts the finite values used; with ``n < 2`` STD and SE are NaN.
    """

    n: int
    mean: float
    std: float
    se: float
    minimum: float = math.nan
    median: float = math.nan
    maximum: float = math.nan

    def to_dict(self) -> dict[str, float | None]:
        """JSON-ready dictionary (NaN -> None)."""
        return {
            k: (None if isinstance(v, float) and math.isnan(v) else v)
            for k, v in self.__dict__.items()
        }


def column_stats(values: Iterable[Any], ddof: int = 1) -> ColumnStats:
    """Statistics of the finite numbers among ``values`` (None/NaN/inf left out).

    Parameters
    ----------
    values : iterable
        Numbers (booleans count as 0/1); ``None`` and non-finite values are ignored.
    ddof : int
        Delta degrees of freedom of the standard deviation (1: sample STD, as the paper).
    """
    arr = np.array([float(v) for v in values if v is not None], dtype=float)
    arr = arr[np.isfinite(arr)]
    n = int(arr.size)
    if n == 0:
        return ColumnStats(0, math.nan, math.nan, math.nan)
    std = float(arr.std(ddof=ddof)) if n > ddof else math.nan
    se = std / math.sqrt(n) if n > ddof else math.nan
    return ColumnStats(
        n, float(arr.mean()), std, se, float(arr.min()), float(np.median(arr)), float(arr.max())
    )


def _fmt(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return fmt.format(value)


def _stat_fmt(fmt: str) -> str:
    """Statistics get two more decimals than the column's own values."""
    if fmt.endswith(".0f}"):
        return "{:.2f}"
    decimals = int(fmt[-3]) if fmt[-2] == "f" and fmt[-3].isdigit() else 2
    return "{:." + str(decimals + 1) + "f}"


# -- what a run left ---------------------------------------------------------------------------
def unused_text(row: dict[str, Any]) -> str:
    """The unused battery of a run as a percentage, ``–`` for records without it."""
    v = row.get("unused_battery")
    return "–" if not isinstance(v, int | float) or isinstance(v, bool) else f"{100 * v:.0f} %"


def left_text(row: dict[str, Any], limit: int = 6) -> str:
    """The stations a run left with their reasons, e.g. ``3 left: 2 no flyable path (6, 9), 1 died (4)``;
    ``–`` for records without them."""
    left = row.get("stations_left")
    if not isinstance(left, dict):
        return "–"
    if not left:
        return "none left"
    by_reason: dict[str, list[str]] = {}
    for station, reason in left.items():
        by_reason.setdefault(str(reason), []).append(str(station))
    parts = []
    for reason, stations in sorted(by_reason.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        shown = ", ".join(stations[:limit]) + (", ..." if len(stations) > limit else "")
        parts.append(f"{len(stations)} {reason} ({shown})")
    return f"{len(left)} left: " + ", ".join(parts)


def left_csv(row: dict[str, Any]) -> str:
    """``stations_left`` as one CSV cell: ``6:no flyable path;9:died`` (empty: none or unknown)."""
    left = row.get("stations_left")
    if not isinstance(left, dict):
        return ""
    return ";".join(f"{station}:{reason}" for station, reason in left.items())


def n_hollow(rows: Sequence[dict[str, Any]]) -> int:
    """Runs flagged hollow (records without the flag do not count)."""
    return sum(1 for r in rows if r.get("hollow") is True)


def _left_cells(row: dict[str, Any]) -> list[str]:
    hollow = row.get("hollow")
    return [unused_text(row), "" if hollow is None else str(int(bool(hollow))), left_csv(row)]


# -- Table II ------------------------------------------------------------------------------------
@dataclass
class Table2:
    """Our Table II: one row per trial, and per-column statistics.

    Attributes
    ----------
    rows : list of dict
        One per finished trial, by run index; keys ``run``, ``success`` and
        :data:`TABLE2_COLUMNS` keys.
    stats : dict
        Column key -> :class:`ColumnStats` over ``rows``.
    n_runs : int
        Trials asked for (finished or not).
    n_failed_runs : int
        Trials whose run raised (no row).
    """

    rows: list[dict[str, Any]]
    stats: dict[str, ColumnStats]
    n_runs: int = 0
    n_failed_runs: int = 0
    columns: tuple[tuple[str, str, str], ...] = field(default=TABLE2_COLUMNS)

    @property
    def n_success(self) -> int:
        """Trials whose mission succeeded."""
        return sum(1 for r in self.rows if r.get("success"))

    def to_csv(self, path: str | Path | None = None) -> str:
        """CSV text (written to ``path`` if given): trial rows, then ``STD``, ``M`` and ``SE`` rows."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(["trial", "success", *[c[0] for c in self.columns], *LEFT_COLUMNS])
        for r in self.rows:
            writer.writerow(
                [
                    r["run"] + 1,
                    int(bool(r.get("success"))),
                    *[_csv(r.get(k)) for k, _, _ in self.columns],
                    _csv(r.get("unused_battery")),
                    "" if r.get("hollow") is None else int(bool(r["hollow"])),
                    left_csv(r),
                ]
            )
        for label, attr in (("STD", "std"), ("M", "mean"), ("SE", "se")):
            writer.writerow(
                [label, "", *[_csv(getattr(self.stats[k], attr)) for k, _, _ in self.columns]]
            )
        text = buf.getvalue()
        if path is not None:
            Path(path).write_text(text)
        return text

    def to_markdown(self) -> str:
        """Markdown table in the paper's layout: trials, then ``STD`` and ``M ± SE`` rows."""
        head = ["Experiment #", *[h for _, h, _ in self.columns], "Success", "Unused battery", "Stations left"]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in self.rows:
            cells = [str(r["run"] + 1), *[_fmt(r.get(k), f) for k, _, f in self.columns]]
            cells.append(success_text(r))
            cells += [unused_text(r), left_text(r)]
            lines.append("| " + " | ".join(cells) + " |")
        std = ["STD", *[_fmt(self.stats[k].std, _stat_fmt(f)) for k, _, f in self.columns], "", "", ""]
        mse = [
            "M ± SE",
            *[
                f"{_fmt(self.stats[k].mean, _stat_fmt(f))} ± {_fmt(self.stats[k].se, _stat_fmt(f))}"
                for k, _, f in self.columns
            ],
            f"{self.n_success}/{len(self.rows)}",
            _unused_mean(self.rows),
            f"{n_hollow(self.rows)} flagged hollow",
        ]
        lines += ["| " + " | ".join(std) + " |", "| " + " | ".join(mse) + " |"]
        return "\n".join(lines) + "\n"

    @property
    def n_hollow(self) -> int:
        """Trials flagged hollow (most of the battery unused while stations were left)."""
        return n_hollow(self.rows)

    def summary(self) -> str:
        """One line: successful missions out of trials, and how many were flagged hollow."""
        extra = f", {self.n_failed_runs} runs raised" if self.n_failed_runs else ""
        return f"{self.n_success}/{self.n_runs} successful missions, {self.n_hollow} flagged hollow{extra}"


def success_text(row: dict[str, Any]) -> str:
    """``yes``, ``**no**``, or ``yes, **hollow**`` for a success that left most of its battery
    with stations left (:attr:`uuvplan.mission.MissionResult.hollow`)."""
    text = "yes" if row.get("success") else "**no**"
    return text + (", **hollow**" if row.get("hollow") is True else "")


def _unused_mean(rows: Sequence[dict[str, Any]]) -> str:
    s = column_stats(r.get("unused_battery") for r in rows)
    return "–" if s.n == 0 else f"{100 * s.mean:.1f} % (mean)"


def _csv(value: Any) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if isinstance(value, bool):
        return str(int(value))
    return repr(float(value)) if isinstance(value, float) else str(value)


def table2(records: Sequence[dict[str, Any]], n_runs: int | None = None, ddof: int = 1) -> Table2:
    """Build :class:`Table2` from per-trial records (``run`` plus the Table II keys).

    Parameters
    ----------
    records : sequence of dict
        Per-trial records of finished runs (``protocols.trial_record`` output).
    n_runs : int, optional
        Trials asked for; default ``len(records)``.
    ddof : int
        Standard deviation's delta degrees of freedom (1: sample STD, see the module doc).
    """
    rows = sorted((dict(r) for r in records), key=lambda r: r["run"])
    columns = TABLE2_COLUMNS
    if any(r.get(TABLE2_WALL_COLUMN[0]) is not None for r in rows):
        columns = (*TABLE2_COLUMNS, TABLE2_WALL_COLUMN)  # CPU as CPU, wall as wall, both labelled
    stats = {k: column_stats((r.get(k) for r in rows), ddof=ddof) for k, _, _ in columns}
    n = len(rows) if n_runs is None else n_runs
    return Table2(rows=rows, stats=stats, n_runs=n, n_failed_runs=max(0, n - len(rows)), columns=columns)


def paper_table2() -> Table2:
    """The paper's Table II (its 30 rows) with statistics recomputed by :func:`table2`."""
    keys = [k for k, _, _ in TABLE2_COLUMNS]
    records = [
        {"run": i, "success": True, **dict(zip(keys, map(float, row), strict=True))}
        for i, row in enumerate(PAPER_TABLE2_ROWS)
    ]
    return table2(records)


def compare_with_paper(ours: Table2, paper: Table2 | None = None) -> str:
    """Markdown table: our mean ± SE next to the paper's, column by column."""
    paper = paper or paper_table2()
    lines = [
        f"| Column | ours (n={len(ours.rows)}) M ± SE | paper (n={len(paper.rows)}) M ± SE |",
        "|---|---|---|",
    ]
    for k, h, f in TABLE2_COLUMNS:
        sf = _stat_fmt(f)
        a, b = ours.stats[k], paper.stats[k]
        lines.append(
            f"| {h} | {_fmt(a.mean, sf)} ± {_fmt(a.se, sf)} | {_fmt(b.mean, sf)} ± {_fmt(b.se, sf)} |"
        )
    lines.append(
        f"| Successful missions | {ours.n_success}/{ours.n_runs} | {paper.n_success}/{paper.n_runs} |"
    )
    return "\n".join(lines) + "\n"


def write_table2(table: Table2, out: str | Path) -> list[Path]:
    """Write ``table2.csv``, ``table2.md`` (with the paper comparison) and ``table2.png`` into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / "table2.csv", out / "table2.md"
    table.to_csv(csv_path)
    md = (
        "# Table II: performance over repeated trials\n\n"
        f"{table.summary()}. STD: sample standard deviation (ddof=1); SE = STD / sqrt(n).\n\n"
        f"{table.to_markdown()}\n## Next to the paper's Table II\n\n{compare_with_paper(table)}"
    )
    md_path.write_text(md)
    from uuvplan.report.experiment_figures import plot_table2  # Table II as a figure: table2.png

    return [csv_path, md_path, plot_table2(table, out / "table2.png", paper=paper_table2())]


# -- Monte Carlo (Fig. 12) -------------------------------------------------------------------------
@dataclass
class MonteCarloSummary:
    """Per-run Monte Carlo records and their statistics (see :data:`MONTECARLO_SUMMARY`)."""

    rows: list[dict[str, Any]]
    stats: dict[str, ColumnStats]
    n_runs: int
    n_failed_runs: int

    @property
    def n_success(self) -> int:
        """Missions that succeeded."""
        return sum(1 for r in self.rows if r.get("success"))

    @property
    def n_gap(self) -> int:
        """Runs with an exact optimality gap."""
        return self.stats["exact_gap"].n

    def to_csv(self, path: str | Path | None = None) -> str:
        """Per-run CSV (:data:`MONTECARLO_COLUMNS`, ``run`` numbered from 1), written to ``path`` if given."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(MONTECARLO_COLUMNS)
        for r in self.rows:
            # runs are numbered from 1 for readers (as in Table II and Fig. 12)
            cells = [r["run"] + 1 if c == "run" else _csv(r.get(c)) for c in MONTECARLO_COLUMNS]
            cells[-len(LEFT_COLUMNS):] = [_csv(r.get("unused_battery")),
                                          "" if r.get("hollow") is None else int(bool(r["hollow"])),
                                          left_csv(r)]  # fmt: skip
            writer.writerow(cells)
        text = buf.getvalue()
        if path is not None:
            Path(path).write_text(text)
        return text

    @property
    def n_hollow(self) -> int:
        """Runs flagged hollow (most of the battery unused while stations were left)."""
        return n_hollow(self.rows)

    def summary(self) -> str:
        """One line, e.g. ``99/100 successful missions, 2 flagged hollow``."""
        extra = f", {self.n_failed_runs} runs raised" if self.n_failed_runs else ""
        return f"{self.n_success}/{self.n_runs} successful missions, {self.n_hollow} flagged hollow{extra}"

    def runs_markdown(self, only_flagged: bool = False) -> str:
        """Per run: stations, visited, value, unused battery, the stations left with their
        reasons and the verdict (``only_flagged``: the hollow and unsuccessful runs only)."""
        rows = [r for r in self.rows if not only_flagged or r.get("hollow") is True or not r.get("success")]
        if not rows:
            return ""
        lines = ["| Run | Stations | Visited | Value | Unused battery | Stations left | Success |",
                 "|---|---|---|---|---|---|---|"]  # fmt: skip
        for r in rows:
            lines.append(
                f"| {r['run'] + 1} | {_fmt(r.get('n_stations'), '{:.0f}')} | "
                f"{_fmt(r.get('visited_stations'), '{:.0f}')} | {_fmt(r.get('total_value'), '{:g}')} | "
                f"{unused_text(r)} | {left_text(r)} | {success_text(r)} |"
            )
        return "\n".join(lines) + "\n"

    def to_markdown(self) -> str:
        """Summary table (n, mean ± SE, STD, min / median / max per metric, paper range), then
        the runs flagged hollow or unsuccessful with what they left."""
        lines = [
            f"Runs: {self.n_runs}; finished: {len(self.rows)}; successful missions: "
            f"{self.n_success}/{len(self.rows)} ({_pct(self.n_success, len(self.rows))}), "
            f"{self.n_hollow} flagged hollow; runs that raised: {self.n_failed_runs}; "
            f"runs with an exact gap: {self.n_gap}.",
            "",
            "| Metric | n | M ± SE | STD | min | median | max | paper (Fig. 12 text) |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for key, label in MONTECARLO_SUMMARY:
            s = self.stats[key]
            rng = PAPER_FIG12_RANGES.get(key)
            paper = f"{rng[0]:g} – {rng[1]:g}" if rng else ""
            f = "{:.4f}" if key.endswith(("cost", "gap")) or key == "unused_battery" else "{:.2f}"
            lines.append(
                f"| {label} | {s.n} | {_fmt(s.mean, f)} ± {_fmt(s.se, f)} | {_fmt(s.std, f)} | "
                f"{_fmt(s.minimum, f)} | {_fmt(s.median, f)} | {_fmt(s.maximum, f)} | {paper} |"
            )
        flagged = self.runs_markdown(only_flagged=True)
        if flagged:
            lines += ["", "Runs flagged hollow or unsuccessful:", "", flagged.rstrip("\n")]
        return "\n".join(lines) + "\n"


def _pct(a: int, b: int) -> str:
    return f"{100.0 * a / b:.0f} %" if b else "–"


def montecarlo_summary(
    records: Sequence[dict[str, Any]], n_runs: int | None = None, ddof: int = 1
) -> MonteCarloSummary:
    """Statistics of per-run Monte Carlo records (``protocols.montecarlo_record`` output)."""
    rows = sorted((dict(r) for r in records), key=lambda r: r["run"])
    keys = {k for k, _ in MONTECARLO_SUMMARY} | {"n_stations"}
    stats = {k: column_stats((r.get(k) for r in rows), ddof=ddof) for k in keys}
    n = len(rows) if n_runs is None else n_runs
    return MonteCarloSummary(rows, stats, n, max(0, n - len(rows)))


def plot_fig12(summary: MonteCarloSummary, path: str | Path, *, dpi: int = 120) -> Path:
    """Fig. 12: see :func:`uuvplan.report.experiment_figures.plot_fig12` (where it is drawn)."""
    from uuvplan.report.experiment_figures import plot_fig12 as draw

    return draw(summary, path, dpi=dpi, paper_ranges=PAPER_FIG12_RANGES)


def _finite(v: Any) -> bool:
    return v is not None and isinstance(v, int | float) and math.isfinite(float(v))


def write_montecarlo(summary: MonteCarloSummary, out: str | Path) -> list[Path]:
    """Write ``montecarlo.csv``, ``montecarlo.md`` and ``fig12_costs.png`` into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path, png_path = (
        out / "montecarlo.csv",
        out / "montecarlo.md",
        out / "fig12_costs.png",
    )
    summary.to_csv(csv_path)
    md_path.write_text(
        "# Monte Carlo runs (Fig. 12)\n\nSTD: sample standard deviation (ddof=1); "
        f"SE = STD / sqrt(n).\n\n{summary.to_markdown()}\n## Every run\n\n{summary.runs_markdown()}"
    )
    plot_fig12(summary, png_path)
    return [csv_path, md_path, png_path]

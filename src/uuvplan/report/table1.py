"""The paper's Table I: one column per global plan plus the final resultant route."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from uuvplan.mission.result import MissionResult

_ORDINALS = ("First", "Second", "Third", "Fourth", "Fifth", "Sixth", "Seventh", "Eighth", "Ninth", "Tenth")


def _label(i: int) -> str:
    return _ORDINALS[i] if i < len(_ORDINALS) else f"#{i + 1}"


def _route_label(route: list[int]) -> str:
    # The paper labels stations 1-based; -1 marks a plan made between stations.
    return "-".join("v" if s < 0 else str(s + 1) for s in route)


def table1_rows(result: MissionResult) -> tuple[list[str], list[list[str]]]:
    """Header and rows of Table I (strings), rows as in the paper plus route and gap rows."""
    header = ["Global Path"] + [_label(p.index) for p in result.global_plans] + ["Final Resultant Global Path"]
    gp = result.global_plans
    final_cost = result.final_cost if result.final_cost is not None else float("nan")
    rows = [
        ["Stations"] + [_route_label(p.route) for p in gp] + [_route_label(result.visited_stations)],
        ["Time (T_R) (sec)"] + [f"{p.route_time:,.0f}" for p in gp] + [f"{result.mission_time:,.0f}"],
        ["Existent Time (T_M) (sec)"] + [f"{p.available_time:,.0f}" for p in gp] + [f"{result.budget:,.0f}"],
        ["Total Value of Stations"] + [f"{p.value:g}" for p in gp] + [f"{result.total_value:g}"],
        ["Number of Stations"] + [str(p.n_stations) for p in gp] + [str(len(result.visits))],
        ["Cost (C_R)"] + [f"{p.cost:.3f}" for p in gp] + [f"{final_cost:.3f}"],
        ["CPU Time (sec)"] + [f"{p.cpu_time:.3f}" for p in gp] + [f"{result.planning_cpu_time:.3f}"],
        ["Reason"] + [p.reason for p in gp] + [result.message],
    ]
    if any(p.exact_value is not None for p in gp):
        rows.append(
            ["Exact optimum (gap)"]
            + [
                "-" if p.exact_value is None else f"{p.exact_value:g} ({100 * (p.exact_gap or 0.0):.1f} %)"
                for p in gp
            ]
            + ["-"]
        )
    return header, rows


def table1_markdown(result: MissionResult) -> str:
    """Table I as a GitHub-flavoured markdown table."""
    header, rows = table1_rows(result)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def table1_csv(result: MissionResult) -> str:
    """Table I as CSV text."""
    header, rows = table1_rows(result)
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    writer.writerows(rows)
    return buf.getvalue()


def table1_console(result: MissionResult) -> str:
    """Table I for a terminal: one line per global plan (the paper's columns as rows)."""
    header, rows = table1_rows(result)
    by_row = {r[0]: r[1:] for r in rows}
    cols = [
        ("plan", header[1:]),
        ("T_R s", by_row["Time (T_R) (sec)"]),
        ("T_M s", by_row["Existent Time (T_M) (sec)"]),
        ("value", by_row["Total Value of Stations"]),
        ("#st", by_row["Number of Stations"]),
        ("C_R", by_row["Cost (C_R)"]),
        ("CPU s", by_row["CPU Time (sec)"]),
    ]
    if "Exact optimum (gap)" in by_row:
        cols.append(("exact (gap)", by_row["Exact optimum (gap)"]))
    cols += [("reason", by_row["Reason"]), ("stations", by_row["Stations"])]
    n = len(header) - 1
    labels = [c[0] for c in cols]
    widths = [max(len(label), *(len(v) for v in values)) for label, values in cols[:-1]]
    lines = ["Table I: the framework in a single mission"]
    lines.append("  ".join(f"{label:>{w}}" for label, w in zip(labels, widths, strict=False)) + "  stations")
    for i in range(n):
        cells = [f"{values[i]:>{w}}" for (_, values), w in zip(cols[:-1], widths, strict=True)]
        lines.append("  ".join(cells) + "  " + cols[-1][1][i])
    return "\n".join(lines)


def write_table1(result: MissionResult, out_dir: str | Path) -> list[Path]:
    """Write ``table1.csv`` and ``table1.md`` into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "table1.csv"
    md_path = out / "table1.md"
    csv_path.write_text(table1_csv(result))
    md_path.write_text("# Table I: the framework in a single mission\n\n" + table1_markdown(result))
    return [csv_path, md_path]

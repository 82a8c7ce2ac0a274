"""The paper's Table I: one column per global plan plus the final resultant route."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from uuvplan.mission.result import MissionResult

_UNITS = ("", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven",
          "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen", "eighteen", "nineteen")
_TENS = ("", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety")
_IRREGULAR = {"one": "first", "two": "second", "three": "third", "five": "fifth", "eight": "eighth",
              "nine": "ninth", "twelve": "twelfth"}


def _cardinal(n: int) -> str:
    """``42`` -> ``forty-two`` (0 < n < 1000)."""
    hundreds, rest = divmod(n, 100)
    words = []
    if hundreds:
        words.append(f"{_UNITS[hundreds]} hundred")
    if rest:
        tens, unit = divmod(rest, 10)
        small = _UNITS[rest] if rest < 20 else _TENS[tens] + (f"-{_UNITS[unit]}" if unit else "")
        words.append(("and " if hundreds else "") + small)
    return " ".join(words)


def ordinal_word(n: int) -> str:
    """``1`` -> ``First``, ``11`` -> ``Eleventh``, ``23`` -> ``Twenty-third``: the paper's
    plan names (Table I) for any count of plans, one scheme throughout (1 <= n < 1000;
    beyond, ``1000th``)."""
    if not 0 < n < 1000:
        return f"{n}th"
    text = _cardinal(n)
    head, sep, last = text.rpartition("-") if "-" in text.rsplit(" ", 1)[-1] else text.rpartition(" ")
    if last in _IRREGULAR:
        last = _IRREGULAR[last]
    elif last.endswith("y"):
        last = last[:-1] + "ieth"
    else:
        last += "th"
    word = head + sep + last
    return word[0].upper() + word[1:]


def _label(i: int) -> str:
    return ordinal_word(i + 1)


def _route_label(route: list[int]) -> str:
    # The paper labels stations 1-based; -1 marks a plan made between stations.
    return "-".join("v" if s < 0 else str(s + 1) for s in route)


#: One cell of Table I: a label or route (str), a number, or None where there is none.
Cell = str | int | float | None


def table1_values(result: MissionResult) -> tuple[list[str], list[list[Cell]]]:
    """Header and rows of Table I as plain values (numbers stay numbers, SI units).

    Rows (first cell the label, then one cell per global plan, then the final
    resultant route): stations (1-based route, ``v`` = the vehicle's position),
    ``T_R`` [s], ``T_M`` [s], total value, number of stations, ``C_R``, CPU
    time [s] (of each plan; in the last column the planning CPU time of both
    layers), the run's wall-clock time [s] (last column only: wall-clock time
    is never reported as CPU time), reason, and the exact optimum with its relative gap when the
    exact reference ran.  Missing numbers are ``None``.
    """
    header = ["Global Path"] + [_label(p.index) for p in result.global_plans] + ["Final Resultant Global Path"]
    gp = result.global_plans
    rows: list[list[Cell]] = [
        ["Stations", *[_route_label(p.route) for p in gp], _route_label(result.visited_stations)],
        ["Time (T_R) (sec)", *[float(p.route_time) for p in gp], float(result.mission_time)],
        ["Existent Time (T_M) (sec)", *[float(p.available_time) for p in gp], float(result.budget)],
        ["Total Value of Stations", *[float(p.value) for p in gp], float(result.total_value)],
        ["Number of Stations", *[int(p.n_stations) for p in gp], len(result.visits)],
        ["Cost (C_R)", *[float(p.cost) for p in gp],
         None if result.final_cost is None else float(result.final_cost)],
        ["CPU Time (sec)", *[float(p.cpu_time) for p in gp], float(result.planning_cpu_time)],
        ["Wall-clock Time of the Run (sec)", *[None for _ in gp], float(result.wall_time)],
        ["Reason", *[p.reason for p in gp], result.message],
    ]
    if any(p.exact_value is not None for p in gp):
        rows.append(["Exact optimum", *[p.exact_value for p in gp], None])
        rows.append(["Exact gap", *[p.exact_gap for p in gp], None])
    return header, rows


def _display(label: str, v: Cell) -> str:
    """How Table I shows a value to a reader (thousands separators, fixed decimals)."""
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-"
    if isinstance(v, str):
        return v
    if label.startswith(("Time", "Existent")):
        return f"{v:,.0f}"
    if label.startswith(("Cost", "CPU", "Wall")):
        return f"{v:.3f}"
    return f"{v:g}"


def table1_rows(result: MissionResult) -> tuple[list[str], list[list[str]]]:
    """Header and rows of Table I formatted for reading (markdown and the console)."""
    header, values = table1_values(result)
    rows: list[list[str]] = []
    exact: list[Cell] | None = None
    for row in values:
        label = str(row[0])
        if label == "Exact optimum":
            exact = row[1:]
            continue
        if label == "Exact gap":
            assert exact is not None
            cells = ["-" if v is None else f"{v:g} ({100 * float(g or 0.0):.1f} %)"
                     for v, g in zip(exact, row[1:], strict=True)]
            rows.append(["Exact optimum (gap)", *cells])
            continue
        rows.append([label, *[_display(label, v) for v in row[1:]]])
    return header, rows


def table1_markdown(result: MissionResult) -> str:
    """Table I as a GitHub-flavoured markdown table."""
    header, rows = table1_rows(result)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def table1_csv(result: MissionResult) -> str:
    """Table I as CSV text: plain numbers (``.`` decimal point, no thousands separator,
    full precision; an empty cell where there is none), SI units as in the row labels."""
    header, rows = table1_values(result)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([_csv_cell(v) for v in row])
    return buf.getvalue()


def _csv_cell(v: Cell) -> str | int | float:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return ""
    return v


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

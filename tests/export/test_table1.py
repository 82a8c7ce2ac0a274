"""Table I files: the CSV carries plain numbers, formatting lives in the markdown and console."""

import csv
import io

import pytest

from uuvplan.report.table1 import table1_console, table1_csv, table1_markdown, write_table1


def _csv_rows(text):
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], {r[0]: r[1:] for r in rows[1:]}


def test_table1_csv_holds_plain_numbers(result, tmp_path):
    csv_path, md_path = write_table1(result, tmp_path)
    header, rows = _csv_rows(csv_path.read_text())
    gp = result.global_plans
    assert header[1:] == ["First", "Second", "Final Resultant Global Path"]
    # every numeric cell parses with float() and is the trace's value, unrounded
    assert [float(v) for v in rows["Time (T_R) (sec)"]] == [p.route_time for p in gp] + [result.mission_time]
    assert [float(v) for v in rows["Existent Time (T_M) (sec)"]] == [p.available_time for p in gp] + [result.budget]
    assert [float(v) for v in rows["Total Value of Stations"]] == [p.value for p in gp] + [result.total_value]
    assert [int(v) for v in rows["Number of Stations"]] == [p.n_stations for p in gp] + [len(result.visits)]
    assert [float(v) for v in rows["CPU Time (sec)"]] == [p.cpu_time for p in gp] + [result.planning_cpu_time]
    assert [float(v) for v in rows["Cost (C_R)"][:-1]] == [p.cost for p in gp]
    assert rows["Cost (C_R)"][-1] == ""  # the synthetic trace has no final cost
    assert rows["Stations"] == ["1-2-4-6", "2-3-5-6", "1-2-3-5-6"]
    assert "," not in "".join(c for label, r in rows.items() if label != "Stations" for c in r)
    # formatting for readers stays in the markdown and the console
    assert "9,000" in md_path.read_text() and "9,000" in table1_markdown(result)
    assert "9,000" in table1_console(result)


def test_table1_exact_rows_and_vehicle_node(result):
    result.global_plans[1].route = [-1, 2, 4, 5]
    result.global_plans[0].exact_value = 12.5
    result.global_plans[0].exact_gap = 0.04
    _, rows = _csv_rows(table1_csv(result))
    assert rows["Stations"][1] == "v-3-5-6"
    assert float(rows["Exact optimum"][0]) == 12.5 and float(rows["Exact gap"][0]) == pytest.approx(0.04)
    assert rows["Exact optimum"][1:] == ["", ""]
    assert "12.5 (4.0 %)" in table1_markdown(result) and "v-3-5-6" in table1_console(result)

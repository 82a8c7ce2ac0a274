"""Table II and Monte Carlo tables: statistics on known sets, files, the paper's numbers."""

from __future__ import annotations

import csv
import math

import pytest

from uuvplan.experiments.tables import (
    TABLE2_COLUMNS,
    column_stats,
    compare_with_paper,
    montecarlo_summary,
    paper_table2,
    table2,
    write_montecarlo,
    write_table2,
)

KEYS = [k for k, _, _ in TABLE2_COLUMNS]


def _rows(columns):
    n = len(columns[KEYS[0]])
    return [{"run": i, "success": True, **{k: columns[k][i] for k in KEYS}} for i in range(n)]


def test_column_stats_sample_std_and_standard_error():
    s = column_stats([1.0, 2.0, 3.0, 4.0])
    assert s.n == 4 and s.mean == 2.5
    assert s.std == pytest.approx(math.sqrt(5.0 / 3.0))  # sum of squares 5, ddof=1
    assert s.se == pytest.approx(math.sqrt(5.0 / 3.0) / 2.0)
    assert (s.minimum, s.median, s.maximum) == (1.0, 2.5, 4.0)
    assert column_stats([1.0, 2.0, 3.0, 4.0], ddof=0).std == pytest.approx(math.sqrt(1.25))


def test_column_stats_skips_missing_values_and_handles_tiny_sets():
    s = column_stats([2.0, None, float("nan"), 4.0, float("inf")])
    assert s.n == 2 and s.mean == 3.0 and s.std == pytest.approx(math.sqrt(2.0))
    one = column_stats([5.0])
    assert one.mean == 5.0 and math.isnan(one.std) and math.isnan(one.se)
    assert column_stats([]).n == 0


def test_table2_std_and_mean_se_rows_on_a_known_set(tmp_path):
    cols = {k: [1.0, 2.0, 3.0, 4.0] for k in KEYS}
    cols["residual_time"] = [10.0, 10.0, 10.0, 10.0]
    table = table2(_rows(cols))
    assert table.stats["total_cost"].std == pytest.approx(1.2909944)
    assert table.stats["total_cost"].se == pytest.approx(0.6454972)
    assert table.stats["residual_time"].std == 0.0
    write_table2(table, tmp_path)
    rows = list(csv.reader((tmp_path / "table2.csv").open()))
    assert rows[0] == ["trial", "success", *KEYS, "unused_battery", "hollow", "stations_left"]
    assert [r[0] for r in rows[1:]] == ["1", "2", "3", "4", "STD", "M", "SE"]
    std, mean, se = rows[5], rows[6], rows[7]
    i = 2 + KEYS.index("total_cost")
    assert float(std[i]) == pytest.approx(1.2909944)
    assert float(mean[i]) == 2.5 and float(se[i]) == pytest.approx(0.6454972)
    md = (tmp_path / "table2.md").read_text()
    assert "| STD |" in md and "| M ± SE | 2.50 ± 0.65 |" in md
    assert "4/4 successful missions" in md and "paper (n=30)" in md


def test_paper_table2_reproduces_the_papers_own_std_and_se():
    paper = paper_table2()
    assert len(paper.rows) == 30
    t = paper.stats["global_path_time"]
    assert t.mean == pytest.approx(14043.73, abs=0.01)
    assert t.std == pytest.approx(206.39, abs=0.01)  # the paper's STD row: ddof=1
    assert t.se == pytest.approx(37.6, abs=0.1)  # the paper's SE
    assert paper.stats["residual_time"].mean == pytest.approx(356.27, abs=0.01)
    assert paper.stats["global_replans"].mean == pytest.approx(4.1)
    assert paper.stats["total_value"].mean == pytest.approx(40.53, abs=0.01)
    assert paper.stats["total_cost"].std == pytest.approx(0.1562, abs=1e-3)
    assert paper.stats["cpu_time"].std == pytest.approx(44.354, abs=1e-3)
    assert paper.stats["cpu_time"].se == pytest.approx(8.09, abs=0.01)
    text = compare_with_paper(paper)
    assert "14043.73 ± 37.68" in text and "30/30" in text


def test_table_counts_runs_that_raised():
    cols = {k: [1.0, 2.0] for k in KEYS}
    table = table2(_rows(cols), n_runs=3)
    assert table.n_failed_runs == 1 and "2/3 successful missions, 0 flagged hollow, 1 runs raised" == table.summary()


def test_montecarlo_summary_csv_markdown_and_figure(tmp_path):
    rows = [
        {"run": i, "n_stations": 20 + i, "success": i != 2, "local_cost": 0.9 + 0.01 * i,
         "global_cost": 1.05, "mission_cost": 1.2 - 0.01 * i,
         "exact_gap": 0.01 * i if i < 3 else None}
        for i in range(6)
    ]  # fmt: skip
    summary = montecarlo_summary(rows, n_runs=7)
    assert summary.n_success == 5 and summary.n_failed_runs == 1 and summary.n_gap == 3
    assert summary.stats["local_cost"].mean == pytest.approx(0.925)
    assert summary.stats["exact_gap"].mean == pytest.approx(0.01)
    files = write_montecarlo(summary, tmp_path)
    assert [f.name for f in files] == ["montecarlo.csv", "montecarlo.md", "fig12_costs.png"]
    rows_csv = list(csv.DictReader((tmp_path / "montecarlo.csv").open()))
    assert (
        len(rows_csv) == 6 and rows_csv[3]["exact_gap"] == "" and rows_csv[0]["n_stations"] == "20"
    )
    assert (tmp_path / "fig12_costs.png").read_bytes()[:4] == b"\x89PNG"
    assert "5/6" in (tmp_path / "montecarlo.md").read_text()

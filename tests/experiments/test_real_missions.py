"""Real missions through the runner (slow: run with ``-m slow``)."""

from __future__ import annotations

import pytest

from uuvplan.experiments.protocols import experiment_params, run_montecarlo, run_trials

#: Measured times differ from run to run; everything else must be identical.
TIMING_KEYS = {"cpu_time", "wall_time"}


def _strip(records):
    return {
        r.index: {k: v for k, v in (r.result or {}).items() if k not in TIMING_KEYS}
        for r in records
    }


@pytest.mark.slow
def test_real_trials_identical_on_process_pool_and_dask(tmp_path):
    pytest.importorskip("distributed")
    params = experiment_params()
    pool = run_trials(2, 5, params=params, out=tmp_path / "pool", workers=2, progress=False)
    dask = run_trials(
        2, 5, params=params, out=tmp_path / "dask", scheduler="local:2", progress=False
    )
    assert not pool.experiment.failed_records, pool.experiment.failed_records
    assert _strip(pool.experiment.records) == _strip(dask.experiment.records)
    assert (tmp_path / "pool" / "table2.md").exists()


@pytest.mark.slow
def test_real_montecarlo_run_records_costs(tmp_path):
    out = run_montecarlo(1, 2, stations=(20, 22), out=tmp_path, workers=1, progress=False)
    assert not out.experiment.failed_records, out.experiment.failed_records
    (row,) = out.summary.rows
    assert 20 <= row["n_stations"] <= 22
    assert row["global_cost"] is not None and row["local_cost"] is not None

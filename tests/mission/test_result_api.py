"""The library API around a mission trace: ``MissionResult.to_dataframe``, the
mid-mission ``summary()`` and ``uuvplan.report.plot_mission``.

The frames are checked value by value against the trace of a real short mission and
against the raw ``mission.json`` parsed by the standard library (independent of the
dataclasses the frames are built from).
"""

from __future__ import annotations

import json
import math
import sys

import pytest

from uuvplan.errors import UuvplanError
from uuvplan.mission import Mission
from uuvplan.mission.result import MissionResult
from uuvplan.mission.tables import KINDS

pd = pytest.importorskip("pandas")


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """A short real mission flown leg by leg: (mission, the trace after one leg as saved
    then, final trace, the raw JSON of the saved final trace)."""
    from tests.mission.conftest import FAST, _small_scenario

    scenario = _small_scenario(network={"n_stations": 5, "start": 1, "goal": 5, "mean_lifetime": math.inf})
    mission = Mission(scenario, 3, options=FAST)
    mission.step()
    # Mission.result() shares the live record lists: keep the mid-mission trace as a file
    folder = tmp_path_factory.mktemp("trace")
    mission.result().save(folder / "mid.json")
    mid = MissionResult.load(folder / "mid.json")
    final = mission.run()
    final.save(folder / "mission.json")
    return mission, mid, final, json.loads((folder / "mission.json").read_text())


def _same(a, b) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(float(a), float(b), rel_tol=0, abs_tol=0) or (math.isnan(a) and math.isnan(b))
    return a == b


def test_legs_frame_is_the_leg_records(flown):
    _, _, result, raw = flown
    df = result.to_dataframe("legs")
    assert len(df) == len(result.legs) == len(raw["legs"]) >= 2
    for row, leg, rec in zip(df.itertuples(index=False), result.legs, raw["legs"], strict=True):
        assert row.actual_time == leg.actual_time == rec["actual_time"]
        assert row.expected_time == rec["expected_time"]
        assert (row.from_station, row.to_station) == (rec["from_station"], rec["to_station"])
        assert (row.t_start, row.t_end, row.outcome) == (rec["t_start"], rec["t_end"], rec["outcome"])
    # a leg's actual time is its span on the mission clock
    assert (df.t_end - df.t_start - df.actual_time).abs().max() < 1e-6
    assert df.actual_time.sum() == pytest.approx(sum(r["actual_time"] for r in raw["legs"]))


def test_trajectory_and_visits_frames(flown):
    _, _, result, raw = flown
    traj = result.to_dataframe("trajectory")
    assert list(traj.columns) == ["t", "x", "y", "z"]
    assert traj.to_numpy().tolist() == raw["trajectory"]
    visits = result.to_dataframe("visits")
    assert visits.station.tolist() == result.visited_stations == [v["station"] for v in raw["visits"]]
    assert visits[["x", "y", "z"]].to_numpy().tolist() == [v["position"] for v in raw["visits"]]
    assert visits.value.sum() == pytest.approx(raw["total_value"])


def test_global_plans_executed_and_stations_frames(flown):
    _, _, result, raw = flown
    plans = result.to_dataframe("global_plans")
    assert [list(r) for r in plans.route] == [p["route"] for p in raw["global_plans"]]
    assert plans.reason.iloc[0] == "initial" and "history" not in plans.columns
    assert plans.value.tolist() == [p["value"] for p in raw["global_plans"]]
    ex = result.to_dataframe("executed")
    assert set(ex.columns) == set(raw["executed"]) and len(ex) == len(raw["executed"]["t"])
    assert ex.surge.tolist() == raw["executed"]["surge"]
    st = result.to_dataframe("stations")
    assert len(st) == len(raw["stations"]["anchors"])
    assert st[["anchor_x", "anchor_y", "anchor_z"]].to_numpy().tolist() == raw["stations"]["anchors"]
    assert st.start.sum() == 1 and st.station[st.goal].item() == raw["stations"]["goal"]
    local = result.to_dataframe("local_plans")
    assert local.time.tolist() == [p["time"] for p in raw["local_plans"]]
    assert {f"penalty_{k}" for k in raw["local_plans"][0]["penalties"]} <= set(local.columns)


def test_loaded_trace_gives_the_same_frames(flown, tmp_path):
    _, _, result, raw = flown
    path = tmp_path / "m.json"
    path.write_text(json.dumps(raw))
    loaded = MissionResult.load(path)
    for kind in KINDS:
        a, b = result.to_dataframe(kind), loaded.to_dataframe(kind)
        assert list(a.columns) == list(b.columns), kind
        assert len(a) == len(b), kind
        pd.testing.assert_frame_equal(a.reset_index(drop=True), b.reset_index(drop=True), check_dtype=False,
                                      obj=kind)


def test_empty_records_give_frames_with_columns(flown):
    _, _, result, _ = flown
    assert not result.collisions
    df = result.to_dataframe("collisions")
    assert df.empty and {"t", "x", "y", "z", "kind"} <= set(df.columns)


def test_violations_frame(flown):
    _, _, result, _ = flown
    df = result.to_dataframe("violations")
    assert len(df) == len(result.violations)
    for row, v in zip(df.itertuples(index=False), result.violations, strict=True):
        assert (row.quantity, row.value, row.limit) == (v.quantity, v.value, v.limit)
        assert [row.x, row.y, row.z] == v.position


def test_unknown_kind_and_missing_pandas(flown, monkeypatch):
    _, _, result, _ = flown
    with pytest.raises(UuvplanError, match="unknown kind 'leg'; choose one of legs, visits"):
        result.to_dataframe("leg")
    monkeypatch.setitem(sys.modules, "pandas", None)  # `import pandas` raises ImportError
    with pytest.raises(UuvplanError) as err:
        result.to_dataframe("legs")
    assert "pip install pandas" in str(err.value) and "\n" not in str(err.value)


# -- summary mid-mission ------------------------------------------------------------------------
def test_summary_says_in_progress_mid_mission(flown, tmp_path):
    _, mid, final, raw = flown
    assert not mid.finished and not mid.success
    assert mid.verdict == "IN PROGRESS"
    assert mid.summary().startswith(f"IN PROGRESS after 1 leg (t = {mid.mission_time:.0f} s): ")
    assert "remaining time" in mid.summary() and f"visited {len(mid.visits)} stations" in mid.summary()
    assert len(mid.legs) == 1 and len(mid.visits) == 2  # the start and the first target
    # the finished mission
    assert final.finished and raw["finished"] is True
    assert not final.summary().startswith("IN PROGRESS") and "residual time" in final.summary()


def test_a_stopped_mission_and_older_traces(flown, tmp_path):
    import dataclasses

    _, mid, _, raw = flown
    stopped = dataclasses.replace(mid, message="stopped by --timeout 5 s after 1 leg")
    assert stopped.verdict == "STOPPED BEFORE THE END"
    assert "stopped by --timeout 5 s" in stopped.summary()
    old = {k: v for k, v in raw.items() if k != "finished"}  # written before the key existed
    path = tmp_path / "old.json"
    path.write_text(json.dumps(old))
    assert MissionResult.load(path).finished


def test_success_on_an_unfinished_trace_is_refused(flown, tmp_path):
    from uuvplan.errors import DataFormatError

    _, _, _, raw = flown
    if not raw["success"]:
        pytest.skip("the short mission did not succeed")
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({**raw, "finished": False}))
    with pytest.raises(DataFormatError, match="success"):
        MissionResult.load(path)


# -- figures -----------------------------------------------------------------------------------
def test_plot_mission_writes_the_figures(flown, tmp_path):
    from uuvplan.report import FIGURE_KINDS, plot_mission

    _, _, result, _ = flown
    # Fig. 10 needs no world (every figure, the maps too, is drawn in the slow test below)
    written = plot_mission(result, tmp_path / "figs", ["kinematics"], dpi=40)
    assert list(written) == ["kinematics"]
    assert [p.name for p in written.values()] == ["fig10_kinematics.png"]
    for p in written.values():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(UuvplanError, match="unknown figure 'fig9'"):
        plot_mission(result, tmp_path / "none", ["fig9"])
    with pytest.raises(UuvplanError, match="dpi"):
        plot_mission(result, tmp_path / "none", dpi=0)
    assert not (tmp_path / "none").exists()
    assert set(FIGURE_KINDS) == {"map", "kinematics", "convergence", "leg"}


@pytest.mark.slow
def test_plot_mission_rebuilds_the_world_for_the_maps(flown, tmp_path):
    from uuvplan.report import plot_mission

    raw = flown[3]
    path = tmp_path / "mission.json"
    path.write_text(json.dumps(raw))
    written = plot_mission(MissionResult.load(path), tmp_path / "figs", dpi=40)  # world from the trace
    assert [p.name for p in written.values()] == [
        "fig9_mission_map.png", "fig10_kinematics.png", "fig11_convergence.png", "fig8_leg_current.png"]
    assert all(p.stat().st_size > 1000 for p in written.values())


def test_mission_figures_returns_figures(flown):
    import matplotlib.pyplot as plt

    from uuvplan.report import mission_figures

    _, _, result, _ = flown
    figs = mission_figures(result, ["convergence"])
    try:
        assert list(figs) == ["convergence"]
        axes = figs["convergence"].axes
        assert axes and all(ax.get_xlabel() for ax in axes if ax.has_data())
    finally:
        for f in figs.values():
            plt.close(f)
    with pytest.raises(UuvplanError, match="unknown figure"):
        mission_figures(result, ["legs"])

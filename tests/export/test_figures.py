"""The report figures' content (not their pixels): scales, legends, markers, labels, dpi.

Map figures are built on one real default-scenario mission (``real_missions`` in
conftest.py, shared with the viewer and report tests); the rest on the synthetic trace
or synthetic experiment records.
"""

from __future__ import annotations

import dataclasses

import matplotlib
import numpy as np
import pytest
from matplotlib.collections import LineCollection, PolyCollection
from PIL import Image

from uuvplan.errors import ScenarioError
from uuvplan.experiments.tables import (
    PAPER_FIG12_RANGES,
    TABLE2_COLUMNS,
    montecarlo_summary,
    paper_table2,
    table2,
)
from uuvplan.report import figures
from uuvplan.report.experiment_figures import fig12_figure, plot_fig12, plot_table2, table2_figure
from uuvplan.report.mapplot import nice_length

matplotlib.use("Agg")
import matplotlib.pyplot as plt


@pytest.fixture
def mission(real_missions):
    _, result, world, limits = real_missions[0]
    return result, world, limits


def _legend_texts(fig):
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


def _secondary_labels(ax):
    """Tick labels of the lon/lat axes (secondary axes are child axes of the map)."""
    fig = ax.figure
    fig.canvas.draw()
    out = []
    for child in ax.child_axes:
        for axis, (lo, hi) in ((child.xaxis, child.get_xlim()), (child.yaxis, child.get_ylim())):
            lo, hi = min(lo, hi), max(lo, hi)
            for tick, lab in zip(axis.get_majorticklocs(), axis.get_majorticklabels(), strict=True):
                if lab.get_text() and lo - 1e-9 <= tick <= hi + 1e-9:  # ticks inside the map only
                    out.append(lab.get_text())
    return out


def test_mission_map_legend_geo_and_masked_streamlines(mission):
    result, world, _ = mission
    fig = figures.mission_map_figure(result, world)
    try:
        ax = fig.axes[0]
        texts = _legend_texts(fig)
        for want in ("obstacle at t =", "uncertainty circle", "visit order", "station number", "drift bound",
                     "start (station", "goal (station", "valid global path", "executed"):
            assert any(want in t for t in texts), (want, texts)
        # the legend is outside the map: its box lies below the axes
        fig.canvas.draw()
        leg_box = ax.get_legend().get_window_extent()
        assert leg_box.y1 <= ax.get_window_extent().y0 + 1
        # place name, lon/lat ticks of the shipped coast (anchor 148.78 E, 20.35 S)
        assert "Whitsunday" in ax.get_title() and "20.350°S" in ax.get_title()
        labels = _secondary_labels(ax)
        lons = [float(t[:-2]) for t in labels if t.endswith("°E")]
        lats = [-float(t[:-2]) for t in labels if t.endswith("°S")]
        assert len(lons) >= 3 and len(lats) >= 3
        # the map spans 10 km east and north of (148.78 E, 20.35 S): about 0.0958 degrees of
        # longitude (111.32 km * cos(lat) per degree) and 0.0904 of latitude (110.6 km per degree)
        assert 148.78 - 1e-3 <= min(lons) and max(lons) <= 148.78 + 10_000 / (111_320 * np.cos(np.radians(20.35))) + 1e-3
        assert -20.35 - 1e-3 <= min(lats) and max(lats) <= -20.35 + 10_000 / 110_600 + 1e-3
        # scale bar: a round length of about a fifth of the map
        bars = [a for a in ax.artists if hasattr(a, "uuvplan_length")]
        assert [b.uuvplan_length for b in bars] == [2000.0]
        # the current's snapshot time is on the colourbar
        assert any("current speed at t = 0 s" in a.get_ylabel() for a in fig.axes)
        # streamlines stop at the coast: (almost) no streamline vertex lies on land
        lines = [c for c in ax.collections if isinstance(c, LineCollection) and len(c.get_segments()) > 50]
        pts = np.vstack([seg for c in lines for seg in c.get_segments()])
        on_land = ~np.asarray(world.land.is_water(pts[:, 0], pts[:, 1]), bool)
        assert on_land.mean() < 0.02, on_land.mean()
    finally:
        plt.close(fig)


def test_leg_figure_marks_start_and_goal_and_names_stations(mission):
    result, world, _ = mission
    # a leg with a refinement from the vehicle's position (route node -1) as well as its plan
    leg = next(p.leg for p in result.local_plans if p.kind == "refine")
    fig = figures.leg_in_current_figure(result, world, leg)
    try:
        ax = fig.axes[0]
        by_gid = {c.get_gid(): c for c in ax.collections if c.get_gid()}
        first = next(p for p in result.local_plans if p.leg == leg)
        assert np.allclose(by_gid["leg-start"].get_offsets()[0], first.points[0][:2])
        assert np.allclose(by_gid["leg-goal"].get_offsets()[0], first.points[-1][:2])
        title = ax.get_title()
        assert f"station {first.to_station + 1}" in title and " v " not in title and "→ v" not in title
        texts = _legend_texts(fig)
        assert any(t.startswith("start: ") for t in texts) and any(t.startswith("goal: station") for t in texts)
    finally:
        plt.close(fig)
    # a plan made between stations is named as the vehicle's position, never "v"
    mid = dataclasses.replace(first, from_station=-1)
    plans = [mid if p is first else p for p in result.local_plans]
    fig = figures.leg_in_current_figure(dataclasses.replace(result, local_plans=plans), world, leg)
    try:
        assert "the vehicle's position →" in fig.axes[0].get_title()
    finally:
        plt.close(fig)


def test_kinematics_figure_has_leg_boundaries(mission):
    result, _, limits = mission
    fig = figures.kinematics_figure(result, limits)
    try:
        want = sorted({leg.t_start for leg in result.legs} | {max(leg.t_end for leg in result.legs)})
        for ax in fig.axes:
            xs = sorted(line.get_xdata()[0] for line in ax.get_lines() if line.get_gid() == "leg-boundary")
            assert np.allclose(xs, want)
        numbers = [t.get_text() for t in fig.axes[0].texts]
        assert numbers == [str(leg.index + 1) for leg in result.legs]
    finally:
        plt.close(fig)


def test_convergence_figure_log_axis_and_labels(mission):
    result, _, _ = mission
    fig = figures.convergence_figure(result)
    try:
        assert len(fig.axes) == 3
        for ax in fig.axes:
            assert ax.get_xscale() == "log"
            assert ax.get_ylabel()
            assert "generation" in ax.get_xlabel()
        # generation 1 is the initial population: no point at x = 0 on a log axis
        assert min(min(line.get_xdata()) for line in fig.axes[0].get_lines()) == 1
    finally:
        plt.close(fig)


def test_convergence_without_de_history_says_so(result):
    graph = dataclasses.replace(
        result,
        local_plans=[dataclasses.replace(p, method="graph", history=[]) for p in result.local_plans],
    )
    fig = figures.convergence_figure(graph)
    try:
        local, glob, whole = fig.axes
        assert [t.get_text() for t in local.texts] == ["graph planner: no DE history"]
        assert whole.texts and "graph planner: no DE history" in whole.texts[0].get_text()
        assert not local.get_lines()  # no empty axes pretending to hold curves
        assert local.get_ylabel() and glob.get_ylabel()
    finally:
        plt.close(fig)


@pytest.mark.parametrize("dpi", [None, 200])
def test_saved_png_carries_the_dpi(result, tmp_path, dpi):
    path = tmp_path / "f.png"
    kwargs = {} if dpi is None else {"dpi": dpi}
    figures.plot_convergence(result, path, **kwargs)
    want = figures.DEFAULT_DPI if dpi is None else dpi
    assert [round(v) for v in Image.open(path).info["dpi"]] == [want, want]


@pytest.mark.parametrize("bad", [0, -5, 2.5, "200", True, 5000, float("nan")])
def test_bad_dpi_is_a_scenario_error(result, tmp_path, bad):
    with pytest.raises(ScenarioError, match="dpi"):
        figures.plot_convergence(result, tmp_path / "f.png", dpi=bad)
    assert not (tmp_path / "f.png").exists()


def test_nice_length():
    assert [nice_length(v) for v in (2000.0, 2500.0, 999.0, 7.0, 0.3)] == [2000.0, 2000.0, 500.0, 5.0, 0.2]


# -- Fig. 12 and Table II --------------------------------------------------------------------------
def _mc_records(n=12):
    rng = np.random.default_rng(4)
    return [{"run": i, "n_stations": int(rng.integers(20, 51)), "success": i != 3,
             "local_cost": float(rng.uniform(0.9, 1.3)), "global_cost": float(rng.uniform(1.0, 1.1)),
             "mission_cost": float(rng.uniform(1.0, 1.4)), "total_value": float(rng.integers(40, 140)),
             "visited_stations": 10} for i in range(n)]


def test_fig12_no_paper_bands_no_joined_runs_and_station_count_panels(tmp_path):
    summary = montecarlo_summary(_mc_records())
    fig = fig12_figure(summary, paper_ranges=PAPER_FIG12_RANGES)
    dist, runs, value, cost = fig.axes[:4]
    # no band at any of the paper's ranges (its costs are normalised differently), and a note says so
    for coll in dist.collections:
        if isinstance(coll, PolyCollection):
            ys = np.vstack([p.vertices for p in coll.get_paths()])[:, 1]
            for lo, hi in PAPER_FIG12_RANGES.values():
                assert not (np.isclose(ys.min(), lo) and np.isclose(ys.max(), hi))
    assert "not drawn" in fig._supxlabel.get_text() and "0.49-0.51" in fig._supxlabel.get_text()
    # independent runs as points only
    assert runs.get_lines() == [] and len(runs.collections) == 3
    assert value.get_xlabel() == "number of stations" and "value" in value.get_ylabel()
    assert cost.get_xlabel() == "number of stations" and "cost" in cost.get_ylabel()
    x = np.concatenate([c.get_offsets()[:, 0] for c in value.collections])
    assert sorted(x) == sorted(r["n_stations"] for r in summary.rows)
    path = plot_fig12(summary, tmp_path / "fig12.png", dpi=40)
    assert [round(v) for v in Image.open(path).info["dpi"]] == [40, 40]


def test_table2_figure_one_panel_per_column(tmp_path):
    recs = [{"run": i, "success": True, **{k: float(i + 1) for k, _, _ in TABLE2_COLUMNS}} for i in range(4)]
    tab = table2(recs)
    fig = table2_figure(tab, paper=paper_table2())
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert [t.split("\n")[0] for t in titles] == [h for _, h, _ in TABLE2_COLUMNS]
    first = fig.axes[0]
    assert [t.get_text() for t in first.get_xticklabels()] == ["ours (n=4)", "paper (n=30)"]
    path = plot_table2(tab, tmp_path / "t2.png", dpi=20)  # ours alone
    assert round(Image.open(path).info["dpi"][0]) == 20  # PNG stores dots per metre, an integer

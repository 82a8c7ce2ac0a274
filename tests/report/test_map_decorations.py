"""Map ticks round in degrees, scale bars where nothing is drawn, Fig. 10 labels and marks
that hide nothing (issue 25, items 9-11).  Synthetic axes and the small saved trace: fast."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from uuvplan.mission import MissionResult
from uuvplan.mission.result import LegRecord, ViolationRecord
from uuvplan.report import figures
from uuvplan.report.mapplot import draw_lonlat_axes, draw_scale_bar, round_degree_ticks

SMALL = Path(__file__).resolve().parents[1] / "export" / "data" / "small_mission.json"


@pytest.mark.parametrize(("lo", "hi"), [(148.78, 148.8758), (15.78, 15.904), (-20.35, -20.2596), (0.0, 0.0004),
                                        (10.0, 13.7), (-3.1, 2.2)])
def test_round_degree_ticks_equal_and_exact(lo, hi):
    ticks, decimals = round_degree_ticks(lo, hi)
    assert 2 <= len(ticks) <= 7
    assert lo - 1e-9 <= ticks[0] and ticks[-1] <= hi + 1e-9
    labels = [f"{t:.{decimals}f}" for t in ticks]
    steps = np.diff([float(s) for s in labels])  # the labels as read: equal steps
    assert np.allclose(steps, steps[0], rtol=0, atol=1e-12)
    assert np.allclose([float(s) for s in labels], ticks, rtol=0, atol=1e-12)  # written exactly
    step = steps[0] / 10.0 ** np.floor(np.log10(steps[0]))
    assert round(step, 9) in (1.0, 2.0, 5.0)


def _map(points=()):
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.set_xlim(0, 10_000)
    ax.set_ylim(0, 10_000)
    ax.set_aspect("equal")
    if len(points):
        p = np.asarray(points, dtype=float)
        ax.scatter(p[:, 0], p[:, 1], s=20)
    return fig, ax


def test_lonlat_labels_read_equal_steps():
    fig, ax = _map()
    try:
        top, right = draw_lonlat_axes(ax, {"lon": 15.78, "lat": 43.63}, (0, 0, 10_000, 10_000))
        fig.canvas.draw()
        lons = [float(t.get_text()[:-2]) for t in top.xaxis.get_majorticklabels() if t.get_text()]
        lats = [float(t.get_text()[:-2]) for t in right.yaxis.get_majorticklabels() if t.get_text()]
        for vals in (lons, lats):
            assert len(vals) >= 3
            assert np.allclose(np.diff(vals), np.diff(vals)[0], atol=1e-9)
        assert lons[0] == pytest.approx(15.78) and np.diff(lons)[0] == pytest.approx(0.02)
    finally:
        plt.close(fig)


def test_scale_bar_goes_where_nothing_is_drawn():
    fig, ax = _map()
    try:
        assert draw_scale_bar(ax, (0, 0, 10_000, 10_000)).uuvplan_loc == "lower left"
    finally:
        plt.close(fig)
    # stations in the lower left (the chart run's 8 and 9): the bar moves, covering none
    pts = [(600, 400), (2000, 200), (1200, 900), (5000, 5000)]
    fig, ax = _map(pts)
    try:
        bar = draw_scale_bar(ax, (0, 0, 10_000, 10_000))
        assert bar.uuvplan_loc != "lower left"
        fig.canvas.draw()
        box = bar.get_window_extent(fig.canvas.get_renderer())
        screen = ax.transData.transform(np.asarray(pts, dtype=float))
        inside = (screen[:, 0] >= box.x0) & (screen[:, 0] <= box.x1) & (screen[:, 1] >= box.y0) \
            & (screen[:, 1] <= box.y1)
        assert not inside.any()
    finally:
        plt.close(fig)
    # a path along the bottom edge counts along its length, not only at its ends
    fig, ax = _map()
    try:
        ax.plot([100, 9900], [300, 300])
        assert draw_scale_bar(ax, (0, 0, 10_000, 10_000)).uuvplan_loc.startswith("upper")
    finally:
        plt.close(fig)


def _crowded() -> MissionResult:
    """The small trace with four legs left at t = 0 and a one-second sway violation."""
    r = MissionResult.load(SMALL)
    legs = [LegRecord(i, 0, i + 1, 0.0, 0.0, 100.0, 0.0, 0, False, "no-path") for i in range(4)]
    legs += [dataclasses.replace(leg, index=leg.index + 4) for leg in r.legs]
    short = ViolationRecord("sway", 300.0, 301.0, 0.55, 0.5, [0.0, 0.0, 0.0], 5)
    return dataclasses.replace(r, legs=legs, violations=[short])


def test_fig10_leg_numbers_do_not_overlap_and_short_violations_show():
    r = _crowded()
    fig = figures.kinematics_figure(r, None)
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        top = fig.axes[0]
        assert [t.get_text() for t in top.texts] == [str(leg.index + 1) for leg in r.legs]
        boxes = [t.get_window_extent(renderer) for t in top.texts]
        for i, a in enumerate(boxes):
            for b in boxes[i + 1:]:
                assert not a.overlaps(b), "leg numbers overlap"
        # the title stands above the highest row of numbers
        assert fig.axes[0].title.get_window_extent(renderer).y0 >= max(b.y1 for b in boxes) - 0.5
        sway = fig.axes[1]
        marks = [ln for ln in sway.get_lines() if ln.get_gid() == "flown-violation"]
        assert len(marks) == 1 and marks[0].get_xdata()[0] == pytest.approx(300.5)
        # the band is wide enough to see: at least 0.4 % of the time axis
        bands = list(sway.patches)
        assert bands and max(p.get_window_extent(renderer).width for p in bands) >= 0.004 * \
            sway.get_window_extent(renderer).width - 0.5
        assert not any(ln.get_gid() == "flown-violation" for ln in fig.axes[0].get_lines())
    finally:
        plt.close(fig)

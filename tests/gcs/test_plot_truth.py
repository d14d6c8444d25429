"""The pictures tell the truth (issue 24): the flown minimum in the separation legend is the
checked one, pairs get distinct colours however many vehicles fly, a holding vehicle's altitude is
drawn against time, a moving threat is drawn where it was when a vehicle came closest, and the
plan pictures show the threats.  Each expectation is computed here from the test's own data."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from planner import PlanResult, VehiclePlan, load_scenario, positions_at

from planner.replan_threat import Threat

from gcs.plots import plan as plan_plots, separation as separation_plots, tracks as track_plots
from gcs.plots.threats import closest_approach

from .test_plots import SCENARIO2, fake_tracks, hand_plan

@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENARIO2)

def _close(fig):
    import matplotlib.pyplot as plt

    plt.close(fig)

def _labels(fig):
    return [t.get_text() for leg in fig.legends for t in leg.get_texts()]

def test_flown_minimum_in_the_legend_is_up_to_the_last_arrival(scenario):
    plan = hand_plan(scenario)
    tracks = fake_tracks(plan, dt=0.5)
    T = max(v.arrival_s for v in plan.vehicles)
    # after the arrival UAV 1 drifts onto UAV 2's goal: closer than anything before
    a = tracks[1]
    late = a[:, 0] > T + 5
    a[late, 1:4] = tracks[2][late, 1:4] + [0.05, 0.0, 0.0]
    checked = a[:, 0] <= T
    want = np.linalg.norm(a[checked, 1:4] - tracks[2][checked, 1:4], axis=1).min()
    fig = separation_plots.fig_separation(scenario, plan, tracks=tracks, checked_until_s=T, samples=3000)
    try:
        lab = next(x for x in _labels(fig) if x.startswith("UAV 1 - UAV 2"))
        assert f"flown min {want:.2f} km (up to the last arrival)" in lab
        assert "flown min 0.05" not in lab
    finally:
        _close(fig)

def _star_plan(scenario, n: int) -> PlanResult:
    """``n`` straight paths from a circle of starts to their opposite points (they meet mid-way)."""
    vps = []
    for i in range(n):
        a = 2 * np.pi * i / n
        s = np.array([10 + 8 * np.cos(a), 10 + 8 * np.sin(a), 0.5])
        g = np.array([10 - 8 * np.cos(a), 10 - 8 * np.sin(a), 0.5 + 0.05 * i])
        p = np.array([s, g])
        L = float(np.linalg.norm(g - s))
        vps.append(VehiclePlan(i + 1, p, L, L, 20.0, 50.0 * L))
    return PlanResult(scenario.name, "mmaco-de", True, "hand-built", tuple(vps), 1, 1.0, 0.5, 0.0,
                      {v.sysid: [v.length_km] for v in vps}, 1, 0.1)

@pytest.mark.parametrize("n", [4, 6])
def test_pairs_have_distinct_colours_and_one_entry_each(scenario, n):
    plan = _star_plan(scenario, n)
    tracks = {v.sysid: np.column_stack([t := np.arange(0.0, v.arrival_s, 1.0), positions_at(v.path_km, 20.0, t)])
              for v in plan.vehicles}
    fig = separation_plots.fig_separation(scenario, plan, tracks=tracks, samples=400)
    try:
        pairs = list(itertools.combinations(range(1, n + 1), 2))
        lines = {ln.get_gid(): ln for ln in fig.axes[0].get_lines() if ln.get_gid()}
        coloured = [k for k in pairs if to_rgba(lines[f"plan {k[0]}-{k[1]}"].get_color()) != to_rgba("0.7")]
        assert len(coloured) == min(6, len(pairs))
        colours = {to_rgba(lines[f"plan {a}-{b}"].get_color()) for a, b in coloured}
        assert len(colours) == len(coloured)  # no colour repeated
        for a, b in pairs:  # flown and planned of a pair share its colour
            assert lines[f"track {a}-{b}"].get_color() == lines[f"plan {a}-{b}"].get_color()
        labels = _labels(fig)
        assert sum(x.startswith("UAV ") for x in labels) == len(coloured)  # one entry per pair
        if len(pairs) > 6:
            assert any(x.startswith(f"the {len(pairs) - 6} other pairs") for x in labels)
        assert len(labels) <= 14
    finally:
        _close(fig)

def test_holding_vehicle_altitude_is_against_time(scenario):
    plan = hand_plan(scenario)
    v = plan.vehicles[1]
    held = PlanResult(plan.scenario, plan.algorithm, True, "", tuple(
        VehiclePlan(x.sysid, x.path_km, x.length_km, x.straight_km, x.speed_m_s, x.arrival_s + (300.0 if x is v else 0),
                    start_delay_s=300.0 if x is v else 0.0, hold_vertex=1 if x is v else 0)
        for x in plan.vehicles), 3, 0.2, 0.0, 0.0, plan.history, 25, 0.1)
    vh = held.vehicle(v.sysid)
    t = np.arange(0.0, vh.arrival_s, 1.0)
    tracks = {vh.sysid: np.column_stack([t, positions_at(vh.path_km, vh.speed_m_s, t, 300.0, 1)])}
    fig = track_plots.fig_tracks(scenario, held, tracks)
    try:
        panel = fig.axes[1 + 1]
        dashed = [ln for ln in panel.get_lines() if ln.get_linestyle() == "--" and ln.get_color() == "black"]
        x = dashed[0].get_xdata()
        assert x.max() >= vh.arrival_s - 1  # the planned altitude runs to the arrival in time
        np.testing.assert_allclose(dashed[0].get_ydata(), positions_at(vh.path_km, vh.speed_m_s, x, 300.0, 1)[:, 2])
        assert "300 s hold circled" in panel.get_title(loc="left")
        assert panel.get_xlabel() == "" and fig.axes[-1].get_xlabel() == "time since its start (s)"
    finally:
        _close(fig)

def test_moving_threat_is_drawn_where_it_was_at_the_closest_approach(scenario):
    th = Threat("storm", 5.0, 0.0, 0.5, 2.0, known_s=100.0, velocity_km_s=(0.0, 0.01), until_s=2000.0)
    t = np.arange(0.0, 1500.0, 1.0)
    track = np.column_stack([t, np.full_like(t, 7.0), 0.01 * t, np.full_like(t, 0.5)])  # y = 0.01 t
    when, who, gap = closest_approach(th, {4: track})
    # the threat's centre is at y = 0.01 (t - 100): the vehicle is 1 km behind it in y, 2 km east
    d = np.hypot(2.0, 0.01 * t - 0.01 * (t - 100.0)) - 0.5
    assert who == 4 and gap == pytest.approx(d[t >= 100].min()) and when >= 100.0
    sc = scenario.replace(threats=(th,))
    plan = hand_plan(scenario)
    fig = track_plots.fig_tracks(sc, plan, {1: track})
    try:
        texts = [a.get_text() for a in fig.axes[0].texts]
        lab = next(x for x in texts if x.startswith("storm"))
        assert f"drawn at t = {when:.0f} s" in lab and "closest: UAV 1" in lab
        circle = next(p for p in fig.axes[0].patches if getattr(p, "get_radius", None) and p.get_radius() == 0.5)
        assert circle.center == pytest.approx(tuple(float(c) for c in th.centre_at(when)))
    finally:
        _close(fig)

def test_plan_pictures_show_the_threats(scenario):
    th = Threat("popup", 11.7, 11.7, 1.0, 2.0, known_s=420.0)
    sc = scenario.replace(threats=(th,))
    plan = hand_plan(scenario)
    for fig in (plan_plots.fig_top_view(sc, plan), plan_plots.fig_terrain_3d(sc, plan)):
        try:
            texts = [a.get_text() for ax in fig.axes for a in ax.texts]
            assert any(x.startswith("popup") and "known 420 s" in x for x in texts)
        finally:
            _close(fig)

def test_goals_and_starts_at_the_edge_are_not_clipped(scenario):
    plan = hand_plan(scenario)
    fig = plan_plots.fig_top_view(scenario, plan)
    try:
        ax = fig.axes[0]
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        ax0, ax1 = scenario.airspace.x_km
        assert x0 < ax0 and x1 > ax1 and y1 > scenario.airspace.y_km[1]  # a margin round the airspace
        goal_labels = [a for a in ax.texts if a.get_text() in {"1", "2", "3"} and a.get_bbox_patch() is not None]
        assert len(goal_labels) == 3
    finally:
        _close(fig)

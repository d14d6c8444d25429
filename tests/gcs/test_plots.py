"""Pictures: written headless, valid PNGs of the promised size, and the plotted data are the data."""
from __future__ import annotations

import itertools
import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planner import PlanResult, VehiclePlan, load_scenario
from planner import arc_lengths_km, positions_at, required_separation_km

from gcs.plots import base as plot_base, convergence
from gcs.plots import plan as plan_plots, separation as separation_plots, tracks as track_plots

ROOT = Path(__file__).resolve().parents[2]
SCENARIO2 = ROOT / "missions" / "paper_scenario2.toml"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENARIO2)


def hand_plan(scenario, *, iterations=25, replan=False) -> PlanResult:
    """Three bent 3D paths over scenario 2's terrain, flown to arrive together."""
    paths = []
    for i, v in enumerate(scenario.vehicles):
        s, g = np.array(v.start_km), np.array(v.goal_km)
        f = np.linspace(0.0, 1.0, 12)[:, None]
        p = s + f * (g - s)
        bend = np.sin(np.pi * f[:, 0])
        p[:, 0] += (1.5 - 1.5 * i) * bend
        ground = scenario.terrain.height_km(p[:, 0], p[:, 1])
        p[1:-1, 2] = np.maximum(p[1:-1, 2], ground[1:-1] + 0.15)
        paths.append(p)
    L = [float(arc_lengths_km(p)[-1]) for p in paths]
    T = max(L) / 20.0 * 1000.0
    vps = []
    hist = {}
    for v, p, l in zip(scenario.vehicles, paths, L):
        sp = l * 1000.0 / T
        vps.append(VehiclePlan(v.sysid, p, l, float(np.linalg.norm(np.subtract(v.goal_km, v.start_km))), sp, T))
        n = iterations * (2 if replan and v.sysid == 3 else 1)
        hist[v.sysid] = list(l + 5.0 * np.exp(-np.arange(n) / 4.0))
    return PlanResult(scenario.name, "mmaco-de", True, "hand-built", tuple(vps), 3, 0.2, 0.0, 0.0, hist, 25, 0.1)


@pytest.fixture(scope="module")
def plan(scenario):
    return hand_plan(scenario)


def png_size(path) -> tuple[int, int]:
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    assert head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def check_png(path, size):
    assert os.path.getsize(path) > 10_000  # a real picture, not an empty canvas
    assert png_size(path) == size
    import matplotlib.image

    img = matplotlib.image.imread(path)  # decodes the whole file: a truncated PNG fails here
    assert img.shape[:2] == (size[1], size[0])
    assert img[..., :3].std() > 0.05  # not a blank image


def test_backend_is_headless_without_display():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MPLBACKEND", "WAYLAND_DISPLAY")}
    out = subprocess.run([sys.executable, "-c", "import gcs.plots, matplotlib; print(matplotlib.get_backend())"],
                         env=env, capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip().lower() == "agg"


def test_each_picture_is_a_png_of_the_promised_size(scenario, plan, tmp_path):
    tracks = fake_tracks(plan)
    cases = [
        (plan_plots.plot_terrain_3d(scenario, plan, tmp_path / "a" / "t3d.png"), (1100, 800)),
        (plan_plots.plot_top_view(scenario, plan, tmp_path / "top.png"), (950, 800)),
        (plan_plots.plot_altitude_profiles(scenario, plan, tmp_path / "alt.png"), (1100, int(round(100 * (2.6 * 3 + 1.2))))),
        (convergence.plot_convergence(plan, tmp_path / "conv.png"), (1200, 600)),
        (convergence.plot_convergence_comparison({"ACO": plan, "MMACO-DE": plan}, tmp_path / "cmp.png"), (1200, 600)),
        (track_plots.plot_tracks(scenario, plan, tracks, tmp_path / "tracks.png"), (1500, 750)),
        (separation_plots.plot_separation(scenario, plan, tmp_path / "sep.png", tracks=tracks), (1200, 600)),
    ]
    for path, size in cases:
        assert isinstance(path, str) and os.path.exists(path)
        check_png(path, size)


def test_plot_plan_writes_the_plan_pictures(scenario, plan, tmp_path):
    out = plan_plots.plot_plan(scenario, plan, tmp_path / "pics")
    assert [os.path.basename(p) for p in out] == list(plan_plots.PLAN_PICTURES)
    for p in out:
        assert png_size(p)[0] >= 900


def test_plot_plan_single_vehicle_skips_separation(scenario, plan, tmp_path):
    one = PlanResult(plan.scenario, plan.algorithm, True, "", plan.vehicles[:1], 1, float("inf"), float("inf"), 0.0,
                     {1: plan.history[1]}, 25, 0.1)
    out = plan_plots.plot_plan(scenario, one, tmp_path)
    assert "separation.png" not in [os.path.basename(p) for p in out]
    with pytest.raises(ValueError, match="two vehicles"):
        separation_plots.fig_separation(scenario, one)


def _lines(fig):
    return {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}


def test_separation_plot_data_are_positions_at_distances(scenario, plan):
    import matplotlib.pyplot as plt

    fig = separation_plots.fig_separation(scenario, plan, samples=801)
    try:
        lines = _lines(fig)
        c = scenario.constraints
        T = max(v.arrival_s for v in plan.vehicles)
        t = lines["d_ss"].get_xdata()
        assert len(t) == 801 and t[0] == 0.0 and t[-1] >= T
        np.testing.assert_array_equal(
            lines["d_ss"].get_ydata(),
            required_separation_km(t, T, c.safe_distance_km, c.final_safe_distance_km, c.final_phase_fraction),
        )
        pairs = list(itertools.combinations([v.sysid for v in plan.vehicles], 2))
        assert {g for g in lines if g.startswith("plan ")} == {f"plan {a}-{b}" for a, b in pairs}
        for a, b in pairs:
            va, vb = plan.vehicle(a), plan.vehicle(b)
            want = np.linalg.norm(positions_at(va.path_km, va.speed_m_s, t) - positions_at(vb.path_km, vb.speed_m_s, t),
                                  axis=1)
            ln = lines[f"plan {a}-{b}"]
            np.testing.assert_allclose(ln.get_xdata(), t)
            np.testing.assert_allclose(ln.get_ydata(), want, rtol=0, atol=1e-12)
        # at t = 0 every pair is as far apart as the starts
        s = {v.sysid: np.array(scenario.vehicle(v.sysid).start_km) for v in plan.vehicles}
        np.testing.assert_allclose(lines["plan 1-2"].get_ydata()[0], np.linalg.norm(s[1] - s[2]), atol=1e-9)
    finally:
        plt.close(fig)


def fake_tracks(plan, dt=1.0, lag_s=0.0):
    out = {}
    for v in plan.vehicles:
        t = np.arange(0.0, v.arrival_s + 30.0, dt)
        out[v.sysid] = np.column_stack([t, positions_at(v.path_km, v.speed_m_s, t - lag_s)])
    return out


def test_separation_from_tracks_follows_the_tracks(scenario, plan):
    import matplotlib.pyplot as plt

    # tracks that fly the plan exactly: flown distances equal the planned ones (to interpolation)
    tracks = fake_tracks(plan, dt=0.5)
    fig = separation_plots.fig_separation(scenario, plan, tracks=tracks, samples=600)
    try:
        lines = _lines(fig)
        for a, b in itertools.combinations([1, 2, 3], 2):
            np.testing.assert_allclose(lines[f"track {a}-{b}"].get_ydata(), lines[f"plan {a}-{b}"].get_ydata(),
                                       atol=2e-3)
    finally:
        plt.close(fig)
    # a vehicle that starts 200 s late changes the flown separation, not the planned one
    late = dict(tracks)
    v1 = plan.vehicle(1)
    t = np.arange(0.0, v1.arrival_s + 230.0, 0.5)
    late[1] = np.column_stack([t, positions_at(v1.path_km, v1.speed_m_s, t - 200.0)])
    sep = separation_plots.track_separation_km(late, np.array([300.0]))
    p1 = positions_at(v1.path_km, v1.speed_m_s, [100.0])[0]
    p2 = positions_at(plan.vehicle(2).path_km, plan.vehicle(2).speed_m_s, [300.0])[0]
    assert sep[(1, 2)][0] == pytest.approx(np.linalg.norm(p1 - p2), abs=1e-3)


def test_track_shape_is_checked(scenario, plan):
    with pytest.raises(ValueError, match="sysid 2"):
        track_plots.fig_tracks(scenario, plan, {2: np.zeros((5, 3))})


def test_convergence_lines_are_the_history(scenario):
    import matplotlib.pyplot as plt

    p = hand_plan(scenario, replan=True)
    fig = convergence.fig_convergence(p, iterations_per_run=25)
    try:
        ax = fig.axes[0]
        data = [ln for ln in ax.get_lines() if ln.get_label().startswith("colony of UAV")]
        assert len(data) == 3
        for ln, (k, h) in zip(data, sorted(p.history.items())):
            # each colony's cost over its own straight-line bound: every bound is the line at 1
            np.testing.assert_allclose(ln.get_ydata(), np.asarray(h) / p.vehicle(k).straight_km)
            assert f"route {h[-1]:.2f} km / bound {p.vehicle(k).straight_km:.2f} km" in ln.get_label()
            assert f"path {p.vehicle(k).length_km:.2f} km" in ln.get_label()
            np.testing.assert_array_equal(ln.get_xdata(), np.arange(1, len(h) + 1))
        assert "(best colony)" in data[2].get_label()
        restarts = [ln for ln in ax.get_lines() if ln.get_label() == "separation re-plan starts"]
        assert len(restarts) == 1 and restarts[0].get_xdata()[0] == pytest.approx(25.5)
    finally:
        plt.close(fig)


def test_altitude_profile_samples_terrain_under_the_path(scenario, plan):
    v = plan.vehicles[0]
    prof = plan_plots.altitude_profile(scenario, v.path_km, step_km=0.1)
    s = arc_lengths_km(v.path_km)
    assert prof["s_km"][0] == 0.0 and prof["s_km"][-1] == pytest.approx(v.length_km)
    assert np.all(np.diff(prof["s_km"]) > 0) and np.max(np.diff(prof["s_km"])) <= 0.1 + 1e-9
    idx = np.searchsorted(prof["s_km"], s)  # every waypoint is a sample
    np.testing.assert_allclose(prof["s_km"][idx], s)
    np.testing.assert_allclose(prof["z_km"][idx], v.path_km[:, 2])
    np.testing.assert_allclose(prof["ground_km"][idx], scenario.terrain.height_km(v.path_km[:, 0], v.path_km[:, 1]))


def test_altitude_picture_flags_a_path_under_the_clearance(scenario, plan):
    import matplotlib.pyplot as plt

    v = plan.vehicles[0]
    low = v.path_km.copy()
    low[1:-1, 2] = scenario.terrain.height_km(low[1:-1, 0], low[1:-1, 1]) + 0.03  # 30 m: under 100 m
    high = []
    for w in plan.vehicles[1:]:  # 1.7 km is 200 m over the highest peak (1.5 km) everywhere
        q = w.path_km.copy()
        q[1:-1, 2] = 1.7
        high.append(VehiclePlan(w.sysid, q, w.length_km, w.straight_km, w.speed_m_s, w.arrival_s))
    bad = PlanResult(plan.scenario, plan.algorithm, True, "", (VehiclePlan(1, low, v.length_km, v.straight_km,
                     v.speed_m_s, v.arrival_s), *high), 3, 0.2, 0.0, 0.0, plan.history, 25, 0.1)
    fig = plan_plots.fig_altitude_profiles(scenario, bad)
    try:
        titles = [ax.get_title(loc="left") for ax in fig.axes]
        assert "UNDER CLEARANCE" in titles[0]
        assert "UNDER CLEARANCE" not in titles[1] and "UNDER CLEARANCE" not in titles[2]
    finally:
        plt.close(fig)


def test_contour_levels_are_round(scenario):
    lv = plot_base.contour_levels_km(0.0, 1.5, 10)
    assert lv[0] > 0 and lv[-1] <= 1.5
    np.testing.assert_allclose(np.diff(lv), np.diff(lv)[0])
    assert all(abs(x * 10 - round(x * 10)) < 1e-9 for x in lv)


def test_plot_plan_with_a_real_plan(scenario, tmp_path):
    import planner

    r = planner.plan(scenario)
    out = plan_plots.plot_plan(scenario, r, tmp_path)
    assert len(out) == 5
    check_png(out[0], (1100, 800))

"""Plan pictures read right: legends beside the curves, no-fly cylinders drawn so that a path's
relation to them shows (3-D: every path over the wall, lighter behind it, red crosses inside it;
top view: the outline over paths below the top).

Which piece is behind a cylinder is decided here from the geometry of the test's own paths (a
path on the far side of the cylinder from the viewer, one on the near side), not by the code that
draws them."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.patches import Circle
from mpl_toolkits.mplot3d.art3d import Line3D, Poly3DCollection

from planner import NoFly, PlanResult, VehiclePlan, load_scenario

from gcs.plots import base as plot_base, convergence, plan as plan_plots, separation as separation_plots

SCENARIO2 = Path(__file__).resolve().parents[2] / "missions" / "paper_scenario2.toml"
CYL = NoFly(x_km=10.0, y_km=10.0, radius_km=1.5, top_km=1.8)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENARIO2).replace(no_fly=(CYL,))


def _plan(scenario, paths: dict[int, np.ndarray], history=None) -> PlanResult:
    vps = []
    for s, p in paths.items():
        L = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        vps.append(VehiclePlan(s, p, L, L, 20.0, 50.0 * L))
    return PlanResult(scenario.name, "mmaco-de", True, "hand-built", tuple(vps), 1, 1.0, 0.5, 0.0,
                      history or {s: [30.0, 29.0] for s in paths}, 2, 0.1)


def _diagonal(c: float, z: float) -> np.ndarray:
    """The straight path x + y = c from (c - 14, 14) to (14, c - 14) at height z km."""
    return np.array([[c - 14.0, 14.0, z], [14.0, c - 14.0, z]])


def test_convergence_legends_do_not_cover_the_axes(scenario):
    hist = {1: list(np.linspace(40, 30, 25)), 2: list(np.linspace(35, 26, 25)), 3: list(np.linspace(30, 22, 25))}
    plan = _plan(scenario, {s: _diagonal(20.0 + 4 * s, 1.0) for s in hist}, history=hist)
    for fig in (convergence.fig_convergence(plan), convergence.fig_convergence_comparison({"A": plan, "B": plan})):
        fig.canvas.draw()
        ax = fig.axes[0]
        box, leg = ax.get_window_extent(), ax.get_legend().get_window_extent()
        assert leg.x0 >= box.x1, (leg, box)  # entirely to the right of the plotting area
        assert leg.x1 <= fig.bbox.x1 + 1  # and still inside the picture


def _lines_of(ax, color):
    return [ln for ln in ax.get_lines() if isinstance(ln, Line3D) and to_rgba(ln.get_color()) == to_rgba(color)
            and ln.get_linestyle() == "-"]


def test_3d_path_behind_a_cylinder_is_seen_through_its_wall(scenario):
    """Default view (azim -125 deg: the viewer is south-west): UAV 1 flies the far, north-east side
    of the cylinder at 0.5 km, UAV 2 the near, south-west side.  Every path is drawn in front of
    the wall (so nothing hides whether it passes through); the piece behind it is lighter."""
    plan = _plan(scenario, {1: _diagonal(24.0, 0.5), 2: _diagonal(16.0, 0.5)})
    fig = plan_plots.fig_terrain_3d(scenario, plan)
    ax = fig.axes[0]
    walls = [c for c in ax.collections if isinstance(c, Poly3DCollection) and c.zorder > 1]
    assert walls, "the cylinder is drawn"
    wall_z = max(c.zorder for c in walls)
    colors = plot_base.vehicle_colors(plan)

    def pieces(sysid):
        out = []
        for ln in _lines_of(ax, colors[sysid]):
            x, y, z = ln.get_data_3d()
            out.append((ln.zorder, ln.get_alpha() if ln.get_alpha() is not None else 1.0, np.column_stack([x, y, z])))
        return out

    # UAV 1: the point straight behind the cylinder's centre (12, 12) is lighter; its ends, whose
    # lines of sight miss the cylinder, are opaque; all of it over the wall
    far = pieces(1)
    assert min(z for z, _, _ in far) > wall_z
    behind = [a for _, a, p in far if np.min(np.hypot(p[:, 0] - 12.0, p[:, 1] - 12.0)) < 0.05]
    assert behind and max(behind) < 1.0
    ends = [a for _, a, p in far if np.min(np.hypot(p[:, 0] - 10.0, p[:, 1] - 14.0)) < 0.05]
    assert ends and min(ends) == 1.0
    near = pieces(2)
    assert near and min(z for z, _, _ in near) > wall_z and min(a for _, a, _ in near) == 1.0
    assert "no path enters one" in fig.texts[-1].get_text()
    plan_plots.plt.close(fig)


def test_3d_path_inside_a_cylinder_is_marked(scenario):
    """A path through the zone below its top gets red crosses there and the line says so."""
    through = np.array([[6.0, 10.0, 0.5], [14.0, 10.0, 0.5]])
    plan = _plan(scenario, {1: through, 2: _diagonal(16.0, 0.5)})
    fig = plan_plots.fig_terrain_3d(scenario, plan)
    ax = fig.axes[0]
    crosses = [c for c in ax.collections if c.get_offsets is not None and len(c.get_offsets()) > 2
               and to_rgba(c.get_facecolor()[0]) == to_rgba("red")]
    assert crosses
    xs = np.asarray(crosses[0]._offsets3d[0])
    assert xs.min() >= 10.0 - CYL.radius_km - 0.06 and xs.max() <= 10.0 + CYL.radius_km + 0.06
    assert "UAV 1 is INSIDE one" in fig.texts[-1].get_text()
    plan_plots.plt.close(fig)


def test_top_view_zone_outline_over_paths_below_its_top(scenario):
    """UAV 1 grazes the zone below its top: the outline is drawn over it; UAV 2 crosses above the
    top (1.9 > 1.8 km): its piece over the zone is drawn over the outline."""
    graze = _diagonal(20.0 + 1.5 * math.sqrt(2) + 0.01, 0.5)  # 7 m outside the circle
    over = np.array([[10.0, 6.0, 1.9], [10.0, 14.0, 1.9]])
    plan = _plan(scenario, {1: graze, 2: over})
    fig = plan_plots.fig_top_view(scenario, plan)
    ax = fig.axes[0]
    outline = [p for p in ax.patches if not p.get_fill() and isinstance(p, Circle)]
    assert len(outline) == 1
    oz = outline[0].zorder
    colors = plot_base.vehicle_colors(plan)
    mine = lambda s: [ln for ln in ax.get_lines() if to_rgba(ln.get_color()) == to_rgba(colors[s])  # noqa: E731
                      and ln.get_linestyle() == "-" and len(ln.get_xdata()) > 1]  # path lines, not markers
    assert max(ln.zorder for ln in mine(1)) < oz
    inside = [ln for ln in mine(2) if np.max(np.abs(np.asarray(ln.get_ydata()) - 10.0)) <= CYL.radius_km + 0.1]
    assert inside and min(ln.zorder for ln in inside) > oz
    plan_plots.plt.close(fig)


def test_planned_separation_holds_the_start_delays():
    """separation.png's planned curves fly each plan as planned, start delays included: on the
    golden plan of scenario 2 (UAV 2 waits at the top of its take-off) the pictured distances are
    the independent checker's positions', and the smallest is the checker's minimum."""
    root = Path(__file__).resolve().parents[2]
    from bench.oracle import checker

    plan = PlanResult.load(root / "missions" / "paper_scenario2" / "plan.json")
    sc = load_scenario(SCENARIO2)
    vs = plan.vehicles
    t = np.linspace(0.0, max(v.arrival_s for v in vs), 4001)
    got = separation_plots.plan_separation_km(plan, t)
    paths = [np.asarray(v.path_km) for v in vs]
    for i, j in [(0, 1), (0, 2), (1, 2)]:
        pa = checker._pos(paths[i], vs[i].ground_speeds_m_s(), t, vs[i].start_delay_s, vs[i].hold_vertex)[0]
        pb = checker._pos(paths[j], vs[j].ground_speeds_m_s(), t, vs[j].start_delay_s, vs[j].hold_vertex)[0]
        assert np.allclose(got[(vs[i].sysid, vs[j].sysid)], np.linalg.norm(pa - pb, axis=1), atol=1e-9)
    dmin, _, _ = checker.separation(sc, *checker.plan_motion(sc, plan)[0])
    assert min(d.min() for d in got.values()) >= dmin - 1e-6

"""The pictures of a plan (``gcs plan`` writes them): the paths over the terrain in 3-D, the top
view, each vehicle's altitude over the terrain under it, and :func:`plot_plan`, which writes those
with the convergence (:mod:`gcs.plots.convergence`) and separation (:mod:`gcs.plots.separation`)
pictures.

Each picture has two forms:

* ``fig_*(...) -> matplotlib.figure.Figure``: the figure, for notebooks and for tests that
  look at the plotted data;
* ``plot_*(..., path) -> str``: writes one PNG of a fixed pixel size (``figsize * dpi``, no
  tight cropping) and returns its path.

Units: positions in km in the scenario's local frame (x east, y north, z up above the datum,
i.e. the origin's altitude), times in s, speeds in m/s, like the rest of the project.
"""
from __future__ import annotations

import os

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from planner import arc_lengths_km

from .base import (DPI, SIZE_3D, SIZE_TOP, TERRAIN_CMAP, contour_levels_km, draw_start_goal, draw_top, label_goals,
                   plan_title, resample_path, save_png, start_goal_handles, terrain_grid, vehicle_colors,
                   vehicle_label)
from .convergence import plot_convergence
from .depth import hidden_by_cylinders, inside_cylinders, over_cylinders, runs, view_direction_km, zone_check_text
from .separation import plot_separation
from .threats import draw_threats

# ------------------------------------------------------------------------------ 3D terrain


def fig_terrain_3d(scenario, plan, *, elev: float = 32.0, azim: float = -125.0, title: str | None = None):
    """Terrain surface with every UAV's path (the paper's figures 6, 8 and 10).

    Axes in km; z is km above the datum, the vertical axis exaggerated so the relief reads.
    Each path is coloured and labelled with its sysid; starts are circles, goals stars.  No-fly
    cylinders are translucent red with their rims drawn; every path is drawn in front of them,
    lighter where a cylinder stands between it and the viewer (seen through it), with red
    crosses where it is inside one; a line under the title says how close the paths come.
    Threats (unknown to the plan) are purple rings at ``known_s``.
    """
    X, Y, Z = terrain_grid(scenario, 90)
    colors = vehicle_colors(plan)
    fig = plt.figure(figsize=SIZE_3D, dpi=DPI, layout="constrained")
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    zmax = scenario.airspace.z_max_km
    surf = ax.plot_surface(
        X, Y, Z, cmap=TERRAIN_CMAP, vmin=0.0, vmax=max(Z.max(), 1e-9),
        rstride=1, cstride=1, linewidth=0, antialiased=True, alpha=0.85, zorder=1,
    )
    _draw_cylinders_3d(ax, scenario)
    dx = scenario.airspace.x_km[1] - scenario.airspace.x_km[0]
    dy = scenario.airspace.y_km[1] - scenario.airspace.y_km[0]
    aspect = (dx, dy, 0.35 * max(dx, dy))
    eye = view_direction_km(elev, azim, aspect, (dx, dy, zmax))
    dense = {}
    for v in plan.vehicles:
        p = np.asarray(v.path_km)
        dense[v.sysid] = _draw_path_3d(ax, scenario, v, p, colors[v.sysid], eye, plan)
    label_goals_3d(ax, plan, colors, zmax)
    ax.set_xlim(*scenario.airspace.x_km)
    ax.set_ylim(*scenario.airspace.y_km)
    ax.set_zlim(0.0, zmax)
    ax.set_xlabel("x, east (km)")
    ax.set_ylabel("y, north (km)")
    ax.set_zlabel("altitude above datum (km)")
    ax.set_box_aspect(aspect)
    ax.view_init(elev=elev, azim=azim)
    cb = fig.colorbar(surf, ax=ax, shrink=0.55, pad=0.02)
    cb.set_label("terrain height (km above datum)")
    handles, _ = ax.get_legend_handles_labels()
    extra = [Line2D([], [], color="gray", ls=":", lw=1.2, label="ground track (on the terrain)")]
    if scenario.no_fly:
        extra += [Patch(facecolor=(1, 0, 0, 0.2), edgecolor="red", label="no-fly zone (ground to its top)"),
                  Line2D([], [], color="gray", lw=2.5, alpha=0.4, label="path behind a zone (seen through it)"),
                  Line2D([], [], color="red", marker="x", ls="none", label="path INSIDE a zone")]
    if scenario.threats:
        extra.append(Line2D([], [], color="purple", ls="--", lw=1.2, label="threat at known_s (not known to the plan)"))
    ax.legend(handles=handles + start_goal_handles() + extra, loc="upper left", fontsize=8)
    text, ok = zone_check_text(dense, scenario.no_fly)
    fig.suptitle(title or plan_title(plan, "paths over the terrain"))
    fig.text(0.5, 0.01, text + "; heights km above the datum, distances km", ha="center",
             color="darkgreen" if ok else "red", fontsize=9)
    return fig


def _draw_cylinders_3d(ax, scenario) -> None:
    """No-fly cylinders (translucent walls, red rims at the ground and the top) and threats at
    their known_s (purple dashed rims): both from the ground up to their top."""
    th = np.linspace(0, 2 * np.pi, 60)
    for nf in scenario.no_fly:
        TH, HZ = np.meshgrid(th, np.linspace(0, nf.top_km, 2))
        ax.plot_surface(nf.x_km + nf.radius_km * np.cos(TH), nf.y_km + nf.radius_km * np.sin(TH), HZ,
                        color="red", alpha=0.16, linewidth=0, zorder=2)
        for z in (0.0, nf.top_km):
            ax.plot(nf.x_km + nf.radius_km * np.cos(th), nf.y_km + nf.radius_km * np.sin(th), np.full_like(th, z),
                    color="red", lw=1.0, alpha=0.8, zorder=2.5)
    for t in scenario.threats:
        x, y = (float(v) for v in t.centre_at(t.known_s))
        TH, HZ = np.meshgrid(th, np.linspace(0, t.top_km, 2))
        ax.plot_surface(x + t.radius_km * np.cos(TH), y + t.radius_km * np.sin(TH), HZ, color="purple", alpha=0.1,
                        linewidth=0, zorder=2)
        for z in (0.0, t.top_km):
            ax.plot(x + t.radius_km * np.cos(th), y + t.radius_km * np.sin(th), np.full_like(th, z),
                    color="purple", lw=1.2, ls="--", zorder=2.5)
        ax.text(x, y, t.top_km + 0.03, f"{t.ident} (known {t.known_s:g} s)", color="purple", fontsize=8, zorder=7,
                bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.85))


def _draw_path_3d(ax, scenario, v, p, c, eye, plan) -> np.ndarray:
    """One path in 3-D over its ground track, lighter where a cylinder is between it and the
    viewer, red crosses where it is inside one; returns its points every 50 m (km)."""
    r, g = resample_path(p, 0.1)
    g[:, 2] = scenario.terrain.height_km(g[:, 0], g[:, 1])
    ax.plot(g[:, 0], g[:, 1], g[:, 2], color=c, lw=1.2, ls=":", alpha=0.9, zorder=3)
    _, q = resample_path(p, 0.05)
    for k, (run, hidden) in enumerate(runs(q, hidden_by_cylinders(q, scenario.no_fly, eye))):
        alpha = 0.4 if hidden else 1.0
        ax.plot(run[:, 0], run[:, 1], run[:, 2], color="white", lw=4.5, alpha=alpha, zorder=4,
                solid_capstyle="round")
        ax.plot(run[:, 0], run[:, 1], run[:, 2], color=c, lw=2.5, alpha=alpha, zorder=5,
                label=f"{vehicle_label(plan, v.sysid)}: {v.length_km:.2f} km" if k == 0 else None)
    bad = inside_cylinders(q, scenario.no_fly)
    if bad.any():
        ax.scatter(q[bad, 0], q[bad, 1], q[bad, 2], marker="x", color="red", s=25, zorder=6, depthshade=False)
    ax.scatter(*p[0], s=60, marker="o", color=c, edgecolor="black", zorder=6, depthshade=False)
    ax.scatter(*p[-1], s=110, marker="*", color=c, edgecolor="black", zorder=6, depthshade=False)
    ax.text(p[0, 0], p[0, 1], p[0, 2] + 0.08 * scenario.airspace.z_max_km, f" {v.sysid}", color="black",
            fontsize=10, fontweight="bold", zorder=7)
    return q


def label_goals_3d(ax, plan, colors, zmax: float) -> None:
    """Goal sysids above the stars, stacked upward where goals are within 1 km of each other."""
    placed: list[np.ndarray] = []
    for v in plan.vehicles:
        g = np.asarray(v.path_km[-1], float)
        k = sum(1 for q in placed if np.hypot(*(q[:2] - g[:2])) <= 1.0)
        placed.append(g)
        ax.text(g[0], g[1], g[2] + (0.06 + 0.07 * k) * zmax, f"{v.sysid}", color=colors[v.sysid], fontsize=9,
                fontweight="bold", zorder=7, ha="center")


def plot_terrain_3d(scenario, plan, path, **kw) -> str:
    """Write :func:`fig_terrain_3d` as a PNG (1100 x 800 px); returns the path."""
    return save_png(fig_terrain_3d(scenario, plan, **kw), path)


# -------------------------------------------------------------------------------- top view


def fig_top_view(scenario, plan, *, title: str | None = None):
    """Top view: terrain contours labelled in km above the datum, no-fly zones, threats (at
    known_s, not known to the plan), paths with their waypoints, starts and goals.

    Axes in km (equal scale), the airspace's edge a thin grey frame with a margin around it so
    markers at the edge are whole.  Waypoints are the small dots on each path.  The legend is
    under the map, never over the terrain; the line under it says how close the paths come to
    the no-fly zones.
    """
    colors = vehicle_colors(plan)
    fig, ax = plt.subplots(figsize=SIZE_TOP, dpi=DPI, layout="constrained")
    cf = draw_top(ax, scenario)
    dense = {}
    for v in plan.vehicles:
        p = np.asarray(v.path_km)
        c = colors[v.sysid]
        ax.plot(p[:, 0], p[:, 1], color="white", lw=4, zorder=4)
        ax.plot(p[:, 0], p[:, 1], color=c, lw=2.2, marker=".", ms=5, zorder=5,
                label=f"{vehicle_label(plan, v.sysid)}: {v.length_km:.2f} km, {v.speed_m_s:.1f} m/s")
        _, q = resample_path(p, 0.02)
        dense[v.sysid] = q
        for run, over in runs(q, over_cylinders(q, scenario.no_fly)):
            if over:  # above a zone's top: drawn over its outline too
                ax.plot(run[:, 0], run[:, 1], color="white", lw=4, zorder=5.6)
                ax.plot(run[:, 0], run[:, 1], color=c, lw=2.2, zorder=5.7)
        draw_start_goal(ax, p, c)
        ax.annotate(f"{v.sysid}", p[0, :2], xytext=(6, 4), textcoords="offset points", fontsize=10,
                    fontweight="bold", zorder=7)
    label_goals(ax, {v.sysid: v.path_km[-1] for v in plan.vehicles}, colors)
    draw_threats(ax, scenario, planned=True)
    cb = fig.colorbar(cf, ax=ax, shrink=0.8, ticks=contour_levels_km(-1e-9, cf.levels[-1], 10))
    cb.set_label("terrain height (km above datum)")
    handles, _ = ax.get_legend_handles_labels()
    fig.legend(handles=handles + start_goal_handles(), loc="outside lower center", ncol=3, fontsize=8,
               frameon=False, title=zone_check_text(dense, scenario.no_fly)[0], title_fontsize=8)
    ax.set_title(title or plan_title(plan, "top view"))
    return fig


def plot_top_view(scenario, plan, path, **kw) -> str:
    """Write :func:`fig_top_view` as a PNG (950 x 800 px); returns the path."""
    return save_png(fig_top_view(scenario, plan, **kw), path)


# ----------------------------------------------------------------------- altitude profiles


def altitude_profile(scenario, path_km, step_km: float = 0.05) -> dict[str, np.ndarray]:
    """Altitude along a path: ``s_km`` (distance flown, km), ``z_km`` (path altitude, km above
    datum) and ``ground_km`` (terrain height under the path, km above datum), sampled every
    ``step_km`` and at every waypoint."""
    s, pts = resample_path(path_km, step_km)
    ground = np.asarray(scenario.terrain.height_km(pts[:, 0], pts[:, 1]), dtype=float)
    return {"s_km": s, "z_km": pts[:, 2], "ground_km": ground}


def fig_altitude_profiles(scenario, plan, *, title: str | None = None):
    """One panel per UAV: path altitude vs distance flown over the terrain profile under it,
    the clearance line (terrain + clearance) and the ceiling z_max.  Heights in km above datum.

    The take-off and landing legs (first and last segment) may be under the clearance line;
    the panel title gives the lowest height above the terrain on the legs in between (m).
    """
    colors = vehicle_colors(plan)
    n = len(plan.vehicles)
    clr = scenario.constraints.clearance_km
    zmax = scenario.airspace.z_max_km
    fig, axes = plt.subplots(n, 1, figsize=(11.0, 2.6 * n + 1.2), dpi=DPI, layout="constrained",
                             sharex=True, squeeze=False)
    for ax, v in zip(axes[:, 0], plan.vehicles):
        prof = altitude_profile(scenario, v.path_km)
        s, z, g = prof["s_km"], prof["z_km"], prof["ground_km"]
        c = colors[v.sysid]
        ax.fill_between(s, 0.0, g, color="tan", alpha=0.8)
        ax.plot(s, g + clr, color="saddlebrown", ls="--", lw=1)
        ax.axhline(zmax, color="red", ls="-.", lw=1.2)
        ax.plot(s, z, color=c, lw=2.2, label=f"{vehicle_label(plan, v.sysid)}")
        sv = arc_lengths_km(np.asarray(v.path_km))
        ax.plot(sv, np.asarray(v.path_km)[:, 2], ls="none", marker="o", ms=3.5, color=c, mec="black", mew=0.5)
        inner = (s >= sv[1]) & (s <= sv[-2]) if len(sv) > 3 else np.ones_like(s, dtype=bool)
        agl = z - g
        if inner.any():
            i = np.flatnonzero(inner)[np.argmin(agl[inner])]
            ok = agl[i] >= clr - 1e-9
            ax.plot(s[i], z[i], marker="v", ms=9, color="green" if ok else "red", mec="black", ls="none")
            extra = f"; lowest {1000 * agl[i]:.0f} m above terrain at {s[i]:.1f} km" + ("" if ok else " (UNDER CLEARANCE)")
        else:
            extra = ""
        ax.set_title(f"{vehicle_label(plan, v.sysid)}: {v.length_km:.2f} km flown (straight line {v.straight_km:.2f} km)"
                     f"{extra}", fontsize=10, loc="left", color=c, fontweight="bold")
        ax.set_ylim(0.0, zmax * 1.08)
        ax.set_ylabel("altitude above\ndatum (km)")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("distance flown along the path (km)")
    fig.legend(handles=[
        Line2D([], [], color="gray", lw=2.2, marker="o", ms=3.5, mec="black", mew=0.5,
               label="path altitude, waypoints (UAV colour)"),
        Patch(color="tan", label="terrain under the path"),
        Line2D([], [], color="saddlebrown", ls="--", lw=1, label=f"clearance line: terrain + {1000 * clr:.0f} m"),
        Line2D([], [], color="red", ls="-.", lw=1.2, label=f"ceiling z_max = {zmax:g} km"),
        Line2D([], [], color="green", marker="v", ms=9, mec="black", ls="none",
               label="lowest point above terrain (red: under clearance)"),
    ], loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(title or plan_title(plan, "altitude profiles"))
    return fig


def plot_altitude_profiles(scenario, plan, path, **kw) -> str:
    """Write :func:`fig_altitude_profiles` as a PNG (1100 x (260 N + 100) px); returns the path."""
    return save_png(fig_altitude_profiles(scenario, plan, **kw), path)


# ---------------------------------------------------------------------------- convenience

PLAN_PICTURES = ("terrain_3d.png", "top_view.png", "altitude.png", "convergence.png", "separation.png")


def plot_plan(scenario, plan, out_dir) -> list[str]:
    """Write the pictures of one plan into ``out_dir``; returns their paths.

    ``terrain_3d.png``, ``top_view.png``, ``altitude.png``, ``convergence.png`` (when the plan
    has a history) and ``separation.png`` (when there are at least two vehicles).
    """
    out_dir = os.fspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    j = lambda name: os.path.join(out_dir, name)  # noqa: E731
    out = [
        plot_terrain_3d(scenario, plan, j("terrain_3d.png")),
        plot_top_view(scenario, plan, j("top_view.png")),
        plot_altitude_profiles(scenario, plan, j("altitude.png")),
    ]
    if plan.history:
        out.append(plot_convergence(plan, j("convergence.png"), iterations_per_run=scenario.algorithm.iterations))
    if len(plan.vehicles) >= 2:
        out.append(plot_separation(scenario, plan, j("separation.png")))
    return out

"""Pictures of a plan (matplotlib, headless Agg backend); the convergence ones are in
:mod:`gcs.convergence_plots`, a replay's in :mod:`gcs.replay_plots`.

Plotting lives here and never inside the planner.  Each picture has two forms:

* ``fig_*(...) -> matplotlib.figure.Figure``: the figure, for notebooks and for tests that
  look at the plotted data;
* ``plot_*(..., path) -> str``: writes one PNG of a fixed pixel size (``figsize * dpi``, no
  tight cropping) and returns its path.

Units: positions in km in the scenario's local frame (x east, y north, z up above the datum,
i.e. the origin's altitude), times in s, speeds in m/s, like the rest of the project.
Replayed tracks are ``{sysid: array}`` with columns ``t_s, x_km, y_km, z_km``.
"""
from __future__ import annotations

import math
import os

import matplotlib

matplotlib.use("Agg")  # headless: no display is needed or wanted

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Patch  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from planner.cooperation import arc_lengths_km  # noqa: E402

from .plot_depth import hidden_by_cylinders, over_cylinders, runs, view_direction_km  # noqa: E402

DPI = 100
SIZE_3D = (11.0, 8.0)  # inches; 1100 x 800 px at DPI
SIZE_TOP = (9.5, 8.0)
SIZE_WIDE = (12.0, 6.0)

_PALETTE = plt.get_cmap("tab10").colors
LEGEND_OUTSIDE = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=9)
# matplotlib's "terrain" map without its sea-blue lower quarter: height 0 is green lowland
TERRAIN_CMAP = matplotlib.colors.LinearSegmentedColormap.from_list(
    "land", plt.get_cmap("terrain")(np.linspace(0.25, 1.0, 256))
)


# --------------------------------------------------------------------------------- helpers


def vehicle_colors(plan) -> dict[int, tuple]:
    """One fixed colour per sysid (tab10, in the order of ``plan.vehicles``)."""
    return {v.sysid: _PALETTE[i % len(_PALETTE)] for i, v in enumerate(plan.vehicles)}


def _label(plan, sysid: int) -> str:
    best = " (best colony)" if plan.best_sysid is not None and sysid == plan.best_sysid else ""
    return f"UAV {sysid}{best}"


def _grid(scenario, n: int = 120):
    """A regular (n x n) sample of the terrain over the airspace: X, Y, Z in km."""
    xs = np.linspace(*scenario.airspace.x_km, n)
    ys = np.linspace(*scenario.airspace.y_km, n)
    X, Y = np.meshgrid(xs, ys)
    return X, Y, np.asarray(scenario.terrain.height_km(X, Y), dtype=float)


def resample_path(path_km: np.ndarray, step_km: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step_km`` (km) along a polyline, vertices kept.

    Returns ``(s_km, points_km)``: the distance flown (3D arc length, km) at each point and the
    (M, 3) points.  Used to draw the terrain under a path between its waypoints.
    """
    p = np.asarray(path_km, dtype=float)
    s = arc_lengths_km(p)
    n = max(2, int(math.ceil(s[-1] / step_km)) + 1)
    ss = np.union1d(np.linspace(0.0, s[-1], n), s)
    return ss, np.stack([np.interp(ss, s, p[:, k]) for k in range(3)], axis=-1)


def _save(fig, path) -> str:
    path = os.fspath(path)
    d = os.path.dirname(path)
    if d:
        os.makedirs(d, exist_ok=True)
    try:
        fig.savefig(path, dpi=DPI, format="png")
    finally:
        plt.close(fig)
    return path


def _start_goal_legend_handles():
    return [
        Line2D([], [], ls="none", marker="o", mfc="white", mec="black", ms=8, label="start"),
        Line2D([], [], ls="none", marker="*", mfc="white", mec="black", ms=13, label="goal"),
    ]


def _plan_title(plan, what: str) -> str:
    status = "" if plan.success else "  [FAILED: " + plan.message + "]"
    return f"{plan.scenario}: {what} ({plan.algorithm}){status}"


def horizon_s(plan) -> float:
    """The flight duration T (s) that d_ss(t) refers to: the latest planned arrival."""
    return max(v.arrival_s for v in plan.vehicles)


# ------------------------------------------------------------------------------ 3D terrain


def fig_terrain_3d(scenario, plan, *, elev: float = 32.0, azim: float = -125.0, title: str | None = None):
    """Terrain surface with every UAV's path (the paper's figures 6, 8 and 10).

    Axes in km; z is km above the datum, the vertical axis exaggerated so the relief reads.
    Each path is coloured and labelled with its sysid; starts are circles, goals stars.
    """
    X, Y, Z = _grid(scenario, 90)
    colors = vehicle_colors(plan)
    fig = plt.figure(figsize=SIZE_3D, dpi=DPI, layout="constrained")
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    zmax = scenario.airspace.z_max_km
    surf = ax.plot_surface(
        X, Y, Z, cmap=TERRAIN_CMAP, vmin=0.0, vmax=max(Z.max(), 1e-9),
        rstride=1, cstride=1, linewidth=0, antialiased=True, alpha=0.85, zorder=1,
    )
    for nf in scenario.no_fly:
        th = np.linspace(0, 2 * np.pi, 60)
        hz = np.linspace(0, nf.top_km, 2)
        TH, HZ = np.meshgrid(th, hz)
        ax.plot_surface(
            nf.x_km + nf.radius_km * np.cos(TH), nf.y_km + nf.radius_km * np.sin(TH), HZ,
            color="red", alpha=0.25, linewidth=0, zorder=2,
        )
    dx = scenario.airspace.x_km[1] - scenario.airspace.x_km[0]
    dy = scenario.airspace.y_km[1] - scenario.airspace.y_km[0]
    aspect = (dx, dy, 0.35 * max(dx, dy))
    eye = view_direction_km(elev, azim, aspect, (dx, dy, zmax))
    for v in plan.vehicles:
        p = np.asarray(v.path_km)
        c = colors[v.sysid]
        r, g = resample_path(p, 0.1)
        g[:, 2] = scenario.terrain.height_km(g[:, 0], g[:, 1])
        for run, hidden in runs(g, hidden_by_cylinders(g, scenario.no_fly, eye)):
            ax.plot(run[:, 0], run[:, 1], run[:, 2], color=c, lw=1.2, ls=":", alpha=0.9, zorder=1.6 if hidden else 3)
        _, q = resample_path(p, 0.05)
        for k, (run, hidden) in enumerate(runs(q, hidden_by_cylinders(q, scenario.no_fly, eye))):
            # behind a cylinder: under its translucent wall (zorder 2), else in front of it
            z0 = 1.7 if hidden else 4
            ax.plot(run[:, 0], run[:, 1], run[:, 2], color="white", lw=4.5, zorder=z0, solid_capstyle="round")
            ax.plot(run[:, 0], run[:, 1], run[:, 2], color=c, lw=2.5, zorder=z0 + 0.1 if hidden else 5,
                    label=f"{_label(plan, v.sysid)}: {v.length_km:.2f} km" if k == 0 else None)
        ax.scatter(*p[0], s=60, marker="o", color=c, edgecolor="black", zorder=6, depthshade=False)
        ax.scatter(*p[-1], s=180, marker="*", color=c, edgecolor="black", zorder=6, depthshade=False)
        ax.text(p[0, 0], p[0, 1], p[0, 2] + 0.08 * zmax, f" {v.sysid}", color="black", fontsize=10,
                fontweight="bold", zorder=7)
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
    ax.legend(handles=handles + _start_goal_legend_handles() + [
        Line2D([], [], color="gray", ls=":", lw=1.2, label="ground track (on the terrain)")], loc="upper left", fontsize=9)
    ax.set_title(title or _plan_title(plan, "paths over the terrain"))
    return fig


def plot_terrain_3d(scenario, plan, path, **kw) -> str:
    """Write :func:`fig_terrain_3d` as a PNG (1100 x 800 px); returns the path."""
    return _save(fig_terrain_3d(scenario, plan, **kw), path)


# -------------------------------------------------------------------------------- top view


def contour_levels_km(zmin: float, zmax: float, n: int = 10) -> np.ndarray:
    """Round contour heights (km) strictly inside (zmin, zmax], about ``n`` of them."""
    lv = MaxNLocator(nbins=n, steps=[1, 2, 2.5, 5, 10]).tick_values(zmin, zmax)
    return lv[(lv > zmin + 1e-12) & (lv <= zmax)]


def _draw_top(ax, scenario, *, filled: bool = True, levels: int = 10):
    X, Y, Z = _grid(scenario, 160)
    top = max(float(Z.max()), 1e-9)
    lv = contour_levels_km(float(Z.min()), top, levels)
    cf = None
    if filled:
        cf = ax.contourf(X, Y, Z, levels=np.concatenate([[Z.min() - 1e-9], lv, [top + 1e-9]]),
                         cmap=TERRAIN_CMAP, vmin=float(Z.min()), vmax=top, alpha=0.6)
    cs = ax.contour(X, Y, Z, levels=lv, colors="saddlebrown", linewidths=0.6, alpha=0.8)
    ax.clabel(cs, cs.levels[1::2] if len(cs.levels) > 6 else cs.levels, fmt=lambda h: f"{h:g} km",
              fontsize=7, inline=True)
    for i, nf in enumerate(scenario.no_fly):
        # fill under the paths, outline over them: a path passing the edge shows the edge on top
        ax.add_patch(Circle((nf.x_km, nf.y_km), nf.radius_km, facecolor=(1, 0, 0, 0.15), edgecolor=(1, 0, 0, 0.5),
                            hatch="//", lw=0.0, label="no-fly zone" if i == 0 else None, zorder=3))
        ax.add_patch(Circle((nf.x_km, nf.y_km), nf.radius_km, fill=False, edgecolor="red", lw=1.5, zorder=5.5))
        ax.annotate(f"no-fly\nto {nf.top_km:.2f} km", (nf.x_km, nf.y_km), ha="center", va="center",
                    fontsize=7, color="darkred", zorder=4)
    ax.set_xlim(*scenario.airspace.x_km)
    ax.set_ylim(*scenario.airspace.y_km)
    ax.set_aspect("equal")
    ax.set_xlabel("x, east (km)")
    ax.set_ylabel("y, north (km)")
    ax.grid(True, alpha=0.25)
    return cf


def _draw_start_goal(ax, p, c):
    ax.plot(*p[0, :2], ls="none", marker="o", ms=8, mfc=c, mec="black", zorder=6, clip_on=False)
    ax.plot(*p[-1, :2], ls="none", marker="*", ms=15, mfc=c, mec="black", zorder=6, clip_on=False)


def fig_top_view(scenario, plan, *, title: str | None = None):
    """Top view: terrain contours labelled in m above the datum, no-fly zones, paths, starts/goals.

    Axes in km (equal scale).  Waypoints are the small dots on each path.
    """
    colors = vehicle_colors(plan)
    fig, ax = plt.subplots(figsize=SIZE_TOP, dpi=DPI, layout="constrained")
    cf = _draw_top(ax, scenario)
    for v in plan.vehicles:
        p = np.asarray(v.path_km)
        c = colors[v.sysid]
        ax.plot(p[:, 0], p[:, 1], color="white", lw=4, zorder=4)
        ax.plot(p[:, 0], p[:, 1], color=c, lw=2.2, marker=".", ms=5, zorder=5,
                label=f"{_label(plan, v.sysid)}: {v.length_km:.2f} km, {v.speed_m_s:.1f} m/s")
        _, q = resample_path(p, 0.02)
        for run, over in runs(q, over_cylinders(q, scenario.no_fly)):
            if over:  # above a zone's top: drawn over its outline too
                ax.plot(run[:, 0], run[:, 1], color="white", lw=4, zorder=5.6)
                ax.plot(run[:, 0], run[:, 1], color=c, lw=2.2, zorder=5.7)
        _draw_start_goal(ax, p, c)
        ax.annotate(f"{v.sysid}", p[0, :2], xytext=(6, 4), textcoords="offset points", fontsize=10,
                    fontweight="bold", zorder=7)
    cb = fig.colorbar(cf, ax=ax, shrink=0.8, ticks=contour_levels_km(-1e-9, cf.levels[-1], 10))
    cb.set_label("terrain height (km above datum)")
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + _start_goal_legend_handles(), loc="lower right", fontsize=8, framealpha=0.9)
    ax.set_title(title or _plan_title(plan, "top view"))
    return fig


def plot_top_view(scenario, plan, path, **kw) -> str:
    """Write :func:`fig_top_view` as a PNG (950 x 800 px); returns the path."""
    return _save(fig_top_view(scenario, plan, **kw), path)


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
        ax.plot(s, z, color=c, lw=2.2, label=f"{_label(plan, v.sysid)}")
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
        ax.set_title(f"{_label(plan, v.sysid)}: {v.length_km:.2f} km flown (straight line {v.straight_km:.2f} km)"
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
    fig.suptitle(title or _plan_title(plan, "altitude profiles"))
    return fig


def plot_altitude_profiles(scenario, plan, path, **kw) -> str:
    """Write :func:`fig_altitude_profiles` as a PNG (1100 x (260 N + 100) px); returns the path."""
    return _save(fig_altitude_profiles(scenario, plan, **kw), path)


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
        from .convergence_plots import plot_convergence  # it uses this module's helpers

        out.append(plot_convergence(plan, j("convergence.png"), iterations_per_run=scenario.algorithm.iterations))
    if len(plan.vehicles) >= 2:
        from .replay_plots import plot_separation  # it draws the replay's separation too

        out.append(plot_separation(scenario, plan, j("separation.png")))
    return out

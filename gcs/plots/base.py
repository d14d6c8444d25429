"""What every picture shares: the pixel sizes, one colour per vehicle, the terrain colour map,
the top-view background (contours and no-fly zones), titles, legends and the one place that
writes a PNG.

Positions in km in the scenario's local frame (x east, y north, z up above the datum), times in s.
"""
from __future__ import annotations

import math
import os

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle
from matplotlib.ticker import MaxNLocator

from planner import arc_lengths_km

DPI = 100
SIZE_3D = (11.0, 8.0)  # inches; 1100 x 800 px at DPI
SIZE_TOP = (9.5, 8.0)
SIZE_WIDE = (12.0, 6.0)

PALETTE = plt.get_cmap("tab10").colors
# the colours of pairs of vehicles (separation pictures): tab10 without the first vehicles'
# blue, orange and green and without grey (the pairs not singled out)
PAIR_PALETTE = tuple(PALETTE[i] for i in (3, 4, 5, 6, 8, 9))
EDGE_PAD = 0.035  # top views: the margin around the airspace, a fraction of its larger side
LEGEND_OUTSIDE = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=9)
# matplotlib's "terrain" map without its sea-blue lower quarter: height 0 is green lowland
TERRAIN_CMAP = matplotlib.colors.LinearSegmentedColormap.from_list(
    "land", plt.get_cmap("terrain")(np.linspace(0.25, 1.0, 256))
)



def vehicle_colors(plan) -> dict[int, tuple]:
    """One fixed colour per sysid (tab10, in the order of ``plan.vehicles``)."""
    return {v.sysid: PALETTE[i % len(PALETTE)] for i, v in enumerate(plan.vehicles)}


def vehicle_label(plan, sysid: int) -> str:
    best = " (best colony)" if plan.best_sysid is not None and sysid == plan.best_sysid else ""
    return f"UAV {sysid}{best}"


def terrain_grid(scenario, n: int = 120):
    """A regular (n x n) sample of the terrain over the airspace: X, Y, Z in km."""
    xs = np.linspace(*scenario.airspace.x_km, n)
    ys = np.linspace(*scenario.airspace.y_km, n)
    X, Y = np.meshgrid(xs, ys)
    return X, Y, np.asarray(scenario.terrain.height_km(X, Y), dtype=float)


def sorted_track(sysid, tr) -> np.ndarray:
    """A replayed track as an (N, 4) float array ``t_s, x_km, y_km, z_km`` sorted by time; a
    wrong shape is a ValueError naming the vehicle."""
    a = np.asarray(tr, dtype=float)
    if a.ndim != 2 or a.shape[1] != 4 or len(a) < 1:
        raise ValueError(f"track of sysid {sysid}: need an (N, 4) array of t_s, x_km, y_km, z_km, got shape {a.shape}")
    return a[np.argsort(a[:, 0], kind="stable")]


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


def save_png(fig, path) -> str:
    path = os.fspath(path)
    d = os.path.dirname(path)
    if d:
        os.makedirs(d, exist_ok=True)
    try:
        fig.savefig(path, dpi=DPI, format="png")
    finally:
        plt.close(fig)
    return path


def start_goal_handles():
    return [
        Line2D([], [], ls="none", marker="o", mfc="white", mec="black", ms=8, label="start"),
        Line2D([], [], ls="none", marker="*", mfc="white", mec="black", ms=13, label="goal"),
    ]


def plan_title(plan, what: str) -> str:
    status = "" if plan.success else "  [FAILED: " + plan.message + "]"
    return f"{plan.scenario}: {what} ({plan.algorithm}){status}"


def horizon_s(plan) -> float:
    """The flight duration T (s) that d_ss(t) refers to: the latest planned arrival."""
    return max(v.arrival_s for v in plan.vehicles)


def contour_levels_km(zmin: float, zmax: float, n: int = 10) -> np.ndarray:
    """Round contour heights (km) strictly inside (zmin, zmax], about ``n`` of them."""
    lv = MaxNLocator(nbins=n, steps=[1, 2, 2.5, 5, 10]).tick_values(zmin, zmax)
    return lv[(lv > zmin + 1e-12) & (lv <= zmax)]


def draw_top(ax, scenario, *, filled: bool = True, levels: int = 10):
    X, Y, Z = terrain_grid(scenario, 160)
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
    (x0, x1), (y0, y1) = scenario.airspace.x_km, scenario.airspace.y_km
    pad = EDGE_PAD * max(x1 - x0, y1 - y0)  # a margin, so the markers at the edge are whole
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="0.35", lw=0.8, zorder=2))
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x, east (km)")
    ax.set_ylabel("y, north (km)")
    ax.grid(True, alpha=0.25)
    return cf


def draw_start_goal(ax, p, c):
    """A path's start (circle) and goal (star) on a top view, never clipped by the axes."""
    ax.plot(*p[0, :2], ls="none", marker="o", ms=8, mfc=c, mec="black", zorder=6, clip_on=False)
    ax.plot(*p[-1, :2], ls="none", marker="*", ms=12, mfc=c, mec="black", mew=0.8, zorder=6, clip_on=False)


def label_goals(ax, goals: dict, colors: dict, near_km: float = 1.0) -> None:
    """Each goal's sysid beside its star; goals within ``near_km`` of each other get their labels
    pushed apart, away from the cluster's middle, so stars and labels do not hide each other.
    ``goals``: {sysid: (x_km, y_km)}."""
    pts = {s: np.asarray(g[:2], float) for s, g in goals.items()}
    for s, g in pts.items():
        near = [q for q in pts.values() if np.hypot(*(q - g)) <= near_km]
        d = g - np.mean(near, axis=0)
        if len(near) < 2 or np.hypot(*d) < 1e-9:
            d = np.array([1.0, -1.0])
        d = 12.0 * d / np.hypot(*d)
        ax.annotate(f"{s}", g, xytext=(d[0], d[1]), textcoords="offset points", fontsize=9, fontweight="bold",
                    color=colors.get(s, "black"), ha="center", va="center", zorder=7,
                    bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.8))


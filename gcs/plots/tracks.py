"""The pictures of a replayed flight: the flown tracks against the plan (``replay_tracks.png``,
top view and each vehicle's altitude over the terrain under it), with the threats that appeared
and the missions swapped in flight.

Same two forms as the other pictures: ``fig_*`` returns the figure, ``plot_*(..., path)`` writes a
PNG of a fixed pixel size.  Units: km in the scenario's local frame, s, m/s.  Replayed tracks are
``{sysid: array}`` with columns ``t_s, x_km, y_km, z_km``.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch

from planner import arc_lengths_km

from .base import DPI, draw_start_goal, draw_top, save_png, sorted_track, start_goal_handles, vehicle_colors

def draw_threats(ax, scenario, *, t_s: float | None = None, label: bool = True) -> list:
    """Each ``[[threat]]`` on a top view: at ``t_s`` (s) only those that exist then, where they
    are; ``t_s`` None: where each appears (at known_s, solid) and, for a moving one, its track to
    ``until_s`` (or 600 s on) with its circle at the end dotted.  Returns the artists."""
    out = []
    for i, th in enumerate(scenario.threats):
        if t_s is not None and not th.known_s <= t_s <= th.until_s:
            continue
        x, y = th.centre_at(th.known_s if t_s is None else t_s)
        lab = "threat (known from known_s)" if label and i == 0 else None
        out.append(ax.add_patch(Circle((x, y), th.radius_km, facecolor=(0.55, 0, 0.55, 0.18), edgecolor="purple",
                                       lw=1.8, zorder=3.5, label=lab)))
        moving = any(abs(v) > 0 for v in th.velocity_km_s)
        if t_s is None:
            out.append(ax.annotate(f"{th.ident}\nknown {th.known_s:g} s", (x, y), ha="center", va="center",
                                   fontsize=7, color="purple", zorder=6))
        if t_s is None and moving:
            t_end = th.until_s if math.isfinite(th.until_s) else th.known_s + 600.0
            ts = np.linspace(th.known_s, t_end, 30)
            c = np.array([th.centre_at(t) for t in ts])
            out += ax.plot(c[:, 0], c[:, 1], color="purple", lw=1.2, ls=":", zorder=3.5,
                           label="moving threat's centre (known_s to until_s)" if label else None)
            out.append(ax.add_patch(Circle(tuple(c[-1]), th.radius_km, facecolor="none", edgecolor="purple",
                                           lw=1.0, ls=":", zorder=3.5)))
            out.append(ax.annotate("", c[-1], xytext=c[-2], arrowprops={"arrowstyle": "->", "color": "purple"}))
    return out


def draw_swaps(ax, events, colors) -> None:
    """Re-planned paths (the vehicle's colour, dash-dot), the paths they replaced (grey) and
    where each swap ended (a black-edged X with the time)."""
    first = True
    for e in events or []:
        for w in e.swaps:
            c = colors.get(w.sysid, "black")
            if w.sysid in e.old_paths:
                old = e.old_paths[w.sysid]
                ax.plot(old[:, 0], old[:, 1], color="0.45", lw=1.0, ls="--", zorder=4.5)
            if w.sysid in e.new_paths and w.ok:
                p = e.new_paths[w.sysid]
                ax.plot(p[:, 0], p[:, 1], color=c, lw=1.6, ls="-.", zorder=5.5,
                        label="re-planned path" if first else None)
            if w.pos_km is not None:
                ax.plot(w.pos_km[0], w.pos_km[1], marker="X", ms=11, mfc=c if w.ok else "red", mec="black",
                        ls="none", zorder=8, label="swap (new mission active)" if first else None)
                txt = f"{w.t_s:.0f} s" if w.ok and w.t_s is not None else "swap FAILED"
                ax.annotate(txt + (" hold" if w.hold else ""), w.pos_km[:2], xytext=(7, -10),
                            textcoords="offset points", fontsize=8, fontweight="bold", zorder=8)
            first = False


def fig_tracks(scenario, plan, tracks: Mapping[int, np.ndarray], *, title: str | None = None, events=None):
    """Replayed (flown) tracks against the planned paths.

    Left: top view (km), each flown track a thick line in its UAV's colour, the planned path a
    thin black dashed line over it.  Right, one panel per UAV: altitude (km above datum) against
    the distance flown (3D, km) with the terrain under the flown track, the clearance line and
    z_max.  ``tracks`` maps sysid to an (N, 4) array ``t_s, x_km, y_km, z_km``; vehicles of the
    plan without a track show their plan only.  With threats: :func:`draw_threats` and, for
    ``events`` (gcs.flight.dynamic.ReplanEvent), :func:`draw_swaps`.
    """
    colors = vehicle_colors(plan)
    tr = {k: sorted_track(k, a) for k, a in tracks.items()}
    sysids = [v.sysid for v in plan.vehicles] + sorted(k for k in tr if k not in colors)
    n = len(sysids)
    fig = plt.figure(figsize=(15.0, 7.5), dpi=DPI, layout="constrained")
    gs = fig.add_gridspec(n, 2, width_ratios=[1.0, 1.15])
    ax = fig.add_subplot(gs[:, 0])
    draw_top(ax, scenario, filled=False)
    zmax = scenario.airspace.z_max_km
    clr = scenario.constraints.clearance_km
    first = None
    for row, k in enumerate(sysids):
        c = colors.get(k, "black")
        az = fig.add_subplot(gs[row, 1], sharex=first)
        first = first or az
        if k in tr:
            summary = _draw_flown(ax, az, scenario, plan if k in colors else None, k, tr[k], c)
        else:
            summary = f"UAV {k}: no track"
        if k in colors:
            _draw_planned(ax, az, np.asarray(plan.vehicle(k).path_km), k, c)
        az.axhline(zmax, color="red", ls="-.", lw=1.1)
        az.set_ylim(0, zmax * 1.08)
        az.set_ylabel("alt. (km)")
        az.grid(True, alpha=0.3)
        az.set_title(summary, fontsize=9, loc="left", color=c, fontweight="bold")
        if row < n - 1:
            az.tick_params(labelbottom=False)
        else:
            az.set_xlabel("distance flown (km)")
    if scenario.threats:
        draw_threats(ax, scenario)
        draw_swaps(ax, events, colors)
    _tracks_legends(fig, ax, clr, zmax)
    fig.suptitle(title or f"{plan.scenario}: replayed tracks against the plan (altitudes in km above datum)")
    return fig


def _draw_flown(ax, az, scenario, plan, k: int, a: np.ndarray, c) -> str:
    """UAV ``k``'s flown track ``a`` (t_s, x_km, y_km, z_km) on the top view ``ax`` and its
    altitude profile (km against km flown) with the terrain under it on ``az``; returns the panel's
    title (km, s, and with ``plan`` the lowest m above terrain between take-off and the last leg)."""
    clr = scenario.constraints.clearance_km
    ax.plot(a[:, 1], a[:, 2], color=c, lw=3.2, alpha=0.75, solid_capstyle="round", label=f"UAV {k}")
    s = arc_lengths_km(a[:, 1:4])
    g = np.asarray(scenario.terrain.height_km(a[:, 1], a[:, 2]), dtype=float)
    az.fill_between(s, 0, g, color="tan", alpha=0.8)
    az.plot(s, g + clr, color="saddlebrown", ls="--", lw=0.9)
    az.plot(s, a[:, 3], color=c, lw=3.0, alpha=0.75)
    agl = a[:, 3] - g
    summary = f"UAV {k} flown: {s[-1]:.2f} km in {a[-1, 0] - a[0, 0]:.0f} s"
    if plan is not None:  # lowest point between the end of take-off and the start of the last leg
        sv = arc_lengths_km(np.asarray(plan.vehicle(k).path_km))
        inner = (s >= sv[1]) & (s <= sv[-2]) if len(sv) > 3 else np.ones_like(s, dtype=bool)
        if inner.any():
            summary += f", lowest {int(round(1000 * agl[inner].min()))} m above terrain after take-off"
    return summary


def _draw_planned(ax, az, p: np.ndarray, k: int, c) -> None:
    """UAV ``k``'s planned path ``p`` (km) on the top view and on its altitude profile."""
    ax.plot(p[:, 0], p[:, 1], color="black", lw=1.1, ls="--", zorder=5)
    draw_start_goal(ax, p, c)
    ax.annotate(f"{k}", p[0, :2], xytext=(6, 4), textcoords="offset points", fontsize=10,
                fontweight="bold", zorder=7)
    az.plot(arc_lengths_km(p), p[:, 2], color="black", lw=1.1, ls="--")


def _tracks_legends(fig, ax, clr: float, zmax: float) -> None:
    """The top view's legend and the figure's (clearance ``clr`` and ``zmax`` in km)."""
    style = [Line2D([], [], color="gray", lw=3.2, alpha=0.75, label="flown (UAV colour)"),
             Line2D([], [], color="black", lw=1.1, ls="--", label="planned")]
    h, _ = ax.get_legend_handles_labels()
    ax.legend(handles=h + style + start_goal_handles(), loc="lower right", fontsize=8, framealpha=0.9)
    ax.set_title("top view")
    fig.legend(handles=style + [
        Patch(color="tan", label="terrain under the flown track"),
        Line2D([], [], color="saddlebrown", ls="--", lw=0.9, label=f"clearance line: terrain + {1000 * clr:.0f} m"),
        Line2D([], [], color="red", ls="-.", lw=1.1, label=f"ceiling z_max = {zmax:g} km"),
    ], loc="outside lower right", ncol=5, fontsize=8, frameon=False)


def plot_tracks(scenario, plan, tracks, path, **kw) -> str:
    """Write :func:`fig_tracks` as a PNG (1500 x 700 px); returns the path."""
    return save_png(fig_tracks(scenario, plan, tracks, **kw), path)

"""The pictures of a replayed flight: the flown tracks against the plan (``replay_tracks.png``,
top view and each vehicle's altitude over the terrain under it), with the threats that appeared
and the missions swapped in flight.

Same two forms as the other pictures: ``fig_*`` returns the figure, ``plot_*(..., path)`` writes a
PNG of a fixed pixel size.  Units: km in the scenario's local frame, s, m/s.  Replayed tracks are
``{sysid: array}`` with columns ``t_s, x_km, y_km, z_km``.
"""
from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from planner import arc_lengths_km, positions_at

from .base import DPI, draw_start_goal, draw_top, label_goals, save_png, sorted_track, start_goal_handles, vehicle_colors
from .threats import draw_threats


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
    time since its start (s), flown (thick) and planned at the plan's speed with its start delay
    (dashed, :func:`planner.cooperation.positions_at`), over the terrain under the flown track,
    the clearance line and z_max.  Against time a hold is a hold in both (a vehicle circling for
    its start delay flies distance the plan does not count, so against distance a correct flight
    would look wrong).  ``tracks`` maps sysid to an (N, 4) array ``t_s, x_km, y_km, z_km``;
    vehicles of the plan without a track show their plan only.  With threats:
    :func:`gcs.plots.threats.draw_threats` (a moving one where it was when a vehicle came
    closest) and, for ``events`` (gcs.flight.dynamic.ReplanEvent), :func:`draw_swaps`, each swap
    also a vertical line on its vehicle's panel.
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
    swaps = {}
    for e in events or []:
        for w in e.swaps:
            if w.ok and w.t_s is not None:
                swaps.setdefault(w.sysid, []).append(w.t_s)
    first = None
    for row, k in enumerate(sysids):
        c = colors.get(k, "black")
        az = fig.add_subplot(gs[row, 1], sharex=first)
        first = first or az
        summary = _draw_flown(ax, az, scenario, plan if k in colors else None, k, tr[k], c) if k in tr \
            else f"UAV {k}: no track"
        if k in colors:
            _draw_planned(ax, az, plan.vehicle(k), k, c, tr[k][-1, 0] if k in tr else None)
        for ts in swaps.get(k, []):
            az.axvline(ts, color=c, ls="-.", lw=1.0)
            az.annotate(f"swap {ts:.0f} s", (ts, 0.92 * zmax), xytext=(3, 0), textcoords="offset points", fontsize=7)
        az.axhline(zmax, color="red", ls="-.", lw=1.1)
        az.set_ylim(0, zmax * 1.08)
        az.set_ylabel("alt. (km)")
        az.grid(True, alpha=0.3)
        az.set_title(summary, fontsize=9, loc="left", color=c, fontweight="bold")
        if row < n - 1:
            az.tick_params(labelbottom=False)
        else:
            az.set_xlabel("time since its start (s)")
    label_goals(ax, {v.sysid: v.path_km[-1] for v in plan.vehicles}, colors)
    if scenario.threats:
        draw_threats(ax, scenario, tracks=tr)
        draw_swaps(ax, events, colors)
    _tracks_legends(fig, ax, clr, zmax)
    fig.suptitle(title or f"{plan.scenario}: replayed tracks against the plan (km; altitudes km above datum, "
                          f"times s)")
    return fig


def _draw_flown(ax, az, scenario, plan, k: int, a: np.ndarray, c) -> str:
    """UAV ``k``'s flown track ``a`` (t_s, x_km, y_km, z_km) on the top view ``ax`` and its
    altitude against time (km against s) with the terrain under it on ``az``; returns the panel's
    title (km, s, and with ``plan`` the lowest m above terrain between take-off and the last leg,
    and the start delay it held)."""
    clr = scenario.constraints.clearance_km
    ax.plot(a[:, 1], a[:, 2], color=c, lw=3.2, alpha=0.75, solid_capstyle="round", label=f"UAV {k}")
    s = arc_lengths_km(a[:, 1:4])
    t = a[:, 0]
    g = np.asarray(scenario.terrain.height_km(a[:, 1], a[:, 2]), dtype=float)
    az.fill_between(t, 0, g, color="tan", alpha=0.8)
    az.plot(t, g + clr, color="saddlebrown", ls="--", lw=0.9)
    az.plot(t, a[:, 3], color=c, lw=3.0, alpha=0.75)
    agl = a[:, 3] - g
    summary = f"UAV {k} flown: {s[-1]:.2f} km in {a[-1, 0] - a[0, 0]:.0f} s"
    if plan is not None:  # lowest point between the end of take-off and the start of the last leg
        vp = plan.vehicle(k)
        if vp.start_delay_s > 0:
            summary += f" ({vp.start_delay_s:.0f} s hold circled)"
        sv = arc_lengths_km(np.asarray(vp.path_km))
        inner = (s >= sv[1]) & (s <= s[-1] - (sv[-1] - sv[-2])) if len(sv) > 3 else np.ones_like(s, dtype=bool)
        if inner.any():
            summary += f", lowest {int(round(1000 * agl[inner].min()))} m above terrain after take-off"
    return summary


def _draw_planned(ax, az, vp, k: int, c, t_end: float | None) -> None:
    """UAV ``k``'s planned path (km) on the top view and its planned altitude against time on
    its panel (at the planned speed with its start delay, up to ``t_end`` s or its arrival)."""
    p = np.asarray(vp.path_km)
    ax.plot(p[:, 0], p[:, 1], color="black", lw=1.1, ls="--", zorder=5)
    draw_start_goal(ax, p, c)
    ax.annotate(f"{k}", p[0, :2], xytext=(6, 4), textcoords="offset points", fontsize=10,
                fontweight="bold", zorder=7)
    t = np.linspace(0.0, max(vp.arrival_s, t_end or 0.0), 600)
    az.plot(t, positions_at(p, vp.speed_m_s, t, vp.start_delay_s, vp.hold_vertex)[:, 2], color="black", lw=1.1,
            ls="--")


def _tracks_legends(fig, ax, clr: float, zmax: float) -> None:
    """One legend under the figure, never over the map (clearance ``clr`` and ``zmax`` in km)."""
    style = [Line2D([], [], color="gray", lw=3.2, alpha=0.75, label="flown (UAV colour)"),
             Line2D([], [], color="black", lw=1.1, ls="--", label="planned")]
    h, _ = ax.get_legend_handles_labels()
    ax.set_title("top view")
    fig.legend(handles=h + style + start_goal_handles() + [
        Patch(color="tan", label="terrain under the flown track"),
        Line2D([], [], color="saddlebrown", ls="--", lw=0.9, label=f"clearance line: terrain + {1000 * clr:.0f} m"),
        Line2D([], [], color="red", ls="-.", lw=1.1, label=f"ceiling z_max = {zmax:g} km"),
    ], loc="outside lower center", ncol=6, fontsize=8, frameon=False)


def plot_tracks(scenario, plan, tracks, path, **kw) -> str:
    """Write :func:`fig_tracks` as a PNG (1500 x 750 px); returns the path."""
    return save_png(fig_tracks(scenario, plan, tracks, **kw), path)

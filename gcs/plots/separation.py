"""The distance between every pair of vehicles over time against the required d_ss(t) (eq. 2):
planned (one of the plan's pictures, ``separation.png``) and, for a replay, flown
(``replay_separation.png``).

Same two forms as the other pictures: ``fig_*`` returns the figure, ``plot_*(..., path)`` writes a
PNG of a fixed pixel size.  Distances in km, times in s; replayed tracks are ``{sysid: array}``
with columns ``t_s, x_km, y_km, z_km``.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import FuncFormatter

from planner import positions_at, required_separation_km

from .base import DPI, PAIR_PALETTE, SIZE_WIDE, horizon_s, plan_title, save_png, sorted_track

def plan_separation_km(plan, t_s) -> dict[tuple[int, int], np.ndarray]:
    """Distance (km) between every pair of UAVs at times ``t_s`` (s), flying their planned paths
    at their planned speeds with their start delays (:func:`planner.positions_at`).
    Keys ``(a, b)``, a < b."""
    t = np.asarray(t_s, dtype=float)
    pos = {v.sysid: positions_at(v.path_km, v.speed_m_s, t, v.start_delay_s, v.hold_vertex) for v in plan.vehicles}
    return {(a, b): np.linalg.norm(pos[a] - pos[b], axis=-1) for a, b in itertools.combinations(sorted(pos), 2)}


def track_separation_km(tracks: Mapping[int, np.ndarray], t_s) -> dict[tuple[int, int], np.ndarray]:
    """Distance (km) between every pair of replayed tracks at times ``t_s`` (s), each track
    linearly interpolated in time (held at its first/last sample outside its span)."""
    t = np.asarray(t_s, dtype=float)
    pos = {}
    for k, tr in tracks.items():
        a = sorted_track(k, tr)
        pos[k] = np.stack([np.interp(t, a[:, 0], a[:, j]) for j in (1, 2, 3)], axis=-1)
    return {(a, b): np.linalg.norm(pos[a] - pos[b], axis=-1) for a, b in itertools.combinations(sorted(pos), 2)}


def fig_separation(scenario, plan, *, tracks: Mapping[int, np.ndarray] | None = None, samples: int = 1500,
                   title: str | None = None, checked_until_s: float | None = None, max_pairs: int = 6):
    """Distance between each pair of UAVs over time against the required d_ss(t) (eq. 2).

    Planned (solid): positions from :func:`planner.positions_at` at the planned
    speeds.  Replayed (dashed, optional): from ``tracks`` on their own time axis (s).
    d_ss(t) = D until T_lm = final_phase_fraction * T, d after, T the latest planned arrival;
    the shaded area under it is where a pair would be too close.  ``checked_until_s``: the end of
    the interval a replay's separation check covers (its last arrival); after it the vehicles
    circle or hover at their goals, which is shaded grey and labelled as not checked, and the
    flown minimum in the legend is taken up to it, as the check takes it.  One colour and one
    legend entry per pair (planned and flown minimum together); with more than ``max_pairs``
    pairs the ``max_pairs`` closest to d_ss are coloured and the others drawn thin grey under
    one entry.  Distances in km, time in s.
    """
    if len(plan.vehicles) < 2:
        raise ValueError("separation needs at least two vehicles")
    cons = scenario.constraints
    T = horizon_s(plan)
    t_end = T
    if tracks:
        t_end = max(t_end, max(float(np.max(np.asarray(a)[:, 0])) for a in tracks.values()))
    t = np.linspace(0.0, t_end * 1.02, samples)
    dss = required_separation_km(t, T, cons.safe_distance_km, cons.final_safe_distance_km, cons.final_phase_fraction)
    fig, ax = plt.subplots(figsize=SIZE_WIDE, dpi=DPI, layout="constrained")
    seps = plan_separation_km(plan, t)
    floor = 0.5 * min([float(np.min(dss))] + [float(np.min(x)) for x in seps.values() if np.min(x) > 0])
    ax.fill_between(t, floor, dss, color="red", alpha=0.12, label="too close (under d_ss)")
    ax.plot(t, dss, color="black", lw=2.2, gid="d_ss",
            label=f"required d_ss(t): D = {cons.safe_distance_km:g} km, d = {cons.final_safe_distance_km:g} km "
                  f"after T_lm = {cons.final_phase_fraction:g} T = {cons.final_phase_fraction * T:.0f} s")
    flown = track_separation_km(tracks, t) if tracks else {}
    checked = t <= (checked_until_s if checked_until_s is not None else math.inf)
    worst = _draw_pair_distances(ax, t, dss, seps, flown, checked, max_pairs)
    if worst[1] is not None:
        ok = worst[0] >= 0
        ax.plot(worst[1], worst[2], marker="v", ms=10, ls="none", color="green" if ok else "red", mec="black",
                label=f"smallest planned margin over d_ss: {int(round(1000 * worst[0])):+d} m at {worst[1]:.0f} s")
    if flown:
        ax.plot([], [], color="gray", lw=2, label="solid: planned")
        ax.plot([], [], color="gray", lw=1.5, ls="--", label="dashed: flown")
    _separation_axes(ax, t, T, floor, checked_until_s)
    fig.legend(loc="outside lower center", ncol=2, fontsize=8, frameon=False)
    ax.set_title(title or plan_title(plan, "separation over time"))
    return fig


def _draw_pair_distances(ax, t, dss, seps, flown, checked, max_pairs: int) -> tuple:
    """Each pair's planned distance (km, solid) and flown distance (``flown``, dashed) at times
    ``t`` (s), one colour and one legend entry per pair (the flown minimum over ``checked``);
    the pairs past the ``max_pairs`` closest to ``dss`` thin grey.  Returns (smallest planned
    margin over ``dss`` in km, its time s, distance km)."""
    margin = {k: float(np.min(d - dss)) for k, d in seps.items()}
    order = sorted(seps, key=lambda k: (margin[k], k))
    shown = set(order[:max_pairs])
    colours = dict(zip(sorted(shown), itertools.cycle(PAIR_PALETTE)))
    others = len(seps) - len(shown)
    for (a, b), dist in seps.items():
        lab = f"UAV {a} - UAV {b}: planned min {dist.min():.2f} km"
        if (a, b) in flown:
            fl = flown[(a, b)][checked] if checked.any() else flown[(a, b)]
            lab += f", flown min {fl.min():.2f} km" + (" (up to the last arrival)" if not checked.all() else "")
        c, lw = colours.get((a, b), "0.7"), (2.0 if (a, b) in shown else 0.9)
        ax.plot(t, dist, color=c, lw=lw, gid=f"plan {a}-{b}", label=lab if (a, b) in shown else None)
        if (a, b) in flown:
            ax.plot(t, flown[(a, b)], color=c, lw=0.75 * lw, ls="--", gid=f"track {a}-{b}")
    if others:
        ax.plot([], [], color="0.7", lw=0.9, label=f"the {others} other pairs (farther from d_ss), grey")
    k = order[0]
    i = int(np.argmin(seps[k] - dss))
    return margin[k], t[i], seps[k][i]


def _separation_axes(ax, t, T: float, floor: float, checked_until_s: float | None) -> None:
    """T (s), the unchecked span after ``checked_until_s`` (s), limits (``floor`` km) and labels."""
    ax.axvline(T, color="gray", ls=":", lw=1.2, label=f"T = last planned arrival, {T:.0f} s")
    if checked_until_s is not None and checked_until_s < t[-1]:
        ax.axvspan(checked_until_s, t[-1], color="0.55", alpha=0.25, lw=0,
                   label=f"after the last arrival ({checked_until_s:.0f} s): not checked, the vehicles "
                         f"circle or hover at their goals")
    ax.set_xlim(0, t[-1])
    ax.set_yscale("log")
    ax.set_ylim(bottom=floor)
    ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))
    ax.set_xlabel("time since start (s)")
    ax.set_ylabel("distance between UAVs (km, log scale)")
    ax.grid(True, alpha=0.3)


def plot_separation(scenario, plan, path, **kw) -> str:
    """Write :func:`fig_separation` as a PNG (1200 x 600 px); returns the path."""
    return save_png(fig_separation(scenario, plan, **kw), path)

"""The pictures of a sweep (``gcs sweep``), from its rows (:mod:`gcs.app.sweep.tasks`):

* ``sweep_boxes.png``: per scenario, one box per variant (algorithm and overrides) of the plans'
  length / straight line and of the planner's CPU seconds;
* ``sweep_success.png``: the share of plans that succeeded against the number of UAVs, per variant;
* ``sweep_closest.png`` (Monte-Carlo flights): the closest approach to d_ss(t) of every flight
  (metres over it; below 0 is inside it) against the drawn wind, and its spread per plan.
"""
from __future__ import annotations

import math
import os

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from .base import PALETTE, SIZE_WIDE, save_png


def _num(r, k) -> float:
    v = r.get(k)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else math.nan


def _order(rows, k) -> list:
    """The values of column ``k``, sorted (rows come in the order runs finished)."""
    return sorted({r[k] for r in rows})


def variant_colors(rows) -> dict:
    """One colour per variant (sorted by name), so a variant has the same colour in every picture."""
    return {v: PALETTE[j % len(PALETTE)] for j, v in enumerate(_order(rows, "variant"))}


def fig_boxes(rows: list[dict], title: str = "sweep"):
    """Length / straight line and CPU s, one box per (scenario, variant)."""
    plans = [r for r in rows if r["kind"] == "plan"]
    scen, var, colors = _order(plans, "scenario"), _order(plans, "variant"), variant_colors(rows)
    fig, axes = plt.subplots(2, 1, figsize=(max(SIZE_WIDE[0], 1.2 * len(scen) * max(1, len(var)) * 0.6), 8.0),
                             sharex=True)
    width = 0.8 / max(1, len(var))
    for ax, col, label in ((axes[0], "length_ratio", "length / straight line"), (axes[1], "cpu_s", "planner CPU s")):
        for j, v in enumerate(var):
            data, pos = [], []
            for i, s in enumerate(scen):
                xs = [_num(r, col) for r in plans if r["scenario"] == s and r["variant"] == v
                      and (col == "cpu_s" or r.get("success"))]
                xs = [x for x in xs if math.isfinite(x)]
                if xs:
                    data.append(xs)
                    pos.append(i + (j - (len(var) - 1) / 2) * width)
            if data:
                ax.boxplot(data, positions=pos, widths=width * 0.85, patch_artist=True, manage_ticks=False,
                           boxprops=dict(facecolor=colors[v], alpha=0.6),
                           medianprops=dict(color="black"), flierprops=dict(markersize=3))
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[1].set_xticks(range(len(scen)), scen, rotation=30, ha="right")
    handles = [plt.Rectangle((0, 0), 1, 1, fc=colors[v], alpha=0.6) for v in var]
    axes[0].legend(handles, var, loc="upper left", fontsize=9, title="variant")
    axes[0].set_title(f"{title}: successful plans' length / straight line, and CPU s of every plan")
    fig.tight_layout()
    return fig


def fig_success(rows: list[dict], title: str = "sweep"):
    """Share of plans that succeeded against N UAVs, one line per variant (side by side when
    they share an N)."""
    plans = [r for r in rows if r["kind"] == "plan"]
    colors, var = variant_colors(rows), _order(plans, "variant")
    fig, ax = plt.subplots(figsize=(8.0, 5.5))
    every = set()
    for j, v in enumerate(var):
        ns = sorted({int(_num(r, "n_uav")) for r in plans if r["variant"] == v and math.isfinite(_num(r, "n_uav"))})
        every.update(ns)
        share, counts = [], []
        for n in ns:
            rs = [r for r in plans if r["variant"] == v and _num(r, "n_uav") == n]
            share.append(100.0 * sum(bool(r.get("ok")) for r in rs) / len(rs))
            counts.append(len(rs))
        dx = 0.12 * (j - (len(var) - 1) / 2)
        ax.plot([n + dx for n in ns], share, marker="o", color=colors[v], label=v)
        for n, y, c in zip(ns, share, counts):
            ax.annotate(f"{c}", (n + dx, y), textcoords="offset points", xytext=(0, 6), ha="center", fontsize=7,
                        color=colors[v])
    ax.set_xticks(sorted(every))
    ax.set_xlim(min(every, default=1) - 0.6, max(every, default=1) + 0.6)
    ax.set_xlabel("UAVs in the scenario")
    ax.set_ylabel("plans that succeeded and passed the re-check (%)")
    ax.set_ylim(-5, 108)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9, title="variant (number: plans)")
    ax.set_title(f"{title}: success against the number of UAVs")
    fig.tight_layout()
    return fig


def fig_closest(rows: list[dict], title: str = "sweep"):
    """Closest approach to d_ss(t) of every Monte-Carlo flight against its drawn wind (left; a
    cross: a flight that failed a check) and per plan (right)."""
    every = [r for r in rows if r["kind"] == "flight"]
    fl = [r for r in every if math.isfinite(_num(r, "closest_margin_m"))]
    colors = variant_colors(rows)
    fig, (a, b) = plt.subplots(1, 2, figsize=SIZE_WIDE, gridspec_kw={"width_ratios": [3, 2]})
    keys = _order(fl, "plan_key")
    for v in _order(fl, "variant"):
        c = colors[v]
        for ok, m in ((True, "o"), (False, "x")):
            pts = [r for r in fl if r["variant"] == v and bool(r.get("ok")) == ok]
            a.scatter([_num(r, "wind_speed_m_s") for r in pts], [_num(r, "closest_margin_m") for r in pts],
                      color=c, marker=m, s=28, label=v if ok else None)
    a.axhline(0.0, color="red", lw=1.2, label="d_ss(t): below is too close")
    a.set_xlabel("drawn wind (m/s)")
    a.set_ylabel("closest approach over d_ss(t) (m)")
    a.grid(alpha=0.3)
    handles, labels = a.get_legend_handles_labels()
    handles.append(Line2D([], [], ls="none", marker="x", color="grey", label="a check failed"))
    a.legend(handles=handles, fontsize=9)
    data = [[_num(r, "closest_margin_m") for r in fl if r["plan_key"] == k] for k in keys]
    if data:
        b.boxplot(data, manage_ticks=False, positions=np.arange(len(keys)))
        b.set_xticks(range(len(keys)), [k.replace("/", "\n", 1) for k in keys], rotation=0, fontsize=7)
    b.axhline(0.0, color="red", lw=1.2)
    b.set_ylabel("closest approach over d_ss(t) (m)")
    b.set_title("per plan", fontsize=10)
    b.grid(axis="y", alpha=0.3)
    unflown = len(every) - len(fl)
    fig.suptitle(f"{title}: Monte-Carlo flights on mock vehicles ({len(fl)} flown"
                 + (f"; {unflown} not flown to the end, see their rows" if unflown else "") + ")")
    fig.tight_layout()
    return fig


def plot_sweep(rows: list[dict], out_dir, title: str = "sweep") -> list[str]:
    """Write the sweep's pictures into ``out_dir``; returns their paths (none without rows)."""
    files = []
    if any(r["kind"] == "plan" for r in rows):
        files.append(save_png(fig_boxes(rows, title), os.path.join(out_dir, "sweep_boxes.png")))
        files.append(save_png(fig_success(rows, title), os.path.join(out_dir, "sweep_success.png")))
    if any(r["kind"] == "flight" and math.isfinite(_num(r, "closest_margin_m")) for r in rows):
        files.append(save_png(fig_closest(rows, title), os.path.join(out_dir, "sweep_closest.png")))
    return files

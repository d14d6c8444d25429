"""The planner's convergence pictures: the best route cost per
colony against the iteration (:func:`fig_convergence`, figures 7 and 9 of the paper, one of the
plan's pictures) and several plans overlaid (:func:`fig_convergence_comparison`).

Same two forms as the other pictures (:mod:`gcs.plots`): ``fig_*`` returns the figure, ``plot_*(..., path)`` writes a
PNG of a fixed pixel size.  Costs are drawn as a ratio to each colony's straight-line bound (km in
the legend), iterations counted from 1.
"""
from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np

from .base import DPI, LEGEND_OUTSIDE, PALETTE, SIZE_WIDE, plan_title, save_png, vehicle_colors


def fig_convergence(plan, *, title: str | None = None, bounds_km: Mapping[int, float] | None = None,
                    iterations_per_run: int | None = None):
    """Best route cost after each iteration, one line per colony (figures 7 and 9), as a ratio to
    the colony's own lower bound.

    The cost is the colony's best route on the lattice (km), before smoothing: the legend gives
    it in km beside the length of the vehicle's final path after smoothing (what every other
    output reports), and the bound.  Each curve is divided by its own bound (``bounds_km``,
    default each vehicle's straight-line length |goal - start|), so every colony's bound is the
    one line at 1, and no curve can seem to pass another colony's bound.  The planner appends a
    separation re-plan's iterations to the colony's history (its best cost restarts, judged
    against the others' final paths); given ``iterations_per_run`` (the scenario's Nc_max) each
    restart is marked.
    """
    fig, ax = plt.subplots(figsize=SIZE_WIDE, dpi=DPI, layout="constrained")
    colors = vehicle_colors(plan)
    if bounds_km is None:
        bounds_km = {v.sysid: v.straight_km for v in plan.vehicles}
    lengths = {v.sysid: v.length_km for v in plan.vehicles}
    extra = itertools.cycle(PALETTE[len(colors):] or PALETTE)
    for k, h in sorted(plan.history.items()):
        h = np.asarray(h, dtype=float)
        c = colors.get(k) or next(extra)
        b = bounds_km.get(k) or 1.0
        lab = f"colony of UAV {k}" + (" (best colony)" if k == plan.best_sysid else "")
        if len(h):
            lab += f": route {h[-1]:.2f} km" + (f" / bound {b:.2f} km" if k in bounds_km else "")
            if k in lengths:
                lab += f"; path {lengths[k]:.2f} km"
        ax.plot(np.arange(1, len(h) + 1), h / b, color=c, lw=2, marker="o", ms=4, label=lab)
    ax.axhline(1.0, color="black", ls=":", lw=1.4, label="each colony's straight-line bound |goal - start|")
    ax.plot([], [], ls="none", label="route: the best lattice route's cost (the curve);\npath: the vehicle's path "
                                     "after smoothing")
    longest = max((len(h) for h in plan.history.values()), default=0)
    if iterations_per_run and longest > iterations_per_run:
        for j, b in enumerate(range(iterations_per_run, longest, iterations_per_run)):
            ax.axvline(b + 0.5, color="gray", ls="--", lw=1, label="separation re-plan starts" if j == 0 else None)
    _ratio_axes(ax)
    ax.set_title(title or plan_title(plan, "convergence per colony"))
    return fig


def _ratio_axes(ax) -> None:
    """Labels of a convergence picture whose curves are cost / bound, the legend beside it."""
    ax.set_xlabel("iteration")
    ax.set_ylabel("best route cost so far / its straight-line bound")
    ax.set_ylim(bottom=min(0.995, ax.get_ylim()[0]))
    ax.grid(True, alpha=0.3)
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.legend(**LEGEND_OUTSIDE)  # beside the axes: it never hides a curve


def plot_convergence(plan, path, **kw) -> str:
    """Write :func:`fig_convergence` as a PNG (1200 x 600 px); returns the path."""
    return save_png(fig_convergence(plan, **kw), path)


def fig_convergence_comparison(results: Mapping[str, object] | Sequence, *, title: str | None = None):
    """Overlay the convergence of several plans, e.g. ``{"ACO": r1, "MMACO-DE": r2}``.

    A sequence of PlanResults is labelled by each result's ``algorithm``.  One line style per
    result, one colour per (result, colony); each cost divided by its colony's straight-line
    bound (as :func:`fig_convergence`) against the iteration.
    """
    if not isinstance(results, Mapping):
        results = {f"{r.algorithm or 'plan'} #{i + 1}" if [x.algorithm for x in results].count(r.algorithm) > 1
                   else (r.algorithm or f"plan #{i + 1}"): r for i, r in enumerate(results)}
    fig, ax = plt.subplots(figsize=SIZE_WIDE, dpi=DPI, layout="constrained")
    styles = itertools.cycle(["-", "--", "-.", ":"])
    markers = itertools.cycle(["o", "s", "^", "D"])
    colours = itertools.cycle(PALETTE)
    for name, r in results.items():
        ls, mk = next(styles), next(markers)
        bounds = {v.sysid: v.straight_km for v in r.vehicles}
        for k, h in sorted(r.history.items()):
            h = np.asarray(h, dtype=float)
            lab = f"{name}, colony of UAV {k}" + (f": route {h[-1]:.2f} km on the lattice" if len(h) else "")
            ax.plot(np.arange(1, len(h) + 1), h / (bounds.get(k) or 1.0), ls=ls, marker=mk, ms=4, lw=2,
                    color=next(colours), label=lab)
    ax.axhline(1.0, color="black", ls=":", lw=1.4, label="each colony's straight-line bound |goal - start|")
    _ratio_axes(ax)
    ax.set_title(title or "convergence: " + " vs ".join(results))
    return fig


def plot_convergence_comparison(results, path, **kw) -> str:
    """Write :func:`fig_convergence_comparison` as a PNG (1200 x 600 px); returns the path."""
    return save_png(fig_convergence_comparison(results, **kw), path)

"""An animation of a replayed flight (``replay.gif``): the vehicles along their flown tracks, the
threats as they become known and move, the swaps as they happen, with the time.

matplotlib draws the frames (blitting over a background drawn once) and Pillow (which comes
with matplotlib) writes the GIF.  Kept small on purpose: ``frames`` frames (120) at ``fps``
(10), so 12 s whatever the flight's length, 560 x 497 px, contour lines only, one 64-colour
palette (about 1 MB).  Times are the tracks' (vehicle seconds since each one's start, the
plan's t); positions km in the scenario's local frame.
"""
from __future__ import annotations

import os

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from PIL import Image

from .base import draw_start_goal, draw_top, vehicle_colors
from .threats import draw_threats_at


def _positions(tracks, t: float) -> dict:
    """{sysid: (x, y)} of each track at time ``t`` (s), held at its ends."""
    return {s: (float(np.interp(t, a[:, 0], a[:, 1])), float(np.interp(t, a[:, 0], a[:, 2])))
            for s, a in tracks.items() if len(a)}


def frame_times(tracks, frames: int) -> np.ndarray:
    """``frames`` times (s) from 0 to the end of the longest track."""
    end = max(float(a[-1, 0]) for a in tracks.values() if len(a))
    return np.linspace(0.0, end, max(2, frames))


def animate_replay(scenario, plan, tracks, events, path, *, frames: int = 120, fps: int = 10,
                   dpi: int = 70) -> str:
    """Write the animation to ``path`` (.gif); returns the path.  ``events``:
    gcs.flight.dynamic.ReplanEvent list (swaps drawn from their time on).

    The terrain, the planned paths and the axes are drawn once and kept as the background; each
    frame restores it and draws only what moves (matplotlib's blitting), so a frame costs a few
    artists, not a whole figure (a full redraw per frame took ~50 s for 120 frames on a loaded
    2-core machine).  Frames are quantised to one shared 64-colour palette and written by Pillow."""
    tracks = {s: np.asarray(a, float) for s, a in tracks.items() if len(a)}
    colors = vehicle_colors(plan)
    fig, ax = plt.subplots(figsize=(8.0, 7.1), dpi=dpi, layout="constrained")
    try:
        art = _static(fig, ax, scenario, plan, tracks, colors)
        bg = fig.canvas.copy_from_bbox(fig.bbox)
        swaps = [(w, e) for e in events or [] for w in e.swaps if w.pos_km is not None and w.t_s is not None]
        images = []
        for t in frame_times(tracks, frames):
            fig.canvas.restore_region(bg)
            for a in _frame_artists(ax, scenario, tracks, swaps, colors, art, t):
                ax.draw_artist(a) if a.axes is ax else fig.draw_artist(a)
            fig.canvas.blit(fig.bbox)
            images.append(Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()))
            for a in art["dynamic"]:
                a.remove()
            art["dynamic"].clear()
    finally:
        plt.close(fig)
    return _write_gif(images, path, fps)


def _static(fig, ax, scenario, plan, tracks, colors) -> dict:
    """Draw the background (terrain, planned paths, legend) and create the moving artists."""
    draw_top(ax, scenario, filled=False, levels=6)
    for vp in plan.vehicles:
        p = np.asarray(vp.path_km)
        ax.plot(p[:, 0], p[:, 1], color="0.5", lw=0.8, ls="--", zorder=4)
        draw_start_goal(ax, p, colors[vp.sysid])
    lines = {s: ax.plot([], [], color=colors.get(s, "k"), lw=2.4, zorder=6, animated=True)[0] for s in tracks}
    dots = {s: ax.plot([], [], marker="o", ms=9, color=colors.get(s, "k"), mec="black", ls="none", zorder=7,
                       animated=True)[0] for s in tracks}
    handles = [Line2D([], [], marker="o", ms=8, color=colors.get(s, "k"), mec="black", ls="none", label=f"UAV {s}")
               for s in tracks]
    handles += [Line2D([], [], color="0.5", lw=0.8, ls="--", label="first plan"),
                Line2D([], [], marker="o", ms=12, mfc=(0.55, 0, 0.55, 0.18), mec="purple", ls="none",
                       label="threat (once known)"),
                Line2D([], [], marker="X", ms=9, mfc="white", mec="black", ls="none", label="mission swapped")]
    fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8, frameon=False)
    title = ax.set_title(" ", animated=True)
    fig.canvas.draw()
    return {"lines": lines, "dots": dots, "title": title, "dynamic": []}


def _frame_artists(ax, scenario, tracks, swaps, colors, art, t: float) -> list:
    """Update the moving artists to time ``t`` (s); returns every artist to draw."""
    for s, a in tracks.items():
        m = a[:, 0] <= t
        art["lines"][s].set_data(a[m, 1], a[m, 2])
    for s, (x, y) in _positions(tracks, t).items():
        art["dots"][s].set_data([x], [y])
    dyn = art["dynamic"]
    dyn.extend(draw_threats_at(ax, scenario, t))
    for w, e in swaps:
        if t >= w.t_s:
            c = colors.get(w.sysid, "k")
            if w.ok and w.sysid in e.new_paths:
                p = e.new_paths[w.sysid]
                dyn.extend(ax.plot(p[:, 0], p[:, 1], color=c, lw=1.2, ls="-.", zorder=5))
            dyn.extend(ax.plot(*w.pos_km[:2], marker="X", ms=10, mfc=c if w.ok else "red", mec="black", ls="none",
                               zorder=8))
    news = [th.ident for th in scenario.threats if th.known_s <= t <= th.until_s]
    art["title"].set_text(f"{scenario.name}: t = {t:5.0f} s" + (f"   threats: {', '.join(news)}" if news else ""))
    return dyn + list(art["lines"].values()) + list(art["dots"].values()) + [art["title"]]


def _write_gif(images, path, fps: int) -> str:
    """The frames as one GIF (a shared 64-colour palette from the last frame, looping)."""
    path = os.fspath(path)
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    pal = images[-1].quantize(colors=64, method=Image.Quantize.MEDIANCUT)
    frames = [im.quantize(palette=pal, dither=Image.Dither.NONE) for im in images]
    tmp = path + ".tmp.gif"
    frames[0].save(tmp, save_all=True, append_images=frames[1:], duration=int(round(1000 / fps)), loop=0,
                   optimize=False)
    os.replace(tmp, path)
    return path


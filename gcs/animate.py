"""An animation of a replayed flight (``replay.gif``): the vehicles along their flown tracks, the
threats as they become known and move, the swaps as they happen, with the time.

matplotlib's :class:`~matplotlib.animation.FuncAnimation` written by its Pillow writer (Pillow
comes with matplotlib).  Kept small on purpose: at most ``frames`` frames (120) at ``fps`` (10),
so about 12 s whatever the flight's length, 560 x 500 px, contour lines only (few colours: a
small GIF, about 1 MB).  Times are the tracks' (vehicle seconds since each one's start, the
plan's t); positions km in the scenario's local frame.
"""
from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402

from .plots import _draw_start_goal, _draw_top, vehicle_colors  # noqa: E402
from .replay_plots import draw_threats  # noqa: E402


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
    gcs.flight.dynamic.ReplanEvent list (swaps drawn from their time on)."""
    tracks = {s: np.asarray(a, float) for s, a in tracks.items() if len(a)}
    colors = vehicle_colors(plan)
    fig, ax = plt.subplots(figsize=(8.0, 7.1), dpi=dpi, layout="constrained")
    _draw_top(ax, scenario, filled=False, levels=6)
    for vp in plan.vehicles:
        p = np.asarray(vp.path_km)
        ax.plot(p[:, 0], p[:, 1], color="0.5", lw=0.8, ls="--", zorder=4)
        _draw_start_goal(ax, p, colors[vp.sysid])
    lines = {s: ax.plot([], [], color=colors.get(s, "k"), lw=2.4, zorder=6)[0] for s in tracks}
    dots = {s: ax.plot([], [], marker="o", ms=9, color=colors.get(s, "k"), mec="black", ls="none", zorder=7,
                       label=f"UAV {s}")[0] for s in tracks}
    swaps = [(w, e) for e in events or [] for w in e.swaps if w.pos_km is not None and w.t_s is not None]
    dynamic: list = []
    ax.legend(loc="lower right", fontsize=8, framealpha=0.9)
    title = ax.set_title("")

    def draw(t):
        for a in dynamic:
            a.remove()
        dynamic.clear()
        for s, a in tracks.items():
            m = a[:, 0] <= t
            lines[s].set_data(a[m, 1], a[m, 2])
        for s, (x, y) in _positions(tracks, t).items():
            dots[s].set_data([x], [y])
        dynamic.extend(draw_threats(ax, scenario, t_s=t, label=False))
        for w, e in swaps:
            if t >= w.t_s:
                if w.ok and w.sysid in e.new_paths:
                    p = e.new_paths[w.sysid]
                    dynamic.extend(ax.plot(p[:, 0], p[:, 1], color=colors.get(w.sysid, "k"), lw=1.2, ls="-.",
                                           zorder=5))
                dynamic.extend(ax.plot(*w.pos_km[:2], marker="X", ms=10, mfc=colors.get(w.sysid, "k") if w.ok
                                       else "red", mec="black", ls="none", zorder=8))
        news = [th.ident for th in scenario.threats if th.known_s <= t <= th.until_s]
        title.set_text(f"{scenario.name}: t = {t:5.0f} s" + (f"   threats: {', '.join(news)}" if news else ""))
        return []

    anim = FuncAnimation(fig, draw, frames=frame_times(tracks, frames), blit=False)
    path = os.fspath(path)
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    try:
        anim.save(path, writer=PillowWriter(fps=fps), dpi=dpi)
    finally:
        plt.close(fig)
    return path


def save_frames(path_gif, out_dir, indices=(0, 40, 80, -1)) -> list[str]:
    """PNG copies of some frames of a GIF (to look at them); returns their paths."""
    from PIL import Image

    im = Image.open(path_gif)
    n = im.n_frames
    out = []
    for i in indices:
        k = i % n
        im.seek(k)
        p = os.path.join(out_dir, f"{os.path.splitext(os.path.basename(path_gif))[0]}_frame{k:03d}.png")
        im.convert("RGB").save(p)
        out.append(p)
    return out

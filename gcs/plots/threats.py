"""The threats of a scenario (``[[threat]]``: cylinders that appear in flight, may move and may
end) on a top view: where each is when it matters, its label on a white box outside its circle.

A moving threat is drawn where it is at one time, and that time is written beside it: on a plan
picture at ``known_s`` (the plan knows nothing of it; dashed, "not known to the plan"), on a
replay picture at the time a flown vehicle came closest to it (so a track that passes near it is
seen beside the threat as it was then, not where it was at ``known_s``), with its centre's track
from ``known_s`` to ``until_s`` dotted.  Positions km in the scenario's local frame, times s.
"""
from __future__ import annotations

import math

import numpy as np
from matplotlib.patches import Circle

THREAT_FACE = (0.55, 0.0, 0.55, 0.14)
THREAT_EDGE = "purple"
LABEL_BOX = dict(boxstyle="round,pad=0.2", fc="white", ec="purple", lw=0.6, alpha=0.92)
MOVING_SHOWN_S = 600.0  # a moving threat without until_s: its track is drawn this long after known_s


def threat_end_s(th) -> float:
    """The end of a threat's drawn track (s): ``until_s``, or ``known_s`` + 600 s when it stays."""
    return th.until_s if math.isfinite(th.until_s) else th.known_s + MOVING_SHOWN_S


def closest_approach(th, tracks) -> tuple[float, int | None, float]:
    """(time s, sysid, horizontal distance km from the threat's edge) of the flown sample nearest
    to the threat while it exists; (known_s, None, inf) when no track flies while it does.
    ``tracks``: {sysid: (N, 4) t_s, x_km, y_km, z_km}."""
    best = (th.known_s, None, math.inf)
    for s, a in (tracks or {}).items():
        a = np.asarray(a, float)
        if not len(a):
            continue
        m = (a[:, 0] >= th.known_s) & (a[:, 0] <= th.until_s)
        if not m.any():
            continue
        cx, cy = th.centre_at(a[m, 0])
        d = np.hypot(a[m, 1] - cx, a[m, 2] - cy) - th.radius_km
        i = int(np.argmin(d))
        if d[i] < best[2]:
            best = (float(a[m, 0][i]), s, float(d[i]))
    return best


def _label(ax, th, x: float, y: float, text: str) -> list:
    """The threat's label on a white box just outside its circle (north-east of it)."""
    r = th.radius_km / math.sqrt(2.0)
    return [ax.annotate(text, (x + r, y + r), xytext=(4, 4), textcoords="offset points", fontsize=7,
                        color="purple", ha="left", va="bottom", bbox=LABEL_BOX, zorder=9)]


def _track(ax, th, label) -> list:
    """A moving threat's centre from known_s to its end (dotted, an arrow at the end)."""
    ts = np.linspace(th.known_s, threat_end_s(th), 30)
    c = np.column_stack(th.centre_at(ts))
    out = ax.plot(c[:, 0], c[:, 1], color=THREAT_EDGE, lw=1.2, ls=":", zorder=3.5, label=label)
    out.append(ax.annotate("", c[-1], xytext=c[-2], arrowprops={"arrowstyle": "->", "color": THREAT_EDGE}))
    return out


def draw_threats(ax, scenario, *, tracks=None, planned: bool = False, label: bool = True) -> list:
    """Every ``[[threat]]`` on the top view ``ax``; returns the artists.

    ``planned``: a plan picture (the threat at ``known_s``, dashed outline, "not known to the
    plan"); else a replay picture: a static threat where it is, a moving one where it was when
    a vehicle of ``tracks`` came closest (:func:`closest_approach`), with the time, the vehicle
    and its distance from the edge in the label, and that vehicle's position then as a small
    ring on its track."""
    out = []
    for i, th in enumerate(scenario.threats):
        t, who, gap = (th.known_s, None, math.inf) if planned else closest_approach(th, tracks)
        x, y = (float(v) for v in th.centre_at(t))
        first = label and i == 0
        lab = ("threat, not known to the plan (at known_s)" if planned else
               "threat (where it was when a vehicle came closest)") if first else None
        out.append(ax.add_patch(Circle((x, y), th.radius_km, facecolor=THREAT_FACE, edgecolor=THREAT_EDGE,
                                       lw=1.6, ls="--" if planned else "-", zorder=3.5, label=lab)))
        text = f"{th.ident}: known {th.known_s:g} s"
        if math.isfinite(th.until_s):
            text += f", gone {th.until_s:g} s"
        if th.moving:
            text += f"\ndrawn at t = {t:.0f} s"
            out += _track(ax, th, "moving threat's centre, known_s to until_s" if first else None)
        if who is not None:
            text += f"\nclosest: UAV {who}, {1000 * gap:.0f} m outside" if gap >= 0 else \
                f"\nUAV {who} INSIDE by {-1000 * gap:.0f} m"
            a = np.asarray(tracks[who], float)
            px, py = np.interp(t, a[:, 0], a[:, 1]), np.interp(t, a[:, 0], a[:, 2])
            out += ax.plot([px], [py], marker="o", ms=7, mfc="none", mec=THREAT_EDGE, mew=1.5, ls="none", zorder=8)
        out += _label(ax, th, x, y, text)
    return out


def draw_threats_at(ax, scenario, t_s: float) -> list:
    """The threats that exist at ``t_s`` (s), where they are then (the animation's frames)."""
    out = []
    for th in scenario.threats:
        if th.known_s <= t_s <= th.until_s:
            x, y = (float(v) for v in th.centre_at(t_s))
            out.append(ax.add_patch(Circle((x, y), th.radius_km, facecolor=THREAT_FACE, edgecolor=THREAT_EDGE,
                                           lw=1.8, zorder=3.5)))
    return out

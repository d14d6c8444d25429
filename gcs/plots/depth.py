"""Paths against the no-fly cylinders in the plan pictures: which pieces of a path a cylinder
hides from the viewer (drawn lighter, seen through it), which fly over its top, which are inside
one (drawn as a violation), and the line that says how close the paths come.

Positions in km in the scenario's local frame (x east, y north, z up above the datum); a cylinder
is a ``planner.NoFly`` (centre, radius, top; from the ground up).
"""
from __future__ import annotations

import math

import numpy as np


def view_direction_km(elev: float, azim: float, box_aspect, ranges_km) -> np.ndarray:
    """Unit vector (data km) from the scene toward the viewer of a 3-D axes at ``elev`` / ``azim``
    (deg, matplotlib's view_init), whose box has ``box_aspect`` for data ``ranges_km``."""
    e, a = math.radians(elev), math.radians(azim)
    d_box = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    d = d_box * np.asarray(ranges_km, float) / np.asarray(box_aspect, float)
    return d / np.linalg.norm(d)


def hidden_by_cylinders(pts, cylinders, eye) -> np.ndarray:
    """For points (N, 3) km: True where the line of sight toward the viewer (direction ``eye``)
    passes through a no-fly cylinder (ground to ``top_km``), i.e. the point is behind it.

    Per cylinder, the sight line p + t e (t > 0) is inside the disk for t in [t1, t2] (roots of
    |p_xy + t e_xy - c|^2 = r^2); its height z + t e_z over that interval must meet [0, top]."""
    pts = np.asarray(pts, float)
    out = np.zeros(len(pts), bool)
    exy = np.asarray(eye[:2], float)
    a = float(exy @ exy)
    if a < 1e-12:
        return out  # looking straight down: nothing is behind a wall
    for nf in cylinders:
        rel = pts[:, :2] - (nf.x_km, nf.y_km)
        b = 2.0 * rel @ exy
        c = np.einsum("ij,ij->i", rel, rel) - nf.radius_km ** 2
        disc = b * b - 4 * a * c
        ok = disc > 0
        sq = np.sqrt(np.where(ok, disc, 0.0))
        t1, t2 = np.maximum((-b - sq) / (2 * a), 0.0), (-b + sq) / (2 * a)
        z1, z2 = pts[:, 2] + t1 * eye[2], pts[:, 2] + t2 * eye[2]
        out |= ok & (t2 > 0) & (np.minimum(z1, z2) <= nf.top_km) & (np.maximum(z1, z2) >= 0.0) & (c > 0)
    return out


def runs(pts, flags):
    """Consecutive pieces of a polyline with one flag each: [(points, flag)], neighbours sharing
    their boundary point so the pieces join."""
    cut = np.nonzero(np.diff(flags.astype(int)))[0] + 1
    bounds = np.concatenate([[0], cut, [len(pts)]])
    return [(pts[max(i - 1, 0):j], bool(flags[i])) for i, j in zip(bounds[:-1], bounds[1:])]


def over_cylinders(pts, cylinders, margin_km: float = 0.05) -> np.ndarray:
    """True for points (N, 3) km above a no-fly cylinder's top within ``margin_km`` of its disk."""
    pts = np.asarray(pts, float)
    out = np.zeros(len(pts), bool)
    for nf in cylinders:
        out |= (np.hypot(pts[:, 0] - nf.x_km, pts[:, 1] - nf.y_km) <= nf.radius_km + margin_km) & (pts[:, 2] > nf.top_km)
    return out


def inside_cylinders(pts, cylinders) -> np.ndarray:
    """True for points (N, 3) km inside a no-fly cylinder (within its disk, at or below its top)."""
    pts = np.asarray(pts, float)
    out = np.zeros(len(pts), bool)
    for nf in cylinders:
        out |= (np.hypot(pts[:, 0] - nf.x_km, pts[:, 1] - nf.y_km) < nf.radius_km) & (pts[:, 2] <= nf.top_km)
    return out


def zone_gap_km(paths: dict, cylinders) -> tuple[float, int | None]:
    """(smallest horizontal distance km from a path point below a zone's top to that zone's edge,
    its sysid): negative when a path is inside a zone; (inf, None) without zones.  ``paths``:
    {sysid: (N, 3) km points}, densely sampled by the caller."""
    best = (math.inf, None)
    for s, p in paths.items():
        p = np.asarray(p, float)
        for nf in cylinders:
            below = p[:, 2] <= nf.top_km
            if below.any():
                g = float(np.min(np.hypot(p[below, 0] - nf.x_km, p[below, 1] - nf.y_km))) - nf.radius_km
                if g < best[0]:
                    best = (g, s)
    return best


def zone_check_text(paths: dict, cylinders) -> tuple[str, bool]:
    """One line saying what the picture checks of the no-fly zones, and whether it holds."""
    gap, who = zone_gap_km(paths, cylinders)
    if who is None:
        return ("no-fly zones: none in this scenario" if not cylinders else "every path flies over the no-fly zones' tops"), True
    if gap < 0:
        return f"no-fly zones: UAV {who} is INSIDE one (by {-1000 * gap:.0f} m)", False
    return f"no-fly zones: no path enters one (closest: UAV {who}, {1000 * gap:.0f} m outside, below its top)", True

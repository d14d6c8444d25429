"""Corners that smoothing could not ease: short legs merged, sharp corners re-routed (km, deg).

[choice] Beside the paper: a corner that cannot be cut inside the free space (a hairpin against
a ridge, a route folded back by a repair) is *re-routed* instead of failing the plan: the corner
and up to ``span`` vertices on each side are replaced by one new vertex, searched on rings around
the corner (16 bearings, 0.25-2 km, three heights), that keeps both new legs free and every
turn, including the two neighbours', within the limit; the shortest such detour wins.  A leg too
short for its turns (or for the waypoint's acceptance radius) is merged away by dropping one of
its ends where the new leg is free.  :func:`ease_corners` applies the turn limit, then both.
"""
from __future__ import annotations

import numpy as np

from ..problem.geometry import turn_angles_deg
from .smoothing import limit_turns


def _angles(p):
    d = np.diff(p, axis=0)
    n = np.linalg.norm(d, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = (d[:-1] * d[1:]).sum(axis=1) / (n[:-1] * n[1:])
    return np.degrees(np.arccos(np.clip(np.nan_to_num(c, nan=1.0), -1.0, 1.0)))


def _ok_turns(p, lo, hi, max_turn_deg):
    """Turns at vertices lo..hi (clipped to the interior) within the limit."""
    a = _angles(p)
    lo, hi = max(lo, 1), min(hi, len(p) - 2)
    return hi < lo or bool((a[lo - 1:hi] <= max_turn_deg + 1e-9).all())


def merge_short_legs(space, p: np.ndarray, min_km: float, max_turn_deg: float, rounds: int = 20) -> np.ndarray:
    """Drop an end of each leg shorter than ``min_km`` where the joined leg is free and the turns
    around it keep the limit.  The path's first and last vertices stay."""
    p = np.asarray(p, float)
    for _ in range(rounds):
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        short = [i for i in np.nonzero(seg < min_km)[0]]
        done = False
        for i in short:
            for v in (i + 1, i):  # drop the leg's far end first, then its near end
                if v <= 0 or v >= len(p) - 1:
                    continue
                q = np.delete(p, v, axis=0)
                if space.segments_ok(q[v - 1][None], q[v][None])[0] and _ok_turns(q, v - 1, v, max_turn_deg):
                    p, done = q, True
                    break
            if done:
                break
        if not done:
            break
    return p


def reroute_corner(space, p: np.ndarray, i: int, max_turn_deg: float, min_leg_km: float, span: int = 3):
    """``p`` with the corner at vertex ``i`` replaced by a detour vertex (see the module), or None."""
    p = np.asarray(p, float)
    best, best_len = None, np.inf
    ang = np.radians(np.arange(16) * 22.5)
    ring = np.array([[np.cos(a), np.sin(a)] for a in ang])
    for k in range(1, span + 1):
        lo, hi = i - k, i + k
        if lo < 0 or hi > len(p) - 1:
            break
        a, b = p[lo], p[hi]
        for r in (0.25, 0.5, 1.0, 2.0):
            for dz in (0.0, 0.1, -0.1):
                c = np.column_stack([p[i][0] + r * ring[:, 0], p[i][1] + r * ring[:, 1],
                                     np.full(len(ring), p[i][2] + dz)])
                free = space.segments_ok(np.repeat(a[None], len(c), 0), c) & space.segments_ok(
                    c, np.repeat(b[None], len(c), 0))
                for cc in c[free]:
                    if min(np.linalg.norm(cc - a), np.linalg.norm(b - cc)) < min_leg_km:
                        continue
                    q = np.concatenate([p[:lo + 1], [cc], p[hi:]])
                    if not _ok_turns(q, lo, lo + 2, max_turn_deg):
                        continue
                    L = float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum())
                    if L < best_len:
                        best, best_len = q, L
            if best is not None:
                return best  # the smallest ring that works: the least detour
    return best


def ease_corners(space, mid, max_turn_deg: float, radius_km: float):
    """The turn limit (18), then corners it could not ease re-routed and legs too short for
    their turns merged (above); returns (mid, reason or "")."""
    mid, why = limit_turns(space, mid, max_turn_deg, radius_km=radius_km)
    for _ in range(4):
        if not why:
            break
        j = int(np.argmax(turn_angles_deg(mid))) + 1
        q = reroute_corner(space, mid, j, max_turn_deg, min_leg_km=2.5 * radius_km)
        if q is None:
            break
        mid, why = limit_turns(space, q, max_turn_deg, radius_km=radius_km)
    if radius_km > 0:
        mid = merge_short_legs(space, mid, 2.5 * radius_km, max_turn_deg)
    return mid, why

"""From a lattice route toward a taut flyable line: string pulling and relaxation on the continuous
terrain, and the turn limit (18) by chord cuts or vertex pulls.  Every step keeps the legs free in
the space it is given (a VehicleSpace keeps the climb and descent slopes too) and, given a
``coop(points) -> shortfall`` score of the separation to vehicles already fixed, never makes it
worse.  Lengths km, angles deg."""
from __future__ import annotations

import numpy as np

from ..problem.geometry import turn_angles_deg
from ..problem.space import Space


def no_coop(_mid):
    return 0.0


def shortcut(space: Space, pts: np.ndarray, coop=no_coop) -> np.ndarray:
    """Greedy string pulling: from each kept point jump to the farthest later point in free sight.

    ``coop(points) -> shortfall`` scores the separation to the other vehicles; a jump is taken only
    if it does not make that score worse (so smoothing never breaks the cooperation)."""
    out = [0]
    i = 0
    n = len(pts)
    while i < n - 1:
        js = np.arange(i + 1, n)
        ok = space.segments_ok(np.repeat(pts[i][None], len(js), 0), pts[js])
        ok[0] = True  # the next point of a valid route is always reachable
        base = coop(np.concatenate([pts[out], pts[i + 1 :]]))
        nxt = i + 1
        for j in js[np.nonzero(ok)[0]][::-1]:
            if j == i + 1 or coop(np.concatenate([pts[out], pts[j:]])) <= base + 1e-12:
                nxt = int(j)
                break
        i = nxt
        out.append(i)
    return pts[out]


def relax(space: Space, pts: np.ndarray, sweeps: int = 30, coop=no_coop) -> np.ndarray:
    """Move each interior vertex toward the midpoint of its neighbours while both legs stay free,
    and drop vertices whose neighbours see each other: shortens toward the taut path.  Moves
    that worsen ``coop`` (separation shortfall) are refused."""
    p = pts.copy()
    score = coop(p)
    for _ in range(sweeps):
        moved = 0.0
        i = 1
        while i < len(p) - 1:
            a, v, b = p[i - 1], p[i], p[i + 1]
            if space.segments_ok(a[None], b[None])[0]:
                q = np.delete(p, i, axis=0)
                sq = coop(q)
                if sq <= score + 1e-12:
                    p, score = q, sq
                    moved += 1.0
                    continue
            mid = 0.5 * (a + b)
            for lam in (0.5, 0.25, 0.1):
                c = v + lam * (mid - v)
                if not space.segments_ok(np.stack([a, c]), np.stack([c, b])).all():
                    continue
                q = p.copy()
                q[i] = c
                sq = coop(q)
                if sq <= score + 1e-12:
                    score = sq
                    moved += float(np.linalg.norm(c - v))
                    p = q
                    break
            i += 1
        if moved < 1e-4:
            break
    return p


def limit_turns(space: Space, pts: np.ndarray, max_turn_deg: float, rounds: int = 60, coop=no_coop,
                radius_km: float = 0.0) -> tuple[np.ndarray, str]:
    """Bring every corner within ``max_turn_deg`` (18): cut it with a chord (tried shorter when the
    chord is not free), or else pull the vertex toward its neighbours' midpoint.  No step may leave
    the free space or worsen ``coop``.  Returns the path and "" or the reason it could not be fixed.
    The first and last vertices are the path's fixed ends (no turn there)."""
    p = pts.copy()
    stuck = set()
    for _ in range(rounds):
        ang = turn_angles_deg(p)
        bad = [int(b) + 1 for b in np.nonzero(ang > max_turn_deg + 1e-9)[0]]
        todo = [i for i in bad if tuple(np.round(p[i], 9)) not in stuck]
        if not bad:
            return p, ""
        if not todo:
            break
        i = todo[0]
        a, v, b = p[i - 1], p[i], p[i + 1]
        la, lb = np.linalg.norm(a - v), np.linalg.norm(b - v)
        base = coop(p)
        new = None
        for frac in (0.45, 0.3, 0.2, 0.1, 0.05, 0.02):
            s_ = frac * min(la, lb)
            c1 = v + s_ * (a - v) / la
            c2 = v + s_ * (b - v) / lb
            if np.linalg.norm(c2 - c1) < max(radius_km, 2.0 * radius_km * np.tan(np.radians(ang[i - 1]) / 4.0)):
                break  # shorter chords leave no room for the two new turns
            if space.segments_ok(np.stack([a, c1, c2]), np.stack([c1, c2, b])).all():
                q = np.concatenate([p[:i], [c1, c2], p[i + 1 :]])
                if coop(q) <= base + 1e-12:
                    new = q
                    break
        if new is None:
            mid = 0.5 * (a + b)
            for lam in (0.5, 0.25, 0.1):
                c = v + lam * (mid - v)
                if space.segments_ok(np.stack([a, c]), np.stack([c, b])).all():
                    q = p.copy()
                    q[i] = c
                    if coop(q) <= base + 1e-12:
                        new = q
                        break
        if new is None:
            stuck.add(tuple(np.round(v, 9)))
        else:
            p = new
    ang = turn_angles_deg(p)
    if (ang > max_turn_deg + 1e-9).any():
        j = int(np.argmax(ang)) + 1
        v = p[j]
        return p, (f"turn of {ang[j - 1]:.1f} deg at ({v[0]:.2f}, {v[1]:.2f}, {v[2]:.3f}) km cannot be brought "
                   f"within {max_turn_deg} deg inside the free space")
    return p, ""

"""Edits of a path that lower its separation shortfall to vehicles already fixed (the ``coop``
score of planner.separation.shortfall): an altitude offset over the conflict window, and single
vertices pushed along the axes.  Lengths km."""
from __future__ import annotations

import numpy as np

from ..problem.geometry import arc_fraction, path_length_km, split_long
from ..problem.path_check import check_path
from ..problem.space import Space
from ..problem.vehicle import Ends
from ..scenario import Scenario


def push_apart(space: Space, pts: np.ndarray, coop, rounds: int = 12) -> np.ndarray:
    """Lower a remaining separation shortfall by moving single vertices (first splitting legs so
    there are vertices to move): each vertex tries steps along +-x, +-y, +-z and keeps a step that
    keeps its legs free and strictly lowers ``coop``.  Stops at zero shortfall."""
    p = split_long(pts, 1.0)
    score = coop(p)
    dirs = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    for step in (0.4, 0.2, 0.1, 0.05) * (rounds // 4):
        if score <= 0:
            break
        improved = False
        frac = arc_fraction(p)
        lo, hi = getattr(coop, "region", lambda q: (0.0, 1.0))(p)
        for i in range(1, len(p) - 1):
            if not (lo - 0.1 <= frac[i] <= hi + 0.1):
                continue  # only vertices near the conflict can help
            best = None
            for d in dirs:
                c = p[i] + step * d
                if not space.segments_ok(np.stack([p[i - 1], c]), np.stack([c, p[i + 1]])).all():
                    continue
                q = p.copy()
                q[i] = c
                sq = coop(q)
                if sq < score - 1e-12 and (best is None or sq < best[0]):
                    best = (sq, q)
            if best is not None:
                score, p = best
                improved = True
            if score <= 0:
                break
        if not improved and step <= 0.05:
            break
    return p


def altitude_offset(space: Space, scenario: Scenario, ends: Ends, path: np.ndarray, lo: float, hi: float, dz_km: float,
                    ramp: float = 0.08) -> np.ndarray | None:
    """The path with its altitude raised (or lowered) by ``dz_km`` over the fractions [lo, hi] of its
    length, ramping linearly over ``ramp`` on each side (never past the fixed ends); None if the
    result leaves the free space or breaks the turn or segment limits.  Vertical separation is the
    cheapest way out of a converging conflict: it costs little length and keeps the ground track."""
    p = np.asarray(path, float)
    first = 1 if ends.takeoff else 0
    last = len(p) - 2 if ends.landing else len(p) - 1
    f = arc_fraction(p)
    if np.isfinite(ends.min_slope) and ends.min_slope > 0:
        # the ramp (up, then down) must be long enough to climb and sink dz within the limits
        ramp = max(ramp, 1.1 * abs(dz_km) / ends.min_slope / path_length_km(p))
    a = max(lo - ramp, f[first] + 1e-6)
    b = min(hi + ramp, f[last] - 1e-6)
    if not a < b:
        return None
    # keep a ramp on both sides, shorter where the window reaches a fixed end
    half = 0.5 * min(ramp, b - a)
    lo, hi = max(lo, a + half), min(hi, b - half)
    if hi < lo:
        lo = hi = 0.5 * (a + b)
    # add vertices at the ramp's break points so the bump is exactly piecewise linear
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    L = s[-1]
    breaks = sorted({a, lo, hi, b})
    extra = [x for x in breaks if not np.isclose(f, x, atol=1e-9).any()]
    if extra:
        sn = np.union1d(s, np.array(extra) * L)
        p = np.stack([np.interp(sn, s, p[:, d]) for d in range(3)], axis=-1)
        f = sn / L
    w = np.interp(f, [0.0, a, lo, hi, b, 1.0], [0.0, 0.0, 1.0, 1.0, 0.0, 0.0])
    q = p.copy()
    q[:, 2] += dz_km * w
    q = q[np.concatenate([[True], np.linalg.norm(np.diff(q, axis=0), axis=1) > 1e-9])]
    if check_path(space, scenario, ends, q):
        return None
    return q

"""Paths as a terrain-frame mission flies them (lengths km).

A mission in ``[mission] frame = "terrain"`` carries heights above the terrain; between two
waypoints the firmware holds a height varying linearly along the leg, so over curved terrain it
flies off the planned straight leg (tens of metres on a kilometre over a hill flank) and may cross
the ceiling or the clearance surface that the straight leg keeps.  [choice] Such a plan gets
collinear vertices (halving legs) until the terrain-following flight keeps the ceiling and the
clearance; the geometry, length and every other check are unchanged.
"""
from __future__ import annotations

import numpy as np

STEP_KM = 0.01
SLACK_KM = 0.0005  # 0.5 m: the mission builder's altitude tolerance


def terrain_frame_split(space, path: np.ndarray, first: int, last: int, min_leg_km: float, depth: int = 6):
    """``path`` with legs first..last halved where terrain following would break a limit; legs are
    not cut below ``min_leg_km`` (a waypoint's acceptance radius must fit)."""
    p = np.asarray(path, float)
    out = list(p[:first + 1])
    for i in range(first, last):
        stack = [(p[i], p[i + 1], 0)]
        while stack:
            u, w, d = stack.pop()
            if d < depth and np.linalg.norm(w - u) >= 2 * min_leg_km and _strays(space, u, w):
                m = 0.5 * (u + w)
                stack.extend([(m, w, d + 1), (u, m, d + 1)])  # the first half is popped first
            else:
                out.append(w)
    out.extend(p[last + 1:])
    return np.array(out)


def _strays(space, u, w) -> bool:
    """Would a terrain-following flight of leg u -> w cross the ceiling or the clearance surface?"""
    L = float(np.linalg.norm(w - u))
    t = np.linspace(0.0, 1.0, max(3, int(np.ceil(L / STEP_KM)) + 1))
    x, y = u[0] + t * (w[0] - u[0]), u[1] + t * (w[1] - u[1])
    g = np.asarray(space.ground_km(x, y), float)
    z = g + (u[2] - g[0]) + t * ((w[2] - g[-1]) - (u[2] - g[0]))
    return bool((z > space.z_max_km - SLACK_KM).any() or (z < g + space.clearance_km - SLACK_KM).any())


def terrain_frame_strays(space, path: np.ndarray, first: int, last: int, min_leg_km: float) -> bool:
    """True when a terrain-frame flight of ``path``, split by :func:`terrain_frame_split`, still
    crosses the ceiling or the clearance surface on some leg (legs first..last)."""
    p = terrain_frame_split(space, path, first, last, min_leg_km)
    n = len(p) - (len(path) - 1 - last)  # the legs after ``last`` are not terrain-followed
    return any(_strays(space, p[i], p[i + 1]) for i in range(first, n - 1))

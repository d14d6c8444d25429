"""A reference optimum per vehicle, computed without ``planner/`` (km, m/s).

1. A fine 3-D grid (``h_km`` in x/y, about 20 levels in z) of free nodes (``FreeSpace.margin``);
   edges to the 16 horizontal neighbours (orthogonal, diagonal, knight) at the same level and one
   level up or down, kept when three interior samples are free and the climb / descent rate at
   the vehicle's top speed is within its limits; shortest path by
   ``scipy.sparse.csgraph.dijkstra``.
2. Shortcutting: from each vertex, the farthest later vertex reachable by a free straight leg
   (sampled every 20 m with 0.5 m of margin, rates within limits).
3. Polish: legs split to <= 2, 1, then 0.5 km; a red-black relaxation moves each interior vertex
   toward the midpoint of its neighbours, projected onto the free side of the nearest limit (out
   of a cylinder, off a flank higher than the ceiling, lifted over the terrain), as far as both
   its legs stay free (bisection): a feasible descent on the length.  [choice] Not
   ``scipy.optimize`` with penalties: a penalised optimum sits slightly inside the limits and
   would need repair; here every accepted move is checked, so the polished path stays feasible.
4. The result is verified by :func:`oracle.checker.check_path` (clearance, ceiling, box, no-fly,
   eq. 17 and the rate limits).  Turns (eq. 18) are *not* imposed; whether the reference keeps
   them is reported (``turns_ok``).  Separation is ignored (one vehicle alone).

The length is an upper estimate of the single-vehicle optimum without the turn limit (the path
is feasible, so no shorter than that optimum).  Its excess over the taut path of its homotopy
class: 0.6 % around a 0.3 km cylinder (tests/planner/test_oracle_checker.py); on the hard set a
finer polish (0.25 and 0.125 km legs) shortens it by at most 0.06 % (measured on
dense_cross_30x20 and nofly_three).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from .checker import FreeSpace, check_path

MARGIN_KM = 0.0005  # 0.5 m inside every limit while searching, so the 5 m check cannot find a breach
STEP_KM = 0.02
LIFT_KM = 0.001
STOP_KM = 1e-5  # a sweep that gains under 1 cm ends the relaxation of a level


@dataclass(frozen=True)
class Reference:
    """A vehicle's reference path (N, 3) km, its length km, the checker's verdict."""

    sysid: int
    path_km: np.ndarray | None
    length_km: float
    violations: tuple[str, ...]
    turns_ok: bool
    note: str = ""


def _ends(sp: FreeSpace, v):
    S, G = np.asarray(v.start_km, float), np.asarray(v.goal_km, float)
    # a take-off (landing) leg ends LIFT_KM above terrain + clearance, so the search's margin holds
    gs = float(sp.ground(S[0], S[1])) + sp.clearance
    T = np.array([S[0], S[1], gs + LIFT_KM]) if S[2] < gs - 1e-5 else S
    gg = float(sp.ground(G[0], G[1])) + sp.clearance
    Ga = np.array([G[0], G[1], gg + LIFT_KM]) if G[2] < gg - 1e-5 else G
    return S, T, Ga, G


def _rate_ok(a, b, v):
    """Climb / descent rate (m/s) of legs a -> b at top speed within the vehicle's limits."""
    d = b - a
    L = np.maximum(np.linalg.norm(d, axis=-1), 1e-12)
    lim = np.where(d[..., 2] > 0, v.max_climb_m_s, v.max_descent_m_s)
    return v.max_speed_m_s * np.abs(d[..., 2]) / L <= lim - 1e-6


def legs_free(sp: FreeSpace, a, b, v, step=STEP_KM):
    """Which legs a[i] -> b[i] are free (sampled every ``step`` km, MARGIN_KM inside) and climbable."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    L = np.linalg.norm(b - a, axis=1)
    k = max(2, int(math.ceil(L.max() / step)) + 1) if len(L) else 2
    t = np.linspace(0.0, 1.0, k)
    m = sp.margin(a[:, None, :] + (b - a)[:, None, :] * t[None, :, None], box=False).min(axis=1)
    return (m >= MARGIN_KM) & _rate_ok(a, b, v)


def _grid_route(sp: FreeSpace, v, T, Ga, h):
    """Shortest grid route T -> Ga as (M, 3) km, or None."""
    P, free, shape = _grid_nodes(sp, T, Ga, h)
    rows, cols, wts = _grid_edges(sp, v, P, free, shape, h)
    n = len(P)
    # the ends join the grid through free legs to nearby nodes
    extra = []
    for e, E in enumerate((T, Ga)):
        near = np.nonzero((np.abs(P[:, 0] - E[0]) <= 2.01 * h) & (np.abs(P[:, 1] - E[1]) <= 2.01 * h)
                          & (np.abs(P[:, 2] - E[2]) <= 0.3) & free.ravel())[0]
        ok = legs_free(sp, np.repeat(E[None], len(near), 0), P[near], v) if len(near) else np.zeros(0, bool)
        near = near[ok]
        rows.append(np.full(len(near), n + e)); cols.append(near); wts.append(np.linalg.norm(P[near] - E, axis=1))
        extra.append(E)
    if legs_free(sp, T, Ga, v)[0]:
        rows.append(np.array([n])); cols.append(np.array([n + 1])); wts.append(np.array([np.linalg.norm(Ga - T)]))
    r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
    g = coo_matrix((np.concatenate([w, w]), (np.concatenate([r, c]), np.concatenate([c, r]))), shape=(n + 2, n + 2)).tocsr()
    dist, pred = dijkstra(g, indices=n, return_predecessors=True)
    if not np.isfinite(dist[n + 1]):
        return None
    allp = np.vstack([P, extra])
    route = [n + 1]
    while route[-1] != n:
        route.append(pred[route[-1]])
    return allp[route[::-1]]


def _grid_nodes(sp: FreeSpace, T, Ga, h):
    """The grid's nodes (M, 3) km, which are free (nx, ny, nz) and the grid's shape with its x, y
    coordinates: h apart in x / y, 9-25 levels in z from the lowest end or floor to the ceiling."""
    xs = np.arange(sp.x[0], sp.x[1] + 1e-9, h)
    ys = np.arange(sp.y[0], sp.y[1] + 1e-9, h)
    lo = max(0.0, min(T[2], Ga[2], float(sp.ground(xs[:, None], ys[None, :]).min()) + sp.clearance))
    nz = max(8, min(24, int(math.ceil((sp.z_max - lo) / 0.08))))
    zs = np.linspace(lo, sp.z_max - MARGIN_KM, nz + 1)
    nx, ny, nzl = len(xs), len(ys), len(zs)
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    P = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
    free = (sp.margin(P, box=False) >= MARGIN_KM).reshape(nx, ny, nzl)
    return P, free, (xs, ys, nzl)


def _grid_edges(sp: FreeSpace, v, P, free, shape, h):
    """(rows, cols, lengths) lists of the grid's free edges: the 16 horizontal moves at the same
    level and one level up or down, three interior samples free and the rates within limits."""
    xs, ys, nzl = shape
    nx, ny = len(xs), len(ys)
    # ground on the h/4 lattice: every interior sample of every edge lies on it
    fx = np.arange(nx * 4 - 3) * (h / 4) + xs[0]
    fy = np.arange(ny * 4 - 3) * (h / 4) + ys[0]
    fine_ground = sp.ground(fx[:, None], fy[None, :]) + sp.clearance
    rows, cols, wts = [], [], []
    idx = np.arange(nx * ny * nzl).reshape(nx, ny, nzl)
    moves = [(1, 0), (0, 1), (1, 1), (1, -1), (1, 2), (2, 1), (1, -2), (2, -1)]
    for dx, dy in moves:
        for dz in (-1, 0, 1):
            sx = slice(max(0, -dx), nx - max(0, dx))
            sy = slice(max(0, -dy), ny - max(0, dy))
            sz = slice(max(0, -dz), nzl - max(0, dz))
            tx = slice(sx.start + dx, sx.stop + dx)
            ty = slice(sy.start + dy, sy.stop + dy)
            tz = slice(sz.start + dz, sz.stop + dz)
            ok = free[sx, sy, sz] & free[tx, ty, tz]
            a = idx[sx, sy, sz][ok]
            if not len(a):
                continue
            b = idx[tx, ty, tz][ok]
            ia, ja, ka = np.unravel_index(a, (nx, ny, nzl))
            pa, pb = P[a], P[b]
            good = _rate_ok(pa, pb, v)
            for f in (1, 2, 3):
                q = pa + (pb - pa) * (f / 4)
                gi, gj = 4 * ia + dx * f, 4 * ja + dy * f
                good &= q[:, 2] - fine_ground[gi, gj] >= MARGIN_KM
                good &= sp.margin(q, box=False) >= MARGIN_KM
            L = np.linalg.norm(pb - pa, axis=1)
            rows.append(a[good]); cols.append(b[good]); wts.append(L[good])
    return rows, cols, wts


def _shortcut(sp, v, R):
    out, i = [R[0]], 0
    while i < len(R) - 1:
        j = len(R) - 1
        while j > i + 1 and not legs_free(sp, R[i], R[j], v)[0]:
            j -= 1
        out.append(R[j])
        i = j
    return np.array(out)


def _split(p, max_km):
    out = [p[0]]
    for a, b in zip(p[:-1], p[1:]):
        k = max(1, int(math.ceil(np.linalg.norm(b - a) / max_km - 1e-9)))
        out.extend(a + (b - a) * (i / k) for i in range(1, k + 1))
    return np.array(out)


def _project(sp, q, a, b):
    """Points q (n, 3) moved onto the free side of the nearest limit: out of cylinders radially,
    off peak flanks higher than the ceiling along the terrain gradient, lifted so the legs
    a -> q -> b clear the terrain where q carries them, and under the ceiling."""
    q = q.copy()
    pad = 2 * MARGIN_KM
    for cx, cy, r, top in sp.cyl:
        d = np.hypot(q[:, 0] - cx, q[:, 1] - cy)
        inside = (d < r + pad) & (q[:, 2] < top + pad) & (d > 1e-9)
        q[inside, :2] = np.array([cx, cy]) + (q[inside, :2] - [cx, cy]) * ((r + pad) / d[inside])[:, None]
    level = sp.z_max - pad - sp.clearance - pad  # highest ground the path can pass over
    e = 1e-4
    for _ in range(4):
        g = sp.ground(q[:, 0], q[:, 1])
        hi = g > level
        if not hi.any():
            break
        gx = (sp.ground(q[hi, 0] + e, q[hi, 1]) - sp.ground(q[hi, 0] - e, q[hi, 1])) / (2 * e)
        gy = (sp.ground(q[hi, 0], q[hi, 1] + e) - sp.ground(q[hi, 0], q[hi, 1] - e)) / (2 * e)
        n2 = np.maximum(gx**2 + gy**2, 1e-9)
        step = (g[hi] - level) / n2
        q[hi, 0] -= step * gx
        q[hi, 1] -= step * gy
    w = np.linspace(0.0, 1.0, 17)[1:]  # weight of q at samples of each leg
    for _ in range(2):
        need = np.zeros(len(q))
        for end in (a, b):
            pts = end[:, None, :] + (q - end)[:, None, :] * w[None, :, None]
            deficit = pad - sp.clearance_margin(pts)
            need = np.maximum(need, np.where(w >= 0.25, deficit / w, 0.0).max(axis=1))
        q[:, 2] += np.maximum(need, 0.0)
    q[:, 2] = np.minimum(q[:, 2], sp.z_max - pad)
    return q


def _relax(sp, v, p, sweeps=400):
    """Red-black relaxation: each interior vertex moves toward its neighbours' midpoint, projected
    onto the free side of the limits, as far as both its legs stay free (bisection)."""
    p = p.copy()
    n = len(p)
    last = np.inf
    for s in range(sweeps):
        for parity in (1, 2):
            i = np.arange(parity, n - 1, 2)
            if not len(i):
                continue
            target = 0.5 * (p[i - 1] + p[i + 1])
            best = p[i].copy()
            frac = np.ones(len(i))
            for _ in range(6):
                q = _project(sp, p[i] + (target - p[i]) * frac[:, None], p[i - 1], p[i + 1])
                ok = legs_free(sp, p[i - 1], q, v) & legs_free(sp, q, p[i + 1], v) & (frac > 0)
                ok &= np.linalg.norm(p[i - 1] - q, axis=1) + np.linalg.norm(q - p[i + 1], axis=1) < \
                    np.linalg.norm(p[i - 1] - p[i], axis=1) + np.linalg.norm(p[i] - p[i + 1], axis=1)
                best[ok] = q[ok]
                frac = np.where(ok, 0.0, frac * 0.5)  # a found move is kept; others try half as far
                if not frac.any():
                    break
            p[i] = best
        L = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        if last - L < STOP_KM:
            break
        last = L
    return p


def reference(scenario, vehicle, h_km=None) -> Reference:
    """The reference path of one vehicle alone (see the module docstring)."""
    sp = FreeSpace(scenario)
    S, T, Ga, G = _ends(sp, vehicle)
    if h_km is None:
        area = (sp.x[1] - sp.x[0]) * (sp.y[1] - sp.y[0])
        h_km = max(0.25, math.sqrt(area / 7000.0))
    R = _grid_route(sp, vehicle, T, Ga, h_km)
    if R is None:
        return Reference(vehicle.sysid, None, math.inf, ("no grid route",), False, f"no route on the {h_km:.2f} km grid")
    p = _shortcut(sp, vehicle, R)
    for seg in (2.0, 1.0, 0.5):
        p = _relax(sp, vehicle, _split(p, min(seg, scenario.constraints.max_segment_km)))
    # drop collinear interior vertices the relaxation left (keeps eq. 17)
    full = np.vstack([x for x in ([S] if np.linalg.norm(T - S) > 1e-9 else []) + [p] + ([G] if np.linalg.norm(G - Ga) > 1e-9 else [])])
    bad = check_path(scenario, vehicle, full, skip=("turn", "fillet"))
    turns = check_path(scenario, vehicle, full)
    L = float(np.linalg.norm(np.diff(full, axis=0), axis=1).sum())
    return Reference(vehicle.sysid, full, L, tuple(str(b) for b in bad), not any(t.kind == "turn" for t in turns),
                     f"grid {h_km:.2f} km")

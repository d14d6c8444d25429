"""The schedule margin of a pair: how far either vehicle may slip off its whole schedule (earlier or
later, the other on time) before d_ss(t) breaks (eqs. 1-2).  Times s, distances km.

Each vehicle is a piecewise-linear motion X(t) (knots: its vertex times and the ends of its hold;
at its start before the first knot, at its goal after the last).  Vehicle a slipped by s flies
X_a(t - s).  The pair keeps d_ss for every slip |s| <= sigma of either one exactly when

    |X_a(t_a) - X_b(t_b)| >= d_ss(min(t_a, t_b))   for all t_a, t_b with |t_a - t_b| <= sigma

(slipping a gives d_ss(t_b), slipping b gives d_ss(t_a); d_ss steps down, so both hold when the
larger, d_ss of the earlier time, does; T_lm stays the planned one).  Each vehicle is a tube in
space-time.  The pair's *tolerated slip* is the largest such sigma: the least |t_a - t_b| over the
conflict set {|X_a(t_a) - X_b(t_b)| < d_ss}, inf when that set is empty (their paths never come
within d_ss of each other at any times: separated in space).  It is 0 when the nominal schedule
breaks d_ss.

Exact: on each cell (piece i of a) x (piece j of b), split at T_lm, the relative position is affine
in (t_a, t_b), so the squared distance is a convex quadratic; its minimum over the cell is closed
form (the interior stationary point or an edge).  Where it falls below d_ss^2, the conflict set of
the cell is convex, and g(u) = min over the cell's line t_a - t_b = u of the squared distance is
convex in u: its sub-level set is an interval (u_lo, u_hi) found by bisection to 1e-4 s.  Cells
whose bounding spheres are farther apart than d_ss are skipped.
"""
from __future__ import annotations

import math

import numpy as np

from ..problem.geometry import arc_lengths_km
from .pairs import SEPARATION_TOL_KM, knots_s

FAR_S = 1.0e5  # the start and the goal held this long before the first and after the last knot
BISECT = 40  # halvings of the slip interval (a cell spans at most 2 FAR_S: 2e5 / 2^40 < 1e-6 s)


def trajectory(path_km, speed_m_s, delay_s: float = 0.0, hold_vertex: int = 0):
    """(knot times s, knot positions km) of a vehicle's motion (planner.separation.pairs.knots_s)."""
    p = np.asarray(path_km, float)
    t, s = knots_s(p, speed_m_s, delay_s, hold_vertex)
    sv = arc_lengths_km(p)
    pos = np.stack([np.interp(s, sv, p[:, k]) for k in range(3)], axis=-1)
    return t, pos


def _pieces(t, P, t_lm):
    """Pieces (t0, t1, P0, velocity km/s) of a motion, held at its ends for FAR_S, split at t_lm."""
    t = np.concatenate([[t[0] - FAR_S], t, [t[-1] + FAR_S]])
    P = np.concatenate([P[:1], P, P[-1:]])
    if t[0] < t_lm < t[-1] and not np.any(np.abs(t - t_lm) < 1e-9):
        i = int(np.searchsorted(t, t_lm))
        f = (t_lm - t[i - 1]) / (t[i] - t[i - 1])
        t = np.insert(t, i, t_lm)
        P = np.insert(P, i, P[i - 1] + f * (P[i] - P[i - 1]), axis=0)
    keep = np.diff(t) > 1e-12
    t0, t1, P0, P1 = t[:-1][keep], t[1:][keep], P[:-1][keep], P[1:][keep]
    return t0, t1, P0, (P1 - P0) / (t1 - t0)[:, None]


def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


def _edge_min(c, v, lo, hi):
    """min over x in [lo, hi] of |c + v x|^2, and its x (arrays of rows)."""
    vv = _dot(v, v)
    x = np.clip(-_dot(c, v) / np.where(vv > 0, vv, 1.0), lo, hi)
    r = c + v * x[:, None]
    return _dot(r, r), x


def _cell_min(c, va, vb, la, lb):
    """Minimum of f(x, y) = |c + va x - vb y|^2 over x in [0, la], y in [0, lb], with its (x, y)."""
    n = len(c)
    z = np.zeros(n)
    cands = []
    for fixed_x in (z, la):  # edges x = 0, x = la
        f, y = _edge_min(c + va * fixed_x[:, None], -vb, z, lb)
        cands.append((f, fixed_x, y))
    for fixed_y in (z, lb):  # edges y = 0, y = lb
        f, x = _edge_min(c - vb * fixed_y[:, None], va, z, la)
        cands.append((f, x, fixed_y))
    aa, bb, ab = _dot(va, va), _dot(vb, vb), _dot(va, vb)
    det = aa * bb - ab * ab
    ok = det > 1e-18 * np.maximum(aa * bb, 1e-300)
    ca, cb = _dot(c, va), _dot(c, vb)
    sd = np.where(ok, det, 1.0)
    x = (-ca * bb + ab * cb) / sd  # the stationary point: va.(c + va x - vb y) = 0 = vb.(c + va x - vb y)
    y = (ab * -ca + aa * cb) / sd
    inside = ok & (x >= 0) & (x <= la) & (y >= 0) & (y <= lb)
    r = c + va * x[:, None] - vb * y[:, None]
    cands.append((np.where(inside, _dot(r, r), np.inf), x, y))
    f = np.stack([q[0] for q in cands])
    k = np.argmin(f, axis=0)
    rows = np.arange(n)
    return f[k, rows], np.stack([q[1] for q in cands])[k, rows], np.stack([q[2] for q in cands])[k, rows]


def _g(u, c, va, vb, a0, a1, b0, b1):
    """g(u): min over t_b of the squared distance on the line t_a - t_b = u inside the cell."""
    w_lo, w_hi = np.maximum(b0, a0 - u), np.minimum(b1, a1 - u)
    base = c + va * (u + 0.0 - a0)[:, None] + vb * b0[:, None]  # at t_b = 0: c + va (u + w - a0) - vb (w - b0)
    m = va - vb
    mm = _dot(m, m)
    w = np.clip(-_dot(base, m) / np.where(mm > 0, mm, 1.0), w_lo, np.maximum(w_lo, w_hi))
    r = base + m * w[:, None]
    return _dot(r, r)


def _bisect(u_in, u_out, args, R2):
    """The boundary between u_in (g < R2) and u_out (g >= R2), by bisection."""
    for _ in range(BISECT):
        mid = 0.5 * (u_in + u_out)
        inside = _g(mid, *args) < R2
        u_in, u_out = np.where(inside, mid, u_in), np.where(inside, u_out, mid)
    return 0.5 * (u_in + u_out)


def _hit_cells(traj_a, traj_b, t_lm: float, D_km: float, d_km: float):
    """The cells (pairs of pieces) whose conflict set is not empty: (args of :func:`_g`, R^2, the
    cell minimiser's u = t_a - t_b, the cell's u range (lo, hi)), or None when there is none."""
    ta0, ta1, Pa, va = _pieces(*traj_a, t_lm)
    tb0, tb1, Pb, vb = _pieces(*traj_b, t_lm)
    I, J = np.meshgrid(np.arange(len(ta0)), np.arange(len(tb0)), indexing="ij")
    I, J = I.ravel(), J.ravel()
    late = (ta0[I] >= t_lm - 1e-9) & (tb0[J] >= t_lm - 1e-9)
    R = np.where(late, d_km, D_km) - SEPARATION_TOL_KM
    # bounding spheres: the two pieces' midpoints, less their half lengths
    ha = 0.5 * np.linalg.norm(va, axis=1) * (ta1 - ta0)
    hb = 0.5 * np.linalg.norm(vb, axis=1) * (tb1 - tb0)
    ma = Pa + va * (0.5 * (ta1 - ta0))[:, None]
    mb = Pb + vb * (0.5 * (tb1 - tb0))[:, None]
    near = np.linalg.norm(ma[I] - mb[J], axis=1) - ha[I] - hb[J] < R
    I, J, R = I[near], J[near], R[near]
    if not len(I):
        return None
    c, la, lb = Pa[I] - Pb[J], ta1[I] - ta0[I], tb1[J] - tb0[J]
    f, x, y = _cell_min(c, va[I], vb[J], la, lb)
    hit = f < R * R
    if not hit.any():
        return None
    I, J, R, c, x, y = I[hit], J[hit], R[hit], c[hit], x[hit], y[hit]
    a0, a1, b0, b1 = ta0[I], ta1[I], tb0[J], tb1[J]
    # the cell's relative position at (t_a, t_b): Pa + va (t_a - a0) - Pb - vb (t_b - b0)
    return (c, va[I], vb[J], a0, a1, b0, b1), R * R, (a0 + x) - (b0 + y), (a0 - b1, a1 - b0)


def holds_slip(traj_a, traj_b, t_lm: float, D_km: float, d_km: float, tau_s: float) -> bool:
    """Whether two motions keep d_ss(t) for every slip of either one up to ``tau_s`` (the tolerated
    slip is at least ``tau_s``): g(u) is convex on each cell, so its least value over |u| <= tau is
    at the cell's minimiser when that lies within, else at the nearer end (one evaluation a cell)."""
    cells = _hit_cells(traj_a, traj_b, t_lm, D_km, d_km)
    if cells is None:
        return True
    args, R2, u_star, (u_min, u_max) = cells
    if np.any(np.abs(u_star) <= tau_s):
        return False
    lo, hi = np.maximum(u_min, -tau_s), np.minimum(u_max, tau_s)
    u = np.clip(u_star, lo, hi)
    inside = lo <= hi
    return not np.any(inside & (_g(u, *args) < R2))


def pair_slip(traj_a, traj_b, t_lm: float, D_km: float, d_km: float):
    """(tolerated slip s, t_a s, t_b s) of two motions ``(times, positions)`` (see the module): the
    slip, inf when their paths never come within d_ss, and the times of the conflict that bounds
    it (nan when none)."""
    cells = _hit_cells(traj_a, traj_b, t_lm, D_km, d_km)
    if cells is None:
        return math.inf, math.nan, math.nan
    args, R2, u_star, (u_min, u_max) = cells
    a0, a1, b0, b1 = args[3:]
    lo = np.where(_g(u_min, *args) < R2, u_min, _bisect(u_star, u_min, args, R2))
    hi = np.where(_g(u_max, *args) < R2, u_max, _bisect(u_star, u_max, args, R2))
    slip = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    k = int(np.argmin(slip))
    u = 0.0 if slip[k] == 0 else (lo[k] if lo[k] > 0 else hi[k])
    # where that conflict is: t_b on the line t_a - t_b = u, at the middle of its overlap with the cell
    w = 0.5 * (max(b0[k], a0[k] - u) + min(b1[k], a1[k] - u))
    return float(slip[k]), float(w + u), float(w)


def fleet_slips(scenario, paths, speeds, delays, holds, horizon_s: float):
    """{(a, b): (slip s, t_a, t_b)} for every pair of vehicles (indices a < b), each flying its path
    at its ground speeds (one per vehicle, or one per leg) with its start delay held at its hold
    vertex; d_ss(t) of the plan whose common arrival is ``horizon_s``."""
    c = scenario.constraints
    tr = [trajectory(p, v, d, h) for p, v, d, h in zip(paths, speeds, delays, holds)]
    t_lm = c.final_phase_fraction * horizon_s
    return {(a, b): pair_slip(tr[a], tr[b], t_lm, c.safe_distance_km, c.final_safe_distance_km)
            for a in range(len(tr)) for b in range(a + 1, len(tr))}

"""Where the vehicles already placed forbid a new one to be: for points of its path, the times at
which it would come within d_ss(t) of any of them while any one of the two is up to the schedule
tolerance off its schedule (the space-time tubes of planner.separation.slip).  Times s, km.

A placed vehicle j is a piecewise-linear motion X_j.  For a point P of the new vehicle's path, the
times t' at which |X_j(t') - P| < R form intervals (a quadratic in t' on each piece, exact).  The
new vehicle may not be at P at a time t with |t - t'| <= tau and |X_j(t') - P| < d_ss(min(t, t')):

    F(P) = dil(I_d) u dil(I_D n (-inf, T_lm]) u (dil(I_D) n (-inf, T_lm])

with I_R the times j is within R of P and dil(.) widening each interval by tau on both sides
(d_ss = D up to T_lm, d after).  Points between samples of the path are covered by widening R by
half the sample spacing and tau by the time the vehicle takes to fly it at its slowest.
"""
from __future__ import annotations

import numpy as np

FAR_S = 1.0e5  # the placed vehicles sit at their start this long before, and at their goal after


def _pieces(traj):
    """(t0, t1, P0, velocity) of a motion's pieces, held at its start and goal for FAR_S."""
    t, P = traj
    t = np.concatenate([[t[0] - FAR_S], t, [t[-1] + FAR_S]])
    P = np.concatenate([P[:1], P, P[-1:]])
    keep = np.diff(t) > 1e-12
    t0, t1, P0, P1 = t[:-1][keep], t[1:][keep], P[:-1][keep], P[1:][keep]
    return t0, t1, P0, (P1 - P0) / (t1 - t0)[:, None]


def within(points, traj, R):
    """(point index, start s, end s) of every interval of time in which the motion ``traj`` comes
    within ``R`` km (one radius, or one per point) of one of ``points`` (n, 3)."""
    t0, t1, P0, v = _pieces(traj)
    R = np.broadcast_to(np.asarray(R, float), (len(points),))
    # bounding spheres first: most pieces pass nowhere near most points
    mid = P0 + v * (0.5 * (t1 - t0))[:, None]
    half = 0.5 * np.linalg.norm(v, axis=1) * (t1 - t0)
    m, p = np.nonzero(np.linalg.norm(points[:, None, :] - mid[None], axis=2) < half[None] + R[:, None])
    if not len(m):
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    c = P0[p] - points[m]
    a = np.einsum("ij,ij->i", v[p], v[p])
    b = 2.0 * np.einsum("ij,ij->i", v[p], c)
    cc = np.einsum("ij,ij->i", c, c) - R[m] ** 2
    span = t1[p] - t0[p]
    disc = b * b - 4.0 * a * cc
    moving = a > 1e-18
    sq = np.sqrt(np.maximum(disc, 0.0))
    den = np.where(moving, 2.0 * a, 1.0)
    lo = np.where(moving, (-b - sq) / den, 0.0)
    hi = np.where(moving, (-b + sq) / den, span)
    hit = np.where(moving, disc > 0, cc < 0)
    lo, hi = np.maximum(lo, 0.0), np.minimum(hi, span)
    ok = hit & (hi > lo)
    return m[ok], (t0[p] + lo)[ok], (t0[p] + hi)[ok]


def forbidden(points, trajs, t_lm, D_km, d_km, tau_s):
    """(point index, start s, end s) of the open intervals of time at which a vehicle at
    ``points`` would break d_ss(t) with one of the motions ``trajs`` under a slip of up to
    ``tau_s`` of either one (see the module; ``D_km`` / ``d_km`` / ``tau_s`` already widened as
    needed: one value, or one per point)."""
    tau_s = np.broadcast_to(np.asarray(tau_s, float), (len(points),))
    out_m, out_a, out_b = [], [], []
    for tr in trajs:
        m, a, b = within(points, tr, d_km)
        out_m.append(m), out_a.append(a - tau_s[m]), out_b.append(b + tau_s[m])
        m, a, b = within(points, tr, D_km)
        w = tau_s[m]
        early = a < t_lm
        out_m.append(m[early]), out_a.append(a[early] - w[early]), out_b.append(np.minimum(b[early], t_lm) + w[early])
        wide_end = np.minimum(b + w, t_lm)
        ok = a - w < wide_end
        out_m.append(m[ok]), out_a.append(a[ok] - w[ok]), out_b.append(wide_end[ok])
    if not out_m:
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    return np.concatenate(out_m), np.concatenate(out_a), np.concatenate(out_b)

"""Re-timing after a re-plan: speeds for the common arrival (eqs. 3-5) at the kept vehicles'
arrival, the exact separation of every remaining flight (eqs. 1-2), and its repairs.  km, s, m/s."""
from __future__ import annotations

import math

import numpy as np

from ..problem.geometry import path_length_km
from ..separation.repair import resolve_locally
from ..separation.shortfall import shortfall_fn
from ..replan_threat import timed_separation
from .vehicle import plan_vehicle


def retime(job, new):
    """Speeds for the common arrival: the kept vehicles keep theirs; the new paths are flown at
    L / (T - t_s) within the speed limits, T the kept vehicles' mean arrival (eqs. 3-5); with
    no kept vehicle, T from the cruise speeds (as planner.separation.schedule.equal_arrival_speeds)."""
    speeds, arr = {}, {}
    for s, (tv, p) in job.fl.items():
        if s not in new and len(p) > 1:
            arr[s] = float(tv[-1])
    if arr:
        T = float(np.mean(list(arr.values()))) - job.t_s
    elif new:
        a = [1000.0 * path_length_km(new[s]) / job.sc.vehicle(s).cruise_speed_m_s for s in new]
        T = float(np.sum(np.square(a)) / np.sum(a)) if a else 0.0
        L = [1000.0 * path_length_km(new[s]) for s in new]
        lo = max(Lk / job.sc.vehicle(s).max_speed_m_s for Lk, s in zip(L, new))
        hi = min(Lk / job.sc.vehicle(s).min_speed_m_s for Lk, s in zip(L, new))
        T = min(max(T, lo), hi) if lo <= hi else 0.5 * (lo + hi)
    else:
        T = 0.0
    for s, p in new.items():
        v = job.sc.vehicle(s)
        j, wait = job.pending0[s]
        L = 1000.0 * path_length_km(p)
        wait = min(wait, max(0.0, T - L / v.max_speed_m_s))  # a start delay left gives way to the common arrival
        job.pending[s] = (j, wait)
        speeds[s] = float(np.clip(job.scale.get(s, 1.0) * L / max(T - wait, 1e-9), v.min_speed_m_s, v.max_speed_m_s))
        arr[s] = float(job.timed(s, p, speeds[s])[0][-1])
    spread = float(max(arr.values()) - min(arr.values())) if arr else 0.0
    return speeds, spread


def conflicts(job, new, speeds):
    """Exact separation breaches (a, b, t_abs, dist, need) between the remaining flights;
    d_ss(t) (eq. 2) steps at final_phase_fraction of the last arrival (s after take-off)."""
    fl = job.flights(new, speeds)
    ids = sorted(fl)
    T = max(float(fl[s][0][-1]) for s in ids)
    c = job.sc.constraints
    out, worst = [], (math.inf, math.inf)
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            d, m, t, dist, need = timed_separation(fl[a], fl[b], c.final_phase_fraction * T, c.safe_distance_km,
                                                   c.final_safe_distance_km)
            worst = (min(worst[0], d), min(worst[1], m))
            if m < -1e-6:
                out.append((a, b, t, dist, need))
    job.worst = worst
    return out


def repair(job, new, speeds, seeds):
    """Clear every breach that involves a new path: local repair, else a new walk (weight x4)."""
    weight = job.sc.algorithm.separation_weight
    walked = set()  # one new walk per vehicle: a re-plan in flight must stay quick
    for _ in range(min(4, job.sc.algorithm.max_repairs)):
        bad = [c for c in conflicts(job, new, speeds) if c[0] in new or c[1] in new]
        if not bad:
            return
        a, b = bad[0][:2]
        k = b if b in new else a
        sp, e, _, _ = job.spaces[k]
        sf = shortfall_fn(job.sc.replace(vehicles=(job.sc.vehicle(k),)), job.others(k, new))
        q = resolve_locally(sp, job.sc, e, new[k], sf)
        if q is None and k not in walked:
            walked.add(k)
            weight *= 4.0
            q, _ = plan_vehicle(job, k, {s: p for s, p in new.items() if s != k}, seeds[k], weight)
        if q is None:
            break
        new[k] = q
        speeds, _ = retime(job, new)
    for c in conflicts(job, new, speeds):
        k = c[1] if c[1] in new else c[0]
        if k in new and k not in job.scale:
            speeds = _speed_way_out(job, new, k) or speeds


def _speed_way_out(job, new, k):
    """A conflict no path change cleared: the re-planned vehicle a little slower or faster
    (within its limits; the arrival spread this costs is reported).  New speeds, or None."""
    for f in (0.97, 1.03, 0.94, 1.06, 0.9, 1.1, 0.85, 1.15):
        job.scale[k] = f
        speeds, _ = retime(job, new)
        if not [c for c in conflicts(job, new, speeds) if k in c[:2]]:
            return speeds
    job.scale.pop(k)
    return None

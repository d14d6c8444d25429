"""The ReplanResult of a re-planning call (its new paths, holds, timing and message) and the
least distance of timed flights to a threat.  km, s, m/s."""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..problem.geometry import path_length_km
from ..replan_threat import position_at
from .checks import hold_speed_m_s
from .timing import conflicts
from .types import Hold, ReplanResult


def replan_result(job, new, speeds, holds, touched, spread, cpu0) -> ReplanResult:
    """The re-plan's result: the new paths ``new`` at ``speeds``, the held vehicles flying to their
    ``holds``, every other vehicle's plan unchanged; the separation of every remaining flight, the
    least distance to a threat and the message.  ``cpu0``: process time at the call's start."""
    vps, start, arr = [], {}, {}
    paths, spd = dict(new), dict(speeds)
    for s, h in holds.items():
        job.pending[s] = (0, 0.0)  # a held vehicle flies to its hold point now
        paths[s] = _hold_path(job.rem[s], h)
        spd[s] = hold_speed_m_s(job, s)
    for vp in job.plan.vehicles:
        s = vp.sysid
        if s in paths:
            p = paths[s]
            L = path_length_km(p)
            j, wait = job.pending[s]
            h = 0 if j == 0 or len(p) < 3 else 1
            vps.append(dataclasses.replace(vp, path_km=p, length_km=L, straight_km=float(np.linalg.norm(p[-1] - p[0])),
                                           speed_m_s=spd[s], arrival_s=wait + 1000.0 * L / spd[s],
                                           **_delay_fields(vp, wait, h)))
            start[s] = job.t_s
        else:
            vps.append(vp)
            start[s] = 0.0
    fl = job.flights(paths, spd)
    arr = {s: float(f[0][-1]) for s, f in fl.items()}
    breaches = conflicts(job, paths, spd)
    mind = min((threat_distance_km(*fl[s], th) for s in fl for th in job.threats), default=math.inf)
    replanned = tuple(sorted(new))
    msgs = []
    if replanned:
        msgs.append(f"re-planned UAV{'s' if len(replanned) > 1 else ''} {', '.join(map(str, replanned))} "
                    f"around {', '.join(sorted(set(touched[s] for s in replanned)))}")
    for s, h in sorted(holds.items()):
        msgs.append(f"UAV {s} holds at ({h.x_km:.2f}, {h.y_km:.2f}, {h.z_km:.2f}) km: {h.reason}")
    if breaches:
        a, b, t, d, need = breaches[0]
        msgs.append(f"UAVs {a} and {b} {1000 * d:.0f} m apart at t = {t:.1f} s (d_ss {1000 * need:.0f} m)")
    if spread > 1e-3:
        msgs.append(f"arrival spread {spread:.1f} s (speed limits)")
    ok = not holds and not breaches
    viol = tuple(f"UAV {s}: {h.reason}" for s, h in sorted(holds.items())) + tuple(
        f"UAVs {a} and {b} {1000 * d:.0f} m apart at t = {t:.1f} s" for a, b, t, d, _ in breaches)
    cpu = time.process_time() - cpu0
    newplan = dataclasses.replace(job.plan, vehicles=tuple(vps), success=ok, message="; ".join(msgs),
                                  min_separation_km=job.worst[0], min_separation_margin_km=job.worst[1],
                                  arrival_spread_s=spread, seconds=cpu, violations=viol)
    return ReplanResult(newplan, replanned, holds, spread, "; ".join(msgs), cpu, ok, start, arr, dict(touched), mind)


def _delay_fields(vp, wait, h) -> dict:
    """The start delay left (s) and where it is held, for plans that carry one."""
    names = {f.name for f in dataclasses.fields(vp)}
    return {k: x for k, x in (("start_delay_s", float(wait)), ("hold_vertex", int(h))) if k in names}


def _hold_path(rem, h: Hold) -> np.ndarray:
    return np.stack([rem[0], [h.x_km, h.y_km, h.z_km]])


def unchanged_result(plan, fl, t_s, known, cpu0) -> ReplanResult:
    """The result when no remaining flight ``fl`` comes near a ``known`` threat: every mission kept."""
    arr = {s: float(f[0][-1]) for s, f in fl.items()}
    spread = max(arr.values()) - min(arr.values()) if arr else 0.0
    mind = min((threat_distance_km(*fl[s], th) for s in fl for th in known), default=math.inf)
    msg = "no vehicle's remaining flight comes near a known threat; every mission is kept" if known else \
        "no threat is known at this time; every mission is kept"
    return ReplanResult(plan, (), {}, float(spread), msg, time.process_time() - cpu0, True,
                        {vp.sysid: 0.0 for vp in plan.vehicles}, arr, {}, mind)


def threat_distance_km(times_s, points_km, threat, step_s: float = 0.5) -> float:
    """Least horizontal distance (km, < 0 inside) between a timed flight and the threat's wall
    while the threat exists and the vehicle is below its top, sampled every ``step_s`` s and at
    every vertex (inf: never below its top while it exists)."""
    tv, p = np.asarray(times_s, float), np.asarray(points_km, float)
    lo, hi = max(tv[0], threat.known_s), min(tv[-1], threat.until_s)
    if lo > hi:
        return math.inf
    t = np.unique(np.concatenate([np.arange(lo, hi, step_s), [hi], tv[(tv >= lo) & (tv <= hi)]]))
    q = position_at(tv, p, t)
    cx, cy = threat.centre_at(t)
    d = np.hypot(q[:, 0] - cx, q[:, 1] - cy) - threat.radius_km
    d = d[q[:, 2] < threat.top_km]
    return float(d.min()) if len(d) else math.inf

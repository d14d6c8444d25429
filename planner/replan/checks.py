"""The last steps of a re-plan for one vehicle: the final check of its new path (flight limits from
its heading, every threat in space and time), and a hold clear of every threat when it has none.  km, s."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..problem.geometry import turn_angles_deg
from ..problem.path_check import check_path
from ..problem.vehicle import vehicle_ends
from .space import circle_clear
from ..replan_threat import path_intrusion, timed_intrusion, timed_separation
from .types import Hold


def final_check(job, sysid, path, speed) -> str:
    """'' when the new path keeps every limit from the current heading and every threat."""
    sp, e, sub, t_late = job.spaces[sysid]
    sc1 = job.sc.replace(vehicles=(sub,))
    bad = check_path(sp, sc1, e, path)
    if bad:
        return f"its new path breaks a limit ({bad[0]})"
    if sp.heading_rule:
        st = job.states[sysid]
        h = np.array([math.cos(st.heading_rad), math.sin(st.heading_rad)])
        d = path[1] - path[0]
        turn = math.degrees(math.atan2(abs(d[0] * h[1] - d[1] * h[0]), d[:2] @ h))
        if turn > job.sc.constraints.max_turn_deg + 1e-6:
            return f"its first leg turns {turn:.1f} deg from the heading"
        # the turn at the state and the one at the first leg's end must both fit the leg
        nxt = turn_angles_deg(path[:3])[0] if len(path) > 2 else 0.0
        need = e.turn_radius_km * (math.tan(math.radians(turn) / 2) + math.tan(math.radians(min(nxt, 179.0)) / 2))
        if need > np.linalg.norm(d) + 1e-6:
            return f"its first leg ({1000 * np.linalg.norm(d):.0f} m) is too short for the turn from the heading"
    tv, pts = job.timed(sysid, path, speed)
    if tv[-1] > t_late:
        return "its new path is longer than the threat cover assumed"
    for th in job.threats:
        t = timed_intrusion(tv, pts, th, 0.5 * sp.cover_km)
        if t is not None:
            return f"its new path meets {th.ident} at t = {t:.1f} s"
    return ""


def hold(job, sysid, reason, taken=(), others=None) -> Hold:
    """A loiter circle clear of every threat (grown by the margin) for as long as it exists,
    the free airspace and the terrain, reached by a straight leg that keeps half the margin
    from every threat, its centre at least D + two radii from the holds in ``taken``, and the
    leg and the circle kept d_ss(t) from every flight of ``others`` ({sysid: (times, points)},
    the other vehicles' remaining flights, holds included) in time, exactly; preferred near the
    current heading and near the vehicle.  Where no circle keeps d_ss from the others, the one
    that comes closest to it (and the reason says so)."""
    st, v = job.states[sysid], job.sc.vehicle(sysid)
    e = vehicle_ends(job.base_space, v)
    radius = max(job.sc.mission.loiter_radius_m / 1000.0, e.turn_radius_km)
    p0 = st.position_km
    z = max(p0[2], float(job.base_space.ground_km(p0[0], p0[1])) + job.sc.constraints.clearance_km + 0.05)
    ring = np.linspace(0, 2 * math.pi, 24, endpoint=False)
    inside = [th for th in job.threats if _inside_now(th, p0, job.t_s)]
    base = st.heading_rad
    if inside:  # already inside: leave it by the shortest way, away from its centre
        cx, cy = inside[0].centre_at(job.t_s)
        base = math.atan2(p0[1] - float(cy), p0[0] - float(cx))
        reason += f"; it is inside {inside[0].ident} now and leaves it by the shortest way"
    check = [th for th in job.threats if th not in inside]
    best = None  # (margin km to d_ss from the others, hold) of the best circle clear of the threats
    for dev in (0, 20, -20, 40, -40, 60, -60, 90, -90, 120, -120, 150, -150, 180):
        for dist in (2.5 * radius, 1.0, 2.0, 3.0, 5.0, 8.0):
            ang = base + math.radians(dev)
            c = np.array([p0[0] + dist * math.cos(ang), p0[1] + dist * math.sin(ang), z])
            circ = np.stack([c[0] + radius * np.cos(ring), c[1] + radius * np.sin(ring), np.full(24, z)], 1)
            if not job.base_space.points_ok(circ).all() or not job.base_space.segments_ok(p0[None], c[None])[0]:
                continue
            if any(circle_clear(c, radius, job.t_s, th, job.margin) < 0 for th in job.threats):
                continue
            gap = job.sc.constraints.safe_distance_km + 2 * radius
            if any(math.dist(c, (o.x_km, o.y_km, o.z_km)) < gap for o in taken):
                continue
            leg = np.stack([p0, c])
            if any(path_intrusion(leg, job.t_s, max(st.speed_m_s, v.min_speed_m_s), th, 0.5 * job.margin) is not None
                   for th in check):
                continue
            h = Hold(float(c[0]), float(c[1]), float(z), float(radius), reason)
            m = _separation_margin_km(job, hold_flight(job, sysid, h), others or {}, radius)
            if m >= 0.0:
                return h
            if best is None or m > best[0]:
                best = (m, h)
    if best is not None:
        m, h = best
        return dataclasses.replace(h, reason=h.reason + f"; no hold point keeps d_ss from the others' flights: "
                                                       f"the nearest to it is {1000 * -m:.0f} m short")
    return Hold(float(p0[0]), float(p0[1]), float(z), float(radius),
                reason + "; no hold point clear of the threats was found near it: it loiters where it is")


def hold_speed_m_s(job, sysid) -> float:
    """The speed a held vehicle flies to its hold point at: its current speed within its limits."""
    v = job.sc.vehicle(sysid)
    return float(np.clip(job.states[sysid].speed_m_s, v.min_speed_m_s, v.max_speed_m_s))


def hold_flight(job, sysid, h: Hold):
    """(times, points) of a held vehicle: straight from its state to the hold centre from t_s (then
    it stays there, for the separation checks, which take its loiter radius off the distance)."""
    p0, c = job.states[sysid].position_km, np.array([h.x_km, h.y_km, h.z_km])
    t1 = job.t_s + 1000.0 * float(np.linalg.norm(c - p0)) / hold_speed_m_s(job, sysid)
    return np.array([job.t_s, max(t1, job.t_s + 1e-6)]), np.stack([p0, c])


def _separation_margin_km(job, flight, others, radius_km) -> float:
    """The least distance - (d_ss(t) + ``radius_km``) between ``flight`` and each flight of
    ``others``, over the time both exist (d_ss as planner.replan.timing.conflicts: D until
    final_phase_fraction of the last arrival, d after; the last arrival of any flight, the
    remaining ones as planned included); inf without others."""
    c = job.sc.constraints
    T = max(float(f[0][-1]) for f in [flight, *others.values(), *job.fl.values()])
    worst = math.inf
    for f in others.values():
        _, m, _, _, _ = timed_separation(flight, f, c.final_phase_fraction * T, c.safe_distance_km + radius_km,
                                         c.final_safe_distance_km + radius_km)
        worst = min(worst, m)
    return worst


def _inside_now(th, p, t_s) -> bool:
    cx, cy = th.centre_at(t_s)
    return bool(th.exists_at(t_s)) and math.hypot(p[0] - float(cx), p[1] - float(cy)) < th.radius_km and p[2] < th.top_km

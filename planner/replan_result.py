"""Holds and the result of planner.replan: a safe loiter circle for a vehicle that cannot avoid
a threat, and the ReplanResult put together (stage 5 of planner/replan_core.py).  km, s, m/s."""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .postprocess import path_length_km, vehicle_ends
from .replan import Hold, ReplanResult
from .replan_space import circle_clear
from .replan_threat import path_intrusion, position_at


class ResultMixin:
    """hold() and result() of replan_core._Job (they read its scenario, states, threats, flights)."""

    def hold(self, sysid, reason, taken=()) -> Hold:
        """A loiter circle clear of every threat (grown by the margin) for as long as it exists,
        the free airspace and the terrain, reached by a straight leg that keeps half the margin
        from every threat, its centre at least D + two radii from the holds in ``taken``;
        preferred near the current heading and near the vehicle."""
        st, v = self.states[sysid], self.sc.vehicle(sysid)
        e = vehicle_ends(self.base_space, v)
        radius = max(self.sc.mission.loiter_radius_m / 1000.0, e.turn_radius_km)
        p0 = st.position_km
        z = max(p0[2], float(self.base_space.ground_km(p0[0], p0[1])) + self.sc.constraints.clearance_km + 0.05)
        ring = np.linspace(0, 2 * math.pi, 24, endpoint=False)
        inside = [th for th in self.threats if _inside_now(th, p0, self.t_s)]
        base = st.heading_rad
        if inside:  # already inside: leave it by the shortest way, away from its centre
            cx, cy = inside[0].centre_at(self.t_s)
            base = math.atan2(p0[1] - float(cy), p0[0] - float(cx))
            reason += f"; it is inside {inside[0].ident} now and leaves it by the shortest way"
        check = [th for th in self.threats if th not in inside]
        for dev in (0, 20, -20, 40, -40, 60, -60, 90, -90, 120, -120, 150, -150, 180):
            for dist in (2.5 * radius, 1.0, 2.0, 3.0, 5.0, 8.0):
                ang = base + math.radians(dev)
                c = np.array([p0[0] + dist * math.cos(ang), p0[1] + dist * math.sin(ang), z])
                circ = np.stack([c[0] + radius * np.cos(ring), c[1] + radius * np.sin(ring), np.full(24, z)], 1)
                if not self.base_space.points_ok(circ).all() or not self.base_space.segments_ok(p0[None], c[None])[0]:
                    continue
                if any(circle_clear(c, radius, self.t_s, th, self.margin) < 0 for th in self.threats):
                    continue
                gap = self.sc.constraints.safe_distance_km + 2 * radius
                if any(math.dist(c, (o.x_km, o.y_km, o.z_km)) < gap for o in taken):
                    continue
                leg = np.stack([p0, c])
                if any(path_intrusion(leg, self.t_s, max(st.speed_m_s, v.min_speed_m_s), th, 0.5 * self.margin) is not None
                       for th in check):
                    continue
                return Hold(float(c[0]), float(c[1]), float(z), float(radius), reason)
        return Hold(float(p0[0]), float(p0[1]), float(z), float(radius),
                    reason + "; no hold point clear of the threats was found near it: it loiters where it is")

    # ------------------------------------------------------------ result
    def result(self, new, speeds, holds, touched, spread, cpu0) -> ReplanResult:
        vps, start, arr = [], {}, {}
        paths, spd = dict(new), dict(speeds)
        for s, h in holds.items():
            v = self.sc.vehicle(s)
            self.pending[s] = (0, 0.0)  # a held vehicle flies to its hold point now
            paths[s] = _hold_path(self.rem[s], h)
            spd[s] = float(np.clip(self.states[s].speed_m_s, v.min_speed_m_s, v.max_speed_m_s))
        for vp in self.plan.vehicles:
            s = vp.sysid
            if s in paths:
                p = paths[s]
                L = path_length_km(p)
                j, wait = self.pending[s]
                h = 0 if j == 0 or len(p) < 3 else 1
                vps.append(dataclasses.replace(vp, path_km=p, length_km=L, straight_km=float(np.linalg.norm(p[-1] - p[0])),
                                               speed_m_s=spd[s], arrival_s=wait + 1000.0 * L / spd[s],
                                               **_delay_fields(vp, wait, h)))
                start[s] = self.t_s
            else:
                vps.append(vp)
                start[s] = 0.0
        fl = self.flights(paths, spd)
        arr = {s: float(f[0][-1]) for s, f in fl.items()}
        breaches = self.conflicts(paths, spd)
        mind = min((threat_distance_km(*fl[s], th) for s in fl for th in self.threats), default=math.inf)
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
        newplan = dataclasses.replace(self.plan, vehicles=tuple(vps), success=ok, message="; ".join(msgs),
                                      min_separation_km=self.worst[0], min_separation_margin_km=self.worst[1],
                                      arrival_spread_s=spread, seconds=cpu, violations=viol)
        return ReplanResult(newplan, replanned, holds, spread, "; ".join(msgs), cpu, ok, start, arr, dict(touched), mind)


def _delay_fields(vp, wait, h) -> dict:
    """The start delay left (s) and where it is held, for plans that carry one."""
    names = {f.name for f in dataclasses.fields(vp)}
    return {k: x for k, x in (("start_delay_s", float(wait)), ("hold_vertex", int(h))) if k in names}


def _inside_now(th, p, t_s) -> bool:
    cx, cy = th.centre_at(t_s)
    return bool(th.exists_at(t_s)) and math.hypot(p[0] - float(cx), p[1] - float(cy)) < th.radius_km and p[2] < th.top_km


def _hold_path(rem, h: Hold) -> np.ndarray:
    return np.stack([rem[0], [h.x_km, h.y_km, h.z_km]])


def _unchanged(plan, fl, t_s, known, cpu0) -> ReplanResult:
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

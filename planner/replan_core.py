"""The stages of :func:`planner.replan` (API and method in planner/replan.py's docstring).

1. remaining flights: each vehicle from its state at ``t_s`` along the rest of its path at its
   planned speed; the touched ones (exact space-time test against every known threat);
2. per touched vehicle, in sysid order: MMACO-DE colonies on the lattice minus the threats'
   cover (planner.replan_space), against the others' remaining flights (eqs. 1-2 as the
   cooperation penalty), then the planner's smoothing with the first leg on the current heading;
3. speeds for the common arrival (eqs. 3-5) at the kept vehicles' arrival time;
4. exact separation in time with every vehicle, repaired locally or by a new walk;
5. final check of each new path (flight limits, heading, threats in space-time); a vehicle
   whose path fails, or whose goal a threat covers, holds outside every threat.
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from . import core
from .conflicts import resolve_locally, shortfall_fn
from .lattice import build_lattice
from .postprocess import Ends, check_path, path_length_km, smooth_route, turn_angles_deg, vehicle_ends
from .replan import ReplanResult, VehicleState
from .replan_space import ThreatSpace, attach_ahead, circle_clear, cover_margin_km, prune_lattice
from .replan_result import ResultMixin, _unchanged, threat_distance_km
from .replan_threat import flight_of, timed_intrusion, timed_path, timed_separation
from .result import VehiclePlan
from .validity import Space


_LATTICES: dict = {}  # threat-free lattices of recent scenarios (a cache: results do not depend on it)


def clear_cache() -> None:
    """Forget the cached lattices (the benchmark measures cold calls)."""
    _LATTICES.clear()


def run(scenario, plan, t_s, states, threats, *, rng=None, margin_km=0.1, lead_s=10.0,
        arrival_abs_s=None) -> ReplanResult:
    cpu0 = time.process_time()
    known = [th for th in threats if th.known_s <= t_s + 1e-9 and th.until_s > t_s]
    target = dict(arrival_abs_s or {})
    fl = {vp.sysid: _remaining(vp, _state(states, vp.sysid, t_s), t_s, scenario.vehicle(vp.sysid),
                               target.get(vp.sysid)) for vp in plan.vehicles}
    touched = {}
    for vp in plan.vehicles:
        tv, pts = fl[vp.sysid]
        for th in known:
            if timed_intrusion(tv, pts, th, margin_km) is not None or _goal_taken(tv, pts, th, scenario, margin_km):
                touched[vp.sysid] = th.ident
                break
    if not touched:
        return _unchanged(plan, fl, t_s, known, cpu0)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(
        scenario.algorithm.seed if rng is None else rng)
    seeds = {s: np.random.default_rng(c) for s, c in zip(sorted(touched), gen.bit_generator.seed_seq.spawn(len(touched)))} \
        if hasattr(gen.bit_generator, "seed_seq") else {s: gen for s in sorted(touched)}
    job = _Job(scenario, plan, t_s, states, known, fl, margin_km, lead_s)
    new, holds, why = {}, {}, {}
    for sysid in sorted(touched):
        path, reason = job.plan_vehicle(sysid, new, seeds[sysid])
        if path is None:
            why[sysid] = reason
        else:
            new[sysid] = path
    speeds, spread = job.retime(new)
    job.repair(new, speeds, seeds)
    speeds, spread = job.retime(new)
    for sysid in list(new):
        bad = job.final_check(sysid, new[sysid], speeds[sysid])
        if bad:
            why[sysid] = bad
            del new[sysid]
            speeds.pop(sysid)
    speeds, spread = job.retime(new)
    for sysid, reason in sorted(why.items()):
        holds[sysid] = job.hold(sysid, reason, taken=list(holds.values()))
    return job.result(new, speeds, holds, touched, spread, cpu0)


def _state(states, sysid, t_s) -> VehicleState:
    if sysid not in states:
        raise ValueError(f"replan: no state for UAV {sysid} (states must hold every vehicle of the plan)")
    return states[sysid]


def _remaining(vp: VehiclePlan, st: VehicleState, t_s: float, vehicle=None, arrival_s=None):
    """The rest of the flight as (vertex times s, points km): the state's position at ``t_s``,
    then path_km from next_index on, with what is left of a start delay held at its hold vertex
    (the plan's own timing says how much is left).

    [choice] Given ``arrival_s`` (s after take-off: where the ground station's schedule keeper
    steers the vehicle, eqs. 3-5), the speed (m/s) is the one that still makes it, within
    ``vehicle``'s speed limits; else the planned speed.  Timing a vehicle at its planned speed
    would carry its lag (a real autopilot is seconds off its schedule mid-flight) into the
    re-plan's common arrival and its separation checks."""
    p = np.asarray(vp.path_km, float)
    if not 1 <= st.next_index <= len(p):
        raise ValueError(f"replan: UAV {vp.sysid} next_index {st.next_index} outside 1..{len(p)}")
    pts = np.concatenate([st.position_km[None], p[st.next_index:]])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    pts = pts[keep]
    ptv, _ = flight_of(vp)
    delay, h = float(getattr(vp, "start_delay_s", 0.0) or 0.0), int(getattr(vp, "hold_vertex", 0) or 0)
    left, j = 0.0, 0
    if delay > 0 and st.next_index <= h + 1:
        left = delay if st.next_index <= h else min(delay, max(0.0, ptv[h + 1] - t_s))
        j = 0 if st.next_index == h + 1 else int(np.argmin(np.linalg.norm(pts - p[h], axis=1)))
    speed = float(vp.speed_m_s)
    if vehicle is not None and arrival_s is not None and math.isfinite(arrival_s):
        budget_s = float(arrival_s) - t_s - left
        length_m = 1000.0 * path_length_km(pts)
        speed = float(np.clip(length_m / budget_s, vehicle.min_speed_m_s, vehicle.max_speed_m_s)) \
            if budget_s > 1e-6 else float(vehicle.max_speed_m_s)
    tv = timed_path(pts, t_s, speed)
    if left > 0:
        tv = np.concatenate([tv[:j + 1], [tv[j] + left], tv[j + 1:] + left])
        pts = np.concatenate([pts[:j + 1], pts[j:]])
    return tv, pts


def _goal_taken(tv, pts, th, scenario, margin_km) -> bool:
    """True when the threat takes the loiter circle at the goal after the vehicle arrives."""
    r = scenario.mission.loiter_radius_m / 1000.0
    return circle_clear(pts[-1], r, tv[-1], th, margin_km) < 0


class _Job(ResultMixin):
    """One re-planning call: the scenario, the remaining flights and the known threats."""

    def __init__(self, sc, plan, t_s, states, threats, fl, margin_km, lead_s):
        self.sc, self.plan, self.t_s, self.states, self.threats = sc, plan, t_s, states, threats
        self.fl, self.margin, self.lead_s = fl, margin_km, lead_s
        self.rem = {s: _dedupe(p) for s, (_, p) in fl.items()}  # the kept flights' geometry
        self.base_space = Space(sc)
        self.pending0 = {s: _pending_hold(*f) for s, f in fl.items()}  # (vertex, seconds) of a start delay left
        self.pending = dict(self.pending0)
        self.scale = {}  # speed factors that clear a conflict no path change could (stage 4)
        self.spaces = {}

    # ------------------------------------------------------------ stage 2
    def lattice(self, max_slope):
        """The threat-free lattice (planner.lattice), kept between calls for the same scenario:
        re-planning the same flight again (the next threat) need not rebuild it."""
        sc, a = self.sc, self.sc.algorithm
        key = (id(sc.terrain), sc.airspace, sc.constraints.clearance_km, sc.no_fly, a.grid_km, a.grid_z_km, max_slope)
        hit = _LATTICES.get(key)
        if hit is None:
            hit = (sc.terrain, build_lattice(self.base_space, a.grid_km, a.grid_z_km, max_slope=max_slope))
            while len(_LATTICES) >= 4:
                _LATTICES.pop(next(iter(_LATTICES)))
            _LATTICES[key] = hit  # the terrain is kept with it, so its id is not reused meanwhile
        return hit[1]

    def ends_and_space(self, sysid):
        v, st = self.sc.vehicle(sysid), self.states[sysid]
        sub = dataclasses.replace(v, start_km=tuple(st.position_km))
        e = vehicle_ends(self.base_space, sub)
        if np.linalg.norm(self.rem[sysid][-1] - e.goal) > 1e-6:
            raise ValueError(f"replan: UAV {sysid}'s path does not end at its goal")
        L0 = path_length_km(self.rem[sysid])
        t_late = self.t_s + self.pending[sysid][1] + 3.0 * 1000.0 * max(L0, 1.0) / v.min_speed_m_s
        # a vehicle already nearer a threat than the margin keeps the distance it has (80 % of it)
        now = cover_margin_km(st.position_km[None], self.threats, self.t_s, st.position_km, v.max_speed_m_s / 1000.0,
                              t_late, 0.0)[0]
        margin = min(self.margin, max(0.0, 0.8 * float(now)))
        sp = ThreatSpace(self.sc, self.threats, self.t_s, st.position_km, st.heading_rad, v.max_speed_m_s, t_late,
                         margin, heading_rule=not e.takeoff)
        self.spaces[sysid] = (sp, e, sub, t_late)
        return sp, e, sub

    def others(self, sysid, new):
        return [new.get(s, self.rem[s]) for s in sorted(self.rem) if s != sysid and len(new.get(s, self.rem[s])) > 1]

    def plan_vehicle(self, sysid, new, rng, weight=None):
        """A new path from the state to the goal, or (None, reason): first a detour that rejoins
        the old path after the threats (its tail was planned and separated already), then, if
        that cannot be flown, a new route all the way to the goal."""
        sp, e, sub = self.ends_and_space(sysid)
        sc1 = self.sc.replace(vehicles=(sub,), no_fly=self.sc.no_fly)
        if sp.threat_margin_km(e.goal[None])[0] < 0 or sp.threat_margin_km(e.approach[None])[0] < 0:
            return None, "a threat covers its goal"
        lat = prune_lattice(self.lattice(e.min_slope), sp)
        vs = _vspace(sp, e)
        if sp.heading_rule:
            s_node, head, first = None, None, None
            for cand, u, ulast in self._leads(sysid, sp, e):
                first = first or (cand, u)
                s_node = attach_ahead(vs, lat, cand[-1], ulast, self.sc.constraints.max_turn_deg,
                                      0.5 * e.turn_radius_km)
                if s_node is not None:
                    head = cand
                    sp.heading = u
                    break
            if first is None:
                return None, "no free leg along its heading (a threat or the terrain is right ahead)"
            if s_node is None:  # nothing ahead within the turn limit: the nearest node, turns cut later
                head, sp.heading = first
                s_node = core._attach(vs, lat, head[-1], outgoing=True)
        else:
            head = np.zeros((0, 3))
            s_node = core._attach(vs, lat, e.top, outgoing=True)
        if s_node is None:
            return None, "its position cannot be joined to the free airspace"
        others = self.others(sysid, new)
        bad = "its goal cannot be joined to the free airspace"
        for tail in (self._rejoin_tail(sysid, sp, e), np.zeros((0, 3))):
            end = tail[0] if len(tail) else e.approach
            g_node = core._attach(vs, lat, end, outgoing=False)
            if g_node is None:
                continue
            path, bad = self._walk_and_smooth(sc1, sp, e, lat, s_node, g_node, head, tail, others, rng, weight)
            if path is not None:
                return path, ""
        return None, bad

    def _rejoin_tail(self, sysid, sp, e):
        """The old path's vertices from the first one at least 1 km past its last leg in the
        threats' cover, to just before the goal's approach ((0, 3) when none is left)."""
        old = self.rem[sysid]
        if len(old) < 3:
            return np.zeros((0, 3))
        m = Space.segments_margin(sp, old[:-1], old[1:])  # no heading rule: the old legs as they are
        bad = np.nonzero(m < -1e-6)[0]
        if not len(bad):
            return np.zeros((0, 3))
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(old, axis=0), axis=1))])
        j = int(bad[-1]) + 1
        while j < len(old) - 1 and s[j] - s[int(bad[-1]) + 1] < 1.0:
            j += 1
        tail = old[j:]
        tail = tail[np.linalg.norm(tail - e.approach, axis=1) > 1e-9]
        return tail[np.linalg.norm(tail - e.goal, axis=1) > 1e-9]

    def _walk_and_smooth(self, sc1, sp, e, lat, s_node, g_node, head, tail, others, rng, weight):
        """MMACO-DE from s_node to g_node (three colonies), the route between ``head`` and
        ``tail`` smoothed by the planner; (path, "") or (None, why).  Routes to the goal are
        costed with the separation to the others (eq. 1-2 penalty); a rejoining route is not (its
        fractions of flight are not the others'), the smoothing and the exact check see to it."""
        ctx = self._ctx(sc1, sp, e, lat, s_node, g_node, head, tail, rng)
        if not np.isfinite(ctx.dgoal[0, s_node]):
            return None, "no free route to its goal around the threats"
        w = self.sc.algorithm.separation_weight if weight is None else weight
        obst = {1000 + j: (p, None) for j, p in enumerate(others)} if not len(tail) else {}
        bad = ""
        for _ in range(2):  # a route that cannot be made flyable: the colonies walk on once more
            ctx.iterate([0, 1, 2], self.sc.algorithm.iterations, obstacles=obst, weight=w if obst else 0.0,
                        callback=None)
            if ctx.vehicle_best(0) is None:
                return None, "no ant found a route to its goal around the threats"
            route = np.concatenate([head, ctx.lat.pos[ctx.vehicle_best(0).best_route], tail])
            path, why = _smooth(sp, sc1, e, route, others)
            bad = why or (check_path(sp, sc1, e, path) or [""])[0]
            if not bad:
                return path, ""
            for c in ctx.colonies:  # forget the route that failed
                c.best_cost, c.best_route, c.best_len = math.inf, None, math.inf
        return None, f"no flyable path around the threats ({bad})"

    def _leads(self, sysid, sp, e):
        """Candidate first legs (route head points, course of the first leg, course of the last),
        best first, each leg free of terrain and threats and longer than the turn radius: the leg
        being flown (known free, climbing as planned); a leg on the current heading, else turning
        up to the turn limit at the state (smaller turns first), level or climbing; then chains of
        two or three legs turning 0.9 of the limit at each corner, for a vehicle that must turn
        further than one corner allows (its heading points into a threat)."""
        st = self.states[sysid]
        r, lim = e.turn_radius_km, self.sc.constraints.max_turn_deg
        vs = _vspace(sp, e)
        p0 = st.position_km
        h0 = np.array([math.cos(st.heading_rad), math.sin(st.heading_rad)])
        long = max(2.0 * r, st.speed_m_s * self.lead_s / 1000.0)

        def free(a, b, u):
            sp.heading = u
            return vs.segments_ok(a[None], b[None])[0] and sp.margin_km(b[None])[0] >= -1e-6

        old = self.rem[sysid]
        if len(old) > 1:
            d = old[1] - old[0]
            h = math.hypot(d[0], d[1])
            u = d[:2] / max(h, 1e-12)
            for L in (long, 1.5 * r, 1.2 * r):
                f = L / max(np.linalg.norm(d), 1e-12)
                if h > 1e-9 and f <= 1.0 and u @ h0 >= math.cos(math.radians(1.0)) and free(p0, p0 + f * d, u):
                    yield (p0 + f * d)[None], u, u
        for dev in [0.0] + [d * sgn for d in (15.0, 30.0, 45.0, 0.95 * lim) if d <= 0.95 * lim for sgn in (1, -1)]:
            ang = st.heading_rad + math.radians(dev)
            u = np.array([math.cos(ang), math.sin(ang)])
            for L in ((long, 1.5 * r, 1.2 * r) if dev == 0 else (long, 1.5 * r)):
                L = max(L, 1.05 * r * math.tan(math.radians(abs(dev)) / 2) + 0.6 * r)
                for dz in (0.0, 0.5 * L * min(e.max_slope, 1.0), 0.98 * L * min(e.max_slope, 1.0)):
                    A = p0 + np.array([u[0] * L, u[1] * L, dz])
                    if free(p0, A, u):
                        yield A[None], u, u
        step = math.radians(0.9 * lim)
        for sgn in (1, -1):
            for depth in (2, 3):
                pts, a, ok = [p0], p0, True
                for k in range(depth):
                    ang = st.heading_rad + sgn * k * step
                    u = np.array([math.cos(ang), math.sin(ang)])
                    b = a + np.array([u[0], u[1], 0.0]) * (long if k == 0 else 1.5 * r)
                    sp.heading = h0
                    if not (vs.segments_ok(a[None], b[None])[0] and sp.margin_km(b[None])[0] >= -1e-6):
                        ok = False
                        break
                    pts.append(b)
                    a = b
                if ok:
                    yield np.array(pts[1:]), h0, u
        sp.heading = h0

    def _ctx(self, sc1, sp, e, lat, s_node, g_node, head, tail, rng):
        """Three colonies (DE needs three pheromone matrices, eq. 14) for one vehicle."""
        a = sc1.algorithm
        ants = max(1, math.ceil(a.ants / 3))
        cols = [core._Colony(0, s_node, g_node, ants) for _ in range(3)]
        shape = (3, lat.n, lat.nbr.shape[1])
        walk_rng, de_rng = (np.random.default_rng(s) for s in rng.bit_generator.seed_seq.spawn(2))
        tau = de_rng.uniform(a.tau_min, a.tau_max, size=shape) if a.tau_init == "random" else np.full(shape, a.tau_max)
        eta, dgoal = core._heuristics(lat, cols, a)
        A = head[-1] if len(head) else e.top
        end = np.concatenate([tail, [e.approach]])
        const = path_length_km(np.concatenate([[e.start], head])) + np.linalg.norm(lat.pos[s_node] - A) + \
            np.linalg.norm(lat.pos[g_node] - end[0]) + path_length_km(end) + np.linalg.norm(e.goal - e.approach)
        ctx = core._Ctx(sc1, sp, [e], lat, cols, tau, eta, dgoal, np.full(3, const), walk_rng, de_rng, {sc1.vehicles[0].sysid: []})
        ctx.head = head
        return ctx

    # ------------------------------------------------------------ stage 3
    def retime(self, new):
        """Speeds for the common arrival: the kept vehicles keep theirs; the new paths are flown at
        L / (T - t_s) within the speed limits, T the kept vehicles' mean arrival (eqs. 3-5); with
        no kept vehicle, T from the cruise speeds (planner.conflicts.equal_arrival_speeds)."""
        speeds, arr = {}, {}
        for s, (tv, p) in self.fl.items():
            if s not in new and len(p) > 1:
                arr[s] = float(tv[-1])
        if arr:
            T = float(np.mean(list(arr.values()))) - self.t_s
        elif new:
            a = [1000.0 * path_length_km(new[s]) / self.sc.vehicle(s).cruise_speed_m_s for s in new]
            T = float(np.sum(np.square(a)) / np.sum(a)) if a else 0.0
            L = [1000.0 * path_length_km(new[s]) for s in new]
            lo = max(Lk / self.sc.vehicle(s).max_speed_m_s for Lk, s in zip(L, new))
            hi = min(Lk / self.sc.vehicle(s).min_speed_m_s for Lk, s in zip(L, new))
            T = min(max(T, lo), hi) if lo <= hi else 0.5 * (lo + hi)
        else:
            T = 0.0
        for s, p in new.items():
            v = self.sc.vehicle(s)
            j, wait = self.pending0[s]
            L = 1000.0 * path_length_km(p)
            wait = min(wait, max(0.0, T - L / v.max_speed_m_s))  # a start delay left gives way to the common arrival
            self.pending[s] = (j, wait)
            speeds[s] = float(np.clip(self.scale.get(s, 1.0) * L / max(T - wait, 1e-9), v.min_speed_m_s, v.max_speed_m_s))
            arr[s] = float(self.timed(s, p, speeds[s])[0][-1])
        spread = float(max(arr.values()) - min(arr.values())) if arr else 0.0
        return speeds, spread

    # ------------------------------------------------------------ stage 4
    def timed(self, s, path, speed):
        """(times, points) of a new path flown from t_s, holding what is left of the vehicle's start
        delay at its start (or at the top of its take-off leg when it is still climbing)."""
        tv = timed_path(path, self.t_s, speed)
        j, wait = self.pending[s]
        if wait <= 0:
            return tv, path
        h = 0 if j == 0 or len(path) < 3 else 1
        return np.concatenate([tv[:h + 1], [tv[h] + wait], tv[h + 1:] + wait]), np.concatenate([path[:h + 1], path[h:]])

    def flights(self, new, speeds):
        """Every remaining flight as (times, points): the new paths at their speeds from t_s."""
        return {s: (self.timed(s, new[s], speeds[s]) if s in new else f) for s, f in self.fl.items()}

    def conflicts(self, new, speeds):
        """Exact separation breaches (a, b, t_abs, dist, need) between the remaining flights;
        d_ss(t) (eq. 2) steps at final_phase_fraction of the last arrival (s after take-off)."""
        fl = self.flights(new, speeds)
        ids = sorted(fl)
        T = max(float(fl[s][0][-1]) for s in ids)
        c = self.sc.constraints
        out, worst = [], (math.inf, math.inf)
        for i, a in enumerate(ids):
            for b in ids[i + 1:]:
                d, m, t, dist, need = timed_separation(fl[a], fl[b], c.final_phase_fraction * T, c.safe_distance_km,
                                                       c.final_safe_distance_km)
                worst = (min(worst[0], d), min(worst[1], m))
                if m < -1e-6:
                    out.append((a, b, t, dist, need))
        self.worst = worst
        return out

    def repair(self, new, speeds, seeds):
        """Clear every breach that involves a new path: local repair, else a new walk (weight x4)."""
        weight = self.sc.algorithm.separation_weight
        walked = set()  # one new walk per vehicle: a re-plan in flight must stay quick
        for _ in range(min(4, self.sc.algorithm.max_repairs)):
            bad = [c for c in self.conflicts(new, speeds) if c[0] in new or c[1] in new]
            if not bad:
                return
            a, b = bad[0][:2]
            k = b if b in new else a
            sp, e, _, _ = self.spaces[k]
            sf = shortfall_fn(self.sc.replace(vehicles=(self.sc.vehicle(k),)), self.others(k, new))
            q = resolve_locally(sp, self.sc, e, new[k], sf)
            if q is None and k not in walked:
                walked.add(k)
                weight *= 4.0
                q, _ = self.plan_vehicle(k, {s: p for s, p in new.items() if s != k}, seeds[k], weight)
            if q is None:
                break
            new[k] = q
            speeds, _ = self.retime(new)
        for c in self.conflicts(new, speeds):
            k = c[1] if c[1] in new else c[0]
            if k in new and k not in self.scale:
                speeds = self._speed_way_out(new, k) or speeds

    def _speed_way_out(self, new, k):
        """A conflict no path change cleared: the re-planned vehicle a little slower or faster
        (within its limits; the arrival spread this costs is reported).  New speeds, or None."""
        for f in (0.97, 1.03, 0.94, 1.06, 0.9, 1.1, 0.85, 1.15):
            self.scale[k] = f
            speeds, _ = self.retime(new)
            if not [c for c in self.conflicts(new, speeds) if k in c[:2]]:
                return speeds
        self.scale.pop(k)
        return None

    # ------------------------------------------------------------ stage 5
    def final_check(self, sysid, path, speed) -> str:
        """'' when the new path keeps every limit from the current heading and every threat."""
        sp, e, sub, t_late = self.spaces[sysid]
        sc1 = self.sc.replace(vehicles=(sub,))
        bad = check_path(sp, sc1, e, path)
        if bad:
            return f"its new path breaks a limit ({bad[0]})"
        if sp.heading_rule:
            st = self.states[sysid]
            h = np.array([math.cos(st.heading_rad), math.sin(st.heading_rad)])
            d = path[1] - path[0]
            turn = math.degrees(math.atan2(abs(d[0] * h[1] - d[1] * h[0]), d[:2] @ h))
            if turn > self.sc.constraints.max_turn_deg + 1e-6:
                return f"its first leg turns {turn:.1f} deg from the heading"
            # the turn at the state and the one at the first leg's end must both fit the leg
            nxt = turn_angles_deg(path[:3])[0] if len(path) > 2 else 0.0
            need = e.turn_radius_km * (math.tan(math.radians(turn) / 2) + math.tan(math.radians(min(nxt, 179.0)) / 2))
            if need > np.linalg.norm(d) + 1e-6:
                return f"its first leg ({1000 * np.linalg.norm(d):.0f} m) is too short for the turn from the heading"
        tv, pts = self.timed(sysid, path, speed)
        if tv[-1] > t_late:
            return "its new path is longer than the threat cover assumed"
        for th in self.threats:
            t = timed_intrusion(tv, pts, th, 0.5 * sp.cover_km)
            if t is not None:
                return f"its new path meets {th.ident} at t = {t:.1f} s"
        return ""

def _pending_hold(tv, pts):
    """(index, seconds) of the hold (a point repeated with two times) left in a flight, or (0, 0)."""
    same = np.nonzero(np.linalg.norm(np.diff(pts, axis=0), axis=1) <= 1e-9)[0]
    return (int(same[0]), float(tv[same[0] + 1] - tv[same[0]])) if len(same) else (0, 0.0)


def _dedupe(p):
    p = np.asarray(p, float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9])
    return p[keep]


def _smooth(sp, sc1, e, route, others):
    """planner.conflicts.path_for on a route that starts with the lead point: smoothing that never
    worsens the separation, and free smoothing repaired locally; the clear, then shorter, wins."""
    if not others:
        return smooth_route(sp, sc1, e, route)
    coop = shortfall_fn(sc1, others)
    cands = [smooth_route(sp, sc1, e, route, coop=coop)]
    free, why = smooth_route(sp, sc1, e, route)
    if not why:
        if coop(free) > 0:
            free = resolve_locally(sp, sc1, e, free, coop)
        if free is not None:
            cands.append((free, ""))
    return min(cands, key=lambda c: (bool(c[1]) or bool(check_path(sp, sc1, e, c[0])), coop(c[0]) > 0,
                                     path_length_km(c[0])))


def _vspace(sp, e: Ends):
    from .postprocess import vehicle_space

    return vehicle_space(sp, e)


__all__ = ["run", "threat_distance_km", "clear_cache"]

"""A new path for one vehicle from its state in flight: a first leg on its heading, the colonies on
the lattice minus the threats' cover (the search's strategy, planner.search), the planner's smoothing
(planner.paths, planner.separation.repair) against the others' remaining flights.  km, s."""
from __future__ import annotations

import math

import numpy as np

from ..paths.flyable import smooth_route
from ..problem.geometry import path_length_km
from ..problem.lattice import attach_node
from ..problem.path_check import check_path
from ..problem.space import Space
from ..problem.vehicle import vehicle_space
from ..search.colonies import Colonies, Colony
from ..search.strategies import make_strategy
from ..separation.repair import cooperative_path
from .space import attach_ahead, prune_lattice


def plan_vehicle(job, sysid, new, rng, weight=None):
    """A new path from the state to the goal, or (None, reason): first a detour that rejoins
    the old path after the threats (its tail was planned and separated already), then, if
    that cannot be flown, a new route all the way to the goal."""
    sp, e, sub = job.ends_and_space(sysid)
    sc1 = job.sc.replace(vehicles=(sub,), no_fly=job.sc.no_fly)
    if sp.threat_margin_km(e.goal[None])[0] < 0 or sp.threat_margin_km(e.approach[None])[0] < 0:
        return None, "a threat covers its goal"
    lat = prune_lattice(job.lattice(e.min_slope), sp)
    vs = vehicle_space(sp, e)
    if sp.heading_rule:
        s_node, head, first = None, None, None
        for cand, u, ulast in _leads(job, sysid, sp, e):
            first = first or (cand, u)
            s_node = attach_ahead(vs, lat, cand[-1], ulast, job.sc.constraints.max_turn_deg,
                                  0.5 * e.turn_radius_km)
            if s_node is not None:
                head = cand
                sp.heading = u
                break
        if first is None:
            return None, "no free leg along its heading (a threat or the terrain is right ahead)"
        if s_node is None:  # nothing ahead within the turn limit: the nearest node, turns cut later
            head, sp.heading = first
            s_node = attach_node(vs, lat, head[-1], outgoing=True)
    else:
        head = np.zeros((0, 3))
        s_node = attach_node(vs, lat, e.top, outgoing=True)
    if s_node is None:
        return None, "its position cannot be joined to the free airspace"
    others = job.others(sysid, new)
    bad = "its goal cannot be joined to the free airspace"
    for tail in (_rejoin_tail(job, sysid, sp, e), np.zeros((0, 3))):
        end = tail[0] if len(tail) else e.approach
        g_node = attach_node(vs, lat, end, outgoing=False)
        if g_node is None:
            continue
        path, bad = _walk_and_smooth(job, sc1, sp, e, lat, s_node, g_node, head, tail, others, rng, weight)
        if path is not None:
            return path, ""
    return None, bad


def _rejoin_tail(job, sysid, sp, e):
    """The old path's vertices from the first one at least 1 km past its last leg in the
    threats' cover, to just before the goal's approach ((0, 3) when none is left)."""
    old = job.rem[sysid]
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


def _walk_and_smooth(job, sc1, sp, e, lat, s_node, g_node, head, tail, others, rng, weight):
    """The scenario's search strategy from s_node to g_node (three colonies), the route between ``head`` and
    ``tail`` smoothed by the planner; (path, "") or (None, why).  Routes to the goal are
    costed with the separation to the others (eq. 1-2 penalty); a rejoining route is not (its
    fractions of flight are not the others'), the smoothing and the exact check see to it."""
    col = _colonies(job, sc1, sp, e, lat, s_node, g_node, head, tail, rng)
    if not np.isfinite(col.dgoal[0, s_node]):
        return None, "no free route to its goal around the threats"
    w = job.sc.algorithm.separation_weight if weight is None else weight
    obst = {1000 + j: (p, None) for j, p in enumerate(others)} if not len(tail) else {}
    bad = ""
    for _ in range(2):  # a route that cannot be made flyable: the colonies walk on once more
        col.iterate([0, 1, 2], job.sc.algorithm.iterations, obstacles=obst, weight=w if obst else 0.0)
        if col.vehicle_best(0) is None:
            return None, "no ant found a route to its goal around the threats"
        route = np.concatenate([head, col.lat.pos[col.vehicle_best(0).best_route], tail])
        path, why = cooperative_path(sp, sc1, e, route, others) if others else smooth_route(sp, sc1, e, route)
        bad = why or (check_path(sp, sc1, e, path) or [""])[0]
        if not bad:
            return path, ""
        col.forget([0, 1, 2])  # the route that failed
    return None, f"no flyable path around the threats ({bad})"


def _leads(job, sysid, sp, e):
    """Candidate first legs (route head points, course of the first leg, course of the last),
    best first, each leg free of terrain and threats and longer than the turn radius: the leg
    being flown (known free, climbing as planned); a leg on the current heading, else turning
    up to the turn limit at the state (smaller turns first), level or climbing; then chains of
    two or three legs turning 0.9 of the limit at each corner, for a vehicle that must turn
    further than one corner allows (its heading points into a threat)."""
    st = job.states[sysid]
    r, lim = e.turn_radius_km, job.sc.constraints.max_turn_deg
    vs = vehicle_space(sp, e)
    p0 = st.position_km
    h0 = np.array([math.cos(st.heading_rad), math.sin(st.heading_rad)])
    long = max(2.0 * r, st.speed_m_s * job.lead_s / 1000.0)

    def free(a, b, u):
        sp.heading = u
        return vs.segments_ok(a[None], b[None])[0] and sp.margin_km(b[None])[0] >= -1e-6

    old = job.rem[sysid]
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


def _colonies(job, sc1, sp, e, lat, s_node, g_node, head, tail, rng) -> Colonies:
    """Three colonies (DE needs three pheromone matrices, eq. 14) for one vehicle, their generators
    spawned from ``rng``; the route's fixed part runs from the start along ``head`` and from the
    goal node along ``tail`` to the goal."""
    a = sc1.algorithm
    ants = max(1, math.ceil(a.ants / 3))
    cols = [Colony(0, s_node, g_node, ants) for _ in range(3)]
    walk_rng, de_rng = (np.random.default_rng(s) for s in rng.bit_generator.seed_seq.spawn(2))
    A = head[-1] if len(head) else e.top
    end = np.concatenate([tail, [e.approach]])
    const = path_length_km(np.concatenate([[e.start], head])) + np.linalg.norm(lat.pos[s_node] - A) + \
        np.linalg.norm(lat.pos[g_node] - end[0]) + path_length_km(end) + np.linalg.norm(e.goal - e.approach)
    return Colonies(sc1, lat, cols, np.full(3, const), walk_rng, de_rng, make_strategy(a))

"""The free airspace of one vehicle re-planned in flight: the scenario's free space minus a
conservative space-time cover of the threats, and a first leg that keeps the current heading.

Cover: a point p (km) is covered by a threat when, at some time the vehicle could be at p, the
point is within ``radius + margin`` of the threat's centre horizontally and below ``top +
margin``.  The vehicle cannot be at p before ``t_e(p) = t_s + |p - state| / v_max`` (no path is
shorter than the straight line, no speed higher than v_max) nor after ``t_late`` (its latest
arrival), so the times that matter are ``[max(t_e(p), known_s), min(until_s, t_late)]``; over
that window the centre moves on a straight segment, and the nearest centre is found in closed
form.  A static threat is a no-fly cylinder.  Lengths km, times s.
"""
from __future__ import annotations

import math

import numpy as np

from .lattice import NODE_MARGIN_KM, Lattice
from .replan_threat import Threat
from .validity import SAMPLE_KM, TOL_KM, Space

HEADING_TOL_RAD = 1e-6  # a first leg "keeps the heading" to within a micro-radian (rounding)


def cover_margin_km(p, threats, t_s: float, origin, vmax_km_s: float, t_late: float, margin_km: float):
    """Margin (km, >= 0 outside) of points ``p`` (..., 3) to the cover of every threat (module
    docstring); ``origin`` is the vehicle's position at ``t_s``."""
    p = np.asarray(p, float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    t_e = t_s + np.linalg.norm(p - np.asarray(origin, float), axis=-1) / vmax_km_s
    out = np.full(x.shape, np.inf)
    for th in threats:
        lo = np.maximum(t_e, th.known_s)
        hi = min(th.until_s, t_late)
        vx, vy = th.velocity_km_s
        v2 = vx * vx + vy * vy
        if v2 > 0:
            t_star = th.known_s + ((x - th.x_km) * vx + (y - th.y_km) * vy) / v2
            t = np.clip(t_star, lo, np.maximum(lo, hi))
        else:
            t = lo
        cx, cy = th.centre_at(t)
        m = np.maximum(np.hypot(x - cx, y - cy) - th.radius_km - margin_km, z - th.top_km - margin_km)
        out = np.minimum(out, np.where(lo <= hi, m, np.inf))
    return out


class ThreatSpace(Space):
    """Space minus the threats' cover for one vehicle, with the heading rule: a segment leaving
    the vehicle's position (``origin``) is free only along the current course (``heading_rad``),
    so smoothing keeps the first leg on the heading and the turn limit applies at its end."""

    def __init__(self, scenario, threats, t_s, origin, heading_rad, vmax_m_s, t_late, margin_km, heading_rule=True):
        super().__init__(scenario)
        self.threats = tuple(threats)
        self.t_s = float(t_s)
        self.origin = np.asarray(origin, float)
        self.heading = np.array([math.cos(heading_rad), math.sin(heading_rad)])
        self.vmax_km_s = vmax_m_s / 1000.0
        self.t_late = float(t_late)
        self.cover_km = float(margin_km)
        self.heading_rule = heading_rule
        self.lipschitz = 1.0 + max((math.hypot(*t.velocity_km_s) for t in self.threats), default=0.0) / self.vmax_km_s

    def threat_margin_km(self, p):
        return cover_margin_km(p, self.threats, self.t_s, self.origin, self.vmax_km_s, self.t_late, self.cover_km)

    def margin_km(self, p):
        return np.minimum(super().margin_km(p), self.threat_margin_km(p))

    def segments_margin(self, a, b, step_km: float = SAMPLE_KM, chunk: int = 400_000):
        a = np.atleast_2d(np.asarray(a, float))
        b = np.atleast_2d(np.asarray(b, float))
        a, b = np.broadcast_arrays(a, b)
        m = super().segments_margin(a, b, step_km, chunk)
        if self.heading_rule:
            m = np.where(self.off_heading(a, b), -1.0, m)
        return m

    def off_heading(self, a, b):
        """Rows whose segment leaves ``origin`` in any direction but the current course."""
        at = np.linalg.norm(a - self.origin, axis=1) < 1e-9
        d = (b - a)[:, :2]
        h = np.hypot(d[:, 0], d[:, 1])
        along = d @ self.heading
        cross = np.abs(d[:, 0] * self.heading[1] - d[:, 1] * self.heading[0])
        ok = (h > 1e-9) & (along > 0) & (cross <= HEADING_TOL_RAD * np.maximum(h, 1e-12))
        return at & ~ok


def prune_lattice(lat: Lattice, space: ThreatSpace) -> Lattice:
    """``lat`` (built on the threat-free space) without the nodes and edges the threats' cover
    takes.  An edge is re-sampled (every 10 m) only where its ends are near the cover: the cover
    margin changes by at most ``space.lipschitz`` km per km, so an edge whose ends both keep more
    than that times half its length is clear."""
    nm = space.threat_margin_km(lat.pos)
    nbr = lat.nbr.copy()
    nbr[nm < NODE_MARGIN_KM, :] = -1
    a, k = np.nonzero(nbr >= 0)
    b = nbr[a, k]
    blocked_node = nm < NODE_MARGIN_KM
    dead = blocked_node[b]
    near = ~dead & (np.minimum(nm[a], nm[b]) <= space.lipschitz * 0.5 * lat.edge_km[k] + 0.02)
    if near.any():
        idx = np.nonzero(near)[0]
        pa, pb = lat.pos[a[idx]], lat.pos[b[idx]]
        L = np.linalg.norm(pb - pa, axis=1)
        n = max(2, int(np.ceil(L.max() / SAMPLE_KM)) + 1)
        t = np.linspace(0.0, 1.0, n)
        pts = pa[:, None, :] + (pb - pa)[:, None, :] * t[None, :, None]
        dead[idx] = space.threat_margin_km(pts).min(axis=1) < -TOL_KM
    nbr[a[dead], k[dead]] = -1
    return Lattice(lat.pos, nbr, lat.edge_km, lat.shape, lat.offsets)


def attach_ahead(space: ThreatSpace, lat: Lattice, p, heading, max_turn_deg: float, min_km: float):
    """The nearest lattice node reachable from point ``p`` by a free straight leg at least
    ``min_km`` long whose direction turns at most ``max_turn_deg`` from ``heading`` (a unit
    x-y vector); None if there is none among the 200 nearest."""
    cand = lat.nearest_free(p, k=200)
    if not len(cand):
        return None
    d = lat.pos[cand] - np.asarray(p, float)
    L = np.linalg.norm(d, axis=1)
    cosang = (d[:, :2] @ heading) / np.maximum(L, 1e-12)
    ok = (L >= min_km) & (cosang >= math.cos(math.radians(0.9 * max_turn_deg)))
    cand = cand[ok]
    if not len(cand):
        return None
    free = space.segments_ok(np.repeat(np.asarray(p, float)[None], len(cand), 0), lat.pos[cand])
    hit = np.nonzero(free)[0]
    return int(cand[hit[0]]) if len(hit) else None


def circle_clear(centre, radius_km: float, t_from: float, threat: Threat, margin_km: float) -> float:
    """Margin (km, >= 0 clear) of a loiter circle (``centre`` km, ``radius_km``) to ``threat``
    from ``t_from`` on, for as long as the threat exists: the least horizontal distance between the
    circle and the threat's wall (grown by ``margin_km``), or the height above its grown top."""
    cx, cy, cz = (float(c) for c in centre)
    above = cz - threat.top_km - margin_km
    lo, hi = max(t_from, threat.known_s), threat.until_s
    if lo > hi:
        return math.inf
    vx, vy = threat.velocity_km_s
    v2 = vx * vx + vy * vy
    t = lo
    if v2 > 0:
        t = min(max(threat.known_s + ((cx - threat.x_km) * vx + (cy - threat.y_km) * vy) / v2, lo), hi)
    px, py = threat.centre_at(t)
    return max(math.hypot(cx - float(px), cy - float(py)) - threat.radius_km - radius_km - margin_km, above)

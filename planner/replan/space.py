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

from ..problem.lattice import NODE_MARGIN_KM, Lattice
from ..problem.space import SAMPLE_KM, TOL_KM, Space
from ..replan_threat import Threat

HEADING_TOL_RAD = 1e-6  # a first leg "keeps the heading" to within a micro-radian (rounding)


def _swept(threats, t_s: float, t_late: float, margin_km: float):
    """Per threat that exists in [t_s, t_late]: (known, last instant, x, y, vx, vy, grown radius,
    grown top, bounding box (x0, x1, y0, y1) of its grown cylinder swept over that window)."""
    out = []
    for th in threats:
        t0, hi = max(t_s, th.known_s), min(th.until_s, t_late)
        if hi < t0:
            continue
        vx, vy = th.velocity_km_s
        R = th.radius_km + margin_km
        ax, ay = th.x_km + vx * (t0 - th.known_s), th.y_km + vy * (t0 - th.known_s)
        bx, by = th.x_km + vx * (hi - th.known_s), th.y_km + vy * (hi - th.known_s)
        box = (min(ax, bx) - R, max(ax, bx) + R, min(ay, by) - R, max(ay, by) + R)
        out.append((th.known_s, hi, th.x_km, th.y_km, vx, vy, R, th.top_km + margin_km, box))
    return out


def cover_margin_km(p, threats, t_s: float, origin, vmax_km_s: float, t_late: float, margin_km: float,
                    swept=None, skip_far: bool = False):
    """Margin (km, >= 0 outside) of points ``p`` (..., 3) to the cover of every threat (module
    docstring); ``origin`` is the vehicle's position at ``t_s``.  ``skip_far``: a threat whose
    swept bounding box misses every point is left out (+inf there: only the sign of the result
    is then meaningful, as in sampled segment checks)."""
    p = np.asarray(p, float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    out = np.full(x.shape, np.inf)
    sw = _swept(threats, t_s, t_late, margin_km) if swept is None else swept
    if skip_far and x.size:
        flat = p.reshape(-1, 3)
        lo_b, hi_b = flat.min(axis=0), flat.max(axis=0)
        sw = [w for w in sw if not (hi_b[0] < w[8][0] or lo_b[0] > w[8][1] or hi_b[1] < w[8][2]
                                     or lo_b[1] > w[8][3] or lo_b[2] >= w[7])]
    if not sw:
        return out
    t_e = t_s + np.sqrt(((p - np.asarray(origin, float)) ** 2).sum(axis=-1)) / vmax_km_s
    for known, hi, x0, y0, vx, vy, R, top, _ in sw:
        lo = np.maximum(t_e, known)
        v2 = vx * vx + vy * vy
        if v2 > 0:
            t_star = known + ((x - x0) * vx + (y - y0) * vy) / v2
            dt = np.minimum(np.maximum(t_star, lo), np.maximum(lo, hi)) - known
            cx, cy = x0 + vx * dt, y0 + vy * dt
        else:
            cx, cy = x0, y0
        m = np.maximum(np.hypot(x - cx, y - cy) - R, z - top)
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
        self._swept = None
        self.lipschitz = 1.0 + max((math.hypot(*t.velocity_km_s) for t in self.threats), default=0.0) / self.vmax_km_s

    def threat_margin_km(self, p, skip_far=False):
        if self._swept is None or self._swept[0] != self.cover_km:
            self._swept = (self.cover_km, _swept(self.threats, self.t_s, self.t_late, self.cover_km))
        return cover_margin_km(p, self.threats, self.t_s, self.origin, self.vmax_km_s, self.t_late, self.cover_km,
                               self._swept[1], skip_far)

    def margin_km(self, p):
        # only the sign matters to the callers of a Space's margin (free or not), so far threats are skipped
        return np.minimum(super().margin_km(p), self.threat_margin_km(p, skip_far=True))

    def segments_margin(self, a, b, step_km: float = SAMPLE_KM, *args, **kwargs):
        a = np.atleast_2d(np.asarray(a, float))
        b = np.atleast_2d(np.asarray(b, float))
        a, b = np.broadcast_arrays(a, b)
        m = super().segments_margin(a, b, step_km, *args, **kwargs)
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
    # as build_lattice: a 50 m pass, then edges within 20 m of the cover again every 10 m
    for step, band in ((0.05, 0.02), (SAMPLE_KM, None)):
        if not near.any():
            break
        idx = np.nonzero(near)[0]
        pa, pb = lat.pos[a[idx]], lat.pos[b[idx]]
        n = max(2, int(np.ceil(np.linalg.norm(pb - pa, axis=1).max() / step)) + 1)
        t = np.linspace(0.0, 1.0, n)
        m = space.threat_margin_km(pa[:, None, :] + (pb - pa)[:, None, :] * t[None, :, None]).min(axis=1)
        dead[idx] = m < -TOL_KM
        near = np.zeros_like(near)
        if band is not None:
            near[idx[(m >= -TOL_KM) & (m < band)]] = True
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

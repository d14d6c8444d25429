"""Threats: vertical cylinders that appear in flight, may move, and may stop existing.

A :class:`Threat` is known to the ground station from ``known_s`` (seconds after take-off) on;
from then on its centre moves at ``velocity_km_s`` until ``until_s``, after which it no longer
exists.  Like a ``[[no_fly]]`` zone it reaches from the ground up to ``top_km`` (km above the
datum).  Local frame as everywhere in the planner: x east, y north, z up, km.

:func:`path_intrusion` is the planner's exact space-time test of a path flown at constant speed
against a threat: between consecutive knots (the vehicle's vertex times, ``known_s``, ``until_s``)
the vehicle and the threat's centre both move on straight lines, so the horizontal distance is a
quadratic in t and the height linear; the set of times inside is found in closed form.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .problem.geometry import closest_approach


@dataclass(frozen=True)
class Threat:
    """A vertical cylinder threat (km, s): centre ``(x_km, y_km)`` at ``known_s``, ``radius_km``,
    ``top_km`` (km above the datum), moving at ``velocity_km_s = (vx, vy)`` km/s from ``known_s``
    on and gone after ``until_s`` (inf: it stays).  ``ident`` names it in messages."""

    ident: str
    x_km: float
    y_km: float
    radius_km: float
    top_km: float
    known_s: float
    velocity_km_s: tuple[float, float] = (0.0, 0.0)
    until_s: float = math.inf

    @property
    def moving(self) -> bool:
        return self.velocity_km_s[0] != 0.0 or self.velocity_km_s[1] != 0.0

    def centre_at(self, t_s):
        """Centre (x_km, y_km) at time ``t_s`` (s; arrays broadcast): it stays at (x, y) before
        ``known_s`` and moves at ``velocity_km_s`` from then on (also past ``until_s``; see
        :meth:`exists_at`)."""
        dt = np.maximum(np.asarray(t_s, float) - self.known_s, 0.0)
        return self.x_km + self.velocity_km_s[0] * dt, self.y_km + self.velocity_km_s[1] * dt

    def exists_at(self, t_s):
        """True where ``known_s <= t_s <= until_s``."""
        t = np.asarray(t_s, float)
        return (t >= self.known_s) & (t <= self.until_s)


def timed_path(path_km, t0_s: float, speed_m_s: float) -> np.ndarray:
    """Vertex times (s) of ``path_km`` flown from ``t0_s`` at a constant ``speed_m_s``."""
    seg = np.linalg.norm(np.diff(np.asarray(path_km, float), axis=0), axis=1)
    return t0_s + 1000.0 * np.concatenate([[0.0], np.cumsum(seg)]) / speed_m_s


def path_intrusion(path_km, t0_s: float, speed_m_s: float, threat: Threat, margin_km: float = 0.0):
    """First time (s) the vehicle flying ``path_km`` from ``t0_s`` at ``speed_m_s`` is inside
    ``threat`` grown by ``margin_km`` (radius + margin, top + margin) while it exists, or None.
    Exact in continuous time (see the module docstring); the flight ends at the last vertex."""
    p = np.asarray(path_km, float)
    return timed_intrusion(timed_path(p, t0_s, speed_m_s), p, threat, margin_km)


def timed_intrusion(times_s, points_km, threat: Threat, margin_km: float = 0.0):
    """:func:`path_intrusion` for a flight given as vertex times (s, non-decreasing: a repeated
    point with two times is a hold there) and points (km)."""
    tv, p = np.asarray(times_s, float), np.asarray(points_km, float)
    lo, hi = max(tv[0], threat.known_s), min(tv[-1], threat.until_s)
    if not lo <= hi:
        return None
    knots = np.unique(np.clip(np.concatenate([tv, [lo, hi]]), lo, hi))
    if len(knots) == 1:
        knots = np.array([lo, lo])
    R, top = threat.radius_km + margin_km, threat.top_km + margin_km
    for ta, tb in zip(knots[:-1], knots[1:]):
        t = _inside_interval(p, tv, threat, ta, tb, R, top)
        if t is not None:
            return t
    return None


def flight_of(vp, t0_s: float = 0.0):
    """(vertex times s, points km) of a VehiclePlan flown from ``t0_s``: its path at its speed,
    with its start delay (``start_delay_s``, if the plan has one) held at ``hold_vertex``."""
    p = np.asarray(vp.path_km, float)
    tv = timed_path(p, t0_s, vp.speed_m_s)
    delay, h = float(getattr(vp, "start_delay_s", 0.0) or 0.0), int(getattr(vp, "hold_vertex", 0) or 0)
    if delay <= 0:
        return tv, p
    return np.concatenate([tv[:h + 1], [tv[h] + delay], tv[h + 1:] + delay]), np.concatenate([p[:h + 1], p[h:]])


def position_at(times_s, points_km, t_s) -> np.ndarray:
    """Position(s) (km) of a timed flight at ``t_s`` (before its start at the first point, after its
    end at the last); (3,) for a scalar time, (len(t), 3) for an array."""
    tv, p = np.asarray(times_s, float), np.asarray(points_km, float)
    t = np.asarray(t_s, float)
    q = np.stack([_interp_hold(t, tv, p[:, d]) for d in range(3)], axis=-1)
    return q


def _interp_hold(t, tv, x):
    """np.interp that keeps a repeated time (a hold's end) in order: times are made strictly
    increasing by a negligible offset first."""
    tt = tv + np.arange(len(tv)) * 1e-9
    return np.interp(t, tt, x)


def timed_separation(fa, fb, t_lm_s: float, D_km: float, d_km: float):
    """Exact separation of two timed flights (times, points) over the time both are flying or
    holding at their ends, from the later start to the later end (eqs. 1-2 with d_ss = D until
    ``t_lm_s``, d after).  Between knots both move on straight lines: closed form per interval.
    Returns (min distance km, worst margin km, its time s, its distance km, its d_ss km)."""
    t0, t1 = max(fa[0][0], fb[0][0]), max(fa[0][-1], fb[0][-1])
    knots = np.concatenate([fa[0], fb[0], [t0, t1, t_lm_s]])
    t = np.unique(np.clip(knots, t0, t1))
    if len(t) == 1:
        t = np.array([t0, t0])
    return closest_approach(t, position_at(*fa, t) - position_at(*fb, t), t_lm_s, D_km, d_km)


def _at(p, tv, t):
    return np.array([_interp_hold(t, tv, p[:, d]) for d in range(3)])


def _inside_interval(p, tv, threat: Threat, ta, tb, R, top):
    """First t in [ta, tb] (one straight piece of relative motion) inside (R, top), or None."""
    a, b = _at(p, tv, ta), _at(p, tv, tb)
    ca, cb = np.array(threat.centre_at(ta)), np.array(threat.centre_at(tb))
    r0 = a[:2] - ca
    dr = (b[:2] - cb) - r0
    dur = tb - ta
    # horizontal: |r0 + dr u|^2 < R^2 for u in (u1, u2)
    A, B, C = float(dr @ dr), 2.0 * float(r0 @ dr), float(r0 @ r0) - R * R
    if A < 1e-18:
        if C >= 0:
            return None
        u1, u2 = 0.0, 1.0
    else:
        disc = B * B - 4 * A * C
        if disc <= 0:
            return None
        s = math.sqrt(disc)
        u1, u2 = max((-B - s) / (2 * A), 0.0), min((-B + s) / (2 * A), 1.0)
    # vertical: a_z + (b_z - a_z) u < top
    dz = b[2] - a[2]
    if abs(dz) < 1e-15:
        if a[2] >= top:
            return None
    else:
        uc = (top - a[2]) / dz
        if dz > 0:
            u2 = min(u2, uc)
        else:
            u1 = max(u1, uc)
    if u1 < u2 or (u1 == u2 and dur == 0.0 and C < 0):
        return float(ta + u1 * dur)
    return None

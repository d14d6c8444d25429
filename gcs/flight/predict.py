"""Separation predicted in flight: where each vehicle will be over the next minute, from its
telemetry (where it is, its speed over the ground, the item it flies to and the rest of its
mission), and every pair's predicted distance against the required d_ss(t) (eq. 2).

A :class:`Motion` is one vehicle's predicted flight, piecewise linear: from its position now it
stands still for ``delay_s`` (a hold; a plane circles within ``radius_km`` of the point), then
flies to each point of ``route_km`` in turn at ``speed_m_s`` over the ground, staying ``waits_s``
at each (a NAV_LOITER_TIME), and stays at the last.  :func:`conflicts` samples every pair of
motions every ``step_s`` over a horizon and returns the pairs whose distance comes within
d_ss(t) + a margin (the radii of circling vehicles taken off the distance).  Pure numpy, no
clock: tests drive it with made-up states.  Positions km in the scenario's local frame (x east,
y north, z up), times the fleet's seconds since its start (the plan's t), speeds m/s.
"""
from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

STEP_S = 0.5  # the sampling of a prediction: 20 m at a closing speed of 40 m/s


@dataclass(frozen=True)
class Motion:
    """One vehicle's predicted flight from time ``t_s`` (module docstring)."""

    sysid: int
    t_s: float
    pos_km: tuple[float, float, float]
    route_km: np.ndarray  # (K, 3): the points still to fly to, the one it flies to first
    speed_m_s: float
    waits_s: tuple[float, ...] = ()  # seconds it stays at each route point (default none)
    delay_s: float = 0.0  # it holds where it is this long first
    radius_km: float = 0.0  # ... circling within this of the point (a plane's loiter)
    pre_km: tuple | None = None  # where it is for the first ``pre_s`` of its hold (climbing to a layer)
    pre_s: float = 0.0
    later_m_s: float | None = None  # from ``t_s + later_s`` on it flies this ground speed instead
    later_s: float = 0.0
    _knots: tuple = field(init=False, repr=False, compare=False, default=())

    def __post_init__(self):
        object.__setattr__(self, "_knots", self._make_knots())  # a prediction is sampled many times

    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """(times s, points km) of the motion, linear in between, held after the last."""
        return self._knots

    def _make_knots(self) -> tuple[np.ndarray, np.ndarray]:
        p0 = np.asarray(self.pos_km, float)
        ts, ps = [self.t_s], [p0]
        t = self.t_s
        if self.pre_km is not None and self.pre_s > 0:  # taken where it was until it is on the layer
            ps[0] = np.asarray(self.pre_km, float)
            ts, ps = ts + [t + self.pre_s, t + self.pre_s + 1e-3], ps + [ps[0], p0]
        if self.delay_s > 0:
            t += self.delay_s
            ts.append(t)
            ps.append(p0)
        v = max(self.speed_m_s, 0.1) / 1000.0  # km/s
        switch = self.t_s + self.later_s if self.later_m_s is not None else np.inf
        route = np.asarray(self.route_km, float).reshape(-1, 3)
        if not len(route):
            return np.asarray(ts), np.stack(ps)
        legs = np.sqrt((np.diff(np.vstack([p0[None], route]), axis=0) ** 2).sum(axis=1)).tolist()
        here = p0
        for i, q in enumerate(route):
            L = legs[i]
            if t < switch < t + L / v:  # its speed changes on this leg
                f = (switch - t) * v / L
                ts.append(switch)
                ps.append(here + f * (q - here))
                t, L = switch, (1.0 - f) * L
            if t >= switch:
                v = max(self.later_m_s, 0.1) / 1000.0
            t += L / v
            ts.append(t)
            ps.append(q)
            w = self.waits_s[i] if i < len(self.waits_s) else 0.0
            if w > 0:
                t += w
                ts.append(t)
                ps.append(q)
            here = q
        return np.asarray(ts), np.stack(ps)

    def at(self, times) -> np.ndarray:
        """Predicted positions (len(times), 3) km."""
        tk, pk = self.knots()
        t = np.asarray(times, float)
        if len(tk) == 1:
            return np.broadcast_to(pk[0], (len(t), 3)).copy()
        return np.stack([np.interp(t, tk, pk[:, j]) for j in range(3)], axis=-1)

    def radius_at(self, times) -> np.ndarray:
        """The circling radius (km) at each of ``times``: ``radius_km`` while holding, else 0."""
        t = np.asarray(times, float)
        end = self.t_s + max(self.delay_s, self.pre_s)
        return np.where(t <= end, self.radius_km, 0.0) if end > self.t_s else np.zeros_like(t)


def with_speed(m: Motion, speed_m_s: float, after_s: float | None = None) -> Motion:
    """The same motion at another ground speed (from ``after_s`` seconds on, when given)."""
    if after_s is not None and after_s > 0:
        return dataclasses.replace(m, later_m_s=speed_m_s, later_s=after_s)
    return dataclasses.replace(m, speed_m_s=speed_m_s, later_m_s=None, later_s=0.0)


def held(m: Motion, delay_s: float, radius_km: float, z_km: float | None = None, climb_m_s: float = 5.0) -> Motion:
    """The same motion after a hold of ``delay_s`` where it is (at ``z_km`` when given: a hold
    on another layer, climbed or sunk to first at ``climb_m_s``, and taken to be at its old height
    until it is there), circling within ``radius_km``."""
    if z_km is None:
        return dataclasses.replace(m, delay_s=delay_s, radius_km=radius_km)
    pre = min(1000.0 * abs(z_km - m.pos_km[2]) / max(climb_m_s, 0.1), delay_s)
    return dataclasses.replace(m, pos_km=(m.pos_km[0], m.pos_km[1], z_km), delay_s=delay_s, radius_km=radius_km,
                               pre_km=m.pos_km, pre_s=pre)


@dataclass(frozen=True)
class Conflict:
    """A predicted breach of pair ``pair``: first within d_ss + margin at ``first_s``, least
    margin ``margin_km`` (distance - d_ss - margin - radii; negative) at ``t_s``, where the pair
    is ``distance_km`` apart and d_ss is ``need_km``."""

    pair: tuple[int, int]
    first_s: float
    t_s: float
    distance_km: float
    need_km: float
    margin_km: float

    def text(self) -> str:
        a, b = self.pair
        return (f"UAV {a} - UAV {b} predicted {1000 * self.distance_km:.0f} m apart at t = {self.t_s:.0f} s "
                f"(d_ss {1000 * self.need_km:.0f} m)")


def alternatives(m) -> tuple[Motion, ...]:
    """A vehicle's motion, or the motions it may fly (a tuple: one held up by a fault may go on
    now or later), as a tuple."""
    return m if isinstance(m, tuple) else (m,)


def pair_margin_km(a, b, times: np.ndarray, need_km: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distance km, distance - need - both radii km) of two motions at ``times``; of motions with
    alternatives (:func:`alternatives`), the worst combination at each time."""
    best = None
    for ma in alternatives(a):
        for mb in alternatives(b):
            d = np.linalg.norm(ma.at(times) - mb.at(times), axis=1)
            m = d - need_km - ma.radius_at(times) - mb.radius_at(times)
            if best is None:
                best = (d, m)
            else:
                worse = m < best[1]
                best = (np.where(worse, d, best[0]), np.where(worse, m, best[1]))
    return best


def margin_until(margin_km: float, until_s: float, after_km: float = 0.0) -> Callable:
    """A margin (km) that applies at times up to ``until_s``, ``after_km`` after (fleet s)."""
    return lambda t: np.where(np.asarray(t, float) <= until_s, margin_km, after_km)


def conflicts(motions: Mapping[int, Motion], t_s: float, horizon_s: float, dss_km: Callable, margin_km,
              *, only: int | None = None, skip: frozenset = frozenset(), step_s: float = STEP_S) -> list[Conflict]:
    """Every pair of ``motions`` (each a Motion or a tuple of alternatives, judged by the worst)
    predicted within d_ss(t) + ``margin_km`` between ``t_s`` and
    ``t_s + horizon_s`` (``dss_km(times)``: d_ss at fleet times, km; ``margin_km`` a number or a
    function of the times, :func:`margin_until`), the earliest first;
    ``only``: the pairs of that vehicle only; ``skip``: pairs not watched (both at their goals)."""
    times = np.arange(t_s, t_s + horizon_s + 1e-9, step_s)
    margin = np.asarray(margin_km(times) if callable(margin_km) else margin_km, float)
    need = np.asarray(dss_km(times), float) + margin
    out = []
    for a, b in itertools.combinations(sorted(motions), 2):
        if (a, b) in skip or (only is not None and only not in (a, b)):
            continue
        d, m = pair_margin_km(motions[a], motions[b], times, need)
        bad = np.nonzero(m < 0)[0]
        if len(bad):
            i = int(np.argmin(m))
            out.append(Conflict((a, b), float(times[bad[0]]), float(times[i]), float(d[i]),
                                float(need[i] - np.broadcast_to(margin, need.shape)[i]), float(m[i])))
    return sorted(out, key=lambda c: c.first_s)


def least_margin_km(motions: Mapping[int, Motion], t_s: float, horizon_s: float, dss_km: Callable,
                    *, skip: frozenset = frozenset(), step_s: float = STEP_S) -> float:
    """The least predicted distance - d_ss(t) - radii of any pair over the horizon (inf: < 2)."""
    times = np.arange(t_s, t_s + horizon_s + 1e-9, step_s)
    need = np.asarray(dss_km(times), float)
    worst = math.inf
    for a, b in itertools.combinations(sorted(motions), 2):
        if (a, b) not in skip:
            worst = min(worst, float(pair_margin_km(motions[a], motions[b], times, need)[1].min()))
    return worst

"""What the separation monitor does about a predicted breach (:mod:`gcs.flight.sepmon`), chosen
in the order of issue 21: **re-time** (one vehicle of the pair commanded another speed within its
limits, the smallest change that keeps it clear), else **hold** the vehicle with more slack
(it circles or hovers where it is, for the shortest whole number of ``hold_step_s`` that keeps it
clear of every other vehicle while it holds and after), else **change layer** (the same hold,
climbed or sunk to a free altitude within the ceiling and the terrain clearance).

Pure: :func:`choose` takes the predicted motions (:mod:`gcs.flight.predict`) and each vehicle's
:class:`Room` and returns an :class:`Action`, or None when none keeps the pair apart.  A
candidate is clear when no pair of its vehicle is predicted within d_ss(t) + margin over the
horizon plus ``check_s`` (plus its hold), so an action does not just push the breach past the
horizon.  km, s, m/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from .predict import Conflict, Motion, alternatives, conflicts, held, margin_until, with_speed


@dataclass(frozen=True)
class AvoidSettings:
    """How far the monitor looks and what it may do (fleet seconds, metres, m/s)."""

    horizon_s: float = 60.0    # breaches are predicted this far ahead
    margin_m: float = 50.0     # ... as a pair within d_ss(t) + this
    clear_m: float = 100.0     # an action must keep its vehicle this far beyond d_ss(t) (more than the margin:
                               # a vehicle does not fly exactly what was predicted, and the action is not redone)
    check_s: float = 30.0      # an action must keep its vehicle clear this much beyond the horizon
    speed_step_m_s: float = 0.5
    hold_step_s: float = 10.0
    max_hold_s: float = 240.0
    layer_step_m: float = 50.0
    layers: int = 10           # layers tried each way (up and down), up to 500 m
    retime: bool = True
    hold: bool = True
    layer: bool = True
    final_margin_m: float = -25.0  # ... in the final phase (d_ss = d: the plan brings the vehicles to
                                   # goals d apart): act only below d - 25 m, where the replay's check fails
    margin_until_s: float = math.inf  # the final phase's start (T_lm; the monitor sets it)


@dataclass(frozen=True)
class Room:
    """What one vehicle may do now: actionable (cruising, nothing pending), its commanded speed
    and limits (m/s), ground / commanded ratio, a measured cap (inf: none), its slack (planned
    minus predicted arrival, s: > 0 early), the loiter radius it holds at (km) and the free
    altitudes where it is (km: terrain + clearance .. ceiling); ``held_up``: it makes no progress
    along its route (held by a fault: neither a speed nor a hold of its own would change that)."""

    sysid: int
    actionable: bool
    cmd_m_s: float
    min_m_s: float
    max_m_s: float
    ratio: float = 1.0
    cap_m_s: float = np.inf
    slack_s: float = 0.0
    radius_km: float = 0.0
    z_floor_km: float = -np.inf
    z_ceiling_km: float = np.inf
    held_up: bool = False  # it makes no progress along its route (a fault holds it): it cannot act
    slowed: bool = False   # it flies well below its command (a fault slows it): a speed command would not tell
    climb_m_s: float = 5.0  # how fast it climbs or sinks to a layer


@dataclass(frozen=True)
class Action:
    """One thing to do: ``kind`` "speed" (``cmd_m_s``), "hold" (``hold_s`` where it is) or
    "layer" (a hold of ``hold_s`` at ``z_km``), for vehicle ``sysid``, about ``conflict``."""

    kind: str
    sysid: int
    conflict: Conflict
    cmd_m_s: float | None = None
    hold_s: float | None = None
    z_km: float | None = None
    ground_m_s: float | None = None


CHECK_STEP_S = 1.0  # a candidate's prediction is sampled this often (a breach is found every 0.5 s)


def _clear(motions, sysid, cand: Motion, t_s, window_s, dss_km, margin_km, skip) -> bool:
    trial = dict(motions)
    trial[sysid] = cand
    return not conflicts(trial, t_s, window_s, dss_km, margin_km, only=sysid, skip=skip, step_s=CHECK_STEP_S)


def first_clear(values, ok: Callable) -> int | None:
    """The index of the first of ``values`` (nearest first) for which ``ok`` holds, found by
    doubling then halving (about 2 log2(n) trials, not n: the monitor chooses between two
    telemetry samples); it takes the farther a value the likelier clear, as a speed or a hold is."""
    n, lo, k = len(values), -1, 0
    if n == 0:
        return None
    while not ok(values[k]):
        lo = k
        if k == n - 1:
            return None
        k = min(2 * k + 1, n - 1)
    hi = k
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ok(values[mid]):
            hi = mid
        else:
            lo = mid
    return hi


def _retime(c: Conflict, motions, rooms, t_s, st: AvoidSettings, dss_km, skip) -> Action | None:
    best = None
    window, margin = st.horizon_s + st.check_s, margin_until(max(st.clear_m, st.margin_m) / 1000.0, st.margin_until_s, st.final_margin_m / 1000.0)
    for s in c.pair:
        r = rooms.get(s)
        if r is None or not r.actionable or r.held_up or r.slowed:
            continue
        cands = np.unique(np.append(np.arange(r.min_m_s, r.max_m_s + 1e-9, st.speed_step_m_s), r.max_m_s))
        far = 0.5 * st.speed_step_m_s
        for side in (cands[cands > r.cmd_m_s + far], cands[cands < r.cmd_m_s - far][::-1]):
            def ok(cmd, s=s, r=r):
                return _clear(motions, s, with_speed(alternatives(motions[s])[0], min(cmd * r.ratio, r.cap_m_s)),
                              t_s, window, dss_km, margin, skip)
            i = first_clear(side, ok)
            if i is None:
                continue
            cmd = float(side[i])
            if best is None or abs(cmd - r.cmd_m_s) < abs(best.cmd_m_s - rooms[best.sysid].cmd_m_s):
                best = Action("speed", s, c, cmd_m_s=cmd, ground_m_s=float(min(cmd * r.ratio, r.cap_m_s)))
    return best


def _hold(c: Conflict, motions, rooms, t_s, st: AvoidSettings, dss_km, skip, z_of) -> Action | None:
    margin = margin_until(max(st.clear_m, st.margin_m) / 1000.0, st.margin_until_s, st.final_margin_m / 1000.0)
    order = sorted((s for s in c.pair if s in rooms and rooms[s].actionable and not rooms[s].held_up),
                   key=lambda s: -rooms[s].slack_s)
    durations = np.arange(st.hold_step_s, st.max_hold_s + 1e-9, st.hold_step_s)
    for s in order:
        r = rooms[s]
        for z in z_of(r, alternatives(motions[s])[0], c):
            def ok(d, s=s, r=r, z=z):
                cand = held(alternatives(motions[s])[0], float(d), r.radius_km, z, r.climb_m_s)
                return _clear(motions, s, cand, t_s, st.horizon_s + st.check_s + d, dss_km, margin, skip)
            i = first_clear(durations, ok)
            if i is not None:
                return Action("hold" if z is None else "layer", s, c, hold_s=float(durations[i]), z_km=z)
    return None


def choose(c: Conflict, motions: Mapping[int, Motion], rooms: Mapping[int, Room], t_s: float,
           st: AvoidSettings, dss_km: Callable, skip: frozenset = frozenset()) -> Action | None:
    """The first action of the order (module docstring) that keeps the pair of ``c`` apart."""
    if st.retime:
        a = _retime(c, motions, rooms, t_s, st, dss_km, skip)
        if a is not None:
            return a
    if st.hold:
        a = _hold(c, motions, rooms, t_s, st, dss_km, skip, lambda r, m, c: [None])
        if a is not None:
            return a
    if st.layer:
        return _hold(c, motions, rooms, t_s, st, dss_km, skip,
                     lambda r, m, c: layers(r, m, st, c.need_km + max(st.clear_m, st.margin_m) / 1000.0 + r.radius_km))
    return None


def layers(r: Room, m: Motion, st: AvoidSettings, gap_km: float = 0.0) -> list[float]:
    """The altitudes (km) to try a layer hold at: ``layer_step_m`` apart up and down from where
    the vehicle is, nearest first, within its floor and ceiling, at least ``gap_km`` away (a
    layer that does not clear the breach's d_ss by height alone is no better than a hold)."""
    z0, step = m.pos_km[2], st.layer_step_m / 1000.0
    out = []
    for k in range(1, st.layers + 1):
        for z in (z0 + k * step, z0 - k * step):
            if r.z_floor_km <= z <= r.z_ceiling_km and k * step >= gap_km - 1e-9:
                out.append(float(z))
    return out

"""The checks a replay with threats adds (issue 10), on tracks in the scenario's local frame.

========================  ===================================================================
check                     passes when
========================  ===================================================================
``threat_clearance``      no flown sample lies inside a threat (horizontal distance to its
                          centre at the sample's time < radius, below its top) from its
                          ``known_s`` + the measured reaction of that re-plan on, while it
                          exists (until ``until_s``); a re-plan whose swaps did not all
                          succeed has no reaction: judged from ``known_s``
``reaction``              every re-plan came back and every new mission became active (the
                          swaps' results); the value is the largest reaction (vehicle s from
                          known_s to the last new mission active), the wall seconds alongside
``hold``                  every vehicle sent to hold reached its hold circle (within its radius
                          + 100 m) and stayed out of every threat (threat_clearance)
========================  ===================================================================

Threat positions come from :meth:`planner.replan.Threat.centre_at` (the scenario's definition:
fixed, or moving at ``velocity_km_s`` from ``known_s`` on); the test is plain geometry on the
samples, independent of the re-planner.
"""
from __future__ import annotations

import math

import numpy as np

from .track_checks import Check

HOLD_SLACK_KM = 0.1


def _reaction_of(events, known_s: float) -> float | None:
    ev = next((e for e in events if e.known_s == known_s), None)
    return None if ev is None else ev.reaction_s


def threat_margins(threat, track: np.ndarray, t_from_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(times s, horizontal distance km outside the threat's wall: negative inside) of the
    track's samples from ``t_from_s`` to the threat's ``until_s`` that are below its top."""
    tr = np.asarray(track, float)
    m = (tr[:, 0] >= t_from_s) & (tr[:, 0] <= threat.until_s) & (tr[:, 3] < threat.top_km)
    if not m.any():
        return np.zeros(0), np.zeros(0)
    t = tr[m, 0]
    vx, vy = threat.velocity_km_s
    dt = np.maximum(t - threat.known_s, 0.0)
    cx, cy = threat.x_km + vx * dt, threat.y_km + vy * dt
    return t, np.hypot(tr[m, 1] - cx, tr[m, 2] - cy) - threat.radius_km


def threat_checks(scenario, tracks: dict, events: list, holds: dict) -> list[Check]:
    """``threat_clearance``, ``reaction`` and (when a vehicle holds) ``hold`` (module docstring).
    ``events``: gcs.flight.dynamic.ReplanEvent list; ``holds``: {sysid: planner.replan.Hold}."""
    out = []
    worst = (math.inf, None)
    for th in scenario.threats:
        r = _reaction_of(events, th.known_s)
        t0 = th.known_s + (r if r is not None else 0.0)
        for s, tr in tracks.items():
            if len(tr) == 0:
                continue
            t, d = threat_margins(th, tr, t0)
            if len(d) and d.min() < worst[0]:
                i = int(np.argmin(d))
                worst = (float(d[i]), (s, th, float(t[i]), t0))
    if worst[1] is None:
        out.append(Check("threat_clearance", True, math.inf, 0.0, "km",
                         "no flown sample below a threat's top while it was known"))
    else:
        d, (s, th, t, t0) = worst
        where = "INSIDE" if d < 0 else "outside"
        out.append(Check("threat_clearance", d >= 0, d, 0.0, "km",
                         f"closest: UAV {s} {abs(d):.3f} km {where} {th.ident!r} at t = {t:.1f} s (judged from "
                         f"known_s + reaction = {t0:.1f} s); required: never inside"))
    out.append(_reaction_check(events))
    if holds:
        out.append(_hold_check(tracks, events, holds))
    return out


def _reaction_check(events) -> Check:
    parts, ok, worst = [], True, 0.0
    for e in events:
        bad = [w for w in e.swaps if not w.ok]
        if e.reaction_s is None:
            ok = False
            why = "; ".join(w.message for w in bad) or e.message
            parts.append(f"known {e.known_s:g} s: not every new mission active ({why})")
            continue
        worst = max(worst, e.reaction_s)
        who = ", ".join(str(w.sysid) for w in e.swaps) or "none touched"
        parts.append(f"known {e.known_s:g} s: UAV {who} on new missions after {e.reaction_s:.1f} s "
                     f"({e.reaction_wall_s:.2f} s wall; re-plan {e.cpu_s:.2f} s CPU)")
    return Check("reaction", ok, worst if ok else math.inf, math.inf, "s", "; ".join(parts) or "no threat")


def _hold_check(tracks, events, holds) -> Check:
    bad, parts = [], []
    for s, h in sorted(holds.items()):
        tr = tracks.get(s)
        t_swap = min((w.t_s for e in events for w in e.swaps if w.sysid == s and w.ok and w.t_s is not None),
                     default=math.inf)
        if tr is None or len(tr) == 0:
            bad.append(s)
            continue
        after = tr[tr[:, 0] >= t_swap]
        d = np.hypot(after[:, 1] - h.x_km, after[:, 2] - h.y_km) if len(after) else np.array([math.inf])
        reached = bool(d.min() <= h.radius_km + HOLD_SLACK_KM)
        if not reached:
            bad.append(s)
        parts.append(f"UAV {s} {'at' if reached else 'NOT at'} its hold ({h.x_km:.2f}, {h.y_km:.2f}) km "
                     f"r {h.radius_km:.2f} km ({h.reason})")
    return Check("hold", not bad, float(len(bad)), 0.0, "vehicles", "; ".join(parts))

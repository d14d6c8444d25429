"""The five checks of a replayed flight (:func:`check_tracks`) on tracks in the scenario's frame.

========================  ===================================================================
check                     passes when
========================  ===================================================================
``terrain_clearance``     z - terrain(x, y) >= clearance - alt_tolerance at every sample,
                          except in the vertical take-off / landing column at a ground start
                          or goal (horizontal distance < ``column_km``, below the column top)
``z_max``                 z <= z_max + alt_tolerance at every sample
``separation``            every pair's distance >= d_ss(t) - separation_tolerance from t = 0
                          to the latest flown arrival; d_ss of eq. (2) on the plan's schedule
                          (D until final_phase_fraction * T, d after, T the latest planned
                          arrival); tracks interpolated on a 0.5 s grid
``arrival_spread``        every vehicle reached its goal, and max - min arrival time <=
                          the plan's spread + spread_tolerance
``path_deviation``        distance of every sample up to the vehicle's arrival (after it, the
                          end item is flown) from the planned 3D path <= the largest
                          acceptance radius of the vehicle's waypoints (the turn radius: corners
                          are cut by at most that) + deviation_tolerance
========================  ===================================================================

Real vehicles are not the plan: the :class:`Tolerances` and the phases exempted (a take-off leg,
what is flown after the goal) are explained where they are applied.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from planner import required_separation_km

from ..dialect import MAV
from ..mission.items import Mission



@dataclass(frozen=True)
class Tolerances:
    """Slack of the replay checks (flight is not the plan: corners are cut, climbs are limited)."""

    alt_m: float = 10.0
    separation_km: float = 0.025
    spread_s: float = 15.0
    deviation_m: float = 60.0
    column_km: float = 0.06


@dataclass(frozen=True)
class Check:
    """One replay check: ``value`` against ``limit`` (``unit``), ``detail`` says where."""

    name: str
    ok: bool
    value: float
    limit: float
    unit: str
    detail: str

    def line(self) -> str:
        return f"{self.name}: {'ok' if self.ok else 'FAILED'}: {self.detail}"

    def to_dict(self) -> dict:
        return {"name": self.name, "ok": self.ok, "value": _num(self.value), "limit": _num(self.limit),
                "unit": self.unit, "detail": self.detail}


def _num(x):
    return None if x is None or not math.isfinite(x) else float(x)


def arrival_time(track: np.ndarray, goal_km, radius_km: float) -> float | None:
    """Time (s) when the track first enters the circle of ``radius_km`` (horizontally) around the
    goal, the straight line between consecutive samples counted (a vehicle sampled every few
    seconds may cross the circle between two samples); None when it never does."""
    if len(track) == 0:
        return None
    p = track[:, 1:3] - np.asarray(goal_km, float)[:2]
    if np.hypot(*p[0]) <= radius_km:
        return float(track[0, 0])
    a, b = p[:-1], p[1:]
    d = b - a
    # first u in [0, 1] with |a + u d| = r: u^2 |d|^2 + 2 u a.d + |a|^2 - r^2 = 0
    A = np.sum(d * d, axis=1)
    B = 2.0 * np.sum(a * d, axis=1)
    C = np.sum(a * a, axis=1) - radius_km**2
    disc = B * B - 4.0 * A * C
    ok = (A > 0) & (disc >= 0)
    u = np.full(len(a), np.inf)
    u[ok] = (-B[ok] - np.sqrt(disc[ok])) / (2.0 * A[ok])
    hit = np.nonzero((u >= 0.0) & (u <= 1.0))[0]
    if len(hit) == 0:
        return None
    i = int(hit[0])
    return float(track[i, 0] + u[i] * (track[i + 1, 0] - track[i, 0]))


def distance_to_path_km(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance (km) of each point (M, 3) to the 3D polyline ``path`` (N, 3)."""
    p = np.asarray(points, float)[:, None, :]
    a = np.asarray(path, float)[None, :-1, :]
    b = np.asarray(path, float)[None, 1:, :]
    ab = b - a
    L2 = np.maximum(np.sum(ab * ab, axis=-1), 1e-18)
    u = np.clip(np.sum((p - a) * ab, axis=-1) / L2, 0.0, 1.0)
    q = a + u[..., None] * ab
    return np.min(np.linalg.norm(p - q, axis=-1), axis=1)


# ----------------------------------------------------------------------------------- checks

def _column_mask(track, path, scenario, tol: Tolerances) -> np.ndarray:
    """Samples inside a vertical take-off / landing column of the planned path."""
    mask = np.zeros(len(track), bool)
    for a, b in ((0, 1), (-1, -2)):
        p0, p1 = path[a], path[b]
        if np.hypot(*(p1[:2] - p0[:2])) < 1e-6:  # a vertical first / last leg
            top = max(p0[2], p1[2]) + tol.alt_m / 1000.0
            near = np.hypot(track[:, 1] - p0[0], track[:, 2] - p0[1]) < tol.column_km
            mask |= near & (track[:, 3] <= top)
    return mask


def check_tracks(scenario, plan, missions: dict[int, Mission], tracks: dict[int, np.ndarray],
                 tol: Tolerances = Tolerances(), takeoff_end_s: dict[int, float] | None = None,
                 segments: dict | None = None, holding: frozenset = frozenset(),
                 hold_end_s: dict[int, float] | None = None, held_s: dict | None = None
                 ) -> tuple[list[Check], dict[int, float | None]]:
    """The five checks of the module docstring on flown ``tracks``; returns (checks, arrivals).

    ``takeoff_end_s``: {sysid: track time (s) when the vehicle left its NAV_TAKEOFF item}.  Until
    then it flies its own take-off (a plane's climb-out along its heading, not the plan's vertical
    column): the scenario's clearance does not apply to take-off legs, so those samples are
    exempt from terrain_clearance and path_deviation as the vertical column is (z_max and
    separation still apply).

    Re-planned in flight (gcs.flight.dynamic): ``plan`` is the final one (goals, d_ss's T, the
    spread), ``segments`` {sysid: [(t_from_s, path_km), ...]} the path flown from each time on
    (path_deviation judges a sample against the path in effect), ``holding`` the vehicles sent to
    hold (their "goal" is the hold circle: arrived, but not part of the arrival spread).
    ``hold_end_s``: {sysid: track time (s) when it reached the item after its start-delay hold
    (NAV_LOITER_TIME)}: it circles there (the autopilot's loiter radius, not the plan's point) and
    turns out of the circle onto its path, so path_deviation counts its samples from when it is
    back within the allowance after that on.  ``held_s``: {sysid: [(from s, to s)]} the holds the
    separation monitor commanded (gcs.flight.sepmon): it circles or hovers where it was, so
    path_deviation skips those samples until it is back within the allowance after each.
    """
    takeoff_end_s = takeoff_end_s or {}
    vps = {vp.sysid: vp for vp in plan.vehicles}
    checks = _check_altitudes(scenario, tracks, vps, tol, takeoff_end_s, segments)
    arrivals = {s: arrival_time(tr, np.asarray(vps[s].path_km)[-1], _goal_radius_km(missions.get(s)))
                for s, tr in tracks.items()}
    got = [a for s, a in arrivals.items() if a is not None and s not in holding]
    checks += _check_arrival_spread(plan, arrivals, got, holding, tol)
    checks += _check_separation(scenario, plan, tracks, got, tol)
    checks += _check_path_deviation(missions, tracks, vps, arrivals, tol, takeoff_end_s, segments,
                                    holding, hold_end_s, held_s or {})
    return checks, arrivals


def _check_altitudes(scenario, tracks, vps, tol: Tolerances, takeoff_end_s, segments) -> list[Check]:
    """terrain_clearance (m above terrain, take-off / goal columns and take-off legs exempt) and
    z_max (km) over every sample."""
    cons = scenario.constraints
    checks: list[Check] = []
    worst_clr = (math.inf, None, None)
    worst_top = (-math.inf, None, None)
    for s, tr in tracks.items():
        if len(tr) == 0:
            continue
        ground = np.asarray(scenario.terrain.height_km(tr[:, 1], tr[:, 2]), float)
        above = (tr[:, 3] - ground) * 1000.0
        for path in {id(q): q for q in (_first_path(segments, s, vps), vps[s].path_km)}.values():
            above[_column_mask(tr, np.asarray(path), scenario, tol)] = math.inf  # take-off and goal columns
        if s in takeoff_end_s:
            above[tr[:, 0] <= takeoff_end_s[s]] = math.inf
        i = int(np.argmin(above))
        if above[i] < worst_clr[0]:
            worst_clr = (float(above[i]), s, tr[i])
        j = int(np.argmax(tr[:, 3]))
        if tr[j, 3] > worst_top[0]:
            worst_top = (float(tr[j, 3]), s, tr[j])
    need = 1000.0 * cons.clearance_km - tol.alt_m
    v, s, p = worst_clr
    if s is not None:
        checks.append(Check("terrain_clearance", v >= need, v, need, "m",
                            f"lowest {v:.1f} m above terrain (UAV {s} at t = {p[0]:.1f} s, x = {p[1]:.3f} km, "
                            f"y = {p[2]:.3f} km); required >= {need:.1f} m (clearance "
                            f"{1000 * cons.clearance_km:.0f} m - {tol.alt_m:g} m tolerance)"))
    zlim = scenario.airspace.z_max_km + tol.alt_m / 1000.0
    v, s, p = worst_top
    if s is not None:
        checks.append(Check("z_max", v <= zlim, v, zlim, "km",
                            f"highest {v:.3f} km (UAV {s} at t = {p[0]:.1f} s); required <= {zlim:.3f} km "
                            f"(z_max {scenario.airspace.z_max_km:g} km + {tol.alt_m:g} m tolerance)"))
    return checks


def _check_arrival_spread(plan, arrivals: dict[int, float | None], got: list[float], holding,
                          tol: Tolerances) -> list[Check]:
    """arrival_spread: every vehicle arrived (times in s), max - min of ``got`` (the arrivals not
    at a hold) within the plan's spread + tolerance (s)."""
    missing = [s for s, a in arrivals.items() if a is None]
    planned_spread = plan.arrival_spread_s if math.isfinite(plan.arrival_spread_s) else 0.0
    lim = planned_spread + tol.spread_s
    if missing:
        return [Check("arrival_spread", False, math.inf, lim, "s",
                      f"UAV {', '.join(map(str, missing))} never reached its goal")]
    if not got:
        return []
    spread = max(got) - min(got)
    arr = ", ".join(f"UAV {s} {a:.1f} s" + (" (at its hold)" if s in holding else "") for s, a in arrivals.items())
    planned = ", ".join(f"{vp.arrival_s:.1f}" for vp in plan.vehicles)
    return [Check("arrival_spread", spread <= lim, spread, lim, "s",
                  f"spread {spread:.1f} s ({arr}; planned {planned} s); required <= {lim:.1f} s "
                  f"(planned spread {planned_spread:.1f} s + {tol.spread_s:g} s)")]


def _check_separation(scenario, plan, tracks, got: list[float], tol: Tolerances) -> list[Check]:
    """separation: every pair's distance (km) against d_ss(t) of eq. (2) on a 0.5 s grid from
    t = 0 s to the latest arrival in ``got`` (s; the tracks' end when none)."""
    cons = scenario.constraints
    ids = sorted(s for s, tr in tracks.items() if len(tr) >= 2)
    if len(ids) < 2:
        return []
    T = max(vp.arrival_s for vp in plan.vehicles)  # d_ss(t) is the plan's schedule (eq. 2)
    t_end = max(got) if got else max(float(tracks[s][-1, 0]) for s in ids)
    t = np.arange(0.0, t_end + 1e-9, 0.5)
    need_t = required_separation_km(t, T, cons.safe_distance_km, cons.final_safe_distance_km,
                                    cons.final_phase_fraction)
    pos = {s: np.stack([np.interp(t, tracks[s][:, 0], tracks[s][:, j]) for j in (1, 2, 3)], axis=-1)
           for s in ids}
    worst = (math.inf, None)
    dmin = math.inf
    for a, b in itertools.combinations(ids, 2):
        d = np.linalg.norm(pos[a] - pos[b], axis=1)
        m = d - need_t
        i = int(np.argmin(m))
        dmin = min(dmin, float(d.min()))
        if m[i] < worst[0]:
            worst = (float(m[i]), (a, b, float(t[i]), float(d[i]), float(need_t[i])))
    margin, (a, b, ti, di, ni) = worst
    return [Check("separation", margin >= -tol.separation_km, margin, -tol.separation_km, "km",
                  f"closest to d_ss: UAV {a} and UAV {b} {di:.3f} km apart at t = {ti:.1f} s where "
                  f"d_ss = {ni:.3f} km (margin {1000 * margin:+.0f} m, tolerance "
                  f"{1000 * tol.separation_km:g} m); min distance {dmin:.3f} km")]


def _check_path_deviation(missions, tracks, vps, arrivals, tol: Tolerances, takeoff_end_s,
                          segments, holding, hold_end_s, held_s=None) -> list[Check]:
    """path_deviation: the largest distance (m) of a judged sample from the path in effect,
    against the acceptance radius + tolerance (m)."""
    worst = (-math.inf, None)
    for s, tr in tracks.items():
        got = _judged_deviation(s, tr, missions, vps, arrivals, tol, takeoff_end_s, segments,
                                holding, hold_end_s)
        if got is not None:
            got = _outside_holds(*got, (held_s or {}).get(s, ()))
        if got is None:
            continue
        tr, dev, allow = got
        i = int(np.argmax(dev - allow))
        if dev[i] - allow > worst[0]:
            worst = (float(dev[i] - allow), (s, float(dev[i]), allow, float(tr[i, 0])))
    if worst[1] is None:
        return []
    ex, (s, dv, allow, ti) = worst
    return [Check("path_deviation", ex <= 0, dv, allow, "m",
                  f"largest {dv:.0f} m from the planned path (UAV {s} at t = {ti:.1f} s); allowed "
                  f"{allow:.0f} m (acceptance radius + {tol.deviation_m:g} m)"
                  + ("; take-off climb-outs not counted" if takeoff_end_s else ""))]


def _judged_deviation(s, tr, missions, vps, arrivals, tol: Tolerances, takeoff_end_s, segments,
                      holding, hold_end_s):
    """(samples judged, their deviation (m), allowance (m)) of vehicle ``s``; None when none is."""
    if len(tr) == 0:
        return None
    arr = arrivals.get(s)
    if arr is not None:
        tr = tr[tr[:, 0] <= arr]  # after the goal the vehicle flies its end item (loiter / land)
    if s in takeoff_end_s:
        # a plane climbs out along its runway heading to its take-off altitude, which the plan
        # models as the vertical column at its start; the legs are checked from there on
        tr = tr[tr[:, 0] > takeoff_end_s[s]]
    if s in holding:  # circling its hold (the hold check judges it) from its swap on
        tr = tr[tr[:, 0] < (segments or {}).get(s, [(math.inf, None)])[-1][0]]
    if len(tr) == 0:
        return None
    dev = _deviation_km(tr, (segments or {}).get(s) or [(-math.inf, vps[s].path_km)]) * 1000.0
    allow = _max_acceptance_m(missions.get(s)) + tol.deviation_m
    if hold_end_s and s in hold_end_s:  # from its start-delay hold until back on its path
        back = np.nonzero((tr[:, 0] > hold_end_s[s]) & (dev <= allow))[0]
        keep = tr[:, 0] >= (tr[back[0], 0] if len(back) else math.inf)
        tr, dev = tr[keep], dev[keep]
        if len(tr) == 0:
            return None
    return tr, dev, allow


def _outside_holds(tr, dev, allow, windows):
    """The judged samples outside each (from, to) window and until back within ``allow`` after it."""
    keep = np.ones(len(tr), bool)
    for t0, t1 in windows:
        back = np.nonzero((tr[:, 0] > t1) & (dev <= allow))[0]
        end = tr[back[0], 0] if len(back) else math.inf
        keep &= ~((tr[:, 0] >= t0) & (tr[:, 0] < end))
    return (tr[keep], dev[keep], allow) if keep.any() else None


def _first_path(segments, sysid, vps):
    seg = (segments or {}).get(sysid)
    return seg[0][1] if seg else vps[sysid].path_km


def _deviation_km(tr: np.ndarray, segments) -> np.ndarray:
    """Distance (km) of each sample to the path in effect at its time (``segments``: ascending
    (t_from_s, path_km))."""
    out = np.empty(len(tr))
    starts = [t for t, _ in segments] + [math.inf]
    for k, (_, path) in enumerate(segments):
        m = (tr[:, 0] >= starts[k]) & (tr[:, 0] < starts[k + 1])
        if k == 0:
            m |= tr[:, 0] < starts[0]
        if m.any():
            out[m] = distance_to_path_km(tr[m, 1:4], np.asarray(path, float))
    return out


def _goal_radius_km(mission: Mission | None) -> float:
    if mission is None:
        return 0.05
    wps = [it for it in mission.items if it.command == MAV.MAV_CMD_NAV_WAYPOINT and it.seq > 0]
    r = wps[-1].param2 if wps else 0.0
    return max(r, 10.0) / 1000.0


def _max_acceptance_m(mission: Mission | None) -> float:
    if mission is None:
        return 0.0
    return max([it.param2 for it in mission.items if it.command == MAV.MAV_CMD_NAV_WAYPOINT and it.seq > 0] + [0.0])



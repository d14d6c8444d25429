"""Dense, independent check of planned paths (written apart from ``planner/``).

Units: km for positions and lengths (x east, y north, z up above the datum), m/s, degrees, s.
The terrain is evaluated here from the scenario's own description (the Gaussian peaks formula
or the height grid, bilinear with the edge value held), not by the scenario's terrain object.

Checks of one path (:func:`check_path`): ends, clearance above the terrain (every 5 m plus a
local refine around the lowest sample), ceiling and airspace box (exact: both are linear along
a leg), no-fly cylinders (exact segment-cylinder test), segment lengths (eq. 17), turns (eq. 18),
climb / descent rate at the vehicle's top speed, and the turn-radius fit of each leg.  Separation
(:func:`separation`) is exact in continuous time, start delays (a stop at the start or the top of
the take-off) included: between the times where either vehicle passes a vertex, stops or starts
again, or d_ss(t) steps, relative motion is linear, so the distance minimum is closed-form.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from .timing import leg_ground_speeds, wind

TOL_KM = 1e-5  # 1 cm of slack on every distance inequality
STEP_KM = 0.005  # dense clearance sampling: every 5 m
G = 9.80665


@dataclass(frozen=True)
class Violation:
    """One broken constraint: ``kind`` (clearance, ceiling, box, no_fly, segment, turn, slope,
    fillet, ends, degenerate, separation), the leg or vertex index, the amount and a message."""

    kind: str
    index: int
    amount: float
    message: str

    def __str__(self):
        return self.message


class FreeSpace:
    """The scenario's free airspace, evaluated by this module's own code (vectorised, km)."""

    def __init__(self, scenario):
        a = scenario.airspace
        self.x = tuple(a.x_km)
        self.y = tuple(a.y_km)
        self.z_max = float(a.z_max_km)
        self.clearance = float(scenario.constraints.clearance_km)
        t = scenario.terrain
        if hasattr(t, "peaks"):
            self._peaks = np.array([[p.x_km, p.y_km, p.height_km, p.sx_km, p.sy_km] for p in t.peaks], float).reshape(-1, 5)
            self._grid = None
        else:
            self._peaks = None
            self._grid = (np.asarray(t.heights_km, float), float(t.x0_km), float(t.y0_km), float(t.cell_km))
        self.cyl = np.array([[z.x_km, z.y_km, z.radius_km, z.top_km] for z in scenario.no_fly], float).reshape(-1, 4)

    def ground(self, x, y):
        """Terrain height (km above datum) at (x, y) km; arrays broadcast."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        if self._peaks is not None:
            z = np.zeros(x.shape)
            for x0, y0, h, sx, sy in self._peaks:
                z += h * np.exp(-((x - x0) / sx) ** 2 - ((y - y0) / sy) ** 2)
            return z
        h, x0, y0, cell = self._grid
        ny, nx = h.shape
        u = np.clip((x - x0) / cell, 0, nx - 1)
        v = np.clip((y - y0) / cell, 0, ny - 1)
        i = np.minimum(np.floor(u).astype(int), nx - 2)
        j = np.minimum(np.floor(v).astype(int), ny - 2)
        fu, fv = u - i, v - j
        return (h[j, i] * (1 - fu) * (1 - fv) + h[j, i + 1] * fu * (1 - fv)
                + h[j + 1, i] * (1 - fu) * fv + h[j + 1, i + 1] * fu * fv)

    def clearance_margin(self, p):
        """Height above terrain + clearance (km) of points (..., 3)."""
        p = np.asarray(p, float)
        return p[..., 2] - self.ground(p[..., 0], p[..., 1]) - self.clearance

    def margin(self, p, box=True):
        """Min over all constraints of a point (km, >= 0 is free): clearance, ceiling, box (unless
        ``box=False``: starts and goals may sit on its faces), cylinders."""
        p = np.asarray(p, float)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        m = np.minimum(self.clearance_margin(p), self.z_max - z)
        if box:
            m = np.minimum(m, np.minimum(np.minimum(x - self.x[0], self.x[1] - x), np.minimum(y - self.y[0], self.y[1] - y)))
        for cx, cy, r, top in self.cyl:
            m = np.minimum(m, np.maximum(np.hypot(x - cx, y - cy) - r, z - top))
        return m

    def leg_clearance_min(self, a, b, step_km=STEP_KM):
        """(min clearance margin km, its parameter t in [0, 1]) along a -> b: dense, then refined."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        L = float(np.linalg.norm(b - a))
        n = max(2, int(math.ceil(L / step_km)) + 1)
        t = np.linspace(0.0, 1.0, n)
        m = self.clearance_margin(a + (b - a) * t[:, None])
        k = int(np.argmin(m))
        lo, hi = t[max(k - 1, 0)], t[min(k + 1, n - 1)]
        if hi > lo:
            r = minimize_scalar(lambda s: float(self.clearance_margin(a + (b - a) * s)), bounds=(lo, hi),
                                method="bounded", options={"xatol": 1e-7})
            if r.fun < m[k]:
                return float(r.fun), float(r.x)
        return float(m[k]), float(t[k])

    def leg_in_cylinder(self, a, b, cyl):
        """Depth (km) of the exact deepest intrusion of segment a -> b into one cylinder (> 0 inside)."""
        cx, cy, r, top = cyl
        a, b = np.asarray(a, float), np.asarray(b, float)
        dz = b[2] - a[2]
        # parameter interval where the segment is below the cylinder's top
        if abs(dz) < 1e-15:
            if a[2] >= top:
                return -math.inf
            t0, t1 = 0.0, 1.0
        else:
            tc = (top - a[2]) / dz
            t0, t1 = (0.0, min(1.0, tc)) if dz > 0 else (max(0.0, tc), 1.0)
            if t1 <= t0:
                return -math.inf
        d = b[:2] - a[:2]
        c = np.array([cx, cy]) - a[:2]
        dd = float(d @ d)
        ts = min(max(float(c @ d) / dd, t0), t1) if dd > 0 else t0
        return r - float(np.hypot(*(a[:2] + d * ts - [cx, cy])))


def _ends(space: FreeSpace, v):
    """(start, goal, vertical take-off?, vertical landing?) as the scenario describes them."""
    S, Gp = np.asarray(v.start_km, float), np.asarray(v.goal_km, float)
    return S, Gp, S[2] < space.ground(S[0], S[1]) + space.clearance - TOL_KM, Gp[2] < space.ground(Gp[0], Gp[1]) + space.clearance - TOL_KM


def turn_angles_deg(path):
    """Angle (deg) between consecutive legs at each interior vertex (eq. 18)."""
    d = np.diff(np.asarray(path, float), axis=0)
    a, b = d[:-1], d[1:]
    c = np.einsum("ij,ij->i", a, b) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def check_path(scenario, vehicle, path, *, skip=()) -> list[Violation]:
    """Every single-vehicle constraint of ``path`` ((N, 3) km) for ``vehicle``; [] when it is clean.

    A vertical first (last) leg from a start (to a goal) under terrain + clearance is the take-off
    (landing) leg: exempt from clearance, and the turn at its top is exempt from eq. (18).
    ``skip`` names kinds not to check (e.g. ``("turn", "fillet")`` for a turn-free reference).
    """
    sp = FreeSpace(scenario)
    c = scenario.constraints
    p = np.asarray(path, float)
    out: list[Violation] = []
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        return [Violation("ends", 0, math.inf, "path is not a list of at least two 3-D points")]
    S, Gp, takeoff, landing = _ends(sp, vehicle)
    if np.linalg.norm(p[0] - S) > 1e-6 or np.linalg.norm(p[-1] - Gp) > 1e-6:
        out.append(Violation("ends", 0, math.inf, "path does not run from the vehicle's start to its goal"))
    seg = np.diff(p, axis=0)
    L = np.linalg.norm(seg, axis=1)
    hor = np.hypot(seg[:, 0], seg[:, 1])
    vertical_end = np.zeros(len(seg), bool)
    vertical_end[0] |= takeoff and hor[0] < 1e-9
    vertical_end[-1] |= landing and hor[-1] < 1e-9
    for i, (a, b) in enumerate(zip(p[:-1], p[1:])):
        out += _leg(sp, c, vehicle, i, a, b, L[i], vertical_end[i])
    gusts = float(np.linalg.norm(wind(scenario, gusts=True))) if vehicle.type == "plane" else 0.0
    out += _turns(p, L, vertical_end, c, vehicle, gusts)
    return [v for v in out if v.kind not in skip]


def _leg(sp: FreeSpace, c, vehicle, i, a, b, L, vertical) -> list[Violation]:
    """Leg i (a -> b, L km): zero length, eq. (17), ceiling, box, no-fly cylinders and, unless it is
    a vertical take-off / landing leg, clearance and the climb / descent rate at top speed."""
    out = []
    if L < 1e-9:
        return [Violation("degenerate", i, 0.0, f"leg {i}: zero length")]
    if L > c.max_segment_km + 1e-9:
        out.append(Violation("segment", i, L - c.max_segment_km, f"leg {i}: {L:.3f} km > L_max {c.max_segment_km} km (eq. 17)"))
    top = max(a[2], b[2])
    if top > sp.z_max + TOL_KM:
        out.append(Violation("ceiling", i, top - sp.z_max, f"leg {i}: reaches {top:.4f} km, above z_max {sp.z_max} km"))
    lo = min(min(a[0], b[0]) - sp.x[0], sp.x[1] - max(a[0], b[0]), min(a[1], b[1]) - sp.y[0], sp.y[1] - max(a[1], b[1]))
    if lo < -TOL_KM:
        out.append(Violation("box", i, -lo, f"leg {i}: leaves the airspace box by {1000 * -lo:.1f} m"))
    for k, cyl in enumerate(sp.cyl):
        depth = sp.leg_in_cylinder(a, b, cyl)
        if depth > TOL_KM:
            out.append(Violation("no_fly", i, depth, f"leg {i}: {1000 * depth:.1f} m inside no-fly cylinder #{k + 1}"))
    if not vertical:
        m, t = sp.leg_clearance_min(a, b)
        if m < -TOL_KM:
            q = a + (b - a) * t
            out.append(Violation("clearance", i, -m, f"leg {i} at ({q[0]:.3f}, {q[1]:.3f}, {q[2]:.3f}) km: "
                                                      f"{1000 * -m:.1f} m under terrain + clearance"))
        rate_lim = vehicle.max_climb_m_s if b[2] > a[2] else vehicle.max_descent_m_s
        rate = vehicle.max_speed_m_s * abs(b[2] - a[2]) / L
        if rate > rate_lim + 1e-6:
            what = "climbs" if b[2] > a[2] else "sinks"
            out.append(Violation("slope", i, rate - rate_lim, f"leg {i} {what} at {rate:.2f} m/s at top speed "
                                                               f"{vehicle.max_speed_m_s} m/s; limit {rate_lim} m/s"))
    return out


def _turns(p, L, vertical_end, c, vehicle, wind_m_s=0.0) -> list[Violation]:
    """Turns over eq. (18) (not at a take-off / landing corner) and legs too short for the
    coordinated turns at their ends (r tan(theta / 2) each, r over the ground from the top speed
    and bank: a plane's turn flown downwind in a wind of ``wind_m_s`` is (v + w)^2 / (g tan bank))."""
    out = []
    ang = turn_angles_deg(p) if len(p) > 2 else np.zeros(0)
    radius = (vehicle.max_speed_m_s + wind_m_s) ** 2 / (G * math.tan(math.radians(vehicle.max_bank_deg))) / 1000.0
    need = np.zeros(len(p))
    for j, th in enumerate(ang):
        if vertical_end[j] or vertical_end[j + 1]:
            continue  # the corner of a take-off / landing leg
        if th > c.max_turn_deg + 1e-6:
            out.append(Violation("turn", j + 1, th - c.max_turn_deg, f"turn of {th:.1f} deg at vertex {j + 1}, limit {c.max_turn_deg} deg (eq. 18)"))
        need[j + 1] = radius * math.tan(math.radians(min(th, 179.0)) / 2)
    for i in range(len(p) - 1):
        short = need[i] + need[i + 1] - L[i]
        if short > 1e-6:
            out.append(Violation("fillet", i, short, f"leg {i}: {1000 * L[i]:.0f} m, its turns need {1000 * (L[i] + short):.0f} m "
                                                     f"at turn radius {1000 * radius:.0f} m"))
    return out


def _timeline(path, speed_m_s, delay_s, hold, shift_s=0.0):
    """(times s, distances km, vertex arc lengths km) of the piecewise-linear distance-flown
    function: each leg at its ground speed (``speed_m_s`` one for all or one per leg) from t =
    ``shift_s``, a stop of ``delay_s`` at vertex ``hold``."""
    L = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(L)])
    v = np.broadcast_to(np.asarray(speed_m_s, float), L.shape)
    t = shift_s + np.concatenate([[0.0], np.cumsum(1000.0 * L / v)])
    t[hold + 1:] += delay_s
    return np.insert(t, hold + 1, t[hold] + delay_s), np.insert(s, hold + 1, s[hold]), s


def _pos(path, speed_m_s, t, delay_s=0.0, hold=0, shift_s=0.0):
    tk, dk, s = _timeline(path, speed_m_s, delay_s, hold, shift_s)
    d = np.interp(np.asarray(t, float), tk, dk)  # held at the start before it leaves and at the goal after arrival
    return np.stack([np.interp(d, s, path[:, k]) for k in range(3)], axis=-1), s


def separation(scenario, paths, speeds, delays=None, holds=None, shifts=None, horizon_s=None, only=None):
    """Exact continuous-time separation of every pair (eqs. 1-2).

    Each vehicle flies its path at its ground speeds ``speeds[k]`` (m/s, one or one per leg) from
    t = ``shifts[k]`` (default 0), stops ``delays[k]`` s at vertex ``holds[k]`` (default none)
    and holds at its goal after arriving; T is ``horizon_s`` (default the last arrival, unshifted),
    d_ss(t) = D for t <= final_phase_fraction * T, d after, on the clock (a shifted vehicle does
    not move T_lm); ``only``: the pairs of that vehicle index alone.  Returns (min distance km, min of distance - d_ss km, list of (i, j, t_s,
    dist_km, need_km) breaches, the worst per pair).
    """
    c = scenario.constraints
    paths = [np.asarray(p, float) for p in paths]
    n = len(paths)
    delays = [0.0] * n if delays is None else [float(d) for d in delays]
    holds = [0] * n if holds is None else [int(h) for h in holds]
    shifts = [0.0] * n if shifts is None else [float(x) for x in shifts]
    lines = [_timeline(p, v, d, h, x) for p, v, d, h, x in zip(paths, speeds, delays, holds, shifts)]
    arr = [tk[-1] - x for (tk, _, _), x in zip(lines, shifts)]
    T = (max(arr) if arr else 0.0) if horizon_s is None else float(horizon_s)
    t_lm = c.final_phase_fraction * T
    t0, t1 = min([0.0] + shifts), max([T] + [tk[-1] for tk, _, _ in lines])
    dmin, mmin, breaches = math.inf, math.inf, []
    for i in range(len(paths)):
        for j in range(i + 1, len(paths)):
            if only is not None and only not in (i, j):
                continue
            knots = [t0, t_lm, T, t1, lines[i][0][-1], lines[j][0][-1]]
            for k in (i, j):
                knots.extend(lines[k][0])  # every vertex passing time and the ends of the hold
            t = np.unique(np.clip(knots, t0, t1))
            pa, _ = _pos(paths[i], speeds[i], t, delays[i], holds[i], shifts[i])
            pb, _ = _pos(paths[j], speeds[j], t, delays[j], holds[j], shifts[j])
            r0, r1 = (pa - pb)[:-1], (pa - pb)[1:]
            dv = r1 - r0
            den = np.einsum("ij,ij->i", dv, dv)
            u = np.where(den > 0, np.clip(-np.einsum("ij,ij->i", r0, dv) / np.where(den > 0, den, 1.0), 0.0, 1.0), 0.0)
            dist = np.linalg.norm(r0 + dv * u[:, None], axis=1)
            tm = t[:-1] + u * (t[1:] - t[:-1])
            # the interval ending at T_lm belongs to D (t <= T_lm), the one starting there to d
            need = np.where(t[:-1] < t_lm - 1e-9, c.safe_distance_km, c.final_safe_distance_km)
            # the end points too (the minimum may sit on a knot shared by two intervals)
            dk = np.linalg.norm(pa - pb, axis=1)
            needk = np.where(t <= t_lm + 1e-9, c.safe_distance_km, c.final_safe_distance_km)
            dmin = min(dmin, float(dist.min()), float(dk.min()))
            marg = np.concatenate([dist - need, dk - needk])
            tt = np.concatenate([tm, t])
            dd = np.concatenate([dist, dk])
            nn = np.concatenate([need, needk])
            w = int(np.argmin(marg))
            mmin = min(mmin, float(marg[w]))
            if marg[w] < -TOL_KM:
                breaches.append((i, j, float(tt[w]), float(dd[w]), float(nn[w])))
    return dmin, mmin, breaches


def _check_timing(scenario, vehicle, vp, ground) -> list[str]:
    """A start delay must be >= 0 and held at the start or at the top of a vertical take-off leg;
    the arrival must be the delay plus the flight at these ground speeds."""
    p = np.asarray(vp.path_km, float)
    delay, hold = float(getattr(vp, "start_delay_s", 0.0)), int(getattr(vp, "hold_vertex", 0))
    out = []
    if not (math.isfinite(delay) and delay >= 0):
        out.append(f"start delay {delay} s is not a finite number >= 0")
    sp = FreeSpace(scenario)
    _, _, takeoff, _ = _ends(sp, vehicle)
    if hold not in (0, 1) or (hold == 1 and not (takeoff and np.hypot(*(p[1] - p[0])[:2]) < 1e-9)):
        out.append(f"hold at vertex {hold}: a delay is held at the start or at the top of a vertical take-off leg")
    flight = float((1000.0 * np.linalg.norm(np.diff(p, axis=0), axis=1) / ground).sum())
    if abs(delay + flight - vp.arrival_s) > 1e-3 * max(1.0, vp.arrival_s):
        out.append(f"arrival {vp.arrival_s:.2f} s is not delay {delay:.2f} s + the flight at its ground speeds "
                   f"{flight:.2f} s")
    endurance = float(getattr(vehicle, "endurance_s", math.inf) or math.inf)
    if vp.arrival_s > endurance + 1e-6:
        out.append(f"its flight of {vp.arrival_s:.1f} s is longer than its endurance {endurance:g} s")
    return out


def plan_motion(scenario, result):
    """((paths, ground speeds, delays, holds), problems) of a plan by this oracle's time model."""
    vs = {v.sysid: v for v in scenario.vehicles}
    paths, speeds, problems = [], [], []
    for vp in result.vehicles:
        ground, why = leg_ground_speeds(scenario, vs[vp.sysid], vp)
        why += _check_timing(scenario, vs[vp.sysid], vp, ground)
        problems += [f"UAV {vp.sysid}: {x}" for x in why]
        paths.append(np.asarray(vp.path_km, float)), speeds.append(ground)
    return (paths, speeds, [float(getattr(vp, "start_delay_s", 0.0)) for vp in result.vehicles],
            [int(getattr(vp, "hold_vertex", 0)) for vp in result.vehicles]), problems


def shift_breaches(scenario, motion, tolerance_s: float, steps=(-1.0, -0.5, 0.5, 1.0)):
    """[(vehicle index, shift s, breaches)] of every vehicle shifted alone by each of ``steps``
    times ``tolerance_s`` (its whole schedule earlier or later; T_lm stays the planned one)."""
    paths, speeds, delays, holds = motion
    T = max(_timeline(p, v, d, h)[0][-1] for p, v, d, h in zip(*motion))
    out = []
    for k in range(len(paths)):
        for f in steps:
            shifts = [0.0] * len(paths)
            shifts[k] = f * tolerance_s
            _, _, br = separation(scenario, paths, speeds, delays, holds, shifts=shifts, horizon_s=T, only=k)
            if br:
                out.append((k, shifts[k], br))
    return out


def check_plan(scenario, result, *, skip=()) -> list[str]:
    """Every violation of a returned plan (paths, speeds in the wind, timing, separation on the
    schedule and with any one vehicle off it by ``schedule_tolerance_s``), as messages naming the UAV."""
    out = []
    vs = {v.sysid: v for v in scenario.vehicles}
    if len(result.vehicles) != len(scenario.vehicles):
        out.append(f"plan has {len(result.vehicles)} paths for {len(scenario.vehicles)} vehicles")
    for vp in result.vehicles:
        v = vs.get(vp.sysid)
        if v is None:
            return out + [f"UAV {vp.sysid}: not in the scenario"]
        out.extend(f"UAV {vp.sysid}: {x}" for x in check_path(scenario, v, vp.path_km, skip=skip))
    motion, problems = plan_motion(scenario, result)
    out += problems
    if len(result.vehicles) < 2 or "separation" in skip:
        return out
    ids = [vp.sysid for vp in result.vehicles]
    _, _, br = separation(scenario, *motion)
    out.extend(f"UAVs {ids[i]} and {ids[j]}: {1000 * d:.2f} m apart at t = {t:.2f} s, d_ss = {1000 * n:.0f} m "
               f"({1000 * (n - d):.2f} m short)" for i, j, t, d, n in br)
    tau = float(getattr(scenario.constraints, "schedule_tolerance_s", 0.0) or 0.0)
    if br or tau <= 0 or "schedule" in skip:
        return out
    for k, shift, brs in shift_breaches(scenario, motion, tau):
        i, j, t, d, n = min(brs, key=lambda b: b[3] - b[4])
        out.append(f"UAV {ids[k]} {abs(shift):g} s {'late' if shift > 0 else 'early'}: UAVs {ids[i]} and {ids[j]} "
                   f"{1000 * d:.2f} m apart at t = {t:.2f} s, d_ss = {1000 * n:.0f} m")
    return out

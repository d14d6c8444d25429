"""From a lattice route to a flyable path that keeps every constraint, and the final check.

1. shortcut ("string pulling") on the continuous terrain, then relax the corners toward their
   neighbours while the legs stay free (a taut string along the clearance surface);
2. enforce the turn limit (18) by cutting corners that turn too sharply;
3. split legs longer than L_max (17);
4. check the result by sampling every 10 m; any violation is reported, never hidden.

Take-off and landing: a start (goal) at or below terrain + clearance gets a vertical leg up to
(down from) the clearance surface; that leg counts in the length, the clearance check does not
apply along it, and the turn limit does not apply at its top corner.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .corners import merge_short_legs, reroute_corner
from .corridors import GATE
from .frames import terrain_frame_strays
from .polish import merge_close, polish
from .scenario import Scenario, Vehicle
from .validity import SAMPLE_KM, TOL_KM, Space


G_M_S2 = 9.80665
FINE_LEVELS_KM = (0.25,)  # the band's extra level (km) for a path still well over its straight line
FINE_SWEEPS, FINE_OMEGA = 20, 1.9  # over-relaxed: the fine band converges in ~20 sweeps, not 60+
FINE_STOP_KM = 1e-3  # ... and ends when a sweep gains under 1 m


@dataclass(frozen=True)
class Ends:
    """Fixed ends of a vehicle's path: start S, top of climb T (== S when airborne), approach point
    G' above the goal (== G when airborne) and goal G, all km; and the vehicle's own geometric
    limits: ``max_slope`` (dz / horizontal distance of a climb, from its climb rate at its top
    speed), ``max_descent_slope`` (the same for a descent, from its descent rate) and
    ``turn_radius_km`` (v_max^2 / (g tan bank))."""

    start: np.ndarray
    top: np.ndarray
    approach: np.ndarray
    goal: np.ndarray
    max_slope: float = np.inf
    turn_radius_km: float = 0.0
    max_descent_slope: float = np.inf
    climb_out_km: float = 0.0  # a plane's first leg after take-off: its climb-out plus a turn radius

    @property
    def min_slope(self) -> float:
        """The smaller of the climb and descent slopes (a leg flown either way keeps both)."""
        return min(self.max_slope, self.max_descent_slope)

    @property
    def takeoff(self) -> bool:
        return bool(np.linalg.norm(self.top - self.start) > TOL_KM)

    @property
    def landing(self) -> bool:
        return bool(np.linalg.norm(self.approach - self.goal) > TOL_KM)


def vehicle_ends(space: Space, v: Vehicle) -> Ends:
    S = np.array(v.start_km, float)
    G = np.array(v.goal_km, float)
    c = space.clearance_km
    gs = float(space.ground_km(S[0], S[1])) + c
    gg = float(space.ground_km(G[0], G[1])) + c
    T = np.array([S[0], S[1], gs]) if S[2] < gs - TOL_KM else S.copy()
    Ga = np.array([G[0], G[1], gg]) if G[2] < gg - TOL_KM else G.copy()
    slope = v.max_climb_m_s / v.max_speed_m_s
    down = v.max_descent_m_s / v.max_speed_m_s
    radius = v.max_speed_m_s**2 / (G_M_S2 * np.tan(np.radians(v.max_bank_deg))) / 1000.0
    climb_out = 0.0
    if v.type == "plane" and S[2] < gs - TOL_KM:  # it climbs out along its first leg at its climb rate
        climb_out = space.scenario.mission.takeoff_alt_m / v.max_climb_m_s * v.max_speed_m_s / 1000.0 + radius
    return Ends(S, T, Ga, G, slope, radius, down, climb_out)


def slopes(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|dz| / horizontal distance of each leg a[i] -> b[i] (inf for a vertical leg)."""
    d = np.atleast_2d(b) - np.atleast_2d(a)
    h = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(h > 1e-12, np.abs(d[:, 2]) / np.maximum(h, 1e-12), np.where(np.abs(d[:, 2]) > 1e-12, np.inf, 0.0))


def slope_limits(a: np.ndarray, b: np.ndarray, climb: float, descent: float) -> np.ndarray:
    """The slope limit of each leg a[i] -> b[i]: ``climb`` where it rises, ``descent`` where it sinks."""
    dz = (np.atleast_2d(b) - np.atleast_2d(a))[:, 2]
    return np.where(dz < 0, descent, climb)


class VehicleSpace:
    """A Space seen by one vehicle: a leg is free only if it is also no steeper than the vehicle
    can climb (climb rate / top speed) or sink (descent rate / top speed), in its direction of
    flight; conservative for any commanded speed."""

    def __init__(self, space: Space, max_slope: float, max_descent_slope: float | None = None):
        self.space = space
        self.max_slope = max_slope
        self.max_descent_slope = max_slope if max_descent_slope is None else max_descent_slope

    def segments_ok(self, a, b, step_km: float = SAMPLE_KM):
        a, b = np.broadcast_arrays(np.atleast_2d(a), np.atleast_2d(b))
        lim = slope_limits(a, b, self.max_slope, self.max_descent_slope)
        return (slopes(a, b) <= lim + 1e-9) & self.space.segments_ok(a, b, step_km)

    def __getattr__(self, name):
        return getattr(self.space, name)


def vehicle_space(space, ends: Ends):
    if isinstance(space, VehicleSpace):
        return space
    return VehicleSpace(space, ends.max_slope, ends.max_descent_slope)


def fillet_shortfalls_km(path: np.ndarray, radius_km: float, exempt=()) -> np.ndarray:
    """For each leg: the length the turns at its two ends need (r tan(theta/2) each, a coordinated
    turn of radius r) minus the leg's length; > 0 means the turns do not fit.  Corners in
    ``exempt`` (vertex indices) need nothing (take-off / landing corners)."""
    p = np.asarray(path, float)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    ang = np.radians(turn_angles_deg(p)) if len(p) > 2 else np.zeros(0)
    need_v = np.zeros(len(p))
    need_v[1:-1] = radius_km * np.tan(np.minimum(ang, np.radians(179.0)) / 2.0)
    for v in exempt:
        need_v[v] = 0.0
    return need_v[:-1] + need_v[1:] - seg


def path_length_km(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def turn_angles_deg(path: np.ndarray) -> np.ndarray:
    """Eq. (18): angle (deg) between consecutive segments a_i, a_(i+1) at each interior vertex."""
    a = np.diff(path, axis=0)
    n = np.linalg.norm(a, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = (a[:-1] * a[1:]).sum(axis=1) / (n[:-1] * n[1:])
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _no_coop(_mid):
    return 0.0


def shortcut(space: Space, pts: np.ndarray, coop=_no_coop) -> np.ndarray:
    """Greedy string pulling: from each kept point jump to the farthest later point in free sight.

    ``coop(points) -> shortfall`` scores the separation to the other vehicles; a jump is taken only
    if it does not make that score worse (so smoothing never breaks the cooperation)."""
    out = [0]
    i = 0
    n = len(pts)
    while i < n - 1:
        js = np.arange(i + 1, n)
        ok = space.segments_ok(np.repeat(pts[i][None], len(js), 0), pts[js])
        ok[0] = True  # the next point of a valid route is always reachable
        base = coop(np.concatenate([pts[out], pts[i + 1 :]]))
        nxt = i + 1
        for j in js[np.nonzero(ok)[0]][::-1]:
            if j == i + 1 or coop(np.concatenate([pts[out], pts[j:]])) <= base + 1e-12:
                nxt = int(j)
                break
        i = nxt
        out.append(i)
    return pts[out]


def relax(space: Space, pts: np.ndarray, sweeps: int = 30, coop=_no_coop) -> np.ndarray:
    """Move each interior vertex toward the midpoint of its neighbours while both legs stay free,
    and drop vertices whose neighbours see each other: shortens toward the taut path.  Moves
    that worsen ``coop`` (separation shortfall) are refused."""
    p = pts.copy()
    score = coop(p)
    for _ in range(sweeps):
        moved = 0.0
        i = 1
        while i < len(p) - 1:
            a, v, b = p[i - 1], p[i], p[i + 1]
            if space.segments_ok(a[None], b[None])[0]:
                q = np.delete(p, i, axis=0)
                sq = coop(q)
                if sq <= score + 1e-12:
                    p, score = q, sq
                    moved += 1.0
                    continue
            mid = 0.5 * (a + b)
            for lam in (0.5, 0.25, 0.1):
                c = v + lam * (mid - v)
                if not space.segments_ok(np.stack([a, c]), np.stack([c, b])).all():
                    continue
                q = p.copy()
                q[i] = c
                sq = coop(q)
                if sq <= score + 1e-12:
                    score = sq
                    moved += float(np.linalg.norm(c - v))
                    p = q
                    break
            i += 1
        if moved < 1e-4:
            break
    return p


def limit_turns(space: Space, pts: np.ndarray, max_turn_deg: float, rounds: int = 60, coop=_no_coop,
                radius_km: float = 0.0) -> tuple[np.ndarray, str]:
    """Bring every corner within ``max_turn_deg`` (18): cut it with a chord (tried shorter when the
    chord is not free), or else pull the vertex toward its neighbours' midpoint.  No step may leave
    the free space or worsen ``coop``.  Returns the path and "" or the reason it could not be fixed.
    The first and last vertices are the path's fixed ends (no turn there)."""
    p = pts.copy()
    stuck = set()
    for _ in range(rounds):
        ang = turn_angles_deg(p)
        bad = [int(b) + 1 for b in np.nonzero(ang > max_turn_deg + 1e-9)[0]]
        todo = [i for i in bad if tuple(np.round(p[i], 9)) not in stuck]
        if not bad:
            return p, ""
        if not todo:
            break
        i = todo[0]
        a, v, b = p[i - 1], p[i], p[i + 1]
        la, lb = np.linalg.norm(a - v), np.linalg.norm(b - v)
        base = coop(p)
        new = None
        for frac in (0.45, 0.3, 0.2, 0.1, 0.05, 0.02):
            s_ = frac * min(la, lb)
            c1 = v + s_ * (a - v) / la
            c2 = v + s_ * (b - v) / lb
            if np.linalg.norm(c2 - c1) < max(radius_km, 2.0 * radius_km * np.tan(np.radians(ang[i - 1]) / 4.0)):
                break  # shorter chords leave no room for the two new turns
            if space.segments_ok(np.stack([a, c1, c2]), np.stack([c1, c2, b])).all():
                q = np.concatenate([p[:i], [c1, c2], p[i + 1 :]])
                if coop(q) <= base + 1e-12:
                    new = q
                    break
        if new is None:
            mid = 0.5 * (a + b)
            for lam in (0.5, 0.25, 0.1):
                c = v + lam * (mid - v)
                if space.segments_ok(np.stack([a, c]), np.stack([c, b])).all():
                    q = p.copy()
                    q[i] = c
                    if coop(q) <= base + 1e-12:
                        new = q
                        break
        if new is None:
            stuck.add(tuple(np.round(v, 9)))
        else:
            p = new
    ang = turn_angles_deg(p)
    if (ang > max_turn_deg + 1e-9).any():
        j = int(np.argmax(ang)) + 1
        v = p[j]
        return p, (f"turn of {ang[j - 1]:.1f} deg at ({v[0]:.2f}, {v[1]:.2f}, {v[2]:.3f}) km cannot be brought "
                   f"within {max_turn_deg} deg inside the free space")
    return p, ""


def push_apart(space: Space, pts: np.ndarray, coop, rounds: int = 12) -> np.ndarray:
    """Lower a remaining separation shortfall by moving single vertices (first splitting legs so
    there are vertices to move): each vertex tries steps along +-x, +-y, +-z and keeps a step that
    keeps its legs free and strictly lowers ``coop``.  Stops at zero shortfall."""
    p = split_long(pts, 1.0)
    score = coop(p)
    dirs = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    for step in (0.4, 0.2, 0.1, 0.05) * (rounds // 4):
        if score <= 0:
            break
        improved = False
        frac = arc_fraction(p)
        lo, hi = getattr(coop, "region", lambda q: (0.0, 1.0))(p)
        for i in range(1, len(p) - 1):
            if not (lo - 0.1 <= frac[i] <= hi + 0.1):
                continue  # only vertices near the conflict can help
            best = None
            for d in dirs:
                c = p[i] + step * d
                if not space.segments_ok(np.stack([p[i - 1], c]), np.stack([c, p[i + 1]])).all():
                    continue
                q = p.copy()
                q[i] = c
                sq = coop(q)
                if sq < score - 1e-12 and (best is None or sq < best[0]):
                    best = (sq, q)
            if best is not None:
                score, p = best
                improved = True
            if score <= 0:
                break
        if not improved and step <= 0.05:
            break
    return p


def altitude_offset(space: Space, scenario: Scenario, ends: Ends, path: np.ndarray, lo: float, hi: float, dz_km: float,
                    ramp: float = 0.08) -> np.ndarray | None:
    """The path with its altitude raised (or lowered) by ``dz_km`` over the fractions [lo, hi] of its
    length, ramping linearly over ``ramp`` on each side (never past the fixed ends); None if the
    result leaves the free space or breaks the turn or segment limits.  Vertical separation is the
    cheapest way out of a converging conflict: it costs little length and keeps the ground track."""
    p = np.asarray(path, float)
    first = 1 if ends.takeoff else 0
    last = len(p) - 2 if ends.landing else len(p) - 1
    f = arc_fraction(p)
    if np.isfinite(ends.min_slope) and ends.min_slope > 0:
        # the ramp (up, then down) must be long enough to climb and sink dz within the limits
        ramp = max(ramp, 1.1 * abs(dz_km) / ends.min_slope / path_length_km(p))
    a = max(lo - ramp, f[first] + 1e-6)
    b = min(hi + ramp, f[last] - 1e-6)
    if not a < b:
        return None
    # keep a ramp on both sides, shorter where the window reaches a fixed end
    half = 0.5 * min(ramp, b - a)
    lo, hi = max(lo, a + half), min(hi, b - half)
    if hi < lo:
        lo = hi = 0.5 * (a + b)
    # add vertices at the ramp's break points so the bump is exactly piecewise linear
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    L = s[-1]
    breaks = sorted({a, lo, hi, b})
    extra = [x for x in breaks if not np.isclose(f, x, atol=1e-9).any()]
    if extra:
        sn = np.union1d(s, np.array(extra) * L)
        p = np.stack([np.interp(sn, s, p[:, d]) for d in range(3)], axis=-1)
        f = sn / L
    w = np.interp(f, [0.0, a, lo, hi, b, 1.0], [0.0, 0.0, 1.0, 1.0, 0.0, 0.0])
    q = p.copy()
    q[:, 2] += dz_km * w
    q = q[np.concatenate([[True], np.linalg.norm(np.diff(q, axis=0), axis=1) > 1e-9])]
    if check_path(space, scenario, ends, q):
        return None
    return q


def arc_fraction(p: np.ndarray) -> np.ndarray:
    """Fraction (0..1) of the path length at each vertex."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    return s / s[-1] if s[-1] > 0 else s


def split_long(pts: np.ndarray, max_km: float) -> np.ndarray:
    """Eq. (17): split each leg longer than L_max into equal collinear pieces."""
    out = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:]):
        L = float(np.linalg.norm(b - a))
        n = max(1, int(np.ceil(L / max_km - 1e-9)))
        for k in range(1, n + 1):
            out.append(a + (b - a) * (k / n))
    return np.array(out)


def assemble(ends: Ends, mid: np.ndarray) -> np.ndarray:
    """Start + (vertical take-off leg) + mid + (vertical landing leg) + goal."""
    pieces = []
    if ends.takeoff:
        pieces.append(ends.start[None])
    pieces.append(mid)
    if ends.landing:
        pieces.append(ends.goal[None])
    return np.concatenate(pieces)


def smooth_route(space: Space, scenario: Scenario, ends: Ends, core: np.ndarray, coop=None,
                 taut: bool = True) -> tuple[np.ndarray, str]:
    """Full path from the lattice route ``core`` (attach nodes included) between the fixed ends.

    ``coop(path) -> shortfall`` (optional) scores a whole path's separation to the vehicles already
    fixed; no smoothing step may make it worse.  Without ``coop`` the path is also pulled taut
    (:func:`planner.polish.polish`, ``taut``); when that version breaks a flight limit the
    smoothed one is returned instead."""
    c = scenario.constraints
    space = vehicle_space(space, ends)
    if coop is None:
        f = _no_coop
    else:
        def f(mid):
            return coop(assemble(ends, mid))

        def region(mid):
            # conflict fractions of the full path, mapped onto mid's fractions (close enough)
            return coop.region(assemble(ends, mid)) if hasattr(coop, "region") else (0.0, 1.0)

        f.region = region
    mid = np.concatenate([[ends.top], core, [ends.approach]])
    mid = shortcut(space, mid, f)
    mid = relax(space, mid, coop=f)
    if coop is None and taut and len(mid) > 2:
        q = polish(space, mid)
        tries = [q]
        if path_length_km(q) > (1.0 + GATE) * float(np.linalg.norm(ends.approach - ends.top)):
            # [choice] still more than GATE over its straight line: the 0.5 km band rests where the
            # lattice route put it (e.g. low round a flank); a 0.25 km level, over-relaxed, lets it
            # climb over (paper2_10uav UAV 8: 20.57 -> 20.45 km)
            fine = polish(space, q, levels=FINE_LEVELS_KM, sweeps=FINE_SWEEPS, omega=FINE_OMEGA, stop_km=FINE_STOP_KM)
            # its 125-250 m legs may be shorter than a plane's turn radius: merge those first
            tries.append(merge_close(space, fine, 1.25 * ends.turn_radius_km) if ends.turn_radius_km > 0 else fine)
        done = [p for p in (_taut_path(space, scenario, ends, mid, q) for q in tries) if p is not None]
        if done:  # the finer band's path may break a limit the coarser one keeps, or fly longer once eased
            return min(done, key=path_length_km), ""
    if f(mid) > 0 and coop is not None and hasattr(coop, "region"):
        # climbing or descending over the conflict costs less length than a detour: try it first
        full = assemble(ends, mid)
        lo, hi = coop.region(full)
        for dz in (0.15, -0.15, 0.3, -0.3, 0.5, -0.5, 0.7, 0.9):
            q = altitude_offset(space, scenario, ends, full, lo, hi, dz) if lo <= hi else None
            if q is not None and coop(q) <= 0:
                mid = q[(1 if ends.takeoff else 0): len(q) - (1 if ends.landing else 0)]
                break
    if f(mid) > 0:
        mid = relax(space, push_apart(space, mid, f), coop=f)
    mid, why = limit_turns(space, mid, c.max_turn_deg, coop=f, radius_km=ends.turn_radius_km)
    if why and coop is not None:
        # flight limits come first: cut the corners even at the cost of separation, which the
        # caller checks in time and repairs by re-planning
        mid, why = _corners(space, mid, c.max_turn_deg, ends.turn_radius_km)
    elif why or coop is None:
        mid, why = _corners(space, mid, c.max_turn_deg, ends.turn_radius_km)
    path = assemble(ends, mid)
    path = split_long(path, c.max_segment_km)
    return path, why


def _taut_path(space, scenario, ends, mid, q):
    """The full path from the polished ``q`` (the smoothed ``mid`` before it), or None when it
    breaks a flight limit."""
    c = scenario.constraints
    # a plane climbs out along its first leg: lengthen it where the sight line is free, else
    # keep the shortcut's first leg (a free sight line)
    while len(q) > 2 and np.linalg.norm(q[1] - q[0]) < ends.climb_out_km and space.segments_ok(q[:1], q[2:3])[0]:
        q = np.delete(q, 1, axis=0)
    if np.linalg.norm(q[1] - q[0]) < ends.climb_out_km:
        q = np.concatenate([mid[:1], polish(space, mid[1:])])
    if not space.segments_ok(q[:-1], q[1:]).all():  # the polish samples every 20 m: re-check at 10 m
        return None
    q, why = _corners(space, q, c.max_turn_deg, ends.turn_radius_km)
    path = split_long(assemble(ends, q), c.max_segment_km)
    if why or check_path(space, scenario, ends, path):
        return None
    if scenario.mission.frame == "terrain" and terrain_frame_strays(
            space, path, 1 if ends.takeoff else 0, len(path) - (2 if ends.landing else 1), 3 * ends.turn_radius_km):
        return None  # a taut path hugs the ceiling or a flank: terrain following would cross it
    return path


def _corners(space, mid, max_turn_deg: float, radius_km: float):
    """The turn limit (18), then corners it could not ease re-routed and legs too short for
    their turns merged (:mod:`planner.corners`); returns (mid, reason or "")."""
    mid, why = limit_turns(space, mid, max_turn_deg, radius_km=radius_km)
    for _ in range(4):
        if not why:
            break
        j = int(np.argmax(turn_angles_deg(mid))) + 1
        q = reroute_corner(space, mid, j, max_turn_deg, min_leg_km=2.5 * radius_km)
        if q is None:
            break
        mid, why = limit_turns(space, q, max_turn_deg, radius_km=radius_km)
    if radius_km > 0:
        mid = merge_short_legs(space, mid, 2.5 * radius_km, max_turn_deg)
    return mid, why


def check_path(space: Space, scenario: Scenario, ends: Ends, path: np.ndarray) -> list[str]:
    """Every constraint of the final path, sampled every 10 m; returns the violations (empty = ok)."""
    c = scenario.constraints
    out = []
    path = np.asarray(path, float)
    if len(path) < 2:
        return ["path has fewer than two points"]
    if np.linalg.norm(path[0] - ends.start) > TOL_KM or np.linalg.norm(path[-1] - ends.goal) > TOL_KM:
        out.append("path does not run from the start to the goal")
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    if (seg < 1e-6).any():
        out.append(f"zero-length leg at vertex {int(np.argmax(seg < 1e-6)) + 1}")
    if (seg > c.max_segment_km + 1e-9).any():
        i = int(np.argmax(seg))
        out.append(f"leg {i + 1} is {seg[i]:.3f} km, longer than max_segment_km {c.max_segment_km}")
    # vertical take-off / landing legs are exempt from clearance and from the turn limit at their top
    first = 1 if ends.takeoff else 0
    last = len(path) - 2 if ends.landing else len(path) - 1
    for i in range(len(path) - 1):
        a, b = path[i], path[i + 1]
        if i < first or i >= last:
            if np.hypot(*(b - a)[:2]) > TOL_KM:
                out.append(f"leg {i + 1}: take-off / landing leg is not vertical")
            if max(a[2], b[2]) > space.z_max_km + TOL_KM:
                out.append(f"leg {i + 1}: above z_max {space.z_max_km} km")
            continue
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / SAMPLE_KM)) + 1)
        pts = a + (b - a) * np.linspace(0, 1, n)[:, None]
        m = space.margin_km(pts)
        if (m < -TOL_KM).any():
            j = int(np.argmin(m))
            q = pts[j]
            ground = float(space.ground_km(q[0], q[1]))
            why = "in a no-fly zone or outside the airspace"
            if q[2] > space.z_max_km + TOL_KM:
                why = f"above z_max {space.z_max_km} km"
            elif q[2] < ground + space.clearance_km - TOL_KM:
                why = f"{1000 * (q[2] - ground):.1f} m above terrain, clearance is {1000 * space.clearance_km:.0f} m"
            out.append(f"leg {i + 1} at ({q[0]:.3f}, {q[1]:.3f}, {q[2]:.3f}) km: {why}")
    a, b = path[first:last], path[first + 1 : last + 1]
    sl = slopes(a, b)
    lim = slope_limits(a, b, ends.max_slope, ends.max_descent_slope) if len(a) else sl
    for i in np.nonzero(sl > lim + 1e-6)[0]:
        what = "sinks" if b[i][2] < a[i][2] else "climbs"
        which = "descent" if what == "sinks" else "climb"
        out.append(f"leg {first + i + 1} {what} at {np.degrees(np.arctan(sl[i])):.1f} deg; the vehicle's {which} "
                   f"limit allows {np.degrees(np.arctan(lim[i])):.1f} deg at its top speed")
    ang = turn_angles_deg(path)
    exempt = []
    for j, a in enumerate(ang):
        v = j + 1  # vertex index
        if (ends.takeoff and v == 1) or (ends.landing and v == len(path) - 2):
            exempt.append(v)
            continue
        if a > c.max_turn_deg + 1e-6:
            out.append(f"turn of {a:.1f} deg at vertex {v}, limit {c.max_turn_deg} deg")
    if ends.turn_radius_km > 0:
        short = fillet_shortfalls_km(path, ends.turn_radius_km, exempt)
        for i in np.nonzero(short > 1e-6)[0][:3]:
            out.append(f"leg {i + 1} is {1000 * seg[i]:.0f} m long; the turns at its ends need "
                       f"{1000 * (seg[i] + short[i]):.0f} m at turn radius {1000 * ends.turn_radius_km:.0f} m")
        # a leg no longer than the acceptance radius (= turn radius) would be skipped in flight
        for i in range(first, last):
            if 1e-6 < seg[i] <= ends.turn_radius_km:
                out.append(f"leg {i + 1} is {1000 * seg[i]:.0f} m long, not longer than the turn radius "
                           f"{1000 * ends.turn_radius_km:.0f} m (the waypoint would be skipped)")
                break
    return out

"""Separation in time: a common arrival T as early as the vehicles' limits allow, and for every
vehicle a timetable (a hold and a speed per group of legs, planner.separation.timetable) that keeps
d_ss(t) (eqs. 1-2) to every other while any one of them is up to ``schedule_tolerance_s`` off its
whole schedule (planner.separation.slip); when none does, the closest feasible alternative with
spread arrivals.  Distances km, times s, speeds m/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scenario import Scenario
from .legs import leg_speeds
from ..problem.geometry import path_length_km
from .pairs import SEPARATION_TOL_KM, flight_s, pair_rows, pair_separation
from .slip import holds_slip, pair_slip, trajectory
from .steady import place_steady, steady_commands, steady_ground
from .timetable import GRID_S, Placement, place

# [choice] common arrivals tried, as multiples of the earliest (every vehicle's fastest flight)
T_STEPS = (1.0, 1.05, 1.12, 1.2, 1.3, 1.4, 1.5, 1.65, 1.8, 2.0, 2.5)
REFINE = 2  # halvings between the last arrival that failed and the first that worked


@dataclass(frozen=True)
class Timing:
    """A space-time schedule: common arrival ``T`` (s), per vehicle its per-leg ground ``speeds``
    (m/s, an array per vehicle), start ``delays`` (s, held at vertex ``holds``: the top of the
    take-off leg, or the start when airborne), ``arrivals`` (s), the arrival ``spread`` (s), the
    worst conflict left (a, b, t_s, dist_km, need_km) or None, its ``margin`` (km, distance -
    d_ss on the nominal schedule) and ``slip`` (s, the least tolerated slip of any pair)."""

    T: float
    speeds: tuple
    delays: np.ndarray
    holds: tuple
    arrivals: np.ndarray
    spread: float
    conflict: tuple | None
    margin: float
    slip: float = math.inf


def equal_arrival_speeds(scenario: Scenario, paths) -> tuple[np.ndarray, np.ndarray, float]:
    """Speeds (m/s) within each vehicle's limits that make the arrival times equal (eqs. 3-5).

    The common flight time T minimises sum_k (v_k / cruise_k - 1)^2 over the times every vehicle
    can meet, i.e. T = sum a_k^2 / sum a_k with a_k = L_k / cruise_k, clipped into
    [max_k L_k / vmax_k, min_k L_k / vmin_k].  When that interval is empty the arrival spread is
    minimised instead (T in the gap, speeds clipped) and returned.  Returns (speeds, arrivals, spread).
    """
    L = np.array([path_length_km(p) * 1000.0 for p in paths])  # m
    vs = scenario.vehicles
    cruise = np.array([v.cruise_speed_m_s for v in vs])
    vmin = np.array([v.min_speed_m_s for v in vs])
    vmax = np.array([v.max_speed_m_s for v in vs])
    lo, hi = float(np.max(L / vmax)), float(np.min(L / vmin))
    a = L / cruise
    T = float((a**2).sum() / a.sum())
    T = min(max(T, lo), hi) if lo <= hi else 0.5 * (lo + hi)
    v = np.clip(L / T, vmin, vmax)
    arr = L / v
    return v, arr, float(arr.max() - arr.min())


def fleet_legs(scenario: Scenario, paths):
    """Each vehicle's legs in the wind (planner.separation.legs); a leg the wind makes unflyable
    keeps the still-air range here (the final checks refuse it with its reason)."""
    out = []
    for v, p in zip(scenario.vehicles, paths):
        legs = leg_speeds(scenario, v, p)
        if legs.why:
            calm = leg_speeds(scenario.replace(environment={"wind_speed_m_s": 0.0, "gust_m_s": 0.0}), v, p)
            legs = type(legs)(v, legs.direction, legs.length_m, np.where(np.isnan(legs.lo), calm.lo, legs.lo),
                              np.where(np.isnan(legs.hi), calm.hi, legs.hi), legs.wind, legs.why)
        out.append(legs)
    return out


def schedule(scenario: Scenario, paths, holds) -> Timing:
    """[choice] Separation in time before space, the earliest common arrival first.

    T from the earliest every vehicle can make (its fastest flight) up the ladder ``T_STEPS``;
    at each T the vehicles are placed one at a time, the least slack (T - fastest flight) first,
    each on the cheapest timetable that keeps d_ss to those placed under the schedule tolerance
    (space-time reservations); the first T at which all are placed wins (refined by halving back
    toward the one before), and the holds are lowered together so the smallest is 0.  Else the
    attempt that placed the most, with the conflict that stopped it."""
    tau = scenario.constraints.schedule_tolerance_s
    env = scenario.environment
    if tau <= 0 and env.wind_speed_m_s + env.gust_m_s <= 0:
        return to_the_second(scenario, paths, holds)
    legs = fleet_legs(scenario, paths)
    fastest = np.array([lg.min_flight_s() for lg in legs])
    T0 = GRID_S * math.ceil(float(fastest.max()) / GRID_S - 1e-9)
    best, failed_T = None, None
    for f in T_STEPS:
        T = GRID_S * math.ceil(T0 * f / GRID_S - 1e-9)
        tm = place_all(scenario, paths, holds, legs, T, tau)
        if tm.conflict is None:
            for _ in range(REFINE if failed_T is not None else 0):
                mid = GRID_S * math.ceil(0.5 * (failed_T + T) / GRID_S)
                if mid >= T or mid <= failed_T:
                    break
                trial = place_all(scenario, paths, holds, legs, mid, tau)
                if trial.conflict is None:
                    tm, T = trial, mid
                else:
                    failed_T = mid
            return lowest_holds(scenario, paths, tm, tau)
        failed_T = T
        if best is None or (tm.margin, tm.slip) > (best.margin, best.slip):
            best = tm
    return best


def to_the_second(scenario: Scenario, paths, holds, n_delays: int = 16, max_delay_s: float = np.inf) -> Timing:
    """[choice] With no schedule tolerance in still air, the schedule of earlier versions: a common
    arrival T and start delays, exact to the second (every vehicle one speed, no margin).

    The equal-arrival T of eqs. (3)-(5) first (:func:`equal_arrival_speeds`), then later ones up to
    the slowest vehicle's time at its minimum speed.  Vehicles are placed one at a time, the least
    slack (room to wait, T - L / v_max) first, each at the smallest start delay d in [0, T - L/v_max]
    whose flight (speed L / (T - d)) keeps d_ss(t) (eqs. 1-2, exact in continuous time) to every
    vehicle already placed: space-time reservations.  A delay also absorbs the arrival spread the
    speed limits leave (a short path waits instead of arriving early).  The first T that leaves no
    conflict wins; else the schedule with the largest worst margin.  Delays are at most
    ``max_delay_s``; they are whole seconds (what a mission's LOITER_TIME holds)."""
    L = np.array([path_length_km(p) * 1000.0 for p in paths])  # m
    vs = scenario.vehicles[:len(paths)] if len(scenario.vehicles) >= len(paths) else scenario.vehicles
    vmin = np.array([v.min_speed_m_s for v in vs])
    vmax = np.array([v.max_speed_m_s for v in vs])
    _, arr0, _ = equal_arrival_speeds(scenario, paths)
    T0 = float(arr0.max())
    lo = float(np.max(L / vmax))
    T_hi = max(T0, float(np.max(L / vmin)))
    Ts = [T0] + [float(x) for x in np.linspace(T0, T_hi, 6)[1:]] if T_hi > T0 + 1.0 else [T0]
    best = None
    for T in Ts:
        tm = _place_exact(scenario, paths, holds, L, vmin, vmax, max(T, lo), n_delays, max_delay_s)
        if tm.conflict is None:
            return tm
        if best is None or tm.margin > best.margin:
            best = tm
    return best


def _place_exact(scenario, paths, holds, L, vmin, vmax, T, n_delays, max_delay_s) -> Timing:
    """Place every vehicle at its smallest conflict-free delay for arrival at T (see :func:`to_the_second`)."""
    # whole seconds: ArduPilot stores a LOITER_TIME as whole seconds, so the mission holds exactly this
    d_lo = np.ceil(np.maximum(0.0, T - L / vmin) - 1e-9)  # a short path at its minimum speed must wait this long
    d_hi = np.maximum(d_lo, np.floor(T - L / vmax + 1e-9))
    d_hi = np.minimum(d_hi, np.maximum(d_lo, np.floor(max_delay_s)))
    delays = d_lo.copy()
    placed = []
    c = scenario.constraints
    for k in np.argsort(d_hi - d_lo, kind="stable"):
        cands = np.unique(np.round(np.linspace(d_lo[k], d_hi[k], n_delays)))

        def margin(d):
            v = L[k] / max(T - d, 1e-9)
            return min((pair_separation(paths[k], v, paths[j], L[j] / (T - delays[j]), T, c.safe_distance_km,
                                        c.final_safe_distance_km, c.final_phase_fraction, (d, holds[k]),
                                        (delays[j], holds[j]))[1] for j in placed), default=np.inf)

        best_d, best_m, prev = cands[0], -np.inf, None
        for d in cands:
            m = margin(d)
            if m >= SEPARATION_TOL_KM:
                best_d, best_m = d, m
                if prev is not None:  # the smallest clear delay: bisect back toward the last blocked one
                    a, b = prev, d
                    while b - a > 1.0:
                        mid = float(np.floor(0.5 * (a + b)))
                        a, b = (a, mid) if margin(mid) >= SEPARATION_TOL_KM else (mid, b)
                    best_d = b
                break
            if m > best_m:
                best_d, best_m = d, m
            prev = d
        delays[k] = best_d
        placed.append(int(k))
    speeds = np.clip(L / np.maximum(T - delays, 1e-9), vmin, vmax)
    arrivals = delays + L / speeds
    conflict, margin = _worst(scenario, paths, speeds, delays, holds)
    return Timing(float(arrivals.max()), speeds, delays, tuple(holds), arrivals, float(arrivals.max() - arrivals.min()),
                  conflict, margin)




def place_all(scenario, paths, holds, legs, T, tau) -> Timing:
    """Every vehicle placed for the common arrival T (see :func:`schedule`), or the attempt with
    the conflict that stopped it: the vehicle that found no timetable, flown steadily, against the
    placed vehicle it comes closest to in time."""
    c = scenario.constraints
    slack = T - np.array([lg.min_flight_s() for lg in legs])
    placed: dict[int, Placement] = {}
    trajs = {}
    stuck = None
    for k in np.argsort(slack, kind="stable"):
        k = int(k)
        others = [trajs[j] for j in placed]
        if scenario.mission.speeds == "one":
            pl = place_steady(legs[k], paths[k], holds[k], T, others, c, tau)
        else:
            pl = place(legs[k], paths[k], holds[k], T, others, c, tau)
        if pl is None:
            stuck = k
            break
        placed[k] = pl
        trajs[k] = trajectory(paths[k], pl.ground, pl.delay_s, holds[k])
    for k in range(len(paths)):
        if k not in placed:
            placed[k] = steady(legs[k], holds[k], T)
    tm = _timing(scenario, paths, holds, placed, T)
    if stuck is None or tm.conflict is None:  # the timetables' sampling is conservative: the exact check judges
        return tm
    return _stuck_conflict(scenario, paths, tm, stuck, [j for j in trajs])


def steady(legs, hold_vertex, T) -> Placement:
    """A vehicle flown at one command for arrival at T (holding what the slowest leaves over)."""
    c = steady_commands(legs, np.array([float(T)]))
    ground = steady_ground(legs, c)[0]
    wait = max(0.0, T - float((legs.length_m / ground).sum()))
    return Placement(ground, float(math.floor(wait)), math.inf)


def _timing(scenario, paths, holds, placed, T) -> Timing:
    speeds = tuple(placed[k].ground for k in range(len(paths)))
    delays = np.array([placed[k].delay_s for k in range(len(paths))])
    arrivals = np.array([d + flight_s(p, v) for p, v, d in zip(paths, speeds, delays)])
    conflict, margin = _worst(scenario, paths, speeds, delays, holds)
    slip = 0.0 if conflict is not None else math.inf
    if conflict is None and len(paths) > 1:
        slip, short = _slip_check(scenario, paths, speeds, delays, holds, float(arrivals.max()))
        if short is not None:
            conflict = short
    return Timing(float(arrivals.max()), speeds, delays, tuple(holds), arrivals, float(arrivals.max() - arrivals.min()),
                  conflict, margin, slip)


def _slip_check(scenario, paths, speeds, delays, holds, T):
    """(the least tolerated slip, at least ``schedule_tolerance_s`` when every pair keeps it; the
    conflict (a, b, t, nan, nan) of the pair with the least slip below it, or None): every pair
    judged by the one-evaluation-a-cell test, the exact slip only of the pairs that fail it."""
    c = scenario.constraints
    tau, t_lm = c.schedule_tolerance_s, c.final_phase_fraction * T
    tr = [trajectory(p, v, d, h) for p, v, d, h in zip(paths, speeds, delays, holds)]
    worst = None
    for a in range(len(tr)):
        for b in range(a + 1, len(tr)):
            if holds_slip(tr[a], tr[b], t_lm, c.safe_distance_km, c.final_safe_distance_km, tau):
                continue
            s, _, tb = pair_slip(tr[a], tr[b], t_lm, c.safe_distance_km, c.final_safe_distance_km)
            if worst is None or s < worst[0]:
                worst = (s, (a, b, tb if math.isfinite(tb) else 0.0, math.nan, math.nan))
    if worst is None or worst[0] >= tau - 1e-6:
        return (tau if worst is None else worst[0]), None
    return worst


def _stuck_conflict(scenario, paths, tm: Timing, k: int, placed) -> Timing:
    """``tm`` with the conflict that stopped vehicle k: the placed vehicle whose tolerated slip to
    k's steady flight is the least, at the time of that closest conflict."""
    c = scenario.constraints
    tk = trajectory(paths[k], tm.speeds[k], tm.delays[k], tm.holds[k])
    worst = None
    for j in placed:
        tj = trajectory(paths[j], tm.speeds[j], tm.delays[j], tm.holds[j])
        s, t_j, t_k = pair_slip(tj, tk, c.final_phase_fraction * tm.T, c.safe_distance_km, c.final_safe_distance_km)
        if worst is None or s < worst[0]:
            worst = (s, j, t_j)
    if worst is None:
        return tm
    s, j, t = worst
    conflict = tm.conflict or (min(j, k), max(j, k), t if math.isfinite(t) else 0.0, math.nan, math.nan)
    return Timing(tm.T, tm.speeds, tm.delays, tm.holds, tm.arrivals, tm.spread, conflict, min(tm.margin, 0.0),
                  min(tm.slip, s))


def lowest_holds(scenario, paths, tm: Timing, tau) -> Timing:
    """Every hold lowered by the smallest (so it is 0): the flights after the holds all move
    earlier together, so no pair's separation changes but for a vehicle still on its take-off leg;
    kept only if it still keeps every pair."""
    m = float(np.min(tm.delays))
    if m < GRID_S:
        return tm
    placed = {k: Placement(tm.speeds[k], float(tm.delays[k] - m), 0.0) for k in range(len(paths))}
    low = _timing(scenario, paths, tm.holds, placed, tm.T - m)
    return low if low.conflict is None else tm


def _worst(scenario, paths, speeds, delays, holds):
    """(worst breach (a, b, t, dist, need) or None, worst margin km) over all pairs, nominal schedule."""
    if len(paths) < 2:
        return None, np.inf
    rows = pair_rows(scenario, paths, speeds, delays, holds)
    a, b, _, m, t, d, need = min(rows, key=lambda r: r[3])
    return ((a, b, t, d, need) if m < -SEPARATION_TOL_KM else None), m


def closest_spread(scenario: Scenario, paths, tm: Timing, n_delays: int = 48) -> Timing | None:
    """The closest feasible alternative when no common arrival keeps d_ss(t): each vehicle keeps
    its speeds of ``tm`` and waits at its hold for the smallest whole-second delay (up to the
    common arrival T) that keeps every vehicle placed before it clear, on the nominal schedule and
    under the schedule tolerance, longest flight first; the arrivals then spread.  None when even
    that leaves a conflict."""
    c = scenario.constraints
    fl = np.array([flight_s(p, v) for p, v in zip(paths, tm.speeds)])
    delays = tm.delays.copy()
    placed = []
    for k in np.argsort(tm.delays - tm.delays.max() + fl, kind="stable")[::-1]:
        def clear(d):
            T = max(max((delays[j] + fl[j] for j in placed), default=0.0), d + fl[k])
            tk = trajectory(paths[k], tm.speeds[k], d, tm.holds[k])
            for j in placed:
                if pair_separation(paths[k], tm.speeds[k], paths[j], tm.speeds[j], T, c.safe_distance_km,
                                   c.final_safe_distance_km, c.final_phase_fraction, (d, tm.holds[k]),
                                   (delays[j], tm.holds[j]))[1] < SEPARATION_TOL_KM:
                    return False
                tj = trajectory(paths[j], tm.speeds[j], delays[j], tm.holds[j])
                if pair_slip(tk, tj, c.final_phase_fraction * T, c.safe_distance_km,
                             c.final_safe_distance_km)[0] < c.schedule_tolerance_s - 1e-6:
                    return False
            return True

        d0 = delays[k]
        ok = [d for d in np.unique(np.round(np.linspace(d0, d0 + tm.T, n_delays))) if clear(d)]
        if not ok:
            return None
        delays[k] = ok[0]
        placed.append(int(k))
    arrivals = delays + fl
    conflict, margin_km = _worst(scenario, paths, tm.speeds, delays, tm.holds)
    if conflict is not None:
        return None
    return Timing(float(arrivals.max()), tm.speeds, delays, tm.holds, arrivals, float(arrivals.max() - arrivals.min()),
                  None, margin_km)

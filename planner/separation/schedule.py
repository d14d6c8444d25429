"""Separation in time: speeds for a common arrival (eqs. 3-5) and a space-time schedule of start
delays that keeps d_ss(t) (eqs. 1-2, exact); when none does, the closest feasible alternative with
spread arrivals.  Distances km, times s, speeds m/s."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..problem.geometry import path_length_km
from ..scenario import Scenario
from .pairs import SEPARATION_TOL_KM, pair_rows, pair_separation


@dataclass(frozen=True)
class Timing:
    """A space-time schedule: common arrival ``T`` (s), per vehicle its ``speeds`` (m/s), start
    ``delays`` (s, held at vertex ``holds``: the top of the take-off leg, or the start when
    airborne), ``arrivals`` (s), the arrival ``spread`` (s), the worst separation ``conflict`` left
    (a, b, t_s, dist_km, need_km) or None, and its ``margin`` (km, distance - d_ss)."""

    T: float
    speeds: np.ndarray
    delays: np.ndarray
    holds: tuple
    arrivals: np.ndarray
    spread: float
    conflict: tuple | None
    margin: float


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


def schedule(scenario: Scenario, paths, holds, n_delays: int = 16, max_delay_s: float = np.inf) -> Timing:
    """[choice] Separation resolved in time before space: a common arrival T and start delays.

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
        tm = _place(scenario, paths, holds, L, vmin, vmax, max(T, lo), n_delays, max_delay_s)
        if tm.conflict is None:
            return tm
        if best is None or tm.margin > best.margin:
            best = tm
    return best


def _place(scenario, paths, holds, L, vmin, vmax, T, n_delays, max_delay_s) -> Timing:
    """Place every vehicle at its smallest conflict-free delay for arrival at T (see :func:`schedule`)."""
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


def closest_spread(scenario: Scenario, paths, tm: Timing, n_delays: int = 48) -> Timing | None:
    """The closest feasible alternative when no equal-arrival schedule keeps d_ss(t): each vehicle
    keeps its speed of ``tm`` and waits at its hold for the smallest whole-second delay (up to the
    common arrival T) that keeps every vehicle placed before it clear, least slack first; the
    arrivals then spread.  None when even that leaves a conflict (the paths must change)."""
    L = np.array([path_length_km(p) * 1000.0 for p in paths])
    c = scenario.constraints
    delays = tm.delays.copy()
    order = np.argsort(tm.delays - tm.delays.max() + L / tm.speeds, kind="stable")[::-1]  # longest flight first
    placed = []
    for k in order:
        def margin(d):
            T = max(max((delays[j] + L[j] / tm.speeds[j] for j in placed), default=0.0), d + L[k] / tm.speeds[k])
            return min((pair_separation(paths[k], tm.speeds[k], paths[j], tm.speeds[j], T, c.safe_distance_km,
                                        c.final_safe_distance_km, c.final_phase_fraction, (d, tm.holds[k]),
                                        (delays[j], tm.holds[j]))[1] for j in placed), default=np.inf)

        d0 = delays[k]
        cands = np.unique(np.round(np.linspace(d0, d0 + tm.T, n_delays)))
        ok = [d for d in cands if margin(d) >= SEPARATION_TOL_KM]
        if not ok:
            return None
        delays[k] = ok[0]
        placed.append(int(k))
    arrivals = delays + L / tm.speeds
    conflict, margin_km = _worst(scenario, paths, tm.speeds, delays, tm.holds)
    if conflict is not None:
        return None
    return Timing(float(arrivals.max()), tm.speeds, delays, tm.holds, arrivals, float(arrivals.max() - arrivals.min()),
                  None, margin_km)


def _worst(scenario, paths, speeds, delays, holds):
    """(worst breach (a, b, t, dist, need) or None, worst margin km) over all pairs."""
    if len(paths) < 2:
        return None, np.inf
    rows = pair_rows(scenario, paths, speeds, delays, holds)
    a, b, _, m, t, d, need = min(rows, key=lambda r: r[3])
    return ((a, b, t, d, need) if m < -SEPARATION_TOL_KM else None), m

"""One vehicle in the free space: its path's fixed ends (take-off and landing legs) and its own
limits (climb and descent slopes at its top speed, turn radius, a plane's climb-out), and the free
space as it sees it (a leg is free only if it can also climb or sink it).  km, m/s."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scenario import Vehicle
from ..wind import ground_turn_radius_km, scenario_wind
from .space import SAMPLE_KM, TOL_KM, Space




@dataclass(frozen=True)
class Ends:
    """Fixed ends of a vehicle's path: start S, top of climb T (== S when airborne), approach point
    G' above the goal (== G when airborne) and goal G, all km; and the vehicle's own geometric
    limits: ``max_slope`` (dz / horizontal distance of a climb, from its climb rate at its top
    speed), ``max_descent_slope`` (the same for a descent, from its descent rate) and
    ``turn_radius_km`` (v_max^2 / (g tan bank); a plane's over the ground in the gusts, (v_max +
    w)^2 / (g tan bank), planner.wind)."""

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
    # a plane's turns and climb-out over the ground: at its top airspeed with the gusts behind it
    gusts = float(np.linalg.norm(scenario_wind(space.scenario, gusts=True))) if v.type == "plane" else 0.0
    radius = ground_turn_radius_km(v.max_speed_m_s, v.max_bank_deg, gusts)
    climb_out = 0.0
    if v.type == "plane" and S[2] < gs - TOL_KM:  # it climbs out along its first leg at its climb rate
        climb_out = space.scenario.mission.takeoff_alt_m / v.max_climb_m_s * (v.max_speed_m_s + gusts) / 1000.0 + radius
    return Ends(S, T, Ga, G, slope, radius, down, climb_out)


def assemble(ends: Ends, mid: np.ndarray) -> np.ndarray:
    """Start + (vertical take-off leg) + mid + (vertical landing leg) + goal."""
    pieces = []
    if ends.takeoff:
        pieces.append(ends.start[None])
    pieces.append(mid)
    if ends.landing:
        pieces.append(ends.goal[None])
    return np.concatenate(pieces)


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

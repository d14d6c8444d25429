"""The data of a re-plan: a vehicle's state in flight, a hold, and the re-plan's result (km, s, m/s)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..result import PlanResult


@dataclass(frozen=True)
class VehicleState:
    """Where a vehicle is at ``t_s`` (s after take-off): position (km, local frame), course over
    ground ``heading_rad`` (radians from +x east, counter-clockwise), ground speed (m/s) and
    ``next_index``, the index in its current ``path_km`` of the vertex it flies to next."""

    sysid: int
    t_s: float
    x_km: float
    y_km: float
    z_km: float
    heading_rad: float
    speed_m_s: float
    next_index: int

    @property
    def position_km(self) -> np.ndarray:
        return np.array([self.x_km, self.y_km, self.z_km])


def heading_from_compass_deg(deg: float) -> float:
    """A compass heading (deg, 0 = north, clockwise: MAVLink's hdg / 100) as ``heading_rad``."""
    return math.atan2(math.cos(math.radians(deg)), math.sin(math.radians(deg)))


@dataclass(frozen=True)
class Hold:
    """A loiter circle (centre km, radius km) outside every threat, and why the vehicle holds."""

    x_km: float
    y_km: float
    z_km: float
    radius_km: float
    reason: str


@dataclass(frozen=True, eq=False)
class ReplanResult:
    """The outcome of :func:`planner.replan.replan` (its module docstring says every field)."""

    plan: PlanResult
    replanned: tuple[int, ...]
    holds: dict[int, Hold]
    arrival_spread_s: float
    message: str
    cpu_s: float
    success: bool
    start_s: dict[int, float] = field(default_factory=dict)
    arrival_abs_s: dict[int, float] = field(default_factory=dict)
    touched: dict[int, str] = field(default_factory=dict)
    min_threat_distance_km: float = math.inf

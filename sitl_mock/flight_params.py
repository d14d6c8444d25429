"""The performance limits of a mock vehicle's flight (:class:`FlightParams`, SI units)."""
from __future__ import annotations

import math
from dataclasses import InitVar, dataclass

G_M_S2 = 9.80665


@dataclass(frozen=True)
class FlightParams:
    """Performance limits of a mock vehicle (SI units).

    cruise_speed_m_s: horizontal speed until a DO_CHANGE_SPEED; max_bank_deg: bank limit phi_max;
    climb_rate_m_s / sink_rate_m_s: vertical speed limits; acceptance_radius_m: used when an
    item's param2 is 0; loiter_radius_m: used when a loiter's param3 is 0; step_s: simulated
    integration step.  (``cruise_speed_mps``, ``climb_rate_mps`` and ``sink_rate_mps`` are still
    taken as keywords, the old spellings.)
    """

    cruise_speed_m_s: float = 15.0
    max_bank_deg: float = 30.0
    climb_rate_m_s: float = 5.0
    sink_rate_m_s: float = 3.0
    acceptance_radius_m: float = 10.0
    loiter_radius_m: float = 60.0
    step_s: float = 0.1
    #: "generic" (the kinematics of :mod:`sitl_mock.flight`, any speed asked), "plane"
    #: (ArduPlane-like) or "copter" (ArduCopter-like); see :func:`sitl_mock.limits.ardupilot_flight`.
    kind: str = "generic"
    min_speed_m_s: float = 0.0
    max_speed_m_s: float = math.inf
    #: plane: L1 navigation's turn-rate cap pi / (NAVL1_PERIOD * NAVL1_DAMPING), rad/s
    turn_rate_cap_rad_s: float = math.inf
    #: plane: climb-out rate of a take-off (m/s); 0 = climb_rate_m_s
    takeoff_climb_m_s: float = 0.0
    #: copter: final descent rate of a landing below 10 m (m/s); 0 = sink_rate_m_s
    land_speed_m_s: float = 0.0
    #: plane: ArduPlane's L1 navigation on legs, NAVL1_PERIOD (s) and NAVL1_DAMPING (0: none,
    #: the vehicle aims at a point ahead on the leg instead)
    l1_period_s: float = 0.0
    l1_damping: float = 0.0
    #: copter: how fast it speeds up and slows down along its legs (m/s^2; 0 = at once), and
    #: the speed it slows to for a corner of 90 deg or more (m/s), :mod:`sitl_mock.navigation`
    accel_m_s2: float = 0.0
    brake_m_s2: float = 0.0
    corner_speed_m_s: float = 0.0
    cruise_speed_mps: InitVar[float | None] = None
    climb_rate_mps: InitVar[float | None] = None
    sink_rate_mps: InitVar[float | None] = None

    def __post_init__(self, cruise_speed_mps, climb_rate_mps, sink_rate_mps):
        for name, old in (("cruise_speed_m_s", cruise_speed_mps), ("climb_rate_m_s", climb_rate_mps),
                          ("sink_rate_m_s", sink_rate_mps)):
            if old is not None:
                object.__setattr__(self, name, old)

    def turn_rate_rad_s(self, speed_m_s: float) -> float:
        """omega = min(g tan(phi_max) / v, the L1 cap) in rad/s (v floored at 1 m/s)."""
        w = G_M_S2 * math.tan(math.radians(self.max_bank_deg)) / max(speed_m_s, 1.0)
        return min(w, self.turn_rate_cap_rad_s)

    def turn_radius_m(self, speed_m_s: float) -> float:
        """R = max(v^2 / (g tan(phi_max)), v / L1 cap) in metres."""
        r = speed_m_s ** 2 / (G_M_S2 * math.tan(math.radians(self.max_bank_deg)))
        if math.isfinite(self.turn_rate_cap_rad_s):
            r = max(r, speed_m_s / self.turn_rate_cap_rad_s)
        return r

    def l1_distance_m(self, speed_m_s: float) -> float:
        """How far ahead on a leg's line the vehicle aims (m): ArduPlane's L1 distance
        v / (the L1 turn-rate cap) = NAVL1_PERIOD * NAVL1_DAMPING * v / pi, else two turning
        radii (at least 10 m)."""
        if math.isfinite(self.turn_rate_cap_rad_s):
            return max(speed_m_s, 1.0) / self.turn_rate_cap_rad_s
        return max(2.0 * self.turn_radius_m(speed_m_s), 10.0)

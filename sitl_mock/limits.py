"""Flight limits of an ArduPilot mock vehicle from its parameters (ArduPilot's names and units).

The Copter top speed per lean angle was flown on this repository's ArduCopter SITL (AUTO, default
parameters, DO_CHANGE_SPEED 20-25 m/s, GLOBAL_POSITION_INT); the Plane rules follow ArduPlane's
TECS / L1 parameters, checked by tests/sitl/test_contract_flight.py.
"""
from __future__ import annotations

import math

from .flight_params import FlightParams


#: ArduCopter top horizontal speed (m/s) on a level leg against ANGLE_MAX (deg), flown on this
#: repository's SITL with default parameters and DO_CHANGE_SPEED 20-25 m/s (GLOBAL_POSITION_INT;
#: the same figures as the measurement of commit 1289f10).  A climbing leg briefly shows up to
#: ~0.7 m/s (30 deg) / 1.7 m/s (45 deg) more; not modelled.
COPTER_TOP_SPEED = ((30.0, 10.3), (45.0, 15.2), (60.0, 18.6))
#: ArduCopter SITL's drag on each body axis grows as v^2 + COPTER_DRAG_LINEAR_M_S * v (a
#: quadratic body drag plus the rotors' linear momentum drag, libraries/SITL/SIM_Frame.cpp);
#: fitted to one measured leg: 9.0 m/s over the ground across a 7 m/s wind at ANGLE_MAX 30 deg
#: (bench/results/wind_bench.txt).
COPTER_DRAG_LINEAR_M_S = 10.7
#: ArduCopter SITL's corners (S-curves; bench/results/wind_bench.txt, legs in wind): it slows
#: down at WPNAV_ACCEL, speeds up again at about 0.42 of it (its jerk limit stretches that
#: out), and slows to about 2.6 m/s for a 90 deg corner; fitted to what the corners cost (4.6 s
#: on a 10 m/s leg from a corner to a stop) with full speed over the middle of a 150 m leg.
COPTER_ACCEL_SHARE = 0.42
COPTER_CORNER_M_S = 2.6


def copter_top_speed_m_s(angle_max_deg: float) -> float:
    """Top speed (m/s) at a lean limit (deg): the measured table, linear between its points,
    scaled by sqrt(tan) outside it (drag ~ v^2)."""
    pts = COPTER_TOP_SPEED
    a = float(angle_max_deg)
    if a <= pts[0][0] or a >= pts[-1][0]:
        ref_a, ref_v = pts[0] if a <= pts[0][0] else pts[-1]
        a = min(max(a, 1.0), 80.0)
        return ref_v * math.sqrt(math.tan(math.radians(a)) / math.tan(math.radians(ref_a)))
    for (a0, v0), (a1, v1) in zip(pts, pts[1:]):
        if a0 <= a <= a1:
            return v0 + (v1 - v0) * (a - a0) / (a1 - a0)
    return pts[-1][1]


def _copter_drag(v_m_s: float) -> float:
    return v_m_s * v_m_s + COPTER_DRAG_LINEAR_M_S * v_m_s


def copter_air_limit_m_s(top_m_s: float, across_m_s: float) -> float | None:
    """How fast (m/s) a copter with level top speed ``top_m_s`` can move through the air along
    its track while it also leans against ``across_m_s`` of wind across it: its lean holds a
    drag with D(along)^2 + D(across)^2 <= D(top)^2, D(v) = v^2 + COPTER_DRAG_LINEAR_M_S v per
    axis.  None when the crosswind alone needs more than its lean."""
    room = _copter_drag(top_m_s) ** 2 - _copter_drag(abs(across_m_s)) ** 2
    if room <= 0:
        return None
    c = COPTER_DRAG_LINEAR_M_S
    return (-c + math.sqrt(c * c + 4.0 * math.sqrt(room))) / 2.0


def ardupilot_flight(vehicle: str, params, step_s: float = 0.1) -> FlightParams:
    """Flight limits of an ArduPilot ``vehicle`` ("copter" / "plane") from its parameters
    (``params[name]`` in ArduPilot's units, see :mod:`sitl_mock.params`)."""
    if vehicle == "copter":
        top = copter_top_speed_m_s(params["ANGLE_MAX"] / 100.0)
        return FlightParams(
            cruise_speed_m_s=min(params["WPNAV_SPEED"] / 100.0, top), max_bank_deg=80.0,
            climb_rate_m_s=params["WPNAV_SPEED_UP"] / 100.0,
            sink_rate_m_s=params["WPNAV_SPEED_DN"] / 100.0,
            acceptance_radius_m=max(params["WPNAV_RADIUS"] / 100.0, 0.05), loiter_radius_m=10.0,
            step_s=step_s, kind="copter", max_speed_m_s=top,
            land_speed_m_s=params["LAND_SPEED"] / 100.0,
            accel_m_s2=COPTER_ACCEL_SHARE * params["WPNAV_ACCEL"] / 100.0,
            brake_m_s2=params["WPNAV_ACCEL"] / 100.0,
            corner_speed_m_s=COPTER_CORNER_M_S)
    lo, hi = params["AIRSPEED_MIN"], params["AIRSPEED_MAX"]
    cruise = min(max(params["AIRSPEED_CRUISE"], lo), hi)
    l1 = params["NAVL1_PERIOD"] * params["NAVL1_DAMPING"]
    return FlightParams(
        cruise_speed_m_s=cruise, max_bank_deg=params["ROLL_LIMIT_DEG"],
        climb_rate_m_s=params["TECS_CLMB_MAX"], sink_rate_m_s=params["TECS_SINK_MAX"],
        acceptance_radius_m=max(params["WP_RADIUS"], 1.0),
        loiter_radius_m=max(abs(params["WP_LOITER_RAD"]), 1.0), step_s=step_s, kind="plane",
        min_speed_m_s=lo, max_speed_m_s=hi,
        turn_rate_cap_rad_s=math.pi / l1 if l1 > 0 else math.inf,
        l1_period_s=params["NAVL1_PERIOD"], l1_damping=params["NAVL1_DAMPING"],
        takeoff_climb_m_s=cruise * math.sin(math.radians(params["PTCH_LIM_MAX_DEG"])))

"""What an ArduPilot mock vehicle does differently from PX4, measured on real SITL.

Measured with this repository's ../shared/ardupilot build (ArduCopter / ArduPlane V4.7.0-dev,
speed-up 10, a raw pymavlink client; the contract tests in tests/sitl/ re-check each point):

* HEARTBEAT base_mode is MANUAL_INPUT | STABILIZE | CUSTOM_MODE (81 in Copter STABILIZE and
  Plane MANUAL once booted), with GUIDED in the navigating modes (AUTO, GUIDED, RTL, LOITER,
  CIRCLE, TAKEOFF), plus SAFETY_ARMED (217 armed in AUTO); system_status STANDBY on the ground
  (armed or not), ACTIVE in the air.
* Arming: refused (COMMAND_ACK FAILED and a STATUSTEXT "Arm: ...") until the simulated GPS / EKF
  have a position (about 40 s of simulated time after the first client connects on SITL), and on
  Copter in modes that may not arm (AUTO, RTL, LAND, CIRCLE: "Arm: AUTO mode not armable").
  Plane arms in AUTO and then takes off at once; Copter arms in STABILIZE / GUIDED / LOITER /
  ALT_HOLD and flies the mission after AUTO + MAV_CMD_MISSION_START.
* MISSION_CURRENT.total counts the items without home (n - 1); mission_state NO_MISSION when
  empty, NOT_STARTED when loaded, ACTIVE while flying (also loitering at the end), COMPLETE once
  a Copter hovers after its last waypoint.
* MISSION_ITEM_REACHED: not for NAV_TAKEOFF, but for DO_CHANGE_SPEED and every nav item that
  completes; not for a LOITER_UNLIM (it never completes).
"""
from __future__ import annotations

from ._mav import mavlink2 as m

BASE_MODE = (m.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | m.MAV_MODE_FLAG_STABILIZE_ENABLED
             | m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
GUIDED_MODES = {"AUTO", "GUIDED", "RTL", "LOITER", "CIRCLE", "TAKEOFF"}
#: Copter modes that refuse arming (ArduCopter Mode::allows_arming false by default).
COPTER_NOT_ARMABLE = {"AUTO", "RTL", "LAND", "CIRCLE"}
#: Copter modes that need a position estimate to arm or be entered.
COPTER_NEEDS_POSITION = {"AUTO", "GUIDED", "LOITER", "RTL", "CIRCLE"}


def base_mode(vehicle: str, mode: str, armed: bool) -> int:
    """HEARTBEAT base_mode as ArduPilot sends it."""
    base = BASE_MODE | (m.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    if mode in GUIDED_MODES:
        base |= m.MAV_MODE_FLAG_GUIDED_ENABLED
    return base


def arm_refusal(vehicle: str, mode: str, ready: bool) -> str | None:
    """The STATUSTEXT of a refused arming, or None when it may arm."""
    if vehicle == "copter" and mode in COPTER_NOT_ARMABLE:
        return f"Arm: {mode} mode not armable"
    if not ready:
        return "Arm: Need Position Estimate"
    return None


def mode_refusal(vehicle: str, mode: str, ready: bool) -> bool:
    """True when an armed Copter may not enter ``mode`` yet (no position estimate; disarmed
    it may, as the real one accepts AUTO at boot)."""
    return vehicle == "copter" and mode in COPTER_NEEDS_POSITION and not ready


def mission_total(n_items: int) -> int:
    """MISSION_CURRENT.total for a stored mission of ``n_items`` (home included)."""
    return max(0, n_items - 1)

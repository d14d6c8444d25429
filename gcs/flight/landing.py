"""Vehicles still in the air from an earlier flight, found and brought home before a replay.

A replay starts every vehicle on the ground at its home.  After one, each vehicle is still armed
in the air at its goal (the mission's LOITER_UNLIM; ArduPlane's RTL circle).  Measured on
ArduPilot SITL 4.7 (this build, ArduCopter and ArduPlane): in the air, DO_SET_HOME is ACCEPTED
(home moves), a new mission and GUIDED / arm / AUTO / MISSION_START are all ACCEPTED, but the
vehicle stays at its current item ("Auto mission changed, restarted command"; MISSION_START does
not restart a running mission), so a second replay would "fly" from the goal.  ArduCopter in RTL
flies home, lands and disarms by itself ("SIM Hit ground", "Disarming motors", EXTENDED_SYS_STATE
ON_GROUND); ArduPlane in RTL circles home for ever.

:func:`land_airborne` therefore reads each vehicle's HEARTBEAT: an armed copter is sent RTL and
awaited until it reports disarmed (a bounded wait in its own time); an armed plane (or another
kind) is a :class:`ControlError` that says what to do.  Nothing is uploaded or flown here.
"""
from __future__ import annotations

import math
import time

from ..link.connection import gcs_heartbeat, mavlink2, mavutil, wait_readable
from ..link.routing import open_links
from .vehicle_run import ControlError, home_distance_m, vehicle_kind

MAV = mavutil.mavlink
ARMED = MAV.MAV_MODE_FLAG_SAFETY_ARMED
AUTOPILOT = MAV.MAV_COMP_ID_AUTOPILOT1
RTL_SPEED_M_S = 5.0    # the slowest return speed allowed for (ArduCopter's default is 10 m/s)
LAND_SPEED_M_S = 0.5   # and descent (its LAND_SPEED below 10 m; 1.5 m/s above)
SLACK_S = 120.0        # vehicle seconds on top (RTL_LOIT_TIME, the touch-down, the disarm delay)


def _state(msg, st: dict) -> None:
    """Keep the last HEARTBEAT (autopilot) and GLOBAL_POSITION_INT of one vehicle in ``st``."""
    t = msg.get_type()
    if t == "HEARTBEAT" and msg.get_srcComponent() == AUTOPILOT and msg.type != MAV.MAV_TYPE_GCS:
        st["hb"] = msg
    elif t == "GLOBAL_POSITION_INT":
        st["pos"] = msg
    elif t == "HOME_POSITION":
        st["home"] = msg


def _where(st: dict) -> str:
    """'mode AUTO, 416 m above home' from the last messages of one vehicle."""
    hb, pos = st["hb"], st.get("pos")
    modes = {v: k for k, v in (mavutil.mode_mapping_byname(hb.type) or {}).items()}
    text = f"mode {modes.get(hb.custom_mode, hb.custom_mode)}"
    return text + (f", {pos.relative_alt / 1000.0:.0f} m above home" if pos is not None else "")


def _bound_s(st: dict) -> float:
    """Vehicle seconds an RTL may take: height / LAND_SPEED + distance home / RTL_SPEED + slack
    (50 km and 1 km where position or home were not heard)."""
    pos, home = st.get("pos"), st.get("home")
    up = max(pos.relative_alt / 1000.0, 0.0) if pos is not None else 1000.0
    away = 50_000.0
    if pos is not None and home is not None:
        away = home_distance_m((pos.lat / 1e7, pos.lon / 1e7, 0.0), (home.latitude / 1e7, home.longitude / 1e7, 0.0))[0]
    return up / LAND_SPEED_M_S + away / RTL_SPEED_M_S + SLACK_S


def _listen(links: dict, state: dict, seconds: float, until=None) -> None:
    """Read every link for ``seconds`` wall (our HEARTBEAT each 0.5 s), or until ``until()``."""
    end, next_hb = time.monotonic() + seconds, 0.0
    unique = list({id(lk): lk for lk in links.values()}.values())
    while time.monotonic() < end and not (until and until()):
        if time.monotonic() >= next_hb:
            for lk in unique:
                lk.send(gcs_heartbeat())
            next_hb = time.monotonic() + 0.5
        for lk in unique:
            for msg in lk.poll():
                s = msg.get_srcSystem()
                if s in state:
                    _state(msg, state[s])
        wait_readable(unique, 0.05)


def land_airborne(connection, sysids, *, speedup: float = 1.0, signing_key=None,
                  timeout_s: float = 5.0) -> list[str]:
    """Bring armed copters home before a replay; returns one note per vehicle brought down.

    ``connection``: a URL or one per vehicle (as :func:`gcs.flight.control.fly_missions`);
    ``speedup``: the expected vehicle s per wall s (the wall bound of the wait is the RTL bound in
    vehicle time divided by it, plus 30 s).  Raises :class:`ControlError` for an armed plane or
    other vehicle, and for a copter not disarmed in time.  A vehicle not heard within
    ``timeout_s`` is left to the replay (which names it)."""
    sysids = list(sysids)
    state = {s: {} for s in sysids}
    notes = []
    with open_links(connection, sysids, signing_key=signing_key) as links:
        _listen(links, state, timeout_s, until=lambda: all("hb" in st for st in state.values()))
        armed = [s for s in sysids if "hb" in state[s] and state[s]["hb"].base_mode & ARMED]
        for s in armed:  # where it is: position (2 Hz) and home
            links[s].send(mavlink2.MAVLink_command_long_message(
                s, AUTOPILOT, MAV.MAV_CMD_SET_MESSAGE_INTERVAL, 0, MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 5e5, 0, 0, 0, 0, 0))
            links[s].send(mavlink2.MAVLink_command_long_message(
                s, AUTOPILOT, MAV.MAV_CMD_REQUEST_MESSAGE, 0, MAV.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0))
        if armed:
            _listen(links, state, 3.0, until=lambda: all("pos" in state[s] and "home" in state[s] for s in armed))
        for s in armed:
            kind = vehicle_kind(state[s]["hb"])
            if kind != "copter":
                raise ControlError(
                    f"vehicle {s} ({kind}) is still armed in the air ({_where(state[s])}), likely from an earlier "
                    "flight; a replay starts on the ground at home and a plane does not land by itself: restart its "
                    "SITL or sitl-mock (or land it), then run the replay again", s)
        if armed:
            notes = _land(links, state, armed, speedup)
    return notes


def _vehicle_s(st: dict) -> float | None:
    return st["pos"].time_boot_ms / 1000.0 if "pos" in st else None


def _land(links, state, armed: list[int], speedup: float) -> list[str]:
    """RTL for every armed copter at once, then wait until each disarms; one note each."""
    where, t0, bound = {}, {}, {}
    for s in armed:
        st = state[s]
        where[s], t0[s], bound[s] = _where(st), _vehicle_s(st), _bound_s(st)
        mode = (mavutil.mode_mapping_byname(st["hb"].type) or {}).get("RTL")
        links[s].send(mavlink2.MAVLink_command_long_message(
            s, AUTOPILOT, MAV.MAV_CMD_DO_SET_MODE, 0, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode, 0, 0, 0, 0, 0))

    def down(s):  # disarmed, or out of its own time
        now = _vehicle_s(state[s])
        return not state[s]["hb"].base_mode & ARMED or (t0[s] is not None and now - t0[s] > bound[s])

    wall = max(bound.values()) / max(speedup, 1e-3) + 30.0
    _listen(links, state, wall, until=lambda: all(down(s) for s in armed))
    notes = []
    for s in armed:
        took = _vehicle_s(state[s]) - t0[s] if t0[s] is not None else math.nan
        if state[s]["hb"].base_mode & ARMED:
            raise ControlError(f"vehicle {s} was still armed in the air ({where[s]}); sent RTL, but it had not "
                               f"landed and disarmed after {took:.0f} s of its time ({wall:.0f} s wall)", s)
        notes.append(f"vehicle {s} was still armed in the air ({where[s]}), likely from an earlier flight: sent "
                     f"RTL; it landed at home and disarmed after {took:.0f} s of its time")
    return notes

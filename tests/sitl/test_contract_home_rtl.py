"""Contract: home moved in the air and a copter's RTL, sitl_mock against real ArduPilot SITL.

What a second replay on a running fleet relies on (gcs/flight/landing.py): in the air,
DO_SET_HOME is accepted and moves HOME_POSITION; ArduCopter in RTL flies home, lands and disarms
by itself.  Measured first on ArduPilot SITL 4.7 (docs/replay.md), then held here for both.
Every wait is bounded; nothing sleeps for a fixed time.
"""
from __future__ import annotations

import time

import pymap3d
import pytest

from tests.support.contract_client import CMAC, M, ContractClient, fresh, item  # noqa: F401

R = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
MOCK = {"boot_no_space_s": 0.0, "max_wall_rate_hz": 400.0}


def _ll(n_m: float, e_m: float) -> tuple[float, float]:
    lat, lon, _ = pymap3d.enu2geodetic(e_m, n_m, 0.0, *CMAC)
    return float(lat), float(lon)


EKF_NEEDED = M.EKF_ATTITUDE | M.EKF_VELOCITY_HORIZ | M.EKF_POS_HORIZ_ABS | M.EKF_POS_VERT_ABS
PREARM = M.MAV_SYS_STATUS_PREARM_CHECK
STREAMS = ("GPS_RAW_INT", "EKF_STATUS_REPORT", "SYS_STATUS")
LAUNCH_S = 120.0  # s of the vehicle's own time from arming to 20 m (a plane: ~6 s; copter ~10 s)
WALL_S = 600.0    # wall bound of each wait (a starved SITL runs far below its speed-up)


def _last(c: ContractClient, t: str):
    return next((m for m in reversed(c.seen) if m.get_type() == t), None)


def _not_ready(c: ContractClient, streams=STREAMS) -> str | None:
    """Why the vehicle should not be armed yet (None: it may): a home, a 3D fix, the EKF's
    absolute position, the pre-arm bit (of the ``streams`` it sends), as
    gcs/flight/vehicle_run.py waits for in a replay.
    Armed before its EKF uses GPS, ArduPlane can roll off while its home and origin are set."""
    hb = _last(c, "HOME_POSITION")
    g, e, ss = _last(c, "GPS_RAW_INT"), _last(c, "EKF_STATUS_REPORT"), _last(c, "SYS_STATUS")
    if hb is None:
        return "no HOME_POSITION"
    if "GPS_RAW_INT" in streams and (g is None or g.fix_type < M.GPS_FIX_TYPE_3D_FIX):
        return f"no 3D fix ({g.fix_type if g else 'no GPS_RAW_INT'})"
    if "EKF_STATUS_REPORT" in streams and (e is None or e.flags & EKF_NEEDED != EKF_NEEDED
                                           or e.flags & M.EKF_CONST_POS_MODE):
        return f"EKF flags 0x{e.flags if e else 0:x}"
    if "SYS_STATUS" in streams and (ss is None or ss.onboard_control_sensors_present & PREARM and not ss.onboard_control_sensors_health & PREARM):
        return "pre-arm failing"
    return None


def _story(c: ContractClient, streams=STREAMS) -> str:
    """The vehicle's last state and messages, for a failure's message."""
    hb = next((m for m in reversed(c.seen) if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1), None)
    p, mc = _last(c, "GLOBAL_POSITION_INT"), _last(c, "MISSION_CURRENT")
    return (f"mode {hb.custom_mode if hb else None} armed {bool(hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED) if hb else None}, "
            f"boot {p.time_boot_ms / 1000 if p else None} s, {p.relative_alt / 1000 if p else None} m, "
            f"item {mc.seq if mc else None}, why not ready: {_not_ready(c, streams)}, texts {c.texts()[-12:]}")


def _wait_armable(c: ContractClient) -> None:
    """Home, fix, EKF and pre-arm (asked each 2 s wall), bounded by WALL_S; a message the
    vehicle will not stream (the mock: GPS, EKF, SYS_STATUS) is not waited for."""
    streams = {n for n in STREAMS if c.stream(getattr(M, f"MAVLINK_MSG_ID_{n}"), 2).result == M.MAV_RESULT_ACCEPTED}
    end = time.monotonic() + WALL_S
    while _not_ready(c, streams) is not None and time.monotonic() < end:
        c.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
        c.recv(["HOME_POSITION"], 2.0)
    assert _not_ready(c, streams) is None, f"never ready to arm: {_story(c, streams)}"


def _start(c: ContractClient, kind: str):
    if kind == "copter":
        assert c.set_mode(4).result == M.MAV_RESULT_ACCEPTED  # GUIDED, arm, AUTO, start
        assert c.arm_when_ready().result == M.MAV_RESULT_ACCEPTED
        assert c.set_mode(3).result == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_MISSION_START, 0, 0).result == M.MAV_RESULT_ACCEPTED
    else:
        assert c.set_mode(10).result == M.MAV_RESULT_ACCEPTED  # AUTO, arm: it launches
        assert c.arm_when_ready().result == M.MAV_RESULT_ACCEPTED
    return _last(c, "GLOBAL_POSITION_INT")


def _airborne(c: ContractClient, kind: str):
    """Upload take-off to 30 m, a waypoint 300 m north, loiter there; wait until it may arm;
    start; the first position 20 m above home, or None if not within LAUNCH_S of its own time
    after the start (or WALL_S wall); started once more if it is seen disarmed before."""
    c.wait_ready()
    lat, lon = _ll(300.0, 0.0)
    items = [item(0, M.MAV_CMD_NAV_WAYPOINT, M.MAV_FRAME_GLOBAL_INT, lat=CMAC[0], lon=CMAC[1], alt=CMAC[2]),
             item(1, M.MAV_CMD_NAV_TAKEOFF, R, p=(15.0 if kind == "plane" else 0.0, 0, 0, 0), alt=30.0),
             item(2, M.MAV_CMD_NAV_WAYPOINT, R, lat=lat, lon=lon, alt=30.0),
             item(3, M.MAV_CMD_NAV_LOITER_UNLIM, R, lat=lat, lon=lon, alt=30.0)]
    ack, _ = c.upload(items)
    assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
    assert c.stream(M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 4).result == M.MAV_RESULT_ACCEPTED
    c.stream(M.MAVLINK_MSG_ID_MISSION_CURRENT, 2)
    _wait_armable(c)
    p0, starts = _start(c, kind), 1
    end = time.monotonic() + WALL_S
    while time.monotonic() < end:
        m = c.recv(["GLOBAL_POSITION_INT", "HEARTBEAT"], 5.0)
        if m is None:
            continue
        if m.get_type() == "HEARTBEAT":
            if m.get_srcComponent() == 1 and not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and starts < 3:
                p0, starts = _start(c, kind), starts + 1  # disarmed on the ground: once more
            continue
        if m.relative_alt > 20_000:
            return m
        p0 = p0 or m
        if m.time_boot_ms - p0.time_boot_ms > LAUNCH_S * 1000:
            return None
    return None


def _home(c: ContractClient):
    assert c.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION).result == M.MAV_RESULT_ACCEPTED
    return c.recv("HOME_POSITION", 5.0)


# sitl-plane was opt-in after one 'never airborne' in a full CI run (its cause not captured); since
# _airborne waits for home, fix and EKF and a failure prints the vehicle's story: 95 of 96 passed
# under load (50 of 50 on 2026-12-15 at load 2-5), so it runs by default again
@pytest.mark.parametrize("name", ["mock-copter", "sitl-copter", "mock-plane", "sitl-plane"])
def test_set_home_in_the_air_is_accepted_and_moves_home(fresh, name):
    b = fresh(name, **(MOCK if name.startswith("mock") else {}))
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        assert _airborne(c, name.split("-")[1]) is not None, f"never airborne: {_story(c)}"
        lat, lon = _ll(50.0, 50.0)
        ack = c.command(M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, lat, lon, CMAC[2] + 2.0)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        h = _home(c)
        assert h is not None and abs(h.latitude - round(lat * 1e7)) <= 20 and abs(h.longitude - round(lon * 1e7)) <= 20


@pytest.mark.parametrize("source", ["mock", "sitl"])
def test_copter_rtl_lands_at_home_and_disarms(fresh, source):
    b = fresh(f"{source}-copter", **(MOCK if source == "mock" else {}))
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        assert _airborne(c, "copter") is not None, f"never airborne: {_story(c)}"
        far = c.recv("GLOBAL_POSITION_INT", 120.0, lambda p: p.lat > round(_ll(250.0, 0.0)[0] * 1e7))
        assert far is not None, "never near its loiter point"
        assert c.set_mode(6).result == M.MAV_RESULT_ACCEPTED  # RTL
        end = time.monotonic() + 120.0
        hb = None
        while time.monotonic() < end:
            hb = c.recv("HEARTBEAT", 5.0, lambda h: h.get_srcComponent() == 1)
            if hb is not None and not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED:
                break
        assert hb is not None and not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED, "still armed after RTL"
        p = c.recv("GLOBAL_POSITION_INT", 10.0)
        n, e, _ = (lambda x: (x[1], x[0], x[2]))(pymap3d.geodetic2enu(p.lat * 1e-7, p.lon * 1e-7, CMAC[2], *CMAC))
        assert abs(n) < 5.0 and abs(e) < 5.0 and p.relative_alt < 1000  # on the ground at home

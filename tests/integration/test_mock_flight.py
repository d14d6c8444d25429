"""Mock vehicles fly their missions over UDP: commands, telemetry, simulated time."""
import math
import time

import pymap3d
import pytest

from sitl_mock import FlightParams, Item, MockFleet
from sitl_mock._mav import mavlink2 as m
from sitl_mock.personality import AP_MODES
from sitl_mock.testing import GroundSide

HOME = (47.397742, 8.545594, 488.0)
SPEED = 20.0


def wp(seq, e, n, alt, cmd=m.MAV_CMD_NAV_WAYPOINT, p1=0.0, p2=0.0, p3=0.0):
    lat, lon, _ = pymap3d.enu2geodetic(e, n, 0.0, *HOME)
    return Item(seq, 6, cmd, 0, 1, p1, p2, p3, 0.0, round(lat * 1e7), round(lon * 1e7), alt)


def short_mission():
    """Take-off to 30 m, speed 20 m/s, a 400 m square-ish path, land at home."""
    return [wp(0, 0, 0, 0),  # ArduPilot: home; PX4: a waypoint at the start
            wp(1, 0, 0, 30, cmd=m.MAV_CMD_NAV_TAKEOFF),
            Item(2, 2, m.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1.0, SPEED, -1.0, 0, 0, 0, 0.0),
            wp(3, 0, 400, 60, p2=15.0),
            wp(4, 400, 400, 60, p2=15.0),
            wp(5, 400, 0, 40, p2=15.0),
            wp(6, 0, 0, 0, cmd=m.MAV_CMD_NAV_LAND)]


def local(lat_e7, lon_e7):
    e, n, _ = pymap3d.geodetic2enu(lat_e7 * 1e-7, lon_e7 * 1e-7, HOME[2], *HOME)
    return e, n


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_short_mission_flown_with_speedup(personality):
    params = FlightParams(cruise_speed_m_s=15.0, max_bank_deg=35.0, climb_rate_m_s=5.0)
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality=personality, speedup=80.0, homes={1: HOME},
                   flight=params) as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        items = short_mission()
        assert gs.upload(1, items)[0].type == m.MAV_MISSION_ACCEPTED
        # ArduPilot streams nothing until asked; ask for 4 Hz position (simulated time)
        ack = gs.command(1, m.MAV_CMD_SET_MESSAGE_INTERVAL,
                         m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 250000)
        assert ack.result == m.MAV_RESULT_ACCEPTED
        assert gs.command(1, m.MAV_CMD_MISSION_START, 0, 0).result == m.MAV_RESULT_DENIED
        assert gs.command(1, m.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == m.MAV_RESULT_ACCEPTED
        assert gs.command(1, m.MAV_CMD_MISSION_START, 0, 0).result == m.MAV_RESULT_ACCEPTED
        t0 = time.monotonic()
        positions, reached, currents, heartbeats = [], [], [], []
        landed = False
        while not landed and time.monotonic() - t0 < 20:
            msg = gs.recv(["GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED", "MISSION_CURRENT",
                           "HEARTBEAT", "STATUSTEXT"], timeout=5.0, src=1)
            assert msg is not None
            t = msg.get_type()
            if t == "GLOBAL_POSITION_INT":
                positions.append(msg)
            elif t == "MISSION_ITEM_REACHED":
                reached.append(msg.seq)
            elif t == "MISSION_CURRENT":
                currents.append(msg.seq)
            elif t == "HEARTBEAT":
                heartbeats.append(msg)
            elif "Landed" in msg.text:
                landed = True
        assert landed
        # ArduPilot (as measured on SITL): no MISSION_ITEM_REACHED for the take-off (1), one
        # for the DO_CHANGE_SPEED (2); PX4: every nav item, DO items not
        nav = list(range(2, 7)) if personality == "ardupilot" else [0, 1, 3, 4, 5, 6]
        assert reached == nav
        assert currents == sorted(currents) and currents[-1] == 6
        armed = [bool(h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED) for h in heartbeats]
        assert armed[0] and any(armed)
        hb = gs.recv("HEARTBEAT", timeout=5.0, src=1)
        assert not hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED  # disarmed after landing
        # simulated time: time_boot_ms rises with the speed-up and matches the positions
        tb = [p.time_boot_ms for p in positions]
        assert all(b > a for a, b in zip(tb, tb[1:]))
        sim_elapsed = (tb[-1] - tb[0]) / 1000.0
        # really sped up (80x nominal): HEARTBEATs come at 1 Hz of the mock's wall clock, so
        # fewer than sim_elapsed / 20 of them means more than 20 simulated s per wall second
        assert sim_elapsed > 20 * (len(heartbeats) + 1), (sim_elapsed, len(heartbeats))
        for a, b in zip(positions, positions[1:]):
            ea, na = local(a.lat, a.lon)
            eb, nb = local(b.lat, b.lon)
            dt = (b.time_boot_ms - a.time_boot_ms) / 1000.0
            assert math.hypot(eb - ea, nb - na) <= SPEED * dt * 1.02 + 0.5
            assert abs(b.alt - a.alt) / 1000.0 <= params.climb_rate_m_s * dt * 1.02 + 0.01
        # the flown track passes each waypoint within its acceptance radius
        track = fleet.track(1)
        for it in items[3:6]:
            e0, n0 = local(it.x, it.y)
            closest = min(math.hypot(*(a - b for a, b in zip(local(round(s.lat * 1e7),
                                                                    round(s.lon * 1e7)),
                                                              (e0, n0))))
                          for s in track)
            assert closest <= 15.0 + 0.5
        assert max(s.speed_m_s for s in track) == pytest.approx(SPEED)
        assert max(s.rel_alt_m for s in track) == pytest.approx(60.0, abs=0.5)
        assert track[-1].rel_alt_m == pytest.approx(0.0, abs=0.05)
        ts = [s.time_s for s in track]
        assert all(b > a for a, b in zip(ts, ts[1:])) and ts[-1] <= fleet.sim_time_s(1)


def test_ardupilot_streams_telemetry_only_when_asked():
    # ArduCopter waits for a request; ArduPlane streams at 1 Hz from boot (its MAVn_* defaults)
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="ardupilot",
                   vehicle="copter") as fleet, \
            GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        assert gs.recv("GLOBAL_POSITION_INT", timeout=1.0, src=1) is None
        gs.send(m.MAVLink_request_data_stream_message(1, 1, m.MAV_DATA_STREAM_ALL, 4, 1))
        pos = gs.recv("GLOBAL_POSITION_INT", timeout=5.0, src=1)
        assert pos is not None and pos.relative_alt == 0
        assert abs(pos.lat - round(fleet.state(1)["home"][0] * 1e7)) <= 1


def test_px4_streams_telemetry_by_default():
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4") as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        assert gs.recv("GLOBAL_POSITION_INT", timeout=5.0, src=1) is not None
        assert gs.recv("MISSION_CURRENT", timeout=5.0, src=1) is not None


def test_mode_changes_arming_rules_and_loiter_end():
    params = FlightParams(cruise_speed_m_s=15.0, loiter_radius_m=80.0)
    with MockFleet(boot_no_space_s=0, sysids=(3,), personality="ardupilot", speedup=80.0, homes={3: HOME},
                   flight=params) as fleet, GroundSide(fleet.ports[3]) as gs:
        gs.hello()
        items = [wp(0, 0, 0, 0), wp(1, 0, 0, 40, cmd=m.MAV_CMD_NAV_TAKEOFF),
                 wp(2, 0, 300, 40, cmd=m.MAV_CMD_NAV_LOITER_UNLIM, p3=100.0)]
        assert gs.upload(3, items)[0].type == m.MAV_MISSION_ACCEPTED
        assert gs.command(3, m.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
        ack = gs.command(3, m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                         AP_MODES["AUTO"])
        assert ack.result == m.MAV_RESULT_ACCEPTED
        hb = gs.recv("HEARTBEAT", timeout=5.0, src=3, cond=lambda h: h.custom_mode == 10)
        assert hb is not None and hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
        assert gs.seen("MISSION_ITEM_REACHED", timeout=5, src=3,
                       cond=lambda r: r.seq == 2) is not None
        # disarming in the air is refused unless forced
        assert gs.command(3, m.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == m.MAV_RESULT_DENIED
        e0, n0 = local(items[2].x, items[2].y)
        t_end = fleet.sim_time_s(3) + 60.0
        deadline = time.monotonic() + 10
        while fleet.sim_time_s(3) < t_end and time.monotonic() < deadline:
            gs.recv("HEARTBEAT", timeout=0.2)
        loiter = [s for s in fleet.track(3) if s.time_s > t_end - 50.0]
        radii = [math.hypot(*(a - b for a, b in zip(
            local(round(s.lat * 1e7), round(s.lon * 1e7)), (e0, n0)))) for s in loiter]
        assert loiter and 85 < min(radii) and max(radii) < 115
        ack = gs.command(3, m.MAV_CMD_DO_SET_MODE, 1, AP_MODES["RTL"])
        assert ack.result == m.MAV_RESULT_ACCEPTED and fleet.state(3)["mode"] == "RTL"
        assert gs.command(3, m.MAV_CMD_DO_SET_MODE, 1, 99).result == m.MAV_RESULT_DENIED
        ack = gs.command(3, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)
        assert ack.result == m.MAV_RESULT_ACCEPTED and not fleet.state(3)["armed"]


def test_px4_mode_numbers_and_unknown_command():
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4") as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        ack = gs.command(1, m.MAV_CMD_DO_SET_MODE, 1, 4, 3)  # AUTO.LOITER
        assert ack.result == m.MAV_RESULT_ACCEPTED and fleet.state(1)["mode"] == "LOITER"
        hb = gs.recv("HEARTBEAT", timeout=5.0, src=1, cond=lambda h: h.custom_mode == (4 << 16 | 3 << 24))
        assert hb is not None
        assert gs.command(1, 31337).result == m.MAV_RESULT_UNSUPPORTED

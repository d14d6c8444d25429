"""The ArduPilot behaviours of the mock that the contract tests (tests/sitl/) check against real
SITL, here on an injected clock without sockets: boot window in simulated time, parameters,
storage, flight limits from parameters, arming, signing timestamps."""
import math
import time

import pytest

from sitl_mock import ARDUPILOT, Item, MockVehicle
from sitl_mock._mav import MAVLink, mavlink2 as m, signing_timestamp_now
from sitl_mock.flight import Flight
from sitl_mock.limits import ardupilot_flight, copter_top_speed_m_s
from sitl_mock.storage import ardupilot_stored
from sitl_mock.params import ParamServer
from sitl_mock.personality import with_vehicle

HOME = (-35.3632621, 149.1652374, 584.0)
COPTER, PLANE = with_vehicle(ARDUPILOT, "copter"), with_vehicle(ARDUPILOT, "plane")


class Link:
    def __init__(self, key=None):
        self.out = []
        self.parser = MAVLink(None)
        self.enc = MAVLink(None, srcSystem=255, srcComponent=190)
        if key:
            self.enc.signing.secret_key = key
            self.enc.signing.sign_outgoing = True
            self.enc.signing.timestamp = signing_timestamp_now(time.time())

    def emit(self, data):
        self.out.extend(self.parser.parse_buffer(data) or [])

    def pack(self, msg):
        return msg.pack(self.enc)

    def take(self, kind=None):
        got = [x for x in self.out if kind is None or x.get_type() == kind]
        self.out[:] = [x for x in self.out if x not in got]
        return got


def make(pers=COPTER, speedup=10.0, **kw):
    link = Link()
    v = MockVehicle(1, pers, 100, HOME, speedup, None, None, link.emit, 0.0, **kw)
    return v, link


def hello(v, link, now):
    v.receive(link.pack(m.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)), now)


def test_boot_window_opens_at_first_contact_in_simulated_seconds():
    v, link = make(speedup=10.0)
    v.tick(5.0)  # long before any client: no window yet (SITL waits for its client)
    hello(v, link, 5.0)
    v.receive(link.pack(m.MAVLink_mission_count_message(1, 1, 2, 0)), 5.05)
    (ack,) = link.take("MISSION_ACK")
    assert ack.type == m.MAV_MISSION_NO_SPACE
    assert "Only 0 items are supported" in [t.text for t in link.take("STATUSTEXT")]
    v.receive(link.pack(m.MAVLink_mission_count_message(1, 1, 2, 0)), 5.0 + 1.7 / 10)
    assert link.take("MISSION_ACK") == [] and link.take("MISSION_REQUEST") == []  # silence
    v.receive(link.pack(m.MAVLink_mission_count_message(1, 1, 2, 0)), 5.0 + 2.2 / 10)
    assert [r.seq for r in link.take("MISSION_REQUEST")] == [0]


def test_params_read_by_name_index_list_and_set():
    out = []
    ps = ParamServer("copter", 3, out.append, {"ANGLE_MAX": 4500})
    ps.handle(m.MAVLink_param_request_read_message(3, 1, b"ANGLE_MAX", -1))
    ps.handle(m.MAVLink_param_request_read_message(3, 1, b"", 0))
    ps.handle(m.MAVLink_param_request_read_message(3, 1, b"NOPE", -1))
    ps.handle(m.MAVLink_param_request_read_message(3, 1, b"", 9999))
    a, b = out
    assert (a.param_id, a.param_value, a.param_type, a.param_index) == \
        ("ANGLE_MAX", 4500.0, m.MAV_PARAM_TYPE_INT16, 65535)
    assert (b.param_id, b.param_index, b.param_count) == ("FORMAT_VERSION", 0, len(ps.names))
    out.clear()
    ps.handle(m.MAVLink_param_request_list_message(3, 1))
    assert [p.param_index for p in out] == list(range(len(ps.names)))
    assert {p.param_id: p.param_value for p in out}["MAV_SYSID"] == 3.0
    out.clear()
    ps.handle(m.MAVLink_param_set_message(3, 1, b"ANGLE_MAX", 6000.9, m.MAV_PARAM_TYPE_INT16))
    assert out[0].param_value == 6000.0 and ps["ANGLE_MAX"] == 6000.0
    with pytest.raises(ValueError, match="unknown plane parameter 'WPNAV_SPEED'"):
        ParamServer("plane", 1, out.append, {"WPNAV_SPEED": 1})


def test_stored_form_per_vehicle():
    wp = Item(3, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 2.7, 87.77,
              300.0, 45.0, 1, 2, 10.019)
    c, p = ardupilot_stored(wp, "copter"), ardupilot_stored(wp, "plane")
    assert (c.frame, c.param1, c.param2, c.param3, c.param4) == \
        (m.MAV_FRAME_GLOBAL_RELATIVE_ALT, 2.0, 0.0, 0.0, 0.0)
    assert (p.param1, p.param2, p.param3, p.param4) == (0.0, 87.0, 255.0, 0.0)
    assert c.z == pytest.approx(10.01, abs=1e-5) and (c.x, c.y) == (1, 2)
    sp = Item(4, m.MAV_FRAME_MISSION, m.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1.0, 12.5, -1.0, 7.0, 5, 6, 9.0)
    s = ardupilot_stored(sp, "copter")
    assert (s.frame, s.param4, s.x, s.y, s.z) == (m.MAV_FRAME_GLOBAL, 0.0, 0, 0, 0.0)


def test_copter_limits_follow_parameters():
    assert copter_top_speed_m_s(30) == pytest.approx(10.3)
    assert copter_top_speed_m_s(45) == pytest.approx(15.2)
    assert copter_top_speed_m_s(60) == pytest.approx(18.6)
    assert 10.3 < copter_top_speed_m_s(37.5) < 15.2
    out = []
    ps = ParamServer("copter", 1, out.append, {"WPNAV_SPEED": 500, "WPNAV_SPEED_UP": 100})
    fp = ardupilot_flight("copter", ps)
    assert (fp.cruise_speed_m_s, fp.climb_rate_m_s, fp.max_speed_m_s) == (5.0, 1.0, 10.3)
    f = Flight(fp, HOME)
    f.change_speed(m.SPEED_TYPE_GROUNDSPEED, 25.0)
    assert f.cruise_m_s() == pytest.approx(10.3)  # capped by ANGLE_MAX, not by the request


def test_plane_speed_rules():
    out = []
    fp = ardupilot_flight("plane", ParamServer("plane", 1, out.append))
    assert (fp.min_speed_m_s, fp.max_speed_m_s, fp.cruise_speed_m_s) == (10.0, 30.0, 22.0)
    assert fp.turn_radius_m(22.0) == pytest.approx(22.0 / (math.pi / (15 * 0.75)))
    f = Flight(fp, HOME)

    def ask(kind, v):
        f.change_speed(kind, v)
        return f.cruise_m_s()

    assert ask(m.SPEED_TYPE_AIRSPEED, 40.0) == 22.0  # out of range: ignored
    assert ask(m.SPEED_TYPE_AIRSPEED, 15.0) == 15.0
    assert ask(m.SPEED_TYPE_GROUNDSPEED, 28.0) == 28.0
    assert ask(m.SPEED_TYPE_GROUNDSPEED, 45.0) == 30.0


def test_copter_arming_rules_and_ready_time():
    v, link = make(speedup=10.0, ready_s=40.0)
    hello(v, link, 0.0)
    arm = link.pack(m.MAVLink_command_long_message(1, 1, m.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                                   1, 0, 0, 0, 0, 0, 0))
    v.receive(arm, 0.1)
    assert link.take("COMMAND_ACK")[-1].result == m.MAV_RESULT_FAILED
    assert "Arm: Need Position Estimate" in [t.text for t in link.take("STATUSTEXT")]
    for i in range(1, 45):
        v.tick(i * 0.1)  # 44 simulated seconds
    v.autopilot.set_mode("AUTO")
    v.receive(arm, 4.5)
    assert link.take("COMMAND_ACK")[-1].result == m.MAV_RESULT_FAILED
    assert "Arm: AUTO mode not armable" in [t.text for t in link.take("STATUSTEXT")]
    v.autopilot.set_mode("GUIDED")
    v.receive(arm, 4.6)
    assert link.take("COMMAND_ACK")[-1].result == m.MAV_RESULT_ACCEPTED


def test_signing_timestamp_follows_the_clock(monkeypatch):
    key = bytes(range(32))
    link = Link()
    v = MockVehicle(1, PLANE, 100, HOME, 1.0, key, None, link.emit, 0.0)
    later = time.time() + 600.0  # ten minutes after the vehicle started
    monkeypatch.setattr("sitl_mock.vehicle_link.time.time", lambda: later)
    v.send(v.telemetry.heartbeat())
    (hb,) = link.take("HEARTBEAT")
    ts = int.from_bytes(hb.get_msgbuf()[-12:-6], "little")
    # a ground station started now accepts it: not more than a minute behind its clock
    assert ts >= signing_timestamp_now(later) - 100

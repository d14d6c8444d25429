"""MockVehicle without sockets: an injected clock, bytes in, bytes out."""
import pytest

from sitl_mock import ARDUPILOT, PX4, FlightParams, MockVehicle
from sitl_mock._mav import MAVLink, mavlink2 as m
from sitl_mock.personality import with_vehicle

HOME = (47.397742, 8.545594, 488.0)


class Link:
    """Ground side of an in-memory link: encodes as sysid 255/190, decodes what the vehicle sent."""

    def __init__(self):
        self.out = []
        self.parser = MAVLink(None)
        self.enc = MAVLink(None, srcSystem=255, srcComponent=190)

    def emit(self, data):
        self.out.extend(self.parser.parse_buffer(data) or [])

    def pack(self, msg):
        return msg.pack(self.enc)

    def take(self, kind=None):
        got = [x for x in self.out if kind is None or x.get_type() == kind]
        self.out[:] = [x for x in self.out if x not in got]
        return got


def cmd(command, *params):
    """COMMAND_LONG to vehicle 7 with params 1..7 (missing ones 0)."""
    return m.MAVLink_command_long_message(7, 1, command, 0, *(list(params) + [0] * (7 - len(params))))


def make(pers=PX4, speedup=1.0, **kw):
    link = Link()
    v = MockVehicle(7, pers, 100, HOME, speedup, None, FlightParams(), link.emit, 0.0, **kw)
    return v, link


def test_heartbeat_once_per_wall_second_on_a_fake_clock():
    v, link = make()
    t = 0.0
    while t < 3.05:
        v.tick(t)
        t += 0.01
    hbs = link.take("HEARTBEAT")
    assert len(hbs) == 4  # t = 0, 1, 2, 3
    assert all(h.get_srcSystem() == 7 and h.get_srcComponent() == 1 for h in hbs)


def test_ignores_other_targets_and_components():
    v, link = make()
    v.receive(link.pack(m.MAVLink_mission_request_list_message(8, 1, 0)), 0.0)
    v.receive(link.pack(m.MAVLink_mission_request_list_message(7, 42, 0)), 0.0)
    assert link.take() == [] and v.link.ignored_other_target == 2
    v.receive(link.pack(m.MAVLink_mission_request_list_message(7, 0, 0)), 0.0)
    (cnt,) = link.take()
    assert cnt.get_type() == "MISSION_COUNT" and cnt.target_system == 255


def test_garbage_is_ignored():
    v, link = make()
    v.receive(b"\x00\xffnot mavlink at all\xfd\x01", 0.0)
    v.receive(link.pack(cmd(m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION)), 0.0)
    assert [x.get_type() for x in link.take()] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]


def test_time_boot_ms_follows_speedup():
    v, link = make(pers=PX4, speedup=10.0, max_wall_rate_hz=1000.0)
    for i in range(101):
        v.tick(i * 0.01)  # one wall second
    pos = link.take("GLOBAL_POSITION_INT")
    assert pos[-1].time_boot_ms == pytest.approx(10_000, abs=100)
    gaps = [b.time_boot_ms - a.time_boot_ms for a, b in zip(pos, pos[1:])]
    assert min(gaps) >= 200 and sum(gaps) / len(gaps) == pytest.approx(250, abs=30)  # 4 Hz sim


def test_wall_rate_cap():
    v, link = make(pers=PX4, speedup=100.0, max_wall_rate_hz=10.0)
    for i in range(101):
        v.tick(i * 0.01)
    assert len(link.take("GLOBAL_POSITION_INT")) <= 11


def test_ardupilot_quiet_until_streams_requested_then_reboot_forgets():
    v, link = make(pers=with_vehicle(ARDUPILOT, "copter"))  # ArduPlane streams from boot
    for i in range(300):
        v.tick(i * 0.01)
    assert link.take("GLOBAL_POSITION_INT") == []
    v.receive(link.pack(m.MAVLink_request_data_stream_message(7, 1, 0, 2, 1)), 3.0)
    for i in range(300, 600):
        v.tick(i * 0.01)
    assert 4 <= len(link.take("GLOBAL_POSITION_INT")) <= 8  # 2 Hz for 3 s
    v.reboot(6.0, downtime_s=1.0)
    for i in range(600, 900):
        v.tick(i * 0.01)
    assert link.take("GLOBAL_POSITION_INT") == []
    hbs = link.take("HEARTBEAT")
    assert hbs  # back after the downtime


def test_silent_while_rebooting():
    v, link = make()
    v.reboot(0.0, downtime_s=2.0)
    for i in range(150):
        v.tick(i * 0.01)
    v.receive(link.pack(m.MAVLink_mission_request_list_message(7, 1, 0)), 1.0)
    assert link.take() == [] and v.down
    v.tick(2.0)
    assert not v.down and link.take("HEARTBEAT")


def test_command_int_set_home_and_arm_rules():
    v, link = make()
    lat, lon = 47.40, 8.55
    v.receive(link.pack(m.MAVLink_command_int_message(
        7, 1, m.MAV_FRAME_GLOBAL_INT, m.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0, 0,
        round(lat * 1e7), round(lon * 1e7), 500.0)), 0.0)
    (ack,) = link.take("COMMAND_ACK")
    assert ack.command == m.MAV_CMD_DO_SET_HOME and ack.result == m.MAV_RESULT_ACCEPTED
    assert v.home == pytest.approx((lat, lon, 500.0))
    assert v.flight.body.geodetic() == pytest.approx((lat, lon, 500.0))  # on the ground: moved too
    # MISSION_START needs arming and a mission
    v.receive(link.pack(cmd(m.MAV_CMD_MISSION_START, 0)), 0.0)
    assert link.take("COMMAND_ACK")[0].result == m.MAV_RESULT_DENIED
    # reboot is refused while armed
    v.receive(link.pack(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1)), 0.0)
    v.receive(link.pack(cmd(m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1)), 0.0)
    assert [a.result for a in link.take("COMMAND_ACK")] == [m.MAV_RESULT_ACCEPTED,
                                                            m.MAV_RESULT_DENIED]


def test_do_change_speed_command_follows_the_mission_rules():
    """COMMAND_LONG DO_CHANGE_SPEED (what gcs.flight.schedule sends in flight) takes the mission item's
    rules: a plane takes an airspeed within its limits and refuses one outside them."""
    link = Link()
    v = MockVehicle(7, with_vehicle(ARDUPILOT, "plane"), 100, HOME, 1.0, None, None, link.emit, 0.0)
    lo, hi = v.flight.params.min_speed_m_s, v.flight.params.max_speed_m_s
    for speed, ok in [((lo + hi) / 2, True), (hi + 10.0, False)]:
        v.receive(link.pack(m.MAVLink_command_long_message(
            7, 1, m.MAV_CMD_DO_CHANGE_SPEED, 0, m.SPEED_TYPE_AIRSPEED, speed, -1, 0, 0, 0, 0)), 0.0)
        (ack,) = link.take("COMMAND_ACK")
        assert ack.result == (m.MAV_RESULT_ACCEPTED if ok else m.MAV_RESULT_FAILED)
    assert v.flight.speeds.commanded_m_s == (lo + hi) / 2


def test_mis_total_reports_the_stored_mission_when_read():
    """MIS_TOTAL (ArduPilot) is the count a download reports, read when asked for."""
    from sitl_mock.testing import waypoints

    link = Link()
    v = MockVehicle(7, with_vehicle(ARDUPILOT, "copter"), 100, HOME, 1.0, None, None, link.emit, 0.0)
    read = m.MAVLink_param_request_read_message(7, 1, b"MIS_TOTAL", -1)
    v.receive(link.pack(read), 0.0)
    assert [p.param_value for p in link.take("PARAM_VALUE")] == [0.0]
    v.mission.store[m.MAV_MISSION_TYPE_MISSION] = waypoints(4)
    v.receive(link.pack(read), 0.0)
    assert [p.param_value for p in link.take("PARAM_VALUE")] == [4.0]

"""sitl_mock over real UDP on 127.0.0.1: discovery, capabilities, topologies, mission protocol."""
import time

import numpy as np
import pytest

from sitl_mock import MockFleet, mission_crc32, opaque_id_of
from sitl_mock._mav import mavlink2 as m
from sitl_mock.testing import GroundSide, waypoints

PERSONALITIES = ["ardupilot", "px4"]


def as_reported(items, personality, home_int, current_seq=0):
    """What a download returns for ``items`` on this personality (the current item has
    current=1)."""
    out = []
    for it in items:
        cur = int(it.seq == current_seq and (personality != "ardupilot" or it.seq > 0))
        d = {**it.as_dict(), "current": cur}
        if personality == "ardupilot":
            d["frame"] = {5: 0, 6: 3, 11: 10}.get(it.frame, it.frame)
        out.append(it.__class__(**d))
    if personality == "ardupilot":
        lat, lon, alt = home_int
        # item 0: the vehicle's own home with current 0, as real ArduPilot reports it
        out[0] = out[0].__class__(0, 0, 16, 0, 1, 0.0, 0.0, 0.0, 0.0,
                                  lat, lon, alt, 0)
    return out


def home_int(fleet, sysid):
    lat, lon, alt = fleet.state(sysid)["home"]
    return round(lat * 1e7), round(lon * 1e7), float(np.float32(alt))


@pytest.mark.parametrize("personality", PERSONALITIES)
@pytest.mark.parametrize("per_vehicle", [False, True], ids=["router", "port-per-vehicle"])
def test_three_vehicles_upload_download_round_trip(personality, per_vehicle):
    with MockFleet(boot_no_space_s=0, sysids=(1, 2, 3), personality=personality,
                   port_per_vehicle=per_vehicle) as fleet:
        ports = fleet.ports
        assert len(set(ports.values())) == (3 if per_vehicle else 1)
        assert fleet.urls[2] == f"udpout:127.0.0.1:{ports[2]}"
        sides = {p: GroundSide(p) for p in set(ports.values())}
        try:
            for gs in sides.values():
                gs.hello()
            for sysid in (1, 2, 3):
                gs = sides[ports[sysid]]
                hb = gs.seen("HEARTBEAT", src=sysid, timeout=3)
                assert hb is not None and hb.get_srcComponent() == 1
                assert hb.autopilot == (m.MAV_AUTOPILOT_PX4 if personality == "px4"
                                        else m.MAV_AUTOPILOT_ARDUPILOTMEGA)
                items = waypoints(5 + sysid, alt_m=10.0 * sysid)
                ack, requested, _ = gs.upload(sysid, items)
                assert ack is not None and ack.type == m.MAV_MISSION_ACCEPTED
                assert requested == set(range(len(items)))
                want_opaque = mission_crc32(items) if personality == "px4" else 0
                assert opaque_id_of(ack) == want_opaque
                assert fleet.mission(sysid) == items
                got, count = gs.download(sysid)
                assert opaque_id_of(count) == want_opaque
                assert got == as_reported(items, personality, home_int(fleet, sysid))
                assert fleet.mission(sysid, as_reported=True) == got
        finally:
            for gs in sides.values():
                gs.close()
        # each vehicle kept only its own mission
        assert [len(fleet.mission(s)) for s in (1, 2, 3)] == [6, 7, 8]


@pytest.mark.parametrize("personality", PERSONALITIES)
def test_request_type_used_during_upload(personality):
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality=personality) as fleet, \
            GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        gs.send(m.MAVLink_mission_count_message(1, 1, 2, 0))
        req = gs.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT"], timeout=5.0, src=1)
        assert req.get_msgId() == (40 if personality == "ardupilot" else 51)


@pytest.mark.parametrize("command", ["request_message", "request_capabilities"])
def test_autopilot_version_with_mission_int_on_request(command):
    with MockFleet(boot_no_space_s=0, sysids=(4, 7), personality="px4") as fleet, GroundSide(fleet.ports[7]) as gs:
        gs.hello()
        if command == "request_message":
            ack = gs.command(7, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        else:
            ack = gs.command(7, m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
        assert ack is not None and ack.result == m.MAV_RESULT_ACCEPTED
        av = gs.recv("AUTOPILOT_VERSION", timeout=5.0, src=7)
        assert av is not None
        assert av.capabilities & m.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        assert av.capabilities & m.MAV_PROTOCOL_CAPABILITY_MAVLINK2


def test_heartbeat_from_each_vehicle_at_the_same_rate():
    """Behind one port both vehicles keep sending HEARTBEATs, in step (by counts: when one has
    sent four the other has sent three or more); the 1 Hz itself is judged on a fake clock
    (tests/sitl_mock/test_vehicle.py::test_heartbeat_once_per_wall_second_on_a_fake_clock)."""
    with MockFleet(boot_no_space_s=0, sysids=(1, 2)) as fleet, GroundSide(fleet.ports[1]) as gs:
        assert gs.wait_heartbeat(1) and gs.wait_heartbeat(2)
        gs.drain()
        counts = {1: 0, 2: 0}
        while max(counts.values()) < 4:
            hb = gs.recv("HEARTBEAT", timeout=3.0)
            assert hb is not None
            counts[hb.get_srcSystem()] += 1
        assert min(counts.values()) >= 3, counts


def test_router_routes_by_target_system():
    with MockFleet(boot_no_space_s=0, sysids=(1, 2, 3), personality="px4") as fleet, \
            GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        gs.drain()
        gs.send(m.MAVLink_mission_request_list_message(2, 1, 0))
        cnt = gs.recv("MISSION_COUNT", timeout=5.0)
        assert cnt.get_srcSystem() == 2
        assert gs.recv("MISSION_COUNT", timeout=0.3) is None  # nobody else answered
        assert fleet.stats(1)["ignored_other_target"] >= 1
        assert fleet.stats(3)["ignored_other_target"] >= 1
        # a message to another component of vehicle 2 is not for the autopilot
        gs.send(m.MAVLink_mission_request_list_message(2, 154, 0))
        assert gs.recv("MISSION_COUNT", timeout=0.3) is None


def test_replies_go_to_the_asking_ground_station_only_by_address():
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4") as fleet, \
            GroundSide(fleet.ports[1], sysid=255) as a, \
            GroundSide(fleet.ports[1], sysid=254) as b:
        a.hello()
        b.hello()
        a.send(m.MAVLink_mission_request_list_message(1, 1, 0))
        cnt_a = a.recv("MISSION_COUNT", timeout=5.0)
        assert cnt_a.target_system == 255
        # b hears the broadcast link too, but the reply is addressed to a
        cnt_b = b.recv("MISSION_COUNT", timeout=1)
        assert cnt_b is None or cnt_b.target_system == 255


def test_second_concurrent_uploader_denied_over_udp():
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4") as fleet, \
            GroundSide(fleet.ports[1], sysid=255) as a, \
            GroundSide(fleet.ports[1], sysid=254) as b:
        a.hello()
        b.hello()
        a.send(m.MAVLink_mission_count_message(1, 1, 3, 0))
        assert a.recv("MISSION_REQUEST_INT", timeout=5.0, src=1) is not None
        b.send(m.MAVLink_mission_count_message(1, 1, 2, 0))
        deny = b.recv("MISSION_ACK", timeout=5.0, src=1, cond=lambda x: x.target_system == 254)
        assert deny is not None and deny.type == m.MAV_MISSION_DENIED
        ack, _, _ = a.upload(1, waypoints(3))
        assert ack.type == m.MAV_MISSION_ACCEPTED


def test_capacity_no_space_and_unsupported_over_udp():
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4", capacity=5) as fleet, \
            GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        ack, _, _ = gs.upload(1, waypoints(6))
        assert ack.type == m.MAV_MISSION_NO_SPACE
        terrain = waypoints(2, frame=m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
        ack, _, _ = gs.upload(1, terrain)
        assert ack.type == m.MAV_MISSION_UNSUPPORTED_FRAME
        assert fleet.mission(1) == []


def test_ardupilot_boot_window_no_space_then_accepted():
    with MockFleet(sysids=(1,), personality="ardupilot", boot_no_space_s=1.0) as fleet, \
            GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        ack, _, _ = gs.upload(1, waypoints(3))
        assert ack.type == m.MAV_MISSION_NO_SPACE
        texts = [x.text for x in gs.log if x.get_type() == "STATUSTEXT"]
        assert "Only 0 items are supported" in texts
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            ack, _, _ = gs.upload(1, waypoints(3))
            if ack.type == m.MAV_MISSION_ACCEPTED:
                break
        assert ack.type == m.MAV_MISSION_ACCEPTED
        assert len(fleet.mission(1)) == 3


def test_clear_and_set_current_over_udp():
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4") as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        assert gs.upload(1, waypoints(4))[0].type == m.MAV_MISSION_ACCEPTED
        assert gs.upload(1, waypoints(2, mission_type=2), mission_type=2)[0].type == 0
        gs.send(m.MAVLink_mission_set_current_message(1, 1, 3))
        cur = gs.recv("MISSION_CURRENT", timeout=5.0, src=1, cond=lambda x: x.seq == 3)
        assert cur is not None and cur.total == 4
        ack = gs.command(1, m.MAV_CMD_DO_SET_MISSION_CURRENT, 1)
        assert ack.result == m.MAV_RESULT_ACCEPTED and fleet.state(1)["seq"] == 1
        gs.send(m.MAVLink_mission_clear_all_message(1, 1, 0))
        ack = gs.recv("MISSION_ACK", timeout=5.0, src=1)
        assert ack.type == m.MAV_MISSION_ACCEPTED
        assert fleet.mission(1) == [] and len(fleet.mission(1, 2)) == 2


def test_fixed_base_port_per_vehicle_is_base_plus_sysid():
    import socket
    fleet = None
    for _ in range(10):  # base + 1, base + 2 may be taken by another test run: another free base
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        probe.bind(("127.0.0.1", 0))
        base = probe.getsockname()[1]
        probe.close()
        if base > 65000:
            base -= 1000
        try:
            fleet = MockFleet(boot_no_space_s=0, sysids=(1, 2), port=base, port_per_vehicle=True).start()
            break
        except OSError:
            continue
    if fleet is None:
        pytest.skip("10 port ranges taken")
    try:
        assert fleet.ports == {1: base + 1, 2: base + 2}
    finally:
        fleet.stop()

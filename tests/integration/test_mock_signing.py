"""sitl_mock with MAVLink 2 signing: signed traffic works; unsigned, wrong-key and replayed
messages are ignored and counted per kind."""
import time

import pytest

from sitl_mock import MockFleet
from sitl_mock._mav import MAVLink, mavlink2 as m
from sitl_mock.signing import is_signed
from sitl_mock.testing import GroundSide, waypoints

KEY = bytes(range(32))
OTHER = bytes(range(1, 33))


def test_signed_ground_station_uploads_and_vehicle_signs_replies():
    with MockFleet(boot_no_space_s=0, sysids=(1, 2), personality="px4", signing_key=KEY.hex()) as fleet, \
            GroundSide(fleet.ports[1], signing_key=KEY) as gs:
        hb = gs.wait_heartbeat(2)
        assert hb is not None and is_signed(hb)
        # the vehicle's signature verifies with our key (pymavlink check)
        checker = MAVLink(None)
        checker.signing.secret_key = KEY
        assert checker.check_signature(bytearray(hb.get_msgbuf()), 2, 1)
        items = waypoints(5)
        ack, _, _ = gs.upload(2, items)
        assert ack.type == m.MAV_MISSION_ACCEPTED and is_signed(ack)
        assert fleet.mission(2) == items
        assert fleet.rejected(2) == {"unsigned": 0, "bad_signature": 0, "replay": 0}


@pytest.mark.parametrize("kind", ["unsigned", "bad_signature"])
def test_unsigned_and_wrong_key_are_ignored_and_counted(kind):
    key = None if kind == "unsigned" else OTHER
    with MockFleet(boot_no_space_s=0, sysids=(1, 2, 3), personality="px4", signing_key=KEY) as fleet, \
            GroundSide(fleet.ports[1], signing_key=key) as gs:
        gs.hello()  # broadcast: rejected by each vehicle
        gs.send(m.MAVLink_command_long_message(2, 1, m.MAV_CMD_REQUEST_MESSAGE, 0, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                               0, 0, 0, 0, 0, 0))
        gs.send(m.MAVLink_mission_count_message(2, 1, 3, 0))
        # heartbeats still reach us (the vehicle learnt our address) but nothing is answered
        assert gs.recv("HEARTBEAT", timeout=5.0, src=2) is not None
        assert gs.recv(["COMMAND_ACK", "MISSION_REQUEST_INT", "AUTOPILOT_VERSION"],
                       timeout=0.5) is None
        rej = fleet.rejected(2)
        assert rej[kind] == 3 and sum(rej.values()) == 3
        # vehicle 1 counts only the broadcast heartbeat, not the messages addressed to 2
        assert fleet.rejected(1)[kind] == 1
        assert fleet.mission(2) == [] and not fleet.state(2)["uploading"]


def test_replayed_messages_are_ignored_and_counted():
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4", signing_key=KEY) as fleet, \
            GroundSide(fleet.ports[1], signing_key=KEY) as gs:
        gs.hello()
        ack = gs.command(1, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION, retries=1)
        assert ack is not None and ack.result == m.MAV_RESULT_ACCEPTED
        captured = gs.sent[-1]
        gs.drain()
        for _ in range(3):
            gs.send_raw(captured)  # the same timestamp again
        assert gs.recv("COMMAND_ACK", timeout=0.5) is None
        assert fleet.rejected(1) == {"unsigned": 0, "bad_signature": 0, "replay": 3}


def test_old_timestamp_on_a_new_stream_is_a_replay():
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4", signing_key=KEY) as fleet, \
            GroundSide(fleet.ports[1], signing_key=KEY, link_id=7) as gs:
        gs.mav.signing.timestamp -= 100 * 100_000  # 100 s in the past (units of 10 us)
        gs.send(m.MAVLink_command_long_message(1, 1, m.MAV_CMD_REQUEST_MESSAGE, 0, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                               0, 0, 0, 0, 0, 0))
        deadline = time.monotonic() + 2
        while fleet.rejected(1)["replay"] < 1 and time.monotonic() < deadline:
            gs.recv("COMMAND_ACK", timeout=0.05)
        assert fleet.rejected(1)["replay"] == 1
        assert gs.recv("COMMAND_ACK", timeout=0.3) is None

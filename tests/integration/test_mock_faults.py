"""sitl_mock faults over UDP: loss, duplication, reordering, latency, silence, reboot, stalls."""
import time

import pytest

from sitl_mock import MockFleet
from sitl_mock._mav import mavlink2 as m
from sitl_mock.testing import GroundSide, waypoints


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_twenty_percent_loss_each_way_on_one_vehicle(personality):
    with MockFleet(boot_no_space_s=0, sysids=(1, 2, 3), personality=personality, seed=3,
                   re_request_s=0.3) as fleet, GroundSide(fleet.ports[1]) as gs:
        fleet.set_faults(2, "both", loss=0.2)
        assert gs.wait_heartbeat(1) and gs.wait_heartbeat(2, timeout=6)
        for sysid in (1, 2, 3):
            items = waypoints(20, alt_m=sysid * 10)
            ack, requested, _ = gs.upload(sysid, items, timeout=20, resend_s=0.1)
            # ArduPilot answers a re-sent last item (its final ACK lost) with MISSION_ERROR
            late = personality == "ardupilot" and ack is not None \
                and ack.type == m.MAV_MISSION_ERROR and fleet.stats(sysid)["mission"]["uploads_accepted"] >= 1
            assert ack is not None and (ack.type == m.MAV_MISSION_ACCEPTED or late), sysid
            assert requested == set(range(20))
            assert fleet.mission(sysid) == items
        st = fleet.stats(2)
        assert st["to_gcs"]["dropped"] > 0 and st["from_gcs"]["dropped"] > 0
        assert fleet.stats(1)["to_gcs"]["dropped"] == 0
        got, _ = gs.download(2, timeout=20, resend_s=0.1)
        assert got is not None and len(got) == 20


def test_duplication_and_reordering_do_not_corrupt_the_mission():
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4", seed=5) as fleet, \
            GroundSide(fleet.ports[1]) as gs:
        fleet.set_faults(1, "both", duplicate=0.3, reorder=0.3, latency_ms=2, jitter_ms=2)
        gs.hello()
        items = waypoints(40)
        ack, _, _ = gs.upload(1, items, timeout=60)  # bounded: only a failure waits it out
        assert ack.type == m.MAV_MISSION_ACCEPTED
        assert fleet.mission(1) == items
        st = fleet.stats(1)
        assert st["from_gcs"]["duplicated"] > 0 and st["to_gcs"]["duplicated"] > 0
        assert st["from_gcs"]["reordered"] > 0 and st["to_gcs"]["reordered"] > 0
        assert st["mission"]["out_of_sequence"] > 0  # duplicates/reordered items were dropped
        got, _ = gs.download(1, timeout=60)
        assert [(g.seq, g.x, g.z) for g in got] == [(i.seq, i.x, i.z) for i in items]


def test_latency_with_jitter_shows_in_round_trip_time():
    """Each way every datagram is held latency +- jitter (as the pipes, on their clock, record),
    so a round trip takes at least twice the shortest (a lower bound no load can break)."""
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4") as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        fleet.set_faults(1, "both", latency_ms=50, jitter_ms=10)
        rtts = []
        for _ in range(5):
            t0 = time.monotonic()
            ack = gs.command(1, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_HOME_POSITION,
                             retries=1, timeout=5.0)
            assert ack is not None
            rtts.append(time.monotonic() - t0)
        st = fleet.stats(1)
    assert min(rtts) >= 0.080, rtts
    for direction in ("from_gcs", "to_gcs"):
        assert 40.0 <= st[direction]["min_delay_ms"] <= st[direction]["max_delay_ms"] <= 60.0
        assert st[direction]["max_delay_ms"] - st[direction]["min_delay_ms"] > 1.0  # jitter


def test_silent_to_gcs_then_back():
    with MockFleet(boot_no_space_s=0, sysids=(1,)) as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        fleet.set_faults(1, "to_gcs", silent=True)
        gs.drain()
        before = fleet.stats(1)["received"]
        gs.hello()
        assert gs.recv("HEARTBEAT", timeout=1.5, src=1) is None
        assert fleet.stats(1)["received"] > before  # it still hears us
        fleet.set_faults(1, "to_gcs", silent=False)
        assert gs.recv("HEARTBEAT", timeout=5.0, src=1) is not None


def test_silent_from_gcs_vehicle_is_deaf_but_talks():
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4") as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        fleet.set_faults(1, "from_gcs", silent=True)
        assert gs.command(1, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout=0.6) is None
        assert gs.recv("HEARTBEAT", timeout=5.0, src=1) is not None
        assert fleet.stats(1)["from_gcs"]["dropped"] >= 3
        fleet.clear_faults(1)
        assert gs.command(1, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION).result == m.MAV_RESULT_ACCEPTED


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_reboot_mid_transfer_loses_transfer_keeps_old_mission(personality):
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality=personality, re_request_s=5.0) as fleet, \
            GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        old = waypoints(3, alt_m=100)
        assert gs.upload(1, old)[0].type == m.MAV_MISSION_ACCEPTED
        new = waypoints(4, alt_m=10)
        gs.send(m.MAVLink_mission_count_message(1, 1, 4, 0))
        req = gs.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT"], timeout=5.0, src=1)
        assert req.seq == 0
        fleet.reboot(1, downtime_s=0.3)
        assert not fleet.state(1)["uploading"]
        it = new[0]
        gs.send(m.MAVLink_mission_item_int_message(1, 1, 0, it.frame, it.command, 0, 1, 0, 0, 0,
                                                   0, it.x, it.y, it.z, 0))
        assert gs.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], timeout=0.6,
                       src=1) is None
        assert fleet.mission(1) == old  # storage survives a reboot
        assert gs.wait_heartbeat(1) is not None
        assert fleet.state(1)["time_boot_ms"] < 5000  # simulated clock restarted
        assert gs.upload(1, new)[0].type == m.MAV_MISSION_ACCEPTED
        assert fleet.mission(1) == new


def test_reboot_command_over_mavlink():
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4") as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        ack = gs.command(1, m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1)
        assert ack.result == m.MAV_RESULT_ACCEPTED
        assert fleet.state(1)["down"]
        assert gs.wait_heartbeat(1, timeout=3) is not None


def test_re_request_on_silence_then_cancel_after_stall_over_udp():
    """Over UDP: re-requests, then the cancel, not before the stall timer (their timing is judged
    on a fake clock in tests/sitl_mock/test_mission_server.py; here only what a starved thread
    cannot change: a re-request comes, the cancel comes after the stall time)."""
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4", re_request_s=0.1, stall_s=1.5) as fleet, \
            GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        t0 = time.monotonic()
        gs.send(m.MAVLink_mission_count_message(1, 1, 5, 0))
        reqs = []
        ack = None
        while ack is None and time.monotonic() - t0 < 15:
            msg = gs.recv(["MISSION_REQUEST_INT", "MISSION_ACK"], timeout=1, src=1)
            if msg is not None and msg.get_type() == "MISSION_ACK":
                ack = msg
            elif msg is not None:
                reqs.append(time.monotonic() - t0)
        assert ack is not None and ack.type == m.MAV_MISSION_OPERATION_CANCELLED
        assert time.monotonic() - t0 >= 1.45  # not before the stall timer (a lower bound cannot flake)
        assert len(reqs) >= 2  # the first and re-requests (every 0.1 s of silence)
        assert fleet.stats(1)["mission"]["re_requests"] >= 1

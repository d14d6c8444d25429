"""Contract: the mission protocol of sitl_mock and of real ArduPilot SITL, one set of assertions.

Each test runs on mock copter, SITL copter, mock plane and SITL plane (SITL skipped with the
reason where absent), driven by the raw pymavlink client of contract_client.py.  The expected
values are what real ArduCopter / ArduPlane SITL were measured to do (see README "sitl_mock").
"""
from __future__ import annotations

import math
import time

import pytest

from tests.support.contract_client import BACKENDS, CMAC, M, ContractClient, backend, fresh, item  # noqa: F401

LAT, LON = CMAC[0], CMAC[1]
R, A, T = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_INT,
           M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
NAV_WP, TAKEOFF, SPEED = M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_DO_CHANGE_SPEED

# Every command / frame our missions use (and a few more), with values that show the storage.
UPLOAD = [
    item(0, NAV_WP, A, lat=LAT + 0.001, lon=LON + 0.001, alt=600.0),
    item(1, TAKEOFF, R, p=(15.0, 0, 0, 0), lat=LAT + 0.0001, lon=LON, alt=30.01197),
    item(2, SPEED, M.MAV_FRAME_MISSION, p=(1.0, 12.3456, -1.0, 0.0)),
    item(3, NAV_WP, R, p=(0.0, 87.77, 0.0, 0.0), lat=LAT + 0.00123456, lon=LON + 0.00234567,
         alt=100.01197),
    item(4, NAV_WP, A, p=(2.5, 3.0, 1.5, 45.0), lat=LAT + 0.002, lon=LON + 0.002, alt=650.123456),
    item(5, SPEED, R, p=(0.0, 8.0, 50.0, 0.0)),
    item(6, NAV_WP, T, p=(0.0, 5.0, 0.0, 0.0), lat=LAT + 0.003, lon=LON + 0.001, alt=44.444),
    item(7, M.MAV_CMD_NAV_LOITER_UNLIM, R, p=(0.0, 0.0, 80.0, 0.0), lat=LAT + 0.004, lon=LON,
         alt=60.0),
    item(8, M.MAV_CMD_NAV_LAND, R, lat=LAT + 0.004, lon=LON, alt=0.0),
    item(9, M.MAV_CMD_NAV_LOITER_TURNS, R, p=(2.0, 0.0, -70.0, 1.0), lat=LAT + 0.004, lon=LON,
         alt=60.0),
    item(10, M.MAV_CMD_NAV_LOITER_TIME, R, p=(30.0, 0.0, 70.0, 1.0), lat=LAT + 0.004, lon=LON,
         alt=60.0),
    item(11, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_FRAME_MISSION),
    item(12, M.MAV_CMD_DO_JUMP, M.MAV_FRAME_MISSION, p=(3.0, 2.0, 0.0, 0.0)),
    item(13, NAV_WP, R, p=(0.0, 0.0, 0.0, float("nan")), lat=LAT + 0.001, lon=LON, alt=20.0),
    item(14, NAV_WP, R, lat=LAT + 0.001, lon=LON, alt=10.019),
    item(15, NAV_WP, R, lat=LAT + 0.001, lon=LON, alt=-5.019),
]
# What a download reads back: (frame, command, p1..p4, z); x / y kept exactly (degE7) for
# located items, 0 otherwise.  Measured on SITL (ArduCopter / ArduPlane V4.7.0-dev).
G, GR, GT = M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_TERRAIN_ALT
COMMON = {
    1: (GR, TAKEOFF, (15, 0, 0, 0), 30.01),
    2: (G, SPEED, (1, 12.3456, -1, 0), 0.0),
    5: (G, SPEED, (0, 8, 50, 0), 0.0),
    7: (GR, M.MAV_CMD_NAV_LOITER_UNLIM, (0, 0, 80, 0), 60.0),
    8: (GR, M.MAV_CMD_NAV_LAND, (0, 0, 0, 1), 0.0),
    9: (GR, M.MAV_CMD_NAV_LOITER_TURNS, (2, 0, -70, 1), 60.0),
    10: (GR, M.MAV_CMD_NAV_LOITER_TIME, (30, 0, 1, 1), 60.0),
    11: (G, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0, 0, 0, 0), 0.0),
    12: (G, M.MAV_CMD_DO_JUMP, (3, 2, 0, 0), 0.0),
    13: (GR, NAV_WP, (0, 0, 0, 0), 20.0),
    14: (GR, NAV_WP, (0, 0, 0, 0), 10.01),
    15: (GR, NAV_WP, (0, 0, 0, 0), -5.01),
}
EXPECTED = {
    "copter": {**COMMON,  # NAV_WAYPOINT keeps only the hold time, whole seconds
               3: (GR, NAV_WP, (0, 0, 0, 0), 100.01), 4: (G, NAV_WP, (2, 0, 0, 0), 650.12),
               6: (GT, NAV_WP, (0, 0, 0, 0), 44.44)},
    "plane": {**COMMON,  # NAV_WAYPOINT keeps acceptance and pass-by radius, whole metres
              3: (GR, NAV_WP, (0, 87, 0, 0), 100.01), 4: (G, NAV_WP, (0, 3, 1, 0), 650.12),
              6: (GT, NAV_WP, (0, 5, 0, 0), 44.44)},
}


def _client(b, sysid=1) -> ContractClient:
    c = ContractClient(b.urls[sysid - 1], sysid)
    assert c.wait_heartbeat() is not None, f"no HEARTBEAT on {b.urls[sysid - 1]}"
    c.wait_ready()
    return c


def home_position(c, timeout: float = 30.0):
    """HOME_POSITION, asked for until home is set (SITL: ~10 s simulated after boot on Plane,
    ~20 s on Copter); None if never."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        c.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
        hp = c.recv("HOME_POSITION", 1.0)
        if hp is not None:
            return hp
    return None


def test_storage_normalised_as_the_firmware_stores_it(backend):
    with _client(backend) as c:
        hp = home_position(c)
        assert hp is not None
        ack, kinds = c.upload(UPLOAD)
        assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
        assert set(kinds) == {"MISSION_REQUEST"}  # ArduPilot asks with MISSION_REQUEST
        got = c.download()
    assert len(got) == len(UPLOAD)
    h = got[0]  # item 0 is the vehicle's own home, not the uploaded one
    assert (h.frame, h.command, h.current) == (G, NAV_WP, 0)
    assert (h.x, h.y) == (hp.latitude, hp.longitude)
    assert h.z == pytest.approx(hp.altitude / 1000.0, abs=0.01)
    for seq, (frame, cmd, params, z) in EXPECTED[backend.kind].items():
        g, sent = got[seq], UPLOAD[seq]
        assert (g.seq, g.frame, g.command, g.current, g.autocontinue) == (seq, frame, cmd, 0, 1), seq
        assert [g.param1, g.param2, g.param3, g.param4] == pytest.approx(params, abs=1e-5), seq
        assert g.z == pytest.approx(z, abs=1e-4), seq
        located = frame != G or cmd == NAV_WP
        assert (g.x, g.y) == ((sent[9], sent[10]) if located else (0, 0)), seq


def test_zero_items_after_clear_and_count_zero(backend):
    with _client(backend) as c:
        wps = [item(0, NAV_WP, A)] + [item(i, NAV_WP, R, lat=LAT + 0.001 * i, lon=LON, alt=20)
                                      for i in (1, 2)]
        assert c.upload(wps)[0].type == M.MAV_MISSION_ACCEPTED
        assert len(c.download()) == 3
        ack = c.clear()
        assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
        assert c.download() == []
        assert c.upload(wps)[0].type == M.MAV_MISSION_ACCEPTED
        assert c.upload([])[0].type == M.MAV_MISSION_ACCEPTED  # a count of 0 also clears
        assert c.download() == []


def test_late_resent_item_gets_mission_error_duplicate_gets_invalid_sequence(backend):
    wps = [item(0, NAV_WP, A)] + [item(i, NAV_WP, R, lat=LAT + 0.001 * i, lon=LON, alt=20)
                                  for i in (1, 2, 3)]
    with _client(backend) as c:
        assert c.upload(wps)[0].type == M.MAV_MISSION_ACCEPTED
        c.send_item(wps[-1])  # as if our final ACK had been lost
        late = c.recv(["MISSION_ACK", "MISSION_REQUEST", "MISSION_REQUEST_INT"], 3.0)
        assert late is not None and late.get_type() == "MISSION_ACK"
        assert late.type == M.MAV_MISSION_ERROR
        # a duplicate of item 1 while item 2 is asked for: INVALID_SEQUENCE, not terminal
        c.mav.mission_count_send(c.sysid, 1, len(wps), 0)
        log, dup_sent = [], False
        while True:
            msg = c.recv(["MISSION_ACK", "MISSION_REQUEST", "MISSION_REQUEST_INT"], 5.0)
            assert msg is not None, log
            log.append((msg.get_type(), getattr(msg, "seq", None), getattr(msg, "type", None)))
            if msg.get_type() == "MISSION_ACK":
                if msg.type == M.MAV_MISSION_INVALID_SEQUENCE:
                    continue
                break
            c.send_item(wps[msg.seq])
            if msg.seq == 2 and not dup_sent:
                dup_sent = True
                c.send_item(wps[1])
        assert ("MISSION_ACK", None, M.MAV_MISSION_INVALID_SEQUENCE) in log
        assert log[-1] == ("MISSION_ACK", None, M.MAV_MISSION_ACCEPTED)
        assert len(c.download()) == len(wps)


def test_mission_current_total_state_and_mode(backend):
    wps = [item(0, NAV_WP, A)] + [item(i, NAV_WP, R, lat=LAT + 0.001 * i, lon=LON, alt=20)
                                  for i in (1, 2, 3, 4)]
    with _client(backend) as c:
        assert c.stream(M.MAVLINK_MSG_ID_MISSION_CURRENT, 4).result == M.MAV_RESULT_ACCEPTED
        empty = c.recv("MISSION_CURRENT", 5.0, lambda x: x.total == 0)
        assert empty is not None
        assert (empty.seq, empty.mission_state, empty.mission_mode) == \
            (0, M.MISSION_STATE_NO_MISSION, 0)
        assert c.upload(wps)[0].type == M.MAV_MISSION_ACCEPTED
        loaded = c.recv("MISSION_CURRENT", 5.0, lambda x: x.total > 0)
        assert loaded is not None
        # total counts the items without home; not started, not in AUTO
        assert (loaded.total, loaded.mission_state, loaded.mission_mode) == \
            (len(wps) - 1, M.MISSION_STATE_NOT_STARTED, 0)
        c.clear()


@pytest.mark.parametrize("name", BACKENDS)
def test_boot_window_no_space_then_accepted(fresh, name):
    # speed-up 1: the 1.6 s window is then 1.6 s of wall time, robust on a loaded machine;
    # the mock's window is on by default, as the real one
    b = fresh(name, speedup=1.0)
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        c.mav.mission_count_send(1, 1, 2, 0)
        first = c.recv(["MISSION_ACK", "MISSION_REQUEST", "MISSION_REQUEST_INT"], 5.0)
        assert first is not None and first.get_type() == "MISSION_ACK"
        assert first.type == M.MAV_MISSION_NO_SPACE
        want = "Only 0 items are supported"
        assert want in c.texts() or c.recv("STATUSTEXT", 3.0, lambda t: t.text == want)
        c.mav.mission_ack_send(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, 0)
        c.wait_ready()  # then it takes missions
        wps = [item(0, NAV_WP, A), item(1, NAV_WP, R, lat=LAT + 0.001, lon=LON, alt=20)]
        assert c.upload(wps)[0].type == M.MAV_MISSION_ACCEPTED
        assert math.isfinite(c.download()[1].z)


@pytest.mark.parametrize("name", BACKENDS)
def test_empty_download_counts_home_only_once_set(fresh, name):
    # the mock's GPS sets home after the simulated seconds measured on SITL
    b = fresh(name, home_set_s=20.0 if "copter" in name else 10.0, boot_no_space_s=0.0)
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        first = c.download()
        hp = home_position(c)
        assert hp is not None
        after = c.download()
    assert first == []  # at boot, before home is set
    assert len(after) == 1 and (after[0].x, after[0].y) == (hp.latitude, hp.longitude)

"""Contract: a mission replaced while the vehicle flies it in AUTO, sitl_mock against real SITL.

What real ArduCopter / ArduPlane SITL do (measured with this raw client, and read in ArduPilot's
AP_Mission / MissionItemProtocol): the upload is taken in flight without a mode change, the
current seq is kept, MISSION_SET_CURRENT then makes the vehicle fly the new item from where it
is.  An interrupted upload leaves the items written so far (MISSION_COUNT truncates, items are
stored as they arrive): ArduCopter restarts its running waypoint from the new item at once,
ArduPlane finishes the item it had loaded.  Fresh one-vehicle backends at speed-up 10.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pymap3d
import pytest

from tests.support.contract_client import CMAC, M, ContractClient, fresh, item  # noqa: F401

R = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
MOCK = {"boot_no_space_s": 0.0, "max_wall_rate_hz": 400.0}
AUTO = {"copter": 3, "plane": 10}
CRUISE = {"copter": 10.0, "plane": 22.0}  # m/s with the default parameters (SITL, measured)
MIN_MPS = {"copter": 1.5, "plane": 0.7 * CRUISE["plane"]}  # never slower: no stop
REACH_M = {"copter": 10.0, "plane": 100.0}  # ArduPlane counts a waypoint reached ~50 m out
SWAP_S = {"copter": 110.0, "plane": 60.0}  # simulated seconds to record after the swap
CASES = [(s, k) for k in ("copter", "plane") for s in ("mock", "sitl")]


def ll(n_m: float, e_m: float) -> tuple[float, float]:
    """Latitude, longitude (deg) ``n_m`` north and ``e_m`` east of CMAC."""
    lat, lon, _ = pymap3d.enu2geodetic(e_m, n_m, 0.0, *CMAC)
    return float(lat), float(lon)


def mission(kind: str, points) -> list:
    """Home, take-off to 40 m, NAV_WAYPOINTs at (north m, east m, up m); a plane ends in a
    LOITER_UNLIM over home (so its mission never completes)."""
    p1 = (15.0, 0.0, 0.0, 0.0) if kind == "plane" else (0.0, 0.0, 0.0, 0.0)
    out = [item(0, M.MAV_CMD_NAV_WAYPOINT, M.MAV_FRAME_GLOBAL_INT, lat=CMAC[0], lon=CMAC[1],
                alt=CMAC[2]),
           item(1, M.MAV_CMD_NAV_TAKEOFF, R, p=p1, lat=CMAC[0], lon=CMAC[1], alt=40.0)]
    for n, e, u in points:
        out.append(item(len(out), M.MAV_CMD_NAV_WAYPOINT, R, lat=ll(n, e)[0], lon=ll(n, e)[1],
                        alt=u))
    if kind == "plane":
        out.append(item(len(out), M.MAV_CMD_NAV_LOITER_UNLIM, R, lat=CMAC[0], lon=CMAC[1],
                        alt=40.0))
    return out


A_POINTS = [(1500.0, 0.0, 40.0), (1500.0, 800.0, 40.0), (0.0, 800.0, 40.0)]
B_POINTS = [(600.0, 600.0, 45.0), (200.0, 900.0, 45.0), (0.0, 400.0, 45.0)]


def take_off(c: ContractClient, kind: str, items) -> None:
    """Upload ``items``, stream telemetry, arm and fly in AUTO until item 2 is current and the
    vehicle cruises (above 80 % of its speed)."""
    c.wait_ready()
    ack, _ = c.upload(items)
    assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
    for mid, hz in ((M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10),
                    (M.MAVLINK_MSG_ID_MISSION_CURRENT, 2)):
        assert c.stream(mid, hz).result == M.MAV_RESULT_ACCEPTED
    if kind == "copter":
        assert c.set_mode(4).result == M.MAV_RESULT_ACCEPTED
        assert c.arm_when_ready().result == M.MAV_RESULT_ACCEPTED
        assert c.set_mode(AUTO[kind]).result == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_MISSION_START, 0, 0).result == M.MAV_RESULT_ACCEPTED
    else:
        assert c.set_mode(AUTO[kind]).result == M.MAV_RESULT_ACCEPTED
        assert c.arm_when_ready().result == M.MAV_RESULT_ACCEPTED
    assert c.recv("MISSION_CURRENT", 120.0, lambda m: m.seq == 2) is not None
    fast = c.recv("GLOBAL_POSITION_INT", 60.0,
                  lambda p: math.hypot(p.vx, p.vy) / 100.0 > 0.8 * CRUISE[kind])
    assert fast is not None, "never reached cruise speed toward item 2"


def record(c: ContractClient, sim_s: float, kind: str) -> tuple[np.ndarray, list]:
    """Rows (t s, east m, north m, up m, speed m/s, custom_mode of the last HEARTBEAT) for
    ``sim_s`` simulated seconds, and the messages seen meanwhile."""
    n0, rows, t0, mode = len(c.seen), [], None, None
    deadline = time.monotonic() + sim_s / 10.0 * 3 + 60.0
    while time.monotonic() < deadline:
        p = c.recv(["GLOBAL_POSITION_INT", "HEARTBEAT"], 5.0)
        if p is None:
            continue
        if p.get_type() == "HEARTBEAT":
            mode = p.custom_mode if p.get_srcComponent() == 1 else mode
            continue
        t0 = p.time_boot_ms if t0 is None else t0
        e, n, _ = pymap3d.geodetic2enu(p.lat * 1e-7, p.lon * 1e-7, 0.0, *CMAC)
        rows.append(((p.time_boot_ms - t0) / 1000.0, e, n, p.relative_alt / 1000.0,
                     math.hypot(p.vx, p.vy) / 100.0, AUTO[kind] if mode is None else mode))
        if rows[-1][0] >= sim_s:
            break
    assert rows and rows[-1][0] >= sim_s, "telemetry stopped"
    return np.array(rows), c.seen[n0:]


def dist(rows: np.ndarray, n_m: float, e_m: float) -> np.ndarray:
    """Horizontal distance (m) of each row from (north, east)."""
    return np.hypot(rows[:, 1] - e_m, rows[:, 2] - n_m)


def same_points(got, sent) -> bool:
    """Items 1.. of a download equal the sent ones in command and position (1e-7 deg, cm)."""
    if len(got) != len(sent):
        return False
    return all((g.command, g.x, g.y) == (s[2], s[9], s[10]) and abs(g.z - s[11]) < 0.02
               for g, s in zip(got[1:], sent[1:]))


@pytest.mark.parametrize("source,kind", CASES)
def test_swap_in_flight_continues_on_the_new_path(fresh, source, kind):
    b = fresh(f"{source}-{kind}", **MOCK)
    new = mission(kind, B_POINTS)
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        take_off(c, kind, mission(kind, A_POINTS))
        ack, _ = c.upload(new)
        assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
        c.mav.mission_set_current_send(1, 1, 2)
        cur = c.recv("MISSION_CURRENT", 5.0, lambda m: m.seq == 2)
        assert cur is not None and cur.total == len(new) - 1  # total: without home
        rows, seen = record(c, SWAP_S[kind], kind)
        got = c.download()
    n2, e2, _ = B_POINTS[0]
    d = dist(rows, n2, e2)
    assert (rows[:, 5] == AUTO[kind]).all(), "mode changed"
    assert rows[:, 3].min() > 25.0, "descended / landed"
    # no stop: ArduCopter slows in the re-targeting turn (SITL: 8 -> 2.5 m/s for a 47 deg
    # turn; the mock turns at speed), ArduPlane keeps its airspeed; both cruise on
    near = d < 60.0
    assert rows[~near, 4].min() >= MIN_MPS[kind]
    assert np.median(rows[:, 4]) >= 0.8 * CRUISE[kind]
    assert d.min() <= REACH_M[kind]  # it reached the new item 2 ...
    assert dist(rows, *A_POINTS[0][:2]).min() > 400.0  # ... and never went on to the old one
    assert [x.seq for x in seen if x.get_type() == "MISSION_CURRENT"][-1] >= 3
    assert same_points(got, new)


@pytest.mark.parametrize("source,kind", CASES)
def test_interrupted_upload_in_flight_leaves_a_mix_the_vehicle_flies(fresh, source, kind):
    # the mock's transfer timers run on wall time, ArduPilot's on its simulated clock (8 s
    # without an item cancels, 1 s re-requests): the same at speed-up 10
    b = fresh(f"{source}-{kind}", stall_s=0.8, re_request_s=0.1, **MOCK)
    old = mission(kind, A_POINTS)
    new = mission(kind, B_POINTS)
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        take_off(c, kind, old)
        # items 0..2 are sent, then the link goes quiet: the vehicle gives up on its own
        ack, kinds = c.upload(new, timeout=40.0, answer=lambda seq: seq <= 2)
        assert ack is not None and ack.type == M.MAV_MISSION_OPERATION_CANCELLED
        assert len(kinds) >= 4  # item 3 was asked for again and again
        rows, seen = record(c, 40.0, kind)
        got = c.download()
    assert (rows[:, 5] == AUTO[kind]).all() and rows[:, 3].min() > 25.0
    assert rows[:, 4].min() >= MIN_MPS[kind]
    cur = [x for x in seen if x.get_type() == "MISSION_CURRENT"]
    assert cur and cur[0].seq == 2  # the current seq is kept
    # storage: the new items 0..2, the old ones after them
    assert same_points(got[:3], new[:3]) and same_points(got[:1] + got[3:], old[:1] + old[3:])
    n2, e2, _ = B_POINTS[0]
    if kind == "copter":  # the detector restarts item 2 from storage: the new point
        texts = c.texts()
        assert "Auto mission changed, restarted command" in texts
        assert dist(rows, n2, e2)[-1] < dist(rows, n2, e2)[0] - 200.0
    else:  # ArduPlane flies the item 2 it had loaded: still the old point
        assert dist(rows, *A_POINTS[0][:2])[-1] < dist(rows, *A_POINTS[0][:2])[0] - 400.0


@pytest.mark.parametrize("source,kind", CASES)
def test_shorter_mission_finishes_the_loaded_item_then_ends(fresh, source, kind):
    b = fresh(f"{source}-{kind}", **MOCK)
    short = mission("copter", [(0.0, 0.0, 40.0)])  # home, take-off, one waypoint: 3 items
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        take_off(c, kind, mission(kind, A_POINTS))
        c.mav.mission_set_current_send(1, 1, 4)  # fly to (0 N, 800 E)
        assert c.recv("MISSION_CURRENT", 5.0, lambda m: m.seq == 4) is not None
        ack, _ = c.upload(short)  # the current seq 4 is past its end
        assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
        rows, seen = record(c, 120.0, kind)
        texts = c.texts()
    cur = [x for x in seen if x.get_type() == "MISSION_CURRENT"]
    assert cur[0].seq == 4 and cur[0].total == 2
    to_item = dist(rows, *A_POINTS[2][:2])
    assert to_item.min() <= REACH_M[kind]  # it finished the item it had loaded
    assert cur[-1].mission_state == M.MISSION_STATE_COMPLETE
    end = rows[rows[:, 0] >= rows[-1, 0] - 10.0]
    if kind == "copter":  # hovers there in AUTO
        assert "Auto mission changed but failed to restart command" in texts
        assert (rows[:, 5] == AUTO[kind]).all() and end[:, 4].max() <= 0.5
        assert to_item[-1] <= 3.0
    else:  # ArduPlane: RTL, circling home
        assert "Mission complete, changing mode to RTL" in texts
        assert (end[:, 5] == 11).all() and dist(end, 0.0, 0.0).max() <= 200.0


@pytest.mark.parametrize("source,kind", CASES)
def test_partial_write_replaces_items_in_flight(fresh, source, kind):
    """MISSION_WRITE_PARTIAL_LIST 2..3 while item 2 is flown: only those two are replaced
    (requested with MISSION_REQUEST, ACK ACCEPTED); out of range: MAV_MISSION_ERROR."""
    b = fresh(f"{source}-{kind}", **MOCK)
    old, new = mission(kind, A_POINTS), mission(kind, B_POINTS)
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        take_off(c, kind, old)
        c.mav.mission_write_partial_list_send(1, 1, 2, 3, M.MAV_MISSION_TYPE_MISSION)
        asked = []
        while True:
            msg = c.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], 5.0)
            assert msg is not None
            if msg.get_type() == "MISSION_ACK":
                break
            asked.append((msg.get_type(), msg.seq))
            c.send_item(new[msg.seq])
        assert msg.type == M.MAV_MISSION_ACCEPTED and asked == [("MISSION_REQUEST", 2),
                                                               ("MISSION_REQUEST", 3)]
        c.mav.mission_write_partial_list_send(1, 1, 3, len(old) + 1, M.MAV_MISSION_TYPE_MISSION)
        bad = c.recv("MISSION_ACK", 5.0)
        assert bad is not None and bad.type == M.MAV_MISSION_ERROR
        got = c.download()
    assert same_points(got, old[:2] + new[2:4] + old[4:])

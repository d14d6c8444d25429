"""Contract: a vehicle ordered into a no-fly zone is stopped by its own fence, on the mock and on
real ArduCopter / ArduPlane SITL, one set of assertions (issue 22).

An exclusion circle east of home is uploaded by gcs's uploader (verified by download) and switched
on by gcs's parameter code (``gcs.link.fence_params``: FENCE_TYPE 4, FENCE_ACTION 1 RTL, then
FENCE_ENABLE 1, read back), and read back once more by a raw pymavlink client on another port.
Airborne, the vehicle is sent (MAV_CMD_DO_REPOSITION, GUIDED) to the zone's centre: refused
(ArduCopter FAILED, ArduPlane DENIED: ``check_destination_within_fence``); then to a point beyond
the zone: it flies GUIDED toward it, the fence says "Polygon fence breached" and the vehicle
changes to RTL short of the zone's centre and never gets near the point.  SITL: ArduPlane is
vehicle 3 of the package's shared planes, booted long before by the contract tests (this module
sorts after them, so its GPS and EKF are ready), left circling home in RTL, its fence switched off
and cleared; ArduCopter is a copter of its own (test_sitl_operator flies the shared copters after
this module and failed its AUTO when one of them had flown this test first).
"""
from __future__ import annotations

import time

import pymap3d
import pytest

from gcs.app.sitl import CMAC as SITL_CMAC
from gcs.app.vehicles import upload
from gcs.dialect import MAV
from gcs.link.fence_params import FenceSetting, prepare, switch
from gcs.mission.items import Mission, MissionItem
from tests.sitl.test_contract_home_rtl import WALL_S, _airborne, _story
from tests.sitl.test_sitl_operator import _client
from tests.support.contract_client import CMAC, M, ContractClient, MockBackend

S = 3  # the shared fleets' vehicle 3: the contract tests of the package use vehicle 1
F = MAV.MAV_MISSION_TYPE_FENCE
#: the zone (north m, east m of home, radius m) and the point beyond it (east m), by vehicle
ZONE = {"copter": (0.0, 150.0, 50.0), "plane": (200.0, 550.0, 200.0)}
BEYOND_E = {"copter": 300.0, "plane": 1100.0}
MODES = {"copter": {"AUTO": 3, "GUIDED": 4, "RTL": 6}, "plane": {"AUTO": 10, "GUIDED": 15, "RTL": 11}}
REFUSED = {"copter": M.MAV_RESULT_FAILED, "plane": M.MAV_RESULT_DENIED}
EDGE_M = 15.0  # the breach (inside) may fall between two positions (the mock at 30x: one a tick)
AFTER_S = 8.0  # simulated seconds recorded after the RTL (the turn back out of the zone)


def _ll(n_m: float, e_m: float) -> tuple[float, float]:
    lat, lon, _ = pymap3d.enu2geodetic(e_m, n_m, 0.0, *CMAC)
    return float(lat), float(lon)


def _en(p) -> tuple[float, float]:
    e, n, _ = pymap3d.geodetic2enu(p.lat * 1e-7, p.lon * 1e-7, CMAC[2], *CMAC)
    return float(e), float(n)


@pytest.fixture(params=["mock-copter", "sitl-copter", "mock-plane", "sitl-plane"])
def vehicle(request):
    """(url of SERIAL0 for gcs, url of a second port for the raw client, kind, sitl)."""
    source, kind = request.param.split("-")
    if source == "sitl":
        if kind == "copter":  # a copter of its own: test_sitl_operator flies the shared ones
            fleet = request.getfixturevalue("sitl_fleet")("copter", (S,), homes=[SITL_CMAC], speedup=10.0)
        else:
            fleet = request.getfixturevalue("planes")
        v = fleet.by_sysid(S)
        yield v.url, v.serial_url(1), kind, True
        return
    b = MockBackend(kind, sysids=(S,), serial_ports=1, speedup=30.0, boot_no_space_s=0.0,
                    max_wall_rate_hz=400.0)
    yield b.urls[0], b.serial_url(S, 1), kind, False
    b.stop()


def _zone_on(url: str, kind: str) -> None:
    """The exclusion circle uploaded (verified) and the fence switched on, by gcs's own code."""
    n, e, r = ZONE[kind]
    lat, lon = _ll(n, e)
    circle = MissionItem(0, MAV.MAV_FRAME_GLOBAL_INT, MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 0, 1, r, 0, 0, 0,
                         round(lat * 1e7), round(lon * 1e7), 0.0, F)
    rep = upload(url, {S: Mission(S, (circle,), mission_type=F)}, timeout_s=60)[S]
    assert rep.ok and rep.verified, rep.message
    setting = FenceSetting(on=True, action="rtl")
    st = prepare(url, [S], setting, timeout_s=20.0)
    assert not st[S].problems, st[S].problems
    st = switch(url, st, setting, timeout_s=20.0)
    assert not st[S].problems and st[S].after == {"enable": 1.0, "type": 4.0, "action": 1.0}, st[S]


def _reposition(c: ContractClient, n_m: float, e_m: float, alt_m: float):
    """MAV_CMD_DO_REPOSITION (COMMAND_INT, change mode to GUIDED) and its COMMAND_ACK."""
    lat, lon = _ll(n_m, e_m)
    for _ in range(3):
        c.mav.command_int_send(S, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_REPOSITION, 0, 0,
                               -1, M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, 0,
                               round(lat * 1e7), round(lon * 1e7), alt_m)
        ack = c.recv("COMMAND_ACK", 3.0, lambda a: a.command == M.MAV_CMD_DO_REPOSITION)
        if ack is not None:
            return ack
    return None


def _fly_at_the_zone(c: ContractClient, kind: str):
    """Rows (east m, north m, custom mode) from the accepted reposition beyond the zone until
    AFTER_S simulated seconds after the first RTL HEARTBEAT (or WALL_S wall)."""
    n, e, r = ZONE[kind]
    c.stream(M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10)
    ack = _reposition(c, n, BEYOND_E[kind], 30.0)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, ack
    rows, mode, rtl_ms = [], MODES[kind]["GUIDED"], None
    end = time.monotonic() + WALL_S
    while time.monotonic() < end:
        msg = c.recv(["GLOBAL_POSITION_INT", "HEARTBEAT"], 5.0)
        if msg is None:
            continue
        if msg.get_type() == "HEARTBEAT":
            mode = msg.custom_mode if msg.get_srcComponent() == 1 else mode
            continue
        rows.append((*_en(msg), mode))
        if mode == MODES[kind]["RTL"] and rtl_ms is None:
            rtl_ms = msg.time_boot_ms
        if rtl_ms is not None and msg.time_boot_ms - rtl_ms > AFTER_S * 1000:
            break
    return rows


def _switch_off(c: ContractClient) -> None:
    """FENCE_ENABLE 0 and the fence cleared (the shared fleet is left as it was)."""
    assert c.param_set("FENCE_ENABLE", 0, M.MAV_PARAM_TYPE_INT8) is not None
    c.mav.mission_clear_all_send(S, 1, F)
    c.recv("MISSION_ACK", 5.0, lambda a: a.mission_type == F)


def test_a_vehicle_sent_into_a_zone_is_stopped_by_its_fence(vehicle):
    url, raw_url, kind, sitl = vehicle
    if sitl:  # the simulation runs once a client is on SERIAL0
        with ContractClient(url, S) as c0:
            assert c0.wait_heartbeat(60.0) is not None
    c = _client(raw_url, S)
    try:
        assert c.wait_heartbeat() is not None
        _zone_on(url, kind)
        c.flush()  # (the echoes of gcs's reads and writes, sent to every port)
        got = {n: c.param_read(n) for n in ("FENCE_ENABLE", "FENCE_TYPE", "FENCE_ACTION")}
        assert {n: (p.param_value if p else None) for n, p in got.items()} == \
            {"FENCE_ENABLE": 1.0, "FENCE_TYPE": 4.0, "FENCE_ACTION": 1.0}  # independent read-back
        assert _airborne(c, kind) is not None, f"never airborne: {_story(c)}"
        n, e, r = ZONE[kind]
        refused = _reposition(c, n, e, 30.0)
        assert refused is not None and refused.result == REFUSED[kind], refused
        rows = _fly_at_the_zone(c, kind)
        texts = c.texts()
        modes = [m for _, _, m in rows]
        assert MODES[kind]["RTL"] in modes, f"no RTL: {_story(c)}"
        depth = [r - ((x - e) ** 2 + (y - n) ** 2) ** 0.5 for x, y, _ in rows]
        print(f"\n{kind}: {max(depth):.1f} m inside the zone at most (radius {r:g} m)")
        assert any("Polygon fence breached" in t for t in texts), texts[-10:]
        assert -EDGE_M < max(depth) < r  # at the zone's edge (the breach), and back before its centre
        assert min(((x - BEYOND_E[kind]) ** 2 + (y - n) ** 2) ** 0.5 for x, y, _ in rows) > r
    finally:
        try:
            _switch_off(c)
        finally:
            c.close()

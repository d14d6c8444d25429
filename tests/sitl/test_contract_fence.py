"""Contract: fences (MAV_MISSION_TYPE_FENCE) and rally points (MAV_MISSION_TYPE_RALLY) on the mock
and on real ArduCopter / ArduPlane SITL, one set of assertions (issue 22).  The no-fly zones of the hard set's scenarios with zones
(bench/scenarios/nofly_three.toml, slalom_nofly.toml) as exclusion circles, and a polygon and a
return point, uploaded by gcs's uploader (verified by download), then downloaded by a raw pymavlink
client: each item as ``ap_mission.fence_stored`` says (derived from ArduPilot's
MissionItemProtocol_Fence / AC_PolyFence_loader).  A fence ArduPilot refuses gets its own error.
Rally points likewise (``ap_mission.rally_stored``, from MissionItemProtocol_Rally: whole metres,
the frame without ``_INT``).
"""
from __future__ import annotations

import time
from pathlib import Path

import planner

import ap_mission
from gcs.app.vehicles import upload
from gcs.dialect import MAV
from gcs.mission.fence import fence_items
from gcs.mission.rally import rally_items
from planner.scenario import Rally
from gcs.mission.items import Mission, MissionItem
from tests.support.contract_client import ContractClient, backend  # noqa: F401

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = [ROOT / "bench" / "scenarios" / n for n in ("nofly_three.toml", "slalom_nofly.toml")]
F = MAV.MAV_MISSION_TYPE_FENCE
R = MAV.MAV_MISSION_TYPE_RALLY


def _fence() -> list[MissionItem]:
    items = [it for sc in SCENARIOS for it in fence_items(planner.load_scenario(sc))]
    lat, lon = items[0].x, items[0].y
    poly = [(lat + 30000, lon), (lat + 30000, lon + 10000), (lat + 40000, lon + 10000), (lat + 40000, lon)]
    items += [MissionItem(0, MAV.MAV_FRAME_GLOBAL_INT, MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 0, 1,
                          4.0, 0, 0, 0, x, y, 0.0, F) for x, y in poly]
    items.append(MissionItem(0, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_CMD_NAV_FENCE_RETURN_POINT, 0, 1,
                             0, 0, 0, 0, lat - 20000, lon, 50.0, F))
    return [MissionItem(k, *[getattr(it, f) for f in ("frame", "command", "current", "autocontinue", "param1",
                        "param2", "param3", "param4", "x", "y", "z", "mission_type")]) for k, it in enumerate(items)]


def _raw_fence(url, kind=F) -> list[MissionItem]:
    c = ContractClient(url, 1)
    try:
        c.wait_heartbeat()
        cnt = None
        for _ in range(5):
            c.mav.mission_request_list_send(1, 1, kind)
            cnt = c.recv("MISSION_COUNT", 2.0, lambda m: m.mission_type == kind)
            if cnt is not None:
                break
        out = []
        for s in range(cnt.count):
            got = None
            end = time.monotonic() + 10
            while got is None and time.monotonic() < end:
                c.mav.mission_request_int_send(1, 1, s, kind)
                got = c.recv("MISSION_ITEM_INT", 2.0, lambda m, s=s: m.seq == s)
            out.append(MissionItem.from_message(got))
        c.mav.mission_ack_send(1, 1, MAV.MAV_MISSION_ACCEPTED, kind)
        return out
    finally:
        c.close()


def test_the_no_fly_zones_upload_as_a_verified_fence(backend):
    sent = _fence()
    assert len(sent) == 3 + 5 + 5  # nofly_three's 3 zones, slalom_nofly's 5, a polygon, a return point
    c = ContractClient(backend.urls[0], 1)
    c.wait_heartbeat()
    c.wait_ready()
    c.close()
    rep = upload(backend.urls[0], {1: Mission(1, tuple(sent), mission_type=F)}, timeout_s=30)[1]
    assert rep.ok and rep.verified, rep.message
    got = _raw_fence(backend.serial_url(1, 2 if backend.sitl else 1))
    assert got == [ap_mission.fence_stored(it) for it in sent]


def test_a_fence_arducopter_and_arduplane_refuse_gets_their_error(backend):
    bad = [MissionItem(k, MAV.MAV_FRAME_GLOBAL_INT, MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 0, 1, 2.0,
                       0, 0, 0, -353632621 + 1000 * k, 1491652374, 0.0, F) for k in range(2)]
    assert ap_mission.fence_problem(bad) == "item 0: invalid vertex count (2)"
    rep = upload(backend.urls[0], {1: Mission(1, tuple(bad), mission_type=F)}, timeout_s=30)[1]
    assert not rep.ok and "MAV_MISSION_ERROR" in rep.message, rep.message


def test_rally_points_upload_verified_and_held_in_whole_metres(backend):
    sc = planner.load_scenario(SCENARIOS[0])
    sc = sc.replace(rally=(Rally(1.0, 2.0, 55.7), Rally(3.5, 2.5, 120.0)))
    sent = list(rally_items(sc))
    sent.append(MissionItem(2, MAV.MAV_FRAME_GLOBAL_INT, MAV.MAV_CMD_NAV_RALLY_POINT, 0, 1, 0, 0, 0, 0,
                            sent[0].x + 5000, sent[0].y, 650.9, R))  # absolute: AMSL
    c = ContractClient(backend.urls[0], 1)
    c.wait_heartbeat()
    c.wait_ready()
    c.close()
    rep = upload(backend.urls[0], {1: Mission(1, tuple(sent), mission_type=R)}, timeout_s=30)[1]
    assert rep.ok and rep.verified, rep.message
    got = _raw_fence(backend.serial_url(1, 2 if backend.sitl else 1), R)
    assert got == [ap_mission.rally_stored(it) for it in sent]
    assert [it.z for it in got] == [55.0, 120.0, 650.0]

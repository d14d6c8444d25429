"""No-fly zones and rally points on board (issue 22): ``gcs upload`` of a folder whose plan.json
names a scenario with zones sends each zone as an exclusion circle of every vehicle's fence after
the missions, verified by download, and switches the fence on (FENCE_* read back), then the
scenario's rally points (mock ArduPilot vehicles here; real SITL: tests/sitl/test_contract_fence.py,
test_sitl_fence_flight.py); the .plan files carry them as geoFence circles and rallyPoints, the
GeoJSON as polygons and points."""
from __future__ import annotations

import json

from sitl_mock import MockFleet
from sitl_mock.items import FENCE, RALLY

import ap_mission
from gcs.dialect import MAV
from gcs.mission.waypoints import read_plan_fence, read_plan_rally, write_plan, read_plan
from tests.support.cli_helpers import SMALL_TOML, error_line, run, run_json, small_plan_dir

ZONES = SMALL_TOML + """
[[no_fly]]
x_km = 3.0
y_km = 2.0
radius_km = 0.3
top_km = 0.6

[[no_fly]]
x_km = 4.5
y_km = 4.0
radius_km = 0.25
top_km = 0.6

[[rally]]
x_km = 1.0
y_km = 1.5
alt_m = 60.5
"""


def test_upload_sends_the_no_fly_zones_as_verified_fences(tmp_path, capsys):
    folder = small_plan_dir(tmp_path / "m", ZONES)
    with MockFleet(sysids=(1, 2, 3), vehicle="plane") as fleet:
        code, doc, err = run_json(capsys, "upload", folder, "--connect", fleet.urls[1], "--no-limit-check")
        assert code == 0, err
        assert [f["verified"] for f in doc["fences"]] == [True, True, True]
        assert [f["verified"] for f in doc["rally"]] == [True, True, True]
        assert [(it.command, it.frame, it.z) for it in fleet.mission(2, RALLY, as_reported=True)] == \
            [(MAV.MAV_CMD_NAV_RALLY_POINT, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT, 60.0)]  # whole metres
        for s in (1, 2, 3):
            held = fleet.mission(s, FENCE, as_reported=True)
            assert [(it.command, it.param1) for it in held] == \
                [(MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 300.0), (MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 250.0)]
            assert all(it.frame == MAV.MAV_FRAME_GLOBAL and it.autocontinue == 0 for it in held)
        for s in (1, 2, 3):  # switched on as the zones alone, RTL on a breach, read back
            v = fleet.vehicle(s)
            assert (v.params["FENCE_ENABLE"], v.params["FENCE_TYPE"], v.params["FENCE_ACTION"]) == (1, 4, 1)
            assert doc["fence_params"][str(s)]["after"] == {"enable": 1.0, "type": 4.0, "action": 1.0}
            assert v.fence.enabled == 4  # the mock enforces it (sitl_mock.fence)
        fleet.vehicle(2).params.values["FENCE_ACTION"] = 0.0  # the others keep theirs
        code, doc, err = run_json(capsys, "upload", folder, "--connect", fleet.urls[1], "--no-limit-check",
                             "--no-fence")
        assert code == 0 and "fences" not in doc and "fence_params" not in doc and doc["rally"]
        assert fleet.vehicle(2).params["FENCE_ACTION"] == 0
        code, out, err = run(capsys, "upload", folder, "--connect", fleet.urls[1], "--no-limit-check",
                             "--fence-off")
        assert code == 0, err
        assert "UAV 3: fence off (FENCE_ENABLE 0, read back; FENCE_TYPE 4, FENCE_ACTION 1)" in out
        assert [fleet.vehicle(s).params["FENCE_ENABLE"] for s in (1, 2, 3)] == [0, 0, 0]


def test_a_fence_action_the_vehicle_has_not_is_refused_before_anything_is_sent(tmp_path, capsys):
    folder = small_plan_dir(tmp_path / "m", ZONES)
    with MockFleet(sysids=(1, 2, 3), vehicle="plane") as fleet:
        code, out, err = run(capsys, "upload", folder, "--connect", fleet.urls[1], "--no-limit-check",
                             "--fence-action", "brake", "--no-tlog")
        assert code == 1
        assert error_line(err) == ("gcs upload: error: fence check failed, nothing uploaded: UAV 1, 2, 3: "
                                   "--fence-action brake is not an ArduPlane fence action (report, rtl, guided) "
                                   "(--no-fence sends no fence)")
        assert all(not fleet.mission(s) and not fleet.mission(s, FENCE) for s in (1, 2, 3))
        assert [fleet.vehicle(s).params["FENCE_ENABLE"] for s in (1, 2, 3)] == [0, 0, 0]
    code, out, err = run(capsys, "upload", folder, "--connect", "udpout:127.0.0.1:9", "--fence-action", "park")
    assert code == 2 and "argument --fence-action: invalid choice: 'park'" in error_line(err)


def test_fences_in_the_plan_files_and_the_geojson(tmp_path, capsys):
    folder = small_plan_dir(tmp_path / "m", ZONES)
    code, doc, err = run_json(capsys, "export", folder / "plan.json", "--out", tmp_path / "out")
    assert code == 0, err
    fence = read_plan_fence(tmp_path / "out" / "uav1.plan", sysid=1)
    assert [(it.command, it.param1) for it in fence.items] == \
        [(MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 300.0), (MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 250.0)]
    assert all(ap_mission.fence_refusal(it) == MAV.MAV_MISSION_ACCEPTED for it in fence.items)
    assert ap_mission.fence_problem(fence.items) is None
    read_plan(tmp_path / "out" / "uav1.plan")  # still a valid .plan
    rally = read_plan_rally(tmp_path / "out" / "uav1.plan", sysid=1)
    assert [(it.command, it.frame, it.z) for it in rally.items] == \
        [(MAV.MAV_CMD_NAV_RALLY_POINT, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 60.5)]
    geo = json.loads((tmp_path / "out" / "plan.geojson").read_text())
    zones = [f for f in geo["features"] if f["properties"]["role"] == "no_fly"]
    assert len(zones) == 2 and all(f["geometry"]["type"] == "Polygon" for f in zones)
    ring = zones[0]["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and len(ring) == 49
    points = [f for f in geo["features"] if f["properties"]["role"] == "rally"]
    assert [f["geometry"]["coordinates"] for f in points] == [[rally.items[0].y / 1e7, rally.items[0].x / 1e7]]


def test_a_plan_files_own_geofence_is_uploaded_as_its_fence(tmp_path, capsys):
    """QGroundControl's geoFence (circles and polygons) read from a .plan and sent, verified."""
    folder = small_plan_dir(tmp_path / "m", SMALL_TOML)
    mission, home = read_plan_of(folder)
    lat, lon = home[0] / 1e7, home[1] / 1e7
    fence = {"circles": [{"circle": {"center": [lat + 0.01, lon], "radius": 120.5}, "inclusion": False,
                          "version": 1}],
             "polygons": [{"polygon": [[lat, lon + 0.01], [lat + 0.002, lon + 0.01], [lat + 0.002, lon + 0.012]],
                           "inclusion": False, "version": 1}], "version": 2}
    f = tmp_path / "uav1.plan"
    write_plan(mission, f, home=home)
    doc = json.loads(f.read_text())
    doc["geoFence"] = fence
    doc["rallyPoints"] = {"points": [[lat + 0.003, lon, 45.0]], "version": 2}
    f.write_text(json.dumps(doc))
    got = read_plan_fence(f, sysid=1)
    assert [it.command for it in got.items] == [MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION] + \
        [MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION] * 3
    with MockFleet(sysids=(1,), vehicle="copter") as fleet:
        code, doc, err = run_json(capsys, "upload", f, "--connect", fleet.urls[1], "--no-limit-check")
        assert code == 0, err
        assert doc["fences"][0]["verified"] and doc["fences"][0]["items"] == 4
        held = fleet.mission(1, FENCE, as_reported=True)
        fields = ("command", "frame", "param1", "x", "y", "z", "autocontinue")
        assert [tuple(getattr(ap_mission.fence_stored(it), k) for k in fields) for it in got.items] == \
            [tuple(getattr(it, k) for k in fields) for it in held]
        assert [it.param1 for it in held] == [120.5, 3, 3, 3]
        assert doc["rally"][0]["verified"] and [it.z for it in fleet.mission(1, RALLY, as_reported=True)] == [45.0]
    bad = json.loads(f.read_text())
    bad["geoFence"]["polygons"][0]["polygon"] = bad["geoFence"]["polygons"][0]["polygon"][:2]
    f.write_text(json.dumps(bad))
    code, out, err = run(capsys, "upload", f, "--connect", "udpout:127.0.0.1:9", "--no-limit-check")
    assert code == 2 and error_line(err) == f"gcs upload: error: {f}: geoFence.polygons[0]: 2 vertices (3 to 255)"
    bad = json.loads(f.read_text())
    bad["geoFence"] = {}
    bad["rallyPoints"]["points"] = [[lat, lon]]
    f.write_text(json.dumps(bad))
    code, out, err = run(capsys, "upload", f, "--connect", "udpout:127.0.0.1:9", "--no-limit-check")
    assert code == 2 and error_line(err) == f"gcs upload: error: {f}: rallyPoints.points[0]: needs [lat, lon, alt m] in range"


def read_plan_of(folder):
    """The mission of UAV 1 and its home, from the folder's export (a .plan written for it)."""
    from gcs.mission.waypoints import read_waypoints

    m = read_waypoints(folder / "uav1.waypoints", sysid=1)
    h = m.items[0]
    return m, (h.x, h.y, h.z)

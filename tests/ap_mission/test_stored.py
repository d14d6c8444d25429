"""ap_mission: ArduPilot's stored form of mission items, on values real SITL read back.

Each "got" below is what ArduPlane / ArduCopter SITL (../shared/ardupilot, commit 2598e9d4)
reported on download for the "sent" item, uploaded by a raw pymavlink client
(tests/sitl/test_contract_stored.py repeats the whole set against the real builds); the model
must predict it exactly.  Refusals likewise: the vehicle's own MISSION_ACK.
"""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as AP

import ap_mission
from ap_mission.cnum import f16, i8, u8, u16, u32
from gcs.mission.items import MissionItem

LAT, LON = -353632621, 1491652374
REL = AP.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def it(cmd, p, x=LAT, y=LON, z=10.0, frame=REL):
    return MissionItem(1, frame, cmd, 0, 0, *map(float, p), x, y, float(z))


def got(item):
    s = ap_mission.stored(item, "plane")
    return (s.frame, s.param1, s.param2, s.param3, s.param4, s.x, s.y, s.z, s.autocontinue)


# (sent, what ArduPlane SITL reported: frame, p1..p4, x, y, z)
PLANE_READBACK = [
    (it(AP.MAV_CMD_NAV_LOITER_TURNS, (0.5, 0, 1000.4, 1)), (3, 0.5, 0, 1000, 1, LAT, LON, 10)),
    (it(AP.MAV_CMD_NAV_LOITER_TURNS, (-3, 0, -300, 0)), (3, 253, 0, -2550, 0, LAT, LON, 10)),
    (it(AP.MAV_CMD_NAV_LOITER_TURNS, (300.5, 0, 255.9, 0.5)), (3, 255, 0, 250, 1, LAT, LON, 10)),
    (it(AP.MAV_CMD_NAV_WAYPOINT, (65537.5, 300, -20, 0), z=82999.99),
     (3, 0, 255, 255, 0, LAT, LON, 82999.984375)),
    (it(AP.MAV_CMD_NAV_LAND, (-1, 0, 0, -1e-9), z=-0.019),
     (3, 65535, 0, 0, 1, LAT, LON, -0.009999999776482582)),
    (it(AP.MAV_CMD_NAV_LAND, (0, 0, 0, -0.5), 900000001, -1800000000, 0),
     (3, 0, 0, 0, -1, 900000001, -1800000000, 0)),
    (it(AP.MAV_CMD_NAV_LOITER_UNLIM, (0, 0, -80.4, 0), z=60), (3, 0, 0, -80, 0, LAT, LON, 60)),
    (it(AP.MAV_CMD_NAV_LOITER_TO_ALT, (0, -70000, 0, 2), z=60), (3, 0, -4464, 0, 1, LAT, LON, 60)),
    (it(AP.MAV_CMD_DO_ENGINE_CONTROL, (1, 0.1, 2.345, 3), 5, 6, 7),
     (0, 1, 1, 2.3399999141693115, 1, 0, 0, 0)),
    (it(AP.MAV_CMD_NAV_PAYLOAD_PLACE, (2.345, 0, 0, 0), z=5),
     (3, 2.3399999141693115, 0, 0, 0, LAT, LON, 5)),
    (it(AP.MAV_CMD_NAV_ATTITUDE_TIME, (10, 200, -95, 400), -5, 70000, 1), (0, 10, 0, 0, 0, -5, 0, 0)),
    (it(AP.MAV_CMD_NAV_ATTITUDE_TIME, (-10, -179.5, 89.9, -180), 70000, 0, 1),
     (0, 0, -179, 89, -180, 4464, 0, 0)),
    (it(AP.MAV_CMD_NAV_SCRIPT_TIME, (3, 300, 1.2345, 70000), 70000, -5, 3),
     (0, 3, 44, 1.234375, math.inf, 4464, -5, 0)),
    (it(AP.MAV_CMD_DO_DIGICAM_CONFIGURE, (1, 70000, 2.5, 100), 300, -1, 2.5),
     (0, 1, 4464, 2, 100, 44, 255, 2.5)),
    (it(AP.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, (-20.5, 190, 5, -5), 513, 0, 300.7),
     (0, -20, 190, 5, -5, 1, 0, 44)),
    (it(AP.MAV_CMD_DO_MOUNT_CONTROL, (1, 2, 3, 4), 5, 6, 7), (0, 1, 2, 3, 0, 0, 0, 2)),
    (it(AP.MAV_CMD_CONDITION_YAW, (-90, 10, -1, 1), 0, 0, 0), (0, -90, 10, -1, 1, 0, 0, 0)),
    (it(AP.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0, 0, 0, 0), 0, 0, 0), (0, 0, 0, 0, 0, 0, 0, 0)),
]


@pytest.mark.parametrize("sent,want", PLANE_READBACK, ids=[str(s.command) for s, _ in PLANE_READBACK])
def test_the_model_predicts_what_arduplane_sitl_read_back(sent, want):
    assert got(sent) == (*map(float, want[:5]), *want[5:7], float(want[7]), 1)


def test_copter_waypoint_keeps_the_hold_time_plane_the_radii():
    wp = it(AP.MAV_CMD_NAV_WAYPOINT, (2.5, 87.77, 3.3, 45.6), z=100.01197)
    c, p = ap_mission.stored(wp, "copter"), ap_mission.stored(wp, "plane")
    assert (c.param1, c.param2, c.param3, c.param4) == (2, 0, 0, 0)
    assert (p.param1, p.param2, p.param3, p.param4) == (0, 87, 3, 0)
    assert c.z == p.z == pytest.approx(100.01, abs=1e-5)


@pytest.mark.parametrize("item,build,result", [
    (it(AP.MAV_CMD_NAV_WAYPOINT, (math.nan, 0, 0, 0)), "copter", AP.MAV_MISSION_INVALID_PARAM1),
    (it(AP.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, math.nan)), "copter", AP.MAV_MISSION_ACCEPTED),
    (it(AP.MAV_CMD_NAV_WAYPOINT, (0, math.inf, 0, 0)), "plane", AP.MAV_MISSION_INVALID_PARAM2),
    (it(AP.MAV_CMD_NAV_SPLINE_WAYPOINT, (0, 0, 0, 0)), "plane", AP.MAV_MISSION_UNSUPPORTED),
    (it(AP.MAV_CMD_NAV_SPLINE_WAYPOINT, (0, 0, 0, 0)), "copter", AP.MAV_MISSION_ACCEPTED),
    (it(AP.MAV_CMD_DO_SET_MODE, (0, 0, 0, 0)), "copter", AP.MAV_MISSION_UNSUPPORTED),
    (it(AP.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), x=900000001), "plane", AP.MAV_MISSION_ACCEPTED),
    (it(AP.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), x=900000100), "plane", AP.MAV_MISSION_INVALID_PARAM5_X),
    (it(AP.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), y=-1800000100), "plane", AP.MAV_MISSION_INVALID_PARAM6_Y),
    (it(AP.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), z=83000), "copter", AP.MAV_MISSION_INVALID_PARAM7),
    (it(AP.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), frame=AP.MAV_FRAME_LOCAL_NED), "copter",
     AP.MAV_MISSION_UNSUPPORTED_FRAME),
    (it(AP.MAV_CMD_DO_CHANGE_SPEED, (0, 10, 0, 0), frame=AP.MAV_FRAME_LOCAL_NED), "copter",
     AP.MAV_MISSION_ACCEPTED),  # a command without a location: any frame, reported as 0
])
def test_refusals_are_ardupilots_own_results(item, build, result):
    assert ap_mission.refusal(item, build) == result


def test_a_do_jump_needs_an_item_to_jump_to():
    jump = it(AP.MAV_CMD_DO_JUMP, (3, 1, 0, 0))
    assert ap_mission.refusal(jump, "copter", count=4) == AP.MAV_MISSION_ACCEPTED
    assert ap_mission.refusal(jump, "copter", count=3) == AP.MAV_MISSION_ERROR
    assert ap_mission.refusal(it(AP.MAV_CMD_DO_JUMP, (0, 1, 0, 0)), "copter", 9) == AP.MAV_MISSION_ERROR


def test_c_conversions_as_x86_64():
    assert (u16(-20), u16(65537.5), u16(math.nan), u16(3e9)) == (65516, 1, 0, 0)
    assert (u8(300), i8(-95), i8(200), u32(-1)) == (44, -95, -56, 0xFFFFFFFF)
    assert f16(1.2345) == 1.234375 and f16(70000) == math.inf and f16(-2.0) == -2.0


def test_the_names_of_the_results_and_the_commands_stored():
    assert ap_mission.result_name(AP.MAV_MISSION_UNSUPPORTED) == "MAV_MISSION_UNSUPPORTED"
    assert ap_mission.known(AP.MAV_CMD_DO_AUX_FUNCTION) and ap_mission.known(AP.MAV_CMD_NAV_ALTITUDE_WAIT)
    assert not ap_mission.has_location(AP.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    assert ap_mission.has_location(AP.MAV_CMD_NAV_VTOL_LAND)


def test_the_model_knows_only_pymavlink():
    """Shared by the ground station and the mock, it imports neither (DESIGN: sitl_mock imports
    no gcs; gcs imports no sitl_mock)."""
    import ast
    import pathlib

    for f in pathlib.Path(ap_mission.__file__).parent.glob("*.py"):
        names = {a.name for n in ast.walk(ast.parse(f.read_text())) if isinstance(n, ast.Import)
                 for a in n.names} | {n.module or "" for n in ast.walk(ast.parse(f.read_text()))
                                      if isinstance(n, ast.ImportFrom)}
        assert not {m for m in names if m.split(".")[0] in ("gcs", "sitl_mock", "planner")}, f

"""gcs.mission.verify: what each firmware keeps of a mission item, on fabricated downloads.

The "got" items are what real ArduCopter / ArduPlane SITL (../shared/ardupilot, V4.7.0-dev)
read back for the "sent" ones in a raw-pymavlink experiment; each rule is checked to accept the
firmware's form and to fail on a field that matters and differs.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from gcs.mission.items import MissionItem
from gcs.mission.waypoints import parse_waypoints
from gcs.dialect import MAV as M
from gcs.mission.verify import (Firmware, ardupilot_wire_z, compare_exact, compare_mission, expected_item,
                        summary, wire_item)

COPTER = Firmware(M.MAV_AUTOPILOT_ARDUPILOTMEGA, M.MAV_TYPE_QUADROTOR)
PLANE = Firmware(M.MAV_AUTOPILOT_ARDUPILOTMEGA, M.MAV_TYPE_FIXED_WING)
PX4 = Firmware(M.MAV_AUTOPILOT_PX4, M.MAV_TYPE_QUADROTOR)
LAT, LON = -353632610, 1491652300


def it(seq, frame, cmd, p=(0.0, 0.0, 0.0, 0.0), x=LAT, y=LON, z=0.0, autocontinue=1, current=0):
    return MissionItem(seq, frame, cmd, current, autocontinue, *map(float, p), x, y, float(z))


HOME_SENT = it(0, 5, 16, z=584.0, current=1)
HOME_GOT = it(0, 0, 16, x=-353632621, y=1491652374, z=584.09)


def pair(sent, got):
    """Missions of home + one item."""
    return [HOME_SENT, sent], [HOME_GOT, got]


def diffs(sent, got, fw):
    return [str(d) for d in compare_mission(*pair(sent, got), fw)]


# -------------------------------------------------------- what SITL read back: accepted ----

SITL_READBACK = [
    # (sent, got on copter, got on plane)
    (it(1, 6, 22, (15, 0, 0, 0), z=100.01197), it(1, 3, 22, (15, 0, 0, 0), z=100.00999450683594),
     it(1, 3, 22, (15, 0, 0, 0), z=100.00999450683594)),
    (it(1, 2, 178, (1, 22.292814, -1, 0), 0, 0, 0), it(1, 0, 178, (1, 22.292814, -1, 0), 0, 0, 0),
     it(1, 0, 178, (1, 22.292814, -1, 0), 0, 0, 0)),
    (it(1, 6, 178, (0, 12.5, 50, 1), 0, 0, 0), it(1, 0, 178, (0, 12.5, 50, 0), 0, 0, 0),
     it(1, 0, 178, (0, 12.5, 50, 0), 0, 0, 0)),
    (it(1, 6, 16, (2.5, 87.77477, 3.3, 45.6), LAT + 100000, LON + 100000, 262.50897),
     it(1, 3, 16, (2, 0, 0, 0), LAT + 100000, LON + 100000, 262.5),
     it(1, 3, 16, (0, 87, 3, 0), LAT + 100000, LON + 100000, 262.5)),
    (it(1, 5, 16, (0, 30, -20, 0), z=800.123), it(1, 0, 16, z=800.1199951171875),
     it(1, 0, 16, (0, 30, 255, 0), z=800.1199951171875)),
    (it(1, 11, 16, (0, 30, 0, 0), z=120.456), it(1, 10, 16, z=120.44999694824219),
     it(1, 10, 16, (0, 30, 0, 0), z=120.44999694824219)),
    (it(1, 6, 17, (0, 0, 80, 7), z=1000), it(1, 3, 17, (0, 0, 80, 0), z=1000),
     it(1, 3, 17, (0, 0, 80, 0), z=1000)),
    (it(1, 6, 17, (0, 0, -80.4, 0), z=1000), it(1, 3, 17, (0, 0, -80, 0), z=1000),
     it(1, 3, 17, (0, 0, -80, 0), z=1000)),
    (it(1, 6, 21, (3, 1, 0, 33), y=LON + 5, z=0), it(1, 3, 21, (3, 0, 0, 1), y=LON + 5, z=0),
     it(1, 3, 21, (3, 0, 0, 1), y=LON + 5, z=0)),
    (it(1, 6, 16, (1, 5, 0, math.nan), z=-5.55555), it(1, 3, 16, (1, 0, 0, 0), z=-5.549999713897705),
     it(1, 3, 16, (0, 5, 0, 0), z=-5.549999713897705)),
]


@pytest.mark.parametrize("sent,copter,plane", SITL_READBACK)
def test_what_sitl_read_back_is_what_each_build_keeps(sent, copter, plane):
    assert diffs(sent, copter, COPTER) == []
    assert diffs(sent, plane, PLANE) == []


def test_the_issue_readback_passes_on_copter():
    """The three differences the issue reported as failures are storage, not errors."""
    sent = [HOME_SENT, it(1, 6, 22, (15, 0, 0, 0), z=100.01197),
            it(2, 2, 178, (1, 22.292814, -1, 0), 0, 0, 0),
            it(3, 6, 16, (0, 87.77477, 0, 0), LAT + 1, LON + 1, 262.50897)]
    got = [HOME_GOT, it(1, 3, 22, (15, 0, 0, 0), z=100.00999450683594),
           it(2, 0, 178, (1, 22.292814, -1, 0), 0, 0, 0),
           it(3, 3, 16, (0, 0, 0, 0), LAT + 1, LON + 1, 262.5)]
    assert compare_mission(sent, got, COPTER) == []
    assert len(compare_exact(sent, got)) >= 3  # the strict comparison that wiped the vehicles


def test_vehicle_type_picks_the_build():
    assert COPTER.build == "copter" and PLANE.build == "plane"
    assert Firmware(M.MAV_AUTOPILOT_ARDUPILOTMEGA, M.MAV_TYPE_VTOL_QUADROTOR).build == "plane"
    assert Firmware(M.MAV_AUTOPILOT_ARDUPILOTMEGA, M.MAV_TYPE_GROUND_ROVER).build == "other"
    assert (COPTER.name, PLANE.name, PX4.name, Firmware().name) == ("ArduCopter", "ArduPlane", "PX4",
                                                                   "generic")


# ------------------------------------------------------ a field that matters and differs ----

@pytest.mark.parametrize("got,field", [
    (it(1, 3, 16, (0, 0, 0, 0), LAT + 1, LON, 262.5), "x"),           # latitude off by 1e-7 deg
    (it(1, 3, 16, (0, 0, 0, 0), LAT, LON - 1, 262.5), "y"),
    (it(1, 3, 16, (0, 0, 0, 0), LAT, LON, 262.48), "z"),              # 2.9 cm: beyond 1 cm
    (it(1, 0, 16, (0, 0, 0, 0), LAT, LON, 262.5), "frame"),           # relative became absolute
    (it(1, 10, 16, (0, 0, 0, 0), LAT, LON, 262.5), "frame"),          # ... or above terrain
    (it(1, 3, 17, (0, 0, 0, 0), LAT, LON, 262.5), "command"),
    (it(1, 3, 16, (5, 0, 0, 0), LAT, LON, 262.5), "param1"),          # hold time Copter keeps
])
def test_copter_field_that_matters_fails(got, field):
    sent = it(1, 6, 16, (0, 87.77, 0, 0), LAT, LON, 262.50897)
    out = compare_mission(*pair(sent, got), COPTER)
    assert [d.field for d in out] == [field], out
    assert str(out[0]).startswith(f"seq 1: {field} ")


def test_plane_keeps_acceptance_radius_so_losing_it_fails():
    sent = it(1, 6, 16, (0, 87.77477, 0, 0), z=300)
    assert diffs(sent, it(1, 3, 16, (0, 87, 0, 0), z=300), PLANE) == []
    out = diffs(sent, it(1, 3, 16, (0, 0, 0, 0), z=300), PLANE)  # the Copter form on a Plane
    assert out == ["seq 1: param2 87.77477 != 0 (keeps 87)"] or out[0].startswith("seq 1: param2")


def test_loiter_direction_and_land_yaw_sign_matter():
    sent = it(1, 6, 17, (0, 0, -80, 0), z=1000)
    assert [d.field for d in compare_mission(*pair(sent, it(1, 3, 17, (0, 0, 80, 0), z=1000)),
                                              COPTER)] == ["param3"]
    land = it(1, 6, 21, (0, 0, 0, -1))
    assert diffs(land, it(1, 3, 21, (0, 0, 0, -1)), COPTER) == []
    assert [d.field for d in compare_mission(*pair(land, it(1, 3, 21, (0, 0, 0, 1))), COPTER)] == \
        ["param4"]


def test_change_speed_value_matters_its_frame_does_not():
    sent = it(1, 2, 178, (1, 22.292814, -1, 0), 0, 0, 0)
    assert diffs(sent, it(1, 0, 178, (1, 22.292814, -1, 0), 0, 0, 0), PLANE) == []
    assert [d.field for d in compare_mission(*pair(sent, it(1, 0, 178, (1, 20, -1, 0), 0, 0, 0)),
                                              PLANE)] == ["param2"]


def test_home_is_not_compared_but_the_count_is():
    sent = [HOME_SENT, it(1, 6, 22, z=50)]
    got = [it(0, 0, 16, x=1, y=2, z=3), it(1, 3, 22, z=50)]
    assert compare_mission(sent, got, COPTER) == []
    out = compare_mission(sent, got[:1], COPTER)
    assert len(out) == 1 and str(out[0]) == "vehicle holds 1 items, 2 uploaded"
    assert compare_mission([], [], COPTER) == []


def test_exactly_as_sent_is_always_held():
    """A vehicle that keeps more than ArduPilot stores (a simulator) holds the mission too."""
    sent = it(1, 6, 16, (2.5, 87.77477, 3.3, 45.6), z=262.50897)
    assert diffs(sent, sent, COPTER) == [] and diffs(sent, sent, PLANE) == []


def test_px4_and_generic_are_strict_except_current():
    sent = [it(0, 6, 16, (0, 2, 0, math.nan), z=50), it(1, 6, 16, (0, 87.77477, 0, 0), z=60)]
    same = [MissionItem(**{**sent[0].__dict__, "current": 1}), sent[1]]
    assert compare_mission(sent, same, PX4) == []
    rounded = [sent[0], it(1, 6, 16, (0, 87, 0, 0), z=60)]
    assert [d.field for d in compare_mission(sent, rounded, PX4)] == ["param2"]
    assert [d.field for d in compare_mission(sent, [sent[0], it(1, 3, 16, (0, 87.77477, 0, 0),
                                                                 z=60)], PX4)] == ["frame"]
    assert [d.field for d in compare_exact(sent, same, compare_current=True)] == ["current"]


def test_summary_counts_and_keeps_the_first_three():
    sent = [HOME_SENT] + [it(i, 6, 16, z=10) for i in range(1, 6)]
    got = [HOME_GOT] + [it(i, 6, 16, z=20) for i in range(1, 6)]
    out = compare_mission(sent, got, COPTER)
    assert len(out) == 5
    line = summary(out)
    assert line.startswith("5 differences: seq 1: z 10 != 20") and line.endswith("(+2 more)")
    assert summary([]) == "no differences"


def test_expected_item_is_ardupilots_stored_form():
    e = expected_item(it(2, 2, 178, (1, 20, -1, 7), 5, 6, 7), COPTER, 2)
    assert (e.item.frame, e.item.x, e.item.y, e.item.z, e.item.param4) == (0, 0, 0, 0.0, 0.0)
    assert "current" in e.ignored and "frame" not in e.ignored
    assert "home" in expected_item(HOME_SENT, COPTER, 0).ignored["x"]


@pytest.mark.parametrize("fw", [COPTER, PLANE])
def test_mission_planners_rtl_line_verifies(fw):
    """Issue 22: ``4 0 3 20 0 0 0 0 0 0 0 1`` (Mission Planner's RTL, frame 3) is stored without
    a location and downloaded with frame 0: held, not "frame 6 != 0"."""
    text = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.363261\t149.165230\t584\t1\n" \
           "1\t0\t3\t22\t0\t0\t0\t0\t-35.36\t149.16\t30\t1\n4\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1\n"
    sent = list(parse_waypoints(text.replace("\n4\t", "\n2\t")).items)
    got = [HOME_GOT, it(1, 3, 22, x=-353600000, y=1491600000, z=30), it(2, 0, 20, x=0, y=0, z=0)]
    assert compare_mission(sent, got, fw) == []
    assert [d.field for d in compare_mission(sent, got[:2] + [it(2, 0, 21, x=0, y=0)], fw)] == ["command"]


def test_loiter_time_keeps_the_sign_of_param3_and_vtol_land_only_param1():
    sent = it(1, 6, 19, (30, 0, -70, 1), z=60)
    assert diffs(sent, it(1, 3, 19, (30, 0, -1, 1), z=60), COPTER) == []
    assert [d.field for d in compare_mission(*pair(sent, it(1, 3, 19, (30, 0, 1, 1), z=60)), COPTER)] \
        == ["param3"]
    vtol = it(1, 6, M.MAV_CMD_NAV_VTOL_LAND, (2, 3, math.nan, 12), z=0)
    assert diffs(vtol, it(1, 3, M.MAV_CMD_NAV_VTOL_LAND, (2, 0, 0, 0), z=0), PLANE) == []


# ----------------------------------------------------------- altitude sent to ArduPilot ----

def stored_cm(z):
    """ArduPilot's storage: int32(float32(z) * 100.0f), truncated toward zero."""
    return int(np.trunc(np.float32(np.float32(z) * np.float32(100.0))))


@pytest.mark.parametrize("z", [100.01197, 100.01, 262.50897, -5.55555, 0.0, 584.09, 1187.5, 999.999])
def test_wire_altitude_is_stored_as_the_nearest_centimetre(z):
    w = ardupilot_wire_z(z)
    assert stored_cm(w) == round(float(np.float32(z)) * 100)
    assert abs(w - z) < 0.0101


def test_wire_item_only_touches_ardupilot_location_altitudes():
    wp = it(1, 6, 16, z=100.00999450683594)  # 100.01 as ArduPilot reports it: stored as 10000 cm
    assert stored_cm(wp.z) == 10000
    assert wire_item(wp, COPTER).z != wp.z and stored_cm(wire_item(wp, COPTER).z) == 10001
    assert wire_item(wp, PX4) is wp
    speed = it(2, 2, 178, (1, 20, -1, 0), 0, 0, 0.3333)
    assert wire_item(speed, COPTER) is speed
    exact = it(3, 6, 16, z=1000.0)
    assert wire_item(exact, COPTER) is exact  # already stored exactly

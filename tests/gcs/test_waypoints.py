"""Mission files: .waypoints (QGC WPL 110) and .plan round trips, pymavlink interop, malformed files."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav2

from gcs.mission.encoding import command_name
from gcs.mission.items import Mission, MissionItem
from gcs.mission.build import build_missions
from gcs.mission.geodesy import mission_home
from gcs.mission.waypoints import (
    WaypointsFileError, file_frame, format_e7, format_f32, parse_e7, plan_dict,
    read_plan, read_waypoints, waypoints_text, write_plan, write_waypoints,
)

from tests.support.mission_helpers import mavwp_loader

MAV = mav2


@pytest.fixture(scope="module")
def missions(s2, s2_plan):
    return build_missions(s2_plan, s2)


def test_format_e7_is_exact():
    assert format_e7(-353632610) == "-35.3632610"
    assert format_e7(1491652300) == "149.1652300"
    assert format_e7(-1) == "-0.0000001"
    assert format_e7(0) == "0.0000000"
    assert format_e7(1800000000) == "180.0000000"
    for v in (-353632610, 1, -1, 123456789, -1799999999, 900000000):
        assert parse_e7(format_e7(v)) == v
    assert parse_e7("-35.36326105") == -353632610  # half-even on the exact decimal
    assert parse_e7("-35.36326115") == -353632612


def test_format_f32_shortest():
    assert format_f32(30.0) == "30"
    assert format_f32(-1.0) == "-1"
    assert format_f32(np.float32(70.64801)) == "70.64801"
    assert float(np.float32(float(format_f32(0.1)))) == float(np.float32(0.1))


def test_waypoints_text_layout(missions):
    text = waypoints_text(missions[1])
    lines = text.splitlines()
    assert lines[0] == "QGC WPL 110"
    assert len(lines) == len(missions[1]) + 1
    home = lines[1].split("\t")
    assert len(home) == 12
    # home: seq 0, current 1, frame GLOBAL (0) in the file, NAV_WAYPOINT, AMSL altitude of the start
    assert home[:4] == ["0", "1", "0", "16"]
    assert home[8:] == ["-35.3632610", "149.1652300", "584", "1"]
    takeoff = lines[2].split("\t")
    assert takeoff[:4] == ["1", "0", "3", "22"]  # relative frame: GLOBAL_RELATIVE_ALT (3) in the file
    speed = lines[3].split("\t")
    assert speed[:4] == ["2", "0", "2", "178"]


def test_file_round_trip(missions, tmp_path):
    for sysid, m in missions.items():
        p = tmp_path / f"uav{sysid}.waypoints"
        write_waypoints(m, p)
        back = read_waypoints(p)
        assert back == m
        assert back.sysid == sysid


@pytest.mark.parametrize("frame", ["amsl", "terrain"])
def test_file_round_trip_other_frames(s2, s2_plan, tmp_path, frame):
    import dataclasses
    sc = s2.replace(mission=dataclasses.replace(s2.mission, frame=frame, end="land"))
    for sysid, m in build_missions(s2_plan, sc).items():
        p = tmp_path / f"uav{sysid}.waypoints"
        write_waypoints(m, p)
        assert read_waypoints(p) == m


def test_mavwp_loader_reads_our_files(missions, tmp_path, monkeypatch):
    """pymavlink's own loader (what MAVProxy `wp load` uses) yields the same items."""
    for sysid, m in missions.items():
        p = tmp_path / f"uav{sysid}.waypoints"
        write_waypoints(m, p)
        loader = mavwp_loader(monkeypatch)
        assert loader.load(str(p)) == len(m)
        for it, w in zip(m.items, loader.wpoints):
            assert (w.seq, w.current, w.frame, w.command, w.autocontinue) == \
                   (it.seq, it.current, file_frame(it.frame), it.command, it.autocontinue)
            for a, b in ((w.param1, it.param1), (w.param2, it.param2), (w.param3, it.param3),
                         (w.param4, it.param4), (w.z, it.z)):
                assert float(np.float32(a)) == b
            assert round(w.x * 1e7) == it.x and round(w.y * 1e7) == it.y


def test_mavlink2_pack_unpack_round_trip(missions):
    tx = mav2.MAVLink(None, srcSystem=255, srcComponent=190)
    tx.WIRE_PROTOCOL_VERSION = "2.0"
    rx = mav2.MAVLink(None)
    for sysid, m in missions.items():
        for it in m.items:
            msg = it.to_message(tx, sysid)
            buf = msg.pack(tx)
            assert buf[0] == 0xFD  # MAVLink 2 magic
            got = rx.decode(bytearray(buf))
            assert got.get_type() == "MISSION_ITEM_INT"
            assert (got.target_system, got.target_component) == (sysid, 1)
            assert MissionItem.from_message(got) == it


def test_plan_json_structure(s2, s2_plan, missions, tmp_path):
    m = missions[1]
    vp = s2_plan.vehicle(1)
    p = tmp_path / "uav1.plan"
    write_plan(m, p, firmware="ardupilot", home=mission_home(vp, s2), cruise_speed_m_s=vp.speed_m_s)
    doc = json.loads(p.read_text())
    assert doc["fileType"] == "Plan" and doc["version"] == 1
    mi = doc["mission"]
    assert mi["version"] == 2
    assert mi["firmwareType"] == MAV.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert mi["plannedHomePosition"] == [-35.363261, 149.16523, 584.0]
    assert mi["cruiseSpeed"] == pytest.approx(vp.speed_m_s)
    assert mi["globalPlanAltitudeMode"] == 1  # relative
    assert len(mi["items"]) == len(m) - 1  # the home is plannedHomePosition, not an item
    for k, (d, it) in enumerate(zip(mi["items"], m.items[1:]), start=1):
        assert d["type"] == "SimpleItem" and d["doJumpId"] == k and d["command"] == it.command
        assert len(d["params"]) == 7
        assert d["params"][4] == it.x / 1e7 and d["params"][5] == it.y / 1e7 and d["params"][6] == it.z
        if it.frame == MAV.MAV_FRAME_MISSION:
            assert "AltitudeMode" not in d and d["frame"] == 2
        else:
            assert d["AltitudeMode"] == 1 and d["Altitude"] == it.z and d["frame"] == 3
    assert doc["geoFence"]["version"] == 2 and doc["rallyPoints"]["version"] == 2


@pytest.mark.parametrize("firmware", ["ardupilot", "px4"])
def test_plan_round_trip(s2, s2_plan, tmp_path, firmware):
    import dataclasses
    sc = s2.replace(mission=dataclasses.replace(s2.mission, firmware=firmware))
    for sysid, m in build_missions(s2_plan, sc).items():
        home = mission_home(s2_plan.vehicle(sysid), sc)
        p = tmp_path / f"uav{sysid}.plan"
        write_plan(m, p, firmware=firmware, home=home)
        back, h = read_plan(p)
        assert back == m
        assert h == home


def test_plan_needs_home_for_px4(missions):
    m = Mission(1, missions[1].items[1:])
    with pytest.raises(ValueError, match="PX4 mission has no home item"):
        plan_dict(m, firmware="px4")
    with pytest.raises(ValueError, match="starts with its home item"):
        plan_dict(m, firmware="ardupilot")


def test_read_plan_errors(tmp_path):
    p = tmp_path / "x.plan"
    p.write_text("{\n  \"fileType\": \"Plan\",\n  oops\n}")
    with pytest.raises(WaypointsFileError, match=r"x\.plan:3: not valid JSON"):
        read_plan(p)
    p.write_text(json.dumps({"fileType": "Plan", "version": 1, "mission": {
        "version": 2, "plannedHomePosition": [1, 2, 3], "firmwareType": 12,
        "items": [{"type": "ComplexItem"}]}}))
    with pytest.raises(WaypointsFileError, match=r"mission\.items\[0\]: only SimpleItem"):
        read_plan(p)


# ------------------------------------------------------------------------------------ malformed

GOOD = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.3632610\t149.1652300\t584\t1\n" \
       "1\t0\t3\t22\t0\t0\t0\t0\t-35.3632610\t149.1652300\t100\t1\n" \
       "2\t0\t3\t16\t0\t70.6\t0\t0\t-35.3546772\t149.1757071\t450\t1\n"


def corrupt(line_no: int, field: int, value: str) -> str:
    lines = GOOD.splitlines()
    f = lines[line_no - 1].split("\t")
    f[field] = value
    lines[line_no - 1] = "\t".join(f)
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("text, line, what", [
    ("QGC WPL 100\n", 1, "header must be 'QGC WPL 110'"),
    ("", 1, "header must be"),
    ("hello\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", 1, "header"),
    (GOOD.replace("\t1\n1\t0", "\n1\t0", 1), 2, "11 fields, a QGC WPL 110 line has 12"),
    (GOOD + "3\t0\t3\t16\t0\t0\t0\t0\t1\t2\t3\t1\t9\n", 5, "13 fields"),
    (corrupt(3, 4, "abc"), 3, "param1 'abc' is not a number"),
    (corrupt(3, 10, "nan"), 3, "altitude 'nan' is not finite"),
    (corrupt(4, 5, "inf"), 4, "param2 'inf' is not finite"),
    (corrupt(4, 5, "1e39"), 4, "param2 '1e39' is not finite \\(as float32\\)"),
    (corrupt(4, 8, "NaN"), 4, "latitude 'NaN' is not a finite number"),
    (corrupt(4, 9, "x12"), 4, "longitude 'x12' is not a finite number"),
    (corrupt(4, 8, "91.0"), 4, "latitude 91.0 is outside \\[-90, 90\\]"),
    (corrupt(2, 2, "99"), 2, "unknown frame 99"),
    (corrupt(3, 3, "9999"), 3, "unknown command 9999"),
    (corrupt(3, 3, "22.0"), 3, "command '22.0' is not an integer"),
    (corrupt(2, 1, "2"), 2, "current must be 0 or 1"),
    (corrupt(2, 11, "7"), 2, "autocontinue must be 0 or 1"),
    (corrupt(4, 0, "1"), 4, "seq 1 out of order: after seq 1 \\(numbers must increase"),
    (corrupt(2, 0, "1"), 2, "seq 1 out of order: expected 0"),
])
def test_malformed_files_name_the_line(tmp_path, text, line, what):
    p = tmp_path / "uav1.waypoints"
    p.write_text(text)
    with pytest.raises(WaypointsFileError, match=rf"uav1\.waypoints:{line}: {what}") as e:
        read_waypoints(p)
    assert e.value.line == line
    assert "\n" not in str(e.value)


def test_a_gap_in_the_sequence_numbers_is_renumbered_and_said(tmp_path):
    """As MAVProxy's ``wp load`` (ArduPilot's autotest Weathervane mission has 0 1 2 4 5 ...)."""
    p = tmp_path / "uav1.waypoints"
    p.write_text(corrupt(4, 0, "7"))
    m = read_waypoints(p)
    assert [it.seq for it in m.items] == [0, 1, 2]
    assert m.notes == (f"{p}:4: seq 7 read as 2: a gap in the sequence numbers, renumbered in file "
                       "order as MAVProxy does (DO_JUMP targets unchanged)",)
    assert read_waypoints(tmp_path.joinpath("uav1.waypoints")).items == m.items
    p.write_text(GOOD)
    assert read_waypoints(p).notes == ()


def test_ardupilots_own_commands_are_known(tmp_path):
    p = tmp_path / "uav1.waypoints"
    p.write_text(corrupt(3, 3, "218"))
    m = read_waypoints(p)
    assert m.items[1].command == 218  # DO_AUX_FUNCTION, ArduPilot's dialect
    assert command_name(218) == "DO_AUX_FUNCTION" and command_name(83) == "NAV_ALTITUDE_WAIT"


def test_reader_accepts_comments_blank_lines_spaces_crlf(tmp_path):
    p = tmp_path / "mp.waypoints"
    text = GOOD.replace("\n1\t0", "\n# take off\n\n1\t0").replace("\t", " ").replace("\n", "\r\n")
    p.write_bytes(text.encode())
    m = read_waypoints(p, sysid=7)
    assert m.sysid == 7 and len(m) == 3
    assert m.items[1].frame == MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert m.items[2].param2 == float(np.float32(70.6))


def test_binary_and_missing_files(tmp_path):
    p = tmp_path / "b.waypoints"
    p.write_bytes(b"QGC WPL 110\n\xff\xfe\n")
    with pytest.raises(WaypointsFileError, match=r"b\.waypoints:2: not UTF-8"):
        read_waypoints(p)
    with pytest.raises(WaypointsFileError, match=r"nope\.waypoints: no such file"):
        read_waypoints(tmp_path / "nope.waypoints")


def test_writer_refuses_non_finite(missions):
    import dataclasses
    bad = Mission(1, (dataclasses.replace(missions[1].items[0], param4=math.nan),))
    with pytest.raises(ValueError, match="item 0: a param or the altitude is not finite"):
        waypoints_text(bad)

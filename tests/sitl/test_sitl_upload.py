"""`gcs upload / download / clear / setup-signing` against real ArduCopter and ArduPlane SITL.

Oracles of our own, independent of gcs: the mission files are read with pymavlink's mavwp, the
vehicles' missions are downloaded with a raw pymavlink client on SERIAL2 (not the port gcs
uses), and compared with tests/integration/firmware_oracle.py (written from the table of what
SITL reads back, not from gcs.mission.verify).  Skipped with the reason where SITL is absent.
"""
from __future__ import annotations

import json
import os
import shutil
import types
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil, mavwp  # noqa: E402

from gcs.cli import main  # noqa: E402
from sitl_mock.relay import LossyRelay  # noqa: E402

from tests.support.firmware_oracle import ardupilot_diffs  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PLANE_FILES = ROOT / "missions" / "paper_scenario2"
COPTER_FILES = ROOT / "missions" / "paper_scenario2_copter"
KEY = bytes(range(100, 132))
M = mavutil.mavlink
pytestmark = pytest.mark.timeout(900)


# ------------------------------------------------------------------ independent helpers ----

def file_items(path):
    """A .waypoints file read by pymavlink's mavwp, as items with degE7 lat/lon."""
    w = mavwp.MAVWPLoader()
    w.load(str(path))
    out = []
    for i in range(w.count()):
        m = w.wp(i)
        out.append(types.SimpleNamespace(
            seq=i, frame=m.frame, command=m.command, param1=m.param1, param2=m.param2,
            param3=m.param3, param4=m.param4, x=int(round(m.x * 1e7)), y=int(round(m.y * 1e7)),
            z=m.z))
    return out


def raw_download(url, sysid, key=None, tries=8):
    """The vehicle's mission by a plain pymavlink client (MISSION_REQUEST_LIST / _INT / ACK)."""
    conn = mavutil.mavlink_connection(url, source_system=250, source_component=191)
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True)
    try:
        conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)
        count = None
        for _ in range(tries):
            conn.mav.mission_request_list_send(sysid, 1, 0)
            msg = conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=2)
            if msg is not None and msg.get_srcSystem() == sysid:
                count = msg.count
                break
        assert count is not None, f"no MISSION_COUNT from {sysid} on {url}"
        items = []
        for seq in range(count):
            for _ in range(tries):
                conn.mav.mission_request_int_send(sysid, 1, seq, 0)
                msg = conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=2)
                if msg is not None and msg.seq == seq:
                    items.append(msg)
                    break
            else:
                raise AssertionError(f"item {seq} of {sysid} not downloaded")
        conn.mav.mission_ack_send(sysid, 1, 0, 0)
        return items
    finally:
        conn.close()


def wait_home(url, sysid, timeout_s=180.0):
    """Wait (bounded) until ``sysid`` has a home: ArduPilot sets it ~10-20 simulated s after boot,
    and a cleared vehicle without one has no home line to give."""
    import time

    c = mavutil.mavlink_connection(url, source_system=253, source_component=190)
    try:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            c.mav.command_long_send(sysid, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                    M.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
            if c.recv_match(type="HOME_POSITION", blocking=True, timeout=1.0) is not None:
                return
        raise AssertionError(f"vehicle {sysid}: no home within {timeout_s:g} s")
    finally:
        c.close()


def snapshot(src, tmp_path) -> Path:
    """A copy of a mission folder's .waypoints files: the test's own, unchanged while it runs
    (the shared ones may be regenerated meanwhile)."""
    dst = tmp_path / ("src-" + Path(src).name)
    dst.mkdir()
    for f in sorted(Path(src).glob("uav*.waypoints")):
        shutil.copy(f, dst / f.name)
    return dst


def gcs(capsys, *args):
    """Run the CLI in-process with --json; (exit code, JSON document, stderr)."""
    capsys.readouterr()
    code = main([str(a) for a in args] + ["--json", "-q"])
    out, err = capsys.readouterr()
    return code, json.loads(out), err


def connects(fleet, urls=None):
    out = []
    for u in urls or fleet.urls:
        out += ["--connect", u]
    return out


def assert_holds(fleet, files_dir, sysids=(1, 2, 3)):
    for s in sysids:
        sent = file_items(Path(files_dir) / f"uav{s}.waypoints")
        got = raw_download(fleet.by_sysid(s).serial_url(2), s)
        assert len(got) == len(sent), f"UAV {s}: {len(got)} items held, {len(sent)} in the file"
        assert ardupilot_diffs(sent, got) == [], f"UAV {s}"


def assert_verified(code, doc, err, n=3):
    assert code == 0, err
    vs = doc["vehicles"]
    assert len(vs) == n and all(v["ok"] and v["verified"] for v in vs), vs
    assert all(v["holds"] == "new mission (verified)" for v in vs), vs


# ------------------------------------------------------------------------------ tests ----

def _cases():
    return [("copters", COPTER_FILES, []), ("copters", PLANE_FILES, ["--no-limit-check"]),
            ("planes", PLANE_FILES, [])]


@pytest.mark.parametrize("fleet_name,files,extra", _cases(),
                         ids=["copter-copter_missions", "copter-plane_missions", "plane"])
def test_upload_download_reupload_clear(request, capsys, tmp_path, fleet_name, files, extra):
    fleet = request.getfixturevalue(fleet_name)
    for s in (1, 2, 3):  # a freshly booted fleet (this test run alone) may not have a home yet
        wait_home(fleet.by_sysid(s).url, s)  # SERIAL0: SITL opens the others once it is used
    files = snapshot(files, tmp_path)
    code, doc, err = gcs(capsys, "upload", files, *connects(fleet), *extra)
    assert_verified(code, doc, err)
    assert_holds(fleet, files)  # 0 wiped: each holds its file, by an independent download

    # download, then upload the downloaded files again: verified, still the original missions
    dl = tmp_path / "dl"
    code, ddoc, err = gcs(capsys, "download", *connects(fleet), "--sysid", "1,2,3", "--out", dl)
    assert code == 0, err
    code, doc, err = gcs(capsys, "upload", dl, *connects(fleet), "--no-limit-check")
    assert_verified(code, doc, err)
    assert_holds(fleet, files)

    # clear: 0 items (ArduPilot puts its home back as item 0 when it next updates home while
    # disarmed, so 1 item = home only is a cleared vehicle too); the downloaded file still has
    # its home line and loads in mavwp
    code, cdoc, err = gcs(capsys, "clear", *connects(fleet), "--sysid", "1,2,3")
    assert code == 0, err
    for s in (1, 2, 3):
        left = raw_download(fleet.by_sysid(s).serial_url(2), s)
        assert len(left) <= 1 and all(i.seq == 0 and i.command == M.MAV_CMD_NAV_WAYPOINT for i in left)
    empty = tmp_path / "empty"
    code, edoc, err = gcs(capsys, "download", *connects(fleet), "--sysid", "1,2,3", "--out", empty)
    assert code == 0, err
    assert all(v["items"] in (0, 1) and v["home_line"] for v in edoc["vehicles"]), edoc
    for s in (1, 2, 3):
        home = file_items(empty / f"uav{s}.waypoints")
        assert len(home) == 1 and home[0].command == M.MAV_CMD_NAV_WAYPOINT
        v = fleet.by_sysid(s)
        assert abs(home[0].x / 1e7 - v.home[0]) < 1e-4 and abs(home[0].y / 1e7 - v.home[1]) < 1e-4


def test_header_only_file_clears_and_says_so(copters, capsys, tmp_path):
    code, doc, err = gcs(capsys, "upload", snapshot(COPTER_FILES, tmp_path) / "uav1.waypoints",
                         "--connect", copters.urls[0])
    assert code == 0, err
    (tmp_path / "uav1.waypoints").write_text("QGC WPL 110\n")
    code, doc, err = gcs(capsys, "upload", tmp_path / "uav1.waypoints", "--connect", copters.urls[0],
                         "--no-limit-check")
    assert code == 0, err
    v = doc["vehicles"][0]
    assert v["holds"] == "no mission" and "mission was cleared" in v["message"], v
    assert raw_download(copters.by_sysid(1).serial_url(2), 1) == []


@pytest.mark.parametrize("fleet_name,files", [("copters", COPTER_FILES), ("planes", PLANE_FILES)],
                         ids=["copter", "plane"])
def test_upload_through_20_percent_loss_each_way(request, capsys, tmp_path, fleet_name, files):
    fleet = request.getfixturevalue(fleet_name)
    files = snapshot(files, tmp_path)
    code, doc, err = gcs(capsys, "clear", *connects(fleet), "--sysid", "1,2,3")
    assert code == 0, err
    relays = [LossyRelay(u, loss_up=0.2, loss_down=0.2, seed=11 + i).start()
              for i, u in enumerate(fleet.urls)]
    try:
        code, doc, err = gcs(capsys, "upload", files, *connects(fleet, [r.url for r in relays]))
        dropped = [r.stats.dropped for r in relays]
    finally:
        for r in relays:
            r.stop()
    assert all(d["up"] > 0 and d["down"] > 0 for d in dropped), dropped  # loss really happened
    for v in doc["vehicles"]:
        got = raw_download(fleet.by_sysid(v["sysid"]).serial_url(2), v["sysid"])
        sent = file_items(files / f"uav{v['sysid']}.waypoints")
        held = len(got) == len(sent) and ardupilot_diffs(sent, got) == []
        assert v["ok"] == held, v  # success reported exactly when it is true
        if not v["ok"]:
            assert v["holds"] != "new mission (verified)"
    assert_verified(code, doc, err)


def test_signing_setup_then_signed_upload_and_named_errors(sitl_fleet, capsys, tmp_path):
    fleet = sitl_fleet("copter", [1], speedup=10)
    v = fleet.vehicles[0]
    code, doc, err = gcs(capsys, "setup-signing", "--connect", v.url, "--sysid", "1",
                         "--signing-key", KEY.hex())
    assert code == 0, err
    assert doc["vehicles"][0]["result"] == "accepted"

    src = snapshot(COPTER_FILES, tmp_path)
    f = src / "uav1.waypoints"
    code, doc, err = gcs(capsys, "upload", f, "--connect", v.serial_url(1), "--signing-key", KEY.hex())
    assert_verified(code, doc, err, n=1)
    got = raw_download(v.serial_url(2), 1, key=KEY)
    assert ardupilot_diffs(file_items(f), got) == [] and len(got) == len(file_items(f))

    other = src / "uav2.waypoints"
    (tmp_path / "uav1.waypoints").write_bytes(other.read_bytes())
    code, doc, err = gcs(capsys, "upload", tmp_path / "uav1.waypoints", "--connect", v.serial_url(1),
                         "--no-limit-check")
    assert code == 3
    line = err.strip().splitlines()[-1]
    assert "signs its messages and ignores our unsigned ones on this port: give its key with --signing-key" \
        in line, line
    code, doc, err = gcs(capsys, "upload", tmp_path / "uav1.waypoints", "--connect", v.serial_url(1),
                         "--signing-key", bytes(32).hex(), "--no-limit-check")
    assert code == 3
    line = err.strip().splitlines()[-1]
    assert "bad signature: the vehicle signs with another key" in line, line
    assert "[holds: unchanged (not reached)]" in line
    got = raw_download(v.serial_url(2), 1, key=KEY)  # still the first mission
    assert ardupilot_diffs(file_items(f), got) == []


def test_refused_item_leaves_the_previous_mission_restored(copters, capsys, tmp_path):
    """ArduPilot writes items as they arrive: a refused item (altitude beyond its 83 km
    limit: MAV_MISSION_INVALID_PARAM7) leaves a partial mission, which is replaced by the
    previous one and checked by download."""
    src = snapshot(COPTER_FILES, tmp_path)
    prev = src / "uav1.waypoints"
    code, doc, err = gcs(capsys, "upload", prev, "--connect", copters.urls[0])
    assert code == 0, err
    lines = (src / "uav2.waypoints").read_text().splitlines()
    n = len(lines) - 1
    lines.append(f"{n}\t0\t3\t16\t0\t0\t0\t0\t-35.3\t149.2\t90000\t1")
    (tmp_path / "uav1.waypoints").write_text("\n".join(lines) + "\n")
    code, doc, err = gcs(capsys, "upload", tmp_path / "uav1.waypoints", "--connect", copters.urls[0],
                         "--no-limit-check")
    assert code == 3
    v = doc["vehicles"][0]
    assert v["result"] == "invalid" and v["restored"] is True, v
    assert v["holds"] == "previous mission (restored, verified)", v
    assert "[holds: previous mission (restored, verified)]" in err
    got = raw_download(copters.by_sysid(1).serial_url(2), 1)
    assert len(got) == len(file_items(prev)) and ardupilot_diffs(file_items(prev), got) == []


MISSION_PLANNER_RTL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584.000000\t1
1\t0\t3\t22\t15.000000\t0.000000\t0.000000\t0.000000\t-35.361500\t149.165200\t40.000000\t1
2\t0\t3\t16\t0.000000\t0.000000\t0.000000\t0.000000\t-35.359000\t149.168000\t60.000000\t1
3\t0\t3\t16\t0.000000\t0.000000\t0.000000\t0.000000\t-35.362000\t149.171000\t60.000000\t1
4\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1
"""


def test_mission_planners_rtl_line_verifies_on_two_planes(planes, capsys, tmp_path):
    """Issue 22: the RTL line as Mission Planner writes it (frame 3) is stored by ArduPlane
    without a location (downloaded with frame 0): verified, not refused and rolled back."""
    for s in (1, 2):
        wait_home(planes.by_sysid(s).url, s)
        (tmp_path / f"uav{s}.waypoints").write_text(MISSION_PLANNER_RTL)
    code, doc, err = gcs(capsys, "upload", tmp_path, *connects(planes, planes.urls[:2]))
    assert_verified(code, doc, err, n=2)
    assert_holds(planes, tmp_path, sysids=(1, 2))

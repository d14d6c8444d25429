"""Every input of the ``gcs`` command goes through its validation layer: one line naming the file
and key (or option), exit 2, nothing written, ``--json`` one document (the issue-12 cases)."""
from __future__ import annotations

import json

import pytest

from tests.support.cli_helpers import REPO, error_line, run

GOLDEN = REPO / "missions" / "paper_scenario2"
SCENARIO = REPO / "missions" / "paper_scenario2.toml"
DEAD = "udpout:127.0.0.1:9"  # nothing is sent: the input is refused first


@pytest.mark.parametrize("argv", [
    ["plan", SCENARIO, "--no-pictures"],
    ["export", GOLDEN / "plan.json", "--scenario", SCENARIO],
    ["download", "--connect", DEAD, "--sysid", "1"],
    ["demo"],
    ["replay", SCENARIO, "--mock"],
])
def test_out_an_existing_file_is_bad_input_before_anything_runs(tmp_path, capsys, argv):
    f = tmp_path / "afile"
    f.write_text("keep me\n")
    code, out, err = run(capsys, *argv, "--out", f)
    assert code == 2
    assert f"argument --out: {f}: is a file, expected a folder" in error_line(err)
    assert f.read_text() == "keep me\n" and sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


@pytest.mark.parametrize("col, value, expect", [
    (4, 91.0, "latitude (params[4]) must be a number in [-90, 90] deg, got 91.0"),
    (5, 181.0, "longitude (params[5]) must be a number in [-180, 180] deg, got 181.0"),
    (4, None, "latitude (params[4]) must be a number in [-90, 90] deg, got None"),
    (6, 1e40, "params[6]: 1e+40 does not fit a float32"),
])
def test_upload_of_a_plan_with_a_bad_position_is_refused(tmp_path, capsys, col, value, expect):
    """The issue's .plan cases: they reached the vehicle and were 'accepted and verified'."""
    doc = json.loads((GOLDEN / "uav1.plan").read_text())
    k = next(i for i, d in enumerate(doc["mission"]["items"]) if d["frame"] != 2)
    doc["mission"]["items"][k]["params"][col] = value
    f = tmp_path / "uav1.plan"
    f.write_text(json.dumps(doc))
    code, out, err = run(capsys, "upload", f, "--connect", DEAD, "--no-limit-check", "--json")
    assert code == 2
    line = error_line(err)
    assert str(f) in line and f"mission.items[{k}]" in line and expect in line
    assert json.loads(out)["exit_code"] == 2


def test_upload_of_a_located_item_with_a_null_latitude_in_the_mission_frame_is_refused(tmp_path, capsys):
    """Issue 22: a NAV_WAYPOINT in frame 2 (MAV_FRAME_MISSION) with latitude null was read as
    latitude 0 and uploaded "verified": a located command (MAVLink's hasLocation) needs its
    position whatever its frame."""
    doc = json.loads((GOLDEN / "uav1.plan").read_text())
    k = next(i for i, d in enumerate(doc["mission"]["items"]) if d["command"] == 16)
    doc["mission"]["items"][k]["frame"] = 2
    doc["mission"]["items"][k]["params"][4] = None
    f = tmp_path / "uav1.plan"
    f.write_text(json.dumps(doc))
    code, out, err = run(capsys, "upload", f, "--connect", DEAD, "--no-limit-check")
    assert code == 2
    assert error_line(err) == (f"gcs upload: error: {f}: mission.items[{k}]: latitude (params[4]) must "
                               "be a number in [-90, 90] deg, got None")


def test_export_with_a_scenario_option_naming_no_file_writes_nothing(tmp_path, capsys):
    """Issue 22: ``gcs export SCENARIO --scenario MISSING`` ignored the option, exit 0."""
    out_dir = tmp_path / "out"
    code, out, err = run(capsys, "export", REPO / "missions" / "low_ceiling.toml", "--scenario",
                         tmp_path / "missing.toml", "--out", out_dir)
    assert code == 2
    assert error_line(err) == f"gcs export: error: {tmp_path / 'missing.toml'}: no such file (--scenario)"
    assert not out_dir.exists()
    code, out, err = run(capsys, "export", REPO / "missions" / "low_ceiling.toml", "--scenario", SCENARIO,
                         "--out", out_dir)
    assert code == 2 and "is a scenario already" in error_line(err) and not out_dir.exists()


def test_a_plan_json_path_a_billion_km_away_is_one_line_not_a_memory_error(tmp_path, capsys):
    """Issue 22: a path point at 1e9 km was sampled every 10 m (1 TiB): MemoryError, exit 4."""
    doc = json.loads((GOLDEN / "plan.json").read_text())
    p = doc["vehicles"][0]["path_km"]
    p[3] = [1e9, 1e9, p[3][2]]
    f = tmp_path / "plan.json"
    f.write_text(json.dumps(doc))
    code, out, err = run(capsys, "export", f, "--scenario", SCENARIO, "--out", tmp_path / "out")
    assert code == 2
    line = error_line(err)
    assert line.startswith(f"gcs export: error: {f}: says success but UAV 1: path point 3 (1e+09, 1e+09,")
    assert "is outside the airspace x 0..20, y 0..20" in line and not (tmp_path / "out").exists()


def test_plan_json_unknown_key_names_the_nearest_and_writes_nothing(tmp_path, capsys):
    doc = json.loads((GOLDEN / "plan.json").read_text())
    doc["vehicles"][0]["speed"] = doc["vehicles"][0].pop("speed_m_s")
    f = tmp_path / "plan.json"
    f.write_text(json.dumps(doc))
    code, out, err = run(capsys, "export", f, "--scenario", SCENARIO, "--out", tmp_path / "out")
    assert code == 2
    assert error_line(err) == (f"gcs export: error: {f}: vehicles[0]: unknown key 'speed' "
                               "(did you mean 'speed_m_s'?)")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name, data", [("s.toml", b"\x80\x81name = 1\n"), ("plan.json", b"\xff\xfe{}"),
                                        ("uav1.waypoints", b"QGC WPL 110\n\x80\n"), ("uav1.plan", b"\xc3\x28")])
def test_non_utf8_files_name_the_file(tmp_path, capsys, name, data):
    f = tmp_path / name
    f.write_bytes(data)
    if name.endswith(".toml"):
        argv = ["plan", f, "--out", tmp_path / "out"]
    elif name == "plan.json":
        argv = ["export", f, "--scenario", SCENARIO, "--out", tmp_path / "out"]
    else:
        argv = ["upload", f, "--connect", DEAD]
    code, out, err = run(capsys, *argv)
    assert code == 2
    line = error_line(err)
    assert str(f) in line and "UTF-8" in line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("url, expect", [
    ("udpout::14550", "expected udpout:HOST:PORT with a host and a port 1-65535"),
    ("tcp:127.0.0.1:70000", "a port 1-65535"),
    ("/dev/ttyUSB0,", "baud rate '' is not a positive number"),
    ("/dev/ttyUSB0,0", "baud rate '0' is not a positive number"),
])
def test_bad_connection_strings_are_bad_input(capsys, url, expect):
    code, out, err = run(capsys, "upload", GOLDEN, "--connect", url)
    assert code == 2 and f"--connect {url}: " in error_line(err) and expect in error_line(err)


def test_key_file_naming_a_file_is_bad_input(tmp_path, capsys):
    """A key file holding a path (here its own) was followed, recursing to an internal error."""
    k = tmp_path / "key"
    k.write_text(str(k))
    code, out, err = run(capsys, "upload", GOLDEN, "--connect", DEAD, "--signing-key", k)
    assert code == 2
    assert f"--signing-key: signing key file {k}: must hold 32 raw bytes or 64 hex digits" in error_line(err)


def test_replay_bad_connect_is_refused_before_planning(tmp_path, capsys):
    """replay checked --connect only after planning and writing plan.json."""
    code, out, err = run(capsys, "replay", SCENARIO, "--connect", "udpout::5", "--out", tmp_path / "out")
    assert code == 2 and "--connect udpout::5: expected udpout:HOST:PORT" in error_line(err)
    assert not (tmp_path / "out").exists()

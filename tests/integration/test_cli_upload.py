"""gcs upload / download / clear / fly end to end against mock vehicles on 127.0.0.1."""
from __future__ import annotations


import pytest

from gcs.mission.waypoints import read_waypoints
from sitl_mock import MockFleet

from tests.support.cli_helpers import SCENARIO2, error_line, run, run_json, run_subprocess
from tests.support.firmware_oracle import ardupilot_diffs

KEY = "42" * 32


@pytest.fixture(scope="module")
def mission_dir(tmp_path_factory):
    """paper scenario 2 exported by ``gcs export`` (uav1..3 .waypoints and .plan)."""
    from gcs.cli import main

    out = tmp_path_factory.mktemp("missions")
    assert main(["export", str(SCENARIO2), "--format", "waypoints,plan", "--out", str(out), "--quiet"]) == 0
    return out


def _stored(fleet, sysid):
    return fleet.mission(sysid)


def test_upload_dir_download_clear(mission_dir, tmp_path, capsys):
    with MockFleet(sysids=(1, 2, 3)) as fleet:
        url = fleet.urls[1]
        code, doc, err = run_json(capsys, "upload", mission_dir, "--connect", url)
        assert code == 0, err
        assert [v["sysid"] for v in doc["vehicles"]] == [1, 2, 3]
        assert all(v["result"] == "accepted" and v["verified"] for v in doc["vehicles"])
        for s in (1, 2, 3):
            sent = read_waypoints(mission_dir / f"uav{s}.waypoints")
            got = _stored(fleet, s)
            assert len(got) == len(sent)
            assert [(i.command, i.x, i.y) for i in got] == [(i.command, i.x, i.y) for i in sent.items]

        code, out, err = run(capsys, "download", "--connect", url, "--out", tmp_path)  # sysids discovered
        assert code == 0, err
        assert "accepted" in out
        for s in (1, 2, 3):
            a = read_waypoints(tmp_path / f"uav{s}.waypoints")
            b = read_waypoints(mission_dir / f"uav{s}.waypoints")
            # ArduPilot reports its own home as item 0 (the mock's default home), the rest as it
            # stores them (altitudes in whole cm, per-command params); then, clear the vehicle too
            assert ardupilot_diffs(b.items, a.items) == []

        code, out, err = run(capsys, "clear", "--connect", url, "--sysid", "2,3")
        assert code == 0, err
        assert out.count("mission cleared") == 2
        assert len(_stored(fleet, 1)) == len(read_waypoints(mission_dir / "uav1.waypoints"))
        assert len(_stored(fleet, 2)) <= 1 and len(_stored(fleet, 3)) <= 1  # ArduPilot keeps home


def test_upload_plan_files_one_port_per_vehicle_with_signing(mission_dir, capsys):
    with MockFleet(sysids=(1, 2), port_per_vehicle=True, signing_key=KEY, personality="px4") as fleet:
        files = [mission_dir / "uav1.plan", mission_dir / "uav2.plan"]
        code, out, err = run(capsys, "upload", *files, "--connect", fleet.urls[1], "--connect", fleet.urls[2],
                             "--signing-key", KEY)
        assert code == 0, err
        assert out.count("accepted") >= 2
        assert fleet.rejected(1)["unsigned"] == 0
        assert len(fleet.mission(2)) > 0


def test_upload_wrong_signing_key_is_refused(mission_dir, tmp_path, capsys):
    keyfile = tmp_path / "key"
    keyfile.write_text("17" * 32)
    with MockFleet(sysids=(1,), signing_key=KEY) as fleet:
        code, out, err = run(capsys, "upload", mission_dir / "uav1.waypoints", "--connect", fleet.urls[1],
                             "--signing-key", keyfile)
        assert code == 3
        # named as a signing problem, not as a missing vehicle
        assert error_line(err) == ("gcs upload: error: upload failed: UAV 1: signing error: bad signature: the "
                                   "vehicle signs with another key (the signed frames of system 1 do not verify "
                                   "with our key) [holds: unchanged (not reached)]")
        assert fleet.mission(1) == []
        assert fleet.rejected(1)["bad_signature"] > 0


def test_bad_signing_key(mission_dir, capsys):
    code, out, err = run(capsys, "upload", mission_dir, "--connect", "udpout:127.0.0.1:9", "--signing-key", "abc")
    assert code == 2
    assert error_line(err).startswith("gcs upload: error: --signing-key: signing key must be 32 bytes")


def test_upload_unreachable_vehicle_is_bounded(mission_dir, capsys):
    with MockFleet(sysids=(1,)) as fleet:  # the port of a fleet that has just stopped: nobody listens
        url = fleet.urls[1]
    code, doc, err = run_json(capsys, "upload", mission_dir / "uav1.waypoints", "--connect", url, "--timeout", "1")
    assert code == 3
    port = url.rpartition(":")[2]
    assert error_line(err) == ("gcs upload: error: upload failed: UAV 1: no vehicle: no HEARTBEAT from system 1 "
                               f"within 1 s [holds: unchanged (not reached)]; no HEARTBEAT within 1 s on {url} "
                               f"(heard nothing); {url} sends first: the vehicle must listen there; if it sends to "
                               f"us, use udpin:0.0.0.0:{port}")
    assert doc["exit_code"] == 3 and doc["vehicles"][0]["result"] == "no vehicle"


def test_upload_rejected_capacity_too_small_keeps_previous(mission_dir, capsys):
    with MockFleet(sysids=(1, 2, 3), capacity=10) as fleet:
        old = [{"seq": 0, "frame": 0, "command": 16, "current": 1, "autocontinue": 1, "param1": 0, "param2": 0,
                "param3": 0, "param4": 0, "x": -353632610, "y": 1491652300, "z": 584.0, "mission_type": 0}]
        fleet.set_mission(2, old)
        code, out, err = run(capsys, "upload", mission_dir / "uav2.waypoints", "--connect", fleet.urls[2])
        assert code == 3
        assert error_line(err) == ("gcs upload: error: upload failed: UAV 2: no space: vehicle answered no space "
                                   "(MAV_MISSION_NO_SPACE); the vehicle kept its previous mission [holds: previous mission (kept)]")
        assert "no space" in out
        assert len(fleet.mission(2)) == 1 and fleet.mission(2)[0].x == -353632610


def test_upload_bad_input(mission_dir, tmp_path, capsys):
    code, out, err = run(capsys, "upload", tmp_path / "none", "--connect", "udpout:127.0.0.1:9")
    assert code == 2
    assert error_line(err) == f"gcs upload: error: {tmp_path / 'none'}: no such file or folder"
    bad = tmp_path / "uav1.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tnope\t149.1\t584\t1\n")
    code, out, err = run(capsys, "upload", bad, "--connect", "udpout:127.0.0.1:9")
    assert code == 2
    assert error_line(err).startswith(f"gcs upload: error: {bad}:2: ")
    code, out, err = run(capsys, "upload", mission_dir, "--connect", "udpout:127.0.0.1:9",
                         "--connect", "udpout:127.0.0.1:10")
    assert code == 2
    assert error_line(err) == ("gcs upload: error: 2 --connect URLs for 3 vehicles (1, 2, 3): give one URL, "
                               "or one per vehicle in sysid order")
    code, out, err = run(capsys, "upload", mission_dir, "--connect", "udpout:localhost")
    assert code == 2
    assert error_line(err) == ("gcs upload: error: --connect udpout:localhost: expected udpout:HOST:PORT with a "
                               "host and a port 1-65535, e.g. udpout:127.0.0.1:14550 (or MAVSDK's udp://:14540, "
                               "tcp://HOST:PORT)")
    code, out, err = run(capsys, "upload", mission_dir)
    assert code == 2
    assert error_line(err) == ("gcs upload: error: the following arguments are required: --connect "
                               "(see 'gcs upload --help')")


def test_download_clear_nobody_there(capsys):
    with MockFleet(sysids=(1,)) as fleet:
        url = fleet.urls[1]
    code, out, err = run(capsys, "download", "--connect", url, "--timeout", "0.5")
    assert code == 3
    assert error_line(err) == (f"gcs download: error: no HEARTBEAT within 0.5 s on {url} (heard nothing); {url} "
                               "sends first: the vehicle must listen there; if it sends to us, use "
                               f"udpin:0.0.0.0:{url.rpartition(':')[2]}")
    code, out, err = run(capsys, "clear", "--connect", url, "--sysid", "4", "--timeout", "0.5")
    assert code == 3
    assert error_line(err) == "gcs clear: error: clear failed: UAV 4: no vehicle: no HEARTBEAT from system 4 within 0.5 s"


def test_fly_plans_exports_uploads(tmp_path, capsys):
    with MockFleet(sysids=(1, 2, 3)) as fleet:
        code, doc, err = run_json(capsys, "fly", SCENARIO2, "--connect", fleet.urls[1], "--out", tmp_path)
        assert code == 0, err
        assert doc["plan"]["success"] and all(v["verified"] for v in doc["vehicles"])
        for s in (1, 2, 3):
            assert len(fleet.mission(s)) == len(read_waypoints(tmp_path / f"uav{s}.waypoints"))
        assert (tmp_path / "plan.json").exists() and (tmp_path / "plan.geojson").exists()


def test_fly_stops_before_upload_when_a_check_fails(tmp_path, capsys):
    """A limit only the mission builder knows (at most 10 items; the plan needs more) stops fly before upload."""
    sc = tmp_path / "few_items.toml"
    sc.write_text(SCENARIO2.read_text().replace("takeoff_alt_m = 100.0", "takeoff_alt_m = 100.0\nmax_items = 10"))
    with MockFleet(sysids=(1, 2, 3)) as fleet:
        code, out, err = run(capsys, "fly", sc, "--connect", fleet.urls[1], "--out", tmp_path / "o")
        assert code == 1
        line = error_line(err)
        assert line.startswith("gcs fly: error: mission check failed, nothing uploaded: vehicle ")
        assert "more than [mission] max_items = 10" in line
        assert all(fleet.mission(s) == [] for s in (1, 2, 3))
        assert fleet.stats(1)["received"] == 0


def test_fly_via_subprocess_unreachable(tmp_path):
    with MockFleet(sysids=(1,)) as fleet:
        url = fleet.urls[1]
    r = run_subprocess("fly", SCENARIO2, "--connect", url, "--out", tmp_path, "--timeout", "1", "--quiet")
    assert r.returncode == 3
    nobody = " [holds: unchanged (not reached)]"
    assert error_line(r.stderr) == ("gcs fly: error: upload failed: UAV 1: no vehicle: no HEARTBEAT from system 1 "
                                    f"within 1 s{nobody}; UAV 2: no vehicle: no HEARTBEAT from system 2 within 1 s"
                                    f"{nobody}; UAV 3: no vehicle: no HEARTBEAT from system 3 within 1 s{nobody}; "
                                    f"no HEARTBEAT within 1 s on {url} (heard nothing); {url} sends first: the vehicle "
                                    f"must listen there; if it sends to us, use udpin:0.0.0.0:{url.rpartition(':')[2]}")
    assert "UAV" in r.stdout  # the plan table was printed before the upload was tried


def test_setup_signing_then_signed_port_needs_the_key(mission_dir, tmp_path, capsys):
    key = bytes(range(7, 39)).hex()
    with MockFleet(sysids=(1,), serial_ports=1) as fleet:
        code, doc, err = run_json(capsys, "setup-signing", "--connect", fleet.urls[1], "--sysid", "1",
                                  "--signing-key", key)
        assert code == 0, err
        assert doc["vehicles"][0]["result"] == "accepted"
        signed_port = fleet.serial_url(1, 1)
        code, doc, err = run_json(capsys, "upload", mission_dir / "uav1.waypoints", "--connect", signed_port,
                                  "--signing-key", key, "--no-limit-check")
        assert code == 0, err
        assert doc["vehicles"][0]["holds"] == "new mission (verified)"
        code, out, err = run(capsys, "upload", mission_dir / "uav1.waypoints", "--connect", signed_port,
                             "--no-limit-check")
        assert code == 3
        assert "signs its messages and ignores our unsigned ones on this port" in error_line(err)
        code, out, err = run(capsys, "setup-signing", "--connect", fleet.urls[1], "--sysid", "1")
        assert code == 2 and "--signing-key: give the key to install" in error_line(err)

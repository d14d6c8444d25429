"""The operator's commands on mock vehicles over one link: gcs arm / mode / loiter / resume / rtl /
land / disarm / status, one line per vehicle, each confirmed by the vehicle; exit code by
outcome; a vehicle that refuses (a plane has no LAND, disarming in the air); a link with no
vehicle on it names what it heard and the udpin / udpout hint; MAVSDK's URLs; --version.  What
the vehicles did is read back by an independent pymavlink reader (tests.integration.test_cli_stops)."""
from __future__ import annotations

import pytest

from sitl_mock import MockFleet

from tests.integration.test_cli_stops import modes_seen
from tests.support.cli_helpers import error_line, run, run_json

SPEEDUP = 50


@pytest.fixture(scope="module")
def fleet():
    """Two ArduCopters and an ArduPlane (sysids 1-3) on one port, on the ground, disarmed."""
    with MockFleet(sysids=(1, 2, 3), vehicle={1: "copter", 2: "copter", 3: "plane"}, speedup=SPEEDUP) as f:
        yield f


def _lines(out, n):
    lines = [ln for ln in out.splitlines() if ln.startswith("UAV ")]
    assert len(lines) == n, out
    return lines


def test_fleet_commands_each_confirmed_one_line_per_vehicle(fleet, capsys):
    url = fleet.urls[1]
    code, out, err = run(capsys, "arm", "--connect", url)
    assert code == 0, err
    for ln in _lines(out, 3):
        assert "armed (arm confirmed by HEARTBEAT in" in ln and "now mode" in ln and ", armed," in ln
    assert {s: a for s, (_, a) in modes_seen(url, [1, 2, 3]).items()} == {1: True, 2: True, 3: True}
    code, out, err = run(capsys, "mode", "guided", "--connect", url, "--sysid", "1,2")
    assert code == 0, err
    assert all("mode GUIDED confirmed by HEARTBEAT" in ln for ln in _lines(out, 2))
    code, doc, err = run_json(capsys, "land", "--connect", url)
    assert code == 3 and doc["ok"] is False
    got = {v["sysid"]: v["result"] for v in doc["vehicles"]}
    assert got == {1: "ok", 2: "ok", 3: "refused"}
    assert "no LAND mode" in doc["vehicles"][2]["message"]
    assert error_line(err) == "gcs land: error: land: 1 of 3 vehicle(s) not confirmed: UAV 3 refused"
    assert {s: m for s, (m, _) in modes_seen(url, [1, 2]).items()} == {1: "LAND", 2: "LAND"}
    for cmd, mode in (("loiter", "LOITER"), ("resume", "AUTO"), ("rtl", "RTL")):
        code, out, err = run(capsys, cmd, "--connect", url, "--sysid", "3")
        assert code == 0, err
        assert f"mode {mode} confirmed by HEARTBEAT" in _lines(out, 1)[0]
    assert modes_seen(url, [3])[3] == ("RTL", True)
    code, out, err = run(capsys, "disarm", "--connect", url.replace("udpout:", "udpout://"), "--sysid", "1,2")
    assert code == 0, err  # (MAVSDK's form of the URL)
    assert all("disarmed (disarm confirmed by HEARTBEAT" in ln for ln in _lines(out, 2))
    code, out, err = run(capsys, "disarm", "--connect", url, "--sysid", "3", "--force")
    assert code == 0, err
    assert {s: a for s, (_, a) in modes_seen(url, [1, 2, 3]).items()} == {1: False, 2: False, 3: False}


def test_status_once_and_an_unknown_mode(fleet, capsys):
    url = fleet.urls[1]
    code, doc, err = run_json(capsys, "status", "--connect", url)
    assert code == 0, err
    assert [v["sysid"] for v in doc["vehicles"]] == [1, 2, 3]
    assert {v["kind"] for v in doc["vehicles"]} == {"copter", "plane"}
    assert all(v["lat_deg"] is not None and v["item"] is not None and v["link_pct"] for v in doc["vehicles"])
    code, out, err = run(capsys, "status", "--connect", url)
    assert code == 0 and out.splitlines()[0].split()[:4] == ["UAV", "type", "mode", "armed"]
    code, out, err = run(capsys, "mode", "warp", "--connect", url, "--sysid", "3")
    assert code == 3 and "no mode WARP for a plane (ACRO, AUTO" in out


def test_no_heartbeat_names_what_was_heard_and_the_way_round(fleet, capsys):
    code, out, err = run(capsys, "rtl", "--connect", fleet.urls[1], "--sysid", "7", "--timeout", "1.5")
    assert code == 3
    line = error_line(err)
    assert "no HEARTBEAT within 1.5 s on " in line and "heard sysid(s) 1, 2, 3 instead" in line
    assert "use udpin:0.0.0.0:" in line
    code, out, err = run(capsys, "status", "--connect", "udp://:1", "--timeout", "0.2")
    assert code == 3 and "udpin:0.0.0.0:1 waits for the vehicle to send to this port" in error_line(err)


def test_version(capsys):
    code, out, err = run(capsys, "--version")
    assert code == 0 and out.startswith("gcs (mmaco-gcs) ") and "pymavlink" in out

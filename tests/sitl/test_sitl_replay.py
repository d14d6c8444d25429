"""``gcs replay --connect`` and ``gcs sitl`` on real ArduPilot SITL (skipped with the reason where
the binaries are absent).

Each replay boots three vehicles at the plan's homes, runs the whole command (plan, limit check,
verified upload, home check, arming, common start, flight, the five checks) and asserts what a
user relies on: exit 0, every check passed on the real tracks, the tracks on disk.  The speed-up
is what three instances sustain on a 2-core machine (measured: 20x holds for planes and copters).
"""
from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from gcs.app.inputs import load_scenario
from gcs.app.planning import run_plan
from gcs.app.sitl import SitlFleet, plan_homes

from tests.support.sitl_builds import need_sitl

REPO = Path(__file__).resolve().parents[2]
SPEEDUP = float(os.environ.get("SITL_REPLAY_SPEEDUP", "20"))
CHECKS = {"terrain_clearance", "z_max", "separation", "arrival_spread", "path_deviation"}
MAV = mavutil.mavlink


def _gcs(*argv, timeout=900):
    env = dict(os.environ, GCS_PROGRESS="never")
    return subprocess.run([sys.executable, "-m", "gcs", *map(str, argv)], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=REPO)


def _homes(scenario_file):
    scenario = load_scenario(REPO / "missions" / scenario_file)
    plan = run_plan(scenario)
    homes = plan_homes(plan, scenario)
    return [homes[s] for s in sorted(homes)], plan


def _replay(kind, scenario_file, tmp_path):
    need_sitl(kind)
    homes, plan = _homes(scenario_file)
    with SitlFleet(kind, [1, 2, 3], homes=homes, speedup=SPEEDUP) as fleet:
        argv = ["replay", f"missions/{scenario_file}", "--out", tmp_path, "--speedup", SPEEDUP, "--json"]
        for u in fleet.urls:
            argv += ["--connect", u]
        t = time.monotonic()
        got = _gcs(*argv)
        wall = time.monotonic() - t
    doc = json.loads(got.stdout)
    checks = {c["name"]: c for c in doc["replay"]["checks"]} if "replay" in doc else {}
    # the figures the README quotes, printed for the record (pytest -s shows them)
    print(f"\n{kind} {scenario_file} at {SPEEDUP:g}x: wall {wall:.0f} s, measured speed-up "
          f"{doc.get('replay', {}).get('speedup')}")
    for c in checks.values():
        print(f"  {c['name']}: {c['detail']}")
    assert got.returncode == 0, got.stderr
    assert set(checks) == CHECKS and all(c["ok"] for c in checks.values()), checks
    for vp in plan.vehicles:
        rows = list(csv.reader(open(tmp_path / f"track_uav{vp.sysid}.csv")))
        assert len(rows) > 200  # a real flight's telemetry, at 4 Hz of vehicle time
        assert float(rows[-1][0]) >= doc["replay"]["arrivals_s"][str(vp.sysid)]
    return doc


@pytest.mark.timeout(900)  # a whole flight: ~60-100 s wall at 20x, more on a loaded machine
def test_replay_three_planes_paper_scenario2(tmp_path):
    doc = _replay("plane", "paper_scenario2.toml", tmp_path)
    assert all(u["verified"] for u in doc["uploads"])


@pytest.mark.timeout(900)  # 3300 s of flight: ~180 s wall at 20x, more on a loaded machine
@pytest.mark.skipif(os.environ.get("GCS_SITL_LONG") != "1",
                    reason="a 3300 s flight of three ArduCopter SITL (3-4 min of the whole CI run's budget, "
                           "its longest test): set GCS_SITL_LONG=1 to run it; the copters' contract "
                           "tests (flight, swap, RTL, limits) and the planes' replays run by default")
def test_replay_three_copters_paper_scenario2_copter(tmp_path):
    doc = _replay("copter", "paper_scenario2_copter.toml", tmp_path)
    assert all(u["verified"] for u in doc["uploads"])


def _armed(url, sysid, timeout_s=10.0):
    """Whether ``sysid`` reports itself armed, by its own HEARTBEAT on ``url`` (an independent link)."""
    c = mavutil.mavlink_connection(url, source_system=254, source_component=190)
    try:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            m = c.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if m is not None and m.get_srcSystem() == sysid:
                return bool(m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
        raise AssertionError(f"no HEARTBEAT from {sysid} on {url}")
    finally:
        c.close()


def test_replay_at_wrong_home_says_which_home_and_flies_nothing(sitl_fleet, tmp_path):
    """Three planes booted at CMAC: UAV 1's mission starts there, UAVs 2 and 3 start 5 and 10 km north."""
    need_sitl("plane")
    homes, _ = _homes("paper_scenario2.toml")
    fleet = sitl_fleet("plane", [1, 2, 3], speedup=10)
    argv = ["replay", "missions/paper_scenario2.toml", "--out", tmp_path, "--speedup", 10]
    for u in fleet.urls:
        argv += ["--connect", u]
    got = _gcs(*argv, timeout=300)
    assert got.returncode == 3, got.stderr
    lines = [ln for ln in got.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in got.stderr, got.stderr
    lat, lon, alt, hdg = homes[1]
    assert lines[0].startswith("gcs replay: error: vehicle 2: its home ") and "; vehicle 3: its home " in lines[0]
    assert f"start its SITL with --home {lat:.7f},{lon:.7f},{alt:.2f},{hdg:.0f}" in lines[0]
    assert "gcs sitl missions/paper_scenario2.toml --vehicle plane --speedup 10" in lines[0]
    assert not list(tmp_path.glob("track_uav*.csv"))
    for v in fleet.vehicles:  # on SERIAL1, a link of our own: nobody armed
        assert not _armed(v.serial_url(1), v.sysid)


def test_gcs_sitl_missing_folder(tmp_path):
    got = _gcs("sitl", "missions/paper_scenario2.toml", "--sitl-dir", tmp_path / "nope", timeout=60)
    assert got.returncode == 2
    assert got.stderr.strip() == (f"gcs sitl: error: no ArduPilot SITL folder at {tmp_path / 'nope'} "
                                  "(set ARDUPILOT_SITL_DIR to a folder with arducopter / arduplane)")


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_gcs_sitl_boots_at_the_plan_homes_until_ctrl_c(tmp_path, sig):
    """``gcs sitl``: vehicles at the plan's homes (read back over MAVLink), the replay command
    printed, exit 0 on Ctrl-C or SIGTERM and no SITL left listening.  It starts with SIGINT
    ignored, as a shell starts a background job (``gcs sitl ... &``): Ctrl-C must still stop it."""
    need_sitl("plane")
    homes, _ = _homes("paper_scenario2.toml")
    env = dict(os.environ, GCS_PROGRESS="never", PYTHONUNBUFFERED="1", PYTHONFAULTHANDLER="1")
    p = subprocess.Popen([sys.executable, "-m", "gcs", "sitl", "missions/paper_scenario2.toml", "--vehicle",
                          "plane", "--speedup", "10"], cwd=REPO, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, preexec_fn=_ignore_sigint)
    urls = []
    try:
        lines = []
        end = time.monotonic() + 120
        while time.monotonic() < end:
            ln = p.stdout.readline()
            if not ln:
                break
            lines.append(ln)
            if ln.startswith("SITL plane x3"):
                break
        text = "".join(lines)
        fly = next(ln for ln in lines if ln.startswith("fly it with:"))
        urls = [w for w in fly.split() if w.startswith("tcp:")]
        assert fly.split(":", 1)[1].strip().startswith("gcs replay missions/paper_scenario2.toml --connect")
        assert len(urls) == 3, text
        for s, url in enumerate(urls, start=1):
            got = _home_of(url, s)
            assert abs(got[0] - homes[s - 1][0]) < 1e-5 and abs(got[1] - homes[s - 1][1]) < 1e-5, (got, homes)
    finally:
        p.send_signal(sig)
        try:
            # stopping waits up to 10 s per SITL
            out, err = p.communicate(timeout=180)
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGABRT)  # PYTHONFAULTHANDLER: where it is stuck, on stderr
            out, err = p.communicate(timeout=30)
            pytest.fail(f"gcs sitl still running 180 s after {sig.name}; stderr: {err[-1500:]}")
    assert p.returncode == 0, err
    assert "stopping SITL" in out
    for url in urls:
        host, port = url.split(":")[1:]
        with socket.socket() as s:
            s.settimeout(2.0)
            assert s.connect_ex((host, int(port))) != 0, f"a SITL still listens on {url} after {sig.name}"


def _home_of(url, sysid, timeout_s=60.0):
    """(lat, lon) of ``sysid``'s HOME_POSITION, asked for with MAV_CMD_REQUEST_MESSAGE."""
    c = mavutil.mavlink_connection(url, source_system=254, source_component=190)
    try:
        end = time.monotonic() + timeout_s
        next_ask = 0.0
        while time.monotonic() < end:
            if time.monotonic() >= next_ask:
                c.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                c.mav.command_long_send(sysid, 1, MAV.MAV_CMD_REQUEST_MESSAGE, 0,
                                        MAV.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
                next_ask = time.monotonic() + 1.0
            m = c.recv_match(type="HOME_POSITION", blocking=True, timeout=0.5)
            if m is not None and m.get_srcSystem() == sysid:
                return m.latitude / 1e7, m.longitude / 1e7
        raise AssertionError(f"no HOME_POSITION from {sysid} on {url}")
    finally:
        c.close()

"""The vehicle limit check against real ArduCopter / ArduPlane SITL: limits read from the real
parameters, the paper's plane-speed plan refused on copters before any upload (the vehicles'
missions untouched, downloaded here with plain pymavlink), the copter scenario passing on
copters, the paper scenario fitting default planes, and --set-params written and read back."""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from pymavlink import mavutil

from gcs.mission.items import Mission
from gcs.link.params import read_vehicles
from gcs.link.limit_check import check_vehicles
from gcs.app.missions import load_missions

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "missions" / "paper_scenario2"
COPTER = ROOT / "missions" / "paper_scenario2_copter"
MAV = mavutil.mavlink


def _conn(url):
    return mavutil.mavlink_connection(url, source_system=250, source_component=191)


def _recv(c, kind, deadline, sysid, **match):
    while time.monotonic() < deadline:
        m = c.recv_match(type=kind, blocking=True, timeout=0.3)
        if m is not None and m.get_srcSystem() == sysid and all(getattr(m, k) == v for k, v in match.items()):
            return m
    return None


def raw_download(url, sysid, timeout_s=30.0):
    """The vehicle's mission as (command, frame, x, y, z cm) tuples, by plain pymavlink."""
    c = _conn(url)
    try:
        end = time.monotonic() + timeout_s
        assert _recv(c, "HEARTBEAT", end, sysid) is not None
        count = None
        while count is None and time.monotonic() < end:
            c.mav.mission_request_list_send(sysid, 1, 0)
            m = _recv(c, "MISSION_COUNT", min(end, time.monotonic() + 1.0), sysid)
            count = None if m is None else m.count
        out = []
        for seq in range(count):
            got = None
            while got is None and time.monotonic() < end:
                c.mav.mission_request_int_send(sysid, 1, seq, 0)
                got = _recv(c, "MISSION_ITEM_INT", min(end, time.monotonic() + 1.0), sysid, seq=seq)
            assert got is not None, f"item {seq} of {count} not received"
            out.append((got.command, got.frame, got.x, got.y, round(got.z * 100)))
        c.mav.mission_ack_send(sysid, 1, 0, 0)
        return out
    finally:
        c.close()


def raw_param(url, sysid, name, timeout_s=10.0):
    """A parameter's value read with plain pymavlink (PARAM_REQUEST_READ by name)."""
    c = _conn(url)
    try:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            c.mav.param_request_read_send(sysid, 1, name.encode(), -1)
            m = _recv(c, "PARAM_VALUE", min(end, time.monotonic() + 1.0), sysid, param_id=name)
            if m is not None:
                return m.param_value
        return None
    finally:
        c.close()


def gcs(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "gcs", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})


def connects(fleet):
    return sum((["--connect", u] for u in fleet.urls), [])


def test_copter_limits_read_from_the_real_parameters(copters):
    infos = read_vehicles(copters.urls, [1, 2, 3], timeout_s=20.0)
    for s in (1, 2, 3):
        i = infos[s]
        assert i.mav_type == MAV.MAV_TYPE_QUADROTOR and i.autopilot == MAV.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert i.kind == "copter"
        assert {k: i.params[k] for k in ("WPNAV_SPEED", "WPNAV_SPEED_UP", "WPNAV_SPEED_DN", "ANGLE_MAX")} == {
            "WPNAV_SPEED": 1000.0, "WPNAV_SPEED_UP": 250.0, "WPNAV_SPEED_DN": 150.0, "ANGLE_MAX": 3000.0}


def test_plane_limits_read_and_the_paper_scenario_fits_default_planes(planes):
    infos = read_vehicles(planes.urls, [1, 2, 3], timeout_s=20.0)
    for s in (1, 2, 3):
        assert infos[s].kind == "plane"
        assert infos[s].params == {"AIRSPEED_MIN": 10.0, "AIRSPEED_MAX": 30.0, "AIRSPEED_CRUISE": 22.0,
                                   "ROLL_LIMIT_DEG": 65.0, "TECS_CLMB_MAX": 5.0, "TECS_SINK_MAX": 5.0}
    assert check_vehicles(planes.urls, load_missions([PAPER]), timeout_s=20.0) == []
    # a plane asked for more than AIRSPEED_MAX is refused, naming it
    fast = {}
    for s, m in load_missions([PAPER]).items():
        fast[s] = Mission(s, tuple(dataclasses.replace(it, param2=32.0) if it.command == MAV.MAV_CMD_DO_CHANGE_SPEED
                                   else it for it in m.items))
    probs = check_vehicles(planes.urls, fast, timeout_s=20.0)
    assert [p.parameter for p in probs] == ["AIRSPEED_MAX"] * 3
    assert str(probs[0]).startswith("UAV 1: AIRSPEED_MAX = 30 m/s but the plan flies 32.0 m/s")


def test_copter_scenario_passes_and_the_paper_plan_is_refused_before_upload(copters):
    r = gcs("upload", COPTER, *connects(copters), "--timeout", "20")
    assert r.returncode == 0, r.stderr
    assert "vehicle limits fit the missions (3 vehicles checked)" in r.stdout
    before = {s: raw_download(copters.by_sysid(s).url, s) for s in (1, 2, 3)}
    want = load_missions([COPTER])
    assert all(len(before[s]) == len(want[s]) for s in (1, 2, 3))

    r = gcs("upload", PAPER, *connects(copters), "--timeout", "20")
    assert r.returncode == 1
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith("gcs upload: error: check failed, nothing uploaded: UAV 1: HEARTBEAT type "
                           "MAV_TYPE_QUADROTOR (2) is a copter but the mission is built for a plane")
    # the planned speeds, read from the golden plan.json (json, not the code under test)
    planned = {v["sysid"]: v["speed_m_s"] for v in json.loads((PAPER / "plan.json").read_text())["vehicles"]}
    for s, speed in sorted(planned.items()):
        assert (f"UAV {s}: ANGLE_MAX = 3000 cdeg (30 deg) allows about 10.3 m/s but the plan flies {speed:.1f} m/s"
                in line)
    assert "upload UAV" not in r.stderr and "accepted" not in r.stdout
    after = {s: raw_download(copters.by_sysid(s).url, s) for s in (1, 2, 3)}
    # item 0 is the vehicle's own home (it moves when the GPS sets it); the mission is untouched
    assert {s: a[1:] for s, a in after.items()} == {s: b[1:] for s, b in before.items()}
    assert all(len(after[s]) == len(want[s]) for s in (1, 2, 3))


def test_set_params_writes_what_the_plan_needs(sitl_fleet):
    """The copter missions flown at 14 m/s need a steeper lean than ANGLE_MAX 30 deg gives:
    refused, then written by --set-params (confirmed by the echo) and read back independently."""
    fleet = sitl_fleet("copter", sysids=(1,), speedup=10)
    m = load_missions([COPTER / "uav1.waypoints"])
    fast = {1: Mission(1, tuple(dataclasses.replace(it, param2=14.0) if it.command == MAV.MAV_CMD_DO_CHANGE_SPEED
                                else it for it in m[1].items))}
    probs = check_vehicles(fleet.urls, fast, timeout_s=20.0)
    assert [str(p) for p in probs] == ["UAV 1: ANGLE_MAX = 3000 cdeg (30 deg) allows about 10.3 m/s but the plan "
                                       "flies 14.0 m/s (item 2 (DO_CHANGE_SPEED))"]
    assert check_vehicles(fleet.urls, fast, set_params=True, timeout_s=20.0) == []
    angle = raw_param(fleet.urls[0], 1, "ANGLE_MAX")
    speed = raw_param(fleet.urls[0], 1, "WPNAV_SPEED")
    assert angle == 4700.0  # 15.4 m/s (14 + 10 %) needs 46.2 deg: rounded up to whole degrees
    assert speed == 1400.0
    assert check_vehicles(fleet.urls, fast, timeout_s=20.0) == []
    # beyond what any lean angle is known to give: refused, nothing written
    faster = {1: Mission(1, tuple(dataclasses.replace(it, param2=25.0) if it.command == MAV.MAV_CMD_DO_CHANGE_SPEED
                                  else it for it in m[1].items))}
    probs = check_vehicles(fleet.urls, faster, set_params=True, timeout_s=20.0)
    assert [p.parameter for p in probs] == ["ANGLE_MAX"] and "no ANGLE_MAX gives 25.0 m/s" in str(probs[0])
    assert raw_param(fleet.urls[0], 1, "ANGLE_MAX") == 4700.0


def test_fly_and_replay_refuse_the_paper_plan_on_copters(copters, tmp_path):
    """``gcs fly`` (plans, exports, checks) and ``gcs replay --connect`` stop at the check: exit
    1, nothing uploaded, the parameter named; --no-limit-check is the way past it."""
    before = {s: raw_download(copters.by_sysid(s).url, s)[1:] for s in (1, 2, 3)}
    r = gcs("fly", ROOT / "missions" / "paper_scenario2.toml", *connects(copters), "--out", tmp_path / "fly",
            "--timeout", "20", "--quiet")
    assert r.returncode == 1, r.stderr
    assert "check failed, nothing uploaded" in r.stderr and "ANGLE_MAX = 3000 cdeg" in r.stderr
    r = gcs("replay", PAPER, "--scenario", ROOT / "missions" / "paper_scenario2.toml", *connects(copters),
            "--out", tmp_path / "replay", "--timeout", "20", "--quiet")
    assert r.returncode == 1, r.stderr
    assert "check failed, nothing uploaded" in r.stderr and "ANGLE_MAX = 3000 cdeg" in r.stderr
    assert {s: raw_download(copters.by_sysid(s).url, s)[1:] for s in (1, 2, 3)} == before

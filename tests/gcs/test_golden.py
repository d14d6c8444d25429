"""Golden files of paper scenario 2: ``missions/paper_scenario2/uav<sysid>.waypoints`` and ``.plan``
(planes, the paper's speeds) and ``missions/paper_scenario2_copter/`` (copters, a default
ArduCopter's limits), exported from ``planner.plan`` of their scenario TOML (its ``plan.json``
stored beside them).  Besides the byte-for-byte comparisons (the code against its own earlier
output), every line is checked field by field by an independent reader (``wpl_reader.py``)
against values derived from the plan by the documented encoding, and what the files make the
vehicles fly is checked by the independent path checker (bench/oracle/checker.py).

Regenerate after an intended change of the planner or the encoding:
``python -c "from gcs.mission.build import export_scenario; export_scenario('missions/paper_scenario2.toml', 'missions/paper_scenario2')"``
(and the same for ``paper_scenario2_copter``).
"""
from __future__ import annotations

import os

import pytest

import planner
from gcs.mission.build import export_missions, export_scenario
from planner.result import PlanResult

from tests.support.mission_helpers import MISSIONS, mavwp_loader

GOLDEN = MISSIONS / "paper_scenario2"
SCENARIO = MISSIONS / "paper_scenario2.toml"
FILES = [f"uav{k}.{ext}" for k in (1, 2, 3) for ext in ("waypoints", "plan")]
REGEN = ("regenerate with: python -c \"from gcs.mission.build import export_scenario; "
         "export_scenario('missions/paper_scenario2.toml', 'missions/paper_scenario2')\"")
COPTER_GOLDEN = MISSIONS / "paper_scenario2_copter"
COPTER_SCENARIO = MISSIONS / "paper_scenario2_copter.toml"


def _same(out_dir, golden=GOLDEN):
    for name in FILES:
        want = (golden / name).read_bytes()
        got = (out_dir / name).read_bytes()
        assert got == want, f"{name} differs from the golden file; {REGEN.replace('paper_scenario2', golden.name)}"


def test_golden_files_from_stored_plan(tmp_path):
    """The encoding alone: the stored plan.json exports byte for byte to the golden files."""
    scenario = planner.load_scenario(SCENARIO)
    plan = PlanResult.load(GOLDEN / "plan.json")
    written = export_missions(plan, scenario, tmp_path)
    assert sorted(os.path.basename(p) for p in written) == sorted(FILES)
    _same(tmp_path)


def test_golden_files_from_planner(tmp_path):
    """Planning scenario 2 again and exporting it gives the golden files (the whole chain).

    Fails when the planner's output changed since the golden files were made: if that change is
    intended, regenerate them (the command is in the failure message) and review the diff.
    """
    import numpy as np

    written = export_scenario(SCENARIO, tmp_path)
    fresh = PlanResult.load(tmp_path / "plan.json")
    stored = PlanResult.load(GOLDEN / "plan.json")
    for v in stored.vehicles:
        f = fresh.vehicle(v.sysid)
        same = np.shape(f.path_km) == np.shape(v.path_km) and np.array_equal(f.path_km, v.path_km)
        assert same and f.speed_m_s == v.speed_m_s, (
            f"planner.plan of scenario 2 changed for vehicle {v.sysid} since the golden files were made "
            f"(length {v.length_km:.3f} -> {f.length_km:.3f} km); {REGEN}")
    assert len(written) == len(FILES) + 1
    _same(tmp_path)


def test_copter_golden_files_from_planner(tmp_path):
    """The copter scenario planned and exported again gives its golden files byte for byte."""
    export_scenario(COPTER_SCENARIO, tmp_path)
    _same(tmp_path, COPTER_GOLDEN)
    scenario = planner.load_scenario(COPTER_SCENARIO)
    export_missions(PlanResult.load(COPTER_GOLDEN / "plan.json"), scenario, tmp_path / "stored")
    _same(tmp_path / "stored", COPTER_GOLDEN)


# ------------------------------------------------------------------ independent field-by-field check
#
# Expected lines derived from the stored plan.json (read as JSON) and the scenario TOML (read with
# tomllib, the documented defaults applied here) by the documented encoding (docs/missions.md:
# "The items of one vehicle", "Positions", "Altitudes, exactly"), with pymap3d for the geodesy;
# the files are read by tests/gcs/wpl_reader.py.  Nothing of gcs.mission is used.

G = 9.80665
GOLDENS = [(GOLDEN, SCENARIO), (COPTER_GOLDEN, COPTER_SCENARIO)]


def _toml(path) -> dict:
    import tomllib

    with open(path, "rb") as f:
        return tomllib.load(f)


def _latlon(x_km, y_km, origin) -> tuple[float, float]:
    """Local (x east, y north) km -> (lat, lon) deg: pymap3d enu2geodetic with up = 0 (docs)."""
    import pymap3d

    lat, lon, _ = pymap3d.enu2geodetic(1000.0 * x_km, 1000.0 * y_km, 0.0, origin["lat_deg"], origin["lon_deg"],
                                       origin["alt_m"])
    return float(lat), float(lon)


def _local(lat, lon, origin) -> tuple[float, float]:
    """The inverse of :func:`_latlon` (km): the tangent-plane point's own height found by iteration."""
    import pymap3d

    o = (origin["lat_deg"], origin["lon_deg"], origin["alt_m"])
    h = o[2]
    for _ in range(4):
        e, n, _ = pymap3d.geodetic2enu(lat, lon, h, *o)
        _, _, h = pymap3d.enu2geodetic(e, n, 0.0, *o)
    return float(e) / 1000.0, float(n) / 1000.0


def expected_lines(golden, scenario_toml, sysid) -> list[tuple]:
    """The twelve fields of every line of ``uav<sysid>.waypoints``, derived from the plan."""
    import json

    import numpy as np
    from pymavlink.dialects.v20 import common as MAV

    from bench.oracle.checker import FreeSpace

    doc = _toml(scenario_toml)
    origin, ms = doc["origin"], doc.get("mission", {})
    assert ms.get("firmware", "ardupilot") == "ardupilot" and ms.get("frame", "relative") == "relative"
    assert ms.get("end", "loiter") == "loiter"
    veh = next(v for v in doc["vehicle"] if v["sysid"] == sysid)
    plane = veh.get("type", "plane") == "plane"
    vp = next(v for v in json.loads((golden / "plan.json").read_text())["vehicles"] if v["sysid"] == sysid)
    path, speed = np.array(vp["path_km"], float), float(vp["speed_m_s"])
    space = FreeSpace(planner.load_scenario(scenario_toml))  # the checker's own terrain formula
    s = path[0]
    ground = float(space.ground(s[0], s[1]))
    takeoff = s[2] <= ground + doc["constraints"]["clearance_km"] + 1e-9
    home_z = s[2] if takeoff else ground
    rel = lambda z: 1000.0 * (z - home_z)  # noqa: E731  relative frame: m above the vehicle's home
    accept = speed ** 2 / (G * np.tan(np.radians(veh.get("max_bank_deg", 30.0))))
    R, MIS = MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV.MAV_FRAME_MISSION
    lat_s, lon_s = _latlon(s[0], s[1], origin)
    rows = [(MAV.MAV_FRAME_GLOBAL, MAV.MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, lat_s, lon_s, origin["alt_m"] + 1000 * home_z)]
    wps = path
    if takeoff:
        pitch = ms.get("takeoff_pitch_deg", 15.0) if plane else 0.0
        rows.append((R, MAV.MAV_CMD_NAV_TAKEOFF, pitch, 0, 0, 0, lat_s, lon_s,
                     max(rel(path[1][2]), ms.get("takeoff_alt_m", 30.0))))
        wps = path[2:]
    rows.append((MIS, MAV.MAV_CMD_DO_CHANGE_SPEED, 0 if plane else 1, speed, -1, 0, 0, 0, 0))
    wp_rows = [(R, MAV.MAV_CMD_NAV_WAYPOINT, 0, accept, 0, 0, *_latlon(p[0], p[1], origin), rel(p[2])) for p in wps]
    delay = float(vp.get("start_delay_s") or 0.0)
    if delay >= 0.5:  # the start delay: LOITER_TIME (whole s, direction +1) at the take-off top or the start
        at = rows[1] if takeoff else wp_rows[0]
        wp_rows.insert(0 if takeoff else 1, (R, MAV.MAV_CMD_NAV_LOITER_TIME, round(delay), 0, 1, 0, *at[6:]))
    rows += wp_rows
    g = path[-1]
    radius = float(np.ceil(max(ms.get("loiter_radius_m", 80.0), accept))) if plane else 0.0  # whole metres
    rows.append((R, MAV.MAV_CMD_NAV_LOITER_UNLIM, 0, 0, radius, 0, *_latlon(g[0], g[1], origin), rel(g[2])))
    return [(seq, 1 if seq == 0 else 0, f, c, p1, p2, p3, p4, x, y, z, 1)
            for seq, (f, c, p1, p2, p3, p4, x, y, z) in enumerate(rows)]


def _close_f32(got: float, want: float) -> bool:
    """Equal as the float32 MISSION_ITEM_INT carries (two ulps of slack for float64 rounding)."""
    import numpy as np

    return abs(got - want) <= 2 * float(np.spacing(np.float32(abs(want)))) + 1e-12


@pytest.mark.parametrize("golden,scenario_toml", GOLDENS, ids=["plane", "copter"])
@pytest.mark.parametrize("sysid", [1, 2, 3])
def test_golden_waypoints_field_by_field(golden, scenario_toml, sysid, monkeypatch):
    """Every field of every line of the golden .waypoints equals the value derived from the plan;
    pymavlink's own loader (another reader) reads the same numbers."""
    from tests.support.wpl_reader import read_wpl

    got = read_wpl(golden / f"uav{sysid}.waypoints")
    want = expected_lines(golden, scenario_toml, sysid)
    assert len(got) == len(want)
    names = ("seq", "current", "frame", "command", "p1", "p2", "p3", "p4", "x", "y", "z", "autocontinue")
    for line, w in zip(got, want):
        g = tuple(getattr(line, n) for n in names)
        where = f"uav{sysid}.waypoints line {line.seq + 2}"
        assert g[:4] == w[:4] and g[11] == w[11], (where, g, w)
        for n, a, b in zip(names[4:8], g[4:8], w[4:8]):
            assert _close_f32(a, b), (where, n, a, b)
        assert abs(g[8] - w[8]) <= 1.01e-7 and abs(g[9] - w[9]) <= 1.01e-7, (where, "lat/lon", g[8:10], w[8:10])
        assert _close_f32(g[10], w[10]), (where, "alt", g[10], w[10])
    loader = mavwp_loader(monkeypatch)
    assert loader.load(str(golden / f"uav{sysid}.waypoints")) == len(got)
    for i, line in enumerate(got):
        wp = loader.wp(i)
        assert (wp.seq, wp.frame, wp.command, wp.x, wp.y) == (line.seq, line.frame, line.command,
                                                            pytest.approx(line.x, abs=1e-7), pytest.approx(line.y, abs=1e-7))


def _decoded_path(golden, scenario_toml, sysid):
    """(local path km, speed m/s, start delay s, its vertex) of the flown items of a golden file:
    home, take-off top, waypoints (the loiter repeats the goal; a LOITER_TIME is the start delay
    at the point before it), decoded with pymap3d, altitudes relative to home."""
    import numpy as np
    from pymavlink.dialects.v20 import common as MAV

    from tests.support.wpl_reader import read_wpl

    origin = _toml(scenario_toml)["origin"]
    lines = read_wpl(golden / f"uav{sysid}.waypoints")
    home = lines[0]
    home_z = (home.z - origin["alt_m"]) / 1000.0
    pts = [(*_local(home.x, home.y, origin), home_z)]
    speed, delay, hold = None, 0.0, 0
    for ln in lines[1:]:
        if ln.command == MAV.MAV_CMD_DO_CHANGE_SPEED:
            speed = ln.p2
        elif ln.command == MAV.MAV_CMD_NAV_LOITER_TIME:
            delay, hold = ln.p1, len(pts) - 1
        elif ln.command in (MAV.MAV_CMD_NAV_TAKEOFF, MAV.MAV_CMD_NAV_WAYPOINT):
            x, y = _local(ln.x, ln.y, origin) if ln.command == MAV.MAV_CMD_NAV_WAYPOINT else pts[0][:2]
            pts.append((x, y, home_z + ln.z / 1000.0))
    return np.array(pts), speed, delay, hold


@pytest.mark.parametrize("golden,scenario_toml", GOLDENS, ids=["plane", "copter"])
def test_golden_positions_pass_the_independent_checker(golden, scenario_toml):
    """What the golden files make the vehicles fly, decoded from the files alone, keeps every
    path constraint and the separation by bench/oracle/checker.py (to the files' precision:
    degE7 and float32 altitudes, about 1 cm).

    d_ss(t) is taken on the plan's schedule (T = the latest planned arrival, as the replay
    checks do): the flown paths are not exactly the plan's (UAV 2 of scenario 2 takes off to the
    100 m minimum, 0.6 m above its plan, and arrives 0.03 s later), and the step of d_ss at
    T_lm must not move with that."""
    import dataclasses
    import json

    import numpy as np

    from bench.oracle import checker

    sc = planner.load_scenario(scenario_toml)
    paths, speeds, delays, holds = [], [], [], []
    for v in sc.vehicles:
        p, speed, delay, hold = _decoded_path(golden, scenario_toml, v.sysid)
        delays.append(delay)
        holds.append(hold)
        assert np.linalg.norm(p[0] - v.start_km) < 2e-5 and np.linalg.norm(p[-1] - v.goal_km) < 2e-5
        assert checker.check_path(sc, v, p, skip=("ends",)) == [], v.sysid
        assert v.min_speed_m_s <= speed <= v.max_speed_m_s
        paths.append(p)
        speeds.append(speed)
    t_plan = max(v["arrival_s"] for v in json.loads((golden / "plan.json").read_text())["vehicles"])
    t_flown = max(d + 1000.0 * float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) / v
                  for p, v, d in zip(paths, speeds, delays))
    c = sc.constraints
    on_plan = sc.replace(constraints=dataclasses.replace(c, final_phase_fraction=c.final_phase_fraction * t_plan / t_flown))
    _, _, breaches = checker.separation(on_plan, paths, speeds, delays, holds)
    assert all(d >= need - 3e-5 for _, _, _, d, need in breaches), breaches  # within 3 cm of d_ss

"""Golden files of paper scenario 2: ``missions/paper_scenario2/uav<sysid>.waypoints`` and ``.plan``
(planes, the paper's speeds) and ``missions/paper_scenario2_copter/`` (copters, a default
ArduCopter's limits), exported from ``planner.plan`` of their scenario TOML (its ``plan.json``
stored beside them).

Regenerate after an intended change of the planner or the encoding:
``python -c "from gcs.mission.build import export_scenario; export_scenario('missions/paper_scenario2.toml', 'missions/paper_scenario2')"``
(and the same for ``paper_scenario2_copter``).
"""
from __future__ import annotations

import os

import pytest

import planner
from gcs.mission.build import build_missions, export_missions, export_scenario
from gcs.mission.waypoints import read_plan, read_waypoints
from planner.result import PlanResult

from mission_helpers import MISSIONS, mavwp_loader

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


@pytest.mark.parametrize("sysid", [1, 2, 3])
def test_golden_files_read_back(sysid, monkeypatch):
    scenario = planner.load_scenario(SCENARIO)
    plan = PlanResult.load(GOLDEN / "plan.json")
    m = build_missions(plan, scenario)[sysid]
    assert read_waypoints(GOLDEN / f"uav{sysid}.waypoints") == m
    back, home = read_plan(GOLDEN / f"uav{sysid}.plan")
    assert back == m and home == (m.items[0].x, m.items[0].y, m.items[0].z)
    loader = mavwp_loader(monkeypatch)
    assert loader.load(str(GOLDEN / f"uav{sysid}.waypoints")) == len(m)
    # the golden mission: home, take-off, speed, waypoints, the goal, loiter
    cmds = [it.command for it in m.items]
    assert cmds[:3] == [16, 22, 178] and cmds[-1] == 17 and set(cmds[3:-1]) == {16}
    goal = scenario.vehicle(sysid).goal_km
    assert abs(m.items[-1].z - 1000 * (goal[2] - scenario.vehicle(sysid).start_km[2])) < 1e-3


def test_copter_golden_files_from_planner(tmp_path):
    """The copter scenario planned and exported again gives its golden files byte for byte."""
    export_scenario(COPTER_SCENARIO, tmp_path)
    _same(tmp_path, COPTER_GOLDEN)
    scenario = planner.load_scenario(COPTER_SCENARIO)
    export_missions(PlanResult.load(COPTER_GOLDEN / "plan.json"), scenario, tmp_path / "stored")
    _same(tmp_path / "stored", COPTER_GOLDEN)


@pytest.mark.parametrize("sysid", [1, 2, 3])
def test_copter_golden_files_read_back(sysid, monkeypatch):
    """Copter missions: vertical take-off (param1 0), ground speed within a default ArduCopter's
    ~11 m/s, waypoints, hover at the goal (LOITER_UNLIM radius 0); pymavlink's loader reads them."""
    from pymavlink.dialects.v20 import common as MAV

    loader = mavwp_loader(monkeypatch)
    path = COPTER_GOLDEN / f"uav{sysid}.waypoints"
    n = loader.load(str(path))
    wps = [loader.wp(i) for i in range(n)]
    assert [w.command for w in wps[:3]] == [16, 22, 178] and wps[-1].command == 17
    assert set(w.command for w in wps[3:-1]) == {16}
    assert wps[1].param1 == 0 and wps[2].param1 == MAV.SPEED_TYPE_GROUNDSPEED and wps[2].param2 <= 10.0
    assert wps[-1].param3 == 0
    assert read_waypoints(path) == build_missions(PlanResult.load(COPTER_GOLDEN / "plan.json"),
                                                  planner.load_scenario(COPTER_SCENARIO))[sysid]

"""gcs plan / gcs export end to end: tables, plan.json, pictures, files, bad input and exit codes."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs.mission.waypoints import read_plan, read_waypoints

from tests.support.cli_helpers import SCENARIO2, error_line, run, run_json, run_subprocess


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """paper scenario 2 planned once by ``gcs plan`` (with pictures) for the tests of this module."""
    from gcs.cli import main

    out = tmp_path_factory.mktemp("plan")
    assert main(["plan", str(SCENARIO2), "--out", str(out), "--quiet"]) == 0
    return out


def test_plan_writes_plan_json_pictures_and_table(planned, capsys):
    doc = json.loads((planned / "plan.json").read_text())
    assert doc["scenario"] == "paper-scenario-2" and doc["success"] is True
    assert doc["scenario_path"] == str(SCENARIO2.resolve())
    assert [v["sysid"] for v in doc["vehicles"]] == [1, 2, 3]
    for name in ("terrain_3d.png", "top_view.png", "altitude.png", "convergence.png", "separation.png"):
        assert (planned / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    code, out, err = run(capsys, "plan", SCENARIO2, "--out", planned / "again", "--no-pictures")
    assert code == 0, err
    lines = out.splitlines()
    assert lines[1].split() == ["UAV", "length", "km", "straight", "km", "ratio", "hold", "s", "arrival", "s",
                                "ground", "m/s"]
    rows = [ln.split() for ln in lines[3:6]]
    assert [r[0] for r in rows] == ["1", "2", "3"]
    for r, v in zip(rows, doc["vehicles"]):
        assert float(r[1]) == pytest.approx(v["length_km"], abs=1e-3)
        assert float(r[2]) == pytest.approx(v["straight_km"], abs=1e-3)
        assert float(r[3]) == pytest.approx(v["length_km"] / v["straight_km"], abs=1e-4)
        assert float(r[4]) == pytest.approx(v["start_delay_s"], abs=0.5)
        assert float(r[5]) == pytest.approx(v["arrival_s"], abs=0.05)
    assert "min separation 0.200 km" in out and "best colony: UAV" in out
    # the schedule margin and the mission time, as plan.json has them
    assert f"mission {doc['mission_time_s']:.0f} s" in out and "its lower bound" in out
    assert "schedule margin" in out and "separated by time alone:" in out
    assert {tuple(p["sysids"]) for p in doc["pair_slips"]} == {(1, 2), (1, 3), (2, 3)}
    assert not list((planned / "again").glob("*.png"))


def test_plan_json_output_and_overrides(tmp_path, capsys):
    code, doc, err = run_json(capsys, "plan", SCENARIO2, "--out", tmp_path, "--no-pictures",
                              "--algorithm", "aco", "--seed", "7")
    assert code == 0, err
    assert doc["command"] == "plan" and doc["ok"] is True and doc["exit_code"] == 0
    assert doc["algorithm"] == "aco"
    assert json.loads((tmp_path / "plan.json").read_text())["seed"] == 7
    assert {v["sysid"] for v in doc["vehicles"]} == {1, 2, 3}
    assert all(v["ratio"] >= 1.0 for v in doc["vehicles"])


def test_plan_missing_file(tmp_path, capsys):
    code, out, err = run(capsys, "plan", tmp_path / "nope.toml")
    assert code == 2
    assert error_line(err) == f"gcs plan: error: {tmp_path / 'nope.toml'}: no such file"


def test_plan_bad_scenario_names_key_and_range(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENARIO2.read_text().replace("clearance_km = 0.1 ", "clearance_km = -0.1 "))
    code, out, err = run(capsys, "plan", bad)
    assert code == 2
    assert error_line(err) == (f"gcs plan: error: {bad}: [constraints] clearance_km = -0.1 is out of range "
                               "(valid: [0, 2.0))")


def test_plan_infeasible_is_exit_1_with_reason(tmp_path, capsys):
    sc = tmp_path / "walled.toml"
    # a no-fly zone up to the ceiling just short of the goals (3.0 km radius, the nearest goal 3.11 km
    # from its centre): the goals are outside it, but no route can reach them
    sc.write_text(SCENARIO2.read_text() + "\n[[no_fly]]\nx_km = 17.6\ny_km = 17.6\nradius_km = 3.0\ntop_km = 2.0\n")
    code, out, err = run(capsys, "plan", sc, "--out", tmp_path / "o", "--no-pictures")
    assert code == 1
    assert error_line(err) == ("gcs plan: error: plan failed: UAV 1: its goal cannot be connected to the free "
                               "airspace (lattice grid_km 1.0, grid_z_km 0.25)")
    assert json.loads((tmp_path / "o" / "plan.json").read_text())["success"] is False


def test_usage_error_is_one_line_exit_2(capsys):
    code, out, err = run(capsys, "plan")
    assert code == 2
    assert error_line(err) == ("gcs plan: error: the following arguments are required: SCENARIO "
                               "(see 'gcs plan --help')")


def test_export_from_plan_json_each_format(planned, tmp_path, capsys):
    code, doc, err = run_json(capsys, "export", planned / "plan.json", "--format", "waypoints,plan,geojson",
                              "--out", tmp_path)
    assert code == 0, err
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["plan.geojson", "uav1.plan", "uav1.waypoints", "uav2.plan", "uav2.waypoints",
                     "uav3.plan", "uav3.waypoints"]
    for s in (1, 2, 3):
        wp = read_waypoints(tmp_path / f"uav{s}.waypoints")
        pl, home = read_plan(tmp_path / f"uav{s}.plan")
        assert wp.items == pl.items and len(wp) == doc["items"][str(s)]
    gj = json.loads((tmp_path / "plan.geojson").read_text())
    assert gj["type"] == "FeatureCollection"
    code, out, err = run(capsys, "export", planned / "plan.json", "--format", "geojson", "--out", tmp_path / "g")
    assert code == 0 and [p.name for p in (tmp_path / "g").iterdir()] == ["plan.geojson"]


def test_export_scenario_plans_first(tmp_path, capsys):
    code, out, err = run(capsys, "export", SCENARIO2, "--format", "waypoints", "--out", tmp_path)
    assert code == 0, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["uav1.waypoints", "uav2.waypoints", "uav3.waypoints"]


def test_export_plan_json_without_recorded_scenario_needs_option(planned, tmp_path, capsys):
    doc = json.loads((planned / "plan.json").read_text())
    del doc["scenario_path"]
    p = tmp_path / "plan.json"
    p.write_text(json.dumps(doc))
    code, out, err = run(capsys, "export", p, "--out", tmp_path / "o")
    assert code == 2
    assert error_line(err) == f"gcs export: error: {p}: no scenario recorded in it; give the scenario with --scenario FILE"
    code, out, err = run(capsys, "export", p, "--out", tmp_path / "o", "--scenario", SCENARIO2)
    assert code == 0, err


def test_export_bad_format_and_bad_plan(planned, tmp_path, capsys):
    code, out, err = run(capsys, "export", planned / "plan.json", "--format", "kml", "--out", tmp_path)
    assert code == 2
    assert error_line(err) == ("gcs export: error: --format takes a comma-separated list of waypoints, plan, "
                               "geojson; got 'kml'")
    broken = tmp_path / "plan.json"
    broken.write_text("{\"vehicles\": [}")
    code, out, err = run(capsys, "export", broken, "--out", tmp_path / "o")
    assert code == 2
    assert error_line(err).startswith(f"gcs export: error: {broken}: not valid JSON: line 1")


def test_export_refuses_plan_that_breaks_a_limit(planned, tmp_path, capsys):
    """A plan edited to fly under the terrain: the plan.json re-check (gcs.app.plan_checks) refuses it
    as bad input naming the UAV, nothing is written."""
    doc = json.loads((planned / "plan.json").read_text())
    path = doc["vehicles"][1]["path_km"]
    mid = len(path) // 2
    path[mid][2] = 0.0  # down to the datum, under the terrain and the clearance
    p = tmp_path / "plan.json"
    p.write_text(json.dumps(doc))
    code, doc2, err = run_json(capsys, "export", p, "--out", tmp_path / "o")
    assert code == 2
    line = error_line(err)
    assert line.startswith(f"gcs export: error: {p}: says success but UAV 2: leg ")
    assert doc2["ok"] is False and doc2["exit_code"] == 2 and doc2["error"] == line.split("error: ", 1)[1]
    assert not (tmp_path / "o").exists() or not list((tmp_path / "o").iterdir())


def test_python_dash_m_entry_point_no_traceback(tmp_path):
    r = run_subprocess("export", tmp_path / "missing.json", "--out", tmp_path)
    assert r.returncode == 2
    assert error_line(r.stderr) == f"gcs export: error: {tmp_path / 'missing.json'}: no such file or folder"
    r = run_subprocess("--help")
    assert r.returncode == 0 and "exit codes: 0 ok" in r.stdout.replace("\n", " ")


def test_folder_without_plan(tmp_path, capsys):
    code, out, err = run(capsys, "export", tmp_path, "--out", tmp_path / "o")
    assert code == 2
    assert error_line(err) == (f"gcs export: error: {tmp_path}: folder has no plan.json "
                               f"(write one with 'gcs plan SCENARIO --out {tmp_path}')")


def test_plan_json_with_a_numeric_scenario_path_is_bad_input(tmp_path, capsys):
    d = json.loads((Path(__file__).resolve().parents[2] / "missions" / "paper_scenario2" / "plan.json").read_text())
    d["scenario_path"] = 3
    f = tmp_path / "plan.json"
    f.write_text(json.dumps(d))
    code, out, err = run(capsys, "export", f, "--out", tmp_path / "o")
    assert code == 2
    assert error_line(err) == f"gcs export: error: {f}: 'scenario_path' must be a string (a scenario .toml), got 3"
    assert not (tmp_path / "o").exists()

"""gcs replay end to end: mock vehicles flown at a speed-up, tracks recorded and checked; checks that
fail on deliberately bad missions (under the terrain, vehicles that break separation)."""
from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest

from gcs.mission.items import Mission
from gcs.app.inputs import load_inputs
from gcs.app.mock import mock_homes, start_mock_fleet
from gcs.mission.waypoints import read_waypoints, write_waypoints
from sitl_mock import MockFleet

from tests.support.cli_helpers import error_line, run, run_json, small_plan_dir

SPEEDUP = 100  # at 300x a starved mock thread sent too few positions: "never reached its goal" under load


@pytest.fixture(scope="module")
def planned_dir(tmp_path_factory):
    """A folder with a small scenario, its hand-made plan.json and the exported uav<N>.waypoints."""
    return small_plan_dir(tmp_path_factory.mktemp("replay"))


def _copy(src, dst):
    dst.mkdir()
    for p in src.iterdir():
        shutil.copy(p, dst / p.name)
    return dst


def _homes(d):
    scenario, plan, _ = load_inputs(d)
    return mock_homes(plan, scenario)


def test_replay_connect_to_running_vehicles(planned_dir, tmp_path, capsys):
    d = _copy(planned_dir, tmp_path / "d")
    scenario, plan, _ = load_inputs(d)
    fleet = start_mock_fleet(scenario, [1, 2, 3], speedup=SPEEDUP, homes=mock_homes(plan, scenario))
    try:
        code, doc, err = run_json(capsys, "replay", d, "--connect", fleet.urls[1], "--speedup", SPEEDUP)
        assert code == 0, (err, doc)
        # booted at its mission's home, it flew the mission to the end
        assert fleet.state(2)["armed"] and fleet.state(2)["seq"] >= len(read_waypoints(d / "uav2.waypoints")) - 2
    finally:
        fleet.stop()
    checks = {c["name"]: c for c in doc["replay"]["checks"]}
    assert set(checks) == {"terrain_clearance", "z_max", "separation", "arrival_spread", "path_deviation"}
    assert all(c["ok"] for c in checks.values())
    assert checks["terrain_clearance"]["value"] >= 90.0
    plan = json.loads((d / "plan.json").read_text())
    for v in plan["vehicles"]:
        rows = list(csv.reader(open(d / f"track_uav{v['sysid']}.csv")))
        assert rows[0] == ["t_s", "x_km", "y_km", "z_km", "lat_deg", "lon_deg", "alt_amsl_m", "rel_alt_m"]
        a = np.array(rows[1:], dtype=float)
        # the mock caps its telemetry at 200 Hz of wall time (0.5 s of its time at 100x): hundreds of samples,
        # fewer on a loaded machine
        assert len(a) > 50 and np.all(np.diff(a[:, 0]) >= 0)
        assert a[0, 1:4] == pytest.approx(v["path_km"][0], abs=0.02)  # starts where the plan starts
        arr = doc["replay"]["arrivals_s"][str(v["sysid"])]
        # the take-off climbs at 5 m/s instead of the planned speed (20 s more); the schedule
        # keeping (gcs.flight.schedule) wins that back in flight, within its 1.5 s of telemetry per sample
        assert abs(arr - v["arrival_s"]) < 7.5, (arr, v["arrival_s"])
        assert doc["replay"]["speed_commands"][str(v["sysid"])]  # it had to speed up
    assert (d / "replay_tracks.png").exists() and (d / "replay_separation.png").exists()


def test_replay_under_terrain_fails_with_numbers(planned_dir, tmp_path, capsys):
    """UAV 3's waypoints edited to 150 m above its home: it flies into the 250 m hill on its route."""
    d = _copy(planned_dir, tmp_path / "d")
    m = read_waypoints(d / "uav3.waypoints")
    low = tuple(it if it.command != 16 or it.seq == 0 else type(it)(**{**it.__dict__, "z": 150.0})
                for it in m.items)
    write_waypoints(Mission(3, low), d / "uav3.waypoints")
    code, doc, err = run_json(capsys, "replay", d, "--mock", "--speedup", SPEEDUP)
    assert code == 1
    line = error_line(err)
    assert line.startswith("gcs replay: error: replay check failed: terrain_clearance: lowest -")
    checks = {c["name"]: c for c in doc["replay"]["checks"]}
    assert not checks["terrain_clearance"]["ok"] and checks["terrain_clearance"]["value"] < 0
    assert "UAV 3" in checks["terrain_clearance"]["detail"]
    assert not checks["path_deviation"]["ok"] and "UAV 3" in checks["path_deviation"]["detail"]
    assert checks["z_max"]["ok"] and checks["separation"]["ok"]
    assert doc["uploads"][2]["verified"]  # the bad mission was uploaded as written, then caught in flight


def test_replay_separation_broken_fails(planned_dir, tmp_path, capsys):
    """Missions edited so UAV 1 and UAV 2 meet half-way (a flat V each, touching at its apex at
    the same time and height, each still ending at its own goal), beside the
    folder's unedited plan.json (``gcs export`` refuses such a plan.json: gcs.app.plan_checks): the
    mission builder does not judge separation, the replay of the flown tracks catches it."""
    from planner import PlanResult

    from gcs.app.export import export

    doc = json.loads((planned_dir / "plan.json").read_text())
    v1, v2 = doc["vehicles"][0]["path_km"], doc["vehicles"][1]["path_km"]
    y1, y2 = v1[0][1], v2[0][1]
    for path, a, b in ((v1, y1, y2), (v2, y2, y1)):
        for i, p in enumerate(path[2:], start=2):
            f = (p[0] - path[1][0]) / (path[-1][0] - path[1][0])
            p[1] = a + (1.0 - abs(2.0 * f - 1.0)) * 0.5 * (b - a)
    d = _copy(planned_dir, tmp_path / "d")
    scenario, _, _ = load_inputs(d)
    export(PlanResult.from_dict(doc), scenario, d, ("waypoints",))  # the meeting missions
    code, doc, err = run_json(capsys, "replay", d, "--mock", "--speedup", SPEEDUP)
    assert code == 1
    line = error_line(err)
    assert line.startswith("gcs replay: error: replay check failed: ")
    assert "separation: closest to d_ss: UAV 1 and UAV 2 0.0" in line
    checks = {c["name"]: c for c in doc["replay"]["checks"]}
    sep = checks["separation"]
    assert not sep["ok"] and sep["value"] < -0.8  # they pass within 200 m where D = 1 km is required
    assert sep["limit"] == pytest.approx(-0.025)
    assert checks["terrain_clearance"]["ok"] and checks["z_max"]["ok"]
    # the edited paths are longer than the plan's speeds were chosen for: the schedule keeping
    # (gcs.flight.schedule) speeds UAVs 1 and 2 up in flight, so they still arrive with UAV 3
    assert checks["arrival_spread"]["ok"], checks["arrival_spread"]["detail"]
    assert doc["replay"]["speed_commands"]["1"] and doc["replay"]["speed_commands"]["2"]


def test_replay_plan_json_builds_missions(planned_dir, tmp_path, capsys):
    """A plan.json (not a folder): the missions are built from the plan; outputs go to --out."""
    code, out, err = run(capsys, "replay", planned_dir / "plan.json", "--mock", "--speedup", SPEEDUP,
                         "--out", tmp_path)
    assert code == 0, err
    assert "arrival_spread: ok" in out and "path_deviation: ok" in out
    assert sorted(p.name for p in tmp_path.glob("track_uav*.csv")) == ["track_uav1.csv", "track_uav2.csv",
                                                                     "track_uav3.csv"]


def test_replay_tolerances_are_applied(planned_dir, tmp_path, capsys):
    """The arrival check compares against the plan: with no slack the 15 s take-off climb fails it."""
    code, doc, err = run_json(capsys, "replay", planned_dir / "plan.json", "--mock", "--speedup", SPEEDUP,
                              "--out", tmp_path, "--spread-tolerance-s", "0", "--alt-tolerance-m", "0")
    arr = {c["name"]: c for c in doc["replay"]["checks"]}["arrival_spread"]
    assert arr["limit"] == 0.0
    assert code == (0 if arr["ok"] else 1)
    assert arr["value"] < 2.0  # the three climb alike, so they still arrive together


def test_replay_sitl_is_the_old_name_of_mock(planned_dir, tmp_path, capsys):
    """``--sitl`` (the old name of ``--mock``) still flies the mock vehicles, and says so in one
    line on stderr before anything else."""
    note = "gcs replay: --sitl is now --mock (mock vehicles); real ArduPilot SITL is `gcs sitl`"
    d = _copy(planned_dir, tmp_path / "d")
    code, doc, err = run_json(capsys, "replay", d, "--sitl", "--speedup", SPEEDUP)
    assert code == 0, (err, doc)
    assert err.splitlines() == [note]
    assert doc["ok"] and all(c["ok"] for c in doc["replay"]["checks"])
    code, out, err = run(capsys, "replay", d, "--sitl", "--connect", "udpout:127.0.0.1:9")
    assert code == 2 and err.splitlines() == [note, "gcs replay: error: give either --connect URL (vehicles or "
                                              "SITL) or --mock (mock vehicles in-process), not both"]


def test_replay_bad_input_and_unreachable(planned_dir, tmp_path, capsys):
    code, out, err = run(capsys, "replay", planned_dir)
    assert code == 2
    assert error_line(err) == ("gcs replay: error: give --connect URL (vehicles or SITL) or --mock "
                               "(mock vehicles in-process)")
    code, out, err = run(capsys, "replay", planned_dir, "--mock", "--speedup", "0")
    assert code == 2 and error_line(err).startswith("gcs replay: error: argument --speedup: must be a finite "
                                                    "number > 0 and <= 100000, got 0")
    code, out, err = run(capsys, "replay", planned_dir, "--mock", "--connect", "udpout:127.0.0.1:9")
    assert code == 2 and error_line(err) == ("gcs replay: error: give either --connect URL (vehicles or SITL) "
                                             "or --mock (mock vehicles in-process), not both")
    with MockFleet(sysids=(1,)) as fleet:
        url = fleet.urls[1]
    code, out, err = run(capsys, "replay", planned_dir, "--connect", url, "--timeout", "1", "--out", tmp_path)
    assert code == 3
    assert error_line(err).startswith("gcs replay: error: upload failed, nothing flown: UAV 1: no vehicle: "
                                      "no HEARTBEAT from system 1 within 1 s")
    assert not list(tmp_path.glob("track_*.csv"))


def test_replay_vehicle_at_wrong_home_told_what_to_do(planned_dir, tmp_path, capsys):
    """Mock vehicles booted 20 m apart at the mock's default site, not at the missions' homes:
    one line with the --home to boot UAV 1 with, exit 3, nothing armed, no track written."""
    d = _copy(planned_dir, tmp_path / "d")
    want = _homes(d)[1]
    with MockFleet(sysids=(1, 2, 3), speedup=SPEEDUP, max_wall_rate_hz=200) as fleet:
        code, out, err = run(capsys, "replay", d, "--connect", fleet.urls[1], "--speedup", SPEEDUP,
                             "--no-limit-check")
        states = [fleet.state(s) for s in (1, 2, 3)]
    assert code == 3
    line = error_line(err)
    assert line.startswith("gcs replay: error: vehicle 1: its home ")
    assert f"--home {want[0]:.7f},{want[1]:.7f},{want[2]:.2f}," in line
    assert f"gcs sitl {d} --vehicle plane" in line
    assert not any(st["armed"] for st in states)
    assert not list(d.glob("track_uav*.csv"))


def test_replay_time_limit_names_what_did_not_finish(planned_dir, tmp_path, capsys):
    """--time-limit-s shorter than the flight: exit 1, one line naming each late vehicle and where it was."""
    code, doc, err = run_json(capsys, "replay", planned_dir / "plan.json", "--mock", "--speedup", SPEEDUP,
                              "--out", tmp_path, "--time-limit-s", "60")
    assert code == 1
    line = error_line(err)
    assert line.startswith("gcs replay: error: replay check failed: UAV 1: did not reach its goal (item ")
    assert "within the time limit of 60 s of its time" in line and "km from its goal" in line
    assert doc["replay"]["time_limit_s"] == 60
    code, out, err = run(capsys, "replay", planned_dir / "plan.json", "--mock", "--time-limit-s", "0")
    assert code == 2 and error_line(err).startswith("gcs replay: error: argument --time-limit-s: must be a "
                                                    "finite number > 0, got 0")


def test_px4_firmware_scenario_replays_with_every_check_passing(tmp_path, capsys):
    """[mission] firmware = "px4" on mock PX4 vehicles: booted at the missions' homes (not the mock's
    default home), flown and checked like the ArduPilot ones."""
    from pathlib import Path

    src = Path(__file__).resolve().parents[2] / "missions" / "paper_scenario2.toml"
    text = src.read_text()
    assert 'firmware = "ardupilot"' in text
    sc = tmp_path / "px4.toml"
    sc.write_text(text.replace('firmware = "ardupilot"', 'firmware = "px4"'))
    code, doc, err = run_json(capsys, "replay", sc, "--mock", "--speedup", SPEEDUP, "--out", tmp_path / "out")
    assert code == 0, err
    checks = {c["name"]: c for c in doc["replay"]["checks"]}
    assert set(checks) == {"terrain_clearance", "z_max", "separation", "arrival_spread", "path_deviation"}
    assert all(c["ok"] for c in checks.values()), checks
    for s in ("1", "2", "3"):
        first = np.loadtxt(tmp_path / "out" / f"track_uav{s}.csv", delimiter=",", skiprows=1, max_rows=1)
        assert abs(first[4] - (-35.36)) < 0.1  # starts at its home near CMAC, not the mock's Zurich

"""A hand-edited plan.json is checked again when it is exported, uploaded or replayed.

The tool refuses with the planner's own separation check (gcs.app.plan_checks); these tests decide
what is too close with the independent checker (bench/oracle/checker.py), never with the code
under test, and compare the refusal's vehicles, time and distance with the checker's.
"""
from __future__ import annotations

import json
import re
import shutil

import numpy as np
import planner
import pytest

from tests.support.cli_helpers import REPO, SCENARIO2, error_line, run

from bench.oracle import checker  # noqa: E402

GOLDEN = REPO / "missions" / "paper_scenario2"


def _edit_speed(doc: dict, sysid: int, speed_m_s: float) -> None:
    """A person's edit: one UAV's speed changed, its arrival time updated to match (length / speed)."""
    v = next(v for v in doc["vehicles"] if v["sysid"] == sysid)
    length_m = 1000.0 * float(np.linalg.norm(np.diff(np.array(v["path_km"]), axis=0), axis=1).sum())
    v["speed_m_s"] = speed_m_s
    v["arrival_s"] = float(v.get("start_delay_s") or 0.0) + length_m / speed_m_s


def _oracle_worst(doc: dict):
    """(sysid a, sysid b, t s, distance km, need km) of the worst separation breach by the
    independent checker, or None when every pair keeps d_ss(t)."""
    sc = planner.load_scenario(SCENARIO2)
    vs = doc["vehicles"]
    _, _, breaches = checker.separation(sc, [np.array(v["path_km"]) for v in vs], [v["speed_m_s"] for v in vs],
                                        [v.get("start_delay_s") or 0.0 for v in vs], [v.get("hold_vertex") or 0 for v in vs])
    if not breaches:
        return None
    i, j, t, d, need = min(breaches, key=lambda b: b[3] - b[4])
    return vs[i]["sysid"], vs[j]["sysid"], t, d, need


def _edits(doc: dict):
    """Hand edits a person might make, each keeping speeds within limits and arrivals consistent:
    the start delays removed, then one UAV flown faster or slower."""
    e = json.loads(json.dumps(doc))
    for v in e["vehicles"]:
        if v.get("start_delay_s"):
            v["arrival_s"] -= v["start_delay_s"]
            v["start_delay_s"] = 0.0
    yield "start delays removed", e
    for sysid in (2, 1, 3):
        for speed in (25.0, 15.0):
            e = json.loads(json.dumps(doc))
            _edit_speed(e, sysid, speed)
            yield f"UAV {sysid} at {speed} m/s", e


@pytest.fixture
def edited(tmp_path):
    """A copy of the golden folder whose plan.json was edited so that two UAVs come too close:
    the first of :func:`_edits` for which the independent checker finds a separation breach
    (which one depends on the golden plan of the day)."""
    d = tmp_path / "edited"
    shutil.copytree(GOLDEN, d)
    doc = json.loads((d / "plan.json").read_text())
    for what, e in _edits(doc):
        worst = _oracle_worst(e)
        if worst is not None:
            (d / "plan.json").write_text(json.dumps(e))
            return d, worst
    pytest.fail("no hand edit breaks separation by the independent checker")


def _check_refusal(line: str, prog: str, worst) -> None:
    a, b, t, dist, need = worst
    m = re.search(r"says success but UAVs (\d+) and (\d+) are ([\d.]+) km apart at t = ([\d.]+) s; "
                  r"d_ss requires ([\d.]+) km", line)
    assert line.startswith(f"gcs {prog}: error: ") and m, line
    assert (int(m[1]), int(m[2])) == (a, b)
    assert float(m[3]) == pytest.approx(dist, abs=6e-4)  # printed to the metre
    assert float(m[4]) == pytest.approx(t, abs=0.06)
    assert float(m[5]) == pytest.approx(need, abs=6e-4)


def test_unedited_golden_plan_is_exported(tmp_path, capsys):
    """The golden plan keeps separation by the checker, and the re-check lets it through."""
    assert _oracle_worst(json.loads((GOLDEN / "plan.json").read_text())) is None
    code, out, err = run(capsys, "export", GOLDEN / "plan.json", "--scenario", SCENARIO2, "--out", tmp_path / "o")
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["plan.geojson", "uav1.plan", "uav1.waypoints",
                                                                  "uav2.plan", "uav2.waypoints", "uav3.plan",
                                                                  "uav3.waypoints"]


def test_export_refuses_plan_edited_too_close(edited, tmp_path, capsys):
    folder, worst = edited
    code, out, err = run(capsys, "export", folder / "plan.json", "--scenario", SCENARIO2, "--out", tmp_path / "o")
    assert code == 2
    _check_refusal(error_line(err), "export", worst)
    assert not (tmp_path / "o").exists()  # nothing written


def test_upload_of_the_folder_refuses_it_before_any_link(edited, capsys):
    """``gcs upload DIR``: the folder's plan.json is checked before a vehicle is contacted (the
    port is closed: reaching the link would be a vehicle error, exit 3)."""
    folder, worst = edited
    doc = json.loads((folder / "plan.json").read_text())
    doc["scenario_path"] = str(SCENARIO2)
    (folder / "plan.json").write_text(json.dumps(doc))
    code, out, err = run(capsys, "upload", folder, "--connect", "udpout:127.0.0.1:9", "--timeout", "1")
    assert code == 2
    _check_refusal(error_line(err), "upload", worst)


def test_replay_refuses_it_before_flying(edited, tmp_path, capsys):
    folder, worst = edited
    code, out, err = run(capsys, "replay", folder / "plan.json", "--scenario", SCENARIO2, "--mock",
                         "--out", tmp_path / "r")
    assert code == 2
    _check_refusal(error_line(err), "replay", worst)
    assert not (tmp_path / "r").exists()

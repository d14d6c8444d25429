"""gcs demo end to end: paper scenario 2 on in-process mock vehicles, and its bad input."""
from __future__ import annotations

import json

from tests.support.cli_helpers import error_line, run, run_json


def test_demo_runs_the_whole_job(tmp_path, capsys):
    out = tmp_path / "demo"
    code, doc, err = run_json(capsys, "demo", "--out", out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ok"] == doc["ok"]
    assert (out / "summary.md").read_text().startswith("# Demo: paper-scenario-2")
    assert code == 0, summary.get("error")
    assert summary["plan"]["success"] and len(summary["uploads"]) == 3
    assert all(u["result"] == "accepted" and u["verified"] for u in summary["uploads"])
    assert {c["name"] for c in summary["replay"]["checks"]} == {
        "terrain_clearance", "z_max", "separation", "arrival_spread", "path_deviation"}
    for name in ("terrain_3d", "top_view", "altitude", "convergence", "separation", "replay_tracks",
                 "replay_separation"):
        assert (out / f"{name}.png").read_bytes()[:4] == b"\x89PNG", name
    for s in (1, 2, 3):
        assert (out / "missions" / f"uav{s}.waypoints").exists() and (out / f"track_uav{s}.csv").exists()
    assert (out / "missions" / "plan.geojson").exists()


def test_demo_missing_scenario(tmp_path, capsys):
    code, out, err = run(capsys, "demo", "--out", tmp_path, "--scenario", tmp_path / "nope.toml")
    assert code == 2
    assert error_line(err) == f"gcs demo: error: {tmp_path / 'nope.toml'}: no such file"


def test_demo_scenario_located_relative_to_package():
    from pathlib import Path

    import gcs
    from gcs.app.demo import find_demo_scenario

    p = Path(find_demo_scenario())
    assert p == Path(gcs.__file__).resolve().parent.parent / "missions" / "paper_scenario2.toml"

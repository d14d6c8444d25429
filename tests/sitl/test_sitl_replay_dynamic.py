"""``gcs replay`` with threats that appear in flight on real ArduPilot SITL (issue 10; skipped
with the reason where the binaries are absent): three vehicles at the plan's homes, the whole
command (plan, verified upload, start, flight), the threats learnt at their known_s, the touched
vehicles re-planned and their missions swapped while they fly (gcs.link.swap on the real
firmware), and every check on the real tracks: the five of a replay, threat_clearance and
reaction.  The figures (reaction in vehicle and wall seconds, re-plan CPU, swap wall time) are
printed for the record (pytest -s).
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from gcs.app.inputs import load_scenario
from gcs.app.planning import run_plan
from gcs.app.sitl import SitlFleet, plan_homes

from tests.support.sitl_builds import need_sitl
from tests.sitl.test_sitl_replay import _gcs

REPO = Path(__file__).resolve().parents[2]
SPEEDUP = float(os.environ.get("SITL_DYNAMIC_SPEEDUP", "10"))
CHECKS = {"terrain_clearance", "z_max", "separation", "arrival_spread", "path_deviation",
          "threat_clearance", "reaction"}


def _copter_dynamic(tmp_path) -> Path:
    """paper_scenario2_copter.toml (three default ArduCopters, 8 m/s) with the shipped dynamic
    scenario's two threats on the same paths, their times scaled to the copters' speed (x 2.8:
    the planes' 22.3 m/s against 8): the pop-up on UAV 1's path, the moving one across UAV 3's."""
    text = (REPO / "missions" / "paper_scenario2_copter.toml").read_text()
    text += """
[[threat]]
name = "popup SAM"
x_km = 11.7
y_km = 11.7
radius_km = 1.0
top_km = 2.0
known_s = 1170.0

[[threat]]
name = "moving storm"
x_km = 13.2
y_km = 13.9
radius_km = 0.8
top_km = 2.0
known_s = 1400.0
velocity_km_s = [0.0, 0.0029]
until_s = 3080.0
"""
    p = tmp_path / "paper_scenario2_copter_dynamic.toml"
    p.write_text(text)
    return p


def _replay(kind, scenario_path, tmp_path):
    need_sitl(kind)
    scenario = load_scenario(scenario_path)
    plan = run_plan(scenario)
    homes = plan_homes(plan, scenario)
    with SitlFleet(kind, [1, 2, 3], homes=[homes[s] for s in sorted(homes)], speedup=SPEEDUP) as fleet:
        argv = ["replay", scenario_path, "--out", tmp_path / "out", "--speedup", SPEEDUP, "--json"]
        for u in fleet.urls:
            argv += ["--connect", u]
        t = time.monotonic()
        got = _gcs(*argv, timeout=2400)
        wall = time.monotonic() - t
    doc = json.loads(got.stdout)
    r = doc.get("replay", {})
    checks = {c["name"]: c for c in r.get("checks", [])}
    print(f"\n{kind} {Path(scenario_path).name} at {SPEEDUP:g}x: wall {wall:.0f} s, measured speed-up {r.get('speedup')}")
    for e in r.get("replans", []):
        swaps = ", ".join(f"UAV {w['sysid']} {'ok' if w['ok'] else 'FAILED'} {w['wall_s']:.2f} s wall"
                          for w in e["swaps"])
        print(f"  known {e['known_s']:g} s ({', '.join(e['threats'])}): re-planned {e['replanned']}, holds "
              f"{list(e['holds'])}, re-plan {e['cpu_s']:.2f} s CPU, swaps {swaps or '-'}, reaction "
              f"{e['reaction_s']} s ({e['reaction_wall_s']} s wall): {e['message']}")
    for c in checks.values():
        print(f"  {c['name']}: {c['detail']}")
    assert got.returncode == 0, got.stderr
    assert CHECKS <= set(checks) and all(c["ok"] for c in checks.values()), checks
    assert any(e["replanned"] for e in r["replans"]), r["replans"]
    assert all(w["ok"] for e in r["replans"] for w in e["swaps"])
    return doc


@pytest.mark.timeout(2400)  # 1270 s of flight: ~130 s wall at 10x, several times that on a loaded machine
def test_dynamic_replay_three_planes(tmp_path):
    _replay("plane", REPO / "missions" / "paper_scenario2_dynamic.toml", tmp_path)


@pytest.mark.timeout(2400)  # 3955 s of flight: ~400 s wall at 10x
@pytest.mark.skipif(os.environ.get("GCS_SITL_LONG") != "1",
                    reason="a 3955 s copter flight (about 7 min at 10x) keeps CI over its time budget: "
                           "set GCS_SITL_LONG=1 to run it (passed on 3 ArduCopter SITL on 2026-12-15); "
                           "the planes' dynamic replay runs by default")
def test_dynamic_replay_three_copters(tmp_path):
    _replay("copter", _copter_dynamic(tmp_path), tmp_path)

"""Helpers for the ``gcs`` command's end-to-end tests (main(argv) in-process, or a subprocess)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from gcs.cli import main

REPO = Path(__file__).resolve().parents[2]
SCENARIO2 = REPO / "missions" / "paper_scenario2.toml"


def run(capsys, *argv):
    """(exit code, stdout, stderr) of ``gcs ARGV`` called in-process."""
    capsys.readouterr()
    code = main([str(a) for a in argv])
    got = capsys.readouterr()
    return code, got.out, got.err


def run_json(capsys, *argv):
    """(exit code, parsed JSON document of stdout, stderr) of ``gcs ARGV --json``."""
    code, out, err = run(capsys, *argv, "--json")
    return code, json.loads(out), err


def run_subprocess(*argv, timeout=60, env=None):
    """``python -m gcs ARGV`` as a child process: CompletedProcess with text stdout/stderr."""
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "gcs", *map(str, argv)], capture_output=True, text=True,
                          timeout=timeout, env=e)


def error_line(err: str) -> str:
    """The one error line of stderr (asserting there is exactly one line, and no traceback)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err, err
    assert len(lines) == 1, err
    return lines[0]


SMALL_TOML = """
name = "cli-small"
[origin]
lat_deg = -35.363261
lon_deg = 149.165230
alt_m = 584.0
[airspace]
x_km = [0.0, 6.0]
y_km = [0.0, 6.0]
z_max_km = 1.0
[terrain]
kind = "peaks"
peaks = [ { x_km = 3.0, y_km = 5.0, height_km = 0.25, sx_km = 1.0, sy_km = 1.0 } ]
[constraints]
clearance_km = 0.1
max_turn_deg = 60.0
max_segment_km = 2.0
safe_distance_km = 1.0
final_safe_distance_km = 0.2
final_phase_fraction = 0.85
[mission]
firmware = "ardupilot"
frame = "relative"
end = "loiter"
takeoff_alt_m = 100.0
""" + "".join(f"""
[[vehicle]]
sysid = {s}
start_km = [0.5, {y}, 0.0]
goal_km = [5.5, {y}, 0.45]
cruise_speed_m_s = 20.0
min_speed_m_s = 14.0
max_speed_m_s = 28.0
max_bank_deg = 30.0
""" for s, y in ((1, 1.0), (2, 3.0), (3, 5.0)))


def small_plan_dir(folder: Path, toml: str | None = None) -> Path:
    """A small scenario and a hand-made plan of it (straight, gently climbing paths 2 km apart, over
    a 250 m hill under UAV 3), saved with ``gcs.app.planning.save_plan`` and exported as .waypoints.

    Hand-made so the replay tests test the replay, not the planner of the day: takeoff to 0.105 km
    (5 m above the clearance at the hill's foot, so the plan.json re-check passes it), a 2.5 % climb to 0.45 km by x = 3 km (over the hill, 0.45 - 0.25 = 200 m above its top), level
    to the goal.  Flights take about 270 s of vehicle time.  ``toml``: the scenario's text
    (default :data:`SMALL_TOML`; e.g. with a ``[[no_fly]]`` zone the paths keep clear of).
    """
    import numpy as np

    from planner import PlanResult, VehiclePlan, scenario_from_dict
    import tomllib

    from gcs.app.export import export
    from gcs.app.planning import save_plan

    folder.mkdir(parents=True, exist_ok=True)
    sc_path = folder / "small.toml"
    text = SMALL_TOML if toml is None else toml
    sc_path.write_text(text)
    scenario = scenario_from_dict(tomllib.loads(text), source=str(sc_path))
    vps = []
    lengths = []
    paths = []
    for v in scenario.vehicles:
        y = v.start_km[1]
        p = np.array([[0.5, y, 0.0], [0.5, y, 0.105], [1.75, y, 0.275], [3.0, y, 0.45], [4.25, y, 0.45],
                      [5.5, y, 0.45]])
        paths.append(p)
        lengths.append(float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))))
    T = max(lengths) * 1000 / 20.0
    for v, p, L in zip(scenario.vehicles, paths, lengths):
        straight = float(np.linalg.norm(np.subtract(v.goal_km, v.start_km)))
        vps.append(VehiclePlan(v.sysid, p, L, straight, L * 1000 / T, T))
    plan = PlanResult(scenario=scenario.name, algorithm="hand", success=True, message="hand-made",
                      vehicles=tuple(vps), best_sysid=1, min_separation_km=2.0, min_separation_margin_km=1.0,
                      arrival_spread_s=0.0, history={}, nit=0, seconds=0.0)
    save_plan(plan, folder / "plan.json", scenario)
    export(plan, scenario, folder, ("waypoints",))
    return folder

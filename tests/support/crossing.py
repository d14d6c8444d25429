"""A crossing of two ArduPlanes kept apart by timing alone (the separation monitor's tests and
bench/sepmon_bench.py): UAV 1 flies east, UAV 2 north across its line, UAV 2 at the crossing
about 40 s after UAV 1 (some 600 m apart at their closest, d_ss 300 m), both at 20 m/s; a hand-made
plan, saved and exported as .waypoints.  km, s."""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from gcs.app.export import export
from gcs.app.planning import save_plan
from planner import PlanResult, VehiclePlan, scenario_from_dict

CROSS_TOML = """
name = "crossing"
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
peaks = [ { x_km = 5.8, y_km = 0.2, height_km = 0.01, sx_km = 0.1, sy_km = 0.1 } ]
[constraints]
clearance_km = 0.1
max_turn_deg = 60.0
max_segment_km = 2.0
safe_distance_km = 0.3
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
start_km = {a}
goal_km = {b}
cruise_speed_m_s = 20.0
min_speed_m_s = 12.0
max_speed_m_s = 28.0
max_bank_deg = 30.0
""" for s, a, b in ((1, [0.5, 3.8, 0.0], [5.5, 3.8, 0.2]), (2, [3.0, 0.5, 0.0], [3.0, 5.5, 0.2])))

PATHS = {1: [[0.5, 3.8, 0.0], [0.5, 3.8, 0.105], [1.5, 3.8, 0.2], [3.0, 3.8, 0.2], [4.5, 3.8, 0.2], [5.5, 3.8, 0.2]],
         2: [[3.0, 0.5, 0.0], [3.0, 0.5, 0.105], [3.0, 1.5, 0.2], [3.0, 3.0, 0.2], [3.0, 4.5, 0.2], [3.0, 5.5, 0.2]]}


def crossing_dir(folder: Path):
    """(folder, scenario, plan, missions) of the crossing, written into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "crossing.toml").write_text(CROSS_TOML)
    sc = scenario_from_dict(tomllib.loads(CROSS_TOML), source=str(folder / "crossing.toml"))
    paths = {s: np.array(p) for s, p in PATHS.items()}
    L = {s: float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) for s, p in paths.items()}
    T = max(L.values()) * 1000 / 20.0
    vps = tuple(VehiclePlan(s, paths[s], L[s], L[s], L[s] * 1000 / T, T) for s in (1, 2))
    plan = PlanResult(scenario=sc.name, algorithm="hand", success=True, message="hand-made", vehicles=vps,
                      best_sysid=1, min_separation_km=0.5, min_separation_margin_km=0.2, arrival_spread_s=0.0,
                      history={}, nit=0, seconds=0.0)
    save_plan(plan, folder / "plan.json", sc)
    missions, _ = export(plan, sc, folder, ("waypoints",))
    return folder, sc, plan, missions

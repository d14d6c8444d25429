"""The separation monitor against a late vehicle: closest approach with and without it (figures).

Flies a planned folder (default missions/paper_scenario2: UAV 1 and UAV 2 are kept apart by
timing alone, a slip of 32 s breaks their D = 1 km) on mock ArduPlanes in wind, with one vehicle
held ``N`` seconds (``MockFleet.stall``, a plane circling where it is) soon after its take-off,
each case once with the monitor (gcs.flight.sepmon, its default settings) and once without.  The
separation flown is judged by bench.oracle.flown on the vehicles' own simulated tracks (not on
the ground station's telemetry); per case it prints the least distance - d_ss(t) (m; negative:
a breach) and where, the replay's separation and arrival-spread checks, and the monitor's actions.

    python -m bench.sepmon_bench                                      # UAV 1 and 2, N = 30, 60, 90 s
    python -m bench.sepmon_bench --late 2=45 --wind 10,200,2 --speedup 50
    python -m bench.sepmon_bench --folder out/s2 --late 1=60,3=60 --seed 7
    python -m bench.sepmon_bench --crossing --late 1=20,1=45,1=70     # the tests' crossing

Results: bench/results/sepmon_bench.txt.  Figures, never assertions
(tests/integration/test_sepmon_mock.py holds the behaviour).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from bench.oracle.flown import enu_km, flown_separation
from gcs.app.inputs import load_inputs, missions_to_fly
from gcs.app.mock import mock_homes, start_mock_fleet
from gcs.app.replay import MonitorSettings, upload_and_replay
from sitl_mock.wind import Wind
from tests.support.crossing import crossing_dir

REPO = Path(__file__).resolve().parents[1]


def fly_case(folder, scenario_file, sysid: int, late_s: float, wind: Wind, speedup: float, seed: int,
             monitor: bool, after_arm_s: float) -> dict:
    """One flight: the figures of one row."""
    scenario, plan, _ = load_inputs(folder, scenario_file)
    missions = missions_to_fly(scenario, plan, folder)
    fleet = start_mock_fleet(scenario, list(missions), speedup=speedup, homes=mock_homes(plan, scenario),
                             wind=wind, seed=seed)
    t0 = time.monotonic()
    try:
        if late_s > 0:
            fleet.stall(sysid, late_s, after_arm_s=after_arm_s)
        with tempfile.TemporaryDirectory() as out:
            res = upload_and_replay(scenario, plan, missions, out, connection=fleet.urls[sysid], speedup=speedup,
                                    pictures=False, separation=MonitorSettings() if monitor else None,
                                    pause=fleet).result
        tracks = {s: [(p.time_s, p.lat, p.lon, p.alt_amsl_m) for p in fleet.track(s)] for s in missions}
        start = min(next(p.time_s for p in fleet.track(s) if p.armed) for s in missions)
    finally:
        fleet.stop()
    o, c = scenario.origin, scenario.constraints
    enu = {s: enu_km(tr, (o.lat_deg, o.lon_deg, o.alt_m)) for s, tr in tracks.items()}
    T = max(vp.arrival_s for vp in plan.vehicles)
    got = [a for a in res.arrivals.values() if a is not None] or [T]
    judge = dict(t_lm_s=c.final_phase_fraction * T, D_km=c.safe_distance_km, d_km=c.final_safe_distance_km)
    margin, (a, b, t, d, need) = flown_separation(enu, start, start + max(got), **judge)
    cruise, _ = flown_separation(enu, start, start + min(got), **judge)
    checks = {k.name: k for k in res.checks}
    acts = [x for x in res.separation_actions if x.kind in ("speed", "hold", "layer")]
    kinds = ",".join(f"{x.kind}{x.sysid}" for x in acts) or "-"
    nones = sum(1 for x in res.separation_actions if x.kind == "none")
    return {"margin_m": 1000 * margin, "cruise_m": 1000 * cruise, "nones": nones, "where": f"UAV {a}-{b} {1000 * d:.0f} m at t={t:.0f} s (d_ss {1000 * need:.0f})",
            "sep_ok": checks["separation"].ok, "spread_s": checks["arrival_spread"].value,
            "actions": f"{len(acts)} ({kinds})", "wall_s": time.monotonic() - t0}


def _late(text: str) -> list[tuple[int, float]]:
    out = []
    for part in text.split(","):
        s, _, n = part.partition("=")
        out.append((int(s), float(n)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--folder", default=str(REPO / "missions" / "paper_scenario2"), help="a planned folder")
    ap.add_argument("--crossing", action="store_true", help="fly tests.support.crossing instead (two planes "
                    "crossing 40 s apart, d_ss 300 m; the separation monitor's test case)")
    ap.add_argument("--scenario", default=None, help="its scenario (default: the one its plan.json names; "
                    "missions/paper_scenario2.toml for the default folder)")
    ap.add_argument("--late", type=_late, default=_late("1=30,1=60,1=90,2=30,2=60,2=90"),
                    help="SYSID=SECONDS,...: the vehicle held and for how long, one case each")
    ap.add_argument("--after-arm-s", type=float, default=40.0, help="when the hold begins (s after arming)")
    ap.add_argument("--wind", default="7,250,1.5", help="SPEED,FROM_DEG[,TURB[,GUST]] (sitl-mock --wind)")
    ap.add_argument("--speedup", type=float, default=100.0)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    wind = Wind.parse(a.wind)
    if a.crossing:
        a.folder = str(crossing_dir(Path(tempfile.mkdtemp(prefix="crossing-")))[0])
        a.scenario = str(Path(a.folder) / "crossing.toml")
    if a.scenario is None and Path(a.folder) == REPO / "missions" / "paper_scenario2":
        a.scenario = str(REPO / "missions" / "paper_scenario2.toml")
    print(f"{a.folder}: wind {a.wind}, hold {a.after_arm_s:g} s after arming, speed-up {a.speedup:g}, seed {a.seed}")
    print("margin: least distance - d_ss(t) flown (m), to the last arrival (as the replay's check) and to the "
          "first (while every vehicle is on its way); actions: the monitor's, 'no action' lines in brackets")
    print(f"{'late':>10} {'monitor':>7} {'margin m':>9} {'to 1st m':>8} {'sep check':>9} {'spread s':>8} "
          f"{'actions':<28} {'wall s':>6}  closest to d_ss")
    for s, n in a.late:
        for mon in (False, True):
            r = fly_case(a.folder, a.scenario, s, n, wind, a.speedup, a.seed, mon, a.after_arm_s)
            acts = r['actions'] + (f" [{r['nones']}]" if r['nones'] else "")
            print(f"{f'UAV {s} {n:g} s':>10} {'on' if mon else 'off':>7} {r['margin_m']:9.0f} {r['cruise_m']:8.0f} "
                  f"{'ok' if r['sep_ok'] else 'FAILED':>9} {r['spread_s']:8.1f} {acts:<28} "
                  f"{r['wall_s']:6.1f}  {r['where']}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

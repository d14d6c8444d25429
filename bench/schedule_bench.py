"""Schedule benchmark: do plans hold with a vehicle off its schedule, how long do missions take, and
do they hold in wind?  Every figure is judged by the independent oracle (bench/oracle) with its own
time model (each leg's commanded speed in its own wind model) and its own lower bound.

For each scenario and seed: planner.plan's success and CPU seconds (``time.process_time``), the
mission time against the oracle's lower bound (the longest start-to-goal straight line at top
ground speed), the smallest start hold, the plan's own tolerated slip, how many of the 2V shifts
of one vehicle's whole schedule by +-``--shift`` s break d_ss(t) (the oracle's exact check, T_lm
kept), and the oracle's other findings.  ``--wind S`` plans in S m/s of wind from each of 8
directions (every 45 degrees); ``--speeds`` sets ``[mission] speeds``; ``--export`` builds each
successful plan's missions (gcs.mission.build, with its own checks); ``--judge PLAN.json`` judges a
plan written earlier (by any version) instead of planning.
Run: ``python -m bench.schedule_bench SCENARIO.toml ... [--seeds N] [--wind 8] [--speeds one]``.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import planner
from bench.oracle import checker
from gcs.mission.build import MissionError, build_missions
from bench.oracle.timing import mission_lower_bound


def judge(sc, r, shift_s, export=False):
    """(mission s, bound s, smallest hold s, shifts that break, shifts tried, oracle problems and,
    with ``export``, the mission builder's refusal)."""
    motion, _ = checker.plan_motion(sc, r)
    broken = checker.shift_breaches(sc, motion, shift_s, steps=(-1.0, 1.0)) if len(r.vehicles) > 1 else []
    problems = checker.check_plan(sc, r, skip=("schedule",))
    if export and r.success:
        try:
            build_missions(r, sc)
        except MissionError as e:
            problems.append(f"export refused: {e}")
    T = max(v.arrival_s for v in r.vehicles)
    hold0 = min(v.start_delay_s for v in r.vehicles)
    return T, mission_lower_bound(sc), hold0, len(broken), 2 * len(r.vehicles), problems


def runs(a):
    """(label, scenario, plan or None, cpu s) of every run the arguments ask for."""
    for path in a.scenarios:
        sc = planner.load_scenario(path)
        if a.speeds:
            sc = sc.replace(mission={"speeds": a.speeds})
        if a.tolerance is not None:
            sc = sc.replace(constraints={"schedule_tolerance_s": a.tolerance})
        if a.judge:
            yield os.path.basename(a.judge), sc, planner.PlanResult.load(a.judge), float("nan")
            continue
        winds = [None] if a.wind is None else [(a.wind, 45.0 * k) for k in range(8)]
        for w in winds:
            scw = sc if w is None else sc.replace(environment={"wind_speed_m_s": w[0], "wind_from_deg": w[1]})
            for seed in range(1, a.seeds + 1):
                t0 = time.process_time()
                r = planner.plan(scw, rng=seed)
                label = f"{sc.name} seed {seed}" + ("" if w is None else f" wind {w[0]:g} from {w[1]:03.0f}")
                yield label, scw, r, time.process_time() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="+")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--shift", type=float, default=30.0, help="the shift of one vehicle's schedule judged (s)")
    ap.add_argument("--wind", type=float, default=None, help="plan in this wind (m/s) from 8 directions")
    ap.add_argument("--speeds", choices=("one", "per-leg"), default=None)
    ap.add_argument("--tolerance", type=float, default=None, help="override schedule_tolerance_s")
    ap.add_argument("--judge", default=None, help="judge this plan.json instead of planning")
    ap.add_argument("--export", action="store_true", help="build every successful plan's missions too")
    a = ap.parse_args(argv)
    ratios, cpus, fails = [], [], 0
    print(f"{'run':44s} {'ok':>3s} {'cpu s':>6s} {'mission':>8s} {'bound':>6s} {'ratio':>6s} {'hold0':>6s} "
          f"{'slip s':>7s} {'broken':>7s}  oracle")
    for label, sc, r, cpu in runs(a):
        if not r.vehicles:
            print(f"{label:44s}  no  {cpu:6.1f}  {r.message}")
            fails += 1
            continue
        T, bound, hold0, broken, tried, problems = judge(sc, r, a.shift, a.export)
        ratios.append(T / bound)
        cpus.append(cpu)
        fails += (not r.success) or bool(problems) or broken > 0
        slip = getattr(r, "tolerated_slip_s", float("nan"))
        print(f"{label:44s} {'yes' if r.success else 'no':>3s} {cpu:6.1f} {T:8.0f} {bound:6.0f} {T / bound:6.3f} "
              f"{hold0:6.0f} {slip:7.1f} {broken:3d}/{tried:<3d}  {'; '.join(problems)[:160] or 'clean'}"
              + ("" if r.success else f"  [{r.message[:120]}]"))
        sys.stdout.flush()
    if ratios:
        print(f"mission / bound: mean {statistics.mean(ratios):.3f}, worst {max(ratios):.3f}; cpu mean "
              f"{statistics.mean(cpus):.1f} s, worst {max(cpus):.1f} s; runs failing or broken by a "
              f"{a.shift:g} s shift: {fails}")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())

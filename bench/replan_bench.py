"""Re-planning benchmark (issue 10 item 6): CPU time of ``planner.replan`` against the number of
vehicles (3, 5, 10 UAVs: paper scenario 2 and bench/scenarios/paper2_5uav.toml, paper2_10uav.toml)
and of threats (1, 2, 4).

Each scenario is planned once (its own seed); then, for each threat count n, n threats are placed
on the paths of n different vehicles (spread over the fleet), where the plan has each vehicle at
55 % of the flight, known at 35 % of the flight: odd-numbered threats are static (radius 0.8 km),
even-numbered ones move at 6 m/s across the vehicle's course (radius 0.7 km, centre on the path
at the vehicle's time).  Every vehicle's state is the plan's at the known time; ``replan`` runs
once per re-planning seed, cold (without the threat-free lattice replan keeps between calls on
the same scenario), and once more warm (with it).  CPU is process time (``time.process_time``), so a loaded machine
counts only this process's work.  Target: <= 1 s CPU for 3 UAVs and one threat.

    .venv/bin/python -m bench.replan_bench [--seeds 1 2 3] [--out bench/results/replan_bench.txt]
    .venv/bin/python -m bench.replan_bench --shipped     # the shipped dynamic scenario's re-plans
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

import planner  # noqa: E402
from planner.replan import clear_cache  # noqa: E402
from bench.oracle import threats as oracle  # noqa: E402

SCENARIOS = {3: os.path.join(ROOT, "missions", "paper_scenario2.toml"),
             5: os.path.join(ROOT, "bench", "scenarios", "paper2_5uav.toml"),
             10: os.path.join(ROOT, "bench", "scenarios", "paper2_10uav.toml")}


def threats_for(p, n: int, known_frac=0.35, hit_frac=0.55):
    """n threats on the paths of n vehicles spread over the fleet (see the module docstring)."""
    T = max(v.arrival_s for v in p.vehicles)
    known, t_hit = known_frac * T, hit_frac * T
    ids = [v.sysid for v in p.vehicles]
    out = []
    for i in range(n):
        sysid = ids[(i * len(ids)) // n]
        s = planner.state_on_plan(p, sysid, t_hit)
        if i % 2 == 0:
            out.append(planner.Threat(f"T{i + 1}", s.x_km, s.y_km, 0.8, 2.0, known))
        else:  # across the course, 6 m/s, on the path at t_hit
            vx, vy = -0.006 * math.sin(s.heading_rad), 0.006 * math.cos(s.heading_rad)
            dt = t_hit - known
            out.append(planner.Threat(f"T{i + 1}", s.x_km - vx * dt, s.y_km - vy * dt, 0.7, 2.0, known, (vx, vy)))
    return known, out


def one(sc, p, n, seed, cold=True):
    """(CPU s, ReplanResult, new paths inside a threat by the oracle); ``cold``: without the
    lattice replan keeps from an earlier call on the same scenario."""
    t, ths = threats_for(p, n)
    states = {v.sysid: planner.state_on_plan(p, v.sysid, t) for v in p.vehicles}
    if cold:
        clear_cache()
    c0 = time.process_time()
    res = planner.replan(sc, p, t, states, ths, rng=seed)
    cpu = time.process_time() - c0
    # the oracle's word on the new paths: none inside a threat at any time it flies
    inside = sum(bool(oracle.intrusions(res.plan.vehicle(s).path_km, t, res.plan.vehicle(s).speed_m_s, ths))
                 for s in res.replanned)
    return cpu, res, inside


def shipped(path: str) -> list[str]:
    """The shipped dynamic scenario: where each threat meets the first plan (oracle, dense
    sampling), then one re-plan at each threat's known_s on the plan in force then."""
    sc = planner.load_scenario(path)
    p = planner.plan(sc)
    out = [f"{os.path.relpath(path, ROOT)}: first plan: {p.message}"]
    for th in sc.threats:
        for vp in p.vehicles:
            tm = dict(delay_s=getattr(vp, "start_delay_s", 0.0), hold_vertex=getattr(vp, "hold_vertex", 0))
            hit = oracle.intrusions(vp.path_km, 0.0, vp.speed_m_s, [th], **tm)
            d = oracle.min_distance_km(vp.path_km, 0.0, vp.speed_m_s, [th], **tm)
            what = (f"enters it at t = {hit[0][1]:.0f} s, {1000 * hit[0][2]:.0f} m deep" if hit
                    else f"stays {1000 * d:.0f} m from its wall" if math.isfinite(d) else "never near it")
            out.append(f"  {th.ident} (known at {th.known_s:.0f} s): planned UAV {vp.sysid} {what}")
    cur, start = p, {v.sysid: 0.0 for v in p.vehicles}
    for th in sc.threats:
        t = th.known_s
        states = {v.sysid: planner.state_on_plan(cur, v.sysid, t, start[v.sysid]) for v in cur.vehicles}
        known = [x for x in sc.threats if x.known_s <= t]
        c0 = time.process_time()
        res = planner.replan(sc, cur, t, states, known)
        cpu = time.process_time() - c0
        out.append(f"  re-plan at t = {t:.0f} s: {cpu:.3f} s CPU; {res.message}; success {res.success}")
        for s in res.replanned:
            vp = res.plan.vehicle(s)
            d = oracle.min_distance_km(vp.path_km, t, vp.speed_m_s, sc.threats)
            out.append(f"    UAV {s}: new path {vp.length_km:.2f} km at {vp.speed_m_s:.2f} m/s, arrives at "
                       f"{res.arrival_abs_s[s]:.1f} s; nearest threat wall {1000 * d:.0f} m (oracle); "
                       f"first turn {oracle.first_turn_deg(vp.path_km, states[s].heading_rad):.1f} deg from its heading")
        out.append(f"    arrival spread {res.arrival_spread_s:.2f} s; min separation {1000 * res.plan.min_separation_km:.0f} m")
        cur, start = res.plan, res.start_s
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3], help="re-planning seeds (default 1 2 3)")
    ap.add_argument("--out", help="also write the table to this file")
    ap.add_argument("--shipped", nargs="?", const=os.path.join(ROOT, "missions", "paper_scenario2_dynamic.toml"),
                    help="only the shipped dynamic scenario (default missions/paper_scenario2_dynamic.toml)")
    a = ap.parse_args(argv)
    if a.shipped:
        lines = shipped(a.shipped)
        print("\n".join(lines))
        if a.out:
            with open(a.out, "w") as f:
                f.write("\n".join(lines) + "\n")
        return 0
    lines = [f"replan_bench: planner.replan CPU s (process time), seeds {' '.join(map(str, a.seeds))}; "
             f"threats known at 35 % of the flight, on the paths at 55 %",
             f"{'UAVs':>4} {'threats':>7} {'median s':>8} {'max s':>6} {'warm s':>6} {'replanned':>9} {'holds':>5} "
             f"{'success':>7} {'in threat':>9} {'spread s':>8}"]
    print(lines[0])
    print(lines[1])
    for V, path in SCENARIOS.items():
        sc = planner.load_scenario(path)
        p = planner.plan(sc)
        if not p.success:
            lines.append(f"{V:>4}  first plan failed: {p.message}")
            print(lines[-1])
            continue
        for n in (1, 2, 4):
            runs = [one(sc, p, n, s) for s in a.seeds]
            cpus = [r[0] for r in runs]
            warm = one(sc, p, n, a.seeds[0], cold=False)[0]  # the lattice kept from the call before
            rep = statistics.mean(len(r[1].replanned) for r in runs)
            holds = statistics.mean(len(r[1].holds) for r in runs)
            ok = sum(r[1].success for r in runs)
            inside = sum(r[2] for r in runs)
            spread = max(r[1].arrival_spread_s for r in runs)
            lines.append(f"{V:>4} {n:>7} {statistics.median(cpus):>8.3f} {max(cpus):>6.3f} {warm:>6.3f} {rep:>9.1f} {holds:>5.1f} "
                         f"{ok:>4}/{len(runs):<2} {inside:>9} {spread:>8.1f}")
            print(lines[-1], flush=True)
    target = [ln for ln in lines[2:] if ln.split()[:2] == ["3", "1"]]
    if target:
        med = float(target[0].split()[2])
        lines.append(f"target <= 1 s CPU for 3 UAVs and one threat: median {med:.3f} s "
                     f"({'met' if med <= 1.0 else 'NOT met'})")
        print(lines[-1])
    if a.out:
        with open(a.out, "w") as f:
            f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

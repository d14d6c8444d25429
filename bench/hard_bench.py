"""Hard benchmark: the current planner against an independent reference optimum and OMPL BIT*.

For every scenario in bench/scenarios/ and seeds 1..N (``--seeds``, default 3; ``--full`` = 10):
planner.plan(scenario, rng=seed), its success, CPU seconds (``time.process_time``), every
vehicle's length / reference (bench/oracle/reference.py), the independent checker's verdict on
every returned success (bench/oracle/checker.py), and BIT* (optional ``bench`` extra) planning each
UAV alone with the planner's own CPU time per UAV: its ratio, and whether its paths keep the turn
limit and, flown at equal-arrival speeds, the separation d_ss(t).  Lengths in km, times in s.
Run: ``python -m bench.hard_bench [--full] [--scenarios NAME ...]`` (progress goes to stderr).
"""
from __future__ import annotations

import argparse
import collections
import glob
import math
import os
import platform
import re
import statistics
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

import planner  # noqa: E402
from bench.oracle import bitstar as bit  # noqa: E402
from bench.oracle import checker  # noqa: E402
from bench.oracle.reference import reference  # noqa: E402


def equal_arrival(scenario, paths):
    """Speeds (m/s) for equal arrival within each vehicle's limits (own rule: T = mean L/cruise, clipped)."""
    L = np.array([1000.0 * np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in paths])
    vs = scenario.vehicles
    lo = max(L[k] / v.max_speed_m_s for k, v in enumerate(vs))
    hi = min(L[k] / v.min_speed_m_s for k, v in enumerate(vs))
    T = float(np.mean([L[k] / v.cruise_speed_m_s for k, v in enumerate(vs)]))
    T = min(max(T, lo), hi) if lo <= hi else 0.5 * (lo + hi)
    return [min(max(L[k] / T, v.min_speed_m_s), v.max_speed_m_s) for k, v in enumerate(vs)]


def split_legs(p, max_km):
    """The same polyline with legs cut to <= max_km (eq. 17); the length does not change."""
    out = [p[0]]
    for a, b in zip(p[:-1], p[1:]):
        k = max(1, int(math.ceil(np.linalg.norm(b - a) / max_km - 1e-9)))
        out.extend(a + (b - a) * (i / k) for i in range(1, k + 1))
    return np.array(out)


def cause(msg: str) -> str:
    """A short class of a planner failure message."""
    for key, name in (("no free route", "no route"), ("no ant reached", "no route"), ("apart at t", "separation"),
                      ("turn radius", "short leg"), ("turn", "turn"), ("speed", "speed"), ("clearance", "clearance")):
        if key in msg:
            return name
    return "other"


def run_scenario(path, seeds, use_bit, refs_out):
    sc = planner.load_scenario(path)
    name = os.path.splitext(os.path.basename(path))[0]
    t = time.process_time()
    refs = {v.sysid: reference(sc, v) for v in sc.vehicles}
    ref_cpu = time.process_time() - t
    refs_out.append((name, refs, ref_cpu))
    row = collections.defaultdict(list)
    for seed in seeds:
        t = time.process_time()
        r = planner.plan(sc, rng=seed)
        cpu = time.process_time() - t
        row["cpu"].append(cpu)
        if r.success:
            bad = checker.check_plan(sc, r)
            row["ok"].append(not bad)
            row["bad"].extend(bad[:2])
            row["ratio"].extend(vp.length_km / refs[vp.sysid].length_km for vp in r.vehicles)
        else:
            row["fail"].append(r.message)
        for k in ("de_changed_fraction", "de_acceptance"):  # DE figures, if the planner exposes them
            if hasattr(r, k):
                row[k].append(getattr(r, k))
        if use_bit:
            budget = cpu / len(sc.vehicles)
            paths = []
            for v in sc.vehicles:
                p, L = bit.bitstar(sc, v, budget, seed)
                if p is None:
                    row["bit_fail"].append(1)
                    continue
                paths.append(split_legs(p, sc.constraints.max_segment_km))
                row["bit_ratio"].append(L / refs[v.sysid].length_km)
                vs = checker.check_path(sc, v, paths[-1])
                row["bit_turn_ok"].append(not any(x.kind == "turn" for x in vs))
                row["bit_feasible"].append(not any(x.kind not in ("turn", "fillet") for x in vs))
            if len(paths) == len(sc.vehicles) and len(paths) > 1:
                row["bit_sep_ok"].append(not checker.separation(sc, paths, equal_arrival(sc, paths))[2])
        print(f"  {name} seed {seed}: {'ok' if r.success else 'FAIL'} {cpu:.2f} s {'' if r.success else r.message[:100]}",
              file=sys.stderr, flush=True)
    return name, len(sc.vehicles), row


def pct(xs):
    return f"{sum(xs)}/{len(xs)}" if xs else "-"


def stat(xs, f):
    return f"{f(xs):.3f}" if xs else "-"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds 1..N per scenario (default 3)")
    ap.add_argument("--full", action="store_true", help="seeds 1..10")
    ap.add_argument("--scenarios", nargs="*", help="scenario names (default: all of bench/scenarios)")
    ap.add_argument("--no-bitstar", action="store_true", help="skip the OMPL BIT* column")
    a = ap.parse_args(argv)
    seeds = list(range(1, (10 if a.full else a.seeds) + 1))
    files = sorted(glob.glob(os.path.join(HERE, "scenarios", "*.toml")))
    if a.scenarios:
        files = [f for f in files if os.path.splitext(os.path.basename(f))[0] in a.scenarios]
    use_bit = bit.AVAILABLE and not a.no_bitstar
    print(f"# command: python -m bench.hard_bench {' '.join(argv if argv is not None else sys.argv[1:])}".rstrip())
    print(f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.python_version()}, {os.cpu_count()} cores; "
          f"seeds {seeds[0]}..{seeds[-1]}; BIT*: {'OMPL BIT* at the planner CPU time per UAV' if use_bit else 'skipped: ' + (bit.WHY or '--no-bitstar')}")
    print("# ratio = length / reference (per vehicle, over successful runs); ok = feasible by bench/oracle/checker.py")
    print()
    refs_out, rows = [], []
    for f in files:
        rows.append(run_scenario(f, seeds, use_bit, refs_out))
    hdr = (f"{'scenario':20} {'uav':>3} {'success':>7} {'feasible':>8} {'best r':>6} {'mean r':>6} {'worst r':>7} {'cpu s':>6} {'max s':>6} "
           f"{'BIT* ok':>7} {'BIT* r':>6} {'BIT* wr':>7} {'turns':>5} {'sep':>5}")
    print(hdr)
    allr, allb = [], []
    for name, n, row in rows:
        succ = len(seeds) - len(row["fail"])
        allr += row["ratio"]
        allb += row["bit_ratio"]
        nb = len(row["bit_ratio"]) + len(row["bit_fail"])
        bok = f"{len(row['bit_ratio'])}/{nb}" if nb else "-"
        print(f"{name:20} {n:>3} {f'{succ}/{len(seeds)}':>7} {pct(row['ok']):>8} {stat(row['ratio'], min):>6} {stat(row['ratio'], statistics.fmean):>6} "
              f"{stat(row['ratio'], max):>7} {statistics.fmean(row['cpu']):6.2f} {max(row['cpu']):6.2f} "
              f"{bok:>7} {stat(row['bit_ratio'], statistics.fmean):>6} "
              f"{stat(row['bit_ratio'], max):>7} {pct(row['bit_turn_ok']):>5} {pct(row['bit_sep_ok']):>5}")
    print()
    print(f"over the set: planner mean ratio {stat(allr, statistics.fmean)}, worst {stat(allr, max)}; "
          f"BIT* mean ratio {stat(allb, statistics.fmean)}, worst {stat(allb, max)}")
    print("(turns = BIT* runs per vehicle keeping the turn limit; sep = BIT* runs keeping d_ss(t) at equal-arrival speeds)")
    de = [(name, row) for name, _, row in rows if row.get("de_changed_fraction")]
    print("DE figures: " + ("; ".join(f"{n}: changed {statistics.fmean(r['de_changed_fraction']):.4f}, accepted "
                                       f"{statistics.fmean(r['de_acceptance']):.3f}" for n, r in de) if de else
                            "the planner's PlanResult exposes none (no de_changed_fraction / de_acceptance)"))
    print()
    print("failures by cause (planner message classes) and one example each:")
    for name, _, row in rows:
        if row["fail"]:
            c = collections.Counter(cause(m) for m in row["fail"])
            ex = {}
            for m in row["fail"]:
                ex.setdefault(cause(m), m)
            print(f"  {name}: " + ", ".join(f"{k} x{v}" for k, v in c.items()))
            for k, m in ex.items():
                print(f"      {k}: {re.sub(chr(10), ' ', m)[:160]}")
        if row["bad"]:
            print(f"  {name}: CHECKER found violations in returned successes: {row['bad'][:3]}")
    print()
    print("reference optimum per vehicle (bench/oracle/reference.py; turns = keeps eq. 18; verified = checker finds nothing else):")
    for name, refs, cpu in refs_out:
        print(f"  {name:20} " + "  ".join(f"{k}: {r.length_km:.3f}{'' if r.turns_ok else ' (turns>lim)'}{'' if not r.violations else ' UNVERIFIED'}"
                                          for k, r in refs.items()) + f"   [{cpu:.1f} s]")


if __name__ == "__main__":
    main()

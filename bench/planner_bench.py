"""Planner benchmark: ACO vs MMACO vs MMACO-DE on the paper's scenarios and low_ceiling.

For each scenario and algorithm, ``--seeds`` runs (default 10): mean and best final path length
per vehicle, mean length / straight-line bound, plans that failed, constraint violations found by
the independent checker bench/oracle/checker.py in every returned plan (must be 0), CPU seconds per
plan (process time), ant evaluations per plan, and for MMACO-DE the mean fraction of pheromone
entries a DE trial changes and the share of trials greedy selection keeps.  The paper's reported
lengths are printed beside ours.  ``--equal-evals``: ACO and MMACO walk twice the ants per
iteration (MMACO-DE walks every colony twice, once on its trial matrix), so all three spend the
same ant evaluations.  Run: ``python -m bench.planner_bench [--equal-evals]``.
"""
from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

import planner  # noqa: E402
from bench.oracle import checker  # noqa: E402

SCENARIOS = ["paper_scenario1.toml", "paper_scenario2.toml", "low_ceiling.toml"]
ALGOS = ["aco", "mmaco", "mmaco-de"]
# the paper's Table 2/3 (km); note 25.122 is below the straight-line bound of its own endpoints
PAPER = {
    ("paper_scenario1.toml", "aco"): {1: 29.121},
    ("paper_scenario1.toml", "mmaco-de"): {1: 25.122},
    ("paper_scenario2.toml", "mmaco-de"): {1: 30.124, 2: 27.221, 3: 23.54},
}


def recheck(scenario, result) -> int:
    """Violations of a returned plan found by bench/oracle/checker.py (no code shared with plan())."""
    return len(checker.check_plan(scenario, result))


def _pct(xs) -> str:
    xs = [x for x in xs if x == x]  # drop NaN
    return f"{100 * statistics.fmean(xs):.2f}%" if xs else "-"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--scenarios", nargs="*", default=SCENARIOS)
    ap.add_argument("--tau-init", choices=("max", "random"), help="override [algorithm] tau_init")
    ap.add_argument("--equal-evals", action="store_true",
                    help="ACO and MMACO get twice the ants, matching MMACO-DE's ant evaluations")
    a = ap.parse_args(argv)
    mdir = os.path.join(os.path.dirname(HERE), "missions")
    print(f"{'scenario':22} {'algorithm':9} {'uav':>3} {'mean km':>8} {'best km':>8} {'bound km':>8} "
          f"{'mean/bound':>10} {'paper km':>8} {'failed':>6} {'viol':>4} {'cpu s':>7} {'max s':>6} {'evals':>6} "
          f"{'DE chg':>7} {'DE acc':>6}")
    summary = {}
    for sc_name in a.scenarios:
        sc0 = planner.load_scenario(os.path.join(mdir, sc_name))
        for alg in ALGOS:
            ants = sc0.algorithm.ants * (2 if a.equal_evals and alg != "mmaco-de" else 1)
            sc = sc0.replace(algorithm=dict(name=alg, ants=ants, **({"tau_init": a.tau_init} if a.tau_init else {})))
            lengths = {v.sysid: [] for v in sc.vehicles}
            secs, failed, viol, evals, chg, acc = [], 0, 0, [], [], []
            for seed in range(a.seeds):
                t = time.process_time()
                r = planner.plan(sc, rng=seed)
                secs.append(time.process_time() - t)
                evals.append(r.ant_evaluations)
                if alg == "mmaco-de":
                    chg.append(r.de_changed_fraction)
                    acc.append(r.de_acceptance)
                if not r.success:
                    failed += 1
                    continue
                viol += recheck(sc, r)
                for v in r.vehicles:
                    lengths[v.sysid].append(v.length_km)
            for v in sc.vehicles:
                L = lengths[v.sysid]
                bound = float(np.linalg.norm(np.subtract(v.goal_km, v.start_km)))
                mean = statistics.fmean(L) if L else float("nan")
                best = min(L) if L else float("nan")
                paper = PAPER.get((sc_name, alg), {}).get(v.sysid)
                summary[(sc_name, alg, v.sysid)] = mean
                print(f"{sc_name:22} {alg:9} {v.sysid:>3} {mean:8.3f} {best:8.3f} {bound:8.3f} {mean / bound:10.4f} "
                      f"{paper if paper else '':>8} {failed:>6} {viol:>4} {statistics.fmean(secs):7.2f} {max(secs):6.2f} "
                      f"{statistics.fmean(evals):6.0f} {_pct(chg):>7} {_pct(acc):>6}")
            if len(sc.vehicles) > 1:
                tot = [sum(x) for x in zip(*lengths.values())]
                bound = sum(float(np.linalg.norm(np.subtract(v.goal_km, v.start_km))) for v in sc.vehicles)
                summary[(sc_name, alg, "all")] = statistics.fmean(tot) if tot else float("nan")
                print(f"{sc_name:22} {alg:9} {'all':>3} {summary[(sc_name, alg, 'all')]:8.3f} "
                      f"{min(tot) if tot else float('nan'):8.3f} {bound:8.3f} {summary[(sc_name, alg, 'all')] / bound:10.4f}")
    print()
    print("(cpu s = process time per plan; evals = ant routes built and costed per plan, re-plans included;"
          " DE chg = mean share of pheromone entries a trial changes; DE acc = share of trials kept)")
    print("MMACO-DE mean length vs classical ACO (ratio < 1 is shorter):")
    for sc_name in a.scenarios:
        sc0 = planner.load_scenario(os.path.join(mdir, sc_name))
        keys = [v.sysid for v in sc0.vehicles] + (["all"] if len(sc0.vehicles) > 1 else [])
        r = [summary[(sc_name, "mmaco-de", k)] / summary[(sc_name, "aco", k)] for k in keys]
        print(f"  {sc_name:22} " + "  ".join(f"{'UAV ' + str(k) if k != 'all' else 'fleet'}: {x:.4f}" for k, x in zip(keys, r)))


if __name__ == "__main__":
    main()

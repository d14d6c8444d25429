"""Hard benchmark: the current planner against an independent reference optimum and OMPL BIT*.

For every scenario in bench/scenarios/ and seeds 1..N (``--seeds``, default 3; ``--full`` = 10):
the plan of the scenario with that seed (``gcs sweep``'s engine, :mod:`gcs.app.sweep`: the plans
spread over a local Dask cluster of one worker per core, or ``--scheduler``; the rows kept in
``--out``/runs.parquet, so a second call resumes), its success, CPU seconds (the worker thread's),
every vehicle's length / reference (bench/oracle/reference.py, once per scenario on a worker), the
independent checker's verdict on every returned success (bench/oracle/checker.py), and BIT*
(optional ``bench`` extra) planning each UAV alone with the planner's own CPU time per UAV: its
ratio, and whether its paths keep the turn limit and, flown at equal-arrival speeds, the
separation d_ss(t).  Lengths in km, times in s.
Run: ``python -m bench.hard_bench [--full] [--scenarios NAME ...] [--workers N]`` (progress goes to stderr).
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

from bench.oracle import bitstar as bit  # noqa: E402
from bench.oracle import checker  # noqa: E402
from bench.oracle.reference import reference  # noqa: E402
from gcs.app.sweep.runner import run_sweep  # noqa: E402
from gcs.app.sweep.spec import SweepSpec  # noqa: E402
from gcs.app.sweep.store import read_rows  # noqa: E402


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


class HardJudge:
    """The benchmark's own columns of each plan's row, computed on the sweep's workers: the
    independent checker's verdict, length / the reference optimum per vehicle (the reference
    computed once per scenario, in :meth:`prepare`), the DE figures, and BIT* at the planner's
    CPU time per UAV."""

    def __init__(self, use_bit: bool):
        self.use_bit = use_bit

    def prepare(self, sc):
        t = time.process_time()
        refs = {v.sysid: reference(sc, v) for v in sc.vehicles}
        return refs, time.process_time() - t

    def columns(self, sc, r, prepared, cpu_s) -> dict:
        refs, ref_cpu = prepared
        row = {"ref_km": [refs[v.sysid].length_km for v in sc.vehicles],
               "ref_turns_ok": [bool(refs[v.sysid].turns_ok) for v in sc.vehicles],
               "ref_verified": [not refs[v.sysid].violations for v in sc.vehicles], "ref_cpu_s": ref_cpu}
        if r.success:
            bad = checker.check_plan(sc, r)
            row.update(oracle_ok=not bad, oracle_bad=[str(b) for b in bad[:2]],
                       ref_ratios=[vp.length_km / refs[vp.sysid].length_km for vp in r.vehicles])
        for k in ("de_changed_fraction", "de_acceptance"):  # DE figures, if the planner exposes them
            if hasattr(r, k):
                row[k] = float(getattr(r, k))
        if self.use_bit:
            row.update(self._bitstar(sc, refs, cpu_s, r.seed or 0))
        return row

    @staticmethod
    def _bitstar(sc, refs, cpu_s, seed) -> dict:
        budget = cpu_s / len(sc.vehicles)
        paths, out = [], {"bit_ratios": [], "bit_fail": 0, "bit_turn_ok": [], "bit_feasible": []}
        for v in sc.vehicles:
            p, L = bit.bitstar(sc, v, budget, seed)
            if p is None:
                out["bit_fail"] += 1
                continue
            paths.append(split_legs(p, sc.constraints.max_segment_km))
            out["bit_ratios"].append(L / refs[v.sysid].length_km)
            vs = checker.check_path(sc, v, paths[-1])
            out["bit_turn_ok"].append(not any(x.kind == "turn" for x in vs))
            out["bit_feasible"].append(not any(x.kind not in ("turn", "fillet") for x in vs))
        if len(paths) == len(sc.vehicles) and len(paths) > 1:
            out["bit_sep_ok"] = not checker.separation(sc, paths, equal_arrival(sc, paths))[2]
        return out


def sweep_rows(files, seeds, use_bit, out_dir, workers=None, scheduler=None, restart=False):
    """The sweep of ``files`` x ``seeds`` (each scenario's own algorithm) on the sweep engine
    (gcs.app.sweep), resumed in ``out_dir``; returns (result, this spec's rows)."""
    import bench.hard_bench as this  # the judge by its module's name, not __main__'s, for the workers to import

    # the local cluster's workers import the judge (bench/ is not installed): the repository on their path
    root = os.path.dirname(HERE)
    os.environ["PYTHONPATH"] = os.pathsep.join([root] + [p for p in [os.environ.get("PYTHONPATH")] if p])
    spec = SweepSpec(name="hard_bench", scenarios=files, seeds=seeds)
    res = run_sweep(spec, out_dir, workers=workers, scheduler=scheduler, judge=this.HardJudge(use_bit),
                    restart=restart, base_dir=HERE, progress=_progress)
    print(file=sys.stderr)
    rows = [r for r in read_rows(out_dir).to_pylist() if r["spec_hash"] == res.spec_hash]
    return res, rows


def _progress(p):
    print(f"\r  {p.done + p.skipped}/{p.total + p.skipped} plans, failed {p.failed}", end="", file=sys.stderr,
          flush=True)


def scenario_rows(files, rows):
    """[(name, UAVs, the old per-scenario lists)] from the sweep's rows, in file order."""
    out = []
    for f in files:
        name = os.path.splitext(os.path.basename(f))[0]
        rs = sorted((r for r in rows if r["scenario"] == name and r["kind"] == "plan"), key=lambda r: r["seed"])
        row = collections.defaultdict(list)
        for r in rs:
            row["cpu"].append(r["cpu_s"])
            if r.get("success"):
                row["ok"].append(bool(r.get("oracle_ok")))
                row["bad"].extend(r.get("oracle_bad") or [])
                row["ratio"].extend(r.get("ref_ratios") or [])
            else:
                row["fail"].append(r["message"])
            for k in ("de_changed_fraction", "de_acceptance"):
                if r.get(k) is not None and not math.isnan(r[k]):
                    row[k].append(r[k])
            row["bit_ratio"].extend(r.get("bit_ratios") or [])
            row["bit_fail"].extend([1] * int(r.get("bit_fail") or 0))
            row["bit_turn_ok"].extend(r.get("bit_turn_ok") or [])
            if r.get("bit_sep_ok") is not None:
                row["bit_sep_ok"].append(r["bit_sep_ok"])
        out.append((name, int(rs[0]["n_uav"]) if rs else 0, row, rs[0] if rs else None))
    return out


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
    ap.add_argument("--workers", type=int, help="worker processes of the local Dask cluster (default: one per core)")
    ap.add_argument("--scheduler", help="an existing Dask cluster, tcp://HOST:PORT")
    ap.add_argument("--out", default=os.path.join("out", "hard_bench"),
                    help="the sweep's folder (runs.parquet: a second call resumes; default out/hard_bench)")
    ap.add_argument("--restart", action="store_true", help="delete the folder's earlier rows first")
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
    res, rows = sweep_rows(files, seeds, use_bit, a.out, a.workers, a.scheduler, a.restart)
    # the work: each plan's task (plan, re-check, checker) and each scenario's reference, once
    refs = sum({r["scenario"]: r["ref_cpu_s"] for r in rows if r.get("ref_cpu_s") is not None}.values())
    work = res.task_s + (refs if res.progress.done else 0.0)
    over = f"{100 * (res.wall_s * res.workers - work) / work:.1f} %" if work > 0 and res.workers else "-"
    print(f"# engine: gcs.app.sweep on {res.workers or 'no'} Dask workers ({res.start_s:.1f} s to start them), "
          f"{res.progress.done} plans run in {res.wall_s:.1f} s wall ({res.progress.skipped} done before, "
          f"{a.out}/runs.parquet); their tasks' own {res.task_s:.1f} s + the references' {refs:.1f} s CPU; "
          f"overhead (wall x workers - that) / that {over}")
    print()
    table = scenario_rows(files, rows)
    _print_table(table, seeds)
    _print_failures(table)
    print()
    print("reference optimum per vehicle (bench/oracle/reference.py; turns = keeps eq. 18; verified = checker finds nothing else):")
    for name, _, _, r in table:
        if r is not None:
            refs = zip(r["ref_km"], r["ref_turns_ok"], r["ref_verified"])
            print(f"  {name:20} " + "  ".join(f"{k}: {km:.3f}{'' if turns else ' (turns>lim)'}{'' if ok else ' UNVERIFIED'}"
                                              for k, (km, turns, ok) in enumerate(refs, 1)) + f"   [{r['ref_cpu_s']:.1f} s]")


def _print_table(table, seeds) -> None:
    hdr = (f"{'scenario':20} {'uav':>3} {'success':>7} {'feasible':>8} {'best r':>6} {'mean r':>6} {'worst r':>7} {'cpu s':>6} {'max s':>6} "
           f"{'BIT* ok':>7} {'BIT* r':>6} {'BIT* wr':>7} {'turns':>5} {'sep':>5}")
    print(hdr)
    allr, allb = [], []
    for name, n, row, _ in table:
        if not row["cpu"]:
            continue
        succ = len(row["cpu"]) - len(row["fail"])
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
    de = [(name, row) for name, _, row, _ in table if row.get("de_changed_fraction")]
    print("DE figures: " + ("; ".join(f"{n}: changed {statistics.fmean(r['de_changed_fraction']):.4f}, accepted "
                                       f"{statistics.fmean(r['de_acceptance']):.3f}" for n, r in de) if de else
                            "the planner's PlanResult exposes none (no de_changed_fraction / de_acceptance)"))


def _print_failures(table) -> None:
    print()
    print("failures by cause (planner message classes) and one example each:")
    for name, _, row, _ in table:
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


if __name__ == "__main__":
    main()

"""CPU seconds of planner.plan per scenario: seeds 1..N after one warm-up plan, process time.

Prints per scenario the plans that succeeded, mean / median / min / max CPU s per plan and the mean
over seeds of the summed path lengths (km), then the load average.  ``--root DIR`` plans with the
``planner`` package of another tree (e.g. a ``git archive`` of an older commit), so two versions can
be timed one after the other under the same load.  Scenario names are looked up in
bench/scenarios/ (``paper2_grid0.25``) unless they are paths.
Run: ``python -m bench.plan_cpu missions/paper_scenario2.toml paper2_grid0.25 --seeds 10``.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def _path(name: str) -> str:
    if os.path.exists(name):
        return name
    p = os.path.join(HERE, "scenarios", name if name.endswith(".toml") else name + ".toml")
    if not os.path.exists(p):
        sys.exit(f"plan_cpu: no scenario {name!r} (neither a file nor in bench/scenarios/)")
    return p


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="+")
    ap.add_argument("--seeds", type=int, default=5, help="seeds 1..N (default 5)")
    ap.add_argument("--root", default=os.path.dirname(HERE), help="tree whose planner package plans")
    a = ap.parse_args(argv)
    if a.seeds < 1:
        sys.exit("plan_cpu: --seeds must be at least 1")
    if not os.path.isdir(os.path.join(a.root, "planner")):
        sys.exit(f"plan_cpu: {a.root} holds no planner package")
    paths = [_path(s) for s in a.scenarios]
    sys.path.insert(0, os.path.abspath(a.root))
    import planner

    print(f"# planner from {os.path.abspath(a.root)}; load {os.getloadavg()[0]:.2f}")
    for p in paths:
        sc = planner.load_scenario(p)
        planner.plan(sc, rng=1)  # warm-up: imports and first-call caches
        ts, ok, lengths = [], 0, []
        for seed in range(1, a.seeds + 1):
            t = time.process_time()
            r = planner.plan(sc, rng=seed)
            ts.append(time.process_time() - t)
            ok += r.success
            lengths.append(sum(v.length_km for v in r.vehicles))
        print(f"{os.path.basename(p):26} ok {ok}/{len(ts)} cpu s mean {statistics.fmean(ts):.3f} "
              f"median {statistics.median(ts):.3f} min {min(ts):.3f} max {max(ts):.3f} "
              f"summed length km {statistics.fmean(lengths):.4f}")
    print(f"# load {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

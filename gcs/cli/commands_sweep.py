"""``gcs sweep SPEC.toml``: many plans and Monte-Carlo flights on a Dask cluster, with a progress
line, the summary table and the files written (the work is :mod:`gcs.app.sweep`'s)."""
from __future__ import annotations

import math
import os
import sys

from ..app.sweep.runner import SweepInterrupted, run_sweep
from ..app.sweep.spec import read_spec
from .output import EXIT_CHECK, EXIT_OK, _Fail, _Out, _f, _num, _table

EXIT_INTERRUPTED = 130


def _bar(out: _Out):
    """The progress callback: runs done of those to do, failed, and tqdm's time left."""
    state = {"bar": None}

    def update(p):
        if state["bar"] is None:
            state["bar"] = out.bar(total=p.total, desc="runs", unit="run")
            if p.skipped and not out.quiet:
                state["bar"].write(f"resuming: {p.skipped} runs done already, {p.total} to go", file=sys.stderr)
        bar = state["bar"]
        bar.update(p.done + p.lost - bar.n)
        bar.set_postfix_str(f"failed {p.failed}" + (f", lost {p.lost}" if p.lost else ""), refresh=False)

    def close():
        if state["bar"] is not None:
            state["bar"].close()

    return update, close


def _summary_table(summary) -> str:
    rows = [[s["scenario"], s["variant"], s["uav"], f"{s['ok']}/{s['plans']}", _f(s["ratio_mean"], ".3f"),
             _f(s["ratio_worst"], ".3f"), _f(s["cpu_mean_s"], ".2f"), _f(s["mission_s"], ".0f"),
             _f(s["slip_min_s"], ".0f") if not math.isinf(s["slip_min_s"]) else "any",
             f"{s['flights_ok']}/{s['flights']}" if s["flights"] else "-", _f(s["closest_m"], "+.0f")]
            for s in summary]
    return _table(rows, ["scenario", "variant", "UAVs", "ok", "length/straight", "worst", "CPU s", "mission s",
                         "slip s", "flights ok", "closest m"])


def cmd_sweep(args, out: _Out) -> int:
    spec = read_spec(args.spec)
    out_dir = args.out or os.path.join("out", "sweep", os.path.splitext(os.path.basename(args.spec))[0])
    update, close = _bar(out)
    try:
        res = run_sweep(args.spec, out_dir, scheduler=args.scheduler, workers=args.workers, progress=update,
                        pictures=not args.no_pictures, restart=args.restart)
    except SweepInterrupted as e:
        close()
        r = e.result
        have = r.progress.skipped + r.progress.done
        out.doc.update(ok=False, interrupted=True, runs=r.runs, done=have, table=r.table)
        print(f"gcs sweep: interrupted: {have} of {r.runs} runs are in {r.table}; the same command goes on "
              "from there", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    finally:
        close()
    p = res.progress
    out.doc.update(ok=res.complete, spec=spec.name, spec_hash=res.spec_hash, runs=res.runs, ran=p.done,
                   skipped=p.skipped, failed=p.failed, lost=res.lost_keys, workers=res.workers, wall_s=res.wall_s,
                   start_s=res.start_s, overhead=res.overhead, summary=[{k: _num(v) for k, v in s.items()} for s in res.summary],
                   files=res.files)
    out.print(f"{spec.name}: {res.runs} runs (spec {res.spec_hash}): {p.done} run now on {res.workers} workers "
              f"in {res.wall_s:.1f} s (+ {res.start_s:.1f} s to start), {p.skipped} done before; "
              f"{p.failed} of those run now not ok")
    if res.overhead is not None:
        out.print(f"engine overhead beside the runs: {100 * res.overhead:.1f} % (wall x workers against the "
                  f"runs' own {res.task_s:.1f} s)")
    if res.summary:
        out.print(_summary_table(res.summary))
    out.print(f"wrote {len(res.files)} files to {out_dir}/: " + ", ".join(os.path.basename(f) for f in res.files))
    if not res.complete:
        why = next(iter(res.errors), "")
        raise _Fail(EXIT_CHECK, f"{p.lost} runs lost ({why}; first {', '.join(res.lost_keys[:2])}); "
                    "the same command runs them again")
    return EXIT_OK

"""Running a sweep on Dask (``dask.distributed``): :func:`run_sweep` is the Python API of
``gcs sweep``.

The runs go to a ``LocalCluster`` of one single-threaded worker process per core (``workers``
to change it), or to an existing cluster (``scheduler="tcp://HOST:PORT"``) unchanged.  Each
scenario, terrain included, goes to the cluster once, as a task whose result it is, and the
tasks take its future, not a copy: each worker fetches it once from one that holds it, and a
worker lost with it is no loss (the task runs again, where scattered data would be gone).  A
run whose flights need its plan plans once and its flights take the plan's future.  The client keeps each row as it arrives (the Parquet store), so
an interrupted sweep (Ctrl-C, a crash) keeps what was done and the same call goes on from there;
a killed worker's tasks are run again by the scheduler on another worker, and the store keeps a
run's first row only, so no run is lost or counted twice.  A run whose task killed more workers
than Dask's ``allowed-failures`` (3) is reported as lost and left for the next call.
"""
from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
from dataclasses import dataclass, field

from ..errors import InputError
from .spec import Sweep, load_sweep
from .store import ResultStore, read_rows
from .summary import summary_rows, write_summary
from .tasks import flight_row, make_plan, plan_row, plan_task

CONNECT_S = 10.0  # seconds to reach a --scheduler
# no dashboard, and the scheduler's own HTTP endpoints on a free port (not 8787, which another
# cluster on the machine may hold)
NO_DASHBOARD = {"dashboard_address": None, "scheduler_kwargs": {"dashboard_address": "127.0.0.1:0"}}


@dataclass
class Progress:
    """Where a sweep is: runs done (rows stored, this call), failed (of those, not ok), lost, to
    do (this call), and skipped (done by an earlier call)."""

    done: int = 0
    failed: int = 0
    lost: int = 0
    total: int = 0
    skipped: int = 0


@dataclass
class SweepResult:
    """What a sweep left: the results table, the summary, the pictures, the figures of the engine."""

    out_dir: str
    spec_hash: str
    runs: int  # in the spec
    progress: Progress
    table: str = ""  # runs.parquet
    summary: list[dict] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    wall_s: float = 0.0  # from the first task submitted to the last row (the cluster's start-up apart)
    start_s: float = 0.0  # the cluster started (or reached) and the scenarios scattered
    workers: int = 0
    task_s: float = 0.0  # the sum of the runs' own wall seconds (this call)
    lost_keys: list[str] = field(default_factory=list)
    errors: dict = field(default_factory=dict)  # {what a lost run's task raised: the first run it hit}

    @property
    def complete(self) -> bool:
        return self.progress.skipped + self.progress.done == self.runs

    @property
    def overhead(self) -> float | None:
        """The engine's share beside the runs: (wall x workers - the runs' wall) / the runs' wall."""
        if self.task_s <= 0 or self.workers <= 0:
            return None
        return (self.wall_s * self.workers - self.task_s) / self.task_s


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C in a sweep: the rows so far are stored; ``result`` says how far it got."""

    def __init__(self, result: SweepResult):
        super().__init__("sweep interrupted")
        self.result = result


def open_client(scheduler: str | None = None, workers: int | None = None):
    """A ``dask.distributed.Client``: of the cluster at ``scheduler``, else of a new
    ``LocalCluster`` with ``workers`` single-threaded processes (default: one per core)."""
    from dask.distributed import Client, LocalCluster  # dask (1 s to load) only for a sweep

    if scheduler:
        try:
            return Client(scheduler, timeout=CONNECT_S)
        except (OSError, TimeoutError, ValueError) as e:
            raise InputError(f"--scheduler {scheduler}: no Dask scheduler answered within {CONNECT_S:g} s "
                             f"({type(e).__name__}: {e})") from None
    n = workers or (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           silence_logs=logging.ERROR, **NO_DASHBOARD)
    return Client(cluster)


def run_sweep(spec, out_dir, *, scheduler: str | None = None, workers: int | None = None, client=None,
              progress=None, judge=None, pictures: bool = True, restart: bool = False, base_dir=None) -> SweepResult:
    """Run every run of ``spec`` (a SPEC.toml path or a :class:`gcs.app.sweep.spec.SweepSpec`
    with paths relative to ``base_dir``) not done yet in ``out_dir``; returns the result.

    ``client``: a ``dask.distributed.Client`` to use as it is (a notebook's; left open), instead
    of ``scheduler`` or a local cluster.  ``progress(Progress)`` is called as rows arrive.
    ``judge``: an object whose ``prepare(scenario)`` runs once per scenario on a worker and whose
    ``columns(scenario, plan, prepared, cpu_s)`` adds columns to each plan's row
    (``bench/hard_bench.py``'s independent checker).  Raises :class:`SweepInterrupted` on Ctrl-C
    once the rows so far are stored.
    """
    sw = load_sweep(spec, base_dir)
    out_dir = os.fspath(out_dir)
    store = ResultStore(out_dir, sw.spec_hash, restart=restart)
    plans = [r for r in sw.plans if r.key not in store.done]
    flights = [f for f in sw.flights if f.key not in store.done]
    prog = Progress(total=len(plans) + len(flights), skipped=sw.total - len(plans) - len(flights))
    res = SweepResult(out_dir, sw.spec_hash, sw.total, prog)
    t0 = time.perf_counter()
    try:
        if prog.total:
            with _stop_signals():
                _run(sw, store, plans, flights, res, (client, scheduler, workers), judge, progress)
    except KeyboardInterrupt:
        _times(res, t0)
        res.table = store.close()
        raise SweepInterrupted(res) from None
    except BaseException:
        store.close()
        raise
    _times(res, t0)
    res.table = store.close()
    _finish(res, sw, pictures)
    return res


def _times(res: SweepResult, t0: float) -> None:
    """The start-up (``start_s``: the cluster up, the scenarios scattered) and the runs' wall time."""
    res.wall_s = time.perf_counter() - t0 - res.start_s


@contextlib.contextmanager
def _stop_signals():
    """SIGINT (Ctrl-C) and SIGTERM raise KeyboardInterrupt while the runs run (in the main thread),
    also in a process started with SIGINT ignored (a shell's ``&``), so the rows so far are kept."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, signal.default_int_handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _finish(res: SweepResult, sw: Sweep, pictures: bool) -> None:
    """The summary (``summary.csv``) and, with ``pictures``, the pictures of this spec's rows."""
    table = read_rows(res.out_dir) if os.path.isdir(res.out_dir) else None
    if table is None:
        return
    rows = [r for r in table.to_pylist() if r["spec_hash"] == sw.spec_hash]
    res.summary = summary_rows(rows)
    res.files = [res.table, write_summary(res.summary, os.path.join(res.out_dir, "summary.csv"))]
    if pictures:
        from ...plots.sweep import plot_sweep  # matplotlib only when pictures are drawn

        res.files += plot_sweep(rows, res.out_dir, title=sw.spec.name)


def _run(sw: Sweep, store, plans, flights, res: SweepResult, where, judge, progress) -> None:
    given, scheduler, workers = where
    t0 = time.perf_counter()
    client = given or open_client(scheduler, workers)
    futures = {}
    try:
        res.workers = len(client.scheduler_info()["workers"])
        futures = _submit(client, sw, plans, flights, judge)
        res.start_s = time.perf_counter() - t0
        _collect(client, futures, store, res, progress)
    finally:
        for f in futures.values():
            f.cancel()
        if given is None:
            _close(client, scheduler)


def _close(client, scheduler) -> None:
    cluster = None if scheduler else client.cluster
    client.close(timeout=10)
    if cluster is not None:
        cluster.close(timeout=10)


def _submit(client, sw: Sweep, plans, flights, judge) -> dict:
    """Every task, keyed by its run's key; the scenarios scattered once to every worker."""
    need = {r.scenario for r in plans} | {f.plan.scenario for f in flights}
    # a task whose result is the scenario: the workers fetch it from the one that holds it, once
    # each; scattered data would be lost with the worker holding its last copy (Dask's memory
    # manager keeps one), a task's result is computed again
    scen = {n: client.submit(_scenario, sw.scenarios[n], key=f"scenario-{sw.spec_hash}-{n}", priority=20)
            for n in sorted(need)}
    prepared = ({n: client.submit(judge.prepare, scen[n], key=f"prepare-{sw.spec_hash}-{n}", priority=10)
                 for n in sorted(need)} if judge is not None else {})
    tag = sw.spec_hash
    by_plan: dict[str, list] = {}
    for f in flights:
        by_plan.setdefault(f.plan.key, []).append(f)
    todo = {r.key for r in plans}
    futures = {}
    for r in sw.plans:
        fl = by_plan.get(r.key, [])
        if r.key not in todo and not fl:
            continue
        s, p = scen[r.scenario], prepared.get(r.scenario)
        if not fl:
            futures[r.key] = client.submit(plan_task, s, r, judge, p, key=f"plan-{tag}-{r.key}")
            continue
        planned = client.submit(make_plan, s, r, key=f"make-{tag}-{r.key}", priority=5)
        if r.key in todo:
            futures[r.key] = client.submit(plan_row, s, planned, r, judge, p, key=f"row-{tag}-{r.key}", priority=5)
        for f in fl:
            futures[f.key] = client.submit(flight_row, s, planned, f, key=f"fly-{tag}-{f.key}")
    return futures


def _scenario(scenario):
    """The scenario, as a task's result on a worker."""
    return scenario


def _collect(client, futures: dict, store, res: SweepResult, progress) -> None:
    """Store each row as it arrives; a run whose task failed (its workers died) is lost."""
    from dask.distributed import as_completed  # dask only for a sweep (loaded by open_client already)

    prog = res.progress
    keys = {f.key: k for k, f in futures.items()}
    for fut, row in as_completed(list(futures.values()), with_results=True, raise_errors=False):
        run_key = keys[fut.key]
        futures.pop(run_key, None)
        if fut.status != "finished" or not isinstance(row, dict):
            prog.lost += 1
            res.lost_keys.append(run_key)
            res.errors.setdefault(f"{type(row).__name__}: {row}"[:300], run_key)
        elif store.add(row):
            prog.done += 1
            prog.failed += 0 if row.get("ok") else 1
            res.task_s += float(row.get("wall_s") or 0.0)
        fut.release()
        if progress is not None:
            progress(prog)

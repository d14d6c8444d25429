"""gcs sweep on a real Dask cluster: a ``dask scheduler`` and two ``dask worker`` processes on
127.0.0.1 (ephemeral ports, the address read from the scheduler file); a worker killed by its PID
mid-sweep, a sweep interrupted with SIGINT and resumed; the rows the same, bit for bit, as one
worker's.  Tiny plans (the small scenario, 3 ants, 3 iterations) so the engine is what is tested."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from dask.distributed import Client, LocalCluster

from gcs.app.sweep.runner import NO_DASHBOARD, run_sweep
from tests.support.cli_helpers import SMALL_TOML

# a setup of three processes and sweeps of two more: more than the suite's 300 s on a loaded machine
pytestmark = pytest.mark.timeout(900)
DASK = str(Path(sys.executable).parent / "dask")
WAIT_S = 300.0  # bound of every wait for a process (the suite runs beside others on 2 cores)
TIMING = {"wall_s", "plan_wall_s", "cpu_s", "worker"}
SPEC = """name = "cluster-test"
scenarios = ["small.toml"]
algorithms = ["aco", "mmaco"]
seeds = 4
[params]
ants = [3]
iterations = [3]
"""
KEYS = {f"small/{a}/seed{s}/ants=3/iterations=3" for a in ("aco", "mmaco") for s in range(1, 5)}


def _wait(cond, what: str, timeout: float = WAIT_S):
    t = time.monotonic()
    while not cond():
        if time.monotonic() - t > timeout:
            raise AssertionError(f"gave up waiting for {what}")
        time.sleep(0.02)


def _worker(scheduler_file, log):
    return subprocess.Popen([DASK, "worker", "--scheduler-file", str(scheduler_file), "--nthreads", "1",
                             "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"], stdout=log, stderr=log)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """(scheduler address, scheduler file, [worker Popen]) of a scheduler and two workers."""
    d = tmp_path_factory.mktemp("dask")
    sf = d / "scheduler.json"
    log = open(d / "dask.log", "w")
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sf)], stdout=log, stderr=log)]
    try:
        _wait(lambda: sf.exists() and sf.stat().st_size > 0, "the scheduler file")
        procs += [_worker(sf, log) for _ in range(2)]
        with Client(scheduler_file=str(sf), timeout=WAIT_S) as c:
            c.wait_for_workers(2, timeout=WAIT_S)
        yield json.loads(sf.read_text())["address"], sf, log
    finally:
        for p in procs[1:]:
            p.kill()  # the workers at once
        procs[0].terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
        log.close()


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    d = tmp_path_factory.mktemp("spec")
    (d / "small.toml").write_text(SMALL_TOML)
    (d / "sweep.toml").write_text(SPEC)
    return d / "sweep.toml"


@pytest.fixture(scope="module")
def reference(spec, tmp_path_factory):
    """The rows of the sweep on one single-threaded worker (in this process): {key: row}."""
    out = tmp_path_factory.mktemp("one")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, **NO_DASHBOARD) as lc, \
            Client(lc) as c:
        res = run_sweep(spec, out, client=c, pictures=False)
    assert res.complete and res.workers == 1
    return _rows(out)


def _rows(out) -> dict:
    rows = pq.read_table(Path(out) / "runs.parquet").to_pylist()
    keys = [r["key"] for r in rows]
    assert len(keys) == len(set(keys)), "a run counted twice"
    return {r["key"]: {k: v for k, v in r.items() if k not in TIMING} for r in rows}


def _parts(out) -> int:
    return sum(pq.read_metadata(p).num_rows for p in (Path(out) / "parts").glob("part-*.parquet"))


def _runs(keys) -> list[str]:
    """The keys of run tasks (``plan-``, ``make-``, ``row-``, ``fly-``) among a worker's."""
    return [k for k in keys if str(k).split("-", 1)[0] in ("plan", "make", "row", "fly")]


def test_a_worker_killed_mid_sweep_loses_no_run_and_counts_none_twice(cluster, spec, reference, tmp_path):
    address, sf, log = cluster
    extra = _worker(sf, log)  # a third worker, the one killed: the fixture keeps its two
    try:
        with Client(address, timeout=WAIT_S) as c:
            _wait(lambda: extra.pid in c.run(os.getpid).values(), "the third worker")
            victim = next(a for a, pid in c.run(os.getpid).items() if pid == extra.pid)
            run = subprocess.Popen([sys.executable, "-m", "gcs", "sweep", str(spec), "--scheduler", address,
                                    "--out", str(tmp_path / "out"), "-q", "--no-pictures"],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            # a run, not a scenario's own task (it may hold that first: that one is simply recomputed)
            _wait(lambda: _runs(c.processing(workers=[victim])[victim]) or run.poll() is not None,
                  "a run on the victim")
            held = _runs(c.processing(workers=[victim])[victim])
            extra.kill()  # by its PID: SIGKILL, no goodbye to the scheduler
            extra.wait(timeout=WAIT_S)
            out, err = run.communicate(timeout=WAIT_S * 2)
        assert held, "the sweep ended before the victim held a run"
        assert run.returncode == 0, err
        rows = _rows(tmp_path / "out")  # each key once
        assert set(rows) == KEYS and rows == reference
        assert {k.split("-", 2)[2] for k in held} <= KEYS  # what the victim held is there, once
    finally:
        if extra.poll() is None:
            extra.kill()


def test_an_interrupted_sweep_resumes_where_it_stopped(cluster, spec, reference, tmp_path):
    address, _, _ = cluster
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "gcs", "sweep", str(spec), "--scheduler", address, "--out", str(out), "-q",
            "--no-pictures"]
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait(lambda: (out / "parts").exists() and _parts(out) >= 1 or p.poll() is not None, "the first row")
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=WAIT_S)
    assert p.returncode == 130, err
    first = _rows(out)
    assert 1 <= len(first) < len(KEYS), f"interrupted with {len(first)} of {len(KEYS)} runs done"
    assert f"interrupted: {len(first)} of {len(KEYS)} runs" in err and "Traceback" not in err
    got = subprocess.run(argv + ["--json"], capture_output=True, text=True, timeout=WAIT_S * 2)
    doc = json.loads(got.stdout)
    assert got.returncode == 0 and doc["skipped"] == len(first) and doc["ran"] == len(KEYS) - len(first)
    rows = _rows(out)
    assert rows == reference  # every run once, each as one worker makes it
    assert not (out / "parts").exists()
    assert {os.path.basename(f) for f in doc["files"]} == {"runs.parquet", "summary.csv"}

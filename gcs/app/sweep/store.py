"""A sweep's results table: one row per run in Parquet (pyarrow), written as runs finish and read
back to resume.

In the output folder, ``runs.parquet`` holds the rows of the runs done; while a sweep runs, its
new rows go into ``parts/part-NNNNNN.parquet`` files (each written whole under a temporary name
and renamed, so a crash leaves no half file): the first row at once, then about one file a
second.  When the sweep ends (done, interrupted or failed) they are merged into
``runs.parquet``.  Every row carries the spec's hash (``spec_hash``) and the run's ``key``: a key
is kept once (the first row written), so a run can never count twice, and a folder holding
another spec's rows is refused rather than mixed.
"""
from __future__ import annotations

import glob
import os
import time

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import InputError

TABLE = "runs.parquet"
PARTS = "parts"


def _read(path: str) -> pa.Table | None:
    try:
        return pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as e:
        raise InputError(f"{path}: not a readable Parquet file ({e}); move it away to start afresh") from None


def read_rows(folder) -> pa.Table | None:
    """Every row of a results folder (``runs.parquet`` and parts not merged yet), each key once
    (the first); None when there is none."""
    folder = os.fspath(folder)
    files = [os.path.join(folder, TABLE)] if os.path.exists(os.path.join(folder, TABLE)) else []
    files += sorted(glob.glob(os.path.join(folder, PARTS, "part-*.parquet")))
    tables = [t for t in (_read(f) for f in files) if t is not None and t.num_rows]
    if not tables:
        return None
    table = pa.concat_tables(tables, promote_options="permissive")
    keys = table.column("key").to_pylist()
    first: dict[str, int] = {}
    for i, k in enumerate(keys):
        first.setdefault(k, i)
    return table if len(first) == len(keys) else table.take(sorted(first.values()))


class ResultStore:
    """Rows of one spec (``spec_hash``) in ``folder``: :meth:`add` as runs finish, :meth:`close`
    at the end.  ``restart``: the folder's earlier rows are deleted first (another spec's too)."""

    def __init__(self, folder, spec_hash: str, *, restart: bool = False, flush_s: float = 1.0):
        self.folder = os.fspath(folder)
        self.spec_hash = spec_hash
        self.flush_s = flush_s
        self._buffer: list[dict] = []
        self._last = -float("inf")  # the first row is written at once, then about every flush_s
        self._part = 0
        if restart:
            self._delete()
        old = read_rows(self.folder)
        hashes = set(old.column("spec_hash").to_pylist()) if old is not None else set()
        if hashes - {spec_hash}:
            raise InputError(f"{self.folder}: holds the results of another spec (hash {sorted(hashes)[0]}, this one "
                             f"{spec_hash}); use another --out, or --restart to delete them")
        self.done: set[str] = set(old.column("key").to_pylist()) if old is not None else set()
        self.rows_before = len(self.done)
        existing = glob.glob(os.path.join(self.folder, PARTS, "part-*.parquet"))
        self._part = 1 + max((int(os.path.basename(p)[5:11]) for p in existing), default=0)

    def _delete(self) -> None:
        for p in [os.path.join(self.folder, TABLE)] + glob.glob(os.path.join(self.folder, PARTS, "part-*.parquet")):
            if os.path.exists(p):
                os.remove(p)

    def add(self, row: dict) -> bool:
        """Keep a run's row (False, and nothing kept, when its key is stored already)."""
        if row["key"] in self.done:
            return False
        self.done.add(row["key"])
        self._buffer.append({"spec_hash": self.spec_hash, **row})
        if time.monotonic() - self._last >= self.flush_s:
            self.flush()
        return True

    def flush(self) -> None:
        """Write the rows kept since the last flush as one part file."""
        self._last = time.monotonic()
        if not self._buffer:
            return
        path = os.path.join(self.folder, PARTS, f"part-{self._part:06d}.parquet")
        os.makedirs(os.path.dirname(path), exist_ok=True)  # the folder once there is a row to keep
        _write(pa.Table.from_pylist(self._buffer), path)
        self._part += 1
        self._buffer = []

    def close(self) -> str:
        """Flush, merge every part into ``runs.parquet`` and remove the parts; returns its path."""
        self.flush()
        path = os.path.join(self.folder, TABLE)
        if not os.path.isdir(self.folder):
            return path
        parts = sorted(glob.glob(os.path.join(self.folder, PARTS, "part-*.parquet")))
        if parts:
            table = read_rows(self.folder)
            _write(table, path)
            for p in parts:
                os.remove(p)
        try:
            os.rmdir(os.path.join(self.folder, PARTS))
        except OSError:
            pass
        return path


def _write(table: pa.Table, path: str) -> None:
    tmp = path + ".tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, path)

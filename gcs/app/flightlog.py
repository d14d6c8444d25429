"""Flight logs of the ``gcs`` commands: where each command's ``.tlog`` goes.

Every command that talks to vehicles records every MAVLink message in and out
(:class:`gcs.link.tlog.TlogWriter`, a hook of the command's session) in
``<output folder>/logs/<command>-<UTC time>.tlog`` unless told otherwise (``--tlog PATH``,
``--no-tlog``); a command without an output folder writes into ``$GCS_LOG_DIR`` (default
``out/logs``).  A recorded flight is turned back into tracks by :mod:`gcs.app.recorded`.
Loads neither the planner nor the flight code (``gcs upload`` starts quickly).
"""
from __future__ import annotations

import os
import time

from ..link.tlog import TlogWriter
from .errors import InputError

__all__ = ["tlog_path", "open_tlog", "flight_folder", "newest_log", "LOG_FOLDER"]

LOG_FOLDER = "logs"


def tlog_path(explicit: str | None, out_dir: str | None, command: str, clock=time.gmtime) -> str:
    """``explicit``, else ``<out_dir>/logs/<command>-YYYYmmdd-HHMMSS.tlog`` (UTC; without
    ``out_dir``: ``$GCS_LOG_DIR``, default ``out/logs``)."""
    if explicit:
        return explicit
    stamp = time.strftime("%Y%m%d-%H%M%S", clock())
    folder = os.path.join(out_dir, LOG_FOLDER) if out_dir else os.environ.get("GCS_LOG_DIR") or \
        os.path.join("out", LOG_FOLDER)
    path, n = os.path.join(folder, f"{command}-{stamp}.tlog"), 1
    while os.path.exists(path):  # two commands in one second: both kept
        n += 1
        path = os.path.join(folder, f"{command}-{stamp}-{n}.tlog")
    return path


def open_tlog(path: str) -> TlogWriter:
    """A :class:`TlogWriter` on ``path`` (its folder made); a path that cannot be written is one
    :class:`InputError` line."""
    if os.path.isdir(path):
        raise InputError(f"--tlog {path}: is a folder, expected a file name")
    try:
        return TlogWriter(path)
    except OSError as e:
        raise InputError(f"--tlog {path}: {e.strerror or e}") from None


def flight_folder(tlog: str) -> str:
    """Where the flight of a log was planned: the folder above ``logs/`` for a log there (the
    default place), else the log's own folder."""
    folder = os.path.dirname(os.path.abspath(tlog))
    return os.path.dirname(folder) if os.path.basename(folder) == LOG_FOLDER else folder


def newest_log(folder) -> str | None:
    """The newest ``.tlog`` in ``folder/logs/`` (last modified), or None."""
    logs = os.path.join(os.fspath(folder), LOG_FOLDER)
    if not os.path.isdir(logs):
        return None
    found = [os.path.join(logs, n) for n in os.listdir(logs) if n.lower().endswith(".tlog")]
    return max(found, key=lambda p: (os.path.getmtime(p), p)) if found else None

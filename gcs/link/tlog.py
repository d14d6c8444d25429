"""Flight logs: every MAVLink message in and out of a session, in the telemetry-log (``.tlog``)
format of QGroundControl, Mission Planner and MAVProxy, which pymavlink's ``mavlogdump.py`` and
MAVExplorer read: each record is the wall time in microseconds since 1970 (8 bytes, big-endian)
followed by the raw MAVLink frame as it went over the wire (signature included).

:class:`TlogWriter` is a dispatcher hook (:attr:`gcs.link.session.Session.hooks`): it writes a
record per message and hands it to the operating system at once, so a ground station killed
mid-flight (SIGKILL, a crash) keeps every message up to the last one it read or sent.  Our own
messages are those whose source system is ours (a ground station's 255 unless told), as in any
tlog.  :func:`read_tlog` reads one back with pymavlink (``mavutil``), direction included.
"""
from __future__ import annotations

import os
import struct
import time
from typing import Callable, Iterator

from .. import dialect

__all__ = ["TlogWriter", "TlogRecord", "read_tlog"]

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Append every message a dispatcher sees to ``path`` as a ``.tlog`` (folder made, file
    truncated).  ``clock``: wall seconds since 1970 (injected in tests).  ``count``: records
    written; ``out_count``: those we sent.  A message without a frame (a link that never packed
    it) is packed here with our ids (``gcs_sysid``, ``gcs_compid``) so it is logged too."""

    def __init__(self, path, clock: Callable[[], float] = time.time, gcs_sysid: int = 255,
                 gcs_compid: int = 190):
        self.path = os.fspath(path)
        folder = os.path.dirname(self.path)
        if folder:
            os.makedirs(folder, exist_ok=True)
        # unbuffered: each record is one write(2), in the kernel at once (survives SIGKILL)
        self._f = open(self.path, "wb", buffering=0)
        self.clock = clock
        self.count = self.out_count = 0
        self._packer = dialect.MAV.MAVLink(None, srcSystem=gcs_sysid, srcComponent=gcs_compid)

    def __call__(self, direction: str, msg, link, now: float) -> None:
        buf = self._frame(msg, direction)
        if buf is None or self._f.closed:
            return
        self._f.write(_STAMP.pack(int(self.clock() * 1e6)) + bytes(buf))
        self.count += 1
        self.out_count += direction == "out"

    def _frame(self, msg, direction: str):
        """The message's raw frame; None for what is not a MAVLink message (a rejected
        signature's bytes are not logged: a reader could not parse them either)."""
        get = getattr(msg, "get_msgbuf", None)
        if get is None:
            return None
        try:
            buf = get()
        except (AttributeError, TypeError):
            buf = None
        if not buf and direction == "out":
            try:
                buf = msg.pack(self._packer)
            except Exception:  # noqa: BLE001 - a message that cannot be packed is not logged
                return None
        return buf or None

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class TlogRecord:
    """One message of a log: ``t_s`` (wall s since 1970), ``msg`` (pymavlink), ``out`` (sent
    by the ground station ``gcs_sysid``)."""

    __slots__ = ("t_s", "msg", "out")

    def __init__(self, t_s: float, msg, out: bool):
        self.t_s, self.msg, self.out = t_s, msg, out


def read_tlog(path, gcs_sysid: int = 255) -> Iterator[TlogRecord]:
    """Every MAVLink message of a ``.tlog`` in order (pymavlink's reader; a cut-off last record is
    dropped), as :class:`TlogRecord`.  Raises ``OSError`` for a file that cannot be read."""
    path = os.fspath(path)
    with open(path, "rb"):
        pass  # a missing or unreadable file: the OSError itself, before pymavlink's own
    conn = dialect.mavutil.mavlink_connection(path, notimestamps=False)
    try:
        while True:
            msg = conn.recv_match()
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                continue
            yield TlogRecord(float(getattr(msg, "_timestamp", 0.0)), msg, msg.get_srcSystem() == gcs_sysid)
    finally:
        conn.close()

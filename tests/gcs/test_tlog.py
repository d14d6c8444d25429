"""The flight log (gcs.link.tlog): every message in and out of a session's dispatcher, in the
.tlog format, read back by pymavlink's own reader (mavutil) as the oracle; written as it goes
(a second reader sees every record before the writer is closed); a record cut off by a crash
is the only loss.  Uploads on fake time over the mock's mission server (tests.support.fake_link)."""
from __future__ import annotations

import os
import struct

import pytest

from gcs.link.session import Session
from gcs.link.tlog import TlogWriter, read_tlog
from gcs.link.uploader import upload_missions
from gcs.app.flightlog import tlog_path
from gcs.mission.items import Mission, MissionItem
from gcs.dialect import MAV, mavutil

from tests.support.fake_link import FakeClock, FakeNet, MissionVehicle

EPOCH_S = 1_798_000_000.0  # the log's wall clock: the fake clock from this (a date in 2026)


class CountingNet(FakeNet):
    """The fake net, keeping every message the ground side received and every frame it sent."""

    def __init__(self, clock):
        super().__init__(clock)
        self.received, self.frames_out = [], []

    def send(self, msg):
        super().send(msg)
        self.frames_out.append(bytes(msg.get_msgbuf()))

    def poll(self):
        got = super().poll()
        self.received += got
        return got


def _mission(sysid):
    items = [MissionItem(seq=i, frame=MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=MAV.MAV_CMD_NAV_WAYPOINT,
                         current=0, autocontinue=1, param1=0.0, param2=0.0, param3=0.0, param4=0.0,
                         x=-353632610 + 1000 * i, y=1491652300 + sysid * 1000, z=50.0 + i)
             for i in range(6)]
    return Mission(sysid, tuple(items))


def _upload_logged(path):
    clock = FakeClock()
    net = CountingNet(clock)
    for s in (1, 2):
        net.add(MissionVehicle(s, net))
    writer = TlogWriter(path, clock=lambda: EPOCH_S + clock.t)
    ses = Session(others=(net,), clock=clock, wait=net.wait, hooks=(writer,))
    reports = upload_missions(ses, {s: _mission(s) for s in (1, 2)})
    assert all(r.ok for r in reports.values())
    return net, writer


def test_every_message_in_and_out_is_in_the_log_as_pymavlink_reads_it(tmp_path):
    path = tmp_path / "logs" / "upload.tlog"
    net, writer = _upload_logged(path)
    size_open = os.path.getsize(path)
    # pymavlink's reader, on the file still open: nothing held back in our process
    conn = mavutil.mavlink_connection(str(path))
    got = []
    while (m := conn.recv_match()) is not None:
        got.append(m)
    conn.close()
    writer.close()
    assert os.path.getsize(path) == size_open
    out = [bytes(m.get_msgbuf()) for m in got if m.get_srcSystem() == 255]
    inn = [m for m in got if m.get_srcSystem() != 255]
    assert out == net.frames_out  # every frame we sent, byte for byte, in order
    assert [(m.get_srcSystem(), m.get_type()) for m in inn] == \
        [(m.get_srcSystem(), m.get_type()) for m in net.received]
    assert {"MISSION_COUNT", "MISSION_ITEM_INT", "HEARTBEAT"} <= {m.get_type() for m in got}
    assert writer.count == len(got) and writer.out_count == len(out)
    stamps = [m._timestamp for m in got]
    assert stamps == sorted(stamps) and EPOCH_S <= stamps[0] and stamps[-1] < EPOCH_S + 60


def test_a_record_cut_off_by_a_crash_is_the_only_one_lost(tmp_path):
    path = tmp_path / "u.tlog"
    _upload_logged(path)[1].close()
    whole = list(read_tlog(path))
    raw = path.read_bytes()
    path.write_bytes(raw[:-3])  # the last frame half written
    cut = list(read_tlog(path))
    assert len(cut) == len(whole) - 1
    assert [r.msg.get_type() for r in cut] == [r.msg.get_type() for r in whole[:-1]]
    assert all(r.out == (r.msg.get_srcSystem() == 255) for r in whole)
    # the record layout: 8-byte big-endian microseconds, then the frame
    t_us = struct.unpack(">Q", raw[:8])[0]
    assert t_us == round(whole[0].t_s * 1e6) or abs(t_us / 1e6 - whole[0].t_s) < 1e-5
    assert raw[8] == MAV.PROTOCOL_MARKER_V2


def test_default_paths_under_the_output_folder_and_never_overwritten(tmp_path, monkeypatch):
    t = (2026, 12, 25, 7, 0, 0, 4, 359, 0)
    p = tlog_path(None, str(tmp_path), "replay", clock=lambda: t)
    assert p == os.path.join(str(tmp_path), "logs", "replay-20261225-070000.tlog")
    TlogWriter(p).close()
    assert tlog_path(None, str(tmp_path), "replay", clock=lambda: t).endswith("replay-20261225-070000-2.tlog")
    assert tlog_path("x.tlog", str(tmp_path), "replay") == "x.tlog"
    monkeypatch.setenv("GCS_LOG_DIR", str(tmp_path / "elsewhere"))
    assert tlog_path(None, None, "rtl", clock=lambda: t).startswith(str(tmp_path / "elsewhere"))


def test_a_log_that_is_not_one_is_one_clear_error(tmp_path):
    from gcs.app.recorded import flight_logs
    from gcs.app.errors import InputError

    bad = tmp_path / "notes.tlog"
    bad.write_text("not a flight log\n")
    with pytest.raises(InputError, match="no message from vehicle"):
        flight_logs(bad, {1: _mission(1)})
    with pytest.raises(InputError, match="No such file"):
        flight_logs(tmp_path / "absent.tlog", {1: _mission(1)})

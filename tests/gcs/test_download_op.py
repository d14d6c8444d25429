"""The download, clear and set-current transfers (gcs.link.download_op, gcs.link.short_ops) and
the strict comparison oracle, without sockets, on a fake clock (as tests/gcs/test_upload_op.py)."""
from __future__ import annotations

from gcs.dialect import MAV
from gcs.link.settings import UploadSettings
from gcs.link.compare import compare_items
from gcs.link.download_op import DownloadOp
from gcs.link.results import UploadResult
from gcs.link.short_ops import ClearOp, SetCurrentOp
from gcs.mission.items import MissionItem

from tests.support.link_messages import ack, count_msg, item_msg, items, types, wire

S = UploadSettings()


# --------------------------------------------------------------------------- DownloadOp ----

def test_download_drops_out_of_sequence_and_rerequests():
    its = items(3)
    op = DownloadOp(1, S)
    assert types(op.start(0)) == ["MISSION_REQUEST_LIST"]
    out = op.on_message(count_msg(3), 0.01)
    assert types(out) == ["MISSION_REQUEST_INT"] and out[0].seq == 0
    assert op.on_message(item_msg(its[1]), 0.02) == []      # out of order: dropped
    assert op.on_message(item_msg(its[0]), 0.03)[0].seq == 1
    assert op.on_message(item_msg(its[0]), 0.04) == []      # duplicate
    t, re = 0.04, []
    while not re:
        t += 0.01
        re = op.poll(t)
    assert re[0].get_type() == "MISSION_REQUEST_INT" and re[0].seq == 1
    op.on_message(item_msg(its[1]), t)
    fin = op.on_message(item_msg(its[2]), t)
    assert types(fin) == ["MISSION_ACK"] * 2 and fin[0].type == 0  # twice: see DownloadOp
    assert op.result is UploadResult.ACCEPTED and compare_items(its, op.items) == []


def test_download_empty_and_error_and_timeout():
    op = DownloadOp(1, S)
    op.start(0)
    assert types(op.on_message(count_msg(0), 0.1)) == ["MISSION_ACK"] * 2 and op.result.ok
    op = DownloadOp(1, S)
    op.start(0)
    op.on_message(ack(3), 0.1)
    assert op.result is UploadResult.UNSUPPORTED
    op = DownloadOp(1, UploadSettings(max_retries=3))
    op.start(0)
    t = 0
    while not op.done:
        t += 0.05
        op.poll(t)
    assert op.result is UploadResult.TIMEOUT and op.retries == 3


def test_download_restarts_when_the_vehicle_gave_up_its_side():
    """MAVSDK's server gives up a download (5 x 0.5 s, or 5 copies of one item) and then
    ignores MISSION_REQUEST_INT: after ``download_restart_after`` unanswered re-requests the
    download starts over with MISSION_REQUEST_LIST and completes."""
    its = items(3)
    op = DownloadOp(1, S)
    op.start(0)
    op.on_message(count_msg(3), 0.001)
    op.on_message(item_msg(its[0]), 0.002)
    t, rereq = 0.002, 0
    while True:
        t += 0.001
        out = op.poll(t)
        if out and out[0].get_type() == "MISSION_REQUEST_LIST":
            break
        rereq += sum(1 for m in out if m.get_type() == "MISSION_REQUEST_INT")
        assert t < 5 and not op.done
    assert rereq == S.download_restart_after and op.restarts == 1
    assert op.on_message(ack(1), t) == [] and not op.done  # a stale error ACK: ignored
    assert op.on_message(count_msg(3), t + 0.001)[0].seq == 0  # from the start
    for it in its:
        out = op.on_message(item_msg(it), t + 0.002)
    assert types(out) == ["MISSION_ACK"] * 2 and op.result.ok
    assert compare_items(its, op.items) == []


def test_download_restarts_are_bounded():
    op = DownloadOp(1, S)
    op.start(0)
    op.on_message(count_msg(3), 0.001)
    t = 0.001
    while not op.done:
        t += 0.005
        for m in op.poll(t):
            if m.get_type() == "MISSION_REQUEST_LIST":
                op.on_message(count_msg(3), t)  # the COUNT comes, the items never do
        assert t < 60
    assert op.result is UploadResult.TIMEOUT and op.restarts == S.download_restarts


def test_download_duplicate_count_rerequests_first_item_at_once():
    its = items(2)
    op = DownloadOp(1, S)
    op.start(0)
    assert op.on_message(count_msg(2), 0.001)[0].seq == 0
    again = op.on_message(count_msg(2), 0.5)  # re-sent: our request was lost
    assert types(again) == ["MISSION_REQUEST_INT"] and again[0].seq == 0
    op.on_message(item_msg(its[0]), 0.501)
    assert op.on_message(count_msg(2), 0.502) == []  # late duplicate once items flow
    assert types(op.on_message(item_msg(its[1]), 0.503)) == ["MISSION_ACK"] * 2
    assert op.result.ok


def test_download_converts_legacy_mission_item():
    op = DownloadOp(1, S)
    op.start(0)
    op.on_message(count_msg(1), 0.01)
    legacy = MAV.MAVLink_mission_item_message(255, 190, 0, 3, 16, 0, 1, 0, 0, 0, 0,
                                                   47.3977, 8.5456, 30.0, 0)
    op.on_message(wire(legacy), 0.02)
    # float32 degrees resolve ~4e-6 deg near 47 deg: 38 degE7
    assert abs(op.items[0].x - 473977000) <= 40 and abs(op.items[0].y - 85456000) <= 40


def test_clear_and_set_current():
    op = ClearOp(1, S)
    assert types(op.start(0)) == ["MISSION_CLEAR_ALL"]
    assert types(op.poll(2.0)) == ["MISSION_CLEAR_ALL"]
    op.on_message(ack(0), 2.1)
    assert op.result.ok and op.retries == 1
    sc = SetCurrentOp(1, 2, S)
    assert types(sc.start(0)) == ["MISSION_SET_CURRENT"]
    sc.on_message(wire(MAV.MAVLink_mission_current_message(1)), 0.1)
    assert not sc.done
    sc.on_message(wire(MAV.MAVLink_mission_current_message(2)), 0.2)
    assert sc.result.ok


# ------------------------------------------------------------------------ compare_items ----

def test_compare_exact_ints_float32_floats_and_ardupilot_rules():
    a = items(3)
    assert compare_items(a, a) == []
    f32 = tuple(MissionItem(**{**it.__dict__, "z": float(__import__("numpy").float32(it.z))})
                for it in a)
    assert compare_items(a, f32) == []
    assert compare_items(a, a[:1] + (MissionItem(**{**a[1].__dict__, "current": 1}),) + a[2:]) == []
    assert compare_items(a, a[:1] + (MissionItem(**{**a[1].__dict__, "current": 1}),) + a[2:],
                         compare_current=True)
    off = a[:2] + (MissionItem(**{**a[2].__dict__, "x": a[2].x + 1}),)
    assert any("x" in d for d in compare_items(a, off))
    alt = a[:2] + (MissionItem(**{**a[2].__dict__, "z": a[2].z + 0.01}),)
    assert compare_items(a, alt)
    ap = (MissionItem(0, 0, 16, 1, 1, 0, 0, 0, 0, 1, 2, 3.0),) + tuple(
        MissionItem(**{**it.__dict__, "frame": 3}) for it in a[1:])
    assert compare_items(a, ap, ardupilot=True) == []
    assert compare_items(a, ap) != []
    assert compare_items(a, a[:2])

def test_late_invalid_sequence_nak_does_not_end_a_download():
    """ArduPilot NAKs an out-of-order upload item with INVALID_SEQUENCE; reordered on the link, that
    NAK can reach us after the upload ended and the verifying download began.  It never answers a
    MISSION_REQUEST_LIST, so the download must go on and finish (seen in CI with 30 % reordering)."""
    its = items(2)
    op = DownloadOp(1, S)
    op.start(0)
    assert op.on_message(ack(13), 0.01) == [] and not op.done
    op.on_message(count_msg(2), 0.02)
    op.on_message(item_msg(its[0]), 0.03)
    fin = op.on_message(item_msg(its[1]), 0.04)
    assert types(fin) == ["MISSION_ACK"] * 2 and op.result is UploadResult.ACCEPTED

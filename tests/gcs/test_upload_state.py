"""The uploader's protocol state machines, without sockets: an injected fake link and clock.

Each op is fed vehicle messages (really packed and parsed by pymavlink, so headers carry the
source system) and times in seconds; what it emits is inspected.  The mock's own vehicle side
of the mission protocol (sitl_mock's MissionServer, in tests.support.fake_link.MissionVehicle)
over a seeded lossy FakeNet drives the whole VehicleJob / dispatcher loop on virtual time.
"""
from __future__ import annotations

import math

import pytest

from gcs.mission.items import Mission, MissionItem
from gcs.dialect import MAV
from gcs.link.connection import SignatureReject
from gcs.link.compare import compare_items
from gcs.link.download_op import DownloadOp
from gcs.link.job import VehicleJob
from gcs.link.results import Holds, UploadResult
from gcs.link.uploader import run_jobs
from gcs.link.rtt import RttEstimator
from gcs.link.settings import UploadSettings
from gcs.link.short_ops import ClearOp, SetCurrentOp
from gcs.link.upload_op import UploadOp

from tests.support.fake_link import FakeClock, FakeNet, MissionVehicle, session

S = UploadSettings()


def wire(msg, sysid=1, comp=1):
    """Pack ``msg`` as system ``sysid`` would and parse it back (a message with a header)."""
    enc = MAV.MAVLink(None, srcSystem=sysid, srcComponent=comp)
    buf = msg.pack(enc)
    dec = MAV.MAVLink(None)
    out = dec.parse_buffer(buf)
    assert out and len(out) == 1
    return out[0]


def item(seq, lat=473977000, lon=85456000, alt=50.0, frame=6, cmd=16, p1=0.0):
    return MissionItem(seq, frame, cmd, 0, 1, p1, 2.0, 0.0, math.nan, lat + seq, lon - seq,
                       alt + seq * 0.1)


def items(n):
    return tuple(item(i) for i in range(n))


def req(seq, int_=True, sysid=1, target=255, mtype=0):
    cls = MAV.MAVLink_mission_request_int_message if int_ else \
        MAV.MAVLink_mission_request_message
    return wire(cls(target, 190, seq, mtype), sysid)


def ack(t=0, sysid=1, target=255, mtype=0):
    return wire(MAV.MAVLink_mission_ack_message(target, 190, t, mtype), sysid)


def types(msgs):
    return [m.get_type() for m in msgs]


# ----------------------------------------------------------------------------- UploadOp ----

def test_upload_happy_path_answers_both_request_kinds_and_needs_every_seq():
    op = UploadOp(1, items(3), S)
    out = op.start(0.0)
    assert types(out) == ["MISSION_COUNT"] and out[0].count == 3
    a = op.on_message(req(0, int_=False), 0.01)  # ArduPilot's MISSION_REQUEST
    assert types(a) == ["MISSION_ITEM_INT"] and a[0].seq == 0
    assert op.on_message(req(1), 0.02)[0].seq == 1
    assert op.on_message(req(2), 0.03)[0].seq == 2
    op.on_message(ack(0), 0.04)
    assert op.done and op.result is UploadResult.ACCEPTED
    assert op.rtt.srtt is not None and op.rtt.srtt == pytest.approx(0.01, abs=1e-6)


def test_upload_sends_item_int_with_exact_fields():
    it = item(0, p1=3.5)
    op = UploadOp(7, [it], S)
    op.start(0)
    m = op.on_message(req(0, sysid=7), 0.1)[0]
    assert (m.target_system, m.target_component) == (7, 1)
    assert MissionItem.from_message(m).x == it.x and m.param1 == 3.5 and m.frame == 6


def test_duplicates_are_answered_every_time():
    op = UploadOp(1, items(3), S)
    op.start(0)
    op.on_message(req(0), 0.01)
    op.on_message(req(1), 0.02)
    dup = op.on_message(req(1), 0.03)
    old = op.on_message(req(0), 0.04)
    assert [m.seq for m in dup + old] == [1, 0]
    assert not op.done


def test_accepted_ack_before_every_seq_requested_is_never_success():
    op = UploadOp(1, items(3), S)
    op.start(0)
    op.on_message(req(0), 0.01)
    op.on_message(ack(0), 0.02)  # stale / lying ACK
    assert not op.done
    t = 0.02
    while not op.done and t < 30:
        t += 0.05
        op.poll(t)
    assert op.result is UploadResult.PROTOCOL_ERROR


@pytest.mark.parametrize("code,result", [(14, UploadResult.DENIED), (4, UploadResult.NO_SPACE),
                                         (2, UploadResult.UNSUPPORTED_FRAME),
                                         (3, UploadResult.UNSUPPORTED), (1, UploadResult.ERROR),
                                         (6, UploadResult.INVALID)])
def test_error_ack_ends_transfer(code, result):
    op = UploadOp(1, items(3), S)
    op.start(0)
    op.on_message(ack(code), 0.1)
    assert op.done and op.result is result


def test_invalid_sequence_not_terminal_on_ardupilot_but_terminal_otherwise():
    ap = UploadOp(1, items(3), S, ardupilot=True)
    ap.start(0)
    ap.on_message(req(0), 0.01)
    ap.on_message(ack(13), 0.02)
    assert not ap.done
    other = UploadOp(1, items(3), S)
    other.start(0)
    other.on_message(ack(13), 0.02)
    assert other.result is UploadResult.INVALID_SEQUENCE


def test_invalid_sequence_not_terminal_while_the_autopilot_is_unknown():
    """A job whose vehicle's HEARTBEAT (naming the autopilot) was lost: an INVALID_SEQUENCE (an
    ArduPilot NAK of a duplicate item) must not end the upload; at 20 % loss it ended all three
    attempts of a vehicle once (tests/integration/test_upload_sitl.py in a test loop)."""
    mission = Mission(1, items(3))
    for autopilot, terminal in ((None, False), (MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, False),
                                (MAV.MAV_AUTOPILOT_PX4, True)):
        job = VehicleJob(1, S, mission=mission)
        job.autopilot = autopilot
        op = job._upload_op(mission.items)
        op.start(0)
        op.on_message(req(0), 0.01)
        op.on_message(ack(13), 0.02)
        assert op.done is terminal, autopilot


def test_count_resent_when_no_request_then_timeout_bounded():
    s = UploadSettings(max_retries=4, stall_timeout_s=100)
    op = UploadOp(1, items(2), s)
    op.start(0.0)
    sent, t = [], 0.0
    while not op.done:
        t += 0.01
        sent += op.poll(t)
        assert t < 60
    assert types(sent) == ["MISSION_COUNT"] * 4
    assert op.result is UploadResult.TIMEOUT and op.retries == 4
    assert "MISSION_COUNT" in op.message


def test_stall_resends_last_requested_item_with_backoff():
    op = UploadOp(1, items(5), S)
    op.start(0.0)
    op.on_message(req(0), 0.005)
    op.on_message(req(1), 0.010)
    rto = op.rtt.rto()
    assert S.rto_min_s <= rto <= S.rto_max_s
    times, t = [], 0.010
    while len(times) < 3:
        t += 0.001
        out = op.poll(t)
        if out:
            assert out[0].get_type() == "MISSION_ITEM_INT" and out[0].seq == 1
            times.append(t)
    gaps = [times[0] - 0.010, times[1] - times[0], times[2] - times[1]]
    assert gaps[0] == pytest.approx(rto, abs=0.002)
    assert gaps[1] > gaps[0] and gaps[2] > gaps[1]  # backoff


def test_stall_gives_up_within_stall_timeout():
    s = UploadSettings(stall_timeout_s=2.0, max_retries=1000)
    op = UploadOp(1, items(5), s)
    op.start(0.0)
    op.on_message(req(0), 0.01)
    t = 0.01
    while not op.done:
        t += 0.01
        op.poll(t)
    assert op.result is UploadResult.TIMEOUT and t <= 0.01 + 2.0 + s.rto_max_s + 0.02


def test_no_space_retried_in_boot_window_then_succeeds():
    op = UploadOp(1, items(2), S, boot_retry=True, ardupilot=True)
    op.start(0.0)
    op.on_message(ack(4), 0.01)
    assert not op.done
    t, counts = 0.01, 0
    while t < 2.0:  # still booting: every COUNT answered NO_SPACE
        t += 0.01
        n = types(op.poll(t)).count("MISSION_COUNT")
        counts += n
        if n:
            op.on_message(ack(4), t + 0.001)
        assert not op.done
    assert counts >= 3
    op.on_message(req(0), t)
    op.on_message(req(1), t)
    op.on_message(ack(0), t)
    assert op.result is UploadResult.ACCEPTED and op.retries >= 2


def test_no_space_boot_window_is_bounded():
    s = UploadSettings(no_space_retry_s=1.0)
    op = UploadOp(1, items(2), s, boot_retry=True)
    op.start(0.0)
    op.on_message(ack(4), 0.001)
    t = 0.0
    while not op.done:
        t += 0.01
        for m in op.poll(t):
            if m.get_type() == "MISSION_COUNT":
                op.on_message(ack(4), t + 0.001)
        assert t < 5
    assert op.result is UploadResult.NO_SPACE and 1.0 <= t <= 1.6


def test_no_space_not_retried_on_non_booting_vehicle_or_real_capacity():
    op = UploadOp(1, items(2), S, boot_retry=False)
    op.start(0)
    op.on_message(ack(4), 0.1)
    assert op.result is UploadResult.NO_SPACE
    op = UploadOp(1, items(2), S, boot_retry=True)
    op.start(0)
    op.on_message(wire(MAV.MAVLink_statustext_message(3, b"Only 1 items are supported")),
                  0.05)
    op.on_message(ack(4), 0.1)
    assert op.result is UploadResult.NO_SPACE


def test_wrong_target_and_wrong_source_ignored():
    op = UploadOp(1, items(2), S)
    op.start(0)
    assert op.on_message(req(0, sysid=2), 0.01) == []          # another vehicle
    assert op.on_message(req(0, mtype=1), 0.01) == []          # fence, not mission
    assert op.on_message(ack(0, sysid=2), 0.01) == []
    assert op.on_message(ack(14, sysid=2), 0.01) == [] and not op.done
    assert op.on_message(wire(MAV.MAVLink_mission_request_int_message(255, 190, 0, 0),
                              1, comp=42), 0.01) == []          # another component


def test_request_beyond_count_is_protocol_error():
    op = UploadOp(1, items(2), S)
    op.start(0)
    op.on_message(req(5), 0.01)
    assert op.result is UploadResult.PROTOCOL_ERROR


def test_reordered_requests_all_answered_and_progress_reported():
    seen = []
    op = UploadOp(1, items(4), S, progress=lambda d, n: seen.append((d, n)))
    op.start(0)
    for s in (0, 2, 1, 3):
        assert op.on_message(req(s), 0.01)[0].seq == s
    op.on_message(ack(0), 0.02)
    assert op.result is UploadResult.ACCEPTED and seen[-1] == (4, 4)


def test_rtt_estimator_adapts_and_clamps():
    r = RttEstimator(S)
    assert r.rto() == S.rto_initial_s
    for _ in range(20):
        r.sample(0.4)
    assert 0.4 <= r.rto() < 0.6
    assert r.rto(retries=10) == S.rto_max_s
    r2 = RttEstimator(S)
    r2.sample(0.0001)
    assert r2.rto() == S.rto_min_s


def test_rtt_upper_bound_samples_only_lower_the_estimate():
    r = RttEstimator(S)
    r.sample(1.0, upper_bound=True)  # e.g. discovery answered by a periodic 1 Hz HEARTBEAT
    assert r.provisional
    r.sample(0.002)  # the first clean sample replaces it
    assert r.srtt == pytest.approx(0.002) and not r.provisional
    r.sample(0.5, upper_bound=True)  # a MISSION_COUNT the vehicle re-sent on its 0.5 s timer
    assert r.srtt == pytest.approx(0.002) and r.rto() == S.rto_min_s
    r.sample(0.001, upper_bound=True)  # a lower bound still informs
    assert r.srtt < 0.002


def test_vehicle_rerequest_is_not_sampled():
    """Item 1 lost, the vehicle re-requests it on its own 0.5 s timer: the request for item 2
    must not yield a 0.5 s RTT sample (Karn's rule for the vehicle's retransmissions)."""
    op = UploadOp(1, items(4), S)
    op.start(0.0)
    op.on_message(req(0), 0.001)
    op.on_message(req(1), 0.002)
    srtt = op.rtt.srtt
    op.on_message(req(1), 0.502)
    op.on_message(req(2), 0.503)
    assert op.rtt.srtt == pytest.approx(srtt)


def test_mid_mission_resends_leave_room_for_the_vehicle():
    """MAVSDK drops a duplicate item but restarts its own re-request timer on each: after
    ``fast_resends`` quick re-sends, the next come at least ``slow_resend_s`` apart."""
    op = UploadOp(1, items(5), S)
    op.start(0.0)
    op.on_message(req(0), 0.001)
    op.on_message(req(1), 0.002)
    times, t = [], 0.002
    while len(times) < 4:
        t += 0.001
        if op.poll(t):
            times.append(t)
    gaps = [b - a for a, b in zip([0.002] + times, times)]
    assert all(g < 0.2 for g in gaps[:S.fast_resends])
    assert all(g >= S.slow_resend_s - 0.002 for g in gaps[S.fast_resends:])
    assert not op.done
    while not op.done:  # a vehicle that forgot the transfer: the attempt ends, bounded
        t += 0.001
        if op.poll(t):
            times.append(t)
        assert t < 10
    assert op.result is UploadResult.TIMEOUT
    assert len(times) == S.fast_resends + S.slow_resends


def test_lost_final_ack_ends_the_attempt_after_final_resends():
    op = UploadOp(1, items(2), S)
    op.start(0.0)
    op.on_message(req(0), 0.001)
    op.on_message(req(1), 0.002)
    t, sent = 0.002, 0
    while not op.done:
        t += 0.001
        sent += len(op.poll(t))
        assert t < 2.0
    assert op.result is UploadResult.TIMEOUT and sent == S.final_resends
    assert "final MISSION_ACK" in op.message


# --------------------------------------------------------------------------- DownloadOp ----

def count_msg(n, sysid=1, mtype=0):
    return wire(MAV.MAVLink_mission_count_message(255, 190, n, mtype), sysid)


def item_msg(it, sysid=1):
    return wire(it.to_message(MAV.MAVLink(None), 255, 190), sysid)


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


# ------------------------------------------- the mock's mission server on virtual time ----

AP, PX4, GENERIC = (MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, MAV.MAV_AUTOPILOT_PX4,
                    MAV.MAV_AUTOPILOT_GENERIC)


def run(net, missions, clock, settings=S, progress=None, hooks=None):
    jobs = {s: VehicleJob(s, settings, mission=m, progress=progress) for s, m in missions.items()}
    wait = net.wait
    if hooks:
        def wait(links, timeout_s):
            net.wait(links, timeout_s)
            for h in hooks:
                h(clock.t)
    run_jobs(session(net, wait), jobs, settings, max_seconds=300)
    return {s: j.report for s, j in jobs.items()}


def fleet(loss=0.0, seed=0, **kw):
    clock = FakeClock()
    net = FakeNet(clock, loss=loss, seed=seed)
    vs = {s: MissionVehicle(s, net, **kw) for s in (1, 2, 3)}
    for v in vs.values():
        net.add(v)
    return clock, net, vs


def storable(its, **fields):
    """Items with values ArduPilot stores exactly (whole-cm altitudes, param4 0), so the strict
    oracle can compare what the mock's ArduPilot holds after a restore of what it reported."""
    return tuple(MissionItem(**{**it.__dict__, "param4": 0.0, "z": 50.0 + 0.25 * it.seq, **fields})
                 for it in its)


def missions(n=20):
    return {s: Mission(s, tuple(MissionItem(**{**it.__dict__, "x": it.x + s})
                                for it in storable(items(n)))) for s in (1, 2, 3)}


@pytest.mark.parametrize("autopilot", [AP, PX4, GENERIC])
def test_three_vehicles_in_parallel_verified(autopilot):
    clock, net, vs = fleet(autopilot=autopilot)
    ms = missions()
    prog = []
    reps = run(net, ms, clock, progress=lambda s, d, n: prog.append((s, d, n)))
    for s, r in reps.items():
        assert r.ok and r.result is UploadResult.ACCEPTED and r.verified, r
        assert compare_items(ms[s].items, vs[s].stored, ardupilot=autopilot == AP) == []
        assert (s, 20, 20) in prog
    assert net.sent[0] == "HEARTBEAT"
    assert clock.t < 2.0


@pytest.mark.parametrize("seed", range(4))
def test_lossy_link_30_percent_still_verified(seed):
    clock, net, vs = fleet(loss=0.3, seed=seed)
    ms = missions(30)
    reps = run(net, ms, clock)
    for s, r in reps.items():
        assert r.ok, r
        assert compare_items(ms[s].items, vs[s].stored, ardupilot=True) == []


def test_no_vehicle_is_a_clear_failure_within_discover_timeout():
    clock, net, vs = fleet()
    vs[2].silent = True
    reps = run(net, missions(), clock)
    assert reps[2].result is UploadResult.NO_VEHICLE and reps[2].seconds <= 5.1
    assert reps[1].ok and reps[3].ok


def test_vehicle_gone_mid_upload_fails_within_10_s():
    clock, net, vs = fleet()
    def hook(now):
        if vs[1].items_received >= 5:
            vs[1].silent = True
    reps = run(net, missions(50), clock, hooks=[hook])
    r = reps[1]
    assert r.result is UploadResult.TIMEOUT and r.seconds < 10 and not r.ok
    assert "partial" in r.message


def test_reboot_mid_upload_recovers():
    clock, net, vs = fleet(autopilot=PX4, rerequest_s=0.25, cancel_s=5.0)
    done = {"x": False}

    def hook(now):
        if not done["x"] and vs[2].items_received >= 10:
            vs[2].reboot(now)
            done["x"] = True
    ms = missions(30)
    reps = run(net, ms, clock, hooks=[hook])
    assert done["x"] and reps[2].ok and reps[2].retries > 0
    assert compare_items(ms[2].items, vs[2].stored) == []


def test_boot_no_space_then_accepted():
    clock, net, vs = fleet(boot_no_space_s=2.0)
    reps = run(net, missions(), clock)
    for r in reps.values():
        assert r.ok and r.retries >= 2
    assert vs[1].received_counts >= 3


def test_capacity_no_space_reported_and_old_mission_kept():
    old = items(3)
    clock, net, vs = fleet(autopilot=GENERIC, capacity=10, initial=old)
    reps = run(net, missions(20), clock)
    r = reps[1]
    assert r.result is UploadResult.NO_SPACE and not r.ok
    assert compare_items(r.previous, old) == [] and compare_items(vs[1].stored, old) == []
    assert r.holds is Holds.PREVIOUS_KEPT and r.restored is None


def test_wrong_but_accepted_is_caught_and_previous_restored():
    old = tuple(MissionItem(**{**it.__dict__, "z": 99.0}) for it in items(4))
    clock, net, vs = fleet(autopilot=AP, initial=old)
    vs[3].corrupt = True
    reps = run(net, missions(10), clock, hooks=[lambda now: setattr(vs[3], "corrupt",
                                                                       vs[3].corrupt)])
    r = reps[3]
    assert r.result is UploadResult.VERIFY_FAILED and not r.ok and not r.verified
    # corrupt is still on while restoring: the restore's own check by download says so
    assert r.restored is True and "restored but the download differs" in r.message
    assert r.holds is Holds.PARTIAL and r.differences and "seq 1: z" in r.differences[0]
    assert len(vs[3].stored) == len(old)
    assert reps[1].ok and reps[2].ok


def test_messages_addressed_to_another_gcs_are_ignored():
    clock, net, vs = fleet(autopilot=GENERIC)
    vs[1].requests_to = 254  # a vehicle talking to some other GCS
    reps = run(net, missions(5), clock, settings=UploadSettings(stall_timeout_s=1.0,
                                                                upload_attempts=1))
    assert reps[1].result is UploadResult.TIMEOUT
    assert reps[2].ok and reps[3].ok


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


# ------------------------------------------------------------- never leave a vehicle worse off ----

def test_lost_final_ack_but_complete_mission_is_kept_and_verified():
    """Every attempt's final ACK is lost, yet the vehicle stored the whole mission: a download
    shows it, so it is reported verified and never wiped by a restore."""
    old = items(4)
    # a vehicle that answers the re-sent last item with its final ACK again (lost too); ArduPilot
    # answers MAV_MISSION_ERROR instead (the test after the next)
    clock, net, vs = fleet(autopilot=GENERIC, initial=old)
    vs[2].drop_final_ack = True
    ms = missions(12)
    reps = run(net, ms, clock)
    r = reps[2]
    assert r.ok and r.verified and r.holds is Holds.NEW_VERIFIED, r
    assert "after: timeout" in r.message and r.restored is None
    assert compare_items(ms[2].items, vs[2].stored) == []


def test_refused_item_leaves_partial_mission_which_is_restored_and_checked():
    old = storable(items(6), z=77.0)
    clock, net, vs = fleet(autopilot=AP, initial=old)
    ms = missions(12)
    bad = list(ms[1].items)
    bad[5] = MissionItem(**{**bad[5].__dict__, "command": 31999})  # ArduPilot keeps items 0..4
    ms[1] = Mission(1, tuple(bad))
    reps = run(net, ms, clock)
    r = reps[1]
    assert r.result is UploadResult.UNSUPPORTED and not r.ok
    assert r.restored is True and r.holds is Holds.PREVIOUS_RESTORED, r
    assert "restored and verified by download" in r.message
    assert compare_items(old, vs[1].stored, ardupilot=True) == []
    assert reps[2].holds is Holds.NEW_VERIFIED


def test_refused_first_item_changes_nothing_and_no_restore_is_sent():
    old = items(6)
    clock, net, vs = fleet(autopilot=GENERIC, initial=old)  # a generic vehicle, not atomic
    ms = missions(12)
    ms[1] = Mission(1, (MissionItem(**{**ms[1].items[0].__dict__, "command": 31999}),)
                    + ms[1].items[1:])
    reps = run(net, ms, clock)
    r = reps[1]
    assert r.result is UploadResult.UNSUPPORTED
    assert r.holds is Holds.PREVIOUS_VERIFIED and r.restored is None, r
    assert compare_items(old, vs[1].stored) == []


def test_empty_mission_clears_an_ardupilot_and_says_so():
    clock, net, vs = fleet(autopilot=AP, initial=items(5))
    reps = run(net, {1: Mission(1, ())}, clock)
    r = reps[1]
    assert r.ok and r.holds is Holds.NOTHING and "mission was cleared" in r.message
    assert vs[1].stored == []


def test_cleared_ardupilot_download_gets_home_from_home_position():
    clock, net, vs = fleet(autopilot=AP)
    vs[1].home = (-353632621, 1491652374, 584090)
    job = VehicleJob(1, S, kind="download")
    run_jobs(session(net), {1: job}, S, max_seconds=60)
    r = job.report
    assert r.result.ok and r.items == ()
    h = r.home
    assert (h.seq, h.frame, h.command, h.x, h.y, h.z) == (0, 0, 16, -353632621, 1491652374, 584.09)


class RejectingNet(FakeNet):
    """Delivers the vehicle's frames as our parser would with a key they do not verify with."""

    def __init__(self, clock, signed=True):
        super().__init__(clock)
        self.signed = signed

    def poll(self):
        out = []
        for m in super().poll():
            buf = bytearray(m.get_msgbuf())
            if self.signed:
                buf[2] |= 0x01
            out.append(SignatureReject(bytes(buf)))
        return out


@pytest.mark.parametrize("signed,words", [(True, "bad signature: the vehicle signs with another key"),
                                          (False, "does not sign its messages")])
def test_signature_rejects_are_named_not_no_heartbeat(signed, words):
    clock = FakeClock()
    net = RejectingNet(clock, signed=signed)
    net.add(MissionVehicle(1, net))
    job = VehicleJob(1, S, mission=Mission(1, items(3)), signing=True)
    run_jobs(session(net), {1: job}, S, max_seconds=60)
    r = job.report
    assert r.result is UploadResult.SIGNING and words in r.message, r
    assert r.holds is Holds.NOT_REACHED
    assert r.seconds <= 2.0  # virtual time: one HEARTBEAT plus the grace, not the 5 s timeout


def test_signing_vehicle_ignoring_our_unsigned_messages_is_named():
    clock, net, vs = fleet(autopilot=AP)
    v = vs[1]
    v.tx.signing.secret_key = bytes(range(32))
    v.tx.signing.sign_outgoing = True
    v.deaf = True  # requires signatures: answers nothing of ours
    reps = run(net, missions(5), clock)
    r = reps[1]
    assert r.result is UploadResult.SIGNING and "give its key with --signing-key" in r.message, r
    assert r.holds is Holds.NOT_REACHED and reps[2].ok


def test_atomic_vehicle_that_accepted_a_wrong_mission_gets_the_previous_back():
    """Atomic storage does not help once a wrong mission was ACCEPTED: it replaced the old."""
    old = tuple(MissionItem(**{**it.__dict__, "z": 55.0}) for it in items(4))
    clock, net, vs = fleet(autopilot=PX4, initial=old)
    vs[1].corrupt = True

    def hook(now):  # the three upload attempts are corrupted, the restore (4th COUNT) is not
        vs[1].corrupt = vs[1].received_counts < 4
    reps = run(net, missions(8), clock, hooks=[hook])
    r = reps[1]
    assert r.result is UploadResult.VERIFY_FAILED and r.restored is True, r
    assert r.holds is Holds.PREVIOUS_RESTORED and compare_items(old, vs[1].stored) == []
    assert r.differences and all(": z " in d for d in r.differences)


def test_mission_error_to_a_resent_last_item_after_a_lost_ack_is_checked_not_re_uploaded():
    """ArduPilot answers the re-sent last item with MAV_MISSION_ERROR once it has stored the whole
    mission (its final ACK was lost): the uploader looks at what it holds instead of uploading again
    (a second upload over a lossy link can leave it partial, and then the backup would be restored
    over a mission that was right). Seen on ArduCopter SITL through a 20 % loss relay."""
    clock, net, vs = fleet(autopilot=AP, initial=items(4))
    vs[2].drop_final_ack = True  # ArduPilot (the mock's, as measured) answers a late item with MAV_MISSION_ERROR
    ms = missions(12)
    reps = run(net, ms, clock)
    r = reps[2]
    assert r.ok and r.verified and r.holds is Holds.NEW_VERIFIED, r
    assert vs[2].received_counts == 1  # one upload, then a download that found it complete
    assert compare_items(ms[2].items, vs[2].stored, ardupilot=True) == []

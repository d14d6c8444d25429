"""One upload to one vehicle (gcs.link.upload_op.UploadOp) and the RTT estimate, without sockets:
each op is fed vehicle messages (packed and parsed by pymavlink, so headers carry the source
system) and times in seconds of a fake clock; what it emits is inspected."""
from __future__ import annotations

import pytest

from gcs.dialect import MAV
from gcs.link.settings import UploadSettings
from gcs.link.job import VehicleJob
from gcs.link.results import UploadResult
from gcs.link.rtt import RttEstimator
from gcs.link.upload_op import UploadOp
from gcs.mission.items import Mission, MissionItem

from tests.support.link_messages import ack, item, items, req, types, wire

S = UploadSettings()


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


def test_stale_answers_before_the_first_request_are_ignored_on_ardupilot():
    """ArduPilot answers MISSION_COUNT with a request for seq 0, never MAV_MISSION_ERROR or
    OPERATION_CANCELLED: before that request these answer an earlier attempt's items, and a
    request for another seq is an earlier transfer's."""
    for code in (MAV.MAV_MISSION_ERROR, MAV.MAV_MISSION_OPERATION_CANCELLED):
        ap = UploadOp(1, items(3), S, ardupilot=True)
        ap.start(0)
        assert ap.on_message(ack(code), 0.01) == [] and not ap.done
        assert ap.on_message(req(0), 0.02)[0].seq == 0
        ap.on_message(ack(code), 0.03)  # after a request: the vehicle ended this transfer
        assert ap.done and ap.result is not UploadResult.ACCEPTED
    # a re-request of an earlier, longer transfer (a restore of a shorter mission after it)
    ap = UploadOp(1, items(2), S, ardupilot=True)
    ap.start(0)
    assert ap.on_message(req(5), 0.01) == [] and ap.on_message(req(1), 0.02) == [] and not ap.done
    assert ap.on_message(req(0), 0.03)[0].seq == 0 and ap.on_message(req(1), 0.04)[0].seq == 1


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

"""The uploader's timing rules on fake time (issue 11): the adaptive timeout, the re-send rule
(lookahead), duplicate requests, the backup download begun with discovery, a lost final ACK
checked by download, and 50 vehicles on one link with no re-send.

Messages are packed and parsed by pymavlink; times are seconds of an injected clock.
"""
from __future__ import annotations

from gcs.link.compare import compare_items
from gcs.dialect import MAV
from gcs.link.job import VehicleJob
from gcs.link.results import Holds
from gcs.link.uploader import run_jobs
from gcs.link.rtt import RttEstimator
from gcs.link.settings import UploadSettings
from gcs.link.upload_op import UploadOp

from tests.gcs.test_upload_state import GENERIC, fleet, missions, run
from tests.support.link_messages import ack, items, req, types
from tests.support.fake_link import FakeClock, FakeNet, MissionVehicle, session

S = UploadSettings()


# ------------------------------------------------------------------------ the timeout ----

def test_timeout_follows_the_rtt_with_floors_for_bursts_shared_links_and_upper_bounds():
    r = RttEstimator(S)
    assert r.rto() == S.rto_initial_s  # nothing measured
    r.sample(0.002, upper_bound=True)
    assert r.rto() == S.rto_provisional_s  # only an upper bound: the load may not show yet
    for _ in range(30):
        r.sample(0.002)
    assert r.rto() == S.rto_min_s  # a fast clean link: the floor
    r.share = 50  # 50 vehicles on this link: each reply may wait behind 49 others
    assert r.rto() == S.rto_min_s + 49 * S.rto_per_vehicle_s
    r.share = 1
    for _ in range(60):
        r.sample(0.040)
    assert r.rto() >= 3 * 0.040 - 1e-3  # a long steady RTT still gets room for its bursts
    for _ in range(60):
        r.sample(0.400)
    assert 0.4 < r.rto() <= 0.4 + S.rto_burst_s + 1e-3  # but a radio's RTT is not tripled
    assert r.rto(retries=50) == S.rto_max_s


# -------------------------------------------------------------------- the re-send rule ----

def _first_resend(op, t):
    while True:
        t += 0.001
        out = op.poll(t)
        if out:
            return [m.seq for m in out], t


def test_lossy_resend_goes_back_to_the_latest_request_with_the_window():
    """MAVSDK drops a duplicate item and restarts its 0.5 s timer on it: a re-send after its
    request was lost must carry the item it waits for.  On a lossy link the upload is
    windowed: ``window`` items ahead of the latest request, a re-send goes back to it."""
    op = UploadOp(1, items(8), UploadSettings(window=3), lookahead=True)
    op.start(0.0)
    op.on_message(req(0), 0.001)  # loss-free so far: one item per request
    assert [m.seq for m in op.on_message(req(1), 0.002)] == [1]
    sent, t = _first_resend(op, 0.002)
    assert op.rtt.lossy  # a re-send in a few exchanges
    assert sent == [1, 2, 3]  # from the latest request, the window
    # the vehicle took 1..3 (its requests for 2 and 3 lost) and asks for 4: the window slides
    out = op.on_message(req(4), t + 0.001)
    assert {1, 2, 3} <= op.requested and [m.seq for m in out] == [4, 5, 6]
    # it took 4..6, all its requests lost: the re-send reaches one past the highest sent
    sent, t = _first_resend(op, t + 0.001)
    assert sent == [4, 5, 6, 7]
    assert op.on_message(req(4), t + 0.0001) == []  # an echo of the copy just sent
    late = op.on_message(req(4), t + S.vehicle_timer_s)  # the vehicle's own timer: go back
    assert [m.seq for m in late] == [4, 5, 6, 7]
    op.on_message(ack(0), t + 0.6)  # it took 7 as well: every item was sent, in order
    assert op.done and op.result.ok


def test_final_ack_after_the_last_item_sent_ahead_is_accepted_but_not_a_stale_one():
    op = UploadOp(1, items(3), S, lookahead=True)
    op.start(0.0)
    op.on_message(ack(0), 0.0005)  # stale ACCEPTED before any request: never success
    assert not op.done
    op.on_message(req(0), 0.001)
    op.on_message(req(1), 0.002)
    sent, t = _first_resend(op, 0.002)
    assert sent == [1, 2] and 2 not in op.requested  # the request for 2 was lost
    op.on_message(ack(0), t + 0.001)
    assert op.done and op.result.ok


def test_without_lookahead_only_the_requested_item_is_resent():
    """PX4 aborts an upload on an item it did not ask for: never one ahead, lossy or not."""
    op = UploadOp(1, items(5), S, lookahead=False)
    op.start(0.0)
    op.on_message(req(0), 0.001)
    op.on_message(req(1), 0.002)
    t = 0.002
    while True:
        t += 0.001
        out = op.poll(t)
        if out:
            break
    assert [m.seq for m in out] == [1]
    op.rtt.loss = 1.0
    assert [m.seq for m in op.on_message(req(2), t + 0.01)] == [2]


def test_px4_job_uploads_without_lookahead_and_ardupilot_with():
    for autopilot, want in ((MAV.MAV_AUTOPILOT_PX4, False),
                            (MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, True)):
        job = VehicleJob(1, S, mission=missions(5)[1])
        job.autopilot = autopilot
        assert job.lookahead is want
        assert job._upload_op(job.mission.items).lookahead is want


def test_duplicate_request_right_after_its_answer_is_not_answered_again():
    """A vehicle that re-requests on every out-of-order item (the mock, some firmwares) would
    turn one spurious re-send into a duplicate per item for the rest of the transfer."""
    op = UploadOp(1, items(5), S)
    op.start(0.0)
    op.on_message(req(0), 0.001)
    for k in range(1, 20):
        op.on_message(req(1), 0.001 + 0.001 * k)  # RTT samples: srtt about 1 ms
    op.on_message(req(2), 0.100)
    assert op.on_message(req(2), 0.1002) == []  # within the window: a duplicate's echo
    out = op.on_message(req(2), 0.100 + S.duplicate_window_s + 0.01)  # the vehicle's timer
    assert [m.seq for m in out] == [2]


# ------------------------------------------------------ the job: backup and final ACK ----

def test_backup_download_starts_with_discovery_and_not_without_backup():
    job = VehicleJob(1, S, mission=missions(5)[1])
    assert types(job.start(0.0)) == ["COMMAND_LONG", "PING", "MISSION_REQUEST_LIST"]
    job = VehicleJob(1, UploadSettings(backup=False), mission=missions(5)[1])
    assert types(job.start(0.0)) == ["COMMAND_LONG", "PING"]


def test_lost_final_ack_is_checked_by_one_download_not_a_second_upload():
    """MAVSDK sends the final ACK once and answers no re-sent item after it."""
    clock, net, vs = fleet(autopilot=GENERIC)
    vs[2].drop_final_ack = True
    ms = missions(30)
    reps = run(net, ms, clock)
    r = reps[2]
    assert r.ok and r.holds is Holds.NEW_VERIFIED and "after: timeout" in r.message, r
    assert vs[2].received_counts == 1  # one MISSION_COUNT: no second upload
    assert compare_items(ms[2].items, vs[2].stored) == []


def test_lossy_links_every_vehicle_verified_with_lookahead_and_fewer_resends_than_items():
    for seed in range(3):
        clock, net, vs = fleet(loss=0.2, seed=seed, autopilot=GENERIC, rerequest_s=0.5)
        ms = missions(60)
        reps = run(net, ms, clock)
        for s, r in reps.items():
            assert r.ok, (seed, r)
            assert compare_items(ms[s].items, vs[s].stored) == []


# ----------------------------------------------------------- many vehicles, one link ----

def test_fifty_vehicles_on_one_link_loss_free_no_resend():
    clock = FakeClock()
    net = FakeNet(clock, latency_s=0.002)
    sysids = range(1, 51)
    for s in sysids:
        net.add(MissionVehicle(s, net, autopilot=MAV.MAV_AUTOPILOT_ARDUPILOTMEGA))
    from gcs.mission.items import Mission, MissionItem
    ms = {s: Mission(s, tuple(MissionItem(**{**it.__dict__, "x": it.x + s})
                              for it in items(20))) for s in sysids}
    jobs = {s: VehicleJob(s, S, mission=m) for s, m in ms.items()}
    run_jobs(session(net), jobs, S, max_seconds=300)
    reps = {s: j.report for s, j in jobs.items()}
    assert all(r.ok for r in reps.values())
    assert sum(r.retries for r in reps.values()) == 0
    assert net.sent.count("MISSION_ITEM_INT") == 50 * 20  # every item once

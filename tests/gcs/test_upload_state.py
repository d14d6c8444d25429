"""Every vehicle's job of the uploader (gcs.link.job.VehicleJob) in the session's one loop, without
sockets: the mock's own vehicle side of the mission protocol (sitl_mock's MissionServer, in
tests.support.fake_link.MissionVehicle) over a seeded lossy FakeNet on virtual time: parallel
vehicles, loss, silence, reboots, boot windows, refusals, wrong-but-accepted missions, signing,
and never leaving a vehicle worse off."""
from __future__ import annotations

import pytest

from gcs.dialect import MAV
from gcs.link.compare import compare_items
from gcs.link.connection import SignatureReject
from gcs.link.job import VehicleJob
from gcs.link.results import Holds, UploadResult
from gcs.link.settings import UploadSettings
from gcs.link.uploader import run_jobs
from gcs.mission.items import Mission, MissionItem

from tests.support.fake_link import FakeClock, FakeNet, MissionVehicle, session
from tests.support.link_messages import items

S = UploadSettings()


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


@pytest.mark.parametrize("loss,seed", [(0.0, 0), (0.2, 3)])
def test_stale_errors_after_a_vehicle_timeout_do_not_end_the_next_attempts(loss, seed):
    """A ground station starved for longer than ArduPilot's upload timeout (8 s of its own time:
    0.8 s of wall time in SITL at 10x) mid-upload: the vehicle cancels (OPERATION_CANCELLED); the
    items answered to its re-requests, read late in one burst, reach it after the cancel and each
    gets MAV_MISSION_ERROR, which come back after the next MISSION_COUNT.  They answer the old
    attempt: the new one goes on (one new upload, verified), not one attempt lost per ERROR until
    the backup is restored.  Seen on ArduPlane SITL through a 20 % loss relay under load."""
    clock, net, vs = fleet(loss=loss, seed=seed, autopilot=AP, initial=items(4))
    v = vs[2]
    frozen = []

    def starve(now):  # once vehicle 2 holds 6 items: 9 s of its time without the ground side
        up = v.server.uploads.active
        if not frozen and up is not None and up.expected >= 6:
            frozen.append(now)
            while clock.t < now + 9.0:  # vehicles and deliveries to them run, nothing is read
                net.wait([], 0.05)
    reps = run(net, missions(20), clock, hooks=[starve])
    r = reps[2]
    assert frozen and v.server.stats.uploads_failed >= 1  # it did cancel the first upload
    assert r.ok and r.verified and r.holds is Holds.NEW_VERIFIED, r
    # the first attempt's MISSION_COUNT, then one new attempt (its COUNT re-sent where lost)
    assert v.received_counts == 2 if loss == 0 else v.received_counts <= 4, v.received_counts
    assert reps[1].ok and reps[3].ok

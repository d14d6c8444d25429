"""Our uploader against sitl_mock over 127.0.0.1: three vehicles, both personalities, both
topologies, each fault, reboot, boot NO_SPACE, capacity, restore, signing."""
from __future__ import annotations

import math

import pytest

from gcs.mission.items import Mission, MissionItem
from gcs.link.compare import compare_items
from gcs.link.uploader import Holds, UploadResult, UploadSettings, upload_missions

from tests.support.firmware_oracle import ardupilot_diffs

sitl_mock = pytest.importorskip("sitl_mock")
MockFleet = sitl_mock.MockFleet

pytestmark = pytest.mark.timeout(60)
SYSIDS = (1, 2, 3)
KEY = bytes(range(1, 33))
QUICK_FAIL = UploadSettings(discover_timeout_s=1.0, stall_timeout_s=1.0, min_retries=2,
                            upload_attempts=1)


def mission(sysid: int, n: int, bad_at: int | None = None) -> Mission:
    """Home (seq 0, as in a .waypoints file), takeoff, waypoints, land; ``bad_at``: an
    unsupported command there."""
    items = [MissionItem(0, 0, 16, 0, 1, 0.0, 0.0, 0.0, 0.0, 473977000, 85456000, 488.0),
             MissionItem(1, 6, 22, 0, 1, 0.0, 0.0, 0.0, math.nan, 473977000, 85456000, 20.0)]
    items += [MissionItem(i, 6, 16, 0, 1, 0.0, 2.0, 0.0, math.nan,
                          473977000 + 900 * i + sysid, 85456000 - 600 * i, 30.0 + 0.37 * i)
              for i in range(2, n - 1)]
    items.append(MissionItem(n - 1, 6, 21, 0, 1, 0.0, 0.0, 0.0, 0.0, 473977000, 85456000, 0.0))
    if bad_at is not None:
        items[bad_at] = MissionItem(bad_at, 6, 31999, 0, 1, 0, 0, 0, 0, 473977000, 85456000, 9.0)
    return Mission(sysid, tuple(items))


def connection(fleet, per_vehicle: bool):
    return fleet.urls if per_vehicle else next(iter(fleet.urls.values()))


def assert_stored(fleet, personality, missions, reports):
    for s, m in missions.items():
        r = reports[s]
        assert r.ok and r.verified and r.result is UploadResult.ACCEPTED, r
        if personality == "ardupilot":  # stored in its own form (the mock as the real one)
            assert ardupilot_diffs(m.items, fleet.mission(s)) == []
        else:
            assert compare_items(m.items, fleet.mission(s)) == []


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
@pytest.mark.parametrize("per_vehicle", [False, True], ids=["one-port", "port-per-vehicle"])
def test_three_vehicles_both_personalities_both_topologies(personality, per_vehicle):
    with MockFleet(sysids=SYSIDS, personality=personality, port_per_vehicle=per_vehicle) as f:
        ms = {s: mission(s, 60) for s in SYSIDS}
        reps = upload_missions(connection(f, per_vehicle), ms)
        assert_stored(f, personality, ms, reps)
        if personality == "px4":
            for s in SYSIDS:
                assert reps[s].opaque_id != 0 and reps[s].opaque_id == f.opaque_id(s)
        if personality == "ardupilot":
            assert "home" in reps[1].message


@pytest.mark.parametrize("personality,faults", [
    ("ardupilot", dict(loss=0.2)),
    ("px4", dict(loss=0.2)),
    ("px4", dict(duplicate=0.3)),
    ("ardupilot", dict(reorder=0.3)),
    ("px4", dict(latency_ms=40, jitter_ms=30)),
    ("ardupilot", dict(loss=0.1, duplicate=0.1, reorder=0.1, latency_ms=5, jitter_ms=5)),
])
def test_each_fault_still_verified(personality, faults):
    with MockFleet(sysids=SYSIDS, personality=personality, seed=7) as f:
        f.set_faults(None, **faults)
        ms = {s: mission(s, 15) for s in SYSIDS}
        reps = upload_missions(connection(f, False), ms)
        assert_stored(f, personality, ms, reps)


def test_reboot_mid_upload_recovers():
    with MockFleet(sysids=SYSIDS, personality="px4") as f:
        ms = {s: mission(s, 40) for s in SYSIDS}
        rebooted = []

        def progress(sysid, done, total):
            if sysid == 2 and done == 15 and not rebooted:
                f.reboot(2)
                rebooted.append(done)
        reps = upload_missions(connection(f, False), ms, progress=progress)
        assert rebooted
        assert_stored(f, "px4", ms, reps)
        assert reps[2].retries > 0


def test_boot_window_no_space_is_retried():
    with MockFleet(sysids=SYSIDS, personality="ardupilot", boot_no_space_s=1.0) as f:
        ms = {s: mission(s, 10) for s in SYSIDS}
        reps = upload_missions(connection(f, True), ms)
        assert_stored(f, "ardupilot", ms, reps)
        assert all(r.retries >= 1 for r in reps.values())


def test_capacity_no_space_keeps_the_previous_mission():
    with MockFleet(sysids=(1,), personality="px4", capacity=20) as f:
        old = {1: mission(1, 8)}
        assert upload_missions(connection(f, False), old)[1].ok
        r = upload_missions(connection(f, False), {1: mission(1, 30)})[1]
        assert r.result is UploadResult.NO_SPACE and not r.ok
        assert compare_items(old[1].items, f.mission(1)) == []


def test_failed_upload_on_non_atomic_vehicle_restores_the_old_mission():
    with MockFleet(sysids=(1, 2), personality="ardupilot") as f:
        old = {s: mission(s, 12) for s in (1, 2)}
        assert all(r.ok for r in upload_missions(connection(f, False), old).values())
        new = {1: mission(1, 20, bad_at=10), 2: mission(2, 20)}
        reps = upload_missions(connection(f, False), new)
        r = reps[1]
        assert r.result is UploadResult.UNSUPPORTED and not r.ok
        # restored if the refused upload left items behind, else found unchanged by download
        assert r.holds in (Holds.PREVIOUS_RESTORED, Holds.PREVIOUS_VERIFIED), r
        assert ("restored" if r.restored else "still holds its previous mission") in r.message
        assert ardupilot_diffs(old[1].items, fleet_items(f, 1)) == []
        assert reps[2].ok


def fleet_items(f, sysid):
    return f.mission(sysid)


def test_vehicle_gone_is_a_clear_failure():
    with MockFleet(sysids=SYSIDS, personality="ardupilot") as f:
        f.set_faults(3, silent=True)
        ms = {s: mission(s, 30) for s in SYSIDS}
        reps = upload_missions(connection(f, False), ms)
        assert reps[3].result is UploadResult.NO_VEHICLE
        assert reps[1].ok and reps[2].ok


def test_vehicle_silent_mid_upload_times_out():
    with MockFleet(sysids=(1,), personality="ardupilot") as f:
        def progress(sysid, done, total):
            if done == 10:
                f.set_faults(1, silent=True)
        r = upload_missions(connection(f, False), {1: mission(1, 40)}, progress=progress)[1]
        # no wall-clock bound here (it took 11.1 s once beside a CPU hog and another test run):
        # how soon it gives up is held on virtual time in test_upload_state.py
        # (test_vehicle_gone_mid_upload_fails_within_10_s)
        assert r.result is UploadResult.TIMEOUT and not r.ok
        assert "partial" in r.message


def test_signed_upload_accepted_and_unsigned_or_wrong_key_rejected():
    with MockFleet(sysids=SYSIDS, personality="px4", signing_key=KEY.hex()) as f:
        ms = {s: mission(s, 10) for s in SYSIDS}
        reps = upload_missions(connection(f, False), ms, signing_key=KEY)
        assert_stored(f, "px4", ms, reps)
        before = {s: f.rejected(s) for s in SYSIDS}
        assert all(b["bad_signature"] == 0 for b in before.values())
        other = {s: mission(s, 5) for s in SYSIDS}
        for key, counter in ((None, "unsigned"), (bytes(32), "bad_signature")):
            reps = upload_missions(connection(f, False), other, signing_key=key,
                                   settings=QUICK_FAIL)
            for s in SYSIDS:
                assert not reps[s].ok and reps[s].result is UploadResult.SIGNING, reps[s]
                assert ("bad signature: the vehicle signs with another key" in reps[s].message
                        if key else "--signing-key" in reps[s].message)
                assert reps[s].holds is Holds.NOT_REACHED
                assert f.rejected(s)[counter] > before[s][counter]
                assert compare_items(ms[s].items, f.mission(s)) == []  # unchanged

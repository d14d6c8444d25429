"""A stop (Ctrl-C, SIGTERM: a KeyboardInterrupt in the session's loop) in the middle of an upload
leaves every vehicle with a whole mission, its previous one or the new one verified, never a half
one (gcs.link.job_upload.UploadPhases.stop_upload, gcs.link.dispatcher.Dispatcher.wind_up): the
mock's own vehicle side of the mission protocol (sitl_mock's MissionServer, held to ArduPilot by
the contract tests) on fake time, the stop injected at a chosen item of the transfer; what each
vehicle holds is read from its storage (the oracle), not from our reports."""
from __future__ import annotations

import pytest

from gcs.link.compare import compare_items
from gcs.link.job import VehicleJob
from gcs.link.results import Holds, UploadResult
from gcs.link.uploader import UploadStopped, run_jobs
from gcs.mission.items import Mission

from tests.gcs.test_upload_state import AP, GENERIC, S, fleet, missions, storable
from tests.support.fake_link import session
from tests.support.link_messages import items


def _stopped(net, ms, when):
    """Upload ``ms``; ``when(net)`` is asked after every step of fake time and raises the
    KeyboardInterrupt the signal would.  Returns the reports of the UploadStopped."""
    jobs = {s: VehicleJob(s, S, mission=m) for s, m in ms.items()}
    fired = []

    def wait(links, timeout_s):
        net.wait(links, timeout_s)
        if not fired and when(net):
            fired.append(net.clock.t)
            raise KeyboardInterrupt
    with pytest.raises(UploadStopped) as e:
        run_jobs(session(net, wait), jobs, S, max_seconds=300)
    assert fired
    return e.value.reports


def _whole(stored, old, new, ardupilot=True) -> str:
    if not compare_items(new, stored, ardupilot=ardupilot):
        return "new"
    if not compare_items(old, stored, ardupilot=ardupilot):
        return "old"
    return f"HALF ({len(stored)} items)"


@pytest.mark.parametrize("at_item", [1, 6, 11])
def test_a_stop_mid_upload_restores_the_previous_mission(at_item):
    old = storable(items(8), z=77.0)
    clock, net, vs = fleet(autopilot=AP, initial=old)
    ms = missions(20)
    reps = _stopped(net, ms, lambda n: vs[2].items_received >= at_item)
    for s, v in vs.items():
        held = _whole(v.stored, old, ms[s].items)
        assert held in ("old", "new"), (s, held, reps[s])
        r = reps[s]
        if held == "old":
            assert r.holds in (Holds.PREVIOUS_RESTORED, Holds.PREVIOUS_KEPT) and not r.ok, r
        else:
            assert r.holds is Holds.NEW_VERIFIED and r.ok, r
    r2 = reps[2]  # stopped with items in flight: put back, and checked by download
    assert r2.result is UploadResult.CANCELLED and r2.holds is Holds.PREVIOUS_RESTORED and r2.restored, r2
    assert "stopped (Ctrl-C / SIGTERM) during the upload; previous mission restored and verified" in r2.message


def test_a_stop_mid_upload_on_an_empty_vehicle_clears_it_again():
    clock, net, vs = fleet(autopilot=AP)
    ms = missions(20)
    reps = _stopped(net, ms, lambda n: vs[1].items_received >= 5)
    assert vs[1].stored == [] and reps[1].holds is Holds.NOTHING, reps[1]
    assert all(_whole(vs[s].stored, (), ms[s].items) in ("old", "new") for s in vs)


def test_a_stop_before_the_upload_changes_nothing():
    old = items(6)
    clock, net, vs = fleet(autopilot=GENERIC, initial=old)
    ms = missions(12)
    reps = _stopped(net, ms, lambda n: True)  # at the first step: discovery, the backup
    for s, v in vs.items():
        assert compare_items(old, v.stored) == [] and v.received_counts == 0
        assert reps[s].result is UploadResult.CANCELLED and "kept its previous mission" in reps[s].message


def test_a_stop_after_the_last_item_keeps_the_new_mission_verified():
    old = storable(items(8), z=77.0)
    clock, net, vs = fleet(autopilot=AP, initial=old)
    ms = {1: missions(20)[1]}
    # every item is in, its final ACK on its way: the upload and its verification run to their end
    reps = _stopped(net, ms, lambda n: vs[1].items_received >= 20)
    assert reps[1].ok and reps[1].holds is Holds.NEW_VERIFIED, reps[1]
    assert _whole(vs[1].stored, old, ms[1].items) == "new"


@pytest.mark.parametrize("seed", range(6))
def test_on_a_lossy_link_every_vehicle_is_left_whole(seed):
    old = storable(items(8), z=77.0)
    clock, net, vs = fleet(loss=0.2, seed=seed, autopilot=AP, initial=old)
    ms = missions(20)
    reps = _stopped(net, ms, lambda n: vs[1 + seed % 3].items_received >= 3 + 3 * seed)
    for s, v in vs.items():
        assert _whole(v.stored, old, ms[s].items) in ("old", "new"), (s, reps[s])
        assert reps[s].holds in (Holds.PREVIOUS_RESTORED, Holds.PREVIOUS_KEPT, Holds.NEW_VERIFIED,
                                 Holds.NOT_REACHED), reps[s]  # (not reached: not yet heard through the loss)


def test_an_empty_mission_stopped_is_whole_too():
    old = storable(items(8), z=77.0)
    clock, net, vs = fleet(autopilot=AP, initial=old)
    reps = _stopped(net, {1: Mission(1, ())}, lambda n: vs[1].received_counts >= 1)
    assert len(vs[1].stored) in (0, len(old)), reps[1]

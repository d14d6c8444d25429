"""Stops that leave a known state, on mock vehicles: ``gcs replay --connect`` stopped mid-flight by
SIGINT / SIGTERM tells the vehicles what --on-stop says, each confirmed; an independent pymavlink
reader (a second ground station on the mock's port) sees them in the stated mode afterwards; the
partial tracks are written; a second Ctrl-C while stopping is held until the vehicles are told;
a lost link stops the flight the same way; the next replay joins vehicles left flying the plan's
mission; a stop mid-upload leaves each vehicle a whole mission."""
from __future__ import annotations

import dataclasses
import os
import shutil
import signal
import threading

import numpy as np
import pytest

from gcs.app.inputs import load_inputs, missions_to_fly
from gcs.app.mock import mock_homes, start_mock_fleet
from gcs.app.replay import replay
from gcs.app.stop import FlightStop, OnStop, StopGuard, Stopping
from gcs.link.session import open_session
from gcs.link.uploader import upload_missions
from gcs.dialect import MAV, mavutil

from tests.support.cli_helpers import error_line, run, small_plan_dir
from tests.support.upload_helpers import wait_for

SPEEDUP = 100


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    return small_plan_dir(tmp_path_factory.mktemp("stops"))


def _copy(src, dst):
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("logs", "*.png", "track_*"))
    return dst


def modes_seen(url, sysids):
    """{sysid: (mode, armed)} by a second ground station's own pymavlink reading of HEARTBEATs."""
    conn = mavutil.mavlink_connection(url, source_system=200, source_component=MAV.MAV_COMP_ID_MISSIONPLANNER)
    seen = {}
    try:
        def heard():
            conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            while (m := conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1)) is not None:
                if m.get_srcSystem() in sysids and m.type != MAV.MAV_TYPE_GCS:
                    seen[m.get_srcSystem()] = (mavutil.mode_string_v10(m),
                                               bool(m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED))
            return set(seen) >= set(sysids)
        assert wait_for(heard, 20.0), seen
    finally:
        conn.close()
    return seen


def _when_airborne(fleet, then):
    """A thread calling ``then()`` once mock vehicle 1 is 100 m up (the trigger, not the oracle)."""
    def watch():
        if wait_for(lambda: fleet.state(1)["rel_alt_m"] > 100.0, 120.0, step_s=0.1):
            then()
    t = threading.Thread(target=watch, daemon=True)
    t.start()
    return t


def _stopped_replay(planned, tmp_path, on_stop, trigger):
    """Replay the small plan on a mock fleet over one session whose hook calls ``trigger(fleet,
    msg)`` for every message in; returns (FlightStop report, fleet: still running, to be stopped)."""
    d = _copy(planned, tmp_path / "d")
    scenario, plan, folder = load_inputs(d)
    missions = missions_to_fly(scenario, plan, folder)
    fleet = start_mock_fleet(scenario, [1, 2, 3], speedup=SPEEDUP, homes=mock_homes(plan, scenario))
    guard = StopGuard().install()
    try:
        with open_session(fleet.urls[1], list(missions),
                          hooks=(lambda direction, msg, lk, now: trigger(fleet, direction, msg),)) as ses:
            assert all(r.ok for r in upload_missions(ses, missions).values())
            with pytest.raises(FlightStop) as e:
                replay(scenario, plan, missions, ses, d, speedup=SPEEDUP, pictures=False,
                       stopping=Stopping(on_stop, guard, home_command="gcs rtl --connect X"))
    except BaseException:
        fleet.stop()
        raise
    finally:
        guard.restore()
    return e.value.report, fleet, d


def _airborne(msg) -> bool:
    return msg.get_type() == "GLOBAL_POSITION_INT" and msg.relative_alt > 100_000


def test_sigterm_with_continue_leaves_them_flying_and_names_the_way_home(planned, tmp_path):
    fired = []

    def trigger(fleet, direction, msg):
        if direction == "in" and not fired and _airborne(msg):
            fired.append(1)
            os.kill(os.getpid(), signal.SIGTERM)

    r, fleet, d = _stopped_replay(planned, tmp_path, OnStop.CONTINUE, trigger)
    try:
        assert r.cause == "SIGTERM" and r.signum == signal.SIGTERM and r.home_command == "gcs rtl --connect X"
        assert all(o.ok for o in r.outcomes.values()) and all(st.mode == "AUTO" for st in r.states.values())
        assert modes_seen(fleet.urls[1], [1, 2, 3]) == {s: ("AUTO", True) for s in (1, 2, 3)}
    finally:
        fleet.stop()
    assert r.result is not None and all(len(t) > 10 for t in r.result.tracks.values())
    assert "separation" in {c.name for c in r.result.checks}


def test_a_second_ctrl_c_is_held_until_the_vehicles_are_told(planned, tmp_path):
    """The second SIGINT comes as the first stop command goes out (a hook of the session): the
    vehicles are still told and confirmed; then it is honoured and the tracks are skipped."""
    fired = []

    def trigger(fleet, direction, msg):
        if direction == "in" and not fired and _airborne(msg):
            fired.append("first")
            os.kill(os.getpid(), signal.SIGINT)
        elif direction == "out" and fired == ["first"] and msg.get_type() == "COMMAND_LONG" \
                and msg.command == MAV.MAV_CMD_DO_SET_MODE:
            fired.append("second")
            os.kill(os.getpid(), signal.SIGINT)

    r, fleet, d = _stopped_replay(planned, tmp_path, OnStop.RTL, trigger)
    try:
        assert fired == ["first", "second"]
        assert r.cause == "Ctrl-C (SIGINT)" and all(o.ok for o in r.outcomes.values()), r.outcomes
        assert r.result is None and "interrupted again" in r.tracks_skipped
        assert modes_seen(fleet.urls[1], [1, 2, 3]) == {s: ("RTL", True) for s in (1, 2, 3)}
    finally:
        fleet.stop()


def test_a_lost_link_stops_the_flight_and_tells_the_others(planned, tmp_path, monkeypatch):
    import gcs.app.stop as stop
    import gcs.flight.vehicle_run as vr

    monkeypatch.setattr(vr, "TELEMETRY_LOSS_S", 0.5)  # (10 s of wall time in use)
    monkeypatch.setattr(stop, "LISTEN_S", 0.5)  # for the lost one's HEARTBEAT (3 s in use)

    def trigger(fleet, direction, msg):
        if direction == "in" and _airborne(msg) and not fleet.faults(2)["to_gcs"].loss:
            fleet.set_faults(2, direction="to_gcs", loss=1.0)

    r, fleet, d = _stopped_replay(planned, tmp_path, OnStop.RTL, trigger)
    try:
        assert r.cause == "lost link to UAV 2" and r.kind == "lost link"
        assert r.outcomes[2].result == "not heard" and r.outcomes[1].ok and r.outcomes[3].ok
        assert modes_seen(fleet.urls[1], [1, 3]) == {1: ("RTL", True), 3: ("RTL", True)}
    finally:
        fleet.stop()
    assert r.result is not None and len(r.result.tracks[2]) > 5


def test_ctrl_c_mid_upload_leaves_each_vehicle_its_previous_mission(planned, tmp_path, capsys):
    """SIGINT while vehicle 2 is half way through its new mission (the links slowed to 20 ms
    each way so that there is a middle): the upload is wound up, vehicle 2 gets its previous
    mission back (the mock's own storage is the oracle), nothing is started, exit 130."""
    d = _copy(planned, tmp_path / "d")
    scenario, plan, folder = load_inputs(d)
    missions = missions_to_fly(scenario, plan, folder)
    fleet = start_mock_fleet(scenario, [1, 2, 3], speedup=SPEEDUP, homes=mock_homes(plan, scenario))
    try:
        for s in (1, 2, 3):  # an older mission on board: the first three items of the plan's
            fleet.set_mission(s, [dataclasses.asdict(it) for it in missions[s].items[:3]])
            fleet.set_faults(s, direction="both", latency_ms=20.0)
        before = {s: fleet.mission(s, as_reported=True) for s in (1, 2, 3)}

        def half_way():
            up = fleet.vehicle(2).mission.uploads.active
            return up is not None and up.count == len(missions[2]) and up.expected >= len(missions[2]) // 2
        t = threading.Thread(target=lambda: wait_for(half_way, 60.0, step_s=0.002) and os.kill(os.getpid(), signal.SIGINT),
                             daemon=True)
        t.start()
        got, out, err = run(capsys, "replay", d, "--connect", fleet.urls[1], "--speedup", SPEEDUP,
                            "--no-limit-check", "--no-tlog", "-q", "--no-pictures")
        t.join(5)
        after = {s: fleet.mission(s, as_reported=True) for s in (1, 2, 3)}
        states = {s: fleet.state(s) for s in (1, 2, 3)}
    finally:
        fleet.stop()
    assert got == 130, (out, err)
    assert "stopped by Ctrl-C (SIGINT) during the upload: no vehicle was started; each vehicle was left with a " \
           "whole mission:" in out, out
    assert "UAV 2 previous mission (restored, verified)" in error_line(err)
    assert after[2][1:] == before[2][1:]  # (item 0: the home, its own)
    for s in (1, 3):  # the others: their previous mission, or the new one whole
        assert after[s][1:] == before[s][1:] or len(after[s]) == len(missions[s]), (s, out)
    assert not any(st["armed"] for st in states.values()), states


def test_ctrl_c_holds_them_and_the_next_replay_joins_them(planned, tmp_path, capsys):
    """The issue's case.  ``gcs replay --connect`` stopped by SIGINT mid-flight with --on-stop
    loiter: each vehicle told and confirmed, its state printed, an independent pymavlink reader
    (a second ground station on the mock's port) sees them in LOITER, armed, the tracks so far
    written and checked.  Then the next ``gcs replay`` of the same plan downloads each one's
    mission, finds the plan's, and joins them: nothing uploaded, armed or started again (the
    mock's upload count; the log of what the ground station sent, read by pymavlink), AUTO again
    from the current item, followed to the goal, the checks judged from where each joined."""
    d = _copy(planned, tmp_path / "d")
    scenario, plan, _ = load_inputs(d)
    fleet = start_mock_fleet(scenario, [1, 2, 3], speedup=SPEEDUP, homes=mock_homes(plan, scenario))
    try:
        t = _when_airborne(fleet, lambda: os.kill(os.getpid(), signal.SIGINT))
        got, out, err = run(capsys, "replay", d, "--connect", fleet.urls[1], "--speedup", SPEEDUP,
                            "--no-limit-check", "--no-tlog", "--on-stop", "loiter", "-q", "--no-pictures",
                            "--out", tmp_path / "r1")
        t.join(5)
        assert got == 130, (out, err)
        assert "flight stopped: Ctrl-C (SIGINT); told each one to LOITER" in out
        assert "--on-stop loiter" in err and "Traceback" not in err
        for s in (1, 2, 3):
            line = next(ln for ln in out.splitlines() if ln.startswith(f"UAV {s} (plane): "))
            assert "mode LOITER confirmed by HEARTBEAT; mode LOITER, armed, item" in line and "m above home" in line, line
        assert modes_seen(fleet.urls[1], [1, 2, 3]) == {s: ("LOITER", True) for s in (1, 2, 3)}
        assert "the tracks so far, checked up to where they end:" in out and "arrival_spread: FAILED" in out
        for s in (1, 2, 3):
            assert len((tmp_path / "r1" / f"track_uav{s}.csv").read_text().splitlines()) > 10  # the tracks so far
        held = {s: fleet.state(s)["seq"] for s in (1, 2, 3)}
        uploads = {s: fleet.stats(s)["mission"]["uploads_started"] for s in (1, 2, 3)}
        # (the schedule and the turn back from the loiter circle are not what is tested here: a
        # starved mock on a loaded machine flies them unevenly)
        got, out, err = run(capsys, "replay", d, "--connect", fleet.urls[1], "--speedup", SPEEDUP,
                            "--no-limit-check", "--tlog", tmp_path / "r2.tlog", "-q", "--no-pictures",
                            "--out", tmp_path / "r2", "--spread-tolerance-s", 120, "--deviation-tolerance-m", 300)
        after = {s: fleet.stats(s)["mission"]["uploads_started"] for s in (1, 2, 3)}
    finally:
        fleet.stop()
    assert got == 0, (out, err)
    for s in (1, 2, 3):
        line = next(ln for ln in out.splitlines() if ln.startswith(f"UAV {s} (plane) is flying"))
        assert f"(item {held[s]}/" in line and "joined, not started again; put back in AUTO from there (it was in " \
               "LOITER)" in line, line
        assert after[s] == uploads[s], (s, uploads, after)  # the mock saw no upload begin
        track = np.loadtxt(tmp_path / "r2" / f"track_uav{s}.csv", delimiter=",", skiprows=1)
        assert track[0, 0] > 20.0  # it joined part-way: its track starts at the plan's time there
    assert "arrival_spread: ok" in out and "path_deviation: ok" in out, out
    # what the ground station sent, read back by pymavlink from its log: no upload, arming or start
    conn = mavutil.mavlink_connection(str(tmp_path / "r2.tlog"))
    sent = []
    while (m := conn.recv_match()) is not None:
        if m.get_srcSystem() == 255:
            sent.append(m.command if m.get_type() == "COMMAND_LONG" else m.get_type())
    conn.close()
    assert "MISSION_COUNT" not in sent and MAV.MAV_CMD_COMPONENT_ARM_DISARM not in sent
    assert MAV.MAV_CMD_MISSION_START not in sent and MAV.MAV_CMD_DO_SET_MODE in sent

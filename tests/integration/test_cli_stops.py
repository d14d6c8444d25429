"""Stops that leave a known state, on mock vehicles: ``gcs replay --connect`` stopped mid-flight by
SIGINT / SIGTERM tells the vehicles what --on-stop says, each confirmed; an independent pymavlink
reader (a second ground station on the mock's port) sees them in the stated mode afterwards; the
partial tracks are written; a second Ctrl-C while stopping is held until the vehicles are told;
a lost link stops the flight the same way."""
from __future__ import annotations

import os
import shutil
import signal
import threading

import pytest

from gcs.app.inputs import load_inputs, missions_to_fly
from gcs.app.mock import mock_homes, start_mock_fleet
from gcs.app.replay import replay
from gcs.app.stop import FlightStop, OnStop, StopGuard, Stopping
from gcs.link.session import open_session
from gcs.link.uploader import upload_missions
from gcs.dialect import MAV, mavutil

from tests.support.cli_helpers import run, small_plan_dir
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


def test_a_replay_stopped_by_ctrl_c_returns_them_home_as_told(planned, tmp_path, capsys):
    d = _copy(planned, tmp_path / "d")
    scenario, plan, _ = load_inputs(d)
    fleet = start_mock_fleet(scenario, [1, 2, 3], speedup=SPEEDUP, homes=mock_homes(plan, scenario))
    try:
        t = _when_airborne(fleet, lambda: os.kill(os.getpid(), signal.SIGINT))
        got, out, err = run(capsys, "replay", d, "--connect", fleet.urls[1], "--speedup", SPEEDUP,
                            "--no-limit-check", "--tlog", tmp_path / "r.tlog", "--on-stop", "rtl", "-q", "--no-pictures")
        t.join(5)
        assert got == 130, (out, err)
        assert "flight stopped: Ctrl-C (SIGINT); told each one to return to launch (RTL)" in out
        assert "--on-stop rtl" in err and "Traceback" not in err
        for s in (1, 2, 3):
            line = next(ln for ln in out.splitlines() if ln.startswith(f"UAV {s} (plane): "))
            assert "mode RTL confirmed by HEARTBEAT; mode RTL, armed, item" in line and "m above home" in line, line
        assert modes_seen(fleet.urls[1], [1, 2, 3]) == {s: ("RTL", True) for s in (1, 2, 3)}
    finally:
        fleet.stop()
    assert "the tracks so far, checked up to where they end:" in out and "arrival_spread: FAILED" in out
    for s in (1, 2, 3):
        assert len((d / f"track_uav{s}.csv").read_text().splitlines()) > 10  # the tracks so far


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

    r, fleet, d = _stopped_replay(planned, tmp_path, OnStop.LOITER, trigger)
    try:
        assert fired == ["first", "second"]
        assert r.cause == "Ctrl-C (SIGINT)" and all(o.ok for o in r.outcomes.values()), r.outcomes
        assert r.result is None and "interrupted again" in r.tracks_skipped
        assert {s: m for s, (m, _) in modes_seen(fleet.urls[1], [1, 2, 3]).items()} == \
            {1: "LOITER", 2: "LOITER", 3: "LOITER"}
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

"""ArduPilot's own autotest mission files (issue 22): read, uploaded and verified, on mock vehicles.

Every file of ``../shared/ardupilot/autotest-missions/`` (32 ArduCopter, 58 ArduPlane; where the
folder is absent, the six of ``tests/data/autotest_missions/``, source in its README) is read by
gcs's reader (ArduPilot's dialect, gaps renumbered), uploaded by the uploader to a mock vehicle of
its build (sitl_mock's MissionServer on the fake clock, all files of a build at once, one vehicle
each), verified by download, and what the mock then reports is compared with the file read by
pymavlink's mavwp in ArduPilot's stored form (bench/autotest_missions.py's oracle; the same
files on real SITL: bench/autotest_missions.py and tests/sitl/test_sitl_autotest_missions.py).
"""
from __future__ import annotations

from pathlib import Path

import pytest

from bench.autotest_missions import CORPUS, corpus_files, file_items, stored_diffs
from gcs.dialect import ARDUPILOT, MAV
from gcs.link.job import VehicleJob
from gcs.link.settings import UploadSettings
from gcs.link.uploader import run_jobs
from gcs.mission.waypoints import read_waypoints
from sitl_mock.mission import MISSION
from tests.support.fake_link import FakeClock, FakeNet, MissionVehicle, session

SUBSET = Path(__file__).resolve().parents[1] / "data" / "autotest_missions"


def _files(build: str) -> list[Path]:
    return corpus_files(build) if CORPUS.is_dir() else corpus_files(build, SUBSET)


@pytest.mark.parametrize("build", ["copter", "plane"])
def test_every_autotest_file_uploads_verified_to_a_mock_of_its_build(build):
    files = _files(build)
    assert files, f"no {build} files in {CORPUS} or {SUBSET}"
    missions = {s: read_waypoints(f, sysid=s) for s, f in enumerate(files, start=1)}
    clock = FakeClock()
    net = FakeNet(clock)
    vehicles = {s: MissionVehicle(s, net, vehicle=build) for s in missions}
    for v in vehicles.values():
        net.add(v)
    settings = UploadSettings()
    jobs = {s: VehicleJob(s, settings, mission=m) for s, m in missions.items()}
    run_jobs(session(net), jobs, settings, max_seconds=600)
    bad = {files[s - 1].name: j.report.message for s, j in jobs.items()
           if not (j.report.ok and j.report.verified)}
    assert bad == {}
    held = {files[s - 1].name: stored_diffs(file_items(files[s - 1]), v.server.reported(MISSION), build)
            for s, v in vehicles.items()}
    assert {k: d for k, d in held.items() if d} == {}


def test_ardupilots_dialect_and_a_gap_are_read_and_the_gap_is_said():
    aux = read_waypoints(SUBSET / "copter" / "ArduCopter_Tests__AuxFunctionsInMission__aux_functions.txt")
    assert not hasattr(MAV, "MAV_CMD_DO_AUX_FUNCTION")  # ArduPilot's own, not a common command
    assert ARDUPILOT.MAV_CMD_DO_AUX_FUNCTION in {it.command for it in aux.items}
    glider = read_waypoints(SUBSET / "plane" / "ArduPlane_Tests__GliderPullup__glider-pullup-mission.txt")
    assert ARDUPILOT.MAV_CMD_NAV_ALTITUDE_WAIT in {it.command for it in glider.items}
    vane = read_waypoints(SUBSET / "copter" / "ArduCopter_Tests__Weathervane__weathervane_mission.txt")
    assert [it.seq for it in vane.items] == list(range(len(vane)))
    assert len(vane.notes) == 1 and "seq 4 read as 3" in vane.notes[0] and "MAVProxy" in vane.notes[0]

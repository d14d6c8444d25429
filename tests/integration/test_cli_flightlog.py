"""Flight logs end to end on mock vehicles: a replay's .tlog holds every message the replay sent
(a second hook of the same session, the oracle, saw the same frames) and opens in pymavlink's
mavlogdump.py; ``gcs tracks`` of it writes the replay's track CSVs byte for byte, ``gcs replay
--check-only`` passes the same checks; a ``gcs replay`` killed with SIGKILL mid-flight leaves a
log whose every record parses, up to the moment of the kill."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from gcs.app.inputs import load_inputs, missions_to_fly
from gcs.app.replay import upload_and_replay
from gcs.link.tlog import TlogWriter, read_tlog

from tests.support.cli_helpers import REPO, run, run_json, small_plan_dir
from tests.support.upload_helpers import wait_for

SPEEDUP = 100


class Frames:
    """A session hook keeping every frame sent (the oracle of the log's outgoing messages)."""

    def __init__(self):
        self.out = []

    def __call__(self, direction, msg, link, now):
        if direction == "out":
            self.out.append(bytes(msg.get_msgbuf()))


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """A small plan replayed on mock vehicles with its flight log (and the oracle hook)."""
    d = small_plan_dir(tmp_path_factory.mktemp("flightlog"))
    scenario, plan, folder = load_inputs(d)
    missions = missions_to_fly(scenario, plan, folder)
    frames = Frames()
    log = d / "logs" / "replay.tlog"
    with TlogWriter(log) as writer:
        outcome = upload_and_replay(scenario, plan, missions, d, mock=True, speedup=SPEEDUP,
                                    hooks=(writer, frames), pictures=False)
    assert outcome.ok, outcome.result.checks if outcome.result else outcome.uploads
    return d, log, frames, outcome


def test_the_log_holds_every_message_sent_and_mavlogdump_reads_it(flown):
    d, log, frames, _ = flown
    records = list(read_tlog(log))
    assert [bytes(r.msg.get_msgbuf()) for r in records if r.out] == frames.out
    kinds = {r.msg.get_type() for r in records}
    assert {"MISSION_ITEM_INT", "COMMAND_LONG", "GLOBAL_POSITION_INT", "COMMAND_ACK", "HEARTBEAT"} <= kinds
    dump = shutil.which("mavlogdump.py", path=os.path.dirname(sys.executable))
    if dump is None:
        pytest.skip("pymavlink's mavlogdump.py is not installed beside this Python")
    got = subprocess.run([sys.executable, dump, "--types", "COMMAND_LONG,MISSION_ITEM_INT", "--source-system", "255",
                          str(log)],
                         capture_output=True, text=True, timeout=120)
    assert got.returncode == 0, got.stderr
    sent = sum(1 for r in records if r.out and r.msg.get_type() in ("COMMAND_LONG", "MISSION_ITEM_INT"))
    assert len([ln for ln in got.stdout.splitlines() if ": COMMAND_LONG {" in ln or ": MISSION_ITEM_INT {" in ln]) \
        == sent > 0


def test_tracks_of_the_log_are_the_replays_and_check_only_passes(flown, tmp_path, capsys):
    d, log, _, outcome = flown
    code, out, err = run(capsys, "tracks", log, "--out", tmp_path / "t", "--no-pictures")
    assert code == 0, err
    for s in outcome.result.tracks:
        assert (tmp_path / "t" / f"track_uav{s}.csv").read_bytes() == (d / f"track_uav{s}.csv").read_bytes()
    code, doc, err = run_json(capsys, "replay", "--check-only", log, "--out", tmp_path / "c", "--no-pictures")
    assert code == 0, (err, doc)
    assert [(c["name"], c["ok"], c["value"]) for c in doc["replay"]["checks"]] == \
        [(c.name, c.ok, c.value) for c in outcome.result.checks]
    code, out, err = run(capsys, "tracks", tmp_path / "none.tlog")
    assert code == 2 and "none.tlog" in err and "Traceback" not in err


def test_sigkill_mid_flight_keeps_the_log_up_to_the_kill(flown, tmp_path):
    d = tmp_path / "k"
    shutil.copytree(flown[0], d, ignore=shutil.ignore_patterns("logs", "*.png", "track_*"))
    log = tmp_path / "k.tlog"
    env = {**os.environ, "GCS_PROGRESS": "never"}
    proc = subprocess.Popen([sys.executable, "-m", "gcs", "replay", str(d), "--mock", "--speedup", str(SPEEDUP),
                             "--tlog", str(log), "-q", "--no-pictures"], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        def airborne():
            if not log.exists():
                return False
            return any(r.msg.get_type() == "GLOBAL_POSITION_INT" and r.msg.relative_alt > 10_000
                       for r in read_tlog(log))
        assert wait_for(airborne, 120, step_s=0.2), "the replay never got airborne"
    finally:
        proc.send_signal(signal.SIGKILL)
        killed = time.time()
        proc.wait(timeout=30)
    records = list(read_tlog(log))
    tail = log.read_bytes()
    # every record parsed: the frames' lengths add up to the file (each record is one write)
    assert sum(8 + len(r.msg.get_msgbuf()) for r in records) == len(tail)
    print(f"\nSIGKILL mid-flight: {len(records)} records kept, the last {killed - records[-1].t_s:.3f} s "
          "before the kill")

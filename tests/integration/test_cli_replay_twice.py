"""Two ``gcs replay --connect`` in a row on one running ``sitl-mock`` (the console script's process).

After a replay every vehicle is still armed in the air at its goal.  As measured on ArduPilot
SITL 4.7 (docs/replay.md): ArduCopter in RTL flies home, lands and disarms, so the second replay
sends the copters home first and then flies as the first did; ArduPlane does not land by itself,
so the second replay refuses with one line saying what to do, before anything is uploaded (its
mission is the plan's, but finished: nothing to join).
"""
from __future__ import annotations

import os
import re
import select
import subprocess
import sys
import time

import numpy as np
import pytest

from gcs.app.inputs import load_inputs
from gcs.app.sitl import plan_homes

from tests.support.cli_helpers import SMALL_TOML, error_line, run, run_json, small_plan_dir

SPEEDUP = 100  # with the mock's 25 Hz wall telemetry cap: a sample per 4 s of its time


def copter_plan_dir(folder):
    """The CLI tests' small scenario with copters (a default ArduCopter's limits: 8 m/s, climb
    2.5 m/s, sink 1.5 m/s) and a hand-made plan like ``small_plan_dir``'s, exported."""
    import tomllib

    from planner import PlanResult, VehiclePlan, scenario_from_dict

    from gcs.app.export import export
    from gcs.app.planning import save_plan

    folder.mkdir(parents=True, exist_ok=True)
    text = (SMALL_TOML.replace("cruise_speed_m_s = 20.0", 'type = "copter"\ncruise_speed_m_s = 8.0')
            .replace("min_speed_m_s = 14.0", "min_speed_m_s = 3.0").replace("max_speed_m_s = 28.0", "max_speed_m_s = 10.0")
            .replace("max_bank_deg = 30.0", "max_bank_deg = 30.0\nmax_climb_m_s = 2.5\nmax_descent_m_s = 1.5"))
    sc_path = folder / "small_copter.toml"
    sc_path.write_text(text)
    scenario = scenario_from_dict(tomllib.loads(text), source=str(sc_path))
    paths = [np.array([[0.5, y, 0.0], [0.5, y, 0.105], [1.75, y, 0.275], [3.0, y, 0.45], [4.25, y, 0.45], [5.5, y, 0.45]])
             for y in (v.start_km[1] for v in scenario.vehicles)]
    lengths = [float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) for p in paths]
    T = max(lengths) * 1000 / 8.0
    vps = tuple(VehiclePlan(v.sysid, p, L, float(np.linalg.norm(np.subtract(v.goal_km, v.start_km))), L * 1000 / T, T)
                for v, p, L in zip(scenario.vehicles, paths, lengths))
    plan = PlanResult(scenario=scenario.name, algorithm="hand", success=True, message="hand-made", vehicles=vps,
                      best_sysid=1, min_separation_km=2.0, min_separation_margin_km=1.0, arrival_spread_s=0.0,
                      history={}, nit=0, seconds=0.0)
    save_plan(plan, folder / "plan.json", scenario)
    export(plan, scenario, folder, ("waypoints",))
    return folder


class MockProcess:
    """``python -m sitl_mock`` booted at the plan's homes on an ephemeral port; ``url`` to connect."""

    def __init__(self, folder, vehicle: str):
        scenario, plan, _ = load_inputs(str(folder))
        homes = [f"--home={s}={h[0]:.7f},{h[1]:.7f},{h[2]:.2f},{h[3]:.0f}" for s, h in plan_homes(plan, scenario).items()]
        self.proc = subprocess.Popen([sys.executable, "-m", "sitl_mock", "--sysids", "1,2,3", "--port", "0",
                                      "--vehicle", vehicle, "--speedup", str(SPEEDUP), *homes],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env=dict(os.environ, PYTHONUNBUFFERED="1"))
        self.url = None
        end = time.monotonic() + 60.0  # bounded: the first line says where it listens
        while self.url is None and time.monotonic() < end and self.proc.poll() is None:
            ready, _, _ = select.select([self.proc.stdout], [], [], 1.0)
            if ready:
                m = re.search(r"udp 127\.0\.0\.1:(\d+)", self.proc.stdout.readline())
                if m:
                    self.url = f"udpout:127.0.0.1:{m.group(1)}"
        assert self.url, f"sitl-mock did not say where it listens: {self.proc.stderr.read() if self.proc.poll() is not None else ''}"

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=30)


@pytest.fixture
def mock_of():
    made = []

    def start(folder, vehicle):
        made.append(MockProcess(folder, vehicle))
        return made[-1]

    yield start
    for m in made:
        m.stop()


def _checks_ok(doc):
    return {c["name"]: c["ok"] for c in doc["replay"]["checks"]}


def test_two_copter_replays_on_one_running_mock(tmp_path, mock_of, capsys):
    d = copter_plan_dir(tmp_path / "copters")
    mock = mock_of(d, "copter")
    code, doc, err = run_json(capsys, "replay", d, "--connect", mock.url, "--speedup", SPEEDUP, "--out", tmp_path / "r1")
    assert code == 0, err
    assert doc["landed"] == [] and all(_checks_ok(doc).values())
    code, out, err = run(capsys, "replay", d, "--connect", mock.url, "--speedup", SPEEDUP, "--out", tmp_path / "r2")
    assert code == 0, err
    notes = [ln for ln in out.splitlines() if "still armed in the air" in ln]
    assert [int(re.match(r"vehicle (\d+) ", n).group(1)) for n in notes] == [1, 2, 3]
    assert all("sent RTL; it landed at home and disarmed after" in n for n in notes)
    first = np.loadtxt(tmp_path / "r1" / "track_uav1.csv", delimiter=",", skiprows=1)
    second = np.loadtxt(tmp_path / "r2" / "track_uav1.csv", delimiter=",", skiprows=1)
    # the second flight starts where the first did, at the home, not at the goal
    assert np.hypot(*(second[0, 1:3] - first[0, 1:3])) < 0.01


def test_second_plane_replay_says_what_to_do(tmp_path, mock_of, capsys):
    d = small_plan_dir(tmp_path / "planes")
    mock = mock_of(d, "plane")
    code, out, err = run(capsys, "replay", d, "--connect", mock.url, "--speedup", SPEEDUP, "--out", tmp_path / "r1")
    assert code == 0, err
    code, out, err = run(capsys, "replay", d, "--connect", mock.url, "--speedup", SPEEDUP, "--out", tmp_path / "r2")
    assert code == 3
    line = error_line(err)
    assert re.match(r"gcs replay: error: vehicle 1 \(plane\) is still armed in the air \(mode \w+, \d+ m above home\) "
                    r"and it has finished this plan's mission \(item \d+/\d+, past its goal\); a replay joins a vehicle "
                    r"flying its plan's mission, starts the others on the ground at home, and a plane does not land "
                    r"by itself: restart its SITL or sitl-mock \(or land it\), then run the replay again$", line), line
    assert not (tmp_path / "r2").exists() or not list((tmp_path / "r2").glob("track_*.csv"))

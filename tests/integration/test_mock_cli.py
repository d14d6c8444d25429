"""The sitl-mock command: prints where it listens, serves vehicles, stops on Ctrl-C."""
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from sitl_mock.__main__ import main as sitl_main
from sitl_mock._mav import mavlink2 as m
from sitl_mock.testing import GroundSide, waypoints


def start(*args):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "sitl_mock", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def read_ports(proc, n_lines, timeout=10.0):
    ports = []
    deadline = time.monotonic() + timeout
    lines = []
    while len(ports) < n_lines and time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        mt = re.search(r"udpout:127\.0\.0\.1:(\d+)", line)
        if mt:
            ports.append(int(mt.group(1)))
    assert len(ports) == n_lines, lines
    return ports, lines


def stop(proc):
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    return proc.returncode, out, err


def test_cli_router_with_signing_and_faults_runs_until_ctrl_c():
    key = "11" * 32
    proc = start("--sysids", "2,5", "--port", "0", "--personality", "px4", "--loss", "0.1",
                 "--signing-key", key, "--capacity", "50")
    try:
        (port,), lines = read_ports(proc, 1)
        assert "2 (px4), 5 (px4)" in lines[0]
        with GroundSide(port, signing_key=key) as gs:
            assert gs.wait_heartbeat(5, timeout=5)
            ack, _, _ = gs.upload(5, waypoints(60), timeout=5)
            assert ack.type == m.MAV_MISSION_NO_SPACE
            ack, _, _ = gs.upload(5, waypoints(4), timeout=10, resend_s=0.1)
            assert ack.type == m.MAV_MISSION_ACCEPTED
    finally:
        code, out, err = stop(proc)
    assert code == 0, err
    assert "stopped" in out


def test_cli_port_per_vehicle_with_wind_and_faults_in_flight():
    proc = start("--sysids", "1,2,3", "--port", "0", "--port-per-vehicle", "--wind", "7,250,1.5",
                 "--wind", "2=12,70", "--slow", "2=14,180,60", "--stall", "1=45")
    try:
        ports, lines = read_ports(proc, 3)
        assert len(set(ports)) == 3
        with GroundSide(ports[2]) as gs:
            hb = gs.wait_heartbeat(3, timeout=5)
            assert hb is not None and hb.autopilot == m.MAV_AUTOPILOT_ARDUPILOTMEGA
        lines = []
        while not lines or not lines[-1].startswith("running"):
            lines.append(proc.stdout.readline().strip())
            assert lines[-1], lines  # the command ended early
    finally:
        code, _, err = stop(proc)
    assert code == 0, err
    assert lines == ["wind of vehicle 1: 7 m/s from 250 deg, turbulence 1.5 m/s",
                     "wind of vehicle 2: 12 m/s from 70 deg",
                     "wind of vehicle 3: 7 m/s from 250 deg, turbulence 1.5 m/s",
                     "fault of vehicle 2: slowed to 14 m/s for 180 s, 60 s after arming",
                     "fault of vehicle 1: held where it is for 45 s, 0 s after arming",
                     "running; Ctrl-C to stop"]


@pytest.mark.parametrize("args,needle", [
    (["--wind", "7"], "argument --wind: wants [SYSID=]SPEED,FROM_DEG"),
    (["--wind=-3,20"], "wind speed (m/s) must be >= 0, got -3"),
    (["--stall", "4=10"], "--stall for sysid 4, not one of --sysids 1,2,3"),
    (["--port", "0", "--slow", "2=5,100"], "--slow for vehicle 2: a plane cannot fly slower than its minimum airspeed"),
])
def test_bad_wind_and_faults_exit_2_with_one_line(args, needle, capsys):
    """In-process (a process start costs seconds on a loaded machine): the same main()."""
    try:
        code = sitl_main(args)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and needle in err and err.count("\n") == 1, err


@pytest.mark.parametrize("args,needle", [
    (["--sysids", "1,x"], "--sysids"),
    (["--loss", "1.5"], "probability"),
    (["--personality", "inav"], "invalid choice"),
    (["--signing-key", "abcd", "--port", "0"], "32 bytes"),
])
def test_cli_bad_arguments_exit_2_with_a_message(args, needle):
    proc = subprocess.run([sys.executable, "-m", "sitl_mock", *args], capture_output=True,
                          text=True, timeout=20)
    assert proc.returncode == 2
    assert needle in proc.stderr

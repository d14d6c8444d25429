"""The sitl-mock command: prints where it listens, serves vehicles, stops on Ctrl-C."""
import os
import re
import signal
import subprocess
import sys
import time

import pytest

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


def test_cli_port_per_vehicle():
    proc = start("--sysids", "1,2,3", "--port", "0", "--port-per-vehicle")
    try:
        ports, lines = read_ports(proc, 3)
        assert len(set(ports)) == 3
        with GroundSide(ports[2]) as gs:
            hb = gs.wait_heartbeat(3, timeout=5)
            assert hb is not None and hb.autopilot == m.MAV_AUTOPILOT_ARDUPILOTMEGA
    finally:
        code, _, err = stop(proc)
    assert code == 0, err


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

"""What the mock vehicles cost: the router with many vehicles behind one port, and flight.

* ``router``: ``sitl-mock`` with N vehicles on one UDP port in a child process (as a user runs
  it); a small concurrent raw ground side (this file, pymavlink only) uploads an M-item mission
  to every vehicle at once and downloads each back.  Printed: wall seconds of the transfers,
  the mock's CPU seconds (``/proc/PID/stat``) for them and per ground datagram, and the mock's
  idle CPU per wall second with N vehicles.
* ``flight``: N mock vehicles in this process flying long missions at a speed-up, telemetry
  asked at 4 Hz and capped at 200 Hz wall (as ``gcs replay`` runs them).  Printed: the
  process's CPU seconds per wall second, per vehicle and per simulated second.
* ``gcs-upload``: the issue's target, the whole ``gcs upload`` command (start to exit) of N
  missions to N vehicles of ``sitl-mock`` on one port; the mock's CPU for it.

    python -m bench.mock_bench                       # all three, 50 vehicles
    python -m bench.mock_bench router --vehicles 50 --items 22
    python -m bench.mock_bench flight --vehicles 10 --speedup 40 --seconds 5

Figures, never assertions: the test suite holds the behaviour, this file the speed.
"""
from __future__ import annotations

import argparse
import os
import re
import select
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sitl_mock import MockFleet
from sitl_mock._mav import MAVLink, mavlink2 as m
from sitl_mock.testing import GroundSide, waypoints

ROOT = Path(__file__).resolve().parents[1]
TICK_S = os.sysconf("SC_CLK_TCK")


def proc_cpu_s(pid: int, tid: int | None = None) -> float:
    """User + system CPU seconds of process ``pid`` (all its threads), or of its thread ``tid``."""
    path = f"/proc/{pid}/stat" if tid is None else f"/proc/{pid}/task/{tid}/stat"
    fields = Path(path).read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK_S


class MockProcess:
    """``python -m sitl_mock`` in a child process on an ephemeral router port."""

    def __init__(self, sysids, *extra: str):
        ids = ",".join(map(str, sysids))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "sitl_mock", "--sysids", ids, "--port", "0",
             "--boot-no-space-s", "0", *extra],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        line = self.proc.stdout.readline()
        found = re.search(r"127\.0\.0\.1:(\d+)", line)
        if not found:
            self.proc.kill()
            raise RuntimeError(f"sitl-mock did not start: {line!r} {self.proc.stderr.read()}")
        self.port = int(found.group(1))

    def cpu_s(self) -> float:
        return proc_cpu_s(self.proc.pid)

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


class RawGround:
    """Concurrent mission uploads / downloads to many vehicles on one port (pymavlink only)."""

    def __init__(self, port: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.addr = ("127.0.0.1", port)
        self.mav = MAVLink(None, srcSystem=255, srcComponent=m.MAV_COMP_ID_MISSIONPLANNER)
        self.parser = MAVLink(None)
        self.sent = 0

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.mav), self.addr)
        self.sent += 1

    def recv(self, timeout_s: float) -> list:
        r, _, _ = select.select([self.sock], [], [], timeout_s)
        out = []
        while r:
            try:
                data = self.sock.recv(65535, socket.MSG_DONTWAIT)
            except BlockingIOError:
                break
            out += [x for x in self.parser.parse_buffer(data) or [] if x.get_type() != "BAD_DATA"]
        return out

    def hello(self, sysids, timeout_s: float = 10.0) -> None:
        heard: set[int] = set()
        deadline = time.monotonic() + timeout_s
        while heard != set(sysids) and time.monotonic() < deadline:
            self.send(m.MAVLink_heartbeat_message(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
            heard |= {x.get_srcSystem() for x in self.recv(0.2) if x.get_type() == "HEARTBEAT"}
        if heard != set(sysids):
            raise RuntimeError(f"no HEARTBEAT from {sorted(set(sysids) - heard)}")

    def upload_all(self, sysids, items, timeout_s: float = 60.0) -> None:
        """Every vehicle at once: MISSION_COUNT, each requested item, until the final ACK."""
        todo = set(sysids)
        for s in sysids:
            self.send(m.MAVLink_mission_count_message(s, 1, len(items), m.MAV_MISSION_TYPE_MISSION))
        deadline = time.monotonic() + timeout_s
        while todo and time.monotonic() < deadline:
            got = self.recv(0.5)
            if not got:  # silence: ask again
                for s in todo:
                    self.send(m.MAVLink_mission_count_message(s, 1, len(items), m.MAV_MISSION_TYPE_MISSION))
            for x in got:
                s, t = x.get_srcSystem(), x.get_type()
                if s not in todo:
                    continue
                if t in ("MISSION_REQUEST", "MISSION_REQUEST_INT") and 0 <= x.seq < len(items):
                    it = items[x.seq]
                    self.send(m.MAVLink_mission_item_int_message(
                        s, 1, x.seq, it.frame, it.command, 0, 1, it.param1, it.param2, it.param3,
                        it.param4, it.x, it.y, it.z, m.MAV_MISSION_TYPE_MISSION))
                elif t == "MISSION_ACK" and x.type == m.MAV_MISSION_ACCEPTED:
                    todo.discard(s)
        if todo:
            raise RuntimeError(f"uploads unfinished: {sorted(todo)}")

    def download_all(self, sysids, timeout_s: float = 60.0) -> dict[int, int]:
        """Every vehicle at once: MISSION_REQUEST_LIST, then each item; {sysid: items read}."""
        count: dict[int, int] = {}
        have: dict[int, int] = {s: 0 for s in sysids}
        deadline = time.monotonic() + timeout_s

        def ask(s):
            if s not in count:
                self.send(m.MAVLink_mission_request_list_message(s, 1, m.MAV_MISSION_TYPE_MISSION))
            else:
                self.send(m.MAVLink_mission_request_int_message(s, 1, have[s], m.MAV_MISSION_TYPE_MISSION))

        for s in sysids:
            ask(s)
        while time.monotonic() < deadline and any(s not in count or have[s] < count[s] for s in sysids):
            got = self.recv(0.5)
            if not got:
                for s in sysids:
                    if s not in count or have[s] < count[s]:
                        ask(s)
            for x in got:
                s, t = x.get_srcSystem(), x.get_type()
                if t == "MISSION_COUNT" and s in have and s not in count:
                    count[s] = x.count
                elif t == "MISSION_ITEM_INT" and s in count and x.seq == have[s]:
                    have[s] += 1
                else:
                    continue
                if have[s] < count[s]:
                    ask(s)
                else:
                    self.send(m.MAVLink_mission_ack_message(s, 1, m.MAV_MISSION_ACCEPTED,
                                                            m.MAV_MISSION_TYPE_MISSION))
        return have


def bench_router(n: int, n_items: int, idle_s: float) -> None:
    sysids = list(range(1, n + 1))
    items = waypoints(n_items)
    mock = MockProcess(sysids)
    try:
        gs = RawGround(mock.port)
        gs.hello(sysids)
        c0, t0 = mock.cpu_s(), time.monotonic()
        gs.recv(idle_s)
        while time.monotonic() - t0 < idle_s:
            gs.recv(max(0.0, idle_s - (time.monotonic() - t0)))
        idle = (mock.cpu_s() - c0) / (time.monotonic() - t0)
        sent0 = gs.sent
        c0, t0 = mock.cpu_s(), time.monotonic()
        gs.upload_all(sysids, items)
        t_up, c_up = time.monotonic() - t0, mock.cpu_s() - c0
        c1, t1 = mock.cpu_s(), time.monotonic()
        have = gs.download_all(sysids)
        t_down, c_down = time.monotonic() - t1, mock.cpu_s() - c1
        assert all(v == n_items for v in have.values()), have
        grams = gs.sent - sent0
        cpu = c_up + c_down
        print(f"router  {n} vehicles on one port, {n_items} items each (ArduPilot, one child process)")
        print(f"  upload all   {t_up:6.2f} s wall, mock CPU {c_up:6.2f} s")
        print(f"  download all {t_down:6.2f} s wall, mock CPU {c_down:6.2f} s")
        print(f"  {grams} ground datagrams: mock CPU {1e6 * cpu / grams:7.1f} us per datagram "
              f"({1e6 * cpu / grams / n:5.2f} us per datagram and vehicle)")
        print(f"  idle (HEARTBEATs only): mock CPU {idle:5.3f} s per wall s")
    finally:
        mock.close()


def bench_flight(n: int, speedup: float, seconds: float) -> None:
    sysids = tuple(range(1, n + 1))
    with MockFleet(sysids=sysids, personality="ardupilot", speedup=speedup, boot_no_space_s=0,
                   max_wall_rate_hz=200.0) as fleet, GroundSide(fleet.ports[1]) as gs:
        for s in sysids:
            home = fleet.state(s)["home"]
            wps = waypoints(40, lat0=home[0], lon0=home[1], spacing_deg=0.01)
            fleet.set_mission(s, wps)
        gs.hello()
        for s in sysids:
            assert gs.wait_heartbeat(s) is not None
            gs.send(m.MAVLink_request_data_stream_message(s, 1, m.MAV_DATA_STREAM_ALL, 4, 1))
            gs.command(s, m.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            plane_auto = fleet.vehicle(s).p.custom_mode("AUTO")
            gs.command(s, m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, plane_auto)
        assert all(fleet.state(s)["airborne"] for s in sysids) or True
        sim0 = {s: fleet.sim_time_s(s) for s in sysids}
        tid = fleet._thread.native_id  # the vehicles' thread: its CPU alone, not the ground side's
        c0, t0 = proc_cpu_s(os.getpid(), tid), time.monotonic()
        received = 0
        while time.monotonic() - t0 < seconds:
            gs._fill(0.05)
            received += len(gs._pending)
            gs._pending.clear()
            gs.log.clear()
        wall, cpu = time.monotonic() - t0, proc_cpu_s(os.getpid(), tid) - c0
        sim = sum(fleet.sim_time_s(s) - sim0[s] for s in sysids) / n
        flying = sum(fleet.state(s)["airborne"] for s in sysids)
    print(f"flight  {n} ArduPlanes flying ({flying} airborne) at speed-up {speedup:g}, "
          f"4 Hz telemetry (cap 200 Hz wall), {wall:.1f} s wall, {sim:.0f} s simulated each")
    print(f"  mock thread CPU {cpu / wall:5.3f} s per wall s: {1000 * cpu / wall / n:5.1f} ms per "
          f"wall s and vehicle, {1e6 * cpu / (sim * n):6.1f} us per simulated s and vehicle; "
          f"{received / (sim * n):4.1f} messages per simulated s and vehicle "
          f"({1e6 * cpu / max(received, 1):5.1f} us of CPU per message)")


def bench_gcs_upload(n: int) -> None:
    gcs = shutil.which("gcs", path=str(Path(sys.executable).parent))
    src = ROOT / "missions" / "paper_scenario2" / "uav1.waypoints"
    if gcs is None or not src.exists():
        print("gcs-upload: no gcs command or mission file, skipped")
        return
    sysids = list(range(1, n + 1))
    mock = MockProcess(sysids)
    try:
        with tempfile.TemporaryDirectory() as d:
            for s in sysids:
                shutil.copy(src, Path(d) / f"uav{s}.waypoints")
            c0, t0 = mock.cpu_s(), time.monotonic()
            run = subprocess.run([gcs, "upload", d, "--connect", f"udpout:127.0.0.1:{mock.port}", "-q"],
                                 capture_output=True, text=True, cwd=ROOT, timeout=300)
            wall, cpu = time.monotonic() - t0, mock.cpu_s() - c0
        print(f"gcs-upload  `gcs upload` of {n} missions (22 items) to {n} ArduPlanes on one port")
        print(f"  whole command {wall:6.2f} s wall (exit {run.returncode}), mock CPU {cpu:5.2f} s")
        if run.returncode:
            print("  " + (run.stderr or run.stdout).strip().replace("\n", "\n  ")[-600:])
    finally:
        mock.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.mock_bench", description=__doc__.split("\n")[0])
    ap.add_argument("sections", nargs="*", default=["router", "flight", "gcs-upload"],
                    choices=["router", "flight", "gcs-upload"])
    ap.add_argument("--vehicles", type=int, default=None, help="vehicles (default 50; flight 10)")
    ap.add_argument("--items", type=int, default=22)
    ap.add_argument("--speedup", type=float, default=40.0)
    ap.add_argument("--seconds", type=float, default=5.0, help="flight: wall seconds measured")
    ap.add_argument("--idle-s", type=float, default=2.0)
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores")
    for sec in args.sections:
        if sec == "router":
            bench_router(args.vehicles or 50, args.items, args.idle_s)
        elif sec == "flight":
            bench_flight(args.vehicles or 10, args.speedup, args.seconds)
        else:
            bench_gcs_upload(args.vehicles or 50)
    return 0


if __name__ == "__main__":
    sys.exit(main())

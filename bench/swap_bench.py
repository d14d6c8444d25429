"""Swap benchmark: wall seconds of ``swap_missions`` on vehicles flying in AUTO, loss-free.

For each fleet size (mock ArduPlanes flying their first mission, speed-up 20): ``--trials``
swaps in a row between two missions of ``--items`` items (resume at item 2), every vehicle
at once.  A swap's time is ``SwapReport.seconds``: from the call to the new current item
confirmed by MISSION_CURRENT (upload, verification by download, MISSION_SET_CURRENT).
Printed: median, 90th percentile and worst per vehicle, the whole call's median, failures.
``--sitl copter|plane`` does the same on ArduPilot SITL (``gcs.app.sitl``; speed-up 10).  The
issue's target: <= 0.5 s on mock vehicles loss-free.

    python -m bench.swap_bench                     # mock, 3 / 5 / 10 vehicles
    python -m bench.swap_bench --sitl copter --sizes 3 --trials 5
"""
from __future__ import annotations

import argparse
import contextlib
import random
import socket
import statistics
import subprocess
import sys
import time

import numpy as np
import pymap3d
from pymavlink import mavutil

from gcs.link.swap import swap_missions
from gcs.mission.items import Mission, MissionItem

M = mavutil.mavlink
HOME = (-35.3632621, 149.1652374, 584.0)
R = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def mission(sysid: int, items: int, east_m: float) -> Mission:
    """Home, take-off, ``items - 3`` waypoints north along ``east_m``, LOITER_UNLIM over home."""
    def at(n, e):
        lat, lon, _ = pymap3d.enu2geodetic(e, n, 0.0, *HOME)
        return round(float(lat) * 1e7), round(float(lon) * 1e7)
    out = [MissionItem(0, M.MAV_FRAME_GLOBAL_INT, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                       *at(0, 0), HOME[2]),
           MissionItem(1, R, M.MAV_CMD_NAV_TAKEOFF, 0, 1, 15.0, 0, 0, 0, *at(0, 0), 40.0)]
    for i in range(items - 3):
        out.append(MissionItem(len(out), R, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                               *at(3000.0 + 500.0 * i, east_m + 50.0 * sysid), 40.0))
    out.append(MissionItem(len(out), R, M.MAV_CMD_NAV_LOITER_UNLIM, 0, 1, 0, 0, 0, 0,
                           *at(0, 0), 40.0))
    return Mission(sysid, tuple(out))


def fly(url: str, sysid: int, first: Mission, kind: str) -> None:
    """Upload ``first``, arm and fly it in AUTO (raw pymavlink), until item 2 is current."""
    c = mavutil.mavlink_connection(url, source_system=250, source_component=190)
    try:
        c.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        end = time.monotonic() + 120.0
        while time.monotonic() < end:  # retried: ArduPilot refuses until it has booted
            c.mav.mission_count_send(sysid, 1, len(first), 0)
            ack = None
            while True:
                msg = c.recv_match(type=["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"],
                                   blocking=True, timeout=2.0)
                if msg is None or msg.get_type() == "MISSION_ACK":
                    ack = msg
                    break
                c.mav.send(first.items[msg.seq].to_message(c.mav, sysid))
            if ack is not None and ack.type == M.MAV_MISSION_ACCEPTED:
                break
        c.mav.command_long_send(sysid, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                M.MAVLINK_MSG_ID_MISSION_CURRENT, 2e5, 0, 0, 0, 0, 0)
        modes = [(4, 3)] if kind == "copter" else [(10, None)]
        guided, auto = modes[0]
        c.mav.command_long_send(sysid, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, guided, 0, 0, 0, 0, 0)
        while time.monotonic() < end:
            c.mav.command_long_send(sysid, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            ack = c.recv_match(type="COMMAND_ACK", blocking=True, timeout=2.0,
                               condition="COMMAND_ACK.command == 400")
            if ack is not None and ack.result == 0:
                break
        if auto is not None:
            c.mav.command_long_send(sysid, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, auto, 0, 0, 0, 0, 0)
            c.mav.command_long_send(sysid, 1, M.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
        while time.monotonic() < end:
            cur = c.recv_match(type="MISSION_CURRENT", blocking=True, timeout=2.0)
            if cur is not None and cur.seq >= 2:
                return
        raise SystemExit(f"{url}: vehicle {sysid} never flew to item 2")
    finally:
        c.close()


@contextlib.contextmanager
def vehicles(n: int, sitl: str | None, separate: bool = False):
    """({sysid: URL to set up}, {sysid: URL to swap on}) of ``n`` vehicles: mock ArduPlanes
    (in this process, or ``separate``: the sitl-mock command), or SITL of kind ``sitl``."""
    sysids = tuple(range(1, n + 1))
    if sitl:
        from gcs.app.sitl import SitlFleet
        with SitlFleet(sitl, list(sysids), speedup=10.0) as f:
            yield {s: f.by_sysid(s).url for s in sysids}, {s: f.by_sysid(s).serial_url(1)
                                                          for s in sysids}
        return
    if separate:  # the mock in a process of its own: no GIL shared with the ground side
        base = _free_base(n)
        proc = subprocess.Popen([sys.executable, "-m", "sitl_mock", "--port-per-vehicle",
                                 "--port", str(base), "--sysids", ",".join(map(str, sysids)),
                                 "--speedup", "20", "--boot-no-space-s", "0"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            urls = {s: f"udpout:127.0.0.1:{base + s}" for s in sysids}
            yield urls, urls
        finally:
            proc.terminate()
            proc.wait(10)
        return
    from sitl_mock import MockFleet
    with MockFleet(sysids=sysids, personality="ardupilot", vehicle="plane", speedup=20.0,
                   port_per_vehicle=True, boot_no_space_s=0, homes={s: HOME for s in sysids},
                   max_wall_rate_hz=200.0) as f:
        yield dict(f.urls), dict(f.urls)


def _free_base(n: int) -> int:
    """A UDP base port with base + 1 .. base + n free on 127.0.0.1."""
    for base in range(random.randrange(20000, 50000, 100), 60000, 100):
        socks = []
        try:
            for s in range(1, n + 1):
                k = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(k)
                k.bind(("127.0.0.1", base + s))
            return base
        except OSError:
            continue
        finally:
            for k in socks:
                k.close()
    raise SystemExit("no free UDP ports")


def run(n: int, items: int, trials: int, sitl: str | None, separate: bool) -> None:
    with vehicles(n, sitl, separate) as (setup_urls, urls):
        a = {s: mission(s, items, 0.0) for s in urls}
        b = {s: mission(s, items, 800.0) for s in urls}
        for s in urls:
            fly(setup_urls[s], s, a[s], sitl or "plane")
        per, calls, cpu, failed = [], [], [], 0
        for t in range(trials):
            new, old = (b, a) if t % 2 == 0 else (a, b)
            t0, c0 = time.monotonic(), time.process_time()
            reps = swap_missions(urls, {s: (new[s], 2) for s in urls}, old=old)
            calls.append(time.monotonic() - t0)
            cpu.append(time.process_time() - c0)
            for r in reps.values():
                if r.ok:
                    per.append(r.seconds)
                else:
                    failed += 1
                    print(f"  vehicle {r.sysid}: {r.message}")
    x = np.array(per)
    where = f"SITL {sitl}" if sitl else "mock (process)" if separate else "mock (thread)"
    print(f"{where:14s} {n:3d} vehicles x {items:3d} items, {trials} swaps: per vehicle median "
          f"{np.median(x):.3f} s, p90 {np.percentile(x, 90):.3f} s, worst {x.max():.3f} s; "
          f"whole call median {statistics.median(calls):.3f} s (CPU of this process "
          f"{statistics.median(cpu):.3f} s); failed {failed}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[3, 5, 10])
    ap.add_argument("--items", type=int, default=20, help="items per mission (>= 4)")
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--sitl", choices=["copter", "plane"], default=None)
    ap.add_argument("--in-process", action="store_true",
                    help="run the mock fleet in this process (threads share the GIL)")
    args = ap.parse_args()
    if args.items < 4 or args.trials < 1 or min(args.sizes) < 1:
        ap.error("--items must be >= 4, --trials and --sizes >= 1")
    for n in args.sizes:
        run(n, args.items, args.trials, args.sitl, not args.in_process and not args.sitl)


if __name__ == "__main__":
    main()

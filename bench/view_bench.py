"""How often the live page follows a fleet of 50 vehicles (issue 24: 2 Hz or more with 50), and
what each update costs the server and the browser.

A synthetic flight of ``--vehicles`` vehicles (each on its own circle over paper scenario 2's
terrain, telemetry at ``--telemetry-hz`` per vehicle of wall time, as a sped-up mock sends it)
goes through the same path as a replay's: flight logs -> :class:`gcs.app.live.ReplayFeed` (the
progress callback, with the separation watch over every pair) -> :class:`gcs.view.state.FleetState`
-> the live page served by :mod:`gcs.view.server` on 127.0.0.1.  A real headless Chromium
(Debian's chromium + chromium-driver) opens the page; the feed starts once the page is shown and
runs ``--warmup`` s first (long enough by default for the trails to reach the page's bound), then
``--seconds`` s are measured.  A script in the page notes the browser's clock each time the
vehicles' positions change.  Printed: the page's update rate (Hz), the intervals between updates
(median, 95th percentile, longest), how far the page's fleet time trails the feed's, the CPU
seconds per wall second of the page's server thread (its ticks and Bokeh's sending), of the feed
(telemetry, separation watch) and of the browser's processes, the server's CPU per tick, the
bytes sent to the page per update, the trail segments on the page, the page's own time in
script, layout and style (Chromium's Performance metrics), and the machine's load average::

    .venv/bin/python bench/view_bench.py                 # 50 vehicles, 20 s
    .venv/bin/python bench/view_bench.py --vehicles 10 --seconds 10
"""
from __future__ import annotations

import argparse
import math
import os
import pathlib
import statistics
import sys
import threading
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planner import PlanResult, VehiclePlan, load_scenario  # noqa: E402

from gcs.app.live import ReplayFeed  # noqa: E402
from gcs.app.view import start_live_view  # noqa: E402
from gcs.flight.vehicle_run import FlightLog  # noqa: E402
from gcs.mission.geodesy import local_to_latlon_e7  # noqa: E402
from gcs.view import server as view_server  # noqa: E402
from tests.support.browser import Browser, missing  # noqa: E402

SPEED_M_S = 20.0
WATCH_JS = """
const src = Bokeh.documents[0].get_model_by_name('vehicles').data_source;
window.__updates = [];
let last = null;
setInterval(() => {
  const x = src.data.x;
  let key = 0;
  for (let i = 0; i < x.length; i++) key += x[i];
  if (key !== last && x.length) { last = key; window.__updates.push(performance.now()); }
}, 5);
"""
TRAILS_JS = ("let r = 0, n = 0; for (const name of ['trails', 'trails new']) {"  # (a segment a row before 24's end)
             "const m = Bokeh.documents[0].get_model_by_name(name); if (!m) continue; const d = m.data_source.data;"
             "if (!d.xs) { r += d.x0.length; n += d.x0.length; continue; }"
             "r += d.xs.length; for (const x of d.xs) n += x.length; } return [r, n];")
PERF = ("ScriptDuration", "LayoutDuration", "RecalcStyleDuration", "TaskDuration")
TICK = os.sysconf("SC_CLK_TCK")


def circles(n: int, scenario) -> list[tuple[float, float, float]]:
    """(centre x km, centre y km, radius km) of each vehicle's circle, spread over the airspace."""
    rng = np.random.default_rng(24)
    (x0, x1), (y0, y1) = scenario.airspace.x_km, scenario.airspace.y_km
    return [(float(rng.uniform(x0 + 2, x1 - 2)), float(rng.uniform(y0 + 2, y1 - 2)), float(rng.uniform(0.5, 2.0)))
            for _ in range(n)]


def fleet_plan(scenario, rings) -> PlanResult:
    vps = []
    for i, (cx, cy, r) in enumerate(rings):
        p = np.array([[cx + r, cy, 0.8], [cx - r, cy, 0.8]])
        vps.append(VehiclePlan(i + 1, p, 2 * r, 2 * r, SPEED_M_S, 1000.0))
    return PlanResult(scenario.name, "synthetic", True, "", tuple(vps), 1, 1.0, 0.0, 0.0, {}, 1, 0.0)


def feed_fleet(feed: ReplayFeed, scenario, rings, hz: float, speedup: float, stop: threading.Event,
               clock: list) -> None:
    """Each vehicle's GLOBAL_POSITION_INT as a flight log, ``hz`` per vehicle of wall time (the
    positions of a round converted to lat/lon at once: the telemetry's making is the vehicles'
    work, not the ground station's, so it costs this process little)."""
    logs = {}
    for i in range(len(rings)):
        lg = FlightLog(i + 1, goal_seq=99)
        lg.start_s, lg.mode, lg.armed, lg.current_seq = 0.0, "AUTO", True, 2
        logs[i + 1] = lg
    cx, cy, r = (np.array(c) for c in zip(*rings))
    phase = np.arange(1, len(rings) + 1)
    clock[1] = threading.get_native_id()
    t0 = time.monotonic()
    while not stop.is_set():
        t = (time.monotonic() - t0) * speedup
        clock[0] = t
        a = SPEED_M_S / 1000.0 * t / r + phase
        lat, lon = local_to_latlon_e7(cx + r * np.cos(a), cy + r * np.sin(a), scenario.origin)
        hdg = np.degrees(np.arctan2(-np.sin(a), np.cos(a))) % 360.0
        for i, s in enumerate(range(1, len(rings) + 1)):
            lg = logs[s]
            lg.samples.append((t, int(lat[i]), int(lon[i]), scenario.origin.alt_m + 800.0, 800.0))
            lg.heading_deg = float(hdg[i])
            feed(s, lg)
        time.sleep(1.0 / hz)


def _cpu_s(stat_path: str) -> float:
    """utime + stime (s) of a process or thread from its /proc stat file (0 if it is gone)."""
    try:
        with open(stat_path) as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / TICK


def _descendants(pid: int) -> list[int]:
    kids: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except OSError:
                continue
            kids.setdefault(ppid, []).append(int(d))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += kids.get(p, [])
    return out


class Meter:
    """CPU seconds so far of the server thread, the feed thread, the browser's processes; the
    server's ticks (count, CPU s) and the bytes Bokeh wrote to the page."""

    def __init__(self):
        """Counts every page's ticks and bytes from now on (before the page is opened)."""
        self.browser_pid = self.feed_tid = self.server_tid = 0
        self.ticks, self.tick_cpu, self.sent = [0], [0.0], [0]
        tick = view_server.LiveSession.tick

        def timed_tick(session):
            c = time.thread_time()
            tick(session)
            self.ticks[0] += 1
            self.tick_cpu[0] += time.thread_time() - c
        view_server.LiveSession.tick = timed_tick
        from bokeh.server.views.ws import WSHandler
        write = WSHandler.write_message

        def counted(handler, message, binary=False, locked=True):
            self.sent[0] += len(message)
            return write(handler, message, binary, locked)
        WSHandler.write_message = counted

    def watch(self, browser_pid: int, feed_tid: int) -> "Meter":
        self.browser_pid, self.feed_tid = browser_pid, feed_tid
        self.server_tid = next(t.native_id for t in threading.enumerate() if t.name == "gcs-view")
        return self

    def read(self) -> dict:
        me = os.getpid()
        return {"server": _cpu_s(f"/proc/{me}/task/{self.server_tid}/stat"),
                "feed": _cpu_s(f"/proc/{me}/task/{self.feed_tid}/stat"),
                "browser": sum(_cpu_s(f"/proc/{p}/stat") for p in _descendants(self.browser_pid)),
                "ticks": self.ticks[0], "tick_cpu": self.tick_cpu[0], "sent": self.sent[0]}


def _perf(b) -> dict:
    got = b.driver.execute_cdp_cmd("Performance.getMetrics", {})["metrics"]
    return {m["name"]: m["value"] for m in got if m["name"] in PERF}


def measure(args, scenario, rings) -> dict:
    """Serve the page, open it, feed the fleet, measure (see the module docstring)."""
    plan = fleet_plan(scenario, rings)
    meter = Meter()
    view = start_live_view(scenario, plan)
    feed = ReplayFeed(view.state, scenario, plan)
    stop, clock = threading.Event(), [0.0, 0]
    th = threading.Thread(target=feed_fleet, args=(feed, scenario, rings, args.telemetry_hz, args.speedup, stop,
                                                   clock), daemon=True)
    try:
        with Browser(width=1440, height=900) as b:
            b.open(view.url)
            b.wait_for_page()
            view.wait_until_shown(120)
            th.start()
            b.wait_for(f"Bokeh.documents[0].get_model_by_name('vehicles').data_source.data.x.length == "
                       f"{args.vehicles}", 120)
            meter.watch(b.driver.service.process.pid, clock[1])
            time.sleep(args.warmup)
            b.driver.execute_cdp_cmd("Performance.enable", {})
            load0, p0, m0, w0 = os.getloadavg()[0], _perf(b), meter.read(), time.monotonic()
            b.driver.execute_script(WATCH_JS)
            time.sleep(args.seconds)
            ups = b.driver.execute_script("return window.__updates;")
            m1, w1, p1 = meter.read(), time.monotonic(), _perf(b)
            page_t = b.driver.execute_script("return Bokeh.documents[0].get_model_by_name('time').value;")
            trails = b.driver.execute_script(TRAILS_JS)
            if args.screenshot:
                b.screenshot(args.screenshot)
            errors = b.errors()
    finally:
        stop.set()
        view.stop()
    return dict(ups=ups, wall=w1 - w0, cpu={k: m1[k] - m0[k] for k in m1}, perf={k: p1[k] - p0[k] for k in p1},
                lag=clock[0] - page_t, trails=trails, errors=errors, load=(load0, os.getloadavg()[0]))


def report(args, r: dict) -> float:
    ups, cpu, wall = r["ups"], r["cpu"], r["wall"]
    gaps = np.diff(ups) / 1000.0
    span = (ups[-1] - ups[0]) / 1000.0 if len(ups) > 1 else math.nan
    rate = (len(ups) - 1) / span if span > 0 else 0.0
    n = max(len(ups) - 1, 1)
    print(f"{args.vehicles} vehicles, telemetry {args.telemetry_hz:g} Hz each (wall), speed-up {args.speedup:g}x, "
          f"warm-up {args.warmup:g} s, measured {args.seconds:g} s in headless Chromium; "
          f"load average (1 min) {r['load'][0]:.1f} -> {r['load'][1]:.1f}")
    print(f"page updates: {len(ups)} in {span:.1f} s = {rate:.2f} Hz (the server sends at most 4 Hz)")
    if len(gaps):
        print(f"interval between updates: median {statistics.median(gaps):.3f} s, 95th percentile "
              f"{np.percentile(gaps, 95):.3f} s, longest {gaps.max():.3f} s")
    print(f"the page's fleet time trails the feed by {r['lag']:.1f} s of vehicle time "
          f"({r['lag'] / args.speedup:.2f} s wall); trails on the page: {r['trails'][1]} points in {r['trails'][0]} rows")
    ticks = max(cpu["ticks"], 1)
    print(f"CPU s per wall s: server thread {cpu['server'] / wall:.3f}, feed {cpu['feed'] / wall:.3f}, "
          f"browser {cpu['browser'] / wall:.3f}")
    print(f"server: {cpu['ticks']} ticks, {1000 * cpu['tick_cpu'] / ticks:.1f} ms CPU in a tick, "
          f"{1000 * cpu['server'] / ticks:.1f} ms of the server thread per tick (with Bokeh's sending); "
          f"{cpu['sent'] / n / 1000:.1f} kB sent per page update")
    pf = r["perf"]
    print(f"the page per update: {1000 * pf.get('TaskDuration', 0) / n:.0f} ms of tasks (script "
          f"{1000 * pf.get('ScriptDuration', 0) / n:.0f}, layout {1000 * pf.get('LayoutDuration', 0) / n:.0f}, "
          f"style {1000 * pf.get('RecalcStyleDuration', 0) / n:.0f}); browser CPU per update "
          f"{1000 * cpu['browser'] / n:.0f} ms")
    print(f"console errors: {len(r['errors'])}")
    return rate


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=20.0, help="wall seconds measured (default 20)")
    ap.add_argument("--warmup", type=float, default=30.0, help="wall seconds fed before measuring (default 30)")
    ap.add_argument("--telemetry-hz", type=float, default=20.0, help="positions per vehicle per wall s (default 20)")
    ap.add_argument("--speedup", type=float, default=20.0, help="vehicle s per wall s (default 20)")
    ap.add_argument("--screenshot", metavar="PNG", help="save the page as it was at the end")
    args = ap.parse_args(argv)
    if missing():
        print(f"view_bench: no browser: {missing()}")
        return 2
    scenario = load_scenario(ROOT / "missions" / "paper_scenario2.toml")
    rate = report(args, measure(args, scenario, circles(args.vehicles, scenario)))
    return 0 if rate >= 2.0 else 1


if __name__ == "__main__":
    sys.exit(main())

"""How often the live page follows a fleet of 50 vehicles (issue 24: 2 Hz or more with 50).

A synthetic flight of ``--vehicles`` vehicles (each on its own circle over paper scenario 2's
terrain, telemetry at ``--telemetry-hz`` per vehicle of wall time, as a sped-up mock sends it)
goes through the same path as a replay's: flight logs -> :class:`gcs.app.live.ReplayFeed` (the
progress callback, with the separation watch over every pair) -> :class:`gcs.view.state.FleetState`
-> the live page served by :mod:`gcs.view.server` on 127.0.0.1.  A real headless Chromium
(Debian's chromium + chromium-driver) opens the page; a script in the page notes the browser's
clock each time the vehicles' positions change.  Printed: the page's update rate (Hz) and the
intervals between updates (median, 95th percentile, longest), and how far the page's fleet time
trails the feed's (s of vehicle time) at the end::

    .venv/bin/python bench/view_bench.py                 # 50 vehicles, 20 s
    .venv/bin/python bench/view_bench.py --vehicles 10 --seconds 10
"""
from __future__ import annotations

import argparse
import math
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
from tests.support.browser import Browser, missing  # noqa: E402

SPEED_M_S = 20.0
WATCH_JS = """
const src = Bokeh.documents[0].get_model_by_name('vehicles').data_source;
window.__updates = [];
let last = null;
setInterval(() => {
  const x = src.data.x;
  const key = x.length ? x[0] + ',' + x[x.length - 1] : '';
  if (key !== last && x.length) { last = key; window.__updates.push(performance.now()); }
}, 5);
"""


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
    """Each vehicle's GLOBAL_POSITION_INT as a flight log, ``hz`` per vehicle of wall time."""
    logs = {}
    for i in range(len(rings)):
        lg = FlightLog(i + 1, goal_seq=99)
        lg.start_s, lg.mode, lg.armed, lg.current_seq = 0.0, "AUTO", True, 2
        logs[i + 1] = lg
    t0 = time.monotonic()
    while not stop.is_set():
        t = (time.monotonic() - t0) * speedup
        clock[0] = t
        for s, (cx, cy, r) in enumerate(rings, start=1):
            a = SPEED_M_S / 1000.0 * t / r + s
            x, y = cx + r * math.cos(a), cy + r * math.sin(a)
            lat, lon = local_to_latlon_e7(np.array([x]), np.array([y]), scenario.origin)
            lg = logs[s]
            lg.samples.append((t, int(lat[0]), int(lon[0]), scenario.origin.alt_m + 800.0, 800.0))
            lg.heading_deg = math.degrees(math.atan2(-math.sin(a), math.cos(a))) % 360.0
            feed(s, lg)
        time.sleep(1.0 / hz)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=20.0, help="wall seconds measured (default 20)")
    ap.add_argument("--telemetry-hz", type=float, default=20.0, help="positions per vehicle per wall s (default 20)")
    ap.add_argument("--speedup", type=float, default=20.0, help="vehicle s per wall s (default 20)")
    ap.add_argument("--screenshot", metavar="PNG", help="save the page as it was at the end")
    args = ap.parse_args(argv)
    if missing():
        print(f"view_bench: no browser: {missing()}")
        return 2
    scenario = load_scenario(ROOT / "missions" / "paper_scenario2.toml")
    rings = circles(args.vehicles, scenario)
    plan = fleet_plan(scenario, rings)
    view = start_live_view(scenario, plan)
    feed = ReplayFeed(view.state, scenario, plan)
    stop, clock = threading.Event(), [0.0]
    th = threading.Thread(target=feed_fleet, args=(feed, scenario, rings, args.telemetry_hz, args.speedup, stop,
                                                   clock), daemon=True)
    try:
        with Browser(width=1440, height=900) as b:
            th.start()
            b.open(view.url)
            b.wait_for_page()
            b.wait_for(f"Bokeh.documents[0].get_model_by_name('vehicles').data_source.data.x.length == "
                       f"{args.vehicles}", 120)
            b.driver.execute_script(WATCH_JS)
            time.sleep(args.seconds)
            ups = b.driver.execute_script("return window.__updates;")
            page_t = b.driver.execute_script("return Bokeh.documents[0].get_model_by_name('time').value;")
            lag = clock[0] - page_t
            if args.screenshot:
                b.screenshot(args.screenshot)
            errors = b.errors()
    finally:
        stop.set()
        view.stop()
    gaps = np.diff(ups) / 1000.0
    span = (ups[-1] - ups[0]) / 1000.0 if len(ups) > 1 else math.nan
    rate = (len(ups) - 1) / span if span > 0 else 0.0
    print(f"{args.vehicles} vehicles, telemetry {args.telemetry_hz:g} Hz each (wall), speed-up {args.speedup:g}x, "
          f"measured {args.seconds:g} s in headless Chromium")
    print(f"page updates: {len(ups)} in {span:.1f} s = {rate:.2f} Hz (the server sends at most 4 Hz)")
    if len(gaps):
        print(f"interval between updates: median {statistics.median(gaps):.3f} s, 95th percentile "
              f"{np.percentile(gaps, 95):.3f} s, longest {gaps.max():.3f} s")
    print(f"the page's fleet time trails the feed by {lag:.1f} s of vehicle time ({lag / args.speedup:.2f} s wall)")
    print(f"console errors: {len(errors)}")
    return 0 if rate >= 2.0 else 1


if __name__ == "__main__":
    sys.exit(main())

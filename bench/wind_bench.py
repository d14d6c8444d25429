"""How a plane and a copter fly in wind, on real ArduPilot SITL and on the mock: figures.

Each backend boots one vehicle at CMAC facing the first leg (SITL: SIM_WIND_SPD / SIM_WIND_DIR /
SIM_WIND_TURB in its defaults file; the mock: the same :class:`sitl_mock.wind.Wind`), flies a box
of legs into, across and with the wind (tests/support/wind_flight.py) and prints, per leg, the
time to fly it, the ground speed (mean, s.d.), track, crab angle (heading - track), largest
cross-track error, VFR_HUD airspeed (median, s.d.) and groundspeed, and the WIND messages (their
rate in simulated time, the last third's direction and speed).

    python -m bench.wind_bench                                  # both vehicles, both backends
    python -m bench.wind_bench --vehicle plane --wind 0,250,0   # calm
    python -m bench.wind_bench --backend mock --vehicle copter --alt 20 --side 200

SITL is looked for as the tests do ($ARDUPILOT_SITL_DIR or ../shared/ardupilot).  Figures,
never assertions: tests/sitl/test_contract_wind.py holds the behaviour.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from sitl_mock.wind import Wind
from tests.support.contract_client import CMAC, ContractClient, MockBackend
from tests.support.wind_flight import box, fly, legs, table

#: The box per vehicle: (height m, leg length m, lead from home m).
SHAPES = {"plane": (100.0, 1200.0, 600.0), "copter": (100.0, 300.0, 100.0)}


def sitl_url(kind: str, wind, heading: float, speedup: float):
    """A started one-vehicle SITL fleet and its URL."""
    from gcs.app.sitl import SitlFleet  # deferred: the gcs application layer, only when SITL is flown

    params = dict(zip(("SIM_WIND_SPD", "SIM_WIND_DIR", "SIM_WIND_TURB"), wind))
    fleet = SitlFleet(kind, [1], homes=[CMAC + (heading,)], speedup=speedup, params=params).start()
    return fleet, fleet.urls[0]


def mock_url(kind: str, wind, heading: float, speedup: float):
    """A started one-vehicle mock fleet and its URL."""
    b = MockBackend(kind, sysids=(1,), heading_deg=heading, speedup=speedup, wind=Wind(*wind),
                    boot_no_space_s=0.0, max_wall_rate_hz=400.0)
    return b, b.urls[0]


def run(backend: str, kind: str, wind, alt: float, side: float, lead: float, speedup: float) -> list:
    b = box(kind, alt, side, lead)
    heading = 250.0
    fleet, url = (sitl_url if backend == "sitl" else mock_url)(kind, wind, heading, speedup)
    try:
        with ContractClient(url, 1) as c:
            c.wait_heartbeat()
            rec = fly(c, b, kind)
    finally:
        fleet.stop()
    print(f"\n{backend} {kind}, wind {wind[0]:g} m/s from {wind[1]:g} deg, turbulence {wind[2]:g} "
          f"m/s; legs of {side:g} m at {alt:g} m, speed-up {speedup:g}")
    rows = legs(rec, b)
    print(table(rows))
    w = rec.wind
    if len(w) > 3:
        span = rec.pos[-1, 0] - rec.pos[0, 0]
        late = w[w[:, 0] >= w[0, 0] + 2.0 * (w[-1, 0] - w[0, 0]) / 3.0]
        print(f"WIND: {len(w) / span:.2f} per simulated s (asked 1); last third: direction "
              f"{np.median(late[:, 1]):.1f} deg [{late[:, 1].min():.1f}, {late[:, 1].max():.1f}], "
              f"speed {np.median(late[:, 2]):.2f} m/s [{late[:, 2].min():.2f}, {late[:, 2].max():.2f}], "
              f"speed_z {np.abs(late[:, 3]).max():.2f}")
    else:
        print("WIND: none received")
    print(f"reached {rec.reached}", flush=True)
    return rows


def compare(kind: str, sitl: list, mock: list) -> None:
    """The mock's leg times and ground speeds against SITL's."""
    print(f"\n{kind}: mock against SITL, per leg (bearing: time mock / SITL s, difference; ground speed)")
    for s, m in zip(sitl, mock):
        print(f"  {s.bearing_deg:5.0f}: {m.time_s:6.1f} / {s.time_s:6.1f} s  {100 * (m.time_s / s.time_s - 1):+5.1f} %;"
              f"  {m.gs_m_s:5.2f} / {s.gs_m_s:5.2f} m/s")
    tm, ts = sum(r.time_s for r in mock), sum(r.time_s for r in sitl)
    print(f"  all legs: {tm:6.1f} / {ts:6.1f} s  {100 * (tm / ts - 1):+5.1f} %", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.wind_bench", description=__doc__.split("\n")[0])
    ap.add_argument("--backend", choices=("sitl", "mock", "both"), default="both")
    ap.add_argument("--vehicle", choices=("plane", "copter", "both"), default="both")
    ap.add_argument("--wind", default="7,250,1.5", help="SPEED,FROM_DEG,TURB (default 7,250,1.5)")
    ap.add_argument("--alt", type=float, default=None, help="height of the legs (m above home)")
    ap.add_argument("--side", type=float, default=None, help="length of each leg (m)")
    ap.add_argument("--speedup", type=float, default=10.0)
    args = ap.parse_args(argv)
    wind = tuple(float(x) for x in args.wind.split(","))
    if len(wind) != 3:
        ap.error("--wind wants SPEED,FROM_DEG,TURB")
    for kind in (("plane", "copter") if args.vehicle == "both" else (args.vehicle,)):
        alt, side, lead = SHAPES[kind]
        got = {backend: run(backend, kind, wind, args.alt or alt, args.side or side, lead, args.speedup)
               for backend in (("sitl", "mock") if args.backend == "both" else (args.backend,))}
        if len(got) == 2:
            compare(kind, got["sitl"], got["mock"])
    return 0


if __name__ == "__main__":
    sys.exit(main())

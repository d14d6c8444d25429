"""Contract: flight in wind, sitl_mock against real ArduPilot SITL, the same assertions on both.

A fresh vehicle of each backend boots at CMAC facing 250 deg in 7 m/s of wind from 250 deg with
1.5 m/s turbulence (SITL: SIM_WIND_SPD / SIM_WIND_DIR / SIM_WIND_TURB from its defaults file; the
mock: the same Wind) and flies a box of three legs, into, across and with the wind
(tests/support/wind_flight.py), SITL at speed-up 20, the mock at 30 (judged in simulated time;
at 100 a starved mock thread under load sent too few positions).  The expectations are physics
with ArduPilot SITL's own figures (bench/results/wind_bench.txt), not the mock's code: a plane flies its
airspeed (AIRSPEED_CRUISE 22 m/s indicated, 1.03-1.09 times that true) and its ground velocity
is air velocity plus wind, crabbing to hold its track; a copter holds its ground speed and track
up to its lean limit (10.3 m/s through the air at ANGLE_MAX 30 deg), in SITL's wind profile
(sqrt(h / 60 m) below 60 m).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tests.support.contract_client import ContractClient, fresh  # noqa: F401
from tests.support.wind_flight import box, fly, legs, wrap_deg

WIND = (7.0, 250.0, 1.5)
SPEEDUP = {"sitl": 20.0, "mock": 30.0}
MOCK = {"boot_no_space_s": 0.0, "max_wall_rate_hz": 400.0}
AIRSPEED = 22.0  # AIRSPEED_CRUISE, m/s indicated
TAS_PER_EAS = (1.03, 1.09)  # SITL: 23.46 / 22 = 1.066 at 684 m AMSL
COPTER_TOP = 10.3  # m/s through the air at ANGLE_MAX 30 deg (measured level, calm)
WPNAV_SPEED = 10.0


def flown(fresh, source: str, kind: str, alt: float, side: float, lead: float):
    b = fresh(f"{source}-{kind}", speedup=SPEEDUP[source], wind=WIND, heading_deg=WIND[1], **MOCK)
    shape = box(kind, alt, side, lead)
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        rec = fly(c, shape, kind)
    into, across, with_ = legs(rec, shape)
    last = shape.first_leg_seq + 2
    assert last in rec.reached, f"the box's last corner never reached: {rec.reached}"
    return rec, (into, across, with_)


def assert_on_track(leg_rows, cross_track_m: float) -> None:
    for leg in leg_rows:
        assert abs(wrap_deg(leg.track_deg - leg.bearing_deg)) <= 2.0, leg
        assert leg.cross_track_m <= cross_track_m, leg


@pytest.mark.parametrize("source", ["mock", "sitl"])
def test_plane_flies_its_airspeed_and_drifts_in_wind(fresh, source):
    rec, (into, across, with_) = flown(fresh, source, "plane", alt=80.0, side=800.0, lead=400.0)
    assert_on_track((into, across, with_), 12.0)  # L1 holds the lines (SITL: 5-7 m after a turn)
    for leg in (into, across, with_):  # it flies its airspeed, whatever the wind
        assert leg.airspeed_m_s == pytest.approx(AIRSPEED, abs=0.7), leg
        assert 0.2 <= leg.airspeed_sd_m_s <= 1.0, leg  # turbulence shows (SITL: 0.45-0.52)
    wind = (with_.gs_m_s - into.gs_m_s) / 2.0  # ground speed = air velocity + wind
    tas = (with_.gs_m_s + into.gs_m_s) / 2.0
    assert wind == pytest.approx(WIND[0], abs=0.6)
    assert AIRSPEED * TAS_PER_EAS[0] <= tas <= AIRSPEED * TAS_PER_EAS[1]
    assert across.gs_m_s == pytest.approx(math.sqrt(tas ** 2 - wind ** 2), abs=0.6)
    # nose into the wind (from its left on the 340 deg leg): heading - track = -asin(W / TAS)
    assert across.crab_deg == pytest.approx(-math.degrees(math.asin(WIND[0] / tas)), abs=2.0)
    assert abs(into.crab_deg) <= 2.0 and abs(with_.crab_deg) <= 2.0
    # the time to fly each leg, and the box: from the wind triangle with SITL's true airspeed
    tas_sitl = AIRSPEED * 1.066
    expect = [800.0 / (tas_sitl - WIND[0]), 800.0 / math.sqrt(tas_sitl ** 2 - WIND[0] ** 2),
              800.0 / (tas_sitl + WIND[0])]
    got = [into.time_s, across.time_s, with_.time_s]
    for g, e in zip(got, expect):
        assert g == pytest.approx(e, rel=0.12)
    assert sum(got) == pytest.approx(sum(expect), rel=0.06)  # arrival
    late = rec.wind[rec.wind[:, 0] >= rec.wind[0, 0] + 2.0 * (rec.wind[-1, 0] - rec.wind[0, 0]) / 3.0]
    assert len(late) >= 10  # WIND, asked at 1 Hz: ArduPlane's estimate of the wind
    assert abs(wrap_deg(np.median(late[:, 1]) - WIND[1])) <= 12.0  # where it blows from
    assert np.median(late[:, 2]) == pytest.approx(WIND[0], abs=1.2)
    assert np.abs(late[:, 3]).max() <= 0.05


@pytest.mark.parametrize("source", ["mock", "sitl"])
def test_copter_leans_into_the_wind_and_holds_its_track(fresh, source):
    alt, side = 40.0, 150.0
    rec, (into, across, with_) = flown(fresh, source, "copter", alt=alt, side=side, lead=40.0)
    assert_on_track((into, across, with_), 2.5)
    w = WIND[0] * math.sqrt(alt / 60.0)  # SITL's wind profile: 5.7 m/s at 40 m
    for leg in (into, across, with_):  # ArduCopter estimates no airspeed: VFR_HUD gives its ground speed
        assert leg.airspeed_m_s == pytest.approx(leg.hud_gs_m_s, abs=0.05), leg
        assert abs(leg.crab_deg) <= 6.0, leg  # it points along its track (SITL: up to 4 deg)
    assert into.gs_m_s == pytest.approx(COPTER_TOP - w, abs=0.5)  # its lean limit, not WPNAV_SPEED
    assert with_.gs_m_s == pytest.approx(WPNAV_SPEED, abs=0.3)
    # across: its lean holds the crosswind and some speed (at least an isotropic drag's)
    assert math.sqrt(COPTER_TOP ** 2 - w ** 2) - 0.3 <= across.gs_m_s <= WPNAV_SPEED + 0.1
    got = [into.time_s, across.time_s, with_.time_s]
    for g, leg in zip(got, (into, across, with_)):  # SITL slows down in the corners: up to 5 s
        assert side / leg.gs_m_s - 2.0 <= g <= side / leg.gs_m_s + 7.0, (g, leg)
    for g, leg in zip(got[1:], (across, with_)):  # the corner before them costs (SITL: 2.8, 4.2 s)
        assert g >= side / leg.gs_m_s + 1.5, (g, leg)
    assert into.time_s >= 1.5 * with_.time_s  # the headwind leg takes about twice as long (corners: 1.7)
    # WIND: ArduCopter has no wind estimate; it reports (-180, 0, 0)
    assert len(rec.wind) >= 10
    assert np.abs(rec.wind[:, 2]).max() <= 0.05 and np.abs(rec.wind[:, 3]).max() <= 0.05

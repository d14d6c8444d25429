"""Wind in the mock's flight model: the air (steady wind, profile, turbulence, gusts), a plane
crabbing along its legs, a copter leaning into the wind, and the numbers telemetry reports.

All in simulated time on a Flight stepped directly (no sockets); the same behaviour against real
ArduPilot SITL is held by tests/sitl/test_contract_wind.py.
"""
import math

import numpy as np
import pymap3d
import pytest

from sitl_mock import Item
from sitl_mock._mav import mavlink2 as m
from sitl_mock.flight import Flight
from sitl_mock.limits import ardupilot_flight, copter_air_limit_m_s
from sitl_mock.params import ParamServer
from sitl_mock.wind import Wind, WindField, tas_per_eas

HOME = (-35.3632621, 149.1652374, 584.0)
FROM = 250.0  # the wind blows from here, toward 70 deg


def wp(seq, e, n, alt, cmd=m.MAV_CMD_NAV_WAYPOINT):
    lat, lon, _ = pymap3d.enu2geodetic(e, n, 0.0, *HOME)
    return Item(seq, 6, cmd, 0, 1, 0.0, 0.0, 0.0, 0.0, round(lat * 1e7), round(lon * 1e7), alt)


def along(bearing_deg, d):
    return d * math.sin(math.radians(bearing_deg)), d * math.cos(math.radians(bearing_deg))


def vehicle(kind, wind, seed="t", **state):
    p = ardupilot_flight(kind, ParamServer(kind, 1, lambda msg: None))
    f = Flight(p, HOME, airborne=True, **state)
    f.air = WindField(Wind.of(wind), seed)
    return f


def leg_flight(kind, wind, bearing, length_m, alt=100.0, seed="t"):
    """Fly one straight leg from the origin (already on it, heading along it): per step
    (t, e, n, ground speed, track deg, heading deg); the time it took."""
    f = vehicle(kind, wind, seed, u=alt, heading_rad=math.radians(bearing))
    e, n = along(bearing, length_m)
    f.start([wp(0, e, n, alt), wp(1, *along(bearing, length_m + 5000.0), alt)], 0)
    rows, t = [], 0.0
    while t < 1000.0:
        ev = f.step(0.1)
        t += 0.1
        ve, vn = f.body.ground_velocity()
        rows.append((t, f.body.e, f.body.n, math.hypot(ve, vn), math.degrees(math.atan2(ve, vn)) % 360,
                     math.degrees(f.body.heading_rad) % 360))
        if any(x.kind == "reached" for x in ev):
            return np.array(rows), t, f
    raise AssertionError("leg never finished")


def test_wind_text_and_checks():
    w = Wind.parse("7,250,1.5")
    assert (w.speed_m_s, w.from_deg, w.turbulence_m_s, w.gust_m_s) == (7.0, 250.0, 1.5, 0.0)
    assert Wind.parse("3, -90").from_deg == 270.0 and Wind.of(None).calm
    assert w.describe() == "7 m/s from 250 deg, turbulence 1.5 m/s"
    for bad, needle in [("7", "SPEED,FROM_DEG"), ("7,x", "numbers"), ("-1,0", "speed (m/s) must be >= 0"),
                        ("7,nan", "direction"), ("7,0,1,2,3", "SPEED,FROM_DEG")]:
        with pytest.raises(ValueError, match=needle.replace("(", r"\(").replace(")", r"\)")):
            Wind.parse(bad)
    with pytest.raises(ValueError, match="gust interval"):
        Wind(gust_every_s=0.0)


def test_steady_wind_blows_from_its_direction_weaker_near_the_ground():
    w = Wind(7.0, FROM)
    e, n = w.steady_m_s(100.0)
    assert math.hypot(e, n) == pytest.approx(7.0)
    assert math.degrees(math.atan2(e, n)) % 360 == pytest.approx(70.0)  # blows toward 70 deg
    # SITL's default profile: sqrt(h / 60 m) below 60 m (measured: 4.08 m/s at 20 m of 7)
    assert math.hypot(*w.steady_m_s(20.0)) == pytest.approx(7.0 * math.sqrt(20 / 60))
    assert w.steady_m_s(0.0) == (0.0, 0.0)
    assert math.hypot(*w.updated(full_alt_m=0).steady_m_s(5.0)) == pytest.approx(7.0)


def test_true_airspeed_factor_as_measured_on_sitl():
    # ArduPlane SITL at AIRSPEED_CRUISE 22: 23.46 m/s over the ground in calm air at 684 m AMSL
    assert 22.0 * tas_per_eas(684.0) == pytest.approx(23.46, abs=0.05)
    assert tas_per_eas(2000.0) > tas_per_eas(684.0) > tas_per_eas(0.0) > 1.0


@pytest.mark.parametrize("bearing,sign", [(250.0, -1), (70.0, +1)])
def test_plane_into_and_with_the_wind_flies_its_airspeed(bearing, sign):
    rows, t, f = leg_flight("plane", Wind(7.0, FROM), bearing, 1000.0)
    tas = 22.0 * tas_per_eas(HOME[2] + 100.0)
    mid = rows[len(rows) // 5:]
    assert mid[:, 3] == pytest.approx(tas + sign * 7.0, abs=0.01)  # ground = air + wind
    # straight on past the waypoint: reached when passing it (ArduPlane's turn distance 0)
    assert t == pytest.approx(1000.0 / (tas + sign * 7.0), abs=0.2)


def test_plane_crabs_across_the_wind_and_holds_its_track():
    rows, t, _ = leg_flight("plane", Wind(7.0, FROM), 340.0, 1500.0)
    tas = 22.0 * tas_per_eas(HOME[2] + 100.0)
    mid = rows[len(rows) // 4:]
    crab = (mid[:, 5] - mid[:, 4] + 180) % 360 - 180
    assert crab == pytest.approx(-math.degrees(math.asin(7.0 / tas)), abs=0.2)  # nose into the wind
    assert mid[:, 4] == pytest.approx(340.0, abs=0.2)  # the track is the leg's
    assert mid[:, 3] == pytest.approx(math.sqrt(tas ** 2 - 49.0), abs=0.02)
    cross = mid[:, 1] * math.cos(math.radians(340)) - mid[:, 2] * math.sin(math.radians(340))
    assert np.abs(cross).max() < 1.0


def test_plane_turns_back_onto_the_leg_line_after_an_overshoot():
    """L1-like: after the turn at a corner the plane rejoins the line of the next leg."""
    f = vehicle("plane", Wind(7.0, FROM), u=100.0, heading_rad=math.radians(340.0))
    c1 = along(340.0, 600.0)
    c2 = (c1[0] + along(70.0, 1200.0)[0], c1[1] + along(70.0, 1200.0)[1])
    f.start([wp(0, *c1, 100.0), wp(1, *c2, 100.0), wp(2, c2[0] + 3000, c2[1], 100.0)], 0)
    worst = 0.0
    for _ in range(2000):
        f.step(0.1)
        rel_e, rel_n = f.body.e - c1[0], f.body.n - c1[1]
        a = rel_e * math.sin(math.radians(70)) + rel_n * math.cos(math.radians(70))
        if f.seq == 1 and 400.0 < a < 1100.0:
            worst = max(worst, abs(rel_e * math.cos(math.radians(70)) - rel_n * math.sin(math.radians(70))))
    assert 0.0 < worst < 8.0  # SITL: 2.8-3.4 m on such a leg


def test_ground_speed_minimum_raises_the_airspeed_in_a_headwind():
    """DO_CHANGE_SPEED ground speed (type 1) is ArduPlane's MIN_GROUNDSPEED: into 7 m/s of
    wind the airspeed rises until the ground speed is 20 m/s."""
    f = vehicle("plane", Wind(7.0, FROM), u=100.0, heading_rad=math.radians(250.0))
    assert f.change_speed(m.SPEED_TYPE_GROUNDSPEED, 20.0)
    f.start([wp(0, *along(250.0, 3000.0), 100.0)], 0)
    for _ in range(300):
        f.step(0.1)
    assert f.body.ground_speed_m_s == pytest.approx(20.0, abs=0.05)
    assert f.change_speed(m.SPEED_TYPE_GROUNDSPEED, 40.0)  # beyond AIRSPEED_MAX: capped there
    f.step(0.1)
    assert f.body.speed_m_s / tas_per_eas(HOME[2] + 100.0) == pytest.approx(30.0, abs=0.01)


def test_copter_leans_into_the_wind_up_to_its_lean_limit():
    head, _, _ = leg_flight("copter", Wind(7.0, FROM), 250.0, 200.0)
    tail, _, _ = leg_flight("copter", Wind(7.0, FROM), 70.0, 200.0)
    cross, _, _ = leg_flight("copter", Wind(7.0, FROM), 340.0, 200.0)
    top = 10.3  # ANGLE_MAX 30 deg
    assert head[120:, 3] == pytest.approx(top - 7.0, abs=0.01)  # measured on SITL: 3.22
    assert tail[120:, 3] == pytest.approx(10.0, abs=0.01)  # WPNAV_SPEED, as in calm air
    assert cross[120:, 3] == pytest.approx(copter_air_limit_m_s(top, 7.0), abs=0.01)  # SITL: 9.0
    assert 8.8 < copter_air_limit_m_s(top, 7.0) < 9.2
    assert cross[120:, 4] == pytest.approx(340.0, abs=0.1)
    assert cross[120:, 5] == pytest.approx(cross[120:, 4], abs=1e-6)  # no crab: it leans instead


def test_copter_in_a_wind_beyond_its_top_speed_is_blown_away():
    f = vehicle("copter", Wind(14.0, FROM), u=100.0)
    f.start([wp(0, *along(250.0, 500.0), 100.0)], 0)
    for _ in range(600):
        f.step(0.1)
    ve, vn = f.body.ground_velocity()
    assert math.degrees(math.atan2(ve, vn)) % 360 == pytest.approx(70.0, abs=0.5)  # downwind
    assert math.hypot(ve, vn) == pytest.approx(14.0 - 10.3, abs=0.05)


def test_turbulence_is_seeded_and_shows_in_the_airspeed_more_than_in_the_motion():
    w = Wind(7.0, FROM, turbulence_m_s=1.5)

    def run(seed):
        f = vehicle("plane", w, seed, u=100.0, heading_rad=math.radians(250.0))
        f.start([wp(0, *along(250.0, 9000.0), 100.0)], 0)
        air, gs = [], []
        for _ in range(3000):
            f.step(0.1)
            ue, un = f.air.unfelt
            air.append(f.body.speed_m_s - (ue * math.sin(f.body.heading_rad) + un * math.cos(f.body.heading_rad)))
            gs.append(f.body.ground_speed_m_s)
        return np.array(air), np.array(gs)

    a1, g1 = run("a")
    a2, g2 = run("a")
    a3, _ = run("b")
    assert (a1 == a2).all() and (g1 == g2).all() and not (a1 == a3).all()
    tas = 22.0 * tas_per_eas(HOME[2] + 100.0)
    assert 0.3 < a1.std() < 0.8  # SITL at SIM_WIND_TURB 1.5: 0.43-0.56 (VFR_HUD airspeed)
    assert 0.1 < g1.std() < a1.std()  # SITL: 0.27-0.35
    assert g1.mean() == pytest.approx(tas - 7.0, abs=0.1)


def test_gusts_come_seeded_at_their_mean_interval_with_their_peak():
    field = WindField(Wind(5.0, FROM, gust_m_s=4.0, gust_every_s=30.0, gust_length_s=8.0), "g")
    speeds = []
    for _ in range(36000):  # an hour
        field.step(0.1, 100.0, True)
        speeds.append(math.hypot(*field.drift))
    s = np.array(speeds)
    starts = np.flatnonzero((s[1:] > 5.05) & (s[:-1] <= 5.05))
    assert 60 < len(starts) < 130  # ~ 3600 / (30 + 8), fewer where one runs into the next
    assert 5.0 + 2.5 < s.max() <= 5.0 + 4.0  # the peak, lagged by the vehicle's response
    assert s.min() == pytest.approx(5.0, abs=1e-6)


def test_wind_estimate_learns_in_flight():
    field = WindField(Wind(7.0, FROM), "e")
    for _ in range(100):
        field.step(0.1, 0.0, False)
    assert field.estimate == (0.0, 0.0)  # on the ground: nothing learnt
    for _ in range(600):
        field.step(0.1, 100.0, True)
    e, n = field.estimate
    assert math.hypot(e, n) == pytest.approx(7.0, abs=0.01)


def test_copter_slows_for_its_corners_and_stops_at_the_last_waypoint():
    """ArduCopter's S-curves, as fitted to SITL: up at 0.42 of WPNAV_ACCEL (1.05 m/s^2), down at
    WPNAV_ACCEL (2.5 m/s^2), 2.6 m/s through a 90 deg corner, a stop where it stops; calm air."""
    f = vehicle("copter", None, u=100.0)
    c1, c2 = along(0.0, 300.0), (300.0, 300.0)
    f.start([wp(0, *c1, 100.0), wp(1, *c2, 100.0), wp(2, *c2, 100.0, cmd=m.MAV_CMD_NAV_LOITER_UNLIM)], 0)
    rows, t, seq_at = [], 0.0, {}
    while t < 200.0 and f.seq < 2:
        f.step(0.1)
        t += 0.1
        seq_at.setdefault(f.seq, t)
        rows.append((t, f.seq, f.body.speed_m_s, math.hypot(f.body.e - c1[0], f.body.n - c1[1])))
    r = np.array(rows)
    assert f.seq == 2 and r[:, 2].max() == pytest.approx(10.0)
    accel = np.diff(r[:, 2]) / 0.1
    assert accel.max() == pytest.approx(1.05, abs=1e-6) and accel.min() >= -2.5 - 1e-6
    at_corner = r[np.argmin(r[:, 3]), 2]
    assert at_corner == pytest.approx(2.6, abs=0.3)  # through the 90 deg corner
    assert r[-1, 2] <= 0.5  # stopped at the last waypoint (reached within 2 m)
    # the second leg: 300 m at 10 m/s and the corner's cost (from 2.6 up, down to a stop)
    leg2 = seq_at[2] - seq_at[1]
    cost = (10.0 - 2.6) ** 2 / (2 * 1.05 * 10.0) + 10.0 / (2 * 2.5)
    assert leg2 == pytest.approx(300.0 / 10.0 + cost, abs=0.6)

"""Kinematic flight model: turn-rate and climb limits, acceptance, take-off, speed, end items."""
import math

import pymap3d
import pytest

from sitl_mock import FlightParams, Item
from sitl_mock._mav import mavlink2 as m
from sitl_mock.flight import Flight
from sitl_mock.flight_params import G_M_S2

HOME = (47.397742, 8.545594, 488.0)


def wp(seq, e, n, alt, cmd=m.MAV_CMD_NAV_WAYPOINT, p1=0.0, p2=0.0, p3=0.0, frame=6):
    lat, lon, _ = pymap3d.enu2geodetic(e, n, 0.0, *HOME)
    return Item(seq, frame, cmd, 0, 1, p1, p2, p3, 0.0, round(lat * 1e7), round(lon * 1e7), alt)


def speed_item(seq, v):
    return Item(seq, 2, m.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1.0, v, -1.0, 0.0, 0, 0, 0.0)


def fly(f, seconds, dt=0.1):
    events = []
    states = []
    for _ in range(int(round(seconds / dt))):
        events += f.step(dt)
        b = f.body
        states.append((b.e, b.n, b.u, b.heading_rad, b.speed_m_s, b.vz_m_s))
    return events, states


def reached(events):
    return [e.seq for e in events if e.kind == "reached"]


def test_turn_rate_is_limited_by_bank_angle():
    p = FlightParams(cruise_speed_m_s=20.0, max_bank_deg=30.0)
    f = Flight(p, HOME, u=50.0, airborne=True, heading_rad=0.0, speed_m_s=20.0)
    f.start([wp(0, 0, -2000, 50)], 0)  # target behind: a full half turn
    _, states = fly(f, 30)
    omega = G_M_S2 * math.tan(math.radians(30)) / 20.0
    rates = [abs(((b[3] - a[3] + math.pi) % (2 * math.pi)) - math.pi) / 0.1
             for a, b in zip(states, states[1:])]
    assert max(rates) <= omega + 1e-9
    assert max(rates) > 0.95 * omega  # it does turn as hard as allowed
    # the half turn is a semicircle of radius v^2 / (g tan phi)
    r = p.turn_radius_m(20.0)
    max_east = max(abs(s[0]) for s in states)
    assert max_east == pytest.approx(2 * r, rel=0.05)


def test_climb_rate_limit_and_takeoff_is_vertical():
    p = FlightParams(climb_rate_m_s=4.0)
    f = Flight(p, HOME)
    ev = f.start([wp(0, 0, 0, 40, cmd=m.MAV_CMD_NAV_TAKEOFF), wp(1, 0, 500, 100)], 0)
    assert [e.seq for e in ev if e.kind == "current"] == [0]
    events, states = fly(f, 10.0)
    assert reached(events) == [0]
    assert abs(states[0][0]) < 1e-9 and abs(states[0][1]) < 1e-9
    assert max(s[5] for s in states) <= 4.0 + 1e-9
    _, states = fly(f, 5.0)
    assert max(s[5] for s in states) <= 4.0 + 1e-9 and states[-1][2] > 40


def test_do_change_speed_and_acceptance_radius():
    p = FlightParams(cruise_speed_m_s=12.0)
    f = Flight(p, HOME, u=30.0, airborne=True)
    items = [speed_item(0, 22.0), wp(1, 0, 400, 30, p2=25.0), wp(2, 0, 800, 30)]
    f.start(items, 0)
    assert f.seq == 1  # DO item executed at once
    events = []
    while 1 not in reached(events):
        events += f.step(0.1)
        assert f.body.speed_m_s == 22.0
    lat, lon, _ = f.body.geodetic()
    e, n, _ = pymap3d.geodetic2enu(items[1].x * 1e-7, items[1].y * 1e-7, HOME[2], *HOME)
    assert math.hypot(f.body.e - e, f.body.n - n) <= 25.0
    assert math.hypot(f.body.e - e, f.body.n - n) > 22.0 * 0.1 * 5  # reached at the radius, not the point
    assert f.seq == 2


def test_waypoint_inside_turning_circle_is_passed_not_orbited():
    f = Flight(FlightParams(cruise_speed_m_s=25.0, max_bank_deg=15.0), HOME, u=30.0,
               airborne=True, speed_m_s=25.0)
    f.start([wp(0, 60, 20, 30, p2=2.0), wp(1, 0, 2000, 30)], 0)
    events, _ = fly(f, 60)
    assert reached(events)[:1] == [0]


def test_land_descends_and_disarms():
    p = FlightParams(sink_rate_m_s=2.0)
    f = Flight(p, HOME, u=20.0, airborne=True)
    f.start([wp(0, 0, 200, 0, cmd=m.MAV_CMD_NAV_LAND)], 0)
    events, states = fly(f, 60)
    assert [e.kind for e in events][-2:] == ["reached", "landed"]
    assert not f.body.airborne and f.body.geodetic()[2] == pytest.approx(HOME[2], abs=0.01)
    assert min(s[5] for s in states) >= -2.0 - 1e-9


def test_loiter_time_then_continue_and_unlimited_loiter_stays_on_circle():
    p = FlightParams(cruise_speed_m_s=15.0, loiter_radius_m=80.0)
    f = Flight(p, HOME, u=30.0, airborne=True)
    f.start([wp(0, 0, 300, 30, cmd=m.MAV_CMD_NAV_LOITER_TIME, p1=60.0),
             wp(1, 0, 0, 30, cmd=m.MAV_CMD_NAV_LOITER_UNLIM, p3=100.0)], 0)
    events, _ = fly(f, 30)
    assert reached(events) == []  # still loitering
    events, _ = fly(f, 200)
    assert reached(events) == [0, 1]
    _, states = fly(f, 120)
    radii = [math.hypot(s[0], s[1]) for s in states]
    assert 90 < min(radii) and max(radii) < 110


def test_do_jump_repeats():
    f = Flight(FlightParams(), HOME, u=30.0, airborne=True)
    items = [wp(0, 0, 100, 30), wp(1, 0, 200, 30),
             Item(2, 2, m.MAV_CMD_DO_JUMP, 0, 1, 0, 2, 0, 0, 0, 0, 0.0), wp(3, 0, 300, 30)]
    f.start(items, 0)
    events, _ = fly(f, 200)
    assert reached(events)[:7] == [0, 1, 0, 1, 0, 1, 3]


def test_geodesy_round_trip_of_absolute_and_relative_frames():
    f = Flight(FlightParams(), HOME)
    it = wp(0, 1500, -800, 600.0, frame=m.MAV_FRAME_GLOBAL_INT)
    e, n, u = f.item_target(it)
    f.body.e, f.body.n, f.body.u = e, n, u
    lat, lon, alt = f.body.geodetic()
    assert (round(lat * 1e7), round(lon * 1e7)) == (it.x, it.y)
    assert alt == pytest.approx(600.0, abs=1e-6)
    it_rel = wp(0, 1500, -800, 50.0, frame=m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
    f.body.e, f.body.n, f.body.u = f.item_target(it_rel)
    assert f.body.geodetic()[2] == pytest.approx(HOME[2] + 50.0, abs=1e-6)


def test_altitude_follows_the_leg_linearly_not_a_staircase():
    """Between two waypoints 2 km apart and 100 m apart in height the altitude rises in step with
    the horizontal progress (a straight 3D leg), not at full climb rate and then level."""
    import math

    from pymavlink.dialects.v20 import common as m

    from sitl_mock.flight import Flight, FlightParams
    from sitl_mock.items import Item

    home = (-35.0, 149.0, 500.0)
    f = Flight(FlightParams(cruise_speed_m_s=20.0, climb_rate_m_s=5.0), home)

    def wp(seq, n_m, alt):
        lat = home[0] + n_m / 111_320.0
        return Item(seq, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 30, 0, 0,
                    int(round(lat * 1e7)), int(round(home[1] * 1e7)), alt, 0)

    items = [Item(0, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_TAKEOFF, 0, 1, 0, 0, 0, 0,
                  int(home[0] * 1e7), int(home[1] * 1e7), 100.0, 0), wp(1, 1000, 100.0), wp(2, 3000, 200.0)]
    f.start(items, 0)
    samples = []
    for _ in range(4000):
        f.step(0.1)
        if f.seq == 2:
            samples.append((f.body.n, f.body.u))
        if f.complete or f.seq > 2:
            break
    mid = [u for n, u in samples if abs(n - 2000.0) < 15.0]
    assert mid, "never crossed the middle of the leg"
    assert math.isclose(mid[0], 150.0, abs_tol=8.0)  # halfway along, halfway up

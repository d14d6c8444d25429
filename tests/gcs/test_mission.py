"""build_missions: the item sequence, frames, altitudes, geodesy and acceptance radius."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pymap3d
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from gcs.mission.items import Mission
from gcs.mission.build import MissionError, build_missions
from gcs.mission.encoding import FRAMES, turn_radius_m
from gcs.mission.geodesy import home_z_km, item_local_km, latlon_e7_to_local, local_to_latlon_e7, mission_home

from tests.support.mission_helpers import climb_cruise_path, hand_plan, make_plan

MAV = mavlink2


def with_mission(scenario, **kw):
    return scenario.replace(mission=dataclasses.replace(scenario.mission, **kw))


def commands(m: Mission):
    return [it.command for it in m.items]


def test_ardupilot_sequence(s2, s2_plan):
    ms = build_missions(s2_plan, s2)
    assert list(ms) == [1, 2, 3]
    for sysid, m in ms.items():
        vp = s2_plan.vehicle(sysid)
        n_wp = len(vp.path_km) - 2  # start and climb top are not waypoints
        assert commands(m) == ([MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_NAV_TAKEOFF, MAV.MAV_CMD_DO_CHANGE_SPEED]
                               + [MAV.MAV_CMD_NAV_WAYPOINT] * n_wp + [MAV.MAV_CMD_NAV_LOITER_UNLIM])
        assert [it.seq for it in m.items] == list(range(len(m)))
        assert [it.current for it in m.items] == [1] + [0] * (len(m) - 1)
        assert all(it.autocontinue == 1 and it.mission_type == 0 for it in m.items)
        home = m.items[0]
        assert home.frame == MAV.MAV_FRAME_GLOBAL_INT
        # home altitude: AMSL of the vehicle's start
        assert home.z == pytest.approx(s2.origin.alt_m + 1000 * vp.path_km[0][2], abs=1e-3)
        assert m.items[1].frame == MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        assert m.items[2].frame == MAV.MAV_FRAME_MISSION
        assert (m.items[2].x, m.items[2].y, m.items[2].z) == (0, 0, 0.0)


def test_px4_has_no_home_item(s2, s2_plan):
    ms = build_missions(s2_plan, with_mission(s2, firmware="px4"))
    for sysid, m in ms.items():
        assert m.items[0].command == MAV.MAV_CMD_NAV_TAKEOFF
        assert m.items[0].current == 1
        ap = build_missions(s2_plan, s2)[sysid]
        assert len(m) == len(ap) - 1
        # the same items, one seq earlier
        assert [dataclasses.replace(it, seq=0, current=0) for it in m.items] == \
               [dataclasses.replace(it, seq=0, current=0) for it in ap.items[1:]]


def test_px4_refuses_terrain_frame(s2, s2_plan):
    sc = with_mission(s2, firmware="px4", frame="terrain")
    with pytest.raises(MissionError, match=r"vehicle 1: .*'terrain'.*PX4.*'relative' or 'amsl'") as e:
        build_missions(s2_plan, sc)
    assert e.value.limit == "frame"


def test_speed_item_carries_plan_speed(s2, s2_plan):
    ms = build_missions(s2_plan, s2)
    for sysid, m in ms.items():
        sp = m.items[2]
        assert sp.command == MAV.MAV_CMD_DO_CHANGE_SPEED
        # scenario 2 flies planes: ArduPlane takes a ground speed only as a minimum, so the
        # plan's speed (still air) is commanded as the airspeed
        assert sp.param1 == MAV.SPEED_TYPE_AIRSPEED
        assert sp.param2 == pytest.approx(s2_plan.vehicle(sysid).speed_m_s, rel=1e-6)
        assert sp.param3 == -1.0
    # the speeds differ so that the arrivals coincide
    arrivals = [s2_plan.vehicle(k).length_km * 1000 / ms[k].items[2].param2 for k in ms]
    assert max(arrivals) - min(arrivals) < 0.01


def test_acceptance_radius_is_turn_radius(s2, s2_plan):
    ms = build_missions(s2_plan, s2)
    for sysid, m in ms.items():
        v = s2.vehicle(sysid)
        r = s2_plan.vehicle(sysid).speed_m_s ** 2 / (9.80665 * math.tan(math.radians(v.max_bank_deg)))
        wps = [it for it in m.items[1:] if it.command == MAV.MAV_CMD_NAV_WAYPOINT]
        assert wps and all(it.param2 == pytest.approx(r, rel=1e-6) for it in wps)
    assert turn_radius_m(20.0, 30.0) == pytest.approx(70.648, abs=1e-3)
    assert turn_radius_m(28.0, 45.0) == pytest.approx(28.0 ** 2 / 9.80665, rel=1e-12)


@pytest.mark.parametrize("frame", ["relative", "amsl", "terrain"])
def test_altitude_frames(s2, s2_plan, frame):
    sc = with_mission(s2, frame=frame)
    ms = build_missions(s2_plan, sc)
    for sysid, m in ms.items():
        vp = s2_plan.vehicle(sysid)
        p = np.asarray(vp.path_km)
        home_z = p[0, 2]  # these paths take off at the start
        assert home_z_km(vp, sc) == home_z
        wps = [it for it in m.items[1:] if it.command == MAV.MAV_CMD_NAV_WAYPOINT]
        for it, q in zip(wps, p[2:]):
            assert it.frame == FRAMES[frame]
            g = float(s2.terrain.height_km(q[0], q[1]))
            want = {"relative": 1000 * (q[2] - home_z), "amsl": s2.origin.alt_m + 1000 * q[2],
                    "terrain": 1000 * (q[2] - g)}[frame]
            assert it.z == pytest.approx(want, abs=1e-3)
            assert item_local_km(it, sc, home_z) == pytest.approx(tuple(q), abs=2e-5)


def test_relative_frame_uses_each_vehicles_home(s2, s2_plan):
    """Vehicle 2 starts 10 m above the datum: its relative altitudes are 10 m smaller than AMSL - 584."""
    rel = build_missions(s2_plan, s2)[2]
    amsl = build_missions(s2_plan, with_mission(s2, frame="amsl"))[2]
    z2 = s2.vehicle(2).start_km[2]
    assert z2 == 0.01
    for a, b in zip(rel.items[3:], amsl.items[3:]):
        assert a.z == pytest.approx(b.z - s2.origin.alt_m - 1000 * z2, abs=1e-3)
    assert rel.items[0].z == pytest.approx(s2.origin.alt_m + 10.0, abs=1e-4)


def test_takeoff_altitude_is_raised_to_takeoff_alt(s2, s2_plan):
    ms = build_missions(s2_plan, with_mission(s2, takeoff_alt_m=150.0))
    assert ms[1].items[1].command == MAV.MAV_CMD_NAV_TAKEOFF
    assert ms[1].items[1].z == pytest.approx(150.0)
    ms = build_missions(s2_plan, with_mission(s2, takeoff_alt_m=30.0))
    top = s2_plan.vehicle(1).path_km[1][2] - s2_plan.vehicle(1).path_km[0][2]
    assert ms[1].items[1].z == pytest.approx(1000 * top, abs=1e-3)  # the plan's climb top


def test_geodesy_matches_pymap3d(s2):
    xs = np.array([0.0, 20.0, 10.0, -3.5])
    ys = np.array([0.0, 20.0, 5.0, 7.25])
    lat, lon = local_to_latlon_e7(xs, ys, s2.origin)
    la, lo, _ = pymap3d.enu2geodetic(xs * 1000, ys * 1000, 0, s2.origin.lat_deg, s2.origin.lon_deg, s2.origin.alt_m)
    assert np.all(np.abs(lat - la * 1e7) <= 0.5) and np.all(np.abs(lon - lo * 1e7) <= 0.5)
    assert (lat[0], lon[0]) == (-353632610, 1491652300)
    x, y = latlon_e7_to_local(lat, lon, s2.origin)
    assert np.max(np.abs(x - xs)) < 2e-5 and np.max(np.abs(y - ys)) < 2e-5  # 2 cm: the degE7 step
    # 20 km north-east of Canberra is 0.18 deg north and 0.22 deg east
    assert lat[1] / 1e7 == pytest.approx(-35.1828, abs=1e-4) and lon[1] / 1e7 == pytest.approx(149.3848, abs=1e-4)


def test_longitude_wraps_at_antimeridian(s2):
    o = dataclasses.replace(s2.origin, lon_deg=179.99)
    lat, lon = local_to_latlon_e7(np.array([5.0]), np.array([0.0]), o)
    assert -1800000000 <= lon[0] < -1799000000


def test_end_land_and_none(s2, s2_plan):
    land = build_missions(s2_plan, with_mission(s2, end="land"))[1]
    assert land.items[-1].command == MAV.MAV_CMD_NAV_LAND
    assert land.items[-2].command == MAV.MAV_CMD_NAV_WAYPOINT
    assert (land.items[-1].x, land.items[-1].y) == (land.items[-2].x, land.items[-2].y)
    goal = s2.vehicle(1).goal_km
    g = float(s2.terrain.height_km(goal[0], goal[1]))
    assert land.items[-1].z == pytest.approx(1000 * g, abs=1e-3)  # ground under the goal, relative to home (z 0)
    none = build_missions(s2_plan, with_mission(s2, end="none"))[1]
    assert none.items[-1].command == MAV.MAV_CMD_NAV_WAYPOINT
    assert len(none) == len(land) - 1
    loiter = build_missions(s2_plan, with_mission(s2, loiter_radius_m=120.0))[1]
    assert loiter.items[-1].command == MAV.MAV_CMD_NAV_LOITER_UNLIM and loiter.items[-1].param3 == 120.0


def test_landing_leg_becomes_nav_land(s2):
    v = s2.vehicle(1)
    p = climb_cruise_path(s2, v.start_km, v.goal_km)
    gx, gy = p[-1, :2]
    ground = float(s2.terrain.height_km(gx, gy))
    p = np.vstack([p[:-1], [gx, gy, 0.9], [gx, gy, ground]])  # descend to 0.9 km, then land vertically
    plan = make_plan(s2, {1: p})
    sc = with_mission(s2.replace(vehicles=(v,)), end="land")
    m = build_missions(plan, sc)[1]
    assert m.items[-1].command == MAV.MAV_CMD_NAV_LAND
    assert m.items[-1].z == pytest.approx(1000 * (ground - p[0, 2]), abs=1e-3)
    assert item_local_km(m.items[-2], sc, p[0, 2])[2] == pytest.approx(0.9, abs=1e-6)
    # loiter over the top of the descent leg instead
    m = build_missions(plan, with_mission(sc, end="loiter"))[1]
    assert m.items[-1].command == MAV.MAV_CMD_NAV_LOITER_UNLIM
    assert m.items[-1].z == pytest.approx(m.items[-2].z)


def test_airborne_start_has_no_takeoff(s2):
    v = s2.vehicle(1)
    p = climb_cruise_path(s2, v.start_km, v.goal_km)[2:]  # starts in the air at the first cruise point
    plan = make_plan(s2, {1: p})
    m = build_missions(plan, s2.replace(vehicles=(v,)))[1]
    assert MAV.MAV_CMD_NAV_TAKEOFF not in commands(m)
    assert commands(m)[:3] == [MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_DO_CHANGE_SPEED, MAV.MAV_CMD_NAV_WAYPOINT]
    # home is the ground under the airborne start
    g = float(s2.terrain.height_km(p[0, 0], p[0, 1]))
    assert m.items[0].z == pytest.approx(s2.origin.alt_m + 1000 * g, abs=1e-3)
    assert mission_home(plan.vehicle(1), s2)[2] == m.items[0].z


def test_items_survive_float32(s2, s2_plan):
    for m in build_missions(s2_plan, s2).values():
        for it in m.items:
            for v in (it.param1, it.param2, it.param3, it.param4, it.z):
                assert float(np.float32(v)) == v
            assert isinstance(it.x, int) and isinstance(it.y, int)


def test_all_three_scenarios_build(s2):
    from tests.support.mission_helpers import load
    for name in ("paper_scenario1.toml", "paper_scenario2.toml"):
        sc = load(name)
        ms = build_missions(hand_plan(sc), sc)
        assert set(ms) == {v.sysid for v in sc.vehicles}


# --------------------------------------------------------------------------------------------
# missions per vehicle type, read back with pymavlink's own loader (an independent reader)


def as_copters(scenario, **mission):
    sc = scenario.replace(vehicles=tuple(dataclasses.replace(v, type="copter") for v in scenario.vehicles))
    return with_mission(sc, **mission) if mission else sc


def mavwp_items(m: Mission, tmp_path, monkeypatch):
    """The mission written as .waypoints and loaded by pymavlink's MAVWPLoader: its items."""
    from gcs.mission.waypoints import write_waypoints

    from tests.support.mission_helpers import mavwp_loader

    path = tmp_path / f"uav{m.sysid}.waypoints"
    write_waypoints(m, path)
    loader = mavwp_loader(monkeypatch)
    assert loader.load(str(path)) == len(m)
    return [loader.wp(i) for i in range(loader.count())]


def test_plane_mission_take_off_pitch_airspeed_and_loiter_radius(s2, s2_plan, tmp_path, monkeypatch):
    for sysid, m in build_missions(s2_plan, s2).items():
        wps = mavwp_items(m, tmp_path, monkeypatch)
        speed = s2_plan.vehicle(sysid).speed_m_s
        to, sp, end = wps[1], wps[2], wps[-1]
        assert to.command == MAV.MAV_CMD_NAV_TAKEOFF and to.param1 == s2.mission.takeoff_pitch_deg == 15.0
        assert sp.command == MAV.MAV_CMD_DO_CHANGE_SPEED and sp.param1 == MAV.SPEED_TYPE_AIRSPEED
        assert sp.param2 == pytest.approx(speed, rel=1e-6)
        # the circle is no tighter than the turn at the vehicle's bank limit: v^2 / (g tan 30 deg)
        r_turn = speed ** 2 / (9.80665 * math.tan(math.radians(30.0)))
        assert end.command == MAV.MAV_CMD_NAV_LOITER_UNLIM
        assert end.param3 == max(s2.mission.loiter_radius_m, math.ceil(r_turn))
        assert (end.x, end.y, end.z) == (wps[-2].x, wps[-2].y, wps[-2].z)


def test_copter_mission_vertical_take_off_ground_speed_and_hover(s2, s2_plan, tmp_path, monkeypatch):
    sc = as_copters(s2)
    for sysid, m in build_missions(s2_plan, sc).items():
        wps = mavwp_items(m, tmp_path, monkeypatch)
        home, to, sp, end = wps[0], wps[1], wps[2], wps[-1]
        assert to.command == MAV.MAV_CMD_NAV_TAKEOFF and to.param1 == 0.0
        assert (to.x, to.y) == (home.x, home.y)  # straight up from home
        assert sp.param1 == MAV.SPEED_TYPE_GROUNDSPEED
        assert sp.param2 == pytest.approx(s2_plan.vehicle(sysid).speed_m_s, rel=1e-6)
        assert end.command == MAV.MAV_CMD_NAV_LOITER_UNLIM and end.param3 == 0.0  # hover on the spot


def test_copter_end_none_hovers_at_the_goal_and_land_lands(s2, s2_plan, tmp_path, monkeypatch):
    m = build_missions(s2_plan, as_copters(s2, end="none"))[1]
    wps = mavwp_items(m, tmp_path, monkeypatch)
    assert wps[-1].command == MAV.MAV_CMD_NAV_WAYPOINT
    goal = s2.vehicle(1).goal_km
    assert wps[-1].z == pytest.approx(1000 * (goal[2] - s2.vehicle(1).start_km[2]), abs=1e-3)
    m = build_missions(s2_plan, as_copters(s2, end="land"))[1]
    wps = mavwp_items(m, tmp_path, monkeypatch)
    assert wps[-1].command == MAV.MAV_CMD_NAV_LAND
    assert (wps[-1].x, wps[-1].y) == (wps[-2].x, wps[-2].y)


def test_plane_climb_out_must_end_on_the_first_leg(s2):
    """A plane climbs along its heading: 100 m at max_climb_m_s = 5 and 20 m/s take 400 m (+ the
    70.6 m turn radius), longer than a 300 m first leg.  A copter climbs vertically: no limit."""
    v = s2.vehicle(1)
    sc = s2.replace(vehicles=(v,))
    p = [(0, 0, 0), (0, 0, 0.1), (0.3, 0, 0.1), (1.5, 0, 0.1), (3.0, 0, 0.1)]
    plan = make_plan(sc, {1: np.array(p, float)}, speeds={1: 20.0})
    with pytest.raises(MissionError) as e:
        build_missions(plan, sc)
    assert e.value.limit == "takeoff" and e.value.seq == 1
    assert str(e.value).startswith("vehicle 1: item 1 (NAV_TAKEOFF): a plane climbs out along its first leg: 100 m "
                                   "at max_climb_m_s = 5.0 and 20.0 m/s takes 400 m + turn radius 71 m, but the "
                                   "first leg (to item 3) is 300 m long")
    build_missions(plan, as_copters(sc))
    p[2] = (0.6, 0, 0.1)  # 400 + 71 m fit in 600 m
    build_missions(make_plan(sc, {1: np.array(p, float)}, speeds={1: 20.0}), sc)

"""Each limit of build_missions: a plan that violates it, and the one-line message naming
vehicle, item and limit."""
from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest

from gcs.mission.build import MissionError, build_missions, export_missions

from tests.support.mission_helpers import climb_cruise_path, make_plan


def one(s2, pts, speed=20.0, **mission):
    """Scenario 2 reduced to vehicle 1 flying ``pts`` (km) at ``speed`` (m/s)."""
    sc = s2.replace(vehicles=(s2.vehicle(1),))
    if mission:
        sc = sc.replace(mission=dataclasses.replace(sc.mission, **mission))
    return make_plan(sc, {1: np.array(pts, float)}, speeds={1: speed}), sc


def fails(plan, sc, limit, pattern):
    with pytest.raises(MissionError) as e:
        build_missions(plan, sc)
    msg = str(e.value)
    assert "\n" not in msg
    assert e.value.limit == limit, msg
    assert e.value.sysid == 1
    assert msg.startswith("vehicle 1: ")
    assert any(v.limit == limit for v in e.value.violations)
    import re
    assert re.search(pattern, msg), msg
    return e.value


def test_valid_reference_paths_pass(s2):
    # the geometries below, with the violation removed, are fine
    build_missions(*one(s2, [(2, 2, 1.0), (3, 2, 1.0), (3.8, 2.6, 1.0)]))
    build_missions(*one(s2, [(10.5, 9, 1.9), (12.5, 9, 1.9)]))


def test_altitude_above_z_max_at_item(s2):
    plan, sc = one(s2, [(2, 2, 1.5), (3, 2, 2.05), (4, 2, 1.5)])
    e = fails(plan, sc, "z_max", r"^vehicle 1: item 3 \(NAV_WAYPOINT\): altitude 2634\.0 m AMSL at \(3\.000, 2\.000\) km "
              r"is above z_max 2584\.0 m AMSL \(limit: \[airspace\] z_max_km = 2\.0\)")
    assert e.seq == 3


def test_altitude_above_z_max_along_terrain_following_leg(s2):
    """In the terrain frame the vehicle holds its height above the ground: over the peak between
    two legal items it climbs above z_max.  The same items in the relative frame are legal."""
    pts = [(10.5, 9, 1.9), (12.5, 9, 1.9)]
    build_missions(*one(s2, pts, frame="relative"))
    plan, sc = one(s2, pts, frame="terrain")
    fails(plan, sc, "z_max", r"^vehicle 1: item 3 \(NAV_WAYPOINT\): leg item 2 -> 3: (0\.99|1\.0[01])\d km along it, at "
          r"\(11\.(49|50|51)\d, 9\.000\) km the altitude 264\d\.\d m AMSL is above z_max 2584\.0 m AMSL "
          r"\(limit: \[airspace\] z_max_km = 2\.0\)")


def test_below_terrain_clearance_at_item(s2):
    plan, sc = one(s2, [(2, 2, 1.0), (3.5, 3.2, 0.95), (5, 4, 0.85)])
    fails(plan, sc, "clearance", r"^vehicle 1: item 4 \(NAV_WAYPOINT\): altitude 1434\.0 m AMSL at \(5\.000, 4\.000\) "
          r"km is 51\.8 m below terrain 1385\.8 m \+ clearance 100 m \(limit: \[constraints\] clearance_km = 0\.1\)")


def test_below_terrain_clearance_along_leg(s2):
    """Both items clear the slopes of peak 3 (1.5 km) but the straight leg between them passes 50 m too low."""
    plan, sc = one(s2, [(10.5, 9, 1.55), (12.5, 9, 1.55)])
    fails(plan, sc, "clearance", r"^vehicle 1: item 3 \(NAV_WAYPOINT\): leg item 2 -> 3: (0\.99|1\.0[01])\d km along it, at "
          r"\(11\.(49|50|51)\d, 9\.000\) km the altitude 2134\.0 m AMSL is 50\.0 m below terrain 2084\.0 m \+ clearance 100 m")


def test_below_terrain_clearance_on_loiter_circle(s2):
    """The goal clears the ground by 105 m, but the loiter circle reaches up the slope of peak 3."""
    zc = float(s2.terrain.height_km(11.5, 11.0)) + 0.105
    pts = [(11.5, 13, zc), (11.5, 11, zc)]
    build_missions(*one(s2, pts, end="none"))
    plan, sc = one(s2, pts, end="loiter", loiter_radius_m=80.0)
    fails(plan, sc, "clearance", r"^vehicle 1: item 4 \(NAV_LOITER_UNLIM\): loiter circle of radius 80 m: at "
          r"\(11\.50\d, 10\.920\) km the altitude 1650\.8 m AMSL is 29\.\d m below terrain 1579\.\d m \+ clearance 100 m")


def test_turn_angle_eq18(s2):
    plan, sc = one(s2, [(2, 2, 1.0), (3, 2, 1.0), (3, 3, 1.0)])
    fails(plan, sc, "turn", r"^vehicle 1: item 3 \(NAV_WAYPOINT\): turn of 90\.0 deg between legs item 2 -> 3 -> 4 "
          r"is more than max_turn_deg = 60\.0 \(eq\. 18\)")


def test_turn_radius_does_not_fit_short_legs(s2):
    """Two 58 deg turns at 28 m/s and 30 deg bank (radius 138.5 m) each need 76.8 m of a 150 m leg."""
    a = math.radians(58)
    p1 = (3.0, 2.0)
    p2 = (p1[0] + 0.15 * math.cos(a), p1[1] + 0.15 * math.sin(a))
    p3 = (p2[0] + math.cos(2 * a), p2[1] + math.sin(2 * a))
    pts = [(2, 2, 1.0), (*p1, 1.0), (*p2, 1.0), (*p3, 1.0)]
    build_missions(*one(s2, pts, speed=20.0))  # radius 70.6 m: 2 x 39.1 m fit
    plan, sc = one(s2, pts, speed=28.0)
    fails(plan, sc, "turn_radius", r"^vehicle 1: item 4 \(NAV_WAYPOINT\): leg item 3 -> 4 is 150\.0 m long but the "
          r"turns at its ends \(58\.0 and 58\.0 deg\) need 153\.\d m at turn radius 138\.5 m \(speed 28\.0 m/s, "
          r"max_bank_deg = 30\.0\)")


def test_leg_shorter_than_acceptance_radius(s2):
    plan, sc = one(s2, [(2, 2, 1.0), (2.05, 2, 1.0), (3, 2, 1.0)])
    fails(plan, sc, "turn_radius", r"^vehicle 1: item 3 \(NAV_WAYPOINT\): leg item 2 -> 3 is 50\.0 m long, not longer "
          r"than the acceptance radius = turn radius 70\.6 m")


def test_segment_length_eq17(s2):
    plan, sc = one(s2, [(2, 2, 1.0), (5, 2, 1.0)])
    fails(plan, sc, "segment", r"^vehicle 1: item 3 \(NAV_WAYPOINT\): leg item 2 -> 3 is 3\.000 km long, more than "
          r"max_segment_km = 2\.0 \(eq\. 17\)")


def test_zero_length_leg(s2):
    plan, sc = one(s2, [(2, 2, 1.0), (3, 2, 1.0), (3, 2, 1.0), (4, 2, 1.0)])
    fails(plan, sc, "segment", r"^vehicle 1: item 4 \(NAV_WAYPOINT\): leg item 3 -> 4 has zero length")


@pytest.mark.parametrize("speed", [31.0, 10.0])
def test_speed_outside_vehicle_limits(s2, speed):
    plan, sc = one(s2, [(2, 2, 1.0), (3, 2, 1.0)], speed=speed)
    fails(plan, sc, "speed", rf"^vehicle 1: item 1 \(DO_CHANGE_SPEED\): speed {speed:.2f} m/s is outside the "
          r"vehicle's limits \[min_speed_m_s, max_speed_m_s\] = \[14\.0, 28\.0\] m/s")


def test_latlon_must_be_valid(s2):
    plan, sc = one(s2, [(2, 2, 1.0), (3, float("nan"), 1.0), (4, 2, 1.0)])
    fails(plan, sc, "latlon", r"^vehicle 1: item 3 \(NAV_WAYPOINT\): position \(3\.0, nan, 1\.0\) km is not finite, "
          r"so no valid latitude/longitude \(limit: lat in \[-90, 90\], lon in \[-180, 180\] deg\)")


def test_max_items(s2):
    v = s2.vehicle(1)
    pts = climb_cruise_path(s2, v.start_km, v.goal_km)
    plan, sc = one(s2, pts, max_items=10)
    fails(plan, sc, "max_items", r"^vehicle 1: item 10 \(NAV_WAYPOINT\): the mission has 25 items, more than "
          r"\[mission\] max_items = 10")


def test_takeoff_needs_vertical_climb_leg(s2):
    plan, sc = one(s2, [(0, 0, 0.0), (1, 1, 0.3), (2, 2, 0.6)])
    with pytest.raises(MissionError, match=r"^vehicle 1: path starts on the ground .* not directly above it") as e:
        build_missions(plan, sc)
    assert e.value.limit == "takeoff"


def test_all_violations_are_listed(s2):
    plan, sc = one(s2, [(2, 2, 1.0), (5, 2, 1.0), (8, 2, 1.0)], speed=40.0)
    with pytest.raises(MissionError, match=r"\(and 2 more violations\)$") as e:
        build_missions(plan, sc)
    assert [v.limit for v in e.value.violations] == ["speed", "segment", "segment"]


def test_failed_plan_is_refused(s2):
    v = s2.vehicle(1)
    sc = s2.replace(vehicles=(v,))
    plan = make_plan(sc, {1: climb_cruise_path(s2, v.start_km, v.goal_km)}, success=False)
    with pytest.raises(MissionError, match=r"failed \(hand-built failure\); refusing") as e:
        build_missions(plan, sc)
    assert e.value.limit == "plan"
    assert build_missions(plan, sc, allow_failed=True)[1]


def test_plan_and_scenario_vehicles_must_match(s2, s2_plan):
    with pytest.raises(MissionError, match=r"^vehicle 2: in the plan but not in scenario"):
        build_missions(s2_plan, s2.replace(vehicles=(s2.vehicle(1), s2.vehicle(3))))
    v = s2.vehicle(1)
    plan = make_plan(s2, {1: climb_cruise_path(s2, v.start_km, v.goal_km)})
    with pytest.raises(MissionError, match=r"^vehicle 2: the plan has no path for it"):
        build_missions(plan, s2)


def test_nothing_is_written_when_a_check_fails(s2, s2_plan, tmp_path):
    bad = make_plan(s2, {k: np.asarray(s2_plan.vehicle(k).path_km) for k in (1, 2, 3)},
                    speeds={1: 20.0, 2: 20.0, 3: 50.0})
    out = tmp_path / "out"
    with pytest.raises(MissionError, match=r"^vehicle 3: item 2 \(DO_CHANGE_SPEED\)"):
        export_missions(bad, s2, out)
    assert not out.exists() or os.listdir(out) == []
    written = export_missions(s2_plan, s2, out)
    assert sorted(os.path.basename(p) for p in written) == sorted(
        f"uav{k}.{ext}" for k in (1, 2, 3) for ext in ("waypoints", "plan"))


def test_descent_rate_limit(s2):
    """200 m down over 1 km at 20 m/s is 4 m/s: within max_climb_m_s = 5 but not within
    max_descent_m_s = 3 (a copter descends slower than it climbs); climbing it is fine."""
    down = [(2, 2, 1.2), (3, 2, 1.0)]
    build_missions(*one(s2, down, speed=20.0))
    plan, sc = one(s2, down, speed=20.0)
    sc = sc.replace(vehicles=(dataclasses.replace(sc.vehicle(1), max_descent_m_s=3.0),))
    fails(plan, sc, "climb", r"^vehicle 1: item 3 \(NAV_WAYPOINT\): leg item 2 -> 3 sinks 200 m over 1000 m: "
          r"4\.0 m/s at 20\.0 m/s, more than max_descent_m_s = 3\.0")
    up, _ = one(s2, down[::-1], speed=20.0)
    build_missions(up, sc)


def test_climb_rate_limit(s2):
    """300 m up over 1 km at 20 m/s is 6 m/s, more than max_climb_m_s = 5; 200 m (4 m/s) is fine."""
    build_missions(*one(s2, [(2, 2, 1.0), (3, 2, 1.2)], speed=20.0))
    plan, sc = one(s2, [(2, 2, 1.0), (3, 2, 1.3)], speed=20.0)
    fails(plan, sc, "climb", r"^vehicle 1: item 3 \(NAV_WAYPOINT\): leg item 2 -> 3 climbs 300 m over 1000 m: "
          r"6\.0 m/s at 20\.0 m/s, more than max_climb_m_s = 5\.0")

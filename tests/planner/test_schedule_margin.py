"""Plans that hold off their schedule (issue 20, items 1-3): the schedule margin, mission time and
endurance, wind.  Verdicts by the independent oracle (bench/oracle: its own time model in its own
wind model, each vehicle shifted by the tolerance), on small scenarios that plan in about a second."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import planner
from planner.paths.approach import clear_approach, tail_clear, tail_km
from planner.problem.geometry import split_long
from planner.problem.space import Space
from planner.problem.vehicle import vehicle_ends
from planner.result import PlanResult

from bench.oracle import checker  # noqa: E402
from bench.oracle.timing import ground_from_air, mission_lower_bound, wind
from tests.planner.test_timing import crossing


@pytest.fixture(scope="module")
def crossed():
    sc = crossing()
    return sc, planner.plan(sc)


def test_a_crossing_holds_with_either_vehicle_30_s_off_its_schedule(crossed):
    sc, r = crossed
    assert r.success, r.message
    assert sc.constraints.schedule_tolerance_s == 30.0  # the default
    assert r.tolerated_slip_s >= 30.0 and all(p.slip_s >= 30.0 for p in r.pair_slips)
    assert checker.check_plan(sc, r) == []  # the oracle shifts each vehicle by -30, -15, 15, 30 s
    assert min(v.start_delay_s for v in r.vehicles) == 0.0  # the holds shifted together
    assert r.mission_lower_bound_s == pytest.approx(mission_lower_bound(sc), rel=1e-9)
    assert r.mission_time_s >= r.mission_lower_bound_s
    # shifted 1 s beyond its tolerated slip, one of the two breaks d_ss(t) by the oracle's own check
    motion, _ = checker.plan_motion(sc, r)
    assert checker.shift_breaches(sc, motion, r.tolerated_slip_s + 1.0, steps=(-1.0, 1.0))
    assert not checker.shift_breaches(sc, motion, r.tolerated_slip_s - 0.5, steps=(-1.0, 1.0))


def test_a_flight_longer_than_the_endurance_is_refused_naming_the_uav(crossed):
    sc, r = crossed
    short = sc.replace(vehicles=tuple(dataclasses.replace(v, endurance_s=r.mission_time_s - 50.0) if v.sysid == 2
                                      else v for v in sc.vehicles))
    bad = planner.plan(short)
    assert not bad.success
    line = next(x for x in bad.violations if "endurance_s" in x)
    assert line.startswith("UAV 2: its flight of ") and "closest plan that fits" in line


def test_in_wind_every_leg_is_timed_by_its_ground_speed():
    sc = crossing().replace(environment={"wind_speed_m_s": 8.0, "wind_from_deg": 300.0})
    r = planner.plan(sc)
    assert r.success, r.message
    assert checker.check_plan(sc, r) == []  # the plan's ground speeds are what its airspeeds make in the oracle's wind
    for vp in r.vehicles:
        v = sc.vehicle(vp.sysid)
        air = np.asarray(vp.leg_airspeed_m_s)
        assert np.all((air >= v.min_speed_m_s - 1e-6) & (air <= v.max_speed_m_s + 1e-6))
        ground = ground_from_air(vp.path_km, air, wind(sc))
        assert np.allclose(ground, vp.leg_ground_speed_m_s, rtol=1e-6)
        assert np.all(np.abs(ground[1:] - air[1:]) > 0.5)  # the wind along the diagonal


def test_oracle_wind_model():
    sc = crossing().replace(environment={"wind_speed_m_s": 10.0, "wind_from_deg": 0.0})  # a northerly
    w = wind(sc)
    assert np.allclose(w, [0.0, -10.0, 0.0])
    east, south, north = ([[0, 0, 0], [1, 0, 0]], [[0, 0, 0], [0, -1, 0]], [[0, 0, 0], [0, 1, 0]])
    assert ground_from_air(np.array(east, float), 20.0, w)[0] == pytest.approx(np.sqrt(300.0))  # crabbing
    assert ground_from_air(np.array(south, float), 20.0, w)[0] == pytest.approx(30.0)  # downwind
    assert ground_from_air(np.array(north, float), 20.0, w)[0] == pytest.approx(10.0)  # into the wind
    assert np.isnan(ground_from_air(np.array(east, float), 8.0, w)[0])  # the crosswind beats the airspeed


def test_a_final_approach_is_moved_clear_of_a_neighbours_goal(missions_dir):
    # paper scenario 2: goals (20, 19.8) and (19.8, 19.8) exactly d = 200 m apart on the airspace's east edge
    sc = planner.load_scenario(Path(missions_dir) / "paper_scenario2.toml")
    space = Space(sc)
    v = sc.vehicles[0]
    e = vehicle_ends(space, v)
    others = np.array([w.goal_km for w in sc.vehicles[1:]], float)
    planned = np.asarray(PlanResult.load(Path(missions_dir) / "paper_scenario2" / "plan.json").vehicles[0].path_km)
    assert np.allclose(planned[-2][0], 20.0)  # the plan's own approach fix, on the edge
    path = split_long(np.delete(planned, -2, axis=0), sc.constraints.max_segment_km)  # straight in from the fix before
    assert checker.check_path(sc, v, path) == []
    d = sc.constraints.final_safe_distance_km
    assert not tail_clear(path, e, others, tail_km(sc, v), d - 1e-6)  # from the south-west it cuts UAV 2's goal
    q = clear_approach(space, sc, v, e, path, others)
    assert tail_clear(q, e, others, tail_km(sc, v), d - 1e-6)
    assert np.allclose(q[-1], v.goal_km) and np.allclose(q[-2][0], 20.0)  # in along the east edge
    assert checker.check_path(sc, v, q) == []


def test_export_writes_the_airspeed_and_refuses_speed_changes(missions_dir):
    from gcs.dialect import MAV
    from gcs.mission.build import MissionError, build_mission

    sc = planner.load_scenario(Path(missions_dir) / "paper_scenario2.toml")
    plan = PlanResult.load(Path(missions_dir) / "paper_scenario2" / "plan.json")
    vp = plan.vehicles[0]
    items = build_mission(vp, sc.vehicle(vp.sysid), sc).items
    speeds = [it.param2 for it in items if it.command == MAV.MAV_CMD_DO_CHANGE_SPEED]
    assert speeds == [pytest.approx(float(np.median(vp.leg_airspeed_m_s[1:])), abs=1e-3)]
    air = np.array(vp.leg_airspeed_m_s)
    air[len(air) // 2:] += 3.0
    changed = dataclasses.replace(vp, leg_airspeed_m_s=tuple(air))
    with pytest.raises(MissionError, match=r'changes its speed between legs.*speeds = "one"'):
        build_mission(changed, sc.vehicle(vp.sysid), sc)

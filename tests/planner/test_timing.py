"""Separation in time: a crossing resolved by a start delay, the closest alternative when no
common arrival keeps d_ss(t), and corners re-routed.  Verdicts by bench/oracle/checker.py (its
own geometry and its own continuous-time separation with the holds), not by planner code."""

import numpy as np
import pytest

import planner
from planner.paths.corners import merge_short_legs, reroute_corner
from planner.problem.geometry import turn_angles_deg
from planner.problem.space import Space
from planner.problem.vehicle import vehicle_ends, vehicle_space

from bench.oracle import checker  # noqa: E402


def crossing(vmin=14.0, vmax=28.0, repairs=10):
    """Two UAVs whose straight lines cross in the middle at the same time (equal lengths), under
    a ceiling too low to pass 500 m apart vertically."""
    return planner.scenario_from_dict({
        "name": "cross", "origin": {"lat_deg": 0.0, "lon_deg": 0.0, "alt_m": 0.0},
        "airspace": {"x_km": [0.0, 8.0], "y_km": [0.0, 8.0], "z_max_km": 0.6},
        "terrain": {"kind": "peaks", "peaks": [{"x_km": 4.0, "y_km": 4.0, "height_km": 0.05, "sx_km": 1.0, "sy_km": 1.0}]},
        "constraints": {"clearance_km": 0.1, "max_turn_deg": 60.0, "max_segment_km": 2.0,
                        "safe_distance_km": 0.5, "final_safe_distance_km": 0.2},
        "algorithm": {"ants": 6, "iterations": 8, "grid_km": 1.0, "grid_z_km": 0.2, "seed": 1, "max_repairs": repairs},
        "vehicle": [
            {"sysid": 1, "start_km": [0.5, 0.5, 0.4], "goal_km": [7.5, 7.5, 0.4], "cruise_speed_m_s": 20.0,
             "min_speed_m_s": vmin, "max_speed_m_s": vmax},
            {"sysid": 2, "start_km": [0.5, 7.5, 0.4], "goal_km": [7.5, 0.5, 0.4], "cruise_speed_m_s": 20.0,
             "min_speed_m_s": vmin, "max_speed_m_s": vmax}]})


def oracle_separation(sc, r, delays=None):
    paths, speeds, own_delays, holds = checker.plan_motion(sc, r)[0]  # the oracle's own time model
    return checker.separation(sc, paths, speeds, own_delays if delays is None else delays, holds)


def test_crossing_is_resolved_by_a_start_delay_not_a_longer_path():
    sc = crossing()
    r = planner.plan(sc)
    assert r.success, r.message
    assert checker.check_plan(sc, r) == []  # feasible, separation with the holds included
    for vp in r.vehicles:
        assert vp.length_km == pytest.approx(vp.straight_km, rel=1e-3)  # both fly their straight line
    assert max(v.start_delay_s for v in r.vehicles) > 0 and "start delays" in r.message
    arr = [v.arrival_s for v in r.vehicles]
    assert max(arr) - min(arr) < 1e-6  # still a common arrival
    # the delay is what keeps them apart: flown without it, at equal-arrival speeds, they meet at the crossing
    T = max(arr)
    assert checker.separation(sc, [v.path_km for v in r.vehicles], [1000 * v.length_km / T for v in r.vehicles])[2]
    # plan.json keeps the timing
    back = planner.PlanResult.from_dict(r.to_dict())
    assert [v.start_delay_s for v in back.vehicles] == [v.start_delay_s for v in r.vehicles]
    assert [v.hold_vertex for v in back.vehicles] == [v.hold_vertex for v in r.vehicles]


def test_plan_json_refuses_a_bad_start_delay():
    r = planner.plan(crossing())
    d = r.to_dict()
    d["vehicles"][0]["start_delay_s"] = -3
    with pytest.raises(ValueError, match="start_delay_s"):
        planner.PlanResult.from_dict(d)
    d["vehicles"][0]["start_delay_s"] = 0.0
    d["vehicles"][0]["hold_vertex"] = 99
    with pytest.raises(ValueError, match="hold_vertex"):
        planner.PlanResult.from_dict(d)


def test_no_common_arrival_names_why_and_offers_the_closest_feasible_spread():
    # speeds pinned to 20 m/s and no re-plans: no start delay fits inside a common arrival
    sc = crossing(vmin=19.99, vmax=20.01, repairs=0)
    r = planner.plan(sc)
    assert not r.success
    assert "no cooperative plan with a common arrival" in r.message
    assert "UAV 1 and UAV 2" in r.message and "d_ss requires 500.0 m" in r.message
    assert "closest feasible alternative: arrivals spread over" in r.message
    # the failed plan carries the alternative's timing: the oracle finds it feasible
    assert oracle_separation(sc, r)[2] == []
    assert checker.check_plan(sc, r) == []
    arr = [v.arrival_s for v in r.vehicles]
    assert r.arrival_spread_s == pytest.approx(max(arr) - min(arr)) and r.arrival_spread_s > 0
    assert f"{r.arrival_spread_s:.0f} s" in r.message


def open_space():
    sc = crossing()
    return vehicle_space(Space(sc), vehicle_ends(Space(sc), sc.vehicles[0]))


def test_a_sharp_corner_is_rerouted_within_the_turn_limit():
    sp = open_space()
    p = np.array([[1.0, 3.0, 0.4], [5.0, 3.0, 0.4], [4.3, 7.0, 0.4]])
    assert turn_angles_deg(p)[0] > 95
    q = reroute_corner(sp, p, 1, 60.0, min_leg_km=0.3)
    assert q is not None
    assert np.allclose(q[0], p[0]) and np.allclose(q[-1], p[-1])
    assert sp.segments_ok(q[:-1], q[1:]).all()
    assert turn_angles_deg(q).max() <= 60.0 + 1e-6  # the detour vertex turns within the limit


def test_short_leg_is_merged_when_the_joined_leg_is_free():
    sp = open_space()
    p = np.array([[1.0, 1.0, 0.4], [3.0, 1.0, 0.4], [3.05, 1.05, 0.4], [6.0, 2.0, 0.4]])
    q = merge_short_legs(sp, p, 0.3, 60.0)
    assert len(q) == 3 and np.allclose(q[0], p[0]) and np.allclose(q[-1], p[-1])
    assert np.linalg.norm(np.diff(q, axis=0), axis=1).min() >= 0.3

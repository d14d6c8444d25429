"""Head-on pairs: separation by a shallow bow where they meet, not by a detour.  Verdicts by
bench/oracle/checker.py (its own geometry and continuous-time separation with the holds)."""

import numpy as np
import pytest

import planner
from planner.problem.geometry import arc_lengths_km
from planner.separation.bow import tent, tent_breaks

from bench.oracle import checker  # noqa: E402


def head_on(z_max_km=1.0, pairs=1, z_km=0.5):
    """UAVs with swapped goals on one line (and, with pairs=2, a second pair on the crossing
    line): on one line they meet at any timing, so the schedule alone cannot separate them."""
    veh = [((0.5, 4.0, z_km), (11.5, 4.0, z_km)), ((11.5, 4.0, z_km), (0.5, 4.0, z_km))]
    if pairs == 2:
        veh += [((6.0, 0.5, z_km), (6.0, 7.5, z_km)), ((6.0, 7.5, z_km), (6.0, 0.5, z_km))]
    return planner.scenario_from_dict({
        "name": "headon", "origin": {"lat_deg": 0.0, "lon_deg": 0.0, "alt_m": 0.0},
        "airspace": {"x_km": [0.0, 12.0], "y_km": [0.0, 8.0], "z_max_km": z_max_km},
        "terrain": {"kind": "peaks", "peaks": [{"x_km": 6.0, "y_km": 4.0, "height_km": 0.05, "sx_km": 1.0, "sy_km": 1.0}]},
        "constraints": {"clearance_km": 0.1, "max_turn_deg": 60.0, "max_segment_km": 2.0,
                        "safe_distance_km": 0.5, "final_safe_distance_km": 0.2},
        "algorithm": {"ants": 6, "iterations": 8, "grid_km": 1.0, "grid_z_km": 0.2, "seed": 1},
        "vehicle": [{"sysid": k + 1, "start_km": list(s), "goal_km": list(g), "cruise_speed_m_s": 20.0,
                     "min_speed_m_s": 14.0, "max_speed_m_s": 28.0} for k, (s, g) in enumerate(veh)]})


@pytest.mark.parametrize("pairs", [1, 2])
def test_head_on_pairs_separate_for_a_fraction_of_a_percent(pairs):
    sc = head_on(pairs=pairs)
    r = planner.plan(sc)
    assert r.success, r.message
    assert checker.check_plan(sc, r) == []  # feasible, d_ss(t) kept with the holds
    total = sum(v.length_km for v in r.vehicles)
    straight = sum(v.straight_km for v in r.vehicles)
    # the repairs before the bow (altitude offset, vertex pushes, a re-plan around the other)
    # cost 0.4 % (one pair) and 1.3 % (two pairs) here; the bow 0.11 % and 0.17 %
    assert total <= 1.0025 * straight, [round(v.length_km / v.straight_km, 4) for v in r.vehicles]


def test_planes_taking_off_from_the_ground_bow_within_their_climb_and_descent_limits():
    # their paths climb out and descend at the limits: a vertical bow next to those legs is refused
    sc = head_on(pairs=2, z_km=0.0)
    r = planner.plan(sc)
    assert r.success, r.message
    assert checker.check_plan(sc, r) == []


def test_tent_moves_only_inside_its_base_and_the_apex_by_the_offset():
    p = np.array([[0.0, 0.0, 0.5], [4.0, 0.0, 0.5], [8.0, 0.0, 0.5], [12.0, 0.0, 0.5]])
    s = arc_lengths_km(p)
    br = tent_breaks(s, 1.0, 11.0, 6.0, 3.0)
    assert br == (3.0, 6.0, 9.0)
    q = tent(p, s, br, np.array([0.0, 0.4, 0.0]))
    assert np.allclose(q[0], p[0]) and np.allclose(q[-1], p[-1])
    apex = q[np.argmin(np.abs(q[:, 0] - 6.0))]
    assert np.allclose(apex, [6.0, 0.4, 0.5])
    outside = (q[:, 0] <= 3.0) | (q[:, 0] >= 9.0)
    assert np.allclose(q[outside, 1], 0.0)
    assert np.allclose(q[:, 2], 0.5)  # a lateral offset keeps the altitude
    # a break point near a vertex moves onto it (no leg too short for its turns)
    assert tent_breaks(s, 1.0, 11.0, 4.2, 3.0)[1] == 4.0

"""The schedule margin of a pair (planner.separation.slip) against a brute-force search over both
vehicles' times, and the wind model (planner.wind, planner.separation.legs) against its definition."""

import math

import numpy as np
import pytest

import planner
from planner.separation.legs import leg_speeds, mission_lower_bound_s
from planner.separation.slip import pair_slip, trajectory
from planner.wind import airspeed_m_s, ground_speed_m_s, wind_vector_m_s


def brute_slip(A, B, t_lm, D, d, step=0.25):
    """The least |t_a - t_b| with |X_a(t_a) - X_b(t_b)| < d_ss(min(t_a, t_b)), on a time grid."""
    g = np.arange(-40.0, max(A[0][-1], B[0][-1]) + 40.0, step)

    def pos(tr):
        return np.stack([np.interp(g, tr[0], tr[1][:, k]) for k in range(3)], -1)

    dist = np.linalg.norm(pos(A)[:, None] - pos(B)[None], axis=2)
    need = np.where(np.minimum(g[:, None], g[None, :]) <= t_lm, D, d)
    bad = dist < need - 1e-6
    return np.abs(g[:, None] - g[None, :])[bad].min() if bad.any() else math.inf


def test_slip_of_random_pairs_matches_a_brute_force_search():
    rng = np.random.default_rng(4)
    for _ in range(12):
        pa = np.cumsum(rng.normal(0, 1.5, (5, 3)) * [1, 1, 0.1], axis=0)
        pb = np.cumsum(rng.normal(0, 1.5, (5, 3)) * [1, 1, 0.1], axis=0)
        A = trajectory(pa, rng.uniform(15, 30, 4), float(rng.integers(0, 60)), int(rng.integers(0, 2)))
        B = trajectory(pb, rng.uniform(15, 30, 4), float(rng.integers(0, 60)), int(rng.integers(0, 2)))
        t_lm = 0.85 * max(A[0][-1], B[0][-1])
        slip = pair_slip(A, B, t_lm, 1.0, 0.2)[0]
        want = brute_slip(A, B, t_lm, 1.0, 0.2)
        # the grid can only find a conflict farther from the diagonal than the exact one
        assert (math.isinf(slip) and math.isinf(want)) or slip - 1e-6 <= want <= slip + 0.5


def test_slip_of_a_right_angle_crossing_is_the_time_gap_less_the_distance_d_takes():
    # a flies east through the origin at t = 100 s, b north through it at t = 300 s, both 20 m/s:
    # with b shifted by s they pass 200 - s s apart; they are D = 1 km apart at the closest
    # approach when 0.02 (200 - s) / sqrt(2) = 1, i.e. s = 200 - 50 sqrt(2)
    A = trajectory(np.array([[-2.0, 0, 0.5], [2.0, 0, 0.5]]), 20.0)
    B = trajectory(np.array([[0, -6.0, 0.5], [0, 2.0, 0.5]]), 20.0)
    slip, ta, tb = pair_slip(A, B, 1e9, 1.0, 0.2)
    assert slip == pytest.approx(200.0 - 50.0 * math.sqrt(2.0), abs=1e-3)
    assert tb - ta == pytest.approx(slip, abs=1e-3)
    # far apart everywhere: separated in space, no slip breaks them
    C = trajectory(np.array([[-2.0, 5.0, 0.5], [2.0, 5.0, 0.5]]), 20.0)
    assert math.isinf(pair_slip(A, C, 1e9, 1.0, 0.2)[0])


def test_ground_speed_flies_the_airspeed_through_the_wind():
    w = wind_vector_m_s(8.0, 270.0)  # from the west: blows east
    assert w == pytest.approx([8.0, 0.0, 0.0])
    dirs = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [1.0, 1.0, 0.1]])
    g = ground_speed_m_s(20.0, dirs, w)
    assert g[:3] == pytest.approx([28.0, 12.0, math.sqrt(20.0**2 - 8.0**2)])
    assert airspeed_m_s(g, dirs, w) == pytest.approx([20.0] * 4)  # |G e - w| = A
    assert np.isnan(ground_speed_m_s(7.0, [[0, 1.0, 0]], w)[0])  # crosswind beyond the airspeed


def test_legs_in_wind_plane_and_copter_limits_and_refusal(missions_dir):
    sc = planner.load_scenario(f"{missions_dir}/paper_scenario2.toml")
    path = np.array([[0, 0, 0], [0, 0, 0.1], [5.0, 0, 0.1], [0, 0, 0.1]])
    east = sc.replace(environment={"wind_speed_m_s": 8.0, "wind_from_deg": 270.0})
    legs = leg_speeds(east, sc.vehicles[0], path)
    assert legs.why == ""
    assert legs.lo == pytest.approx([14.0, 22.0, 6.0]) and legs.hi == pytest.approx([28.0, 36.0, 20.0])
    assert legs.command(legs.ground(20.0)) == pytest.approx([20.0] * 3)  # a plane commands its airspeed
    # the lower bound: the longest straight line at top ground speed in that wind
    assert mission_lower_bound_s(sc) == pytest.approx(
        max(1000 * math.dist(v.start_km, v.goal_km) / v.max_speed_m_s for v in sc.vehicles))
    gale = sc.replace(environment={"wind_speed_m_s": 25.0, "wind_from_deg": 270.0, "gust_m_s": 4.0})
    why = leg_speeds(gale, sc.vehicles[0], path).why
    assert why.startswith("leg 2 (heading 270 deg) cannot be flown in the wind (25 m/s from 270 deg gusting 29)")
    assert "max_speed_m_s" in why
    copter = planner.load_scenario(f"{missions_dir}/paper_scenario2_copter.toml").vehicles[0]
    breeze = sc.replace(environment={"wind_speed_m_s": 5.0, "wind_from_deg": 270.0})
    c = leg_speeds(breeze, copter, path)  # ground speed commanded; no faster than its top speed through the air
    assert c.hi[1] == pytest.approx(copter.max_speed_m_s) and c.hi[2] == pytest.approx(copter.max_speed_m_s - 5.0)
    assert "lower min_speed_m_s" in leg_speeds(east, copter, path).why  # 8 m/s against a 10 m/s copter: 2 < 4

"""Scenario loading and validation: one clear line naming the key and the valid range."""
import os

import numpy as np
import pytest

import planner
from planner import ScenarioError, load_scenario




@pytest.mark.parametrize("name", ["paper_scenario1.toml", "paper_scenario2.toml", "low_ceiling.toml"])
def test_shipped_scenarios_load(missions_dir, name):
    s = load_scenario(os.path.join(missions_dir, name))
    assert s.airspace.x_km == (0.0, 20.0)
    assert s.algorithm.ants == 10 and s.algorithm.iterations == 25
    assert s.algorithm.alpha == 2 and s.algorithm.beta == 3 and s.algorithm.rho == 0.75
    assert s.algorithm.tau_min == 0.1 and s.algorithm.tau_max == 1.0 and s.algorithm.q == 10
    assert len(s.terrain.peaks) == 5


def test_low_ceiling_is_below_every_peak(missions_dir):
    s = load_scenario(os.path.join(missions_dir, "low_ceiling.toml"))
    assert all(p.height_km > s.airspace.z_max_km for p in s.terrain.peaks)
    assert [v.sysid for v in s.vehicles] == [1, 2, 3]


def test_paper_terrain_matches_table1(missions_dir):
    t = load_scenario(os.path.join(missions_dir, "paper_scenario1.toml")).terrain
    # at peak 3's centre the other peaks add almost nothing
    assert t.height_km(11.5, 9.0) == pytest.approx(1.5, abs=1e-3)
    assert t.height_km(np.array([5.0, 16.0]), np.array([16.0, 4.0])) == pytest.approx([1.2, 0.7098], abs=0.015)  # neighbours add ~10 m at peak 1


def _write(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return str(p)


def _err(tmp_path, text):
    with pytest.raises(ScenarioError) as e:
        load_scenario(_write(tmp_path, text))
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def test_small_loads(tmp_path, small_toml):
    s = load_scenario(_write(tmp_path, small_toml()))
    assert s.vehicles[0].goal_km == (6.0, 6.0, 0.5)


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(str(tmp_path / "nope.toml"))


def test_bad_toml_names_line(tmp_path):
    assert "line" in _err(tmp_path, "name = \n")


def test_missing_key(tmp_path, small_toml):
    msg = _err(tmp_path, small_toml().replace("z_max_km = 1.0", ""))
    assert "[airspace] z_max_km" in msg and "missing" in msg


def test_wrong_type(tmp_path, small_toml):
    msg = _err(tmp_path, small_toml().replace("ants = 6", 'ants = "six"'))
    assert "[algorithm] ants" in msg and "integer" in msg


def test_out_of_range_names_range(tmp_path, small_toml):
    msg = _err(tmp_path, small_toml().replace("rho = 0.75", "").replace("ants = 6", "ants = 6\nrho = 1.5"))
    assert "[algorithm] rho" in msg and "(0, 1]" in msg


def test_unknown_algorithm(tmp_path, small_toml):
    msg = _err(tmp_path, small_toml().replace('name = "mmaco-de"', 'name = "pso"'))
    assert "'mmaco-de'" in msg and "'aco'" in msg


def test_start_under_terrain(tmp_path, small_toml):
    msg = _err(tmp_path, small_toml().replace("start_km = [0.0, 0.0, 0.0]", "start_km = [3.0, 3.0, 0.3]"))
    assert "start_km" in msg and "under the terrain" in msg


def test_start_a_metre_under_is_accepted(tmp_path, small_toml):
    # terrain at (3, 3) is 0.6 km; 0.5 m under is rounding, 1 m is the limit
    text = small_toml().replace("start_km = [0.0, 0.0, 0.0]", "start_km = [3.0, 3.0, 0.5995]")
    s = load_scenario(_write(tmp_path, text))
    assert s.vehicles[0].start_km[2] == 0.5995


def test_goal_above_ceiling(tmp_path, small_toml):
    msg = _err(tmp_path, small_toml().replace("goal_km = [6.0, 6.0, 0.5]", "goal_km = [6.0, 6.0, 1.5]"))
    assert "goal_km" in msg and "z_max_km" in msg


def test_goal_outside_airspace(tmp_path, small_toml):
    msg = _err(tmp_path, small_toml().replace("goal_km = [6.0, 6.0, 0.5]", "goal_km = [7.0, 6.0, 0.5]"))
    assert "outside the airspace" in msg


def test_speed_order(tmp_path, small_toml):
    msg = _err(tmp_path, small_toml().replace("cruise_speed_m_s = 20.0", "cruise_speed_m_s = 40.0"))
    assert "cruise_speed_m_s" in msg and "[14.0, 28.0]" in msg


def test_duplicate_sysid(tmp_path, small_toml):
    extra = """[[vehicle]]
sysid = 1
start_km = [0.0, 6.0, 0.0]
goal_km = [6.0, 0.0, 0.5]
cruise_speed_m_s = 20.0
min_speed_m_s = 14.0
max_speed_m_s = 28.0"""
    assert "unique" in _err(tmp_path, small_toml(extra))


def test_px4_terrain_frame_refused(tmp_path, small_toml):
    msg = _err(tmp_path, small_toml('[mission]\nfirmware = "px4"\nframe = "terrain"'))
    assert "PX4" in msg and "[mission] frame" in msg


def test_grid_terrain_npy(tmp_path, small_toml):
    h = np.zeros((61, 61))
    h[30, 30] = 600.0  # one spike of 600 m
    np.save(tmp_path / "dem.npy", h)
    text = small_toml().replace(
        'kind = "peaks"\npeaks = [ { x_km = 3.0, y_km = 3.0, height_km = 0.6, sx_km = 1.0, sy_km = 1.0 } ]',
        'kind = "grid"\nfile = "dem.npy"\ncell_km = 0.1\nunits = "m"',
    )
    s = load_scenario(_write(tmp_path, text))
    assert s.terrain.height_km(3.0, 3.0) == pytest.approx(0.6)
    assert s.terrain.height_km(3.05, 3.0) == pytest.approx(0.3)  # bilinear
    assert s.terrain.height_km(0.0, 0.0) == 0.0


def test_grid_origin_too_large_for_its_cells_is_a_scenario_error(tmp_path, small_toml):
    """origin_km = [1e300, 0] made the cells' coordinates coincide: scipy's ValueError reached the user."""
    np.save(tmp_path / "dem.npy", np.zeros((61, 61)))
    text = small_toml().replace(
        'kind = "peaks"\npeaks = [ { x_km = 3.0, y_km = 3.0, height_km = 0.6, sx_km = 1.0, sy_km = 1.0 } ]',
        'kind = "grid"\nfile = "dem.npy"\ncell_km = 0.1\norigin_km = [1e300, 0.0]',
    )
    assert _err(tmp_path, text).endswith("[terrain] origin_km = [1e+300, 0.0] is too large for cell_km = 0.1: "
                                         "the grid's cells would have the same coordinates")


def test_grid_terrain_hgt(tmp_path, small_toml):
    # a synthetic SRTM tile S36E149 (1201 x 1201) covering the origin at CMAC
    n = 1201
    lat = -35.0 - np.arange(n) / (n - 1)  # row 0 is the north edge (-35)
    h = np.tile(((lat + 36.0) * 1000.0)[:, None], (1, n)).astype(">i2")  # height grows northwards
    h.tofile(tmp_path / "S36E149.hgt")
    text = small_toml().replace(
        'kind = "peaks"\npeaks = [ { x_km = 3.0, y_km = 3.0, height_km = 0.6, sx_km = 1.0, sy_km = 1.0 } ]',
        'kind = "grid"\nfile = "S36E149.hgt"\ncell_km = 0.1',
    ).replace("alt_m = 584.0", "alt_m = 636.0").replace("z_max_km = 1.0", "z_max_km = 1.5")
    s = load_scenario(_write(tmp_path, text))
    # origin latitude -35.363261 -> tile height (0.636739 * 1000) m ~ 636.7 m AMSL -> ~0.7 m above datum
    assert s.terrain.height_km(0.0, 0.0) == pytest.approx(0.0007, abs=0.002)
    # 1 km north is ~0.009 deg -> ~9 m higher
    assert s.terrain.height_km(0.0, 1.0) - s.terrain.height_km(0.0, 0.0) == pytest.approx(0.009, abs=0.002)


def test_hgt_wrong_name(tmp_path, small_toml):
    np.zeros(1201 * 1201, ">i2").tofile(tmp_path / "dem.hgt")
    text = small_toml().replace(
        'kind = "peaks"\npeaks = [ { x_km = 3.0, y_km = 3.0, height_km = 0.6, sx_km = 1.0, sy_km = 1.0 } ]',
        'kind = "grid"\nfile = "dem.hgt"',
    )
    assert "N47E008" in _err(tmp_path, text)


def test_vehicle_type_defaults_to_plane(tmp_path, small_toml):
    s = load_scenario(_write(tmp_path, small_toml()))
    assert s.vehicles[0].type == "plane"
    s = load_scenario(_write(tmp_path, small_toml('type = "copter"')))
    assert s.vehicles[0].type == "copter"


def test_vehicle_type_unknown_names_file_key_and_choices(tmp_path, small_toml):
    path = _write(tmp_path, small_toml('type = "heli"'))
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    assert str(e.value) == f"{path}: [[vehicle]] sysid 1 type: must be one of 'plane', 'copter', got 'heli'"
    assert "must be a string" in _err(tmp_path, small_toml("type = 2"))


def test_descent_limit_defaults_to_climb_limit(tmp_path, small_toml):
    v = load_scenario(_write(tmp_path, small_toml("max_climb_m_s = 3.0"))).vehicles[0]
    assert v.max_climb_m_s == 3.0 and v.max_descent_m_s == 3.0
    v = load_scenario(_write(tmp_path, small_toml("max_climb_m_s = 3.0\nmax_descent_m_s = 1.5"))).vehicles[0]
    assert v.max_descent_m_s == 1.5
    msg = _err(tmp_path, small_toml("max_descent_m_s = 0"))
    assert msg.endswith("[[vehicle]] sysid 1 max_descent_m_s = 0.0 is out of range (valid: [0.1, 50])")


def test_takeoff_pitch_range(tmp_path, small_toml):
    s = load_scenario(_write(tmp_path, small_toml()))
    assert s.mission.takeoff_pitch_deg == 15.0
    msg = _err(tmp_path, small_toml("[mission]\ntakeoff_pitch_deg = 60"))
    assert "[mission] takeoff_pitch_deg = 60.0 is out of range (valid: [0, 45])" in msg


def test_copter_scenario_is_the_paper_scenario_for_copters(missions_dir):
    paper = load_scenario(os.path.join(missions_dir, "paper_scenario2.toml"))
    cop = load_scenario(os.path.join(missions_dir, "paper_scenario2_copter.toml"))
    assert [v.type for v in paper.vehicles] == ["plane"] * 3 and [v.type for v in cop.vehicles] == ["copter"] * 3
    assert cop.terrain == paper.terrain and cop.constraints == paper.constraints
    assert cop.airspace == paper.airspace and cop.origin == paper.origin and cop.no_fly == paper.no_fly
    for a, b in zip(paper.vehicles, cop.vehicles):
        assert (a.sysid, a.start_km, a.goal_km) == (b.sysid, b.start_km, b.goal_km)
        # within a default ArduCopter: WPNAV_SPEED_UP 2.5, WPNAV_SPEED_DN 1.5 m/s, 10.3 m/s at ANGLE_MAX 30
        assert b.max_speed_m_s <= 10.0 and b.max_climb_m_s < 2.5 and b.max_descent_m_s < 1.5


def test_planner_keeps_the_descent_limit(missions_dir):
    """Every leg of the copter plan climbs and sinks within its own limit at the commanded speed
    (rise / run x speed, computed here from the path)."""
    sc = load_scenario(os.path.join(missions_dir, "paper_scenario2_copter.toml"))
    res = planner.plan(sc)
    assert res.success, res.message
    for vp in res.vehicles:
        v = sc.vehicle(vp.sysid)
        p = np.asarray(vp.path_km)
        d = np.diff(p, axis=0)
        run = np.hypot(d[:, 0], d[:, 1])
        flown = run > 1e-6  # the vertical take-off leg is flown at the climb rate itself
        rate = d[flown, 2] / run[flown] * vp.speed_m_s
        assert rate.max() <= v.max_climb_m_s + 1e-6
        assert -rate.min() <= v.max_descent_m_s + 1e-6


def test_check_path_names_the_descent_limit():
    from planner.problem.path_check import check_path
    from planner.problem.vehicle import Ends
    from planner.problem.space import Space

    sc = load_scenario(os.path.join(ROOT_MISSIONS, "paper_scenario2_copter.toml"))
    space = Space(sc)
    a, b = np.array([2.0, 18.0, 1.3]), np.array([3.0, 18.0, 1.1])  # 200 m down over 1 km
    ends = Ends(a, a, b, b, max_slope=0.22, max_descent_slope=0.13)
    why = check_path(space, sc, ends, np.array([a, b]))
    assert any("sinks at 11.3 deg; the vehicle's descent limit allows 7.4 deg" in w for w in why), why
    ends = Ends(b, b, a, a, max_slope=0.22, max_descent_slope=0.13)  # the same leg climbed: fine
    assert not any("climbs" in w for w in check_path(space, sc, ends, np.array([b, a])))


ROOT_MISSIONS = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "missions")


def test_goal_inside_a_no_fly_zone_is_a_scenario_error(tmp_path, small_toml):
    zone = "[[no_fly]]\nx_km = 6.0\ny_km = 5.8\nradius_km = 0.5\ntop_km = 0.8\n"
    msg = _err(tmp_path, small_toml(zone))
    assert msg.endswith("[[vehicle]] #1 (sysid 1) goal_km = [6, 6, 0.5] is inside [[no_fly]] #1 "
                        "(centre 6, 5.8 km, radius 0.5 km, top 0.8 km)")
    # above its top the goal is free
    load_scenario(_write(tmp_path, small_toml(zone.replace("top_km = 0.8", "top_km = 0.4"))))


def test_loiter_radius_has_an_upper_bound(tmp_path, small_toml):
    msg = _err(tmp_path, small_toml("[mission]\nloiter_radius_m = 1e9\n"))
    assert "[mission] loiter_radius_m" in msg and "10000" in msg

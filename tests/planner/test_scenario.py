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

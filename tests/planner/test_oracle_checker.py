"""The independent checker (bench/oracle/checker.py) finds every kind of hand-made violation."""
import ast
import dataclasses
import os

import numpy as np
import pytest

import planner

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from bench.oracle import checker  # noqa: E402


def scenario(**over):
    doc = {
        "name": "oracle", "origin": {"lat_deg": 0.0, "lon_deg": 0.0, "alt_m": 0.0},
        "airspace": {"x_km": [0.0, 6.0], "y_km": [0.0, 6.0], "z_max_km": 1.0},
        "terrain": {"kind": "peaks", "peaks": [{"x_km": 3.0, "y_km": 3.0, "height_km": 0.6, "sx_km": 1.0, "sy_km": 1.0}]},
        "constraints": {"clearance_km": 0.1, "max_turn_deg": 60.0, "max_segment_km": 1.0,
                        "safe_distance_km": 0.5, "final_safe_distance_km": 0.2, "final_phase_fraction": 0.85},
        "no_fly": [{"x_km": 1.5, "y_km": 4.5, "radius_km": 0.5, "top_km": 0.8}],
        "vehicle": [
            {"sysid": 1, "start_km": [0.0, 1.0, 0.5], "goal_km": [6.0, 1.0, 0.5], "cruise_speed_m_s": 20.0,
             "min_speed_m_s": 12.0, "max_speed_m_s": 30.0},
            {"sysid": 2, "start_km": [6.0, 1.3, 0.5], "goal_km": [0.0, 1.3, 0.5], "cruise_speed_m_s": 20.0,
             "min_speed_m_s": 12.0, "max_speed_m_s": 30.0},
        ],
    }
    doc.update(over)
    return planner.scenario_from_dict(doc)


def line(a, b, k):
    """k + 1 points evenly from a to b (legs of |b - a| / k km)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a + (b - a) * np.linspace(0, 1, k + 1)[:, None]


def kinds(vs):
    return sorted({v.kind for v in vs})


def test_clean_path_passes():
    sc = scenario()
    assert checker.check_path(sc, sc.vehicles[0], line([0, 1, 0.5], [6, 1, 0.5], 6)) == []


def test_path_across_the_peak_is_found_at_the_peak():
    sc = scenario(vehicle=[{"sysid": 1, "start_km": [0.0, 3.0, 0.5], "goal_km": [6.0, 3.0, 0.5], "cruise_speed_m_s": 20.0,
                            "min_speed_m_s": 12.0, "max_speed_m_s": 30.0}])
    vs = checker.check_path(sc, sc.vehicles[0], line([0, 3, 0.5], [6, 3, 0.5], 6))
    assert kinds(vs) == ["clearance"]
    worst = max(vs, key=lambda v: v.amount)
    assert worst.amount == pytest.approx(0.6 + 0.1 - 0.5, abs=1e-6)  # 200 m under terrain + clearance at the top
    assert worst.index in (2, 3)  # the legs meeting at x = 3 km


def test_a_grazing_leg_between_samples_is_found_by_the_refine():
    # the leg's lowest clearance is 3 cm under the limit, 2.5 m from the nearest 5 m sample
    sc = scenario(terrain={"kind": "peaks", "peaks": [{"x_km": 3.0025, "y_km": 1.0, "height_km": 0.40003, "sx_km": 0.05, "sy_km": 0.05}]})
    vs = checker.check_path(sc, sc.vehicles[0], np.array([[0, 1, 0.5], [1, 1, 0.5], [2, 1, 0.5], [3, 1, 0.5], [3.0125, 1, 0.5], [4, 1, 0.5], [5, 1, 0.5], [6, 1, 0.5]]))
    assert kinds(vs) == ["clearance"] and vs[0].amount == pytest.approx(3e-5, abs=2e-6)


def test_ceiling_box_segment_and_slope():
    sc = scenario()
    v = sc.vehicles[0]
    up = np.array([[0, 1, 0.5], [1, 1, 0.5], [2, 1, 1.02], [3, 1, 0.5], [4, 1, 0.5], [5, 1, 0.5], [6, 1, 0.5]])
    assert "ceiling" in kinds(checker.check_path(sc, v, up))
    assert "slope" in kinds(checker.check_path(sc, v, up))  # 520 m up over 1.13 km at 30 m/s: 13.8 m/s > 5
    out = np.array([[0, 1, 0.5], [1, 0.5, 0.5], [2, -0.02, 0.5], [3, 0.5, 0.5], [4, 1, 0.5], [5, 1, 0.5], [6, 1, 0.5]])
    assert "box" in kinds(checker.check_path(sc, v, out))
    long = np.array([[0, 1, 0.5], [1.5, 1, 0.5], [2, 1, 0.5], [3, 1, 0.5], [4, 1, 0.5], [5, 1, 0.5], [6, 1, 0.5]])
    vs = checker.check_path(sc, v, long)
    assert kinds(vs) == ["segment"] and vs[0].index == 0


def test_cylinder_entered_by_a_chord_is_found_exactly():
    sc = scenario(vehicle=[{"sysid": 1, "start_km": [0.0, 4.001, 0.5], "goal_km": [3.0, 4.001, 0.5], "cruise_speed_m_s": 20.0,
                            "min_speed_m_s": 12.0, "max_speed_m_s": 30.0}])
    v = sc.vehicles[0]
    # y = 4.001: the middle leg's chord passes 499 m from the centre of a 500 m cylinder, 1 m deep,
    # and its ends (x = 1.0 and 2.0) are outside it
    p = line([0, 4.001, 0.5], [3, 4.001, 0.5], 3)
    vs = checker.check_path(sc, v, p)
    assert kinds(vs) == ["no_fly"] and vs[0].amount == pytest.approx(0.001, abs=1e-9)
    over = p.copy()
    over[:, 2] = 0.85  # above the cylinder's 0.8 km top: free
    high = dataclasses.replace(v, start_km=tuple(over[0]), goal_km=tuple(over[-1]))
    assert checker.check_path(sc, high, over) == []


def test_a_90_degree_turn_is_found():
    sc = scenario(vehicle=[{"sysid": 1, "start_km": [0.0, 1.0, 0.5], "goal_km": [1.0, 2.0, 0.5], "cruise_speed_m_s": 20.0,
                            "min_speed_m_s": 12.0, "max_speed_m_s": 30.0}])
    vs = checker.check_path(sc, sc.vehicles[0], np.array([[0, 1, 0.5], [1, 1, 0.5], [1, 2, 0.5]]))
    turn = [v for v in vs if v.kind == "turn"]
    assert len(turn) == 1 and turn[0].index == 1 and turn[0].amount == pytest.approx(30.0)


def test_take_off_leg_is_exempt_only_when_vertical():
    sc = scenario(vehicle=[{"sysid": 1, "start_km": [0.0, 1.0, 0.0], "goal_km": [6.0, 1.0, 0.5], "cruise_speed_m_s": 20.0,
                            "min_speed_m_s": 12.0, "max_speed_m_s": 30.0}])
    v = sc.vehicles[0]
    ok = np.vstack([[[0, 1, 0.0]], line([0, 1, 0.5], [6, 1, 0.5], 6)])
    assert checker.check_path(sc, v, ok) == []
    slanted = np.vstack([[[0, 1, 0.0]], line([0.5, 1, 0.5], [6, 1, 0.5], 6)])
    assert "clearance" in kinds(checker.check_path(sc, v, slanted))


def test_separation_breach_found_at_its_time():
    sc = scenario()
    a = line([0, 1, 0.5], [6, 1, 0.5], 6)
    b = line([6, 1.3, 0.5], [0, 1.3, 0.5], 6)
    dmin, margin, br = checker.separation(sc, [a, b], [20.0, 20.0])
    # head-on at 20 m/s each, 300 m apart laterally: closest at t = 6000 m / 40 m/s = 150 s
    assert dmin == pytest.approx(0.3, abs=1e-9)
    assert margin == pytest.approx(0.3 - 0.5, abs=1e-9)
    assert len(br) == 1 and br[0][:2] == (0, 1) and br[0][2] == pytest.approx(150.0, abs=1e-6)
    # slower second vehicle: the meeting moves to t = 6000 / 35 s
    _, _, br = checker.separation(sc, [a, b], [20.0, 15.0])
    assert br[0][2] == pytest.approx(6000 / 35, abs=1e-6)


def test_separation_uses_d_after_the_final_phase():
    sc = scenario()
    # converge to goals 300 m apart: closer than D = 500 m only in the last few % of the flight
    a = np.array([[0, 0.0, 0.5], [5, 0.0, 0.5], [6, 2.85, 0.5]])
    b = np.array([[0, 6.0, 0.5], [5, 6.0, 0.5], [6, 3.15, 0.5]])
    dmin, margin, br = checker.separation(sc, [a, b], [20.0, 20.0])
    assert dmin == pytest.approx(0.3, abs=1e-9) and br == [] and margin == pytest.approx(0.1, abs=1e-9)
    tight = sc.replace(constraints=dict(final_phase_fraction=1.0))
    assert checker.separation(tight, [a, b], [20.0, 20.0])[2]


def test_grid_terrain_is_bilinear_with_edges_held(tmp_path):
    h = np.array([[0.0, 0.1, 0.2], [0.3, 0.4, 0.5]])  # km, rows = y
    np.save(tmp_path / "g.npy", h)
    (tmp_path / "s.toml").write_text(
        'name = "g"\n[origin]\nlat_deg = 0.0\nlon_deg = 0.0\nalt_m = 0.0\n[airspace]\nx_km = [0.0, 2.0]\ny_km = [0.0, 1.0]\n'
        'z_max_km = 1.0\n[terrain]\nkind = "grid"\nfile = "g.npy"\ncell_km = 1.0\nunits = "km"\n[[vehicle]]\nsysid = 1\n'
        'start_km = [0.0, 0.0, 0.5]\ngoal_km = [2.0, 1.0, 0.8]\ncruise_speed_m_s = 20.0\nmin_speed_m_s = 12.0\nmax_speed_m_s = 30.0\n')
    sp = checker.FreeSpace(planner.load_scenario(tmp_path / "s.toml"))
    assert sp.ground(0.5, 0.5) == pytest.approx(0.2)
    assert sp.ground(1.75, 0.25) == pytest.approx(0.175 + 0.075)
    assert sp.ground(5.0, -3.0) == pytest.approx(0.2)  # outside: the edge value holds


def test_oracle_imports_nothing_from_planner():
    for name in os.listdir(os.path.join(ROOT, "bench", "oracle")):
        if name.endswith(".py"):
            tree = ast.parse(open(os.path.join(ROOT, "bench", "oracle", name)).read())
            mods = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
            mods += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
            assert not [m for m in mods if m.split(".")[0] == "planner"], name


def test_reference_goes_around_a_wall_and_is_verified():
    from bench.oracle.reference import reference

    # a no-fly wall up to the ceiling from y = 0 to 4.5 km at x = 3: the route must pass north of it
    sc = scenario(no_fly=[{"x_km": 3.0, "y_km": y, "radius_km": 0.3, "top_km": 1.0} for y in np.arange(0.0, 4.6, 0.3)],
                  terrain={"kind": "peaks", "peaks": [{"x_km": 3.0, "y_km": 3.0, "height_km": 0.0, "sx_km": 1.0, "sy_km": 1.0}]})
    v = sc.vehicles[0]
    r = reference(sc, v)
    assert r.violations == () and checker.check_path(sc, v, r.path_km, skip=("turn", "fillet")) == []
    # the taut route: tangent from (0, 1) to the last cylinder (centre (3, 4.5), r 0.3), 106.26 deg of
    # arc over its top, tangent down to (6, 1)
    d = np.hypot(3.0, 3.5)
    taut = 2 * np.sqrt(d**2 - 0.09) + 0.3 * (np.pi + 2 * np.arctan2(3.5, 3.0) - 2 * np.arccos(0.3 / d))
    assert taut <= r.length_km <= taut * 1.01  # 0.6 % over it: 0.5 km legs around a 0.3 km radius
    assert r.path_km[:, 1].max() > 4.5

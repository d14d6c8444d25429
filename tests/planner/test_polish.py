"""planner.paths.taut: the elastic band against the exact shortest path around a no-fly cylinder."""
import math

import numpy as np
import pytest

import planner
from planner.paths.flyable import FINE_LEVELS_KM, FINE_OMEGA, FINE_SWEEPS
from planner.paths.taut import merge_close, polish
from planner.problem.space import Space

CYL = "[[no_fly]]\nx_km = 3.0\ny_km = 3.0\nradius_km = 1.0\ntop_km = 1.0\n"  # up to the ceiling: no way over


def _length(p):
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _min_axis_distance(p):
    """The path's least horizontal distance (km) to the cylinder's axis, sampled every ~5 m."""
    s = np.concatenate([a + (b - a) * np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b - a) / 0.005)))[:, None]
                        for a, b in zip(p[:-1], p[1:])])
    return float(np.hypot(s[:, 0] - 3.0, s[:, 1] - 3.0).min())


@pytest.mark.parametrize("omega", [1.0, FINE_OMEGA])
def test_a_finer_level_pulls_the_band_onto_the_exact_shortest_path_round_a_cylinder(tmp_path, small_toml, omega):
    p = tmp_path / "cyl.toml"
    p.write_text(small_toml(CYL))
    space = Space(planner.load_scenario(str(p)))
    # from 2.5 km south of the axis to 2.5 km north, at 0.8 km (over the 0.6 km peak's clearance)
    start = np.array([[3.0, 0.5, 0.8], [4.5, 1.5, 0.8], [4.5, 4.5, 0.8], [3.0, 5.5, 0.8]])
    d, r = 2.5, 1.0
    exact = 2.0 * math.sqrt(d * d - r * r) + r * (math.pi - 2.0 * math.acos(r / d))  # tangents and the arc
    coarse = polish(space, start)
    fine = polish(space, coarse, levels=FINE_LEVELS_KM, sweeps=FINE_SWEEPS, omega=omega)
    for q in (coarse, fine):
        assert np.allclose(q[0], start[0]) and np.allclose(q[-1], start[-1])
        assert _min_axis_distance(q) >= r  # never through the zone
        assert _length(q) >= exact - 1e-9
    assert _length(coarse) <= _length(start)
    assert _length(fine) <= _length(coarse)
    # the 0.5 km band rests 0.6 % over the optimum; the finer level comes within 0.2 %
    assert _length(coarse) > 1.005 * exact
    assert _length(fine) <= 1.002 * exact, _length(fine) / exact


def test_short_legs_hugging_the_cylinder_are_merged_and_the_path_stays_free(tmp_path, small_toml):
    p = tmp_path / "cyl.toml"
    p.write_text(small_toml(CYL))
    space = Space(planner.load_scenario(str(p)))
    start = np.array([[3.0, 0.5, 0.8], [4.5, 1.5, 0.8], [4.5, 4.5, 0.8], [3.0, 5.5, 0.8]])
    tight = polish(space, start, levels=(1.0, 0.5, 0.25, 0.125))  # legs of 60-125 m along the arc
    legs = np.linalg.norm(np.diff(tight, axis=0), axis=1)
    assert legs.min() < 0.125
    merged = merge_close(space, tight, 0.2)
    assert np.allclose(merged[0], start[0]) and np.allclose(merged[-1], start[-1])
    assert np.linalg.norm(np.diff(merged, axis=0), axis=1).min() >= 0.2
    assert _min_axis_distance(merged) >= 1.0
    assert _length(merged) <= 1.01 * _length(tight)

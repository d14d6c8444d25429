"""planner.paths.corridors: the string-pulled ranking length and the corridor pool of a vehicle's own path."""
import os

import numpy as np

import planner
from planner.paths import corridors
from planner.paths.flyable import smooth_route
from planner.paths.own import own_path
from planner.problem.geometry import path_length_km
from planner.problem.setup import set_up
from planner.problem.space import Space
from planner.problem.vehicle import vehicle_ends, vehicle_space
from planner.search.stage import search

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _small(tmp_path, small_toml):
    p = tmp_path / "scenario.toml"
    p.write_text(small_toml())
    return planner.load_scenario(str(p))


def test_sight_length_pulls_a_free_zigzag_straight_and_not_through_the_peak(tmp_path, small_toml):
    sc = _small(tmp_path, small_toml)
    space = Space(sc)
    # high over everything: a zigzag of 7 points pulls to its chord
    zig = np.array([[0.5 + i * 0.8, 0.5 + i * 0.8 + (0.3 if i % 2 else -0.3), 0.9] for i in range(7)])
    chord = float(np.linalg.norm(zig[-1] - zig[0]))
    assert abs(corridors.sight_length_km(space, zig, stride=1) - chord) < 1e-9
    # low, around the 0.6 km peak at (3, 3): the chord through it is not in sight
    around = np.array([[1.0, 1.0, 0.3], [2.0, 4.5, 0.3], [3.0, 5.0, 0.3], [5.0, 5.0, 0.3]])
    assert not space.segments_ok(around[:1], around[-1:])[0]
    L = corridors.sight_length_km(space, around, stride=1)
    assert float(np.linalg.norm(around[-1] - around[0])) < L <= path_length_km(around) + 1e-9


def test_gate_compares_with_the_straight_legs(tmp_path, small_toml):
    sc = _small(tmp_path, small_toml)
    space = Space(sc)
    e = vehicle_ends(space, sc.vehicles[0])
    lb = corridors.lower_bound_km(e)
    assert lb >= float(np.linalg.norm(e.goal - e.start)) - 1e-9
    assert not corridors.worth_looking(e, lb * (1 + 0.5 * corridors.GATE))
    assert corridors.worth_looking(e, lb * (1 + 2 * corridors.GATE))


def test_pool_finds_the_shorter_corridor_of_dense_cross_seed_1():
    # seed 1: the colonies' best routes of UAV 2 smooth to 37.7 km (reference optimum 36.83 km,
    # bench/oracle/reference.py); the pool's corridor smooths within 1 % of it
    sc = planner.load_scenario(os.path.join(ROOT, "bench", "scenarios", "dense_cross_30x20.toml"))
    setup = set_up(sc, 1)
    col = search(setup)
    problem = setup.problem
    e = problem.ends[1]
    p, why, _ = own_path(problem, col, 1, setup.streams.pool)
    assert not why
    own = [c.best_route for c in col.colonies if c.vehicle == 1]
    vs = vehicle_space(problem.space, e)
    pool = corridors.pool_routes(col, 1, vs, e, np.random.default_rng(0), exclude=own)
    assert pool and all(not any(np.array_equal(r, o) for o in own) for _, r in pool)
    first = smooth_route(problem.space, sc, e, problem.lattice.pos[own[0]])[0]
    assert path_length_km(p) < path_length_km(first) - 0.3
    assert path_length_km(p) < 1.01 * 36.827


def test_ten_uavs_over_paper_terrain_plan_within_2_percent_of_the_optimum_each():
    # paper2_10uav seeds 4 and 7: UAV 8 flew 1.022 x its reference optimum (its colony's path north of
    # the 1.2 km peak, which the 0.5 km band left 0.5 % longer than a finer band does, and a pool
    # corridor low round the flank that met UAVs 7 and 9); the references are bench/oracle/reference.py's
    # (bench/results/hard_bench_issue9_final10.txt), the verdict the independent checker's
    from bench.oracle import checker

    # the lengths are this test's subject: planned to the second (schedule_tolerance_s = 0), as when the
    # references were measured; with the default 30 s margin ten goals 0.5 km apart on one edge do not plan
    sc = planner.load_scenario(os.path.join(ROOT, "bench", "scenarios", "paper2_10uav.toml")).replace(
        constraints={"schedule_tolerance_s": 0.0})
    ref = {1: 25.429, 2: 24.202, 3: 23.101, 4: 22.141, 5: 21.338, 6: 20.711, 7: 20.278, 8: 20.125, 9: 20.062,
           10: 20.177}
    for seed in (4, 7):
        r = planner.plan(sc, rng=seed)
        assert r.success, r.message
        assert not checker.check_plan(sc, r)
        worst = max(r.vehicles, key=lambda vp: vp.length_km / ref[vp.sysid])
        assert worst.length_km <= 1.02 * ref[worst.sysid], (seed, worst.sysid, worst.length_km / ref[worst.sysid])

"""plan(): constraints always kept, failures reported, same seed same plan, plan.json round trip."""
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import planner
from planner.problem.path_check import check_path
from planner.problem.space import Space
from planner.problem.vehicle import vehicle_ends
from planner.separation.schedule import equal_arrival_speeds

from bench.oracle import checker  # noqa: E402


@pytest.fixture(scope="module")
def scenario2():
    return planner.load_scenario(os.path.join(os.path.dirname(__file__), "..", "..", "missions", "paper_scenario2.toml"))


@pytest.fixture(scope="module")
def plan2(scenario2):
    return planner.plan(scenario2)


def dense_violations(sc, vp):
    """An independent check (bench/oracle/checker.py, no planner code): clearance every 5 m with a
    refine, ceiling, box, exact no-fly, eqs. 17-18, climb rate, turn-radius fit, the ends."""
    return [str(x) for x in checker.check_path(sc, sc.vehicle(vp.sysid), vp.path_km)]


def test_paper_scenario2_plans_cooperatively(scenario2, plan2):
    r = plan2
    assert r.success, r.message
    assert [v.sysid for v in r.vehicles] == [1, 2, 3]
    for vp in r.vehicles:
        assert dense_violations(scenario2, vp) == []
        assert vp.straight_km <= vp.length_km < 1.05 * vp.straight_km
        v = scenario2.vehicle(vp.sysid)
        assert v.min_speed_m_s <= vp.speed_m_s <= v.max_speed_m_s
        assert vp.start_delay_s >= 0 and vp.hold_vertex in (0, 1)
        assert vp.arrival_s == pytest.approx(vp.start_delay_s + vp.length_km * 1000 / vp.speed_m_s)
    arr = [v.arrival_s for v in r.vehicles]
    assert max(arr) - min(arr) < 1e-6  # equal arrival is within the speed limits here
    # separation d_ss(t) holds in continuous time, re-checked by the oracle (exact per linear piece)
    motion, problems = checker.plan_motion(scenario2, r)  # the oracle's own time model
    assert problems == []
    dmin, margin, breaches = checker.separation(scenario2, *motion)
    assert breaches == [] and margin >= -1e-5  # 1 cm slack
    # the planner samples every 0.25 s: its minimum is never below the exact one, and close to it
    assert dmin - 1e-9 <= r.min_separation_km <= dmin + 0.005
    assert r.best_sysid in (1, 2, 3)
    best = min(r.vehicles, key=lambda v: v.length_km / v.straight_km)
    assert r.best_sysid == best.sysid
    for sysid, h in r.history.items():
        assert len(h) >= scenario2.algorithm.iterations
        assert all(b <= a + 1e-9 for a, b in zip(h[: scenario2.algorithm.iterations], h[1 : scenario2.algorithm.iterations]))


def test_takeoff_leg_is_vertical_through_clearance(scenario2, plan2):
    p = plan2.vehicle(1).path_km
    assert np.allclose(p[0], [0, 0, 0])
    assert np.allclose(p[1][:2], [0, 0]) and p[1][2] == pytest.approx(0.1, abs=1e-3)


def test_same_seed_same_plan(scenario2, plan2):
    again = planner.plan(scenario2)
    for a, b in zip(plan2.vehicles, again.vehicles):
        np.testing.assert_array_equal(a.path_km, b.path_km)
    assert plan2.history == again.history
    gen = planner.plan(scenario2, rng=np.random.default_rng(scenario2.algorithm.seed))
    for a, b in zip(plan2.vehicles, gen.vehicles):
        np.testing.assert_array_equal(a.path_km, b.path_km)


def test_other_seed_other_search(scenario2, plan2):
    other = planner.plan(scenario2, rng=12345)
    assert other.history != plan2.history


def test_plan_json_round_trip(tmp_path, plan2):
    f = tmp_path / "plan.json"
    plan2.save(f)
    import json

    d = json.loads(f.read_text())
    for key in ("scenario", "best_sysid", "min_separation_km", "seconds", "vehicles"):
        assert key in d
    assert set(d["vehicles"][0]) >= {"sysid", "path_km", "length_km", "straight_km", "speed_m_s", "arrival_s"}
    back = planner.PlanResult.load(f)
    assert back.best_sysid == plan2.best_sysid and back.scenario == plan2.scenario
    for a, b in zip(plan2.vehicles, back.vehicles):
        np.testing.assert_array_equal(a.path_km, b.path_km)
        assert a.speed_m_s == b.speed_m_s


def test_plan_json_bad_file(tmp_path):
    f = tmp_path / "plan.json"
    f.write_text('{"scenario": "x"}')
    with pytest.raises(ValueError, match="not a plan of this tool: 'format' must be 'mmaco-gcs-plan'"):
        planner.PlanResult.load(f)


GOLDEN_PLAN = os.path.join(os.path.dirname(__file__), "..", "..", "missions", "paper_scenario2", "plan.json")


def _spoil_dup(d):
    d["vehicles"].append(dict(d["vehicles"][0]))


@pytest.mark.parametrize("spoil, expect", [
    (_spoil_dup, "vehicles[3]: 'sysid' 1 appears twice"),
    (lambda d: d.update(format="other"), "'format' must be 'mmaco-gcs-plan'"),
    (lambda d: d.update(version=2), "'version' 1"),
    (lambda d: d.update(success="yes"), "'success' must be true or false, got 'yes'"),
    (lambda d: d.pop("success"), "missing key 'success'"),
    (lambda d: d.update(history=[]), "'history' must be an object"),
    (lambda d: d.update(scenario=3), "'scenario' must be a string, got 3"),
    (lambda d: d["vehicles"][0].update(speed_m_s="fast"), "vehicles[0]: 'speed_m_s' must be a finite number"),
    (lambda d: d["vehicles"][0].update(sysid=True), "vehicles[0]: 'sysid' must be an integer in 1..255"),
    (lambda d: d.update(best_sysid=9), "'best_sysid' must be one of the vehicles' sysids"),
    (lambda d: d.update(seconds=-1), "'seconds' must be a finite number >= 0"),
])
def test_plan_json_every_key_checked(tmp_path, spoil, expect):
    import json

    d = json.loads(open(GOLDEN_PLAN).read())
    planner.PlanResult.from_dict(d)  # the shipped plan itself is fine
    spoil(d)
    f = tmp_path / "plan.json"
    f.write_text(json.dumps(d))
    with pytest.raises(ValueError) as e:
        planner.PlanResult.load(f)
    assert expect in str(e.value) and str(e.value).startswith(str(f)) and "\n" not in str(e.value)


@pytest.mark.parametrize("name", ["aco", "mmaco"])
def test_baselines_plan_scenario1(name):
    sc = planner.load_scenario(os.path.join(os.path.dirname(__file__), "..", "..", "missions", "paper_scenario1.toml"))
    r = planner.plan(sc.replace(algorithm=dict(name=name)))
    assert r.success, r.message
    assert dense_violations(sc, r.vehicles[0]) == []


def test_callback_sees_every_iteration_and_can_stop(tmp_path, small_toml):
    p = tmp_path / "s.toml"
    p.write_text(small_toml())
    sc = planner.load_scenario(p)
    seen = []
    r = planner.plan(sc, callback=lambda it, best: seen.append((it, dict(best))) or it == 2)
    assert [i for i, _ in seen] == [0, 1, 2]
    assert r.success and r.nit == 3


def test_no_fly_zone_is_avoided(tmp_path, small_toml):
    p = tmp_path / "s.toml"
    p.write_text(small_toml("[[no_fly]]\nx_km = 2.0\ny_km = 2.0\nradius_km = 0.8\ntop_km = 1.0"))
    sc = planner.load_scenario(p)
    r = planner.plan(sc)
    assert r.success, r.message
    assert dense_violations(sc, r.vehicles[0]) == []


def test_infeasible_goal_walled_in(tmp_path, small_toml):
    # a no-fly cylinder up to the ceiling just short of the goal in the corner (6, 6): the goal is
    # outside it (1.70 km from its centre, radius 1.65 km), but no route reaches it
    p = tmp_path / "s.toml"
    p.write_text(small_toml("[[no_fly]]\nx_km = 4.8\ny_km = 4.8\nradius_km = 1.65\ntop_km = 1.0"))
    sc = planner.load_scenario(p)
    r = planner.plan(sc)
    assert not r.success
    assert "UAV 1" in r.message and "goal" in r.message


def test_infeasible_ridge_above_ceiling(tmp_path, small_toml):
    # a ridge across the whole airspace, higher than the ceiling: no route exists
    p = tmp_path / "s.toml"
    p.write_text(small_toml().replace("height_km = 0.6, sx_km = 1.0, sy_km = 1.0", "height_km = 0.8, sx_km = 0.3, sy_km = 100.0")
                 .replace("goal_km = [6.0, 6.0, 0.5]", "goal_km = [6.0, 6.0, 0.3]").replace("z_max_km = 1.0", "z_max_km = 0.6"))
    sc = planner.load_scenario(p)
    r = planner.plan(sc)
    assert not r.success
    assert "no free route" in r.message and "UAV 1" in r.message


def test_tight_turn_limit_is_met_with_more_corners(tmp_path, small_toml):
    p = tmp_path / "s.toml"
    p.write_text(small_toml().replace("max_turn_deg = 60.0", "max_turn_deg = 10.0"))
    sc = planner.load_scenario(p)
    r = planner.plan(sc)
    assert r.success, r.message
    assert dense_violations(sc, r.vehicles[0]) == []


def test_equal_arrival_speed_spread_reported(scenario2):
    # one path far longer than the speed limits can absorb: the spread is minimised and reported
    short = np.array([[0, 0, 0], [10, 0, 0.0]])
    long = np.array([[0, 0, 0], [30, 0, 0.0]])
    sc = scenario2
    v, arr, spread = equal_arrival_speeds(sc, [short, long, short])
    assert v[1] == sc.vehicles[1].max_speed_m_s and v[0] == sc.vehicles[0].min_speed_m_s
    assert spread == pytest.approx(30000 / 28 - 10000 / 14)


peak = st.fixed_dictionaries({
    "x_km": st.floats(0.5, 5.5), "y_km": st.floats(0.5, 5.5), "height_km": st.floats(0.05, 1.0),
    "sx_km": st.floats(0.4, 2.0), "sy_km": st.floats(0.4, 2.0),
})


def _random_doc(peaks, seed, turn, zmax) -> dict:
    """Two UAVs crossing a 6 x 6 km box over random peaks, both at 0.8 km at start and goal."""
    return {
        "name": "random", "origin": {"lat_deg": 0.0, "lon_deg": 0.0, "alt_m": 0.0},
        "airspace": {"x_km": [0.0, 6.0], "y_km": [0.0, 6.0], "z_max_km": zmax},
        "terrain": {"kind": "peaks", "peaks": peaks},
        "constraints": {"clearance_km": 0.1, "max_turn_deg": turn, "max_segment_km": 1.0,
                        "safe_distance_km": 0.5, "final_safe_distance_km": 0.2},
        "algorithm": {"ants": 6, "iterations": 5, "grid_km": 0.5, "grid_z_km": 0.2, "seed": seed},
        "vehicle": [
            {"sysid": 1, "start_km": [0.0, 0.0, 0.8], "goal_km": [6.0, 6.0, 0.8], "cruise_speed_m_s": 20.0,
             "min_speed_m_s": 12.0, "max_speed_m_s": 30.0},
            {"sysid": 2, "start_km": [0.0, 6.0, 0.8], "goal_km": [6.0, 0.0, 0.8], "cruise_speed_m_s": 20.0,
             "min_speed_m_s": 12.0, "max_speed_m_s": 30.0},
        ],
    }


def straight_lines_free(sc) -> bool:
    """Feasible for certain, by the independent checker: each vehicle's straight start -> goal line
    (level at 0.8 km) keeps 20 m over terrain + clearance.  Straight lines need no turn; the two
    cross in the middle, which a start delay or a speed change resolves (D = 0.5 km, speeds 12-30
    m/s), so a plan exists."""
    space = checker.FreeSpace(sc)
    return all(space.leg_clearance_min(np.array(v.start_km), np.array(v.goal_km))[0] >= 0.02 for v in sc.vehicles)


def _plan_case(peaks, seed, turn, zmax) -> str:
    """One random scenario planned and checked; returns "rejected" (validation refused it, a start
    or goal inside a peak), "failed" (the plan failed, saying why; allowed only where the straight
    lines are not free) or "succeeded" (every path and the separation pass the independent checker
    and the planner's own final check)."""
    try:
        sc = planner.scenario_from_dict(_random_doc(peaks, seed, turn, zmax))
    except planner.ScenarioError:
        return "rejected"
    r = planner.plan(sc)
    if not r.success:
        assert r.message  # a failure always says why
        assert not straight_lines_free(sc), f"feasible (straight lines free) but failed: {r.message}"
        return "failed"
    space = Space(sc)
    for vp, v in zip(r.vehicles, sc.vehicles):
        assert dense_violations(sc, vp) == []
        assert check_path(space, sc, vehicle_ends(space, v), vp.path_km) == []
    assert checker.check_plan(sc, r) == []  # separation with the plan's start delays included
    return "succeeded" + (" (feasible)" if straight_lines_free(sc) else "")


PROPERTY_CASES = 30


def test_property_paths_keep_every_constraint():
    """Random terrains, seeds, turn limits and ceilings: every case counted; the certainly feasible
    ones must succeed, and enough cases must have been planned and checked end to end
    (derandomized: the same examples every run, so the counts cannot flake)."""
    counts: dict[str, int] = {}

    @settings(max_examples=PROPERTY_CASES, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))  # too_slow is a wall-clock check: flaky under load
    @given(peaks=st.lists(peak, min_size=1, max_size=4), seed=st.integers(0, 2**31),
           turn=st.sampled_from([45.0, 60.0, 90.0]), zmax=st.sampled_from([0.9, 1.2]))
    def case(peaks, seed, turn, zmax):
        k = _plan_case(peaks, seed, turn, zmax)
        counts[k] = counts.get(k, 0) + 1

    case()
    assert sum(counts.values()) == PROPERTY_CASES, counts
    ok = counts.get("succeeded", 0) + counts.get("succeeded (feasible)", 0)
    assert ok >= PROPERTY_CASES // 2, counts  # planned and checked by the independent checker
    assert counts.get("succeeded (feasible)", 0) >= PROPERTY_CASES // 6, counts

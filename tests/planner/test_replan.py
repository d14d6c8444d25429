"""planner.replan: threats that appear in flight (issue 10), checked by independent oracles:
bench/oracle/checker.py (clearance, ceiling, no-fly, segments, turns, climb, turn radius) and
bench/oracle/threats.py (dense space-time sampling of threats and separation; no planner code)."""
import dataclasses
import math
import os

import numpy as np
import pytest

import planner
from planner import ScenarioError, Threat, load_scenario, plan, replan, scenario_from_dict, state_on_plan

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from bench.oracle import checker  # noqa: E402
from bench.oracle import threats as oracle  # noqa: E402

PAPER2 = os.path.join(ROOT, "missions", "paper_scenario2.toml")
DYNAMIC = os.path.join(ROOT, "missions", "paper_scenario2_dynamic.toml")


@pytest.fixture(scope="module")
def paper2():
    sc = load_scenario(PAPER2)
    return sc, plan(sc)


def _timing(vp):
    return dict(delay_s=getattr(vp, "start_delay_s", 0.0), hold_vertex=getattr(vp, "hold_vertex", 0))


def _states(p, t, start=None):
    return {v.sysid: state_on_plan(p, v.sysid, t, (start or {}).get(v.sysid, 0.0)) for v in p.vehicles}


def _on_path(p, sysid, t):
    s = state_on_plan(p, sysid, t)
    return s.x_km, s.y_km


def _flights(res, old):
    """Every vehicle's flight as the oracle reads it: (path, start s, speed, delay, hold vertex)."""
    out = {}
    for vp in res.plan.vehicles:
        t0 = res.start_s[vp.sysid]
        tm = _timing(vp) if t0 == 0.0 else dict(delay_s=0.0, hold_vertex=0)
        out[vp.sysid] = (vp.path_km, t0, vp.speed_m_s, tm["delay_s"], tm["hold_vertex"])
    return out


def assert_replan_sound(sc, old, res, t, states, threats):
    """What a user relies on, by the oracles: new paths start at the state, keep the turn limit from
    the heading and every flight limit, stay out of every threat at every time they fly, keep
    separation with everyone; untouched vehicles are unchanged."""
    c = sc.constraints
    for vp in res.plan.vehicles:
        s = vp.sysid
        if s not in res.replanned and s not in res.holds:
            assert vp is old.vehicle(s), f"UAV {s} is untouched and must keep its mission"
            continue
        st = states[s]
        p = np.asarray(vp.path_km)
        assert np.allclose(p[0], [st.x_km, st.y_km, st.z_km], atol=1e-9), f"UAV {s}: new path does not start at the state"
        assert res.start_s[s] == t
        assert oracle.intrusions(p, t, vp.speed_m_s, threats) == [], f"UAV {s} flies into a threat"
        assert oracle.first_turn_deg(p, st.heading_rad) <= c.max_turn_deg + 1e-6
        v = sc.vehicle(s)
        assert v.min_speed_m_s - 1e-9 <= vp.speed_m_s <= v.max_speed_m_s + 1e-9
        if s in res.replanned:
            assert np.allclose(p[-1], v.goal_km)
            v1 = dataclasses.replace(v, start_km=tuple(p[0]))
            assert [str(x) for x in checker.check_path(sc, v1, p)] == []
    fl = _flights(res, old)
    T = max(res.arrival_abs_s.values())
    _, breaches = oracle.separation_breaches(fl, t, c.final_phase_fraction, c.safe_distance_km,
                                             c.final_safe_distance_km)
    assert breaches == [] or not res.success, f"separation broken but success reported: {breaches}"
    if res.success:
        assert breaches == []
        arr = [res.arrival_abs_s[s] for s in res.arrival_abs_s]
        assert max(arr) - min(arr) == pytest.approx(res.arrival_spread_s, abs=1e-3)
        assert max(arr) == pytest.approx(T)


# ------------------------------------------------------------------ threats at several places

CASES = {
    # name: (sysid whose path it sits on, t known, t on the path, radius km, speed km/s, until s)
    "static on UAV 1 early": (1, 200.0, 450.0, 0.8, 0.0, math.inf),
    "static on UAV 1 late": (1, 700.0, 950.0, 0.7, 0.0, math.inf),
    "static on UAV 2": (2, 500.0, 800.0, 0.8, 0.0, math.inf),
    "static on UAV 3": (3, 300.0, 600.0, 0.9, 0.0, math.inf),
    "moving across UAV 2": (2, 450.0, 750.0, 0.7, 0.007, math.inf),
    "moving across UAV 3, gone later": (3, 400.0, 700.0, 0.7, 0.005, 1000.0),
}


def _crossing(p0, sysid, known, t_hit, speed):
    """A velocity across the vehicle's course at t_hit and the centre at ``known`` that puts the
    threat on the vehicle at t_hit; of the two sides, the one farther from every vehicle at known."""
    s = state_on_plan(p0, sysid, t_hit)
    best = None
    for sgn in (1, -1):
        v = (-sgn * speed * math.sin(s.heading_rad), sgn * speed * math.cos(s.heading_rad))
        c = (s.x_km - v[0] * (t_hit - known), s.y_km - v[1] * (t_hit - known))
        near = min(math.hypot(c[0] - o.x_km, c[1] - o.y_km) for o in _states(p0, known).values())
        if best is None or near > best[0]:
            best = (near, c, v)
    return best[1], best[2]


@pytest.mark.parametrize("case", list(CASES))
def test_threat_on_a_path_is_avoided(paper2, case):
    sc, p0 = paper2
    sysid, known, t_hit, radius, speed, until = CASES[case]
    (x, y), vel = _crossing(p0, sysid, known, t_hit, speed)
    # the threat is where the vehicle will be at t_hit
    th = Threat(case, x, y, radius, 2.0, known, vel, until)
    vp = p0.vehicle(sysid)
    assert oracle.intrusions(vp.path_km, 0.0, vp.speed_m_s, [th], **_timing(vp)), "the case must touch the plan"
    states = _states(p0, known)
    assert all(math.hypot(s.x_km - x, s.y_km - y) > radius + 0.2 for s in states.values()), "no vehicle in it yet"
    res = replan(sc, p0, known, states, [th])
    assert sysid in res.replanned, res.message
    assert res.success, res.message
    assert res.touched[sysid] == case
    assert_replan_sound(sc, p0, res, known, states, [th])
    assert res.min_threat_distance_km > 0
    assert res.cpu_s > 0 and res.message


def test_two_threats_at_once(paper2):
    sc, p0 = paper2
    t = 400.0
    a = Threat("a", *_on_path(p0, 1, 700.0), 0.8, 2.0, t)
    b = Threat("b", *_on_path(p0, 3, 650.0), 0.8, 2.0, t)
    states = _states(p0, t)
    res = replan(sc, p0, t, states, [a, b])
    assert set(res.replanned) >= {1, 3} and res.success, res.message
    assert_replan_sound(sc, p0, res, t, states, [a, b])


def test_moving_threat_that_crosses_a_track_when_the_vehicle_is_elsewhere_changes_nothing(paper2):
    """Space-time, not space: the threat sweeps across UAV 1's track, but long after UAV 1 passed."""
    sc, p0 = paper2
    x, y = _on_path(p0, 1, 450.0)
    # crosses the point UAV 1 is at at t = 450 s, but at t = 1100 s (it moves 6 m/s west)
    th = Threat("late", x + 0.006 * 600.0, y, 0.5, 2.0, 500.0, (-0.006, 0.0))
    for vp in p0.vehicles:
        assert not oracle.intrusions(vp.path_km, 0.0, vp.speed_m_s, [th], margin_km=0.15, **_timing(vp))
    # the same cylinder, static, would be in the way
    assert oracle.intrusions(p0.vehicle(1).path_km, 0.0, p0.vehicle(1).speed_m_s,
                             [dataclasses.replace(th, x_km=x, velocity_km_s=(0.0, 0.0), known_s=0.0)],
                             **_timing(p0.vehicle(1)))
    res = replan(sc, p0, 500.0, _states(p0, 500.0), [th])
    assert res.replanned == () and res.success and res.holds == {}
    assert all(a is b for a, b in zip(res.plan.vehicles, p0.vehicles))


def test_a_threat_not_yet_known_is_ignored(paper2):
    sc, p0 = paper2
    th = Threat("future", *_on_path(p0, 1, 700.0), 0.8, 2.0, 600.0)
    res = replan(sc, p0, 400.0, _states(p0, 400.0), [th])
    assert res.replanned == () and "no threat is known" in res.message


def test_threat_covering_a_goal_gets_a_hold_outside_it(paper2):
    sc, p0 = paper2
    t = 600.0
    g = sc.vehicle(1).goal_km
    th = Threat("over the goal", g[0] - 0.3, g[1] - 0.3, 0.9, 2.0, t)
    states = _states(p0, t)
    res = replan(sc, p0, t, states, [th])
    assert not res.success
    assert 1 in res.holds and 1 not in res.replanned
    h = res.holds[1]
    assert "goal" in h.reason and "UAV 1 holds" in res.message
    # the loiter circle is outside the threat, and so is the leg that flies there
    assert oracle.loiter_clear_km(h.x_km, h.y_km, h.z_km, h.radius_km, [th], t) > 0
    vp = res.plan.vehicle(1)
    assert np.allclose(vp.path_km[-1], [h.x_km, h.y_km, h.z_km])
    assert oracle.intrusions(vp.path_km, t, vp.speed_m_s, [th]) == []
    assert oracle.first_turn_deg(vp.path_km, states[1].heading_rad) <= sc.constraints.max_turn_deg
    # the loiter circle is in free airspace, above terrain + clearance
    space = checker.FreeSpace(sc)
    ring = np.linspace(0, 2 * math.pi, 36)
    pts = np.stack([h.x_km + h.radius_km * np.cos(ring), h.y_km + h.radius_km * np.sin(ring), np.full(36, h.z_km)], 1)
    assert (space.margin(pts) >= 0).all()


def _job(sc, p0, t, states, threats):
    """The shared state of a re-plan at ``t`` (what planner.replan builds before its steps)."""
    from planner.replan.flights import remaining_flight, state_of
    from planner.replan.job import Job

    fl = {vp.sysid: remaining_flight(vp, state_of(states, vp.sysid, t), t, sc.vehicle(vp.sysid), None)
          for vp in p0.vehicles}
    return Job(sc, p0, t, states, threats, fl, 0.1, 10.0)


def test_a_hold_keeps_clear_of_the_other_vehicles_flights(paper2):
    """A held vehicle circles for as long as the threat lasts: its hold is chosen d_ss + its radius
    from every other vehicle's remaining flight in time, not only clear of the threats.  Here
    another vehicle is parked on the hold the threats alone would give (from two minutes on, when
    UAV 1 is long at its hold): the hold moves away."""
    from planner.replan.checks import hold

    sc, p0 = paper2
    t = 600.0
    g = sc.vehicle(1).goal_km
    th = Threat("over the goal", g[0] - 0.3, g[1] - 0.3, 0.9, 2.0, t)
    job = _job(sc, p0, t, _states(p0, t), [th])
    free = hold(job, 1, "a threat covers its goal")
    c0 = np.array([free.x_km, free.y_km, free.z_km])
    parked = (np.array([t + 120.0, t + 121.0]), np.stack([c0, c0]))  # UAV 2 there from 2 min on
    h = hold(job, 1, "a threat covers its goal", others={2: parked})
    D = sc.constraints.safe_distance_km
    assert math.dist((h.x_km, h.y_km, h.z_km), c0) >= D + h.radius_km
    assert oracle.loiter_clear_km(h.x_km, h.y_km, h.z_km, h.radius_km, [th], t) > 0
    assert "keeps d_ss" not in h.reason  # a clear one was found


def test_same_seed_same_result(paper2):
    sc, p0 = paper2
    th = Threat("t", *_on_path(p0, 2, 800.0), 0.8, 2.0, 500.0)
    states = _states(p0, 500.0)
    a = replan(sc, p0, 500.0, states, [th], rng=7)
    b = replan(sc, p0, 500.0, states, [th], rng=7)
    assert a.replanned == b.replanned == (2,)
    assert all(np.array_equal(x.path_km, y.path_km) and x.speed_m_s == y.speed_m_s
               for x, y in zip(a.plan.vehicles, b.plan.vehicles))


# ------------------------------------------------------------------ the shipped scenario


def test_shipped_dynamic_scenario_threats_touch_uav1_and_uav3_and_are_avoided():
    sc = load_scenario(DYNAMIC)
    base = load_scenario(PAPER2)
    assert [t.ident for t in sc.threats] == ["popup SAM", "moving storm"]
    assert sc.threats[1].velocity_km_s == (0.0, 0.008) and sc.threats[1].until_s == 1100.0
    p0 = plan(sc)
    # the first plan knows nothing of the threats: the same paths as paper scenario 2
    pb = plan(base)
    assert all(np.array_equal(a.path_km, b.path_km) for a, b in zip(p0.vehicles, pb.vehicles))
    touched = {th.ident: [vp.sysid for vp in p0.vehicles
                          if oracle.intrusions(vp.path_km, 0.0, vp.speed_m_s, [th], **_timing(vp))]
               for th in sc.threats}
    assert touched == {"popup SAM": [1], "moving storm": [3]}
    cur, start = p0, {v.sysid: 0.0 for v in p0.vehicles}
    for th in sc.threats:  # each threat re-planned at its known_s, on the plan in force then
        t = th.known_s
        states = _states(cur, t, start)
        known = [x for x in sc.threats if x.known_s <= t]
        res = replan(sc, cur, t, states, known)
        assert res.success, res.message
        assert res.replanned == ({"popup SAM": 1, "moving storm": 3}[th.ident],)
        for s in res.replanned:
            vp = res.plan.vehicle(s)
            assert oracle.intrusions(vp.path_km, t, vp.speed_m_s, sc.threats) == []
            assert oracle.first_turn_deg(vp.path_km, states[s].heading_rad) <= sc.constraints.max_turn_deg
        cur, start = res.plan, res.start_s
    c = sc.constraints
    _, br = oracle.separation_breaches(_flights(res, None), sc.threats[0].known_s, c.final_phase_fraction,
                                       c.safe_distance_km, c.final_safe_distance_km)
    assert br == []


# ------------------------------------------------------------------ [[threat]] tables


GOOD = "[[threat]]\nname = 'x'\nx_km = 3.0\ny_km = 3.0\nradius_km = 0.4\ntop_km = 1.0\nknown_s = 60.0\n"


def _load(tmp_path, text):
    f = tmp_path / "s.toml"
    f.write_text(text)
    return load_scenario(f)


def test_threat_tables_load(tmp_path, small_toml):
    sc = _load(tmp_path, small_toml(GOOD + "velocity_km_s = [0.01, -0.02]\nuntil_s = 300.0\n" + GOOD.replace("'x'", "'y'")))
    assert sc.threats == (Threat("x", 3.0, 3.0, 0.4, 1.0, 60.0, (0.01, -0.02), 300.0),
                          Threat("y", 3.0, 3.0, 0.4, 1.0, 60.0, (0.0, 0.0), math.inf))
    assert sc.threats[0].centre_at(160.0) == pytest.approx((4.0, 1.0))
    assert planner.load_scenario(PAPER2).threats == ()


@pytest.mark.parametrize("edit, expect", [
    (("radius_km = 0.4", "radius = 0.4"), "unknown key 'radius' in [[threat]] #1 (did you mean 'radius_km'?)"),
    (("known_s = 60.0", ""), "[[threat]] #1 known_s: missing key"),
    (("radius_km = 0.4", "radius_km = -1.0"), "[[threat]] #1 radius_km = -1.0 is out of range (valid: (0, 100])"),
    (("top_km = 1.0", "top_km = nan"), "[[threat]] #1 top_km: must be finite, got nan"),
    (("x_km = 3.0", "x_km = 9.0"), "[[threat]] #1 x_km = 9.0 is out of range (valid: [0.0, 6.0])"),
    (("known_s = 60.0", "known_s = 60.0\nuntil_s = 50.0"), "[[threat]] #1 until_s = 50.0 is out of range (valid: (60.0, inf))"),
    (("known_s = 60.0", "known_s = 60.0\nvelocity_km_s = [1, 'a']"), "[[threat]] #1 velocity_km_s: must be a list of 2 finite numbers"),
    (("known_s = 60.0", "known_s = 60.0\nvelocity_km_s = [0.6, 0]"), "[[threat]] #1 velocity_km_s = [0.6, 0.0] is 0.6 km/s; at most 0.5"),
    (("name = 'x'", "name = 3"), "[[threat]] #1 name: must be a string, got 3"),
    (("known_s = 60.0", "known_s = -5.0"), "[[threat]] #1 known_s = -5.0 is out of range (valid: [0, 86400])"),
])
def test_threat_keys_are_validated(tmp_path, small_toml, edit, expect):
    with pytest.raises(ScenarioError) as e:
        _load(tmp_path, small_toml(GOOD.replace(*edit)))
    msg = str(e.value)
    assert msg.startswith(str(tmp_path / "s.toml") + ": ") and expect in msg and "\n" not in msg


def test_threat_must_be_an_array_of_tables(small_toml):
    with pytest.raises(ScenarioError, match=r"\[\[threat\]\]: must be an array of tables"):
        scenario_from_dict({**__import__("tomllib").loads(small_toml()), "threat": {"x_km": 1}})


def test_compass_heading_conversion():
    assert planner.heading_from_compass_deg(0.0) == pytest.approx(math.pi / 2)  # north
    assert planner.heading_from_compass_deg(90.0) == pytest.approx(0.0)  # east
    assert planner.heading_from_compass_deg(180.0) == pytest.approx(-math.pi / 2)


def test_a_kept_vehicle_behind_its_schedule_is_timed_to_its_target_arrival():
    """UAV 3 keeps its mission but flies 30 s behind its schedule (its state is the plan's at
    t - 30 s): told where its schedule keeper steers it (arrival_abs_s), the re-plan times it to
    make that arrival within its speed limits, so the common arrival does not inherit the lag.
    (UAV 3 flies its cruise speed after its hold: room to catch up; UAV 2 sprints after its hold.)"""
    sc = load_scenario(DYNAMIC)
    p0 = plan(sc)
    t = sc.threats[0].known_s
    states = _states(p0, t)
    lag = state_on_plan(p0, 3, t - 30.0)
    states[3] = dataclasses.replace(lag, t_s=t)
    target = {vp.sysid: vp.arrival_s for vp in p0.vehicles}
    lagging = replan(sc, p0, t, states, sc.threats[:1])
    kept = replan(sc, p0, t, states, sc.threats[:1], arrival_abs_s=target)
    assert lagging.replanned == kept.replanned == (1,)
    assert lagging.arrival_abs_s[3] > target[3] + 25.0  # timed at its planned speed it stays 30 s late
    assert abs(kept.arrival_abs_s[3] - target[3]) < 1.0
    assert kept.arrival_spread_s < 1.0 and kept.success, kept.message

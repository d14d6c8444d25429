"""plan() stages: unknown scenario keys, a vehicle without any route, the walk's move
frequencies against eq. (6), the cost-to-go heuristic, DE figures on the result."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

import planner
from planner import ScenarioError, load_scenario
from planner.search import ants, heuristic
from planner.search.stage import unrouted_vehicle


def _load(tmp_path, text):
    p = tmp_path / "scenario.toml"
    p.write_text(text)
    return load_scenario(str(p))


@pytest.mark.parametrize("old, new, msg", [
    ("grid_km = 0.5", "grid_kmm = 0.5", "unknown key 'grid_kmm' in [algorithm] (did you mean 'grid_km'?)"),
    ("clearance_km = 0.1", "clearence_km = 0.1",
     "unknown key 'clearence_km' in [constraints] (did you mean 'clearance_km'?)"),
    ("max_speed_m_s = 28.0", "max_speed_m_s = 28.0\nmax_sped_m_s = 3",
     "unknown key 'max_sped_m_s' in [[vehicle]] #1 (did you mean 'max_speed_m_s'?)"),
    ("sx_km = 1.0,", "sxx_km = 1.0, sx_km = 1.0,", "unknown key 'sxx_km' in [terrain] peaks #1 (did you mean 'sx_km'?)"),
])
def test_unknown_key_names_key_table_and_nearest(tmp_path, small_toml, old, new, msg):
    text = small_toml()
    assert old in text
    with pytest.raises(ScenarioError) as e:
        _load(tmp_path, text.replace(old, new, 1))
    assert str(e.value) == f"{tmp_path / 'scenario.toml'}: {msg}"


def test_misspelled_no_fly_array_is_an_error_not_a_vanished_zone(tmp_path, small_toml):
    text = small_toml("[[no_flyx]]\nx_km = 3.0\ny_km = 3.0\nradius_km = 0.5\ntop_km = 2.0\n")
    with pytest.raises(ScenarioError, match=r"unknown key 'no_flyx' in the top level \(did you mean 'no_fly'\?\)"):
        _load(tmp_path, text)
    # spelled right, the zone is there
    assert len(_load(tmp_path, text.replace("no_flyx", "no_fly")).no_fly) == 1


def test_heuristic_choice_is_validated(tmp_path, small_toml):
    text = small_toml().replace("seed = 3", 'seed = 3\nheuristic = "distance"')
    assert _load(tmp_path, text).algorithm.heuristic == "distance"
    assert _load(tmp_path, small_toml()).algorithm.heuristic == "cost-to-go"
    with pytest.raises(ScenarioError, match="heuristic.*one of 'cost-to-go', 'distance'"):
        _load(tmp_path, text.replace('"distance"', '"euclid"'))


def test_unrouted_vehicle_any_not_all():
    # vehicle 0: one colony routed, one not (it has a route); vehicle 1: none (no route)
    cols = [SimpleNamespace(vehicle=0, best_route=np.array([1]), best_cost=3.0),
            SimpleNamespace(vehicle=0, best_route=None, best_cost=math.inf),
            SimpleNamespace(vehicle=1, best_route=None, best_cost=math.inf),
            SimpleNamespace(vehicle=1, best_route=None, best_cost=math.inf)]

    def vehicle_best(k):
        cs = [c for c in cols if c.vehicle == k and c.best_route is not None]
        return min(cs, key=lambda c: c.best_cost) if cs else None

    ctx = SimpleNamespace(sc=SimpleNamespace(vehicles=[1, 2]), vehicle_best=vehicle_best)
    assert unrouted_vehicle(ctx) == 1
    cols[2].best_route = np.array([2])
    assert unrouted_vehicle(ctx) is None


def test_fenced_goal_fails_with_reason_naming_the_vehicle(tmp_path, small_toml):
    # a ring of tall no-fly cylinders around UAV 2's goal; UAV 1 can fly
    ring = "".join(f"[[no_fly]]\nx_km = {4.5 + 1.2 * math.cos(a):.3f}\ny_km = {1.5 + 1.2 * math.sin(a):.3f}\n"
                   f"radius_km = 0.6\ntop_km = 5.0\n" for a in np.linspace(0, 2 * math.pi, 10, endpoint=False))
    v2 = ("[[vehicle]]\nsysid = 2\nstart_km = [0.0, 6.0, 0.0]\ngoal_km = [4.5, 1.5, 0.5]\n"
          "cruise_speed_m_s = 20.0\nmin_speed_m_s = 14.0\nmax_speed_m_s = 28.0\n")
    sc = _load(tmp_path, small_toml(v2 + ring).replace("z_max_km = 1.0", "z_max_km = 1.0"))
    r = planner.plan(sc)
    assert not r.success
    assert r.message.startswith("UAV 2: ")
    assert "no free route" in r.message or "cannot be connected" in r.message


def test_walk_first_moves_follow_eq6():
    # node 0 -> one of 1, 2, 3 (all one step from the goal 4): the first move's frequencies are eq. (6)
    N, K = 5, 3
    nbr = np.full((N, K), -1)
    nbr[0] = [1, 2, 3]
    for b in (1, 2, 3):
        nbr[b, 0] = 4
    tau = np.ones((1, N, K))
    tau[0, 0] = [1.0, 0.5, 0.25]
    eta = np.ones((1, N, K))
    eta[0, 0] = [0.5, 1.0, 0.8]
    dg = np.array([[2.0, 1.0, 1.0, 1.0, 0.0]])
    A = 40000
    w = ants.walk(nbr, tau, eta, dg, np.zeros(A, int), np.array([0]), np.array([4]), 2.0, 3.0,
                 np.random.default_rng(11))
    assert w.ok.all()
    freq = np.bincount(w.nodes[:, 1], minlength=4)[1:] / A
    w6 = tau[0, 0] ** 2 * eta[0, 0] ** 3  # eq. (6): tau^alpha eta^beta over the allowed moves, normalised
    p = w6 / w6.sum()
    sigma = np.sqrt(p * (1 - p) / A)
    assert np.all(np.abs(freq - p) < 5 * sigma), (freq, p)


def test_cost_to_go_and_edge_heuristic():
    # a square 0-1-2-3 with a diagonal 0-2 of length 1.5: h is the shortest distance to node 2
    nbr = np.array([[1, 3, 2], [0, 2, -1], [1, 3, 0], [0, 2, -1]])
    # edge length by offset index: offsets 0, 1 are unit edges, 2 the diagonal
    edge_km = np.array([1.0, 1.0, 1.5])
    h = heuristic.cost_to_go(nbr, edge_km, 2)
    np.testing.assert_allclose(h, [1.5, 1.0, 0.0, 1.0])
    eta = heuristic.edge_heuristic(nbr, edge_km, h, grid_km=1.0)
    assert eta[0, 2] == pytest.approx(1.0)  # the diagonal is the shortest route
    assert eta[0, 0] == pytest.approx(1.0 / (1.0 + 0.5))  # via node 1: 0.5 km detour
    assert eta[1, 2] == 0.0  # no edge


def test_de_figures_on_the_result(tmp_path, small_toml):
    sc = _load(tmp_path, small_toml())
    r = planner.plan(sc)
    assert 0.0 <= r.de_changed_fraction <= 1.0 and 0.0 <= r.de_acceptance <= 1.0
    # ants per iteration: 6 on the pheromone, 6 on the trial matrix, 6 iterations
    assert r.ant_evaluations >= 2 * 6 * 6
    m = planner.plan(sc.replace(algorithm=dict(name="mmaco")))
    assert math.isnan(m.de_changed_fraction) and math.isnan(m.de_acceptance)
    assert m.ant_evaluations >= 6 * 6 and m.ant_evaluations % 6 == 0  # re-plans add whole iterations


def test_random_tau_init_makes_de_act_and_keeps_same_seed_same_plan(tmp_path, small_toml):
    sc = _load(tmp_path, small_toml()).replace(algorithm=dict(tau_init="random"))
    a, b = planner.plan(sc), planner.plan(sc)
    assert a.success and b.success
    np.testing.assert_array_equal(a.vehicles[0].path_km, b.vehicles[0].path_km)
    base = planner.plan(sc.replace(algorithm=dict(tau_init="max")))
    # colonies that differ from the first iteration: the trial matrices change far more entries
    assert a.de_changed_fraction > 10 * base.de_changed_fraction

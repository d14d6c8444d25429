"""Each equation of the method on a small case that can be checked by hand."""
import numpy as np
import pytest

from planner import colony as col


def test_transition_probabilities_eq6():
    tau = np.array([[1.0, 0.5, 0.2]])
    eta = np.array([[0.1, 0.2, 0.5]])
    allowed = np.array([[True, True, False]])
    p = col.transition_probabilities(tau, eta, allowed, alpha=2.0, beta=3.0)
    w = np.array([1.0**2 * 0.1**3, 0.5**2 * 0.2**3, 0.0])
    np.testing.assert_allclose(p[0], w / w.sum())
    assert p[0, 2] == 0.0
    assert p.sum() == pytest.approx(1.0)


def test_transition_dead_end_is_all_zero():
    p = col.transition_probabilities(np.ones((1, 3)), np.ones((1, 3)), np.zeros((1, 3), bool), 2, 3)
    assert (p == 0).all()


def test_heuristic_eq8_is_inverse_distance():
    pos = np.array([[0.0, 0, 0], [3.0, 4.0, 0.0], [6.0, 8.0, 0.0]])
    eta = col.heuristic(pos, np.array([6.0, 8.0, 0.0]), floor_km=1e-3)
    np.testing.assert_allclose(eta[:2], [1 / 10.0, 1 / 5.0])
    assert eta[2] == pytest.approx(1e3)  # the goal itself: floored, finite


def _walks(routes, dirs):
    n = max(len(r) for r in routes)
    nodes = np.full((len(routes), n), -1)
    d = np.full((len(routes), n), -1)
    for i, (r, k) in enumerate(zip(routes, dirs)):
        nodes[i, : len(r)] = r
        d[i, : len(k)] = k
    return col.Walks(nodes, d, np.array([len(r) - 1 for r in routes]), np.ones(len(routes), bool))


def test_classical_update_eq9_to_11():
    tau = np.full((3, 2), 1.0)
    w = _walks([[0, 1, 2], [0, 2]], [[0, 1], [1]])
    costs = np.array([2.0, 4.0])
    col.classical_update(tau, w, [0, 1], costs, rho=0.75, q=10.0)
    exp = np.full((3, 2), 0.25)
    exp[0, 0] += 10 / 2.0  # ant 0 used (0, dir 0)
    exp[1, 1] += 10 / 2.0  # ant 0 used (1, dir 1)
    exp[0, 1] += 10 / 4.0  # ant 1 used (0, dir 1)
    np.testing.assert_allclose(tau, exp)


def test_maxmin_update_eq12_13_only_best_deposits_and_clamps():
    tau = np.array([[0.9, 0.11], [0.5, 0.5]])
    w = _walks([[0, 1], [0, 1]], [[0], [1]])
    col.maxmin_update(tau, w, best=1, best_cost=20.0, rho=0.75, q=10.0, tau_min=0.1, tau_max=1.0)
    # evaporation: *0.25; deposit 10/20 = 0.5 on (0, dir 1) only; then clamp to [0.1, 1]
    np.testing.assert_allclose(tau, [[0.225, 0.11 * 0.25 + 0.5], [0.125, 0.125]])
    tau2 = np.array([[1.0, 0.1]])
    col.maxmin_update(tau2, _walks([[0, 0]], [[0]]), 0, 1.0, rho=0.5, q=10.0, tau_min=0.1, tau_max=1.0)
    np.testing.assert_allclose(tau2, [[1.0, 0.1]])  # 0.5 + 10 -> clamp 1.0; 0.05 -> clamp 0.1


def test_de_mutation_eq14():
    taus = np.stack([np.full((2, 2), v) for v in (0.2, 0.6, 1.0)])
    rng = np.random.default_rng(3)
    m, (r1, r2, r3) = col.de_mutation(taus, 0, 0.5, rng)
    assert len({r1, r2, r3}) == 3
    np.testing.assert_allclose(m, taus[r1] + 0.5 * (taus[r2] - taus[r3]))
    with pytest.raises(ValueError):
        col.de_mutation(taus[:2], 0, 0.5, rng)


def test_de_crossover_eq15():
    rng = np.random.default_rng(0)
    target = np.full((4, 5), 0.3)
    mutant = np.full((4, 5), 0.7)
    t = col.de_crossover(target, mutant, 1.0, 0.1, 1.0, rng)
    assert (t == 0.7).all()
    t = col.de_crossover(target, mutant, 0.0, 0.1, 1.0, rng)
    assert (t == 0.7).sum() == 1  # at least one element always from the mutant
    t = col.de_crossover(target, np.full((4, 5), 5.0), 1.0, 0.1, 1.0, rng)
    assert (t == 1.0).all()  # clamped to tau_max
    t = col.de_crossover(target, mutant, 0.5, 0.1, 1.0, np.random.default_rng(1))
    frac = (t == 0.7).mean()
    assert 0.2 < frac < 0.8


def test_de_selection_eq16():
    assert col.de_select(30.0, 29.0) is True
    assert col.de_select(29.0, 30.0) is False
    assert col.de_select(29.0, 29.0) is False  # ties keep the original


def _chain_graph():
    """0 - 1 - 2 - 3 (goal) with a dead-end branch 1 - 4 - 5 that looks closer to the goal."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [2, 0.1, 0], [2.9, 0.2, 0]], float)
    K = 3
    nbr = np.full((6, K), -1)
    edges = {0: [1], 1: [0, 2, 4], 2: [1, 3], 3: [2], 4: [1, 5], 5: [4]}
    for a, bs in edges.items():
        nbr[a, : len(bs)] = bs
    return pos, nbr


def test_walk_reaches_goal_never_revisits_and_backs_out_of_dead_ends():
    pos, nbr = _chain_graph()
    goal = np.array([3])
    eta = col.heuristic(pos, pos[3])[None]
    dg = np.linalg.norm(pos - pos[3], axis=1)[None]
    tau = np.ones((1, 6, 3))
    w = col.walk(nbr, tau, eta, dg, np.zeros(200, int), np.array([0]), goal, 2.0, 3.0, np.random.default_rng(5))
    assert w.ok.all()
    for i in range(200):
        r = w.route(i)
        assert r[0] == 0 and r[-1] == 3
        assert len(set(r.tolist())) == len(r)  # no node twice
        for a, b in zip(r[:-1], r[1:]):
            assert b in nbr[a]
    # the dead end (4 -> 5) attracts some ants first; they back out and still arrive
    np.testing.assert_array_equal(w.route(0), [0, 1, 2, 3])


def test_walk_fails_when_goal_unreachable():
    pos, nbr = _chain_graph()
    nbr[2, 1] = -1
    nbr[3, 0] = -1  # cut 2 - 3
    eta = col.heuristic(pos, pos[3])[None]
    dg = np.linalg.norm(pos - pos[3], axis=1)[None]
    w = col.walk(nbr, np.ones((1, 6, 3)), eta, dg, np.zeros(5, int), np.array([0]), np.array([3]), 2, 3,
                 np.random.default_rng(0))
    assert not w.ok.any()
    assert np.isinf(col.route_lengths(w, np.ones(3))).all()

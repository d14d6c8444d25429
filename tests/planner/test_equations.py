"""Each equation of the method on a small case that can be checked by hand."""
import numpy as np
import pytest

from planner.search import ants, de, heuristic, pheromone


def _walks(routes, dirs):
    n = max(len(r) for r in routes)
    nodes = np.full((len(routes), n), -1)
    d = np.full((len(routes), n), -1)
    for i, (r, k) in enumerate(zip(routes, dirs)):
        nodes[i, : len(r)] = r
        d[i, : len(k)] = k
    return ants.Walks(nodes, d, np.array([len(r) - 1 for r in routes]), np.ones(len(routes), bool))


def test_classical_update_eq9_to_11():
    tau = np.full((3, 2), 1.0)
    w = _walks([[0, 1, 2], [0, 2]], [[0, 1], [1]])
    costs = np.array([2.0, 4.0])
    pheromone.classical_update(tau, w, [0, 1], costs, rho=0.75, q=10.0)
    exp = np.full((3, 2), 0.25)
    exp[0, 0] += 10 / 2.0  # ant 0 used (0, dir 0)
    exp[1, 1] += 10 / 2.0  # ant 0 used (1, dir 1)
    exp[0, 1] += 10 / 4.0  # ant 1 used (0, dir 1)
    np.testing.assert_allclose(tau, exp)


def test_maxmin_update_eq12_13_only_best_deposits_and_clamps():
    tau = np.array([[0.9, 0.11], [0.5, 0.5]])
    w = _walks([[0, 1], [0, 1]], [[0], [1]])
    pheromone.maxmin_update(tau, w, best=1, best_cost=20.0, rho=0.75, q=10.0, tau_min=0.1, tau_max=1.0)
    # evaporation: *0.25; deposit 10/20 = 0.5 on (0, dir 1) only; then clamp to [0.1, 1]
    np.testing.assert_allclose(tau, [[0.225, 0.11 * 0.25 + 0.5], [0.125, 0.125]])
    tau2 = np.array([[1.0, 0.1]])
    pheromone.maxmin_update(tau2, _walks([[0, 0]], [[0]]), 0, 1.0, rho=0.5, q=10.0, tau_min=0.1, tau_max=1.0)
    np.testing.assert_allclose(tau2, [[1.0, 0.1]])  # 0.5 + 10 -> clamp 1.0; 0.05 -> clamp 0.1


def _eq14_15(taus, i, F, CR, tau_min, tau_max, r, mask_u, forced):
    """Eqs. (14)-(15) written out entry by entry: mutant tau_r1 + F (tau_r2 - tau_r3), binomial
    crossover (rand <= CR, or the forced entry, takes the mutant), clamp to [tau_min, tau_max]."""
    r1, r2, r3 = r
    flat = [t.ravel().tolist() for t in taus]
    out = []
    for e in range(len(flat[i])):
        mutant = flat[r1][e] + F * (flat[r2][e] - flat[r3][e])
        v = mutant if (mask_u[e] <= CR or e == forced) else flat[i][e]
        out.append(min(max(v, tau_min), tau_max))
    return np.array(out)


@pytest.mark.parametrize("seed", [0, 1, 7, 42])
def test_de_trial_values_is_eqs_14_15(seed):
    # the production trial against the equations computed here, on the same seeded draws in the
    # order de_trial_values documents: three distinct colonies, one uniform per entry, the forced entry
    gen = np.random.default_rng(100 + seed)
    C, N, K = 4, 5, 3
    taus = gen.uniform(0.05, 1.1, size=(C, N, K))  # some entries outside [tau_min, tau_max]: the clamp bites
    F, CR, tmin, tmax = 0.5, 0.6, 0.1, 1.0
    for i in range(C):
        got = de.de_trial_values(taus, i, None, F, CR, tmin, tmax, np.random.default_rng(seed))
        rng = np.random.default_rng(seed)
        r = tuple(int(v) for v in rng.choice(C, size=3, replace=False))
        u = rng.random(N * K)
        forced = int(rng.integers(N * K))
        assert len(set(r)) == 3
        np.testing.assert_allclose(got, _eq14_15(taus, i, F, CR, tmin, tmax, r, u, forced), rtol=0, atol=1e-15)


def test_de_trial_values_explained_by_one_mutant_whatever_the_draws():
    # without the draw order: every entry is the target's or the clamped mutant of one triple of
    # distinct colonies (eq. 14), about CR of them the mutant's, at least one (eq. 15)
    import itertools

    gen = np.random.default_rng(5)
    taus = gen.uniform(0.2, 0.9, size=(3, 40, 26))
    for seed, CR in [(0, 0.9), (1, 0.5), (2, 0.0), (3, 1.0)]:
        got = de.de_trial_values(taus, 1, None, 0.5, CR, 0.1, 1.0, np.random.default_rng(seed))
        tgt = taus[1].ravel()
        fits = []
        for r1, r2, r3 in itertools.permutations(range(3)):
            mut = np.clip(taus[r1].ravel() + 0.5 * (taus[r2].ravel() - taus[r3].ravel()), 0.1, 1.0)
            from_mut = np.isclose(got, mut, rtol=0, atol=1e-12) & ~np.isclose(got, tgt, rtol=0, atol=1e-12)
            if np.all(from_mut | np.isclose(got, tgt, rtol=0, atol=1e-12)) and from_mut.any():
                fits.append(from_mut.mean())
        assert len(fits) == 1, (seed, fits)
        if CR == 0.0:
            assert fits[0] * got.size == 1  # exactly the forced entry
        else:
            assert abs(fits[0] - CR) < 0.05 or (CR == 1.0 and fits[0] > 0.99)


def test_de_trial_values_fewer_than_three_colonies_takes_the_target():
    taus = np.random.default_rng(0).uniform(0.1, 1.0, size=(2, 6, 4))
    got = de.de_trial_values(taus, 0, None, 0.5, 0.9, 0.1, 1.0, np.random.default_rng(3), mutate=False)
    np.testing.assert_array_equal(got, taus[0].ravel())


def test_de_selection_eq16():
    assert de.de_select(30.0, 29.0) is True
    assert de.de_select(29.0, 30.0) is False
    assert de.de_select(29.0, 29.0) is False  # ties keep the original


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
    eta = heuristic.heuristic(pos, pos[3])[None]
    dg = np.linalg.norm(pos - pos[3], axis=1)[None]
    tau = np.ones((1, 6, 3))
    w = ants.walk(nbr, tau, eta, dg, np.zeros(200, int), np.array([0]), goal, 2.0, 3.0, np.random.default_rng(5))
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
    eta = heuristic.heuristic(pos, pos[3])[None]
    dg = np.linalg.norm(pos - pos[3], axis=1)[None]
    w = ants.walk(nbr, np.ones((1, 6, 3)), eta, dg, np.zeros(5, int), np.array([0]), np.array([3]), 2, 3,
                 np.random.default_rng(0))
    assert not w.ok.any()
    assert np.isinf(ants.route_lengths(w, np.ones(3))).all()

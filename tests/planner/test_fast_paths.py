"""The planner's fast paths against their plain definitions: the lattice built from shared column
samples against the generic segment sampling, the peaks terrain by blocks against the sum of
Table 1, golden-section search, DE computed on the active pheromone entries only, and the
invariant that makes that exact (outside those entries every colony holds the same value)."""
import numpy as np

from planner import load_scenario
from planner.problem.lattice import build_lattice
from planner.problem.setup import set_up
from planner.problem.space import Space
from planner.problem.vehicle import vehicle_ends
from planner.search import de
from planner.search import pheromone as ph
from planner.search.stage import colonies_for

NO_FLY = "[[no_fly]]\nx_km = 2.0\ny_km = 4.0\nradius_km = 0.6\ntop_km = 0.5\n"


def _scenario(tmp_path, small_toml, extra=""):
    p = tmp_path / "s.toml"
    p.write_text(small_toml(extra))
    return load_scenario(str(p))


class _Generic(Space):
    """The same free space through an overridden margin: build_lattice takes its generic path."""

    def margin_km(self, p):
        return super().margin_km(p)


def test_lattice_from_column_samples_equals_generic_sampling(tmp_path, small_toml):
    sc = _scenario(tmp_path, small_toml, NO_FLY)
    fast, slow = Space(sc), _Generic(sc)
    slope = min(vehicle_ends(fast, v).min_slope for v in sc.vehicles)
    a = build_lattice(fast, 0.5, 0.2, max_slope=slope)
    b = build_lattice(slow, 0.5, 0.2, max_slope=slope)
    assert np.array_equal(a.pos, b.pos)
    assert (a.nbr >= 0).sum() > 1000  # a real lattice, with edges dropped near the peak and the zone
    assert 0 < (a.nbr < 0).sum()
    assert np.array_equal(a.nbr, b.nbr)


def test_column_parts_give_margin_km(tmp_path, small_toml):
    sp = Space(_scenario(tmp_path, small_toml, NO_FLY))
    p = np.random.default_rng(0).uniform([0, 0, 0], [6, 6, 1.2], size=(500, 3))
    np.testing.assert_array_equal(sp.margin_at(sp.column_parts(p[:, 0], p[:, 1]), p[:, 2]), sp.margin_km(p))


def test_peaks_terrain_blocks_match_table1_sum(tmp_path, small_toml):
    peaks = ", ".join(f"{{ x_km = {x}, y_km = {y}, height_km = 0.3, sx_km = 0.4, sy_km = 0.7 }}"
                      for x, y in np.random.default_rng(1).uniform(0, 6, size=(20, 2)).round(3))
    text = small_toml().replace(
        'peaks = [ { x_km = 3.0, y_km = 3.0, height_km = 0.6, sx_km = 1.0, sy_km = 1.0 } ]', f"peaks = [ {peaks} ]")
    t = _scenario(tmp_path, lambda extra="": text).terrain
    rng = np.random.default_rng(2)
    for n in (1, 40, 3000):  # one block, culled peaks, peak by peak
        x, y = rng.uniform(-1, 7, n), rng.uniform(-1, 7, n)
        ref = sum(p.height_km * np.exp(-((x - p.x_km) / p.sx_km) ** 2 - ((y - p.y_km) / p.sy_km) ** 2)
                  for p in t.peaks)
        np.testing.assert_allclose(t.height_km(x, y), ref, rtol=1e-12, atol=1e-15)
    near = 5.0 + 0.01 * np.arange(30)  # a short leg: far peaks dropped
    assert t.height_km(near, near).shape == (30,)
    assert t.height_km(np.ones((2, 3)), 1.0).shape == (2, 3)


def test_golden_section_finds_a_dip_between_samples(tmp_path, small_toml):
    # a leg into the cylinder by 3 cm midway between two samples 500 m apart
    sp = Space(_scenario(tmp_path, small_toml, NO_FLY))
    y = 4.0 + 0.6 - 0.03
    a, b = np.array([[1.25, y, 0.3]]), np.array([[2.75, y, 0.3]])
    assert sp.segments_margin(a, b, step_km=0.5, refine=False)[0] > 0  # the samples miss it
    m = sp.segments_margin(a, b, step_km=0.5)[0]
    assert -0.031 < m < -0.025


def test_de_on_active_entries_equals_dense_definition():
    rng = np.random.default_rng(4)
    taus = np.full((3, 50, 6), 0.1)
    act = np.sort(rng.choice(300, size=40, replace=False))
    for c in range(3):
        taus[c].flat[act] = rng.uniform(0.1, 1.0, size=len(act))
    vals = de.de_trial_values(taus, 0, act, 0.5, 0.9, 0.1, 1.0, np.random.default_rng(7))
    dense = de.de_trial_values(taus, 0, None, 0.5, 0.9, 0.1, 1.0, np.random.default_rng(7))
    assert vals.shape == (40,) and dense.shape == (300,)
    out = np.delete(dense, act)
    assert (out == 0.1).all()  # outside the active entries the trial equals the target
    r = np.random.default_rng(7).choice(3, size=3, replace=False)
    mutant = taus[r[0]].flat[act] + 0.5 * (taus[r[1]].flat[act] - taus[r[2]].flat[act])
    picked = np.isclose(vals, np.clip(mutant, 0.1, 1.0)) & ~np.isclose(vals, taus[0].flat[act])
    assert picked.sum() > 20  # CR = 0.9: most active entries from the mutant (eq. 15)
    assert ((vals >= 0.1) & (vals <= 1.0)).all()


def test_colonies_agree_outside_the_active_entries(tmp_path, small_toml):
    sc = _scenario(tmp_path, small_toml)
    ctx = colonies_for(set_up(sc, None))
    ctx.iterate(list(range(len(ctx.colonies))), 6, obstacles={}, weight=0.0)
    act = ctx.active.index(True)
    assert act is not None and 0 < len(act) < ctx.tau[0].size
    flat = ctx.tau.reshape(len(ctx.tau), -1)
    rest = np.delete(flat, act, axis=1)
    assert (rest == rest[:1]).all()  # the invariant DE on the active entries relies on
    assert len(np.unique(rest)) == 1
    assert ctx.strategy.trials > 0
    ctx.active.index(False)  # a re-plan iterating some colonies: every entry from then on
    assert ctx.active.index(True) is None


def test_trial_matrices_restore_the_pheromone():
    tau = np.arange(24, dtype=float).reshape(2, 3, 4)
    keep = tau.copy()
    act = np.array([1, 5, 7])
    with ph.trial_matrices(tau, [1], act, [np.array([-1.0, -2.0, -3.0])]):
        assert (tau[1].ravel()[act] == [-1, -2, -3]).all()
        assert (tau[0] == keep[0]).all()
    assert (tau == keep).all()


def test_update_on_active_entries_equals_the_dense_update(tmp_path, small_toml):
    sc = _scenario(tmp_path, small_toml)
    a, b = colonies_for(set_up(sc, None)), colonies_for(set_up(sc, None))
    b.active.ghost = None  # no entry known to hold the common value: every update dense
    for ctx in (a, b):
        ctx.iterate(list(range(len(ctx.colonies))), 6, obstacles={}, weight=0.0)
    assert a.active.ghost is not None and a.tau[0].flat[a.active.ghost] == sc.algorithm.tau_min  # sparse updates ran
    np.testing.assert_array_equal(a.tau, b.tau)
    assert [c.best_cost for c in a.colonies] == [c.best_cost for c in b.colonies]

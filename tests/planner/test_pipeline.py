"""planner.plan as a pipeline: the stages in order with what each takes and gives, the search
strategies behind one interface and the registry of algorithm names, and eq. (16)'s selection
through the MMACO-DE strategy."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

import planner
from planner.pipeline import STAGES, PlanRun, run_stage
from planner.problem.setup import PlanFailed
from planner.scenario import ALGORITHMS
from planner.search.ants import Batch, Walks
from planner.search.strategies import ACO, MMACO, MMACODE, STRATEGIES, Strategy, make_strategy


def test_stages_in_order_each_taking_what_came_before():
    assert [s.name for s in STAGES] == ["set-up", "search", "flyable paths", "separation", "terrain frame",
                                        "schedule", "final checks"]
    given = {"scenario", "rng", "callback"}
    for s in STAGES:
        assert set(s.takes) <= given, (s.name, set(s.takes) - given)
        assert s.gives not in given and hasattr(PlanRun(None), s.gives)
        given.add(s.gives)


def test_running_the_stages_by_hand_is_plan(tmp_path, small_toml):
    p = tmp_path / "s.toml"
    p.write_text(small_toml())
    sc = planner.load_scenario(str(p))
    run = PlanRun(sc, 5)
    for s in STAGES:
        run_stage(run, s)
        assert getattr(run, s.gives) is not None
    r = planner.plan(sc, rng=5)
    assert r.success and not run.verdict.violations
    np.testing.assert_array_equal(r.vehicles[0].path_km, run.final_paths[0])
    np.testing.assert_array_equal(r.vehicles[0].ground_speeds_m_s(), run.verdict.timing.speeds[0])


def test_a_failing_stage_keeps_what_it_made():
    run = PlanRun(None)
    made = object()

    def fails(scenario):
        raise PlanFailed("no route", partial=made)

    with pytest.raises(PlanFailed):
        run_stage(run, SimpleNamespace(name="x", run=fails, takes=("scenario",), gives="search"))
    assert run.search is made


def test_every_algorithm_name_has_its_strategy():
    assert set(STRATEGIES) == set(ALGORITHMS)
    algo = SimpleNamespace(name="mmaco-de")
    assert isinstance(make_strategy(algo), MMACODE) and MMACODE.min_colonies == 3
    for cls in (ACO, MMACO, MMACODE):
        assert issubclass(cls, Strategy) and STRATEGIES[cls.name] is cls
    assert ACO.min_colonies == MMACO.min_colonies == 1


def _batch(costs):
    n = len(costs)
    w = Walks(np.tile([[0, 1]], (n, 1)), np.tile([[0, -1]], (n, 1)), np.ones(n, int), np.ones(n, bool))
    return Batch(w, np.zeros(n, int), np.asarray(costs, float), np.asarray(costs, float))


@pytest.mark.parametrize("first, trial, kept", [([5.0, 3.0], [4.0, 2.5], True), ([5.0, 3.0], [3.0, 4.0], False)])
def test_de_keeps_the_trial_matrix_only_when_its_best_route_is_shorter(first, trial, kept):
    # eq. (16): the colony's best ant on the trial matrix against its best on its own pheromone
    algo = SimpleNamespace(name="mmaco-de")
    s = MMACODE(algo)
    tau = np.full((1, 2, 1), 0.5)
    trial_values = [np.array([0.9, 0.8])]
    trials = SimpleNamespace(active=None, values=trial_values, batch=_batch(trial))
    pick = s.select(SimpleNamespace(tau=tau), 0, 0, _batch(first), trials)
    assert pick.cost == (min(trial) if kept else min(first))
    assert (tau[0].ravel() == (trial_values[0] if kept else 0.5)).all()
    assert (s.trials, s.accepted) == (1, int(kept))
    assert s.figures()["de_acceptance"] == int(kept)
    assert math.isnan(MMACO(algo).figures()["de_acceptance"])

"""gcs.app.sweep without a cluster of processes: the spec (bad input in one line, the grid and the
listed runs, overrides checked as a scenario file), the seeds of Monte-Carlo draws, the Parquet
store (a key kept once, resume, another spec refused), and a tiny Monte-Carlo sweep flown on
mock vehicles in this process, judged by the replay's checks."""
from __future__ import annotations

import math

import pyarrow.parquet as pq
import pytest
from dask.distributed import Client, LocalCluster

from gcs.app.errors import InputError
from gcs.app.sweep.runner import NO_DASHBOARD, run_sweep
from gcs.app.sweep.spec import flight_runs, load_sweep
from gcs.app.sweep.store import ResultStore, read_rows
from tests.support.cli_helpers import SMALL_TOML, error_line, run


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "small.toml").write_text(SMALL_TOML)
    return tmp_path


def _spec(folder, text: str):
    p = folder / "spec.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("text, says", [
    ('scenarios = ["small.toml"]\nalgoritms = ["aco"]', "algoritms: Extra inputs are not permitted"),
    ('scenarios = ["small.toml"]\nalgorithms = ["acoo"]', "algorithms.0: Input should be 'mmaco-de', 'mmaco' or 'aco'"),
    ('scenarios = ["small.toml"]\n[montecarlo]\nflights = 2\nlink_loss = [0.2, 0.1]', "link_loss: low 0.2 is above high 0.1"),
    ('scenarios = ["nothere.toml"]', "nothere.toml: no such file (a scenario of the sweep)"),
    ('name = "x"', "no runs: give 'scenarios' (a grid) or [[run]] tables"),
    ('scenarios = ["small.toml"]\n[params]\niterations = [0]', "params.iterations.0: Input should be greater than or equal to 1"),
    ('scenarios = ["small.toml"]\nseeds = [1]\n[[run]]\nscenario = "small.toml"\nseed = 1', "the same run is listed twice"),
])
def test_a_bad_spec_is_one_line_and_exit_2(folder, capsys, text, says):
    code, out, err = run(capsys, "sweep", _spec(folder, text), "--out", folder / "out")
    assert code == 2 and says in error_line(err), err
    assert not (folder / "out").exists()


def test_the_grid_and_the_listed_runs(folder):
    sw = load_sweep(_spec(folder, 'scenarios = ["small.toml"]\nalgorithms = ["aco", "mmaco"]\nseeds = 2\n'
                                  '[params]\nants = [3, 5]\ngrid_km = [0.5]\n'
                                  '[[run]]\nscenario = "small.toml"\nseed = 9\niterations = 4\n'))
    keys = [r.key for r in sw.plans]
    assert len(keys) == 2 * 2 * 2 + 1 == len(set(keys))
    assert keys[0] == "small/aco/seed1/ants=3/grid_km=0.5" and keys[-1] == "small/own/seed9/iterations=4"
    run0 = sw.plans[0]
    sc = run0.apply(sw.scenarios["small"])
    # grid_km moves grid_z_km with it (the file leaves it to its default), as a scenario file would
    assert (sc.algorithm.name, sc.algorithm.seed, sc.algorithm.ants, sc.algorithm.grid_km) == ("aco", 1, 3, 0.5)
    assert sc.algorithm.grid_z_km == min(0.25, 0.5) and ("algorithm", "grid_km", 0.5) in run0.changes
    assert sw.plans[-1].apply(sw.scenarios["small"]).algorithm.name == sw.scenarios["small"].algorithm.name


def test_monte_carlo_draws_follow_the_spec_hash_and_the_key_only(folder):
    sw = load_sweep(_spec(folder, 'scenarios = ["small.toml"]\nseeds = [4, 5]\n[montecarlo]\nflights = 3\n'
                                  'wind_speed_m_s = [2, 9]\nstart_delay_s = [0, 20]\nlink_loss = [0, 0.1]\nseeds = [5]'))
    assert [f.key for f in sw.flights] == [f"small/own/seed5/flight{i}" for i in range(3)]
    again = flight_runs(sw.plans[1], sw.spec.montecarlo, sw.scenarios["small"], sw.spec_hash)
    assert again == sw.flights  # drawn again, alone: the same
    other = flight_runs(sw.plans[1], sw.spec.montecarlo, sw.scenarios["small"], "0" * 16)
    assert [f.wind_speed_m_s for f in other] != [f.wind_speed_m_s for f in sw.flights]
    for f in sw.flights:
        assert 2 <= f.wind_speed_m_s <= 9 and 0 <= f.link_loss <= 0.1
        assert [s for s, _ in f.start_delays_s] == [1, 2, 3] and all(0 <= d <= 20 for _, d in f.start_delays_s)
    assert len({f.mock_seed for f in sw.flights}) == 3


def test_the_store_keeps_a_key_once_resumes_and_refuses_another_spec(tmp_path):
    st = ResultStore(tmp_path, "a" * 16, flush_s=0.0)
    assert st.add({"key": "r1", "ok": True, "x": 1.0}) and not st.add({"key": "r1", "ok": False, "x": 2.0})
    st.add({"key": "r2", "ok": False, "x": math.nan, "extra": [1.0, 2.0]})
    assert len(list((tmp_path / "parts").glob("part-*.parquet"))) == 2  # written as they came
    again = ResultStore(tmp_path, "a" * 16)  # a crash before close: the parts are read back
    assert again.done == {"r1", "r2"}
    again.close()
    assert not (tmp_path / "parts").exists()
    rows = pq.read_table(tmp_path / "runs.parquet").to_pylist()
    assert [(r["key"], r["x"]) for r in rows][0] == ("r1", 1.0) and len(rows) == 2
    with pytest.raises(InputError, match="holds the results of another spec"):
        ResultStore(tmp_path, "b" * 16)
    assert ResultStore(tmp_path, "b" * 16, restart=True).done == set() and read_rows(tmp_path) is None


def test_a_monte_carlo_sweep_flies_each_plan_on_mock_vehicles(folder):
    spec = _spec(folder, 'name = "mc"\nscenarios = ["small.toml"]\nalgorithms = ["mmaco-de"]\nseeds = 1\n'
                         '[params]\nants = [3]\niterations = [3]\n'
                         '[montecarlo]\nflights = 2\nspeedup = 100\nwind_speed_m_s = [3, 8]\nlink_loss = [0.02, 0.05]\n')
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, **NO_DASHBOARD) as lc, Client(lc) as c:
        res = run_sweep(spec, folder / "out", client=c)
    assert res.complete and res.progress.done == 3
    rows = {r["key"]: r for r in pq.read_table(folder / "out" / "runs.parquet").to_pylist()}
    plan = rows["small/mmaco-de/seed1/ants=3/iterations=3"]
    assert plan["kind"] == "plan" and plan["ok"] and plan["n_uav"] == 3 and 1.0 <= plan["length_ratio"] < 1.2
    flights = [r for r in rows.values() if r["kind"] == "flight"]
    assert len(flights) == 2 and len({f["wind_speed_m_s"] for f in flights}) == 2
    for f in flights:
        assert f["status"] in ("ok", "checks failed"), f["message"]
        assert {f"{n}_ok" for n in ("terrain_clearance", "z_max", "separation", "arrival_spread", "path_deviation")} \
            <= {k for k, v in f.items() if v is not None}
        assert f["separation_ok"] and f["closest_margin_m"] > 0  # 2 km apart: never near d_ss
        assert f["flown_mission_s"] > 0.8 * f["planned_mission_s"]
    s = res.summary[0]
    assert (s["plans"], s["ok"], s["flights"]) == (1, 1, 2)
    assert {p.rsplit("/", 1)[-1] for p in res.files} == {"runs.parquet", "summary.csv", "sweep_boxes.png",
                                                         "sweep_success.png", "sweep_closest.png"}

"""The planning progress bar (GCS_PROGRESS=always) ends at N/N iterations, N the scenario's Nc_max."""
from __future__ import annotations

import re

import planner

from tests.support.cli_helpers import SMALL_TOML, run_subprocess


def test_planning_bar_reaches_every_iteration(tmp_path):
    sc = tmp_path / "small.toml"
    sc.write_text(SMALL_TOML)
    n = planner.load_scenario(sc).algorithm.iterations
    r = run_subprocess("plan", sc, "--out", tmp_path / "o", "--no-pictures", env={"GCS_PROGRESS": "always"},
                       timeout=300)
    assert r.returncode in (0, 1), r.stderr  # planned or failed: the bar runs either way
    counts = [(int(a), int(b)) for a, b in re.findall(r"planning cli-small:.*?\| *(\d+)/(\d+) ", r.stderr)]
    assert counts and {b for _, b in counts} == {n}
    assert counts[-1][0] == n, counts[-3:]

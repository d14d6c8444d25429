"""Numeric options out of range or not finite are bad input: exit 2, one line naming the option and
the valid range, before anything is planned, written or sent."""
from __future__ import annotations

import subprocess
import sys

import pytest

from tests.support.cli_helpers import error_line, run

M = "missions/paper_scenario2"
DEAD = "udpout:127.0.0.1:9"  # nothing is sent: the arguments are refused first


@pytest.mark.parametrize("argv, expect", [
    (["upload", M, "--connect", DEAD, "--timeout", "nan"], "argument --timeout: must be a finite number > 0, got nan"),
    (["upload", M, "--connect", DEAD, "--timeout", "-1"], "argument --timeout: must be a finite number > 0, got -1"),
    (["plan", "missions/paper_scenario2.toml", "--seed", str(2**64)], "argument --seed: must be in 0 .. 2**63 - 1"),
    (["download", "--connect", DEAD, "--sysid", "1,,2"], "--sysid: empty entry in '1,,2'"),
    (["replay", "missions/paper_scenario2.toml", "--mock", "--speedup", "nan"], "argument --speedup: must be a finite"),
    (["replay", "missions/paper_scenario2.toml", "--mock", "--separation-tolerance-m", "inf"],
     "argument --separation-tolerance-m: must be a finite number >= 0, got inf"),
    (["replay", "missions/paper_scenario2.toml", "--mock", "--time-limit-s", "0"], "argument --time-limit-s"),
])
def test_bad_number_is_one_line_exit_2(argv, expect, capsys):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert expect in error_line(err)
    assert len(err.strip().splitlines()) == 1


def test_demo_with_speedup_0_writes_nothing(tmp_path, capsys):
    code, out, err = run(capsys, "demo", "--speedup", "0", "--out", tmp_path / "demo")
    assert code == 2 and "argument --speedup" in error_line(err)
    assert not (tmp_path / "demo").exists()


@pytest.mark.parametrize("argv", [["--port", "99999"], ["--loss", "nan"], ["--port", "x"]])
def test_sitl_mock_bad_arguments_exit_2_without_traceback(argv):
    got = subprocess.run([sys.executable, "-m", "sitl_mock", *argv], capture_output=True, text=True, timeout=60)
    assert got.returncode == 2 and "Traceback" not in got.stderr
    assert got.stderr.strip().splitlines()[-1].startswith("sitl-mock: error: argument ")


def test_json_argument_error_is_one_json_document(capsys):
    import json

    from gcs.cli import main

    code = main(["upload", M, "--connect", DEAD, "--timeout", "nan", "--json"])
    got = capsys.readouterr()
    doc = json.loads(got.out)
    assert code == 2 and doc["exit_code"] == 2 and doc["ok"] is False and doc["command"] == "upload"
    assert "argument --timeout" in doc["error"]

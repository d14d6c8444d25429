"""Helpers for the ``gcs`` command's end-to-end tests (main(argv) in-process, or a subprocess)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from gcs.cli import main

REPO = Path(__file__).resolve().parents[2]
SCENARIO2 = REPO / "missions" / "paper_scenario2.toml"


def run(capsys, *argv):
    """(exit code, stdout, stderr) of ``gcs ARGV`` called in-process."""
    capsys.readouterr()
    code = main([str(a) for a in argv])
    got = capsys.readouterr()
    return code, got.out, got.err


def run_json(capsys, *argv):
    """(exit code, parsed JSON document of stdout, stderr) of ``gcs ARGV --json``."""
    code, out, err = run(capsys, *argv, "--json")
    return code, json.loads(out), err


def run_subprocess(*argv, timeout=60, env=None):
    """``python -m gcs ARGV`` as a child process: CompletedProcess with text stdout/stderr."""
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "gcs", *map(str, argv)], capture_output=True, text=True,
                          timeout=timeout, env=e)


def error_line(err: str) -> str:
    """The one error line of stderr (asserting there is exactly one line, and no traceback)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err, err
    assert len(lines) == 1, err
    return lines[0]

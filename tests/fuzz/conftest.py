"""The fuzz suite prints how many cases each input surface ran (``pytest tests/fuzz -q``)."""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))

from fuzz_helpers import CASES  # noqa: E402


def pytest_terminal_summary(terminalreporter):
    if CASES:
        terminalreporter.write_line("fuzz cases per surface: " + ", ".join(
            f"{k} {v}" for k, v in sorted(CASES.items())) + f"; total {sum(CASES.values())}")

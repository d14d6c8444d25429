"""The fuzz suite prints how many cases each input surface ran (``pytest tests/fuzz -q``)."""


from tests.support.fuzz_helpers import CASES  # noqa: E402


def pytest_terminal_summary(terminalreporter):
    if CASES:
        terminalreporter.write_line("fuzz cases per surface: " + ", ".join(
            f"{k} {v}" for k, v in sorted(CASES.items())) + f"; total {sum(CASES.values())}")

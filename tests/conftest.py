"""How the suite is spread over pytest-xdist's worker processes (``-n 3 --dist loadgroup`` in
pyproject.toml): each test module is one unit of work, so its module- and package-scoped fixtures
(a plan, a booted fleet) are made once; the tests that fly real ArduPilot SITL form two units,
the whole flights and the protocol / contract tests, so at most two SITL fleets run at once and
each package fleet boots once; they and the other long flights are handed out first, so the short
tests fill the gaps and no worker is left with a long one at the end.  The commands' flight logs
go to a temporary folder."""
from __future__ import annotations

import os

import pytest

#: Units handed out first, longest first (by their figures in docs/tests.md); then the rest in order.
FIRST = ("sitl-flights", "sitl-protocol", "tests/integration/test_cli_replay_dynamic.py",
         "tests/integration/test_cli_replay_twice.py", "tests/integration/test_cli_replay.py",
         "tests/integration/test_view_browser.py",
         "tests/integration/test_docs.py", "tests/integration/test_upload_sitl.py")


def _group(item) -> str:
    path = item.nodeid.split("::", 1)[0]
    if path.startswith("tests/sitl/"):
        return "sitl-flights" if path.startswith("tests/sitl/test_sitl_replay") else "sitl-protocol"
    return path


def pytest_collection_modifyitems(config, items):
    for item in items:
        item.add_marker(pytest.mark.xdist_group(_group(item)))
    rank = {g: i for i, g in enumerate(FIRST)}
    items.sort(key=lambda it: rank.get(_group(it), len(FIRST)))  # stable: the rest keep their order


@pytest.fixture(scope="session", autouse=True)
def _flight_logs_in_a_temporary_folder(tmp_path_factory):
    """The flight logs of commands without --out (gcs upload, clear, rtl...) go to $GCS_LOG_DIR:
    a temporary folder here (one per worker), not the repository's out/logs/."""
    old = os.environ.get("GCS_LOG_DIR")
    os.environ["GCS_LOG_DIR"] = str(tmp_path_factory.mktemp("gcs_logs"))
    yield
    if old is None:
        os.environ.pop("GCS_LOG_DIR", None)
    else:
        os.environ["GCS_LOG_DIR"] = old

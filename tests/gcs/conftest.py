"""Fixtures of the mission tests (helpers live in mission_helpers.py, imported by name)."""
import pytest

from tests.support.mission_helpers import hand_plan, load


@pytest.fixture(scope="session")
def s2():
    return load("paper_scenario2.toml")


@pytest.fixture(scope="session")
def s2_plan(s2):
    return hand_plan(s2)

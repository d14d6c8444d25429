"""Fixtures for tests against real ArduPilot SITL (``../shared/ardupilot`` or $ARDUPILOT_SITL_DIR).

Every test here skips, with the reason, where the binaries are absent, so the README's test
command passes on a machine without them.  Fleets are package-scoped: started once for the
tests of this folder and stopped after them, so they burn no CPU while other tests run.
"""
from __future__ import annotations

import os

import pytest

from gcs.app.sitl import CMAC, SitlFleet
from tests.support.sitl_builds import need_sitl

os.environ.setdefault("MAVLINK20", "1")

# Simulated seconds per wall second for the protocol fleets (flight tests choose their own).
SPEEDUP = float(os.environ.get("SITL_SPEEDUP", "10"))


def _fleet(kind: str):
    need_sitl(kind)
    fleet = SitlFleet(kind, [1, 2, 3], homes=[CMAC] * 3, speedup=SPEEDUP).start()
    return fleet


@pytest.fixture(scope="package")
def copters():
    """Three ArduCopter SITL vehicles (sysids 1-3) at CMAC; ``.urls`` are their SERIAL0 ports."""
    fleet = _fleet("copter")
    yield fleet
    fleet.stop()


@pytest.fixture(scope="package")
def planes():
    """Three ArduPlane SITL vehicles (sysids 1-3) at CMAC."""
    fleet = _fleet("plane")
    yield fleet
    fleet.stop()


@pytest.fixture
def sitl_fleet():
    """A factory for fleets of a test's own (homes, speed-up, parameters); all stopped after it."""
    made = []

    def make(kind, sysids=(1, 2, 3), **kw):
        need_sitl(kind)
        f = SitlFleet(kind, list(sysids), **kw).start()
        made.append(f)
        return f

    yield make
    for f in made:
        f.stop()

"""50 sitl_mock vehicles behind one routing port (a router like mavlink-router), loss-free:
every vehicle verified and not one re-send (counts, not time).

The mock fleet and the relay run in a child process (as vehicles do), so our timers do not
share the interpreter lock with them; ``bench/upload_bench.py`` prints the times.
"""
from __future__ import annotations

import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "bench"))

from upload_bench import trial_fleet  # noqa: E402

pytestmark = pytest.mark.timeout(180)


def test_fifty_mock_vehicles_on_one_port_all_verified_without_resends():
    ok, secs, resends = trial_fleet(50, 20)
    assert ok  # every report ok and every vehicle stores its own mission (read in the child)
    assert resends == 0, f"{resends} re-sends in {secs:.2f} s"

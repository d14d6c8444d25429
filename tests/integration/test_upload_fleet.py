"""50 sitl_mock vehicles behind one routing port (a router like mavlink-router), loss-free:
every vehicle verified, and fewer re-sends than vehicles (counts, not time).

The mock fleet and the relay run in a child process (as vehicles do), so our timers do not
share the interpreter lock with them; ``bench/upload_bench.py`` prints the times.  The timeout
floor is raised to 1 s here: what is tested is that the loop, the routing and the protocol
need no re-send on a clean link (no per-vehicle polling, no duplicate chains), not how short
a timer survives a CPU stall on a loaded machine (the bench measures that).
"""
from __future__ import annotations

import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bench.upload_bench import trial_fleet  # noqa: E402

from gcs.link.settings import UploadSettings  # noqa: E402

pytestmark = pytest.mark.timeout(180)


def test_fifty_mock_vehicles_on_one_port_all_verified_without_resends():
    ok, secs, resends = trial_fleet(50, 20, UploadSettings(rto_min_s=1.0))
    assert ok  # every report ok and every vehicle stores its own mission (read in the child)
    # on a clean link nothing needs a re-send; a CPU stall of the child (the suite's other
    # workers) costs a few timer re-sends (9 of 1100 items at load 20), a duplicate chain or
    # per-vehicle polling hundreds: fewer than one per vehicle
    assert resends < 50, f"{resends} re-sends in {secs:.2f} s"

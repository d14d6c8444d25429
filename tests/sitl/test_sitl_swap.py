"""swap_missions against real ArduCopter and ArduPlane SITL flying in AUTO (speed-up 10).

One flight per vehicle type, three swaps in a row on SERIAL1 (the ground station under test),
watched by an independent raw pymavlink client on SERIAL0 (contract_client): a good swap
(verified, MISSION_CURRENT resume_seq, it flies on toward the new item without a mode change),
a swap refused mid-upload (the partial mission replaced by the old one, the current item set
back), and two whose restore is refused too (DO_REPOSITION to a safe point: GUIDED, flies there;
without a point, mode LOITER).
Skipped with the reason where SITL is absent.
"""
from __future__ import annotations

import pytest

from tests.support.contract_client import CMAC, M, ContractClient  # noqa: F401
from gcs.link.swap import SwapAction, swap_missions
from gcs.mission.items import Mission, MissionItem
from tests.sitl.test_contract_swap import (A_POINTS, AUTO, B_POINTS, CRUISE, MIN_MPS, dist, ll, mission,
                                record, same_points, take_off)

GUIDED = {"copter": 4, "plane": 15}
LOITER = {"copter": 5, "plane": 12}
UNKNOWN_CMD = 31999  # no autopilot knows it: MISSION_ACK UNSUPPORTED at that item


def as_mission(items, bad_at: int | None = None) -> Mission:
    """The contract client's item tuples as a gcs Mission of system 1."""
    out = [MissionItem(*it) for it in items]
    if bad_at is not None:
        t = list(items[bad_at])
        t[2] = UNKNOWN_CMD
        out[bad_at] = MissionItem(*t)
    return Mission(1, tuple(out))


def current(c: ContractClient) -> int:
    msg = c.recv("MISSION_CURRENT", 5.0)
    assert msg is not None
    return int(msg.seq)


@pytest.mark.parametrize("kind", ["copter", "plane"])
def test_swaps_on_a_flying_vehicle(sitl_fleet, kind):
    fleet = sitl_fleet(kind, sysids=(1,), speedup=10.0)
    gcs_url = fleet.by_sysid(1).serial_url(1)
    a, b = mission(kind, A_POINTS), mission(kind, B_POINTS)
    with ContractClient(fleet.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        take_off(c, kind, a)
        # 1. a good swap: verified, resumed at 2, flying on toward the new item 2
        r = swap_missions(gcs_url, {1: (as_mission(b), 2)}, old={1: as_mission(a)})[1]
        assert r.ok and r.action is SwapAction.SWAPPED, r.message
        print(f"\n{kind}: swap wall {r.seconds:.3f} s ({r.message})")
        c.flush()  # what came while the swap ran on the other port is old
        rows, _ = record(c, 25.0, kind)
        n2, e2, _ = B_POINTS[0]
        d = dist(rows, n2, e2)
        assert (rows[:, 5] == AUTO[kind]).all() and rows[:, 3].min() > 25.0
        assert rows[:, 4].min() >= MIN_MPS[kind] and d[-1] < d[0] - 0.5 * CRUISE[kind] * 25.0
        assert same_points(c.download(), b)
        # 2. refused at item 3: items 0..2 were stored, the old mission (b) goes back
        r = swap_missions(gcs_url, {1: (as_mission(a, bad_at=3), 2)}, old={1: as_mission(b)})[1]
        assert not r.ok and r.action is SwapAction.RESTORED, r.message
        print(f"{kind}: refused swap restored in {r.seconds:.3f} s ({r.message})")
        c.flush()
        # set back where it was; it may have flown on to the next item since
        assert same_points(c.download(), b) and current(c) in (r.current, r.current + 1)
        # 3. the restore refused too: hold at a safe point 400 m south-west of home
        safe = (*ll(-400.0, -400.0), 60.0)
        r = swap_missions(gcs_url, {1: (as_mission(a, bad_at=3), 2)},
                          old={1: as_mission(b, bad_at=2)}, hold_at={1: safe})[1]
        assert not r.ok and r.action is SwapAction.HOLD, r.message
        print(f"{kind}: hold after {r.seconds:.3f} s ({r.message})")
        c.flush()  # what came while the swap ran on the other port is old
        rows, _ = record(c, 30.0, kind)
        assert (rows[-20:, 5] == GUIDED[kind]).all() and rows[:, 3].min() > 25.0
        d = dist(rows, -400.0, -400.0)
        assert d[-1] < d[0] - 0.5 * CRUISE[kind] * 30.0 or d[-1] < 150.0
        # 4. the same without a safe point: mode LOITER where it is
        r = swap_missions(gcs_url, {1: (as_mission(a, bad_at=3), 2)},
                          old={1: as_mission(b, bad_at=2)})[1]
        assert not r.ok and r.action is SwapAction.HOLD and "LOITER" in r.message, r.message
        c.flush()  # what came while the swap ran on the other port is old
        rows, _ = record(c, 10.0, kind)
        assert (rows[-5:, 5] == LOITER[kind]).all() and rows[:, 3].min() > 25.0

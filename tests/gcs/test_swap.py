"""swap_missions against mock ArduPilot vehicles flying in AUTO.

The vehicles are set flying and checked afterwards by the mock's own raw ground side
(sitl_mock.testing.GroundSide: pymavlink, independent of gcs.link) and the fleet's state: what
the vehicle holds (a download), its current item, its mode, and where it flies.
"""
from __future__ import annotations

import math

import pymap3d
import pytest
from pymavlink.dialects.v20 import common as m

from gcs.link.settings import UploadSettings
from gcs.link.swap import SwapAction, swap_missions
from gcs.mission.items import Mission, MissionItem
from sitl_mock import MockFleet
from sitl_mock.testing import GroundSide, wait_for

HOME = (-35.3632621, 149.1652374, 584.0)
R = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
PLANE_AUTO = 10
SYSIDS = (1, 2, 3)


def ll(n_m: float, e_m: float) -> tuple[int, int]:
    """degE7 latitude, longitude ``n_m`` north and ``e_m`` east of HOME."""
    lat, lon, _ = pymap3d.enu2geodetic(e_m, n_m, 0.0, *HOME)
    return round(float(lat) * 1e7), round(float(lon) * 1e7)


def mission(sysid: int, points, bad_at: int | None = None) -> Mission:
    """Home, take-off to 40 m, NAV_WAYPOINTs at (north m, east m), a LOITER_UNLIM over home;
    ``bad_at``: that seq gets a command no autopilot knows (refused mid-upload)."""
    items = [MissionItem(0, m.MAV_FRAME_GLOBAL_INT, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                         *ll(0, 0), HOME[2]),
             MissionItem(1, R, m.MAV_CMD_NAV_TAKEOFF, 0, 1, 15.0, 0, 0, 0, *ll(0, 0), 40.0)]
    for n, e in points:
        items.append(MissionItem(len(items), R, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                                 *ll(n, e), 40.0))
    items.append(MissionItem(len(items), R, m.MAV_CMD_NAV_LOITER_UNLIM, 0, 1, 0, 0, 0, 0,
                             *ll(0, 0), 40.0))
    if bad_at is not None:
        items[bad_at] = MissionItem(bad_at, R, 31999, 0, 1, 0, 0, 0, 0, *ll(0, 0), 40.0)
    return Mission(sysid, tuple(items))


OLD = [(4000.0, 0.0), (4000.0, 1000.0)]
NEW = [(900.0, 900.0), (300.0, 1500.0)]


@pytest.fixture
def flying():
    """Three mock ArduPlanes at speed-up 20 flying OLD in AUTO toward item 2, with the ground
    side that set them up; yields (fleet, {sysid: GroundSide})."""
    with MockFleet(sysids=SYSIDS, personality="ardupilot", vehicle="plane", speedup=20.0,
                   port_per_vehicle=True, boot_no_space_s=0, homes={s: HOME for s in SYSIDS},
                   max_wall_rate_hz=200.0) as fleet:
        sides = {s: GroundSide(fleet.ports[s]) for s in SYSIDS}
        try:
            for s, gs in sides.items():
                gs.hello()
                ack = gs.upload(s, mission(s, OLD).items)[0]
                assert ack is not None and ack.type == m.MAV_MISSION_ACCEPTED
                assert gs.command(s, m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                  PLANE_AUTO).result == m.MAV_RESULT_ACCEPTED
                assert gs.command(s, m.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
            for s in SYSIDS:
                assert wait_for(lambda s=s: fleet.state(s)["seq"] == 2, 30.0)
            yield fleet, sides
        finally:
            for gs in sides.values():
                gs.close()


def dist_m(fleet, sysid: int, n: float, e: float) -> float:
    """Horizontal distance (m) of the vehicle from (north, east) of HOME."""
    st = fleet.state(sysid)
    pe, pn, _ = pymap3d.geodetic2enu(st["lat"], st["lon"], HOME[2], *HOME)
    return math.hypot(pe - e, pn - n)


def holds(gs: GroundSide, sysid: int, want: Mission) -> bool:
    """The vehicle's download equals ``want`` in command and position (seq 1.., 0 is home)."""
    gs.drain()  # the mock answers every peer of its port: forget the uploader's downloads
    items, _ = gs.download(sysid)
    return items is not None and len(items) == len(want) and all(
        (g.command, g.x, g.y) == (w.command, w.x, w.y) for g, w in zip(items[1:], want.items[1:]))


def test_loss_free_swap_flies_the_new_missions(flying):
    fleet, sides = flying
    urls = {s: fleet.urls[s] for s in SYSIDS}
    new = {s: mission(s, NEW) for s in SYSIDS}
    reports = swap_missions(urls, {s: (new[s], 2) for s in SYSIDS},
                            old={s: mission(s, OLD) for s in SYSIDS})
    for s in SYSIDS:
        r = reports[s]
        assert r.ok and r.action is SwapAction.SWAPPED, r.message
        assert r.upload.ok and r.current == 2 and r.seconds > 0
        st = fleet.state(s)
        assert st["mode"] == "AUTO" and st["armed"] and st["airborne"] and st["seq"] == 2
        assert holds(sides[s], s, new[s])
    # without a stop it flies on to the new item 2 (never near the old one 4 km north)
    for s in SYSIDS:
        assert wait_for(lambda s=s: dist_m(fleet, s, *NEW[0]) < 60.0, 30.0)
        assert dist_m(fleet, s, *OLD[0]) > 2500.0
        assert fleet.state(s)["speed_m_s"] > 15.0


def test_refused_mid_upload_restores_the_old_mission_and_its_current_item(flying):
    fleet, sides = flying
    old = mission(1, OLD)
    bad = mission(1, NEW, bad_at=3)  # items 0..2 are stored, then UNSUPPORTED
    reports = swap_missions({1: fleet.urls[1]}, {1: (bad, 2)}, old={1: old})
    r = reports[1]
    assert not r.ok and r.action is SwapAction.RESTORED, r.message
    assert r.upload.result.value == "unsupported" and r.restore.ok
    assert "keeps flying its old mission" in r.message
    st = fleet.state(1)
    assert st["mode"] == "AUTO" and st["seq"] == 2
    assert holds(sides[1], 1, old)
    d0 = dist_m(fleet, 1, *OLD[0])  # toward the old item 2 again
    assert wait_for(lambda: dist_m(fleet, 1, *OLD[0]) < d0 - 300.0, 30.0)


def test_unreachable_vehicle_keeps_flying_its_old_mission(flying):
    fleet, sides = flying
    fleet.set_faults(2, "from_gcs", silent=True)  # its radio hears nothing
    fast = UploadSettings(stall_timeout_s=1.0, upload_attempts=1, rto_initial_s=0.3)
    reports = swap_missions({2: fleet.urls[2]}, {2: (mission(2, NEW), 2)}, fast,
                            old={2: mission(2, OLD)})
    r = reports[2]
    assert not r.ok and r.action is SwapAction.KEPT, r.message
    assert "old mission" in r.message
    fleet.clear_faults(2)
    assert fleet.state(2)["mode"] == "AUTO" and holds(sides[2], 2, mission(2, OLD))


@pytest.mark.parametrize("hold_at", [None, (ll(-500, -500)[0] * 1e-7, ll(-500, -500)[1] * 1e-7,
                                            60.0)])
def test_failed_restore_holds_at_the_safe_point_or_loiters(flying, hold_at):
    fleet, sides = flying
    # the "old" mission the caller gives is refused too (an unknown command at seq 2)
    bad_new, bad_old = mission(3, NEW, bad_at=3), mission(3, OLD, bad_at=2)
    reports = swap_missions({3: fleet.urls[3]}, {3: (bad_new, 2)}, old={3: bad_old},
                            hold_at=None if hold_at is None else {3: hold_at})
    r = reports[3]
    assert not r.ok and r.action is SwapAction.HOLD, r.message
    assert r.hold_result is not None and r.hold_result.ok
    st = fleet.state(3)
    assert st["armed"] and st["airborne"]
    if hold_at is None:
        assert st["mode"] == "LOITER"
    else:
        assert st["mode"] == "GUIDED"
        assert wait_for(lambda: dist_m(fleet, 3, -500.0, -500.0) < 150.0, 60.0)


def test_swap_on_a_px4_vehicle():
    """PX4 (the mock's px4 personality: atomic upload, the uploaded item marked current, else
    its own seq, becomes current): the same swap, verified and resumed at 2."""
    with MockFleet(sysids=(7,), personality="px4", speedup=20.0, port_per_vehicle=True,
                   homes={7: HOME}) as fleet, GroundSide(fleet.ports[7]) as gs:
        gs.hello()
        assert gs.upload(7, mission(7, OLD).items)[0].type == m.MAV_MISSION_ACCEPTED
        assert gs.command(7, m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4,
                          4).result == m.MAV_RESULT_ACCEPTED  # AUTO.MISSION
        assert gs.command(7, m.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
        assert wait_for(lambda: fleet.state(7)["seq"] == 2, 30.0)
        new = mission(7, NEW)
        r = swap_missions({7: fleet.urls[7]}, {7: (new, 2)}, old={7: mission(7, OLD)})[7]
        assert r.ok and r.action is SwapAction.SWAPPED, r.message
        assert fleet.state(7)["seq"] == 2 and holds(gs, 7, new)
        assert wait_for(lambda: dist_m(fleet, 7, *NEW[0]) < 60.0, 30.0)


def test_swap_over_a_lossy_link_still_verifies(flying):
    """20 % of the datagrams lost each way (seeded): the uploader's retries carry the swap."""
    fleet, sides = flying
    fleet.set_faults(1, "both", loss=0.2)
    new = mission(1, NEW)
    r = swap_missions({1: fleet.urls[1]}, {1: (new, 2)}, old={1: mission(1, OLD)})[1]
    fleet.clear_faults(1)
    assert r.ok and r.action is SwapAction.SWAPPED, r.message
    assert fleet.state(1)["mode"] == "AUTO" and holds(sides[1], 1, new)



def test_px4_refused_upload_keeps_its_old_mission():
    """PX4's upload is atomic: an item refused mid-upload leaves the old mission untouched, so
    there is nothing to restore and it flies on."""
    with MockFleet(sysids=(8,), personality="px4", speedup=20.0, port_per_vehicle=True,
                   homes={8: HOME}) as fleet, GroundSide(fleet.ports[8]) as gs:
        gs.hello()
        assert gs.upload(8, mission(8, OLD).items)[0].type == m.MAV_MISSION_ACCEPTED
        assert gs.command(8, m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4,
                          4).result == m.MAV_RESULT_ACCEPTED
        assert gs.command(8, m.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
        assert wait_for(lambda: fleet.state(8)["seq"] == 2, 30.0)
        r = swap_missions({8: fleet.urls[8]}, {8: (mission(8, NEW, bad_at=3), 2)},
                          old={8: mission(8, OLD)})[8]
        assert r.action is SwapAction.KEPT and r.restore is None, r.message
        assert fleet.state(8)["seq"] == 2 and holds(gs, 8, mission(8, OLD))


@pytest.mark.parametrize("autopilot,mav_type,mode", [
    (m.MAV_AUTOPILOT_ARDUPILOTMEGA, m.MAV_TYPE_QUADROTOR, ("ardupilot", "copter")),
    (m.MAV_AUTOPILOT_ARDUPILOTMEGA, m.MAV_TYPE_FIXED_WING, ("ardupilot", "plane")),
    (m.MAV_AUTOPILOT_PX4, m.MAV_TYPE_FIXED_WING, ("px4", None))])
def test_loiter_hold_uses_each_autopilots_mode_numbers(autopilot, mav_type, mode):
    """Without a safe point the hold is DO_SET_MODE LOITER in the autopilot's own numbers
    (checked against the mock's mode tables, taken from ArduPilot / PX4)."""
    from gcs.link.swap import SwapJob
    from sitl_mock.personality import get_personality
    job = SwapJob(1, mission(1, NEW), 2, UploadSettings())
    job.autopilot, job.vehicle_type = autopilot, mav_type
    msg = job._hold_op().command_message()
    assert msg.command == m.MAV_CMD_DO_SET_MODE
    p = get_personality(*mode)
    assert p.mode_from_command(msg.param1, msg.param2, msg.param3) == "LOITER"


def test_a_stop_mid_swap_leaves_each_plane_a_whole_mission(flying):
    """Ctrl-C (a KeyboardInterrupt in the loop, as the signal raises it) while the new missions
    are part-way up: each swap is wound up (gcs.link.swap.SwapJob.stop), so every plane flies a
    whole mission, read back by the mock's own ground side: the new one, verified and set
    current, or its old one where nothing of the new had reached it."""
    from gcs.link.session import open_session
    from gcs.link.uploader import UploadStopped

    fleet, sides = flying
    new = {s: mission(s, NEW) for s in SYSIDS}
    items_out = []

    def hook(direction, msg, link, now):
        if direction == "out" and msg.get_type() == "MISSION_ITEM_INT":
            items_out.append(msg.target_system)
            if len(items_out) == 4:
                raise KeyboardInterrupt
    with open_session({s: fleet.urls[s] for s in SYSIDS}, list(SYSIDS), hooks=(hook,)) as ses:
        with pytest.raises(UploadStopped) as e:
            swap_missions(ses, {s: (new[s], 2) for s in SYSIDS}, old={s: mission(s, OLD) for s in SYSIDS})
    for s in SYSIDS:
        r = e.value.reports[s]
        assert r.action in (SwapAction.SWAPPED, SwapAction.KEPT), r.message
        want = new[s] if r.action is SwapAction.SWAPPED else mission(s, OLD)
        assert holds(sides[s], s, want), (s, r.message)
        assert fleet.state(s)["mode"] == "AUTO" and (r.action is SwapAction.KEPT or fleet.state(s)["seq"] == 2)
    assert SwapAction.SWAPPED in {r.action for r in e.value.reports.values()}  # one was part-way: finished

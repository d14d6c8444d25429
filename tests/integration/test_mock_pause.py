"""MockFleet.pause / resume over real UDP: while paused the vehicles stand still in simulated
time but their link is served (HEARTBEATs, answers); after it they fly on without a jump."""
import math

import pymap3d

from sitl_mock import FlightParams, Item, MockFleet
from sitl_mock._mav import mavlink2 as m
from sitl_mock.testing import GroundSide, wait_for

HOME = (47.397742, 8.545594, 488.0)
PARAMS = FlightParams(cruise_speed_m_s=15.0)


def mission():
    lat, lon, _ = pymap3d.enu2geodetic(0.0, 5000.0, 0.0, *HOME)
    return [Item(0, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_TAKEOFF, 0, 1, 0, 0, 0, 0,
                 round(HOME[0] * 1e7), round(HOME[1] * 1e7), 20.0),
            Item(1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                 round(lat * 1e7), round(lon * 1e7), 20.0)]


def test_paused_fleet_stands_still_answers_and_flies_on():
    with MockFleet(sysids=(1,), personality="px4", speedup=20.0, boot_no_space_s=0, homes={1: HOME},
                   flight=PARAMS) as fleet, GroundSide(fleet.ports[1]) as gs:
        fleet.set_mission(1, mission())
        assert gs.wait_heartbeat(1)
        assert gs.command(1, m.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == m.MAV_RESULT_ACCEPTED
        assert gs.command(1, m.MAV_CMD_MISSION_START).result == m.MAV_RESULT_ACCEPTED
        assert wait_for(lambda: fleet.state(1)["seq"] == 1, 30.0)  # on the long leg
        with fleet.paused():
            assert fleet.is_paused
            frozen = fleet.state(1)
            gs.drain()
            seen_from = len(gs.log)
            for _ in range(3):  # the link is served: HEARTBEATs on the wall clock, answers
                assert gs.recv("HEARTBEAT", timeout=3.0, src=1) is not None
                ack = gs.command(1, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT)
                assert ack is not None and ack.result == m.MAV_RESULT_ACCEPTED
                pos = gs.recv("GLOBAL_POSITION_INT", timeout=5.0, src=1)
                assert pos.time_boot_ms == frozen["time_boot_ms"]
                assert (pos.lat, pos.lon) == (round(frozen["lat"] * 1e7), round(frozen["lon"] * 1e7))
            assert fleet.state(1) == frozen
            assert all(p.time_boot_ms == frozen["time_boot_ms"] for p in gs.log[seen_from:]
                       if p.get_type() == "GLOBAL_POSITION_INT")  # no stream while paused
        assert not fleet.is_paused
        t_pause = frozen["time_boot_ms"] / 1000.0
        assert wait_for(lambda: fleet.sim_time_s(1) > t_pause + 5.0, 30.0)
        track = fleet.track(1)
    # across the pause the track goes on step by step: no gap in simulated time, no jump in space
    around = [s for s in track if t_pause - 2.0 <= s.time_s <= t_pause + 2.0]
    assert around[0].time_s < t_pause < around[-1].time_s
    for a, b in zip(around, around[1:]):
        dt = b.time_s - a.time_s
        assert math.isclose(dt, PARAMS.step_s, abs_tol=1e-6)
        e, n, _ = pymap3d.geodetic2enu(b.lat, b.lon, b.alt_amsl_m, a.lat, a.lon, a.alt_amsl_m)
        assert math.hypot(e, n) <= PARAMS.cruise_speed_m_s * dt * 1.01


def test_a_mission_uploaded_while_paused_is_flown_after_it():
    """Uploads are served while paused (the vehicle's own timers stand still, the ground side's
    re-sends carry it); the vehicle does not move until resume, then turns to the new leg."""
    with MockFleet(sysids=(1,), personality="px4", speedup=20.0, boot_no_space_s=0, homes={1: HOME},
                   flight=PARAMS) as fleet, GroundSide(fleet.ports[1]) as gs:
        fleet.set_mission(1, mission())
        assert gs.wait_heartbeat(1)
        assert gs.command(1, m.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == m.MAV_RESULT_ACCEPTED
        assert gs.command(1, m.MAV_CMD_MISSION_START).result == m.MAV_RESULT_ACCEPTED
        assert wait_for(lambda: fleet.state(1)["seq"] == 1, 30.0)  # flying north
        lat, lon, _ = pymap3d.enu2geodetic(5000.0, 0.0, 0.0, *HOME)
        east = mission()[:1] + [Item(1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT,
                                     0, 1, 0, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), 20.0)]
        with fleet.paused():
            frozen = fleet.state(1)
            ack, _, _ = gs.upload(1, east, timeout=20)
            assert ack is not None and ack.type == m.MAV_MISSION_ACCEPTED
            assert fleet.mission(1) == east and fleet.state(1) == frozen
        t_pause = frozen["time_boot_ms"] / 1000.0
        assert wait_for(lambda: fleet.sim_time_s(1) > t_pause + 30.0, 30.0)
        after = [s for s in fleet.track(1) if s.time_s > t_pause]
    assert abs(after[-1].heading_deg - 90.0) < 10.0  # on the new leg, east
    assert after[0].time_s - t_pause <= PARAMS.step_s + 1e-6  # no jump in time at the resume

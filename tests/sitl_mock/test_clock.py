"""The vehicles' clock on a fake wall clock: it stands still while paused and goes on from there,
so a paused flight continues exactly as an unpaused one."""
import pymap3d
import pytest

from sitl_mock import PX4, FlightParams, Item, MockVehicle
from sitl_mock._mav import MAVLink, mavlink2 as m
from sitl_mock.clock import VehicleClock

HOME = (47.397742, 8.545594, 488.0)


class Wall:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_time_a_starved_thread_loses_is_lost_not_caught_up():
    """VehicleClock.lose: the serving thread held off the CPU gives the lost wall time up (the
    clock goes on from where it stood that long ago); while paused there is nothing to lose."""
    wall = Wall()
    c = VehicleClock(wall)
    t0 = c.now()
    wall.t += 1.0
    c.lose(0.75)
    assert c.now() == pytest.approx(t0 + 0.25)
    wall.t += 1.0
    assert c.now() == pytest.approx(t0 + 1.25)  # runs on at the wall's rate
    c.pause()
    c.lose(5.0)
    wall.t += 1.0
    assert c.resume() == pytest.approx(t0 + 1.25)
    c.lose(-1.0)  # never gains
    assert c.now() == pytest.approx(t0 + 1.25)


def test_a_starved_fleet_loses_the_time_instead_of_jumping_ahead():
    """The serving thread held off for 1 s of wall time (here: its lock held) does not catch the
    vehicles up by 1 s x the speed-up afterwards: they lose all but MAX_CATCH_UP_WALL_S of it
    (an upper bound on what they flew: a busier machine only makes them lose more)."""
    import time

    from sitl_mock import MockFleet
    from sitl_mock.router import MAX_CATCH_UP_WALL_S

    speedup = 20.0
    with MockFleet(sysids=(1,), speedup=speedup, homes={1: HOME}) as fleet:
        fleet.sim_time_s(1)
        with fleet._lock:  # the thread cannot tick meanwhile
            t0 = fleet._vehicle(1).sim_s
            time.sleep(1.0)
            released = time.monotonic()
        deadline = released + 5.0
        while fleet.sim_time_s(1) <= t0 and time.monotonic() < deadline:
            time.sleep(0.01)  # the first tick after it
        gained = fleet.sim_time_s(1) - t0
        since = time.monotonic() - released  # wall time it may have flown since, at most
    # without the loss: 1 s x 20 = 20 s more than the time since the release allows
    assert MAX_CATCH_UP_WALL_S < 0.5 and 0 < gained <= speedup * (since + 0.5), (gained, since)


def test_clock_stands_still_while_paused_and_nests():
    wall = Wall()
    c = VehicleClock(wall)
    t0 = c.now()
    wall.t += 2.0
    assert c.now() == t0 + 2.0 and not c.paused
    assert c.pause() == t0 + 2.0
    wall.t += 5.0
    c.pause()  # nested
    wall.t += 5.0
    assert c.resume() == t0 + 2.0 and c.paused  # still paused: the outer pause holds
    wall.t += 1.0
    assert c.resume() == t0 + 2.0 and not c.paused
    wall.t += 3.0
    assert c.now() == t0 + 5.0
    with pytest.raises(RuntimeError):
        c.resume()


def _flying(clock, sent):
    v = MockVehicle(1, PX4, 100, HOME, 20.0, None, FlightParams(), sent.append, clock.now())
    lat, lon, _ = pymap3d.enu2geodetic(0.0, 3000.0, 0.0, *HOME)
    items = [Item(0, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_TAKEOFF, 0, 1, 0, 0, 0, 0,
                  round(HOME[0] * 1e7), round(HOME[1] * 1e7), 30.0),
             Item(1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                  round(lat * 1e7), round(lon * 1e7), 60.0)]
    v.mission.store[m.MAV_MISSION_TYPE_MISSION] = items
    enc = MAVLink(None, srcSystem=255, srcComponent=m.MAV_COMP_ID_MISSIONPLANNER)
    for cmd, p1 in ((m.MAV_CMD_COMPONENT_ARM_DISARM, 1), (m.MAV_CMD_MISSION_START, 0)):
        v.receive(m.MAVLink_command_long_message(1, 1, cmd, 0, p1, 0, 0, 0, 0, 0, 0).pack(enc),
                  clock.now())
    return v


def heartbeats(sent) -> int:
    parser = MAVLink(None)
    return sum(x.get_type() == "HEARTBEAT" for d in sent for x in parser.parse_buffer(d) or [])


def test_a_paused_vehicle_stands_still_and_then_flies_on_exactly():
    walls = Wall(), Wall()
    clocks = VehicleClock(walls[0]), VehicleClock(walls[1])
    sent = [], []
    paused, ref = _flying(clocks[0], sent[0]), _flying(clocks[1], sent[1])
    for k in range(300):  # 3 wall s at 20x: airborne, on the leg
        for w, c, v in zip(walls, clocks, (paused, ref)):
            w.t += 0.01
            v.tick(c.now(), w.t)
    assert paused.flight.body.airborne
    clocks[0].pause()
    before = (paused.sim_s, paused.flight.body.geodetic(), len(paused.track_samples))
    hb = heartbeats(sent[0])
    for _ in range(500):  # 5 wall s paused
        walls[0].t += 0.01
        paused.tick(clocks[0].now(), walls[0].t)
    assert (paused.sim_s, paused.flight.body.geodetic(), len(paused.track_samples)) == before
    assert heartbeats(sent[0]) >= hb + 4  # HEARTBEAT on the wall clock
    clocks[0].resume()
    for k in range(300):
        for w, c, v in zip(walls, clocks, (paused, ref)):
            w.t += 0.01
            v.tick(c.now(), w.t)
    assert paused.track_samples == ref.track_samples  # the same flight, sample for sample
    assert paused.time_boot_ms() == ref.time_boot_ms()

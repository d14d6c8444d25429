"""gcs.flight.landing on fake time: a sitl_mock ArduCopter flown up first (fly_missions, as in
test_control_fleet), left armed in the air at its goal, then land_airborne over the same fake link
and clock, the vehicle behind a script that loses ACKs or refuses RTL (no sockets, no sleeps)."""
from __future__ import annotations

import dataclasses

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.flight.control import ControlError
from gcs.flight.landing import WALL_SLACK_S, land_airborne

from tests.gcs.test_control_fleet import MODE, SPEEDUP, fleet, fly

RTL = 6  # ArduCopter's custom_mode (pymavlink's mode_mapping_acm)


def airborne(**kw):
    """A copter that flew its mission and is armed in the air at its goal (fake clock, net)."""
    clock, net, (v,) = fleet(**kw)
    assert fly(clock, net)[1].arrived
    assert v.v.armed and v.v.flight.body.u > 20.0  # still up there (m above home)
    v.got.clear()
    return clock, net, v


def land(clock, net):
    return land_airborne(net, [1], speedup=SPEEDUP, clock=clock, wait=net.wait)[0]


def rtl_sends(v):
    return [p for c, p in v.got if c == MODE]


def test_lands_and_disarms_one_note():
    clock, net, v = airborne()
    notes = land(clock, net)
    assert len(notes) == 1 and notes[0].startswith("vehicle 1 was still armed in the air (mode AUTO, 30 m above home)")
    assert "sent RTL; it landed at home and disarmed after" in notes[0]
    assert rtl_sends(v) == [RTL] and v.v.mode == "RTL" and not v.v.armed
    assert abs(v.v.flight.body.e) < 5.0 and abs(v.v.flight.body.n) < 5.0 and v.v.flight.body.u < 1.0  # at home


def test_a_disarmed_fleet_is_left_alone():
    clock, net, v = airborne()
    land(clock, net)
    v.got.clear()
    assert land(clock, net) == [] and v.got == []  # nothing commanded


def test_rtl_ack_lost_but_heartbeat_shows_rtl():
    clock, net, v = airborne()
    v.script[MODE] = ["lose_ack"] * 100  # every ACK to a mode change lost; only HEARTBEATs tell
    notes = land(clock, net)
    assert len(notes) == 1 and "it landed at home and disarmed" in notes[0]
    assert not v.v.armed
    # the HEARTBEAT (1 Hz) showing RTL confirmed it: at most the sends of 1 s, not all 6
    assert 1 <= len(rtl_sends(v)) <= 3 and set(rtl_sends(v)) == {RTL}


def test_rtl_refused_says_so_at_once():
    clock, net, v = airborne()
    v.script[MODE] = [mav.MAV_RESULT_DENIED]
    t0 = clock.t
    with pytest.raises(ControlError, match=r"^vehicle 1 was still armed in the air \(mode AUTO, 30 m above home\), "
                                           r"likely from an earlier flight: sent RTL, but mode RTL refused \(DENIED\)$") as e:
        land(clock, net)
    assert e.value.sysid == 1 and not e.value.unreachable
    assert rtl_sends(v) == [RTL] and v.v.armed and v.v.mode == "AUTO"
    assert clock.t - t0 < 5.0  # no wait for a landing that was never asked


def test_never_lands_is_bounded_and_says_so():
    clock, net, v = airborne()
    # an RTL that ends hovering over home (as ArduCopter with RTL_ALT_FINAL > 0): it never lands
    v.v.flight.params = dataclasses.replace(v.v.flight.params, kind="generic")
    t0 = clock.t
    with pytest.raises(ControlError, match=r"^vehicle 1 was still armed in the air \(mode AUTO, 30 m above home\); "
                                           r"sent RTL, but it had not landed and disarmed after (\d+) s of its time "
                                           r"\((\d+) s wall\)$") as e:
        land(clock, net)
    took = int(str(e.value).split("after ")[1].split(" s")[0])
    bound = 30.0 / 0.5 + 120.0  # its height / LAND_SPEED + slack (it is within 25 m of home)
    assert bound <= took <= bound + 10.0  # ended by its own time's bound
    assert clock.t - t0 < (bound + 10.0) / SPEEDUP + WALL_SLACK_S / 2  # before the wall bound
    assert rtl_sends(v) == [RTL] and v.v.mode == "RTL" and v.v.armed and v.v.flight.body.u > 20.0


# ------------------------------------------------------- joining a vehicle flying its mission

def _long_mission():
    """test_control_fleet's mission with its two waypoints 220 m and 440 m north: a copter is
    still on its way when joined."""
    from tests.gcs.test_control_fleet import LAT, mission_at

    m = mission_at(1)
    return dataclasses.replace(m, items=m.items[:2] + tuple(dataclasses.replace(it, x=LAT + 20000 * (k + 1))
                                                            for k, it in enumerate(m.items[2:])))


def _stopped_mid_mission(clock, net):
    """Fly vehicle 1's mission until it flies towards item 3 (of 0..3), then stop (as Ctrl-C
    would): the copter flies on in AUTO."""
    from gcs.flight.control import FlightStopped, fly_missions
    from tests.gcs.test_control_fleet import ST, home_of, upload

    ms = {1: _long_mission()}
    upload(clock, net, ms)

    def progress(sysid, log):
        if log.current_seq >= 3:
            raise KeyboardInterrupt
    with pytest.raises(FlightStopped):
        fly_missions(net, ms, homes={1: home_of(1) + (0.0,)}, settings=ST, progress=progress, clock=clock,
                     wait=net.wait)
    return ms


def test_a_copter_flying_its_plan_is_joined_and_followed_not_started_again():
    from gcs.flight.control import fly_missions
    from tests.gcs.test_control_fleet import ARM, ST, START, home_of

    clock, net, (v,) = fleet()
    ms = _stopped_mid_mission(clock, net)
    v.got.clear()
    notes, joins = land_airborne(net, [1], speedup=SPEEDUP, missions=ms, clock=clock, wait=net.wait)
    assert notes == [] and set(joins) == {1} and joins[1].seq == 3 and joins[1].mode == "AUTO", joins
    assert "joined, not started again; followed as it flies" in joins[1].line()
    logs = fly_missions(net, ms, homes={1: home_of(1) + (0.0,)}, settings=ST, joins=joins, clock=clock, wait=net.wait)
    assert logs[1].arrived and logs[1].joined_s is not None and logs[1].samples[0][0] >= logs[1].joined_s
    assert not [c for c, _ in v.got if c in (ARM, START, MODE)], v.got  # neither armed, started nor moded


def test_a_copter_flying_another_mission_is_brought_home_and_says_why():
    clock, net, (v,) = fleet()
    ms = _stopped_mid_mission(clock, net)
    other = {1: dataclasses.replace(ms[1], items=ms[1].items[:-1])}  # the plan's mission, one item short
    notes, joins = land_airborne(net, [1], speedup=SPEEDUP, missions=other, clock=clock, wait=net.wait)
    assert joins == {} and len(notes) == 1, notes
    assert "and it flies another mission than this plan's (" in notes[0] and "sent RTL; it landed at home" in notes[0]


def test_a_copter_at_the_end_of_its_plan_is_not_joined():
    from tests.gcs.test_control_fleet import mission_at

    clock, net, v = airborne()
    notes, joins = land_airborne(net, [1], speedup=SPEEDUP, missions={1: mission_at(1)}, clock=clock, wait=net.wait)
    assert joins == {} and "and it has finished this plan's mission (item " in notes[0], notes


def test_an_upload_leaves_a_vehicle_flying_its_plan_alone_and_refuses_one_flying_another():
    """``gcs fly``'s check before it uploads (gcs.flight.landing.joined_in_flight)."""
    from gcs.flight.landing import joined_in_flight

    clock, net, (v,) = fleet()
    ms = _stopped_mid_mission(clock, net)
    v.got.clear()
    joins = joined_in_flight(net, ms, clock=clock, wait=net.wait)
    assert set(joins) == {1} and "not uploaded again" in joins[1].upload_line()
    assert not [c for c, _ in v.got if c == MODE], v.got  # only asked where it is
    other = {1: dataclasses.replace(ms[1], items=ms[1].items[:-1])}
    with pytest.raises(ControlError, match=r"vehicle 1 \(copter\) is armed in the air \(mode AUTO, \d+ m above home\) "
                                           r"and it flies another mission than this plan's \(.*\); an upload now would "
                                           r"change the mission it flies: bring it home or land it first"):
        joined_in_flight(net, other, clock=clock, wait=net.wait)
    assert not [c for c, _ in v.got if c == MODE]  # nothing commanded

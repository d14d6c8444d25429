"""gcs.flight.control on fake time: discover and fly_missions over a fake link (no sockets, no
sleeps) to sitl_mock vehicles (an ArduCopter-like MockVehicle, its flight simulated at a
speed-up), each behind a script that loses COMMAND_ACKs, answers DENIED / TEMPORARILY_REJECTED /
IN_PROGRESS in its place, swallows commands, or never answers.  The mission goes up first with
the uploader's own jobs on the same fake link and clock."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.flight.control import ControlError, FlightSettings, HomeMismatch, fly_missions
from gcs.link.discovery import discover
from gcs.link.job import VehicleJob
from gcs.link.uploader import run_jobs
from gcs.link.settings import UploadSettings
from gcs.mission.items import Mission, MissionItem
from sitl_mock.personality import get_personality
from sitl_mock.vehicle import MockVehicle

from tests.support.fake_link import FakeClock, FakeNet, session

HOME = (-35.363261, 149.16523, 584.0)
LAT, LON = round(HOME[0] * 1e7), round(HOME[1] * 1e7)
SPEEDUP = 10.0
ST = FlightSettings(speedup=SPEEDUP, tail_s=2.0, time_limit_s=300.0)
MODE, ARM, START = mav.MAV_CMD_DO_SET_MODE, mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_CMD_MISSION_START
INTERVAL = mav.MAV_CMD_SET_MESSAGE_INTERVAL


def mission(sysid=1):
    def it(seq, cmd, x=LAT, z=30.0, frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
        return MissionItem(seq, frame, cmd, 0, 1, 0.0, 0.0, 0.0, 0.0, x, LON, z, 0)
    return Mission(sysid, (it(0, mav.MAV_CMD_NAV_WAYPOINT, z=HOME[2], frame=mav.MAV_FRAME_GLOBAL_INT),
                           it(1, mav.MAV_CMD_NAV_TAKEOFF),
                           it(2, mav.MAV_CMD_NAV_WAYPOINT, x=LAT + 1000),
                           it(3, mav.MAV_CMD_NAV_WAYPOINT, x=LAT + 2000)))


class Scripted:
    """A MockVehicle behind a script, as FakeNet sees a vehicle (``receive`` / ``tick``).

    ``script[command]``: what happens to its successive COMMAND_LONGs: "pass" (the vehicle
    gets it), "drop" (lost on the way), "lose_ack" (the vehicle gets it, its ACK is lost),
    "in_progress" (an IN_PROGRESS ACK, then the vehicle gets it), "fake_accept" (ACCEPTED by
    the script, the vehicle never gets it), "elsewhere" (lost, and an ACCEPTED addressed to
    another ground station comes), or a MAV_RESULT the script answers with; once the
    list is used up, "pass" (or ``default``).  ``silent``: no HEARTBEAT, no answer at all."""

    def __init__(self, net, sysid=1, home=HOME, default="pass", vehicle="copter"):
        self.net, self.sysid, self.default = net, sysid, default
        self.script: dict[int, list] = {}
        self.got: list[tuple[int, int]] = []  # (command, custom mode or param1) the GCS sent
        self.silent = False
        self._lose = 0
        self.tx = mav.MAVLink(None, srcSystem=sysid, srcComponent=mav.MAV_COMP_ID_AUTOPILOT1)
        self.parser = mav.MAVLink(None)
        self.v = MockVehicle(sysid, get_personality("ardupilot", vehicle), 100, home, SPEEDUP, None,
                             None, self._emit, net.clock.t)

    def _emit(self, buf):
        if self.silent:
            return
        msg = (self.parser.parse_buffer(buf) or [None])[0]
        if msg is not None and msg.get_type() == "COMMAND_ACK" and self._lose:
            self._lose -= 1
            return
        self.net.to_gcs(buf)

    def _ack(self, command, result, gcs=255):
        self.net.to_gcs(mav.MAVLink_command_ack_message(command, result, 0, 0, gcs, 190).pack(self.tx))

    def receive(self, buf, now):
        if self.silent:
            return
        msg = (mav.MAVLink(None).parse_buffer(buf) or [None])[0]
        if msg is not None and msg.get_type() == "COMMAND_LONG" and msg.target_system == self.sysid:
            c = int(msg.command)
            self.got.append((c, int(msg.param2 if c == MODE else msg.param1)))
            todo = self.script.get(c)
            act = todo.pop(0) if todo else self.default
            if act == "drop":
                return
            if act == "lose_ack":
                self._lose = 1
            elif act == "in_progress":
                self._ack(c, mav.MAV_RESULT_IN_PROGRESS)
            elif act == "fake_accept":
                return self._ack(c, mav.MAV_RESULT_ACCEPTED)
            elif act == "elsewhere":
                return self._ack(c, mav.MAV_RESULT_ACCEPTED, gcs=254)
            elif act != "pass":
                return self._ack(c, act)
        self.v.receive(buf, now)

    def tick(self, now):
        self.v.tick(now)

    def flow(self, commands=(MODE, ARM, START)):
        return [(c, p) for c, p in self.got if c in commands]


def fleet(n=1, **kw):
    clock = FakeClock()
    net = FakeNet(clock, latency_s=0.002)
    vs = [Scripted(net, s, home=home_of(s), **kw) for s in range(1, n + 1)]
    for v in vs:
        net.add(v)
    return clock, net, vs


def upload(clock, net, ms):
    jobs = {s: VehicleJob(s, UploadSettings(), mission=m) for s, m in ms.items()}
    run_jobs(session(net), jobs, UploadSettings(), max_seconds=60)
    assert all(j.report.ok for j in jobs.values()), [j.report for j in jobs.values()]


def home_of(sysid):
    return (HOME[0] + 0.01 * (sysid - 1), HOME[1], HOME[2])


def mission_at(sysid):
    m = mission(sysid)
    dlat = round(0.01 * (sysid - 1) * 1e7)
    return Mission(sysid, tuple(MissionItem(**{**it.__dict__, "x": it.x + dlat}) for it in m.items))


def fly(clock, net, settings=ST, sysids=(1,), homes=None):
    ms = {s: mission_at(s) for s in sysids}
    upload(clock, net, ms)
    homes = homes or {s: home_of(s) + (0.0,) for s in sysids}
    return fly_missions(net, ms, homes=homes, settings=settings, clock=clock, wait=net.wait)


COPTER_FLOW = [(MODE, 4), (ARM, 1), (MODE, 3), (START, 0)]  # GUIDED, arm, AUTO, MISSION_START


def test_copter_flies_its_mission_on_fake_time():
    clock, net, (v,) = fleet()
    logs = fly(clock, net)
    log = logs[1]
    assert log.arrived and log.kind == "copter" and log.message == ""
    assert v.flow() == COPTER_FLOW
    assert sum(1 for c, _ in v.got if c == INTERVAL) == 6  # position + the 5 streams, each once
    assert log.takeoff_end_s is not None and log.samples[-1][0] - log.start_s > 10.0  # of its time
    assert v.v.armed and v.v.mode == "AUTO"
    assert clock.t > 2.0 and log.finished_wall == clock.t  # the injected clock's seconds


def test_lost_acks_are_resent_and_it_still_flies():
    clock, net, (v,) = fleet()
    for c in (INTERVAL, MODE, ARM, START):
        v.script[c] = ["lose_ack", "lose_ack"]
    log = fly(clock, net)[1]
    assert log.arrived
    # each lost ACK cost one re-send of the same command: arm x3, MISSION_START x3; GUIDED x2
    # (its second ACK lost too, but the HEARTBEAT showing GUIDED confirmed it before a third
    # send), AUTO x1 (the two losses of the mode script were GUIDED's)
    assert v.flow() == [(MODE, 4)] * 2 + [(ARM, 1)] * 3 + [(MODE, 3)] + [(START, 0)] * 3
    assert sum(1 for c, _ in v.got if c == INTERVAL) == 6 + 2  # the first interval's two losses


def test_temporarily_rejected_and_in_progress_are_waited_out():
    clock, net, (v,) = fleet()
    v.script[ARM] = [mav.MAV_RESULT_TEMPORARILY_REJECTED, mav.MAV_RESULT_TEMPORARILY_REJECTED]
    v.script[START] = ["in_progress"]
    log = fly(clock, net)[1]
    assert log.arrived
    assert v.flow() == [(MODE, 4), (ARM, 1), (ARM, 1), (ARM, 1), (MODE, 3), (START, 0)]


def test_an_ack_to_another_ground_station_does_not_count():
    clock, net, (v,) = fleet()
    v.script[ARM] = ["elsewhere"]
    assert fly(clock, net)[1].arrived
    assert v.flow() == [(MODE, 4), (ARM, 1), (ARM, 1), (MODE, 3), (START, 0)]


def test_arm_denied_ends_the_flight_before_anything_flies():
    clock, net, (v,) = fleet()
    v.script[ARM] = [mav.MAV_RESULT_DENIED]
    with pytest.raises(ControlError, match=r"^vehicle 1: arm refused \(DENIED\)$") as e:
        fly(clock, net)
    assert not e.value.unreachable and e.value.sysid == 1
    assert v.flow() == [(MODE, 4), (ARM, 1)] and not v.v.armed


def test_a_vehicle_that_takes_no_command_is_unreachable_after_the_attempts():
    clock, net, (v,) = fleet()
    upload(clock, net, {1: mission()})
    v.script[INTERVAL] = ["drop"] * 100
    v.got.clear()
    t0 = clock.t
    with pytest.raises(ControlError, match="vehicle 1: no COMMAND_ACK to telemetry interval after 6 attempts") as e:
        fly_missions(net, {1: mission()}, settings=ST, clock=clock, wait=net.wait)
    assert e.value.unreachable
    assert v.got == [(INTERVAL, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT)] * 6
    assert 2.5 <= clock.t - t0 < 5.0  # 6 sends 0.5 s apart (after its first HEARTBEAT), on fake time


def test_a_silent_vehicle_is_not_heard():
    clock, net, (v,) = fleet()
    v.silent = True
    t0 = clock.t
    with pytest.raises(ControlError, match="vehicle 1: no HEARTBEAT within 5 s") as e:
        fly_missions(net, {1: mission()}, settings=ST, clock=clock, wait=net.wait)
    assert e.value.unreachable and v.got == []
    assert ST.discover_timeout_s <= clock.t - t0 < ST.discover_timeout_s + 0.1


def test_a_mode_accepted_but_not_taken_is_resent_then_fails():
    clock, net, (v,) = fleet()
    v.script[MODE] = ["fake_accept"] * 100  # ACCEPTED, yet its HEARTBEAT stays in STABILIZE
    with pytest.raises(ControlError, match="vehicle 1: mode GUIDED accepted, but HEARTBEAT shows mode STABILIZE"):
        fly(clock, net)
    assert v.flow() == [(MODE, 4)] * 6 and not v.v.armed


def test_plane_auto_confirmed_by_heartbeat_then_arm():
    clock, net, (v,) = fleet(vehicle="plane")
    log = fly(clock, net)[1]
    assert log.arrived and log.kind == "plane"
    assert v.flow() == [(MODE, 10), (ARM, 1)]  # ArduPlane AUTO (10), then arm: it launches


def test_two_copters_start_together_and_both_arrive():
    clock, net, vs = fleet(2)
    vs[1].script[MODE] = ["drop"] * 3  # vehicle 2's GUIDED takes 3 re-sends (1.5 s) more
    logs = fly(clock, net, sysids=(1, 2))
    assert all(lg.arrived for lg in logs.values())
    assert vs[0].flow() == COPTER_FLOW and vs[1].flow() == [(MODE, 4)] * 3 + COPTER_FLOW
    assert abs(logs[1].started_wall - logs[2].started_wall) < 0.2  # vehicle 1 waited for the common start


def test_a_wrong_home_commands_nothing_and_names_the_home():
    clock, net, vs = fleet(2)
    homes = {1: home_of(1) + (0.0,), 2: (home_of(2)[0] + 0.045, HOME[1], HOME[2], 0.0)}  # 5 km north
    with pytest.raises(HomeMismatch, match=r"^vehicle 2: its home .* is 500\d m .*--home -35\.3082610,149") as e:
        fly(clock, net, sysids=(1, 2), homes=homes)
    assert e.value.sysid == 2
    assert all(v.flow() == [] for v in vs)  # no mode, no arm, no start


def test_discover_finds_the_fleet_on_fake_time():
    clock, net, vs = fleet(3)
    vs[2].silent = True
    t0 = clock.t
    assert discover(net, timeout_s=3.0, clock=clock, wait=net.wait) == [1, 2]
    assert clock.t - t0 < 1.0  # 0.5 s after the last new one, not the whole timeout
    for v in vs:
        v.silent = True
    t0 = clock.t
    assert discover(net, timeout_s=3.0, clock=clock, wait=net.wait) == []
    assert clock.t - t0 == pytest.approx(3.0, abs=0.06)

"""The one receive loop (gcs.link.dispatcher) on fake time with scripted links: our HEARTBEAT
first and at its period, messages routed by source system (and to the fleet's operations),
traffic addressed to another ground station dropped, operations polled at their deadline,
registered while it runs, hooks that see every message in and out, the bound on the whole run."""
from __future__ import annotations

import math

from gcs.dialect import MAV
from gcs.link.dispatcher import Dispatcher, Operation
from gcs.link.session import Session


def wire(msg, sysid):
    """``msg`` as vehicle ``sysid`` sends it, parsed back (a header with its source)."""
    return MAV.MAVLink(None).parse_buffer(msg.pack(MAV.MAVLink(None, srcSystem=sysid, srcComponent=1)))[0]


def statustext(sysid, text="x"):
    return wire(MAV.MAVLink_statustext_message(MAV.MAV_SEVERITY_INFO, text.encode()), sysid)


class Script:
    """A link whose vehicles' messages arrive at set times of the fake clock."""

    def __init__(self, clock):
        self.clock, self.due, self.sent = clock, [], []

    def at(self, t, msg):
        self.due.append((t, msg))

    def send(self, msg):
        self.sent.append((self.clock.t, msg))

    def poll(self):
        now = self.clock.t
        out = [m for t, m in self.due if t <= now]
        self.due = [(t, m) for t, m in self.due if t > now]
        return out

    def fileno(self):
        return None


class Clock:
    def __init__(self):
        self.t = 0.0
        self.waits = []

    def __call__(self):
        return self.t

    def wait(self, links, timeout_s):
        self.waits.append(timeout_s)
        self.t += max(timeout_s, 1e-4)


class Recorder(Operation):
    """Keeps what it was given; done at ``end_s``; wants a poll every ``every_s``."""

    def __init__(self, sysid, end_s=1.0, every_s=math.inf, start_msgs=()):
        self.sysid, self.end_s, self.every_s = sysid, end_s, every_s
        self.got, self.polls, self.start_msgs = [], [], list(start_msgs)
        self.expired = None

    def start(self, now):
        self.deadline = min(self.end_s, now + self.every_s)
        return self.start_msgs

    def on_message(self, msg, now):
        self.got.append((msg.get_srcSystem(), msg.get_type()))
        return []

    def poll(self, now):
        self.polls.append(now)
        if now >= self.end_s:
            self.done = True
        self.deadline = math.inf if self.done else min(self.end_s, now + self.every_s)
        return []

    def expire(self, now, why):
        self.expired = (now, why)
        self.done = True


def setup(sysids=(1, 2)):
    clock = Clock()
    link = Script(clock)
    session = Session(links={s: link for s in sysids}, clock=clock, wait=clock.wait)
    return clock, link, Dispatcher(session)


def test_heartbeat_before_anything_then_at_its_period():
    clock, link, d = setup()
    ping = MAV.MAVLink_ping_message(0, 0, 1, 1)
    d.add(Recorder(1, end_s=2.5, start_msgs=[ping]))
    d.run()
    kinds = [(round(t, 3), m.get_type()) for t, m in link.sent]
    assert kinds[:2] == [(0.0, "HEARTBEAT"), (0.0, "PING")]
    beats = [t for t, k in kinds if k == "HEARTBEAT"]
    assert len(beats) == 3 and all(b - a >= 1.0 for a, b in zip(beats, beats[1:]))


def test_messages_go_to_their_source_system_and_to_the_fleet_not_elsewhere():
    clock, link, d = setup()
    one, two, fleet = Recorder(1), Recorder(2), Recorder(None)
    for op in (one, two, fleet):
        d.add(op)
    link.at(0.1, statustext(1))
    link.at(0.1, statustext(2))
    link.at(0.1, statustext(3))  # not a vehicle of this session (no link for it)
    link.at(0.2, wire(MAV.MAVLink_mission_request_int_message(254, 190, 0, 0), 1))  # to another GCS
    link.at(0.2, wire(MAV.MAVLink_mission_request_int_message(255, 190, 0, 0), 2))  # to us
    d.run()
    assert one.got == [(1, "STATUSTEXT")]
    assert two.got == [(2, "STATUSTEXT"), (2, "MISSION_REQUEST_INT")]
    assert fleet.got == [(1, "STATUSTEXT"), (2, "STATUSTEXT"), (2, "MISSION_REQUEST_INT")]


def test_an_operation_is_polled_at_its_deadline_and_the_waits_are_bounded():
    clock, link, d = setup()
    op = Recorder(1, end_s=1.0, every_s=0.3)
    d.add(op)
    d.run()
    assert [round(t, 2) for t in op.polls] == [0.3, 0.6, 0.9, 1.0]
    assert max(clock.waits) <= 0.05 and op.done


def test_operations_registered_while_it_runs_start_at_once_and_hooks_see_all():
    clock, link, d = setup()
    seen = []
    d.add_hook(lambda direction, msg, lk, now: seen.append((direction, msg.get_type())))
    late = Recorder(2, end_s=2.0, start_msgs=[MAV.MAVLink_ping_message(0, 0, 2, 1)])

    class Starter(Recorder):
        def on_message(self, msg, now):
            d.add(late)  # e.g. a mission swap during a flight
            self.done = True
            return []

    d.add(Starter(1, end_s=10.0))
    link.at(0.5, statustext(1))
    link.at(1.0, statustext(2))
    d.run()
    assert late.got == [(2, "STATUSTEXT")] and late.done
    assert ("out", "PING") in seen and ("in", "STATUSTEXT") in seen and seen[0] == ("out", "HEARTBEAT")
    assert [m.get_type() for t, m in link.sent if m.get_type() == "PING"] == ["PING"]


def test_the_bound_on_the_whole_run_expires_what_still_runs():
    clock, link, d = setup()
    op = Recorder(1, end_s=math.inf)
    d.add(op)
    d.run(max_seconds=3.0)
    assert op.expired is not None and op.expired[0] >= 3.0 and op.expired[1] == "gave up after 3 s"
    assert d.running == []


def test_a_fleet_operation_sends_by_target_system():
    clock = Clock()
    a, b = Script(clock), Script(clock)
    d = Dispatcher(Session(links={1: a, 2: b}, clock=clock, wait=clock.wait))
    to_two = MAV.MAVLink_command_long_message(2, 1, MAV.MAV_CMD_REQUEST_MESSAGE, 0, 0, 0, 0, 0, 0, 0, 0)
    broadcast = MAV.MAVLink_ping_message(0, 0, 0, 0)
    d.add(Recorder(None, end_s=0.5, start_msgs=[to_two, broadcast]))
    d.run()
    sent_a = [m.get_type() for _, m in a.sent]
    sent_b = [m.get_type() for _, m in b.sent]
    assert "COMMAND_LONG" not in sent_a and "COMMAND_LONG" in sent_b
    assert "PING" in sent_a and "PING" in sent_b


def test_a_heartbeat_heard_is_kept_in_the_session():
    clock, link, d = setup()
    hb = wire(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_FIXED_WING, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0,
                                            MAV.MAV_STATE_ACTIVE, 3), 2)
    link.at(0.2, hb)
    d.add(Recorder(1, end_s=0.5))
    d.run()
    h = d.session.heard[2]
    assert (h.autopilot, h.mav_type, h.compid, h.signed) == (MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                             MAV.MAV_TYPE_FIXED_WING, 1, False)
    assert 0.2 <= h.at_s < 0.3

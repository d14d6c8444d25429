"""The operator's fleet commands as one operation of the loop, on fake time against scripted
ArduPilot vehicles: each outcome (confirmed, refused, silent, not heard, a plane asked to LAND,
a mode its type has not), several links tied to no sysid (each vehicle bound to its own once
heard), the status rounds, and what a vehicle's state says (mode names, items, link quality
from sequence gaps)."""
from __future__ import annotations

import math

from gcs.dialect import MAV, mavutil
from gcs.link.dispatcher import Dispatcher
from gcs.link.fleet_command import Action, FleetCommand, FleetStatus
from gcs.link.session import Session
from gcs.link.vehicle_state import VehicleState

LATENCY_S = 0.01
COPTER, PLANE = MAV.MAV_TYPE_QUADROTOR, MAV.MAV_TYPE_FIXED_WING


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t

    def wait(self, links, timeout_s):
        self.t += max(timeout_s, 1e-4)


class Vehicle:
    """An ArduPilot vehicle: HEARTBEAT at 1 Hz, commands answered by ``policy`` ("accept",
    "deny", "silent"), REQUEST_MESSAGE of its HEARTBEAT and position answered."""

    def __init__(self, sysid, mav_type, policy="accept", mode="STABILIZE", airborne=False):
        self.sysid, self.type, self.policy, self.airborne = sysid, mav_type, policy, airborne
        self.mode = mavutil.mode_mapping_byname(mav_type)[mode]
        self.armed = airborne
        self.packer = MAV.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.next_hb = 0.0
        self.commands = []

    def wire(self, msg):
        buf = msg.pack(self.packer)
        self.packer.seq = (self.packer.seq + 1) % 256  # (as its send does)
        return MAV.MAVLink(None).parse_buffer(buf)[0]

    def heartbeat(self):
        base = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        return self.wire(MAV.MAVLink_heartbeat_message(self.type, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.mode,
                                                       MAV.MAV_STATE_ACTIVE, 3))

    def command(self, m) -> list:
        self.commands.append(m.command)
        if self.policy == "silent":
            return []
        if m.command == MAV.MAV_CMD_REQUEST_MESSAGE:
            if int(m.param1) == MAV.MAVLINK_MSG_ID_HEARTBEAT:
                return [self.heartbeat()]
            if int(m.param1) == MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
                return [self.wire(MAV.MAVLink_global_position_int_message(1000, -353632610, 1491652300, 634000,
                                                                          50000 if self.airborne else 0, 0, 0, 0, 0))]
            return []
        result = MAV.MAV_RESULT_DENIED if self.policy == "deny" else MAV.MAV_RESULT_ACCEPTED
        if m.command == MAV.MAV_CMD_COMPONENT_ARM_DISARM and not m.param1 and self.airborne:
            result = MAV.MAV_RESULT_FAILED  # ArduPilot: not in the air
        if result == MAV.MAV_RESULT_ACCEPTED:
            if m.command == MAV.MAV_CMD_DO_SET_MODE:
                self.mode = int(m.param2)
            elif m.command == MAV.MAV_CMD_COMPONENT_ARM_DISARM:
                self.armed = bool(m.param1)
        return [self.wire(MAV.MAVLink_command_ack_message(m.command, result, 0, 0, 255, 190))]


class Net:
    """One link to some vehicles (a shared port, or one vehicle's own)."""

    def __init__(self, clock, *vehicles):
        self.clock, self.vehicles = clock, {v.sysid: v for v in vehicles}
        self.due = []

    def send(self, msg):
        v = self.vehicles.get(getattr(msg, "target_system", 0))
        if v is not None and msg.get_type() == "COMMAND_LONG":
            self.due += [(self.clock.t + LATENCY_S, m) for m in v.command(msg)]

    def poll(self):
        now = self.clock.t
        for v in self.vehicles.values():
            if now >= v.next_hb:
                self.due.append((now, v.heartbeat()))
                v.next_hb = now + 1.0
        out = [m for t, m in self.due if t <= now]
        self.due = [(t, m) for t, m in self.due if t > now]
        return out

    def fileno(self):
        return None


def run(op, *nets):
    clock = nets[0].clock
    d = Dispatcher(Session(others=tuple(nets), clock=clock, wait=clock.wait))
    d.add(op)
    d.run(max_seconds=60.0)
    return op


def test_each_vehicle_has_its_outcome():
    clock = Clock()
    vs = [Vehicle(1, COPTER, airborne=True), Vehicle(2, COPTER, "deny"), Vehicle(3, COPTER, "silent"),
          Vehicle(4, PLANE, airborne=True)]
    op = run(FleetCommand(Action.LAND, [1, 2, 3, 4, 5], listen_s=2.0), Net(clock, *vs))
    got = {s: o.result for s, o in op.outcomes.items()}
    assert got == {1: "ok", 2: "refused", 3: "no answer", 4: "refused", 5: "not heard"}
    assert op.outcomes[1].message == "mode LAND confirmed by HEARTBEAT" and vs[0].mode == 9
    assert op.outcomes[2].message == "mode LAND refused (DENIED)"
    assert "after 6 attempts" in op.outcomes[3].message
    assert "no LAND mode" in op.outcomes[4].message and MAV.MAV_CMD_DO_SET_MODE not in vs[3].commands
    assert op.outcomes[5].message == "no HEARTBEAT within 2 s"
    assert op.outcomes[1].seconds < 0.1  # the HEARTBEAT asked after the command, not the 1 Hz one


def test_every_vehicle_heard_when_no_sysids_are_given_and_each_on_its_own_link():
    clock = Clock()
    a, b = Vehicle(1, COPTER, airborne=True), Vehicle(2, PLANE, airborne=True)
    na, nb = Net(clock, a), Net(clock, b)
    op = run(FleetCommand(Action.RTL, None, listen_s=3.0), na, nb)
    assert {s: o.result for s, o in op.outcomes.items()} == {1: "ok", 2: "ok"}
    rtl = MAV.MAV_CMD_DO_SET_MODE
    assert a.commands.count(rtl) == 1 and b.commands.count(rtl) == 1  # each on its own link only
    assert clock.t < 3.0  # done half a second after the last new vehicle, not at the listening's end


def test_disarm_in_the_air_is_refused_and_forced_it_is_not():
    clock = Clock()
    v = Vehicle(1, COPTER, airborne=True)
    op = run(FleetCommand(Action.DISARM, [1]), Net(clock, v))
    assert op.outcomes[1].result == "refused" and v.armed
    v.airborne = False
    op = run(FleetCommand(Action.DISARM, [1], force=True), Net(clock, v))
    assert op.outcomes[1].ok and op.outcomes[1].message == "disarm confirmed by HEARTBEAT" and not v.armed


def test_a_mode_the_vehicle_type_has_not_is_refused_naming_the_ones_it_has():
    clock = Clock()
    op = run(FleetCommand(Action.MODE, [1], mode="fbwa"), Net(clock, Vehicle(1, COPTER)))
    assert op.outcomes[1].result == "refused" and op.outcomes[1].message.startswith("no mode FBWA for a copter (ACRO")
    op = run(FleetCommand(Action.MODE, [1], mode="fbwa"), Net(clock, Vehicle(1, PLANE)))
    assert op.outcomes[1].ok


def test_status_rounds_at_their_period():
    clock = Clock()
    seen = []
    op = FleetStatus([1, 2], listen_s=2.0, period_s=1.0, rounds=3,
                     on_round=lambda states, now: seen.append((round(now, 1), sorted(states))))
    run(op, Net(clock, Vehicle(1, COPTER), Vehicle(2, PLANE)))
    assert [s for _, s in seen] == [[1, 2]] * 3
    assert all(b - a >= 1.0 for (a, _), (b, _) in zip(seen, seen[1:]))
    assert op.states[1].pos is not None and op.states[2].mode == "STABILIZE" and op.states[2].kind == "plane"


def test_a_vehicles_state_in_words():
    v = Vehicle(1, COPTER, mode="AUTO", airborne=True)
    st = VehicleState(1)
    hb = v.heartbeat()
    st.update(hb, 0.0)
    v.packer.seq = (v.packer.seq + 3) % 256  # three frames lost on the way
    st.update(v.wire(MAV.MAVLink_mission_current_message(5, 22, 0, 0)), 0.5)
    st.update(v.heartbeat(), 1.0)
    assert st.mode == "AUTO" and st.armed and st.kind == "copter"
    assert st.lost == 3 and st.received == 3 and math.isclose(st.link_pct, 50.0)
    assert st.item() == "item 5/21" and st.line().startswith("mode AUTO, armed, item 5/21")
    st.update(v.wire(MAV.MAVLink_mission_current_message(22, 22, 0, 0)), 1.5)
    assert st.item() == "mission done (21 items)"
    assert st.link(2.0) == "57 % of messages, heard 0.5 s ago"  # 4 of 7
    assert VehicleState(2).line() == "not heard"

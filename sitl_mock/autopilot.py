"""What a mock vehicle does in each mode and with its mission: arming, modes, starting the
mission, the flight's events as telemetry, and a mission written while the vehicle flies it.

As ArduPilot does (measured on SITL, :mod:`sitl_mock.ardupilot`): arming refused until ready and
(Copter) in modes that may not arm; an ArduPlane armed in AUTO takes off, an ArduCopter waits
for MISSION_START; RTL flies home at its altitude, LAND lands here; DO_REPOSITION in the air
goes GUIDED and holds the point.  MISSION_ITEM_REACHED: not for NAV_TAKEOFF, but for executed
DO_CHANGE_SPEED items and every nav item that completes (PX4: nav items only).

In flight (measured on SITL, tests/sitl/test_contract_swap.py; ArduPilot's AP_Mission and
MissionItemProtocol): MISSION_COUNT truncates the stored mission and every item is stored as it
arrives, so an interrupted upload leaves a mix the vehicle flies.  The running nav command is
cached: ArduPlane flies it to the end and takes the items after it from the new mission;
ArduCopter's mission change detector restarts a running waypoint from storage as soon as the
current item or the next three change ("Auto mission changed, restarted command"), or says it
failed when the current seq is past the new end (then it finishes the cached item).  Neither
changes mode or the current seq.  At the end of its mission ArduPlane changes to RTL ("Mission
complete, changing mode to RTL"); ArduCopter hovers in AUTO.  PX4 (from its source, not
measured): the new mission replaces the old once complete; the item uploaded with current = 1
becomes current, else the vehicle flies on at its seq (clamped to the new mission).
"""
from __future__ import annotations

from . import ardupilot as ap
from ._mav import mavlink2 as m
from .geodesy import LocalFrame
from .items import MISSION, Item

#: MAV_CMD_COMPONENT_ARM_DISARM param2 that forces a disarm in the air (MAVLink's magic number).
FORCE_DISARM_MAGIC = 21196
#: ArduCopter's mission change detector watches the current item and the next ones.
COPTER_CHANGE_WINDOW = 3


class Autopilot:
    """The modes and mission logic of ``vehicle`` (its p, mode, armed, flight, mission, home,
    send, statustext, ready)."""

    def __init__(self, vehicle):
        self.v = vehicle
        self.reset()

    def reset(self) -> None:
        """A vehicle just booted: nothing flown yet."""
        self.flown_items = None  # the list the flight flies when it is the stored mission
        self.mission_ended = False  # ArduPlane's RTL at the end of its mission

    def ended_in_rtl(self) -> bool:
        """True after ArduPlane's end-of-mission RTL (MISSION_CURRENT stays COMPLETE)."""
        return self.mission_ended and self.v.flight.items is not self.flown_items

    # --- arming and modes --------------------------------------------------------------------
    def arm(self):
        """MAV_CMD_COMPONENT_ARM_DISARM param1 1: the result, and what follows the ACK."""
        v = self.v
        why = ap.arm_refusal(v.p.vehicle, v.mode, v.ready) if v.p.is_ardupilot and not v.armed else None
        if why is not None:
            v.statustext(m.MAV_SEVERITY_CRITICAL, why)
            return m.MAV_RESULT_FAILED, None
        v.armed = True
        return m.MAV_RESULT_ACCEPTED, self._armed

    def _armed(self) -> None:
        v = self.v
        if v.p.is_ardupilot:
            v.mission.write_home()
        if v.mode == "AUTO" and not v.p.is_copter:
            self.start_mission(None)

    def disarm(self, param2: float) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM param1 0: in the air only with the force magic."""
        v = self.v
        if v.flight.body.airborne and int(param2) != FORCE_DISARM_MAGIC:
            return m.MAV_RESULT_DENIED
        v.armed = False
        v.flight.stop()
        v.flight.body.airborne = False
        v.flight.body.speed_m_s = 0.0
        return m.MAV_RESULT_ACCEPTED

    def mode_refused(self, name: str) -> bool:
        """True when an armed ArduCopter may not enter ``name`` yet (no position estimate)."""
        v = self.v
        return v.p.is_ardupilot and v.armed and ap.mode_refusal(v.p.vehicle, name, v.ready)

    def set_mode(self, name: str) -> None:
        """Change to mode ``name``: AUTO flies the mission (a copter on the ground waits for
        MISSION_START), RTL flies home, LAND lands here, others stop following the mission."""
        v = self.v
        prev, v.mode = v.mode, name
        if name == "AUTO":
            # a copter on the ground waits for MISSION_START (its throttle is at zero)
            if v.p.is_copter and not v.flight.body.airborne:
                return
            if v.armed and (prev != "AUTO" or not v.flight.active):
                self.start_mission(None)
            return
        v.flight.stop()
        if not v.armed:
            return
        here_lat, here_lon, _ = v.flight.body.geodetic()
        if name == "RTL":
            rtl = Item(0, m.MAV_FRAME_MISSION, m.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 1, 0, 0, 0, 0,
                       0, 0, 0.0)
            v.flight.start([rtl], 0)
        elif name == "LAND" and v.flight.body.airborne:
            land = Item(0, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_LAND, 0, 1, 0, 0,
                        0, 0, round(here_lat * 1e7), round(here_lon * 1e7), 0.0)
            v.flight.start([land], 0)

    def first_nav_seq(self) -> int:
        """Where a mission starts: after ArduPilot's home (item 0)."""
        v = self.v
        return 1 if (v.p.seq0_is_home and len(v.mission.store[MISSION]) > 1) else 0

    def start_mission(self, first: int | None) -> None:
        """Fly the stored mission from ``first`` (None: the current item, past home)."""
        v = self.v
        self.mission_ended = False
        items = v.mission.flown()
        if not items or not v.armed:
            return
        if first is None:
            first = v.mission.current_seq
            if first == 0:
                first = self.first_nav_seq()
        events = v.flight.start(items, first)
        self.flown_items = v.flight.items
        self.handle_events(events)

    def reposition(self, p: list) -> int:
        """MAV_CMD_DO_REPOSITION (param2 bit MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, param5/6 lat /
        lon deg, param7 alt m above home): in the air, GUIDED to the point and hold there (a
        copter hovers, a plane circles); without the flag only in GUIDED (ArduPilot's rule).
        Returns the COMMAND_ACK result."""
        v = self.v
        if not (v.armed and v.flight.body.airborne):
            return m.MAV_RESULT_DENIED
        inside = not v.fence.destination_ok(p[4], p[5], float(p[6]))
        if inside and not v.p.is_copter:  # ArduPlane: a destination past the fence is DENIED
            return m.MAV_RESULT_DENIED
        if v.mode != "GUIDED" and not int(p[1]) & m.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE:
            return m.MAV_RESULT_DENIED
        if inside:  # ArduCopter: ModeGuided::set_destination fails
            return m.MAV_RESULT_FAILED
        self._hold_at(p[4], p[5], float(p[6]), float(p[2]) if p[2] == p[2] and p[2] > 0 else 0.0)
        return m.MAV_RESULT_ACCEPTED

    def _hold_at(self, lat: float, lon: float, rel_alt_m: float, radius_m: float = 0.0) -> None:
        """GUIDED to (lat, lon deg, m above home) and hold there (a copter hovers, a plane circles)."""
        v = self.v
        v.mode = "GUIDED"
        v.flight.stop()
        hold = Item(0, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_LOITER_UNLIM, 0, 1, 0.0,
                    0.0, radius_m, 0.0, round(lat * 1e7), round(lon * 1e7), rel_alt_m)
        self.handle_events(v.flight.start([hold], 0))

    def guided_to(self, e: float, n: float, u: float) -> None:
        """GUIDED to local (e, n) m of home at ``u`` m (ArduPlane's fence action GUIDED)."""
        lat, lon, _ = LocalFrame(self.v.flight.body.home).to_geodetic(e, n, 0.0)
        self._hold_at(lat, lon, u)

    # --- the flight's events -----------------------------------------------------------------
    def handle_events(self, events) -> None:
        """Report what the flight did: MISSION_CURRENT on a change of the current item (when
        streaming), MISSION_ITEM_REACHED, "Landed, disarmed"."""
        v = self.v
        on_stored = v.flight.items is self.flown_items
        for ev in events:
            if ev.kind == "current" and on_stored:
                if ev.seq != v.mission.current_seq:
                    v.mission.current_seq = ev.seq
                    if v.telemetry.streaming:
                        v.send(v.telemetry.mission_current())
            elif ev.kind in ("reached", "do") and on_stored:
                if self._reached_sent(ev):
                    v.send(m.MAVLink_mission_item_reached_message(ev.seq))
            elif ev.kind == "landed":
                v.armed = False
                v.statustext(m.MAV_SEVERITY_INFO, "Landed, disarmed")

    def _reached_sent(self, ev) -> bool:
        """ArduPilot reports executed DO_CHANGE_SPEED items but not the take-off; PX4 reports
        nav items only."""
        items = self.v.flight.items
        cmd = items[ev.seq].command if 0 <= ev.seq < len(items) else None
        if self.v.p.is_ardupilot:
            return cmd != m.MAV_CMD_NAV_TAKEOFF and (ev.kind == "reached"
                                                     or cmd == m.MAV_CMD_DO_CHANGE_SPEED)
        return ev.kind == "reached"

    def mission_end(self) -> None:
        """ArduPlane at the end of its mission in AUTO: RTL (ArduCopter hovers in AUTO)."""
        v, f = self.v, self.v.flight
        if v.p.is_ardupilot and f.params.kind == "plane" and v.mode == "AUTO" \
                and f.complete and f.body.airborne and f.active:
            v.statustext(m.MAV_SEVERITY_INFO, "Mission complete, changing mode to RTL")
            self.set_mode("RTL")
            self.mission_ended = True  # MISSION_CURRENT stays COMPLETE

    # --- the stored mission changed ----------------------------------------------------------
    def _flying_stored(self) -> bool:
        f = self.v.flight
        return f.active and self.v.mode == "AUTO" and f.items is self.flown_items

    def on_mission_change(self, mission_type: int) -> None:
        """MissionServer's on_change: the stored mission of ``mission_type`` changed."""
        v, f = self.v, self.v.flight
        if mission_type != MISSION or not self._flying_stored():
            return
        if not v.p.atomic:  # ArduPilot: items were taken as they came; current kept
            v.mission.current_seq = f.seq
            return
        # PX4 (source, not measured): the item uploaded with current=1 becomes current
        # (mavlink_mission.cpp _transfer_current_seq), else it keeps its seq, clamped
        new = list(v.mission.flown())
        if not new:
            return
        marked = [it.seq for it in new if it.current]
        seq = marked[-1] if marked else min(f.seq, len(new) - 1)
        f.items = self.flown_items = new
        if marked or seq != f.seq:
            self.handle_events(f.set_seq(seq))
        v.mission.current_seq = f.seq

    def on_set_current(self, seq: int) -> None:
        """MissionServer's on_current: MISSION_SET_CURRENT succeeded."""
        v, f = self.v, self.v.flight
        if f.active and v.mode == "AUTO":
            if not v.p.atomic and f.items is self.flown_items:
                # ArduPilot reads the new current item from storage, not its cached one
                f.items = self.flown_items = list(v.mission.flown())
            self.handle_events(f.set_seq(seq))
        v.send(v.telemetry.mission_current())

    def on_item_written(self, mission_type: int, seq: int) -> None:
        """MissionServer's on_written (ArduPilot): item ``seq`` (-1: truncated) was stored."""
        v, f = self.v, self.v.flight
        if mission_type != MISSION or not self._flying_stored():
            return
        cur = f.items[f.seq] if 0 <= f.seq < len(f.items) else None
        detect = (v.p.is_copter and not f.complete and cur is not None
                  and cur.command == m.MAV_CMD_NAV_WAYPOINT
                  and (seq < 0 or f.seq <= seq <= f.seq + COPTER_CHANGE_WINDOW))
        restarted, events = f.swap_items(v.mission.flown(), restart=detect)
        self.flown_items = f.items
        if detect:
            v.statustext(m.MAV_SEVERITY_CRITICAL, "Auto mission changed, restarted command"
                         if restarted else "Auto mission changed but failed to restart command")
        self.handle_events(events)

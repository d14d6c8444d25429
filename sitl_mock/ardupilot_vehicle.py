"""The ArduPilot-only parts of a mock vehicle (a mixin of MockVehicle), as measured on real SITL:
the boot window and GPS / EKF readiness counted from the first client message (SITL boots when
its first client connects), parameter changes re-deriving the flight limits, SETUP_SIGNING, and
which items get a MISSION_ITEM_REACHED, and a mission written while the vehicle flies it.

In flight (measured on SITL, tests/sitl/test_contract_swap.py; ArduPilot's AP_Mission and
MissionItemProtocol): MISSION_COUNT truncates the stored mission and every item is stored as it
arrives, so an interrupted upload leaves a mix the vehicle flies.  The running nav command is
cached: ArduPlane flies it to the end and takes the items after it from the new mission;
ArduCopter's mission change detector restarts a running waypoint from storage as soon as the
current item or the next three change ("Auto mission changed, restarted command"), or says it
failed when the current seq is past the new end (then it finishes the cached item).  Neither
changes mode or the current seq.  At the end of its mission ArduPlane changes to RTL ("Mission
complete, changing mode to RTL"); ArduCopter hovers in AUTO.
"""
from __future__ import annotations

from ._mav import mavlink2 as m
from .limits import ardupilot_flight
from .mission import Item


class ArduPilotMixin:
    """Needs the vehicle's p, sim_s, contact_sim_s, speedup, mission, params, flight, tx, guard."""

    def _first_contact(self, now: float) -> None:
        """The first client message: ArduPilot SITL boots then, so its boot window starts."""
        self.contact_sim_s = self.sim_s
        if self.p.is_ardupilot and self.p.boot_no_space_s > 0:
            self.mission.open_boot_window(now, self.p.boot_no_space_s / self.speedup,
                                          self.p.boot_silent_s / self.speedup)

    def _since_contact(self) -> float:
        return -1.0 if self.contact_sim_s is None else self.sim_s - self.contact_sim_s

    @property
    def ready(self) -> bool:
        """ArduPilot: the simulated GPS / EKF allow arming (``ready_s`` after first contact)."""
        return not self.p.is_ardupilot or self._since_contact() >= self.ready_s

    def _on_param(self, name: str, value: float) -> None:
        """A PARAM_SET changed ``name``: limits derived from the parameters follow at once."""
        if self._derive_flight:
            self.flight_params = ardupilot_flight(self.p.vehicle, self.params,
                                                  self.flight_params.step_s)
            self.flight.params = self.flight_params

    def _on_item_written(self, mission_type: int, seq: int) -> None:
        """ArduPilot stored item ``seq`` (-1: truncated) of the mission it may be flying."""
        f = self.flight
        if mission_type != 0 or not (f.active and self.mode == "AUTO") \
                or f.items is not self._flown_items:
            return
        cur = f.items[f.seq] if 0 <= f.seq < len(f.items) else None
        detect = (self._copter and not f.complete and cur is not None
                  and cur.command == m.MAV_CMD_NAV_WAYPOINT and (seq < 0 or f.seq <= seq <= f.seq + 3))
        restarted, events = f.swap_items(self.mission.flown(), restart=detect)
        self._flown_items = f.items
        if detect:
            self.statustext(m.MAV_SEVERITY_CRITICAL, "Auto mission changed, restarted command"
                            if restarted else "Auto mission changed but failed to restart command")
        self._handle_events(events)

    def _mission_end(self) -> None:
        """ArduPlane at the end of its mission in AUTO: RTL (ArduCopter hovers in AUTO)."""
        if self.p.is_ardupilot and self.flight.params.kind == "plane" and self.mode == "AUTO" \
                and self.flight.complete and self.flight.airborne and self.flight.active:
            self.statustext(m.MAV_SEVERITY_INFO, "Mission complete, changing mode to RTL")
            self._set_mode("RTL")
            self._mission_ended = True  # MISSION_CURRENT stays COMPLETE

    def _reposition(self, p: list) -> int:
        """MAV_CMD_DO_REPOSITION (param2 bit MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, param5/6 lat /
        lon deg, param7 alt m above home): in the air, GUIDED to the point and hold there (a
        copter hovers, a plane circles); without the flag only in GUIDED (ArduPilot's rule).
        Returns the COMMAND_ACK result."""
        if not (self.armed and self.flight.airborne):
            return m.MAV_RESULT_DENIED
        if self.mode != "GUIDED" and not int(p[1]) & m.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE:
            return m.MAV_RESULT_DENIED
        self.mode = "GUIDED"
        self.flight.stop()
        r = float(p[2]) if p[2] == p[2] and p[2] > 0 else 0.0
        hold = Item(0, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_LOITER_UNLIM, 0, 1, 0.0,
                    0.0, r, 0.0, round(p[4] * 1e7), round(p[5] * 1e7), float(p[6]))
        self._handle_events(self.flight.start([hold], 0))
        return m.MAV_RESULT_ACCEPTED

    @property
    def _copter(self) -> bool:
        return self.p.is_ardupilot and self.p.vehicle == "copter"

    def _reached_sent(self, ev) -> bool:
        """ArduPilot reports executed DO_CHANGE_SPEED items but not the take-off; PX4 reports
        nav items only."""
        items = self.flight.items
        cmd = items[ev.seq].command if 0 <= ev.seq < len(items) else None
        if self.p.is_ardupilot:
            return cmd != m.MAV_CMD_NAV_TAKEOFF and (ev.kind == "reached"
                                                     or cmd == m.MAV_CMD_DO_CHANGE_SPEED)
        return ev.kind == "reached"

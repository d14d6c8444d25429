"""One vehicle's way through a replay flight: hello, telemetry, ready, start, flying (see
:mod:`gcs.flight.control`, which runs one :class:`VehicleRun` per vehicle in its receive loop).

Everything here is driven by ``on_message(msg, now)`` and ``poll(now)`` (messages to send);
``now`` is wall-clock seconds, vehicle times are ``time_boot_ms`` / 1000.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from ..mission.items import Mission
from ..dialect import ARDUPILOT, MAV, mavutil
from .errors import ControlError  # noqa: F401  (re-exported: gcs.flight.control, landing)
from .route import RouteMixin
from ..link.command_op import drive, feed
from .attach import JoinMixin
from .flight_log import FlightLog  # noqa: F401  (re-exported: gcs.flight.control)
from .commands import (_Cmd, goal_seq, home_distance_m, start_sequence, takeoff_seq,  # noqa: F401
                       vehicle_kind)

START_ATTEMPTS = 3
HOME_REQUEST_S = 1.0  # wall seconds between HOME_POSITION requests until one comes
TELEMETRY_LOSS_S = 10.0  # wall seconds without GLOBAL_POSITION_INT that end a vehicle's run
ADAPTIVE_CAP = 3.0  # the in-flight extension of the time limit goes no further than this factor
NO_HEADING = 65535  # GLOBAL_POSITION_INT.hdg when the vehicle does not know it (UINT16_MAX)
STREAMS = ("MISSION_CURRENT", "SYS_STATUS", "GPS_RAW_INT", "EKF_STATUS_REPORT", "HOME_POSITION")
PREARM = MAV.MAV_SYS_STATUS_PREARM_CHECK
EKF_NEEDED = ARDUPILOT.EKF_ATTITUDE | ARDUPILOT.EKF_VELOCITY_HORIZ | ARDUPILOT.EKF_POS_HORIZ_ABS  # (ArduPilot's)


class RunPhase(enum.Enum):
    """Where a :class:`VehicleRun` is (its class docstring says what each does)."""

    HELLO = "hello"
    SETUP = "setup"
    READY = "ready"
    PRE = "pre"
    HOLD = "hold"
    STARTING = "starting"
    FLYING = "flying"


class HomeMismatch(ControlError):
    """A vehicle whose home is not its mission's home; nothing was flown."""


@dataclass(frozen=True)
class FlightSettings:
    """Tunables of a flight, in seconds of the vehicles' own time unless the comment says wall."""

    rate_hz: float = 4.0             # GLOBAL_POSITION_INT rate asked for (vehicle time)
    tail_s: float = 10.0             # recorded after the goal
    time_limit_s: float = 600.0      # from each vehicle's start to its goal
    ready_timeout_s: float = 300.0   # from the wait's first position to armable (GPS / EKF settle)
    speedup: float = 1.0             # expected vehicle s per wall s, until one is measured
    discover_timeout_s: float = 5.0  # wall: for each vehicle's first HEARTBEAT
    home_tolerance_m: float = 5.0    # SITL boots within centimetres of --home
    wall_slack_s: float = 30.0       # wall: added to the wall-clock bounds derived from the above
    adaptive_limit: bool = False     # extend time_limit_s for a slow vehicle still making progress


class VehicleRun(RouteMixin, JoinMixin):
    """The state machine of one vehicle: hello -> setup -> ready -> pre -> hold -> starting ->
    flying -> done.  ``poll`` raises :class:`ControlError` for a vehicle that cannot be flown."""

    def __init__(self, sysid: int, mission: Mission, home, st: FlightSettings, hint: str | None,
                 url: str, schedule=None, join=None):
        self.sysid, self.st, self.hint, self.url = sysid, st, hint, url
        self.join = join  # a gcs.flight.attach.Joining: flying its mission already, joined (not started)
        self.schedule = schedule  # a gcs.flight.schedule.ScheduleKeeper, or None: the mission's speed as is
        self.speed_type = next((int(it.param1) for it in mission.items
                                if it.command == MAV.MAV_CMD_DO_CHANGE_SPEED), MAV.SPEED_TYPE_GROUNDSPEED)
        self.home = home  # (lat, lon, alt m AMSL, heading) the vehicle must have, or None
        self.log = FlightLog(sysid, goal_seq(mission), takeoff_seq(mission),
                             hold_seq=next((it.seq for it in mission.items
                                            if it.command == MAV.MAV_CMD_NAV_LOITER_TIME), -1))
        self.time_limit_s = st.time_limit_s
        self._set_route(mission)
        self.route_t0: float = 0.0  # time flown when the route began (a swapped mission's later)
        self.await_seq: tuple[int, float] | None = None  # (resume seq, wall s) after a swap
        self.swapping = False  # its mission is being swapped: its progress waits (RouteMixin)
        self.keeper_paused = False  # the separation monitor commands its speed (gcs.flight.sepmon)
        self.phase = RunPhase.HELLO
        self.hb = None
        self.queue: list[_Cmd] = []
        self.final: list[_Cmd] = []
        self.expect: set[str] = set()
        self.last: dict[str, object] = {}
        self.arm_text = ""
        self.t0 = None
        self.phase_wall = 0.0
        self.ready_t0_s: float | None = None
        self.next_home_req = 0.0
        self.sample_wall = None
        self.held_wall: float | None = None  # since when its time stands still (a paused mock)
        self.start_attempts = 0
        self.start_ack_wall = None
        self.tail_until_s: float | None = None
        self.done = False
        self.home_ok = home is None  # its HOME_POSITION matched the mission's home
        self.cleared = False  # set by the loop once every vehicle's home is right

    @property
    def waiting_for_start(self) -> bool:
        return self.phase is RunPhase.HOLD

    def fail(self, text: str, unreachable: bool = False):
        raise ControlError(f"vehicle {self.sysid}: {text}", self.sysid, unreachable=unreachable)

    # -------------------------------------------------------------------------- receiving
    def on_message(self, msg, now: float, progress=None) -> None:
        t = msg.get_type()
        log = self.log
        if t in ("COMMAND_ACK", "HEARTBEAT"):
            feed(self.queue, msg, now, self._ended)  # an ACK, or a HEARTBEAT showing a mode
        if t == "HEARTBEAT":
            if msg.type == MAV.MAV_TYPE_GCS or msg.autopilot == MAV.MAV_AUTOPILOT_INVALID:
                return
            self.hb = msg
            log.mode, log.armed = mavutil.mode_string_v10(msg), bool(msg.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
            if self.phase is RunPhase.FLYING:
                self._check_still_started(msg, now)
        elif t == "STATUSTEXT":
            text = msg.text.rstrip("\x00")
            if text.startswith(("PreArm:", "Arm:")):
                self.arm_text = text
        elif t == "GLOBAL_POSITION_INT":
            if not log.add_position(msg):
                return  # reordered or from before a reboot: keep the track monotonic
            ts = log.samples[-1][0]
            self.sample_wall = now
            log.heading_deg = None if msg.hdg == NO_HEADING else msg.hdg / 100.0
            if self.schedule is not None and self._cruising():
                self.schedule.sample(math.hypot(msg.vx, msg.vy) / 100.0)
            if self.tail_until_s is not None and ts >= self.tail_until_s:
                self.done = True
            if progress is not None and log.started_wall is not None:
                progress(self.sysid, log)
        elif t == "MISSION_CURRENT" and not self.swapping:
            if log.started_wall is not None and not self._stale(int(msg.seq), now):
                log.passed_item(int(msg.seq))
                self._check_arrival()
        elif t == "MISSION_ITEM_REACHED" and not self.swapping:
            if log.started_wall is not None and self.await_seq is None:
                log.reached.setdefault(int(msg.seq), log.last_time_s if log.last_time_s is not None else 0.0)
                self._check_arrival()
        if t in STREAMS or t == "GLOBAL_POSITION_INT":
            self.last[t] = msg

    def _ended(self, c: _Cmd, now: float) -> None:
        """One command of the queue ended (gcs.link.command_op): a refusal or silence fails
        the run, unless the command is optional (silence too, once flying)."""
        if not c.ok:
            if c.unanswered and not (c.optional and self.phase is RunPhase.FLYING):
                self.fail(f"{c.message}", unreachable=True)
            if not c.unanswered and not c.optional:
                why = f": {self.arm_text}" if c.what == "arm" and self.arm_text else ""
                self.fail(f"{c.message}{why}")
        if c.ok and c.command == MAV.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.expect.add(ARDUPILOT.mavlink_map[int(c.params[0])].msgname)
        if not self.queue and self.phase is RunPhase.STARTING and self.join is not None:
            self._joined(now)
        elif not self.queue and self.phase is RunPhase.STARTING:
            self.log.start_s = self.log.last_time_s
            self.log.started_wall = self.start_ack_wall = now
            self.phase = RunPhase.FLYING

    def _check_arrival(self) -> None:
        if self.tail_until_s is None and self.log.arrived and self.log.goal_seq >= 0:
            self.tail_until_s = (self.log.last_time_s or 0.0) + self.st.tail_s

    def _check_still_started(self, hb, now: float) -> None:
        """A vehicle seen disarmed on the ground soon after its start never left: start again
        (a joined one is not started: its run ends)."""
        armed = bool(hb.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
        if self.join is not None and not armed and not self.log.arrived:
            self._stop(f"disarmed after it was joined ({self._where()})", now)
            return
        rel = self.log.samples[-1][4] if self.log.samples else 0.0
        if armed or self.log.arrived or rel > 2.0 or now - self.start_ack_wall < 0.05:
            return
        if self.start_attempts >= START_ATTEMPTS:
            why = f" ({self.arm_text})" if self.arm_text else ""
            self.fail(f"disarmed on the ground after {self.start_attempts} starts{why}")
        self.log.started_wall = None
        self.release(now)

    # -------------------------------------------------------------------------- sending
    def release(self, now: float) -> None:
        """The common start: send this vehicle's start commands now."""
        self.queue = list(start_sequence(self.sysid, self.hb)[1])
        self.start_attempts += 1
        self.phase = RunPhase.STARTING

    def poll(self, now: float) -> list:
        if self.t0 is None:
            self.t0 = self.phase_wall = now
        if self.done:
            return []
        self._PHASES[self.phase](self, now)
        out = drive(self.queue, now, self._ended)
        if self.phase is RunPhase.READY and now >= self.next_home_req and "HOME_POSITION" not in self.last:
            out.append(MAV.MAVLink_command_long_message(
                self.sysid, MAV.MAV_COMP_ID_AUTOPILOT1, MAV.MAV_CMD_REQUEST_MESSAGE, 0, MAV.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0))
            self.next_home_req = now + HOME_REQUEST_S
        return out

    def _goto(self, phase: "RunPhase", now: float) -> None:
        self.phase, self.phase_wall = phase, now
        if phase is RunPhase.READY:
            self.ready_t0_s = None  # the armable wait counts from here, not from the first position ever

    def _phase_hello(self, now: float) -> None:
        if self.hb is None:
            if now - self.t0 > self.st.discover_timeout_s:
                self.fail(f"no HEARTBEAT within {self.st.discover_timeout_s:g} s on {self.url}", unreachable=True)
            return
        self.log.kind = vehicle_kind(self.hb)
        us = 1e6 / self.st.rate_hz
        self.queue = [_Cmd(self.sysid, MAV.MAV_CMD_SET_MESSAGE_INTERVAL,
                           [MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, us], "telemetry interval")]
        self.queue += [_Cmd(self.sysid, MAV.MAV_CMD_SET_MESSAGE_INTERVAL,
                            [getattr(ARDUPILOT, f"MAVLINK_MSG_ID_{n}"), 1e6], f"{n} interval", optional=True)
                       for n in STREAMS]
        self._goto(RunPhase.SETUP, now)

    def _phase_setup(self, now: float) -> None:
        if not self.queue:
            self._goto(RunPhase.READY, now)

    def _not_ready(self) -> str | None:
        """Why the vehicle cannot arm yet, None when it can (by what it reports)."""
        if not self.log.samples:
            return "no GLOBAL_POSITION_INT"
        missing = [n for n in sorted(self.expect) if n not in self.last]
        if missing:
            return "no " + ", ".join(missing) + " yet"
        ss = self.last.get("SYS_STATUS")
        if ss is not None and ss.onboard_control_sensors_present & PREARM \
                and not ss.onboard_control_sensors_health & PREARM:
            return self.arm_text or "pre-arm checks failing (SYS_STATUS)"
        g = self.last.get("GPS_RAW_INT")
        if g is not None and g.fix_type < MAV.GPS_FIX_TYPE_3D_FIX:
            return f"no 3D GPS fix (GPS_RAW_INT fix_type {g.fix_type})"
        e = self.last.get("EKF_STATUS_REPORT")
        if e is not None and e.flags & EKF_NEEDED != EKF_NEEDED:
            return f"EKF not ready (EKF_STATUS_REPORT flags 0x{e.flags:x})"
        return None

    def _phase_ready(self, now: float) -> None:
        h = self.last.get("HOME_POSITION")
        if h is not None and self.home is not None:
            self._check_home(h)
        why = "no HOME_POSITION (home not set yet)" if h is None else self._not_ready()
        if why is None and self.cleared and self.join is not None:  # flying already: joined
            self._begin_join(now)
            return
        if why is None and self.cleared:  # every vehicle's home is right: prepare to start
            self.queue = list(start_sequence(self.sysid, self.hb)[0])
            self._goto(RunPhase.PRE, now)
            return
        if self.log.samples and self.ready_t0_s is None:
            self.ready_t0_s, self.ready_t0_wall = self.log.samples[-1][0], now
        waited = self.log.samples[-1][0] - self.ready_t0_s if self.log.samples else 0.0
        rate = self.st.speedup
        if self.ready_t0_s is not None and now - self.ready_t0_wall > 2.0 and waited > 0:
            rate = waited / (now - self.ready_t0_wall)  # the simulation's measured speed-up
        wall_cap = self.st.ready_timeout_s / max(rate, 1e-3) + self.st.wall_slack_s
        if waited > self.st.ready_timeout_s or now - self.phase_wall > wall_cap:
            why = why or "armable, but the other vehicles' homes were never all confirmed"
            self.fail(f"not armable after {waited:.0f} s of its time ({now - self.phase_wall:.0f} s wall): {why}")
        if self.sample_wall is None and now - self.phase_wall > TELEMETRY_LOSS_S:
            self.fail(f"no GLOBAL_POSITION_INT within {TELEMETRY_LOSS_S:g} s of asking for it")

    def _check_home(self, h) -> None:
        got = (h.latitude / 1e7, h.longitude / 1e7, h.altitude / 1000.0)
        want = tuple(self.home[:3])
        dh, dv = home_distance_m(got, want)
        if dh <= self.st.home_tolerance_m and dv <= self.st.home_tolerance_m:
            self.home_ok = True
            return
        hdg = self.home[3] if len(self.home) > 3 else 0.0
        fix = f"start its SITL with --home {want[0]:.7f},{want[1]:.7f},{want[2]:.2f},{hdg:.0f}"
        raise HomeMismatch(
            f"vehicle {self.sysid}: its home {got[0]:.7f},{got[1]:.7f},{got[2]:.1f} m is {dh:.0f} m "
            f"(horizontally; {dv:.1f} m vertically) from its mission's home; nothing flown: {fix}",
            self.sysid)

    def _phase_pre(self, now: float) -> None:
        if not self.queue:
            self._goto(RunPhase.HOLD, now)

    def _phase_hold(self, now: float) -> None:
        """Armable and prepared: waits for the common start (:meth:`release`, by fly_missions)."""

    def _phase_starting(self, now: float) -> None:
        """The start commands are queued; the last one's COMMAND_ACK moves it to flying (a
        joined vehicle with nothing to send: at once)."""
        if self.join is not None and not self.queue:
            self._joined(now)

    def hold_time(self, now: float) -> None:
        """Its time stands still from ``now`` (an in-process mock paused while the ground station
        re-plans): no telemetry is due and no wall time counts until :meth:`release_time`."""
        self.held_wall = now

    def release_time(self, now: float) -> None:
        """Its time runs again: the wall seconds it stood still are taken out of its wall clocks."""
        if self.held_wall is None:
            return
        d, self.held_wall = now - self.held_wall, None
        self.phase_wall += d
        self.sample_wall = None if self.sample_wall is None else self.sample_wall + d
        self.log.started_wall = None if self.log.started_wall is None else self.log.started_wall + d

    def _phase_flying(self, now: float) -> None:
        log = self.log
        if self.held_wall is not None:
            return
        if self.sample_wall is not None and now - self.sample_wall > TELEMETRY_LOSS_S:
            log.lost_link = True  # (the replay then stops the flight: gcs.app.stop)
            self._stop(f"no GLOBAL_POSITION_INT for {now - self.sample_wall:.0f} s wall (link lost?)", now)
            return
        flown = (log.last_time_s or 0.0) - (log.start_s if log.start_s is not None else log.last_time_s or 0.0)
        wall = now - log.started_wall
        if wall > 2.0 and flown > 0:
            log.speedup = flown / wall
        rate = log.speedup or self.st.speedup
        limit = self.time_limit_s
        if self.st.adaptive_limit:
            # a slower vehicle still on its way gets 1.25 x its projected arrival, at most 3 x the
            # limit: one that stopped making progress still runs out of time
            limit = min(max(limit, 1.25 * self._projected_s(flown)), ADAPTIVE_CAP * self.time_limit_s)
        self._keep_schedule(flown)
        if self.tail_until_s is None and (flown > limit or wall > limit / max(rate, 1e-3) + self.st.wall_slack_s):
            self._stop(f"did not reach its goal (item {log.goal_seq}) within the time limit of {limit:.0f} s of "
                       f"its time ({flown:.0f} s flown, {wall:.0f} s wall at {rate:.1f}x); {self._where()}", now)

    _PHASE_STARTING, _PHASE_FLYING = RunPhase.STARTING, RunPhase.FLYING  # (JoinMixin's)
    _PHASES = {RunPhase.HELLO: _phase_hello, RunPhase.SETUP: _phase_setup, RunPhase.READY: _phase_ready,
               RunPhase.PRE: _phase_pre, RunPhase.HOLD: _phase_hold, RunPhase.STARTING: _phase_starting,
               RunPhase.FLYING: _phase_flying}

    def _cruising(self) -> bool:
        """Started, past its take-off item and not yet at its goal."""
        log = self.log
        return (self.phase is RunPhase.FLYING and self.tail_until_s is None
                and (log.takeoff_seq < 0 or log.takeoff_end_s is not None))

    def _keep_schedule(self, flown: float) -> None:
        """Queue a DO_CHANGE_SPEED when the schedule keeper asks for one (gcs.flight.schedule)."""
        if self.schedule is None or self.queue or self.swapping or self.keeper_paused or not self._cruising():
            return
        cmd = self.schedule.update(flown, self._remaining_m()[0])
        if cmd is not None:
            self.queue.append(_Cmd(self.sysid, MAV.MAV_CMD_DO_CHANGE_SPEED, [self.speed_type, cmd, -1, 0],
                                   f"speed {cmd:.1f} m/s", optional=True))
            self.log.speed_commands.append(((self.log.last_time_s or 0.0) - (self.log.start_s or 0.0), cmd))

    def _stop(self, text: str, now: float) -> None:
        self.log.message = f"UAV {self.sysid}: {text}"
        self.done = True

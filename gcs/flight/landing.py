"""Vehicles still in the air from an earlier flight, found and brought home before a replay.

A replay starts every vehicle on the ground at its home.  After one, each vehicle is still armed
in the air at its goal (the mission's LOITER_UNLIM; ArduPlane's RTL circle).  Measured on
ArduPilot SITL 4.7 (this build, ArduCopter and ArduPlane): in the air, DO_SET_HOME is ACCEPTED
(home moves), a new mission and GUIDED / arm / AUTO / MISSION_START are all ACCEPTED, but the
vehicle stays at its current item ("Auto mission changed, restarted command"; MISSION_START does
not restart a running mission), so a second replay would "fly" from the goal.  ArduCopter in RTL
flies home, lands and disarms by itself ("SIM Hit ground", "Disarming motors", EXTENDED_SYS_STATE
ON_GROUND); ArduPlane in RTL circles home for ever.

:func:`land_airborne` therefore reads each vehicle's HEARTBEAT: an armed copter is sent RTL (a
:class:`~gcs.link.command_op.ModeOp`: re-sent until a HEARTBEAT shows RTL, its ACK lost or not)
and awaited until it reports disarmed (a bounded wait in its own time); an armed plane (or another
kind) is a :class:`ControlError` that says what to do.  Nothing is uploaded or flown here.
:class:`Landing` is the pure state machine (injected clock, as :mod:`gcs.flight.fleet`), a fleet
operation of the session's one loop (:class:`gcs.link.dispatcher.Dispatcher`); tests run it on
fake time (tests/gcs/test_landing_ops.py).
"""
from __future__ import annotations

import enum
import math

from ..dialect import MAV, mavutil
from ..link.dispatcher import Dispatcher, Operation
from ..link.session import session_for
from ..link.command_op import DEFAULT, CommandOp, CommandSettings, ModeOp, drive, feed
from .vehicle_run import ControlError, home_distance_m, vehicle_kind

ARMED = MAV.MAV_MODE_FLAG_SAFETY_ARMED
AUTOPILOT = MAV.MAV_COMP_ID_AUTOPILOT1
RTL_SPEED_M_S = 5.0    # the slowest return speed allowed for (ArduCopter's default is 10 m/s)
LAND_SPEED_M_S = 0.5   # and descent (its LAND_SPEED below 10 m; 1.5 m/s above)
SLACK_S = 120.0        # vehicle seconds on top (RTL_LOIT_TIME, the touch-down, the disarm delay)
LOCATE_S = 3.0         # s (injected clock) to hear where the armed ones are, before RTL
WALL_SLACK_S = 30.0    # s on top of the wall bound of the wait (the RTL bound / speed-up)


def _state(msg, st: dict) -> None:
    """Keep the last HEARTBEAT (autopilot) and GLOBAL_POSITION_INT of one vehicle in ``st``."""
    t = msg.get_type()
    if t == "HEARTBEAT" and msg.get_srcComponent() == AUTOPILOT and msg.type != MAV.MAV_TYPE_GCS:
        st["hb"] = msg
    elif t == "GLOBAL_POSITION_INT":
        st["pos"] = msg
    elif t == "HOME_POSITION":
        st["home"] = msg


def _where(st: dict) -> str:
    """'mode AUTO, 416 m above home' from the last messages of one vehicle."""
    hb, pos = st["hb"], st.get("pos")
    modes = {v: k for k, v in (mavutil.mode_mapping_byname(hb.type) or {}).items()}
    text = f"mode {modes.get(hb.custom_mode, hb.custom_mode)}"
    return text + (f", {pos.relative_alt / 1000.0:.0f} m above home" if pos is not None else "")


def _bound_s(st: dict) -> float:
    """Vehicle seconds an RTL may take: height / LAND_SPEED + distance home / RTL_SPEED + slack
    (50 km and 1 km where position or home were not heard)."""
    pos, home = st.get("pos"), st.get("home")
    up = max(pos.relative_alt / 1000.0, 0.0) if pos is not None else 1000.0
    away = 50_000.0
    if pos is not None and home is not None:
        away = home_distance_m((pos.lat / 1e7, pos.lon / 1e7, 0.0), (home.latitude / 1e7, home.longitude / 1e7, 0.0))[0]
    return up / LAND_SPEED_M_S + away / RTL_SPEED_M_S + SLACK_S


def _vehicle_s(st: dict) -> float | None:
    return st["pos"].time_boot_ms / 1000.0 if "pos" in st else None


def _armed(st: dict) -> bool:
    return "hb" in st and bool(st["hb"].base_mode & ARMED)


class Phase(enum.Enum):
    """Where :class:`Landing` is."""

    LISTEN = "listen"
    LOCATE = "locate"
    RTL = "rtl"
    DONE = "done"


class Landing(Operation):
    """The armed vehicles among ``sysids`` found and their copters brought down, as one fleet
    operation (``on_message(msg, now)``, ``poll(now)``, ``done``).

    Phases: *listen* (every HEARTBEAT, ``timeout_s`` at most), *locate* (position at 2 Hz and
    HOME_POSITION asked of the armed ones, ``LOCATE_S`` at most), then a plane or other armed
    kind is a :class:`ControlError`; *rtl*: a :class:`ModeOp` RTL to each armed copter, done when
    each is disarmed.  A refused or unanswered RTL is a :class:`ControlError` at once; one still
    armed after its bound (:func:`_bound_s` of its own time, or that bound / ``speedup`` +
    ``WALL_SLACK_S`` on the injected clock) is one at the end.  ``notes``: one per copter down.
    """

    heartbeat_s = 0.5  # our HEARTBEAT (s)
    poll_s = 0.05

    def __init__(self, sysids, speedup: float = 1.0, timeout_s: float = 5.0,
                 settings: CommandSettings = DEFAULT):
        self.sysids = list(sysids)
        self.speedup, self.timeout_s, self.settings = max(speedup, 1e-3), timeout_s, settings
        self.state: dict[int, dict] = {s: {} for s in self.sysids}
        self.queues: dict[int, list] = {}
        self.phase, self.t_end = Phase.LISTEN, math.inf
        self.armed: list[int] = []
        self.where: dict[int, str] = {}
        self.t0: dict[int, float | None] = {}
        self.bound: dict[int, float] = {}
        self.wall_s = 0.0
        self.notes: list[str] = []
        self.done = False

    def start(self, now: float) -> list:
        self.t_end = now + self.timeout_s
        self.deadline = now
        return []

    def on_message(self, msg, now: float) -> list:
        s = msg.get_srcSystem()
        if s not in self.state:
            return []
        _state(msg, self.state[s])
        if self.queues.get(s):
            feed(self.queues[s], msg, now, self._ended)  # (an op's on_message sends nothing)
        return []

    def poll(self, now: float) -> list:
        st = self.state
        if self.phase is Phase.LISTEN and (now >= self.t_end or all("hb" in x for x in st.values())):
            self._locate(now)
        if self.phase is Phase.LOCATE and (now >= self.t_end or all("pos" in st[s] and "home" in st[s] for s in self.armed)):
            self._rtl(now)
        if self.phase is Phase.RTL and (now >= self.t_end or all(self._down(s) for s in self.armed)):
            self._finish()
        out = []
        for q in self.queues.values():
            out += drive(q, now, self._ended)
        self.deadline = now + self.poll_s
        return out

    def _locate(self, now: float) -> None:
        self.armed = [s for s in self.sysids if _armed(self.state[s])]
        self.phase, self.t_end = Phase.LOCATE, now + LOCATE_S
        for s in self.armed:  # where it is: position (2 Hz) and home
            self.queues[s] = [
                CommandOp(s, MAV.MAV_CMD_SET_MESSAGE_INTERVAL, [MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 5e5],
                          "position interval", optional=True, settings=self.settings),
                CommandOp(s, MAV.MAV_CMD_REQUEST_MESSAGE, [MAV.MAVLINK_MSG_ID_HOME_POSITION], "home request",
                          optional=True, settings=self.settings)]
        if not self.armed:
            self.phase, self.done = Phase.DONE, True

    def _rtl(self, now: float) -> None:
        for s in self.armed:
            kind = vehicle_kind(self.state[s]["hb"])
            if kind != "copter":
                raise ControlError(
                    f"vehicle {s} ({kind}) is still armed in the air ({_where(self.state[s])}), likely from an earlier "
                    "flight; a replay starts on the ground at home and a plane does not land by itself: restart its "
                    "SITL or sitl-mock (or land it), then run the replay again", s)
        for s in self.armed:
            st = self.state[s]
            self.where[s], self.t0[s], self.bound[s] = _where(st), _vehicle_s(st), _bound_s(st)
            self.queues[s] = [ModeOp(s, st["hb"].type, "RTL", settings=self.settings)]
        self.wall_s = max(self.bound.values()) / self.speedup + WALL_SLACK_S
        self.phase, self.t_end = Phase.RTL, now + self.wall_s

    def _ended(self, op: CommandOp, now: float) -> None:
        s = op.sysid
        if isinstance(op, ModeOp) and not op.ok and _armed(self.state[s]):
            raise ControlError(f"vehicle {s} was still armed in the air ({self.where[s]}), likely from an earlier "
                               f"flight: sent RTL, but {op.message}", s, unreachable=op.unanswered)

    def _took(self, s: int) -> float:
        now = _vehicle_s(self.state[s])
        return now - self.t0[s] if self.t0[s] is not None and now is not None else math.nan

    def _down(self, s: int) -> bool:
        """Disarmed, or out of its own time."""
        return not _armed(self.state[s]) or self._took(s) > self.bound[s]

    def _finish(self) -> None:
        for s in self.armed:
            if _armed(self.state[s]):
                raise ControlError(f"vehicle {s} was still armed in the air ({self.where[s]}); sent RTL, but it had "
                                   f"not landed and disarmed after {self._took(s):.0f} s of its time "
                                   f"({self.wall_s:.0f} s wall)", s)
            self.notes.append(f"vehicle {s} was still armed in the air ({self.where[s]}), likely from an earlier "
                              f"flight: sent RTL; it landed at home and disarmed after {self._took(s):.0f} s of its time")
        self.queues.clear()
        self.phase, self.done = Phase.DONE, True


def land_airborne(session, sysids, *, speedup: float = 1.0, timeout_s: float = 5.0,
                  settings: CommandSettings = DEFAULT, **connect) -> list[str]:
    """Bring armed copters home before a replay; returns one note per vehicle brought down.

    ``session``: a :class:`~gcs.link.session.Session`, or a URL or one per vehicle (as
    :func:`gcs.flight.control.fly_missions`), or links (``connect``: for those); ``speedup``: the
    expected vehicle s per wall s (the wall bound of the wait is the RTL bound in vehicle time
    divided by it, plus 30 s).  Raises :class:`ControlError` for an armed plane or other
    vehicle, for an RTL refused or unanswered, and for a copter not disarmed in time.  A vehicle
    not heard within ``timeout_s`` is left to the replay (which names it)."""
    sysids = list(sysids)
    machine = Landing(sysids, speedup, timeout_s, settings)
    with session_for(session, sysids, **connect) as ses:
        d = Dispatcher(ses)
        d.add(machine)
        d.run(max_seconds=float("inf"))  # bounded by its phases' own bounds
    return machine.notes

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
from ..link.job import VehicleJob
from ..link.session import session_for
from ..link.settings import UploadSettings
from ..link.command_op import DEFAULT, CommandOp, CommandSettings, ModeOp, drive, feed
from .attach import Joining, judge_airborne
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
    elif t == "MISSION_CURRENT":
        st["current"] = msg


def _mode(hb) -> str:
    modes = {v: k for k, v in (mavutil.mode_mapping_byname(hb.type) or {}).items()}
    return str(modes.get(hb.custom_mode, hb.custom_mode))


def _where(st: dict) -> str:
    """'mode AUTO, 416 m above home' from the last messages of one vehicle."""
    pos = st.get("pos")
    text = f"mode {_mode(st['hb'])}"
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
    """The armed vehicles among ``sysids`` found, those flying the plan's mission joined and the
    other copters brought down, as one fleet operation (``on_message(msg, now)``, ``poll(now)``,
    ``done``).

    Phases: *listen* (every HEARTBEAT, ``timeout_s`` at most), *locate* (position at 2 Hz,
    HOME_POSITION and MISSION_CURRENT asked of the armed ones, ``LOCATE_S`` at most; with
    ``missions``, {sysid: the plan's Mission}, each armed one's mission downloaded too, within the
    uploader's own bounds): an armed vehicle flying its plan's mission with its goal ahead is
    joined (``joins``: {sysid: :class:`~gcs.flight.attach.Joining`}, left flying), then a plane or
    other armed kind is a :class:`ControlError` saying why it was not joined; *rtl*: a
    :class:`ModeOp` RTL to each other armed copter, done when each is disarmed.  A refused or
    unanswered RTL is a :class:`ControlError` at once; one still armed after its bound
    (:func:`_bound_s` of its own time, or that bound / ``speedup`` + ``WALL_SLACK_S`` on the
    injected clock) is one at the end.  ``notes``: one per copter down.
    """

    heartbeat_s = 0.5  # our HEARTBEAT (s)
    poll_s = 0.05

    def __init__(self, sysids, speedup: float = 1.0, timeout_s: float = 5.0,
                 settings: CommandSettings = DEFAULT, missions=None,
                 upload_settings: UploadSettings = UploadSettings(), bring_down: bool = True):
        self.sysids = list(sysids)
        self.speedup, self.timeout_s, self.settings = max(speedup, 1e-3), timeout_s, settings
        self.missions, self.upload_settings = dict(missions or {}), upload_settings
        self.bring_down = bring_down  # False: an armed one not joined is refused, whatever its kind
        self.state: dict[int, dict] = {s: {} for s in self.sysids}
        self.queues: dict[int, list] = {}
        self.jobs: dict[int, VehicleJob] = {}  # the armed ones' mission downloads
        self.phase, self.t_end = Phase.LISTEN, math.inf
        self.armed: list[int] = []
        self.joins: dict[int, Joining] = {}
        self.why: dict[int, str] = {}  # why an armed one was not joined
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
        job = self.jobs.get(s)
        return job.on_message(msg, now) if job is not None and not job.done else []

    def poll(self, now: float) -> list:
        st = self.state
        out = []
        if self.phase is Phase.LISTEN and (now >= self.t_end or all("hb" in x for x in st.values())):
            out += self._locate(now)
        if self.phase is Phase.LOCATE and self._located(now):
            self._judge()
            self._rtl(now)
        if self.phase is Phase.RTL and (now >= self.t_end or all(self._down(s) for s in self.armed)):
            self._finish()
        for q in self.queues.values():
            out += drive(q, now, self._ended)
        for job in self.jobs.values():
            out += job.poll(now)
        self.deadline = now + self.poll_s
        return out

    def _located(self, now: float) -> bool:
        """Position, home and item of every armed one heard (or ``LOCATE_S`` passed), and
        their missions downloaded."""
        heard = all(all(k in self.state[s] for k in ("pos", "home", "current")) for s in self.armed)
        return (heard or now >= self.t_end) and all(j.done for j in self.jobs.values())

    def _locate(self, now: float) -> list:
        self.armed = [s for s in self.sysids if _armed(self.state[s])]
        self.phase, self.t_end = Phase.LOCATE, now + LOCATE_S
        out = []
        for s in self.armed:  # where it is: position (2 Hz), home and the item it flies
            self.queues[s] = [
                CommandOp(s, MAV.MAV_CMD_SET_MESSAGE_INTERVAL, [MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 5e5],
                          "position interval", optional=True, settings=self.settings),
                CommandOp(s, MAV.MAV_CMD_REQUEST_MESSAGE, [MAV.MAVLINK_MSG_ID_HOME_POSITION], "home request",
                          optional=True, settings=self.settings),
                CommandOp(s, MAV.MAV_CMD_REQUEST_MESSAGE, [MAV.MAVLINK_MSG_ID_MISSION_CURRENT], "item request",
                          optional=True, settings=self.settings)]
            if s in self.missions:
                self.jobs[s] = VehicleJob(s, self.upload_settings, kind="download")
                out += self.jobs[s].start(now)
        if not self.armed:
            self.phase, self.done = Phase.DONE, True
        return out

    def _judge(self) -> None:
        """Which armed ones fly their plan's mission, goal ahead: joined (the rest: ``why``)."""
        for s in self.armed:
            if s not in self.missions:
                continue
            st, job = self.state[s], self.jobs[s]
            rep = job.report
            held = rep.items if rep is not None and rep.result.ok else None
            cur = st.get("current")
            join, why = judge_airborne(s, self.missions[s], held, job.firmware, None if cur is None else int(cur.seq),
                                       _mode(st["hb"]), vehicle_kind(st["hb"]),
                                       getattr(cur, "mission_state", None) == MAV.MISSION_STATE_COMPLETE)
            if join is None:
                self.why[s] = why
                continue
            pos = st.get("pos")
            self.joins[s] = Joining(
                join.sysid, join.seq, join.total, join.mode, join.kind,
                time_s=None if pos is None else pos.time_boot_ms / 1000.0,
                position=None if pos is None else (int(pos.lat), int(pos.lon), pos.alt / 1000.0))
        self.armed = [s for s in self.armed if s not in self.joins]
        self.jobs.clear()

    def _because(self, s: int) -> str:
        return f" and {self.why[s]}" if s in self.why else ", likely from an earlier flight"

    def _rtl(self, now: float) -> None:
        for s in self.armed if not self.bring_down else ():
            raise ControlError(
                f"vehicle {s} ({vehicle_kind(self.state[s]['hb'])}) is armed in the air ({_where(self.state[s])})"
                f"{self._because(s)}; an upload now would change the mission it flies: bring it home or land it "
                "first (gcs rtl / gcs land), then run the command again", s)
        for s in self.armed:
            kind = vehicle_kind(self.state[s]["hb"])
            if kind != "copter":
                raise ControlError(
                    f"vehicle {s} ({kind}) is still armed in the air ({_where(self.state[s])}){self._because(s)}; a "
                    "replay joins a vehicle flying its plan's mission, starts the others on the ground at home, and a "
                    "plane does not land by itself: restart its SITL or sitl-mock (or land it), then run the replay "
                    "again", s)
        for s in self.armed:
            st = self.state[s]
            self.where[s], self.t0[s], self.bound[s] = _where(st), _vehicle_s(st), _bound_s(st)
            self.queues[s] = [ModeOp(s, st["hb"].type, "RTL", settings=self.settings)]
        if not self.armed:
            self.queues.clear()
            self.phase, self.done = Phase.DONE, True
            return
        self.wall_s = max(self.bound.values()) / self.speedup + WALL_SLACK_S
        self.phase, self.t_end = Phase.RTL, now + self.wall_s

    def _ended(self, op: CommandOp, now: float) -> None:
        s = op.sysid
        if isinstance(op, ModeOp) and not op.ok and _armed(self.state[s]):
            raise ControlError(f"vehicle {s} was still armed in the air ({self.where[s]}){self._because(s)}: sent "
                               f"RTL, but {op.message}", s, unreachable=op.unanswered)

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
            self.notes.append(f"vehicle {s} was still armed in the air ({self.where[s]}){self._because(s)}: "
                              f"sent RTL; it landed at home and disarmed after {self._took(s):.0f} s of its time")
        self.queues.clear()
        self.phase, self.done = Phase.DONE, True


def land_airborne(session, sysids, *, speedup: float = 1.0, timeout_s: float = 5.0,
                  settings: CommandSettings = DEFAULT, missions=None, **connect):
    """Join the vehicles flying their plan's mission and bring the other armed copters home
    before a replay; returns (one note per vehicle brought down, {sysid: Joining}).

    ``session``: a :class:`~gcs.link.session.Session`, or a URL or one per vehicle (as
    :func:`gcs.flight.control.fly_missions`), or links (``connect``: for those); ``speedup``: the
    expected vehicle s per wall s (the wall bound of the wait is the RTL bound in vehicle time
    divided by it, plus 30 s); ``missions``: {sysid: the plan's Mission}, downloaded from each
    armed vehicle and compared (None: none is joined).  Raises :class:`ControlError` for an armed
    plane or other vehicle not joined (saying why), for an RTL refused or unanswered, and for a
    copter not disarmed in time.  A vehicle not heard within ``timeout_s`` is left to the replay
    (which names it)."""
    sysids = list(sysids)
    machine = Landing(sysids, speedup, timeout_s, settings, missions=missions)
    with session_for(session, sysids, **connect) as ses:
        d = Dispatcher(ses)
        d.add(machine)
        d.run(max_seconds=float("inf"))  # bounded by its phases' own bounds
    return machine.notes, machine.joins


def joined_in_flight(session, missions, *, timeout_s: float = 5.0, **connect) -> dict:
    """{sysid: Joining} of the vehicles of ``missions`` flying their mission already (their goal
    ahead), found before an upload (``gcs fly``: not uploaded again); an armed vehicle flying
    anything else is a :class:`ControlError` saying what to do (nothing is uploaded or
    commanded here)."""
    machine = Landing(list(missions), timeout_s=timeout_s, missions=missions, bring_down=False)
    with session_for(session, list(missions), **connect) as ses:
        d = Dispatcher(ses)
        d.add(machine)
        d.run(max_seconds=float("inf"))  # bounded by its phases' own bounds
    return machine.joins

"""The operator's commands to a fleet over one link, as one fleet operation of the session's loop
(:class:`gcs.link.dispatcher.Operation`, pure on its clock): return to launch, land, loiter,
resume the mission, arm, disarm, any mode by name (:class:`FleetCommand`), and the vehicles'
state once or at a period (:class:`FleetStatus`).

Both first listen for HEARTBEATs (every vehicle heard within ``listen_s``, or until the given
sysids are all heard), then act on each vehicle at once: a :class:`~gcs.link.command_op.ModeOp`
(confirmed by the vehicle's HEARTBEAT) or an :class:`~gcs.link.command_op.ArmOp` (COMMAND_ACK, then
the HEARTBEAT's armed flag).  Each vehicle's :class:`Outcome` says what came of it: ``ok``
(confirmed), ``refused`` (the vehicle said no, or has no such mode), ``no answer`` (heard, then
silent), ``not heard`` (no HEARTBEAT).  Positions and items are asked with
MAV_CMD_REQUEST_MESSAGE (the vehicle's stream rates are left as they are).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Callable

from ..dialect import MAV, mavutil
from .command_op import ArmOp, CommandOp, CommandSettings, ModeOp
from .dispatcher import Operation
from .vehicle_state import VehicleState, kind_of

__all__ = ["Action", "Outcome", "FleetCommand", "FleetStatus", "ACTIONS", "request"]

AUTOPILOT = MAV.MAV_COMP_ID_AUTOPILOT1
SETTLE_S = 0.5  # after the last new vehicle, when no sysids were given: the fleet is complete
ASKED = (MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, MAV.MAVLINK_MSG_ID_MISSION_CURRENT, MAV.MAVLINK_MSG_ID_SYS_STATUS)


class Action(enum.Enum):
    RTL = "rtl"
    LAND = "land"
    LOITER = "loiter"
    RESUME = "resume"
    ARM = "arm"
    DISARM = "disarm"
    MODE = "mode"


ACTIONS = {a.value: a for a in Action}
#: the mode each action asks for: ArduPilot's name, PX4's (mavutil.px4_map)
_MODES = {Action.RTL: ("RTL", "RTL"), Action.LAND: ("LAND", "LAND"), Action.LOITER: ("LOITER", "LOITER"),
          Action.RESUME: ("AUTO", "MISSION")}


@dataclass
class Outcome:
    """What came of the command to one vehicle (``seconds``: from the start of its command)."""

    sysid: int
    result: str          # "ok", "refused", "no answer", "not heard"
    message: str
    seconds: float = math.nan

    @property
    def ok(self) -> bool:
        return self.result == "ok"


def request(sysid: int, msg_id: int):
    """MAV_CMD_REQUEST_MESSAGE for one message (its ACK is not awaited)."""
    return MAV.MAVLink_command_long_message(sysid, AUTOPILOT, MAV.MAV_CMD_REQUEST_MESSAGE, 0, msg_id,
                                            0, 0, 0, 0, 0, 0)


def make_op(action: Action, st: VehicleState, mode: str | None = None, force: bool = False,
            settings: CommandSettings = CommandSettings()) -> CommandOp:
    """The op of ``action`` for the vehicle whose last HEARTBEAT is ``st.hb``; ValueError (one
    line) for what it cannot do (a plane has no LAND, a mode its type has not)."""
    hb = st.hb
    px4 = hb.autopilot == MAV.MAV_AUTOPILOT_PX4
    if action in (Action.ARM, Action.DISARM):
        return ArmOp(st.sysid, action is Action.ARM, force=force, settings=settings)
    if action is Action.LAND and kind_of(hb) == "plane" and not px4:
        raise ValueError("ArduPlane has no LAND mode: `gcs rtl` brings it home to circle, a landing "
                         "mission (or `gcs mode AUTOLAND` where the firmware has it) lands it")
    name = mode.upper() if action is Action.MODE else _MODES[action][1 if px4 else 0]
    try:
        return ModeOp(st.sysid, hb.type, name, settings=settings, autopilot=hb.autopilot)
    except ValueError:
        modes = sorted(mavutil.px4_map) if px4 else sorted(mavutil.mode_mapping_byname(hb.type) or {})
        raise ValueError(f"no mode {name} for a {kind_of(hb)} ({', '.join(modes)})") from None


class _Listening(Operation):
    """The shared first phase: HEARTBEATs heard, the vehicles' states kept."""

    heartbeat_s = 0.5

    def __init__(self, sysids, listen_s: float):
        self.want = None if sysids is None else list(sysids)
        self.listen_s = listen_s
        self.states: dict[int, VehicleState] = {s: VehicleState(s) for s in self.want or ()}
        self.t_listen = math.inf
        self.last_new: float | None = None
        self.listening = True
        self.done = False

    def start(self, now: float) -> list:
        self.t_listen = now + self.listen_s
        self.deadline = now
        # the vehicles named: their HEARTBEAT asked for at once (not up to 1 s for the 1 Hz one)
        return [request(s, MAV.MAVLINK_MSG_ID_HEARTBEAT) for s in self.want or ()]

    def on_message(self, msg, now: float) -> list:
        s = msg.get_srcSystem()
        if self.want is not None and s not in self.want:
            return []
        st = self.states.get(s)
        if st is None:
            if not self.listening or msg.get_type() != "HEARTBEAT" or msg.type == MAV.MAV_TYPE_GCS \
                    or msg.autopilot == MAV.MAV_AUTOPILOT_INVALID:
                return []
            st = self.states[s] = VehicleState(s)
        new = not st.heard
        st.update(msg, now)
        if new and st.heard:
            self.last_new = now
        return []

    def _heard_all(self, now: float) -> bool:
        if now >= self.t_listen:
            return True
        if self.want is not None:
            return all(st.heard for st in self.states.values())
        return self.last_new is not None and now - self.last_new >= SETTLE_S

    def heard(self) -> list[int]:
        return sorted(s for s, st in self.states.items() if st.heard)


class FleetCommand(_Listening):
    """``action`` to every vehicle heard (or to ``sysids``); ``outcomes`` once ``done``."""

    def __init__(self, action: Action, sysids=None, listen_s: float = 3.0, mode: str | None = None,
                 force: bool = False, settings: CommandSettings = CommandSettings()):
        super().__init__(sysids, listen_s)
        self.action, self.mode, self.force, self.settings = action, mode, force, settings
        self.ops: dict[int, CommandOp] = {}
        self.t0: dict[int, float] = {}
        self.outcomes: dict[int, Outcome] = {}

    def on_message(self, msg, now: float) -> list:
        super().on_message(msg, now)
        op = self.ops.get(msg.get_srcSystem())
        if op is not None and not op.done:
            op.on_message(msg, now)
            self._ended(op, now)
        return []

    def poll(self, now: float) -> list:
        out: list = []
        if self.listening and self._heard_all(now):
            self.listening = False
            out += self._begin(now)
        for op in self.ops.values():
            if not op.done:
                out += op.poll(now)
                self._ended(op, now)
        self.done = not self.listening and len(self.outcomes) == len(self.states)
        self.deadline = min([now + 0.05] + [op.deadline for op in self.ops.values() if not op.done])
        return out

    def _begin(self, now: float) -> list:
        out = []
        for s, st in sorted(self.states.items()):
            if not st.heard:
                self.outcomes[s] = Outcome(s, "not heard", f"no HEARTBEAT within {self.listen_s:g} s")
                continue
            try:
                op = make_op(self.action, st, self.mode, self.force, self.settings)
            except ValueError as e:
                self.outcomes[s] = Outcome(s, "refused", str(e), 0.0)
                continue
            self.ops[s], self.t0[s] = op, now
            # a HEARTBEAT asked right after the command shows its effect (handled in order)
            out += op.start(now) + [request(s, m) for m in (MAV.MAVLINK_MSG_ID_HEARTBEAT, *ASKED)]
        return out

    def _ended(self, op: CommandOp, now: float) -> None:
        if not op.done or op.sysid in self.outcomes:
            return
        result = "ok" if op.ok else "no answer" if op.unanswered else "refused"
        self.outcomes[op.sysid] = Outcome(op.sysid, result, op.message, now - self.t0[op.sysid])


class FleetStatus(_Listening):
    """The state of every vehicle heard (or of ``sysids``), asked for every ``period_s``;
    ``on_round(states, now)`` after each round (answers in, or ``period_s`` passed); done after
    ``rounds`` rounds (math.inf: until stopped)."""

    def __init__(self, sysids=None, listen_s: float = 3.0, period_s: float = 1.0, rounds: float = 1,
                 on_round: Callable | None = None):
        super().__init__(sysids, listen_s)
        self.period_s, self.rounds, self.on_round = period_s, rounds, on_round
        self.round = 0
        self.t_round = math.inf
        self.asked_at: float | None = None

    def poll(self, now: float) -> list:
        out: list = []
        if self.listening:
            if self._heard_all(now):
                self.listening = False
                out += self._ask(now)
        elif now >= self.t_round or (self.rounds == 1 and self._answered(now)):
            self.round += 1
            if self.on_round is not None:
                self.on_round(self.states, now)
            if self.round >= self.rounds:
                self.done = True
                return out
            out += self._ask(now)
        self.deadline = now + 0.05
        return out

    def _ask(self, now: float) -> list:
        self.asked_at, self.t_round = now, now + self.period_s
        return [request(s, m) for s in self.heard() for m in ASKED]

    def _answered(self, now: float) -> bool:
        """Every vehicle's position since the last ask (and a moment for the rest to come)."""
        return now - self.asked_at >= 0.3 and all(
            st.pos_at is not None and st.pos_at >= self.asked_at for st in self.states.values() if st.heard)

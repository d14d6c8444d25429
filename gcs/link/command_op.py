"""One MAVLink command to one vehicle as a pure state machine: COMMAND_LONG (or COMMAND_INT)
-> COMMAND_ACK; the one command operation of gcs (flight, landing, a swap's hold).

An :class:`gcs.link.dispatcher.Operation`: ``start(now)``, ``on_message(msg, now)`` and
``poll(now)`` return the messages to send; ``done``, ``ok``, ``result`` (an
:class:`~gcs.link.results.UploadResult`: accepted, denied, timeout), ``mav_result`` (the last
MAV_RESULT heard), ``message`` and ``deadline`` tell the rest.  No I/O and no clock of its own:
``now`` is seconds of the caller's (injected) monotonic clock, so tests run it on fake time.

:class:`CommandOp`: re-sent (confirmation incremented) every ``retry_s`` while unanswered,
``attempts`` sends at most; MAV_RESULT_IN_PROGRESS waits ``in_progress_s`` for the final ACK
before the next send; TEMPORARILY_REJECTED is tried again after ``busy_retry_s`` (the vehicle
says a later try may work); every other result but ACCEPTED ends it refused.
:class:`ModeOp`: MAV_CMD_DO_SET_MODE, confirmed by the vehicle's HEARTBEAT ``custom_mode``.
:func:`drive` / :func:`feed` run a list of ops one after another (the head only).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Callable

from ..dialect import MAV, mavutil
from .dispatcher import Operation
from .results import UploadResult

__all__ = ["CommandSettings", "CommandState", "CommandOp", "ModeOp", "ArmOp", "drive", "feed", "result_name"]

FORCE_DISARM = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2: disarm in the air (ArduPilot, PX4)

AUTOPILOT = MAV.MAV_COMP_ID_AUTOPILOT1


@dataclass(frozen=True)
class CommandSettings:
    """Timers of one command, in seconds of the injected clock (wall time in a flight)."""

    retry_s: float = 0.5        # between sends of an unanswered command
    attempts: int = 6           # sends at most, the first one included
    in_progress_s: float = 2.5  # after IN_PROGRESS: the wait for the final ACK before re-sending
    busy_retry_s: float = 1.0   # after TEMPORARILY_REJECTED: the wait before trying again
    confirm_s: float = 1.5      # a mode: after its ACK, the wait for a HEARTBEAT (1 Hz + slack)


DEFAULT = CommandSettings()


class CommandState(enum.Enum):
    """Where a :class:`CommandOp` is: not started, sent (its ACK awaited), IN_PROGRESS heard,
    TEMPORARILY_REJECTED heard (tried again later), a mode ACCEPTED and its HEARTBEAT awaited
    (``CONFIRM``) or contradicted (``RETAKE``), done."""

    IDLE = "idle"
    SENT = "sent"
    IN_PROGRESS = "in progress"
    BUSY = "busy"
    CONFIRM = "confirm"
    RETAKE = "retake"
    DONE = "done"


def result_name(result: int) -> str:
    """'DENIED' for MAV_RESULT_DENIED (the number itself for one pymavlink does not know)."""
    e = MAV.enums["MAV_RESULT"].get(result)
    return e.name.removeprefix("MAV_RESULT_") if e is not None else str(result)


class CommandOp(Operation):
    """One COMMAND_LONG to ``sysid``'s autopilot (``frame`` given: a COMMAND_INT in that frame,
    params 5 and 6 the latitude and longitude in degrees, sent as degE7) until its COMMAND_ACK.

    ``what`` names it in messages; ``optional``: a refusal is no failure to the caller (kept
    here only as a label).  States (:class:`CommandState`): idle -> sent (-> in progress |
    busy) -> done (a mode also confirm, retake).  ``on_message`` never sends (its caller may not
    be able to): a re-send falls due at once and goes out with the next ``poll``.  ``ok`` when
    ACCEPTED; ``unanswered`` when it ended waiting for an answer (no ACK, or no final one after
    IN_PROGRESS, to its last send); ``mav_result`` the last MAV_RESULT heard (None: none);
    ``result`` the outcome: ACCEPTED, DENIED (refused) or TIMEOUT (unanswered).
    """

    def __init__(self, sysid: int, command: int, params, what: str, optional: bool = False,
                 settings: CommandSettings = DEFAULT, frame: int | None = None):
        self.sysid, self.command, self.params, self.what = sysid, command, list(params), what
        self.optional, self.frame = optional, frame
        self.s = settings
        self.state = CommandState.IDLE
        self.attempts = 0  # sends so far
        self.mav_result: int | None = None
        self.result: UploadResult | None = None
        self.ok = False
        self.unanswered = False
        self.message = ""
        self.deadline = math.inf

    @property
    def done(self) -> bool:
        return self.state is CommandState.DONE

    @property
    def retries(self) -> int:
        """Sends after the first."""
        return max(0, self.attempts - 1)

    def command_message(self):
        """The COMMAND_LONG (COMMAND_INT) of the next send (confirmation = sends before it, at
        most 255; a COMMAND_INT has none)."""
        p = self.params + [0.0] * (7 - len(self.params))
        if self.frame is not None:
            return MAV.MAVLink_command_int_message(
                self.sysid, AUTOPILOT, self.frame, self.command, 0, 0, *p[:4],
                round(p[4] * 1e7), round(p[5] * 1e7), float(p[6]))
        return MAV.MAVLink_command_long_message(self.sysid, AUTOPILOT, self.command,
                                                min(self.attempts, 255), *p)

    def start(self, now: float) -> list:
        return self._send(now)

    def _send(self, now: float) -> list:
        out = [self.command_message()]
        self.attempts += 1
        self.state = CommandState.SENT
        self.deadline = now + self.s.retry_s
        return out

    def _end(self, ok: bool, message: str, unanswered: bool = False) -> list:
        self.state, self.ok, self.message, self.unanswered = CommandState.DONE, ok, message, unanswered
        self.result = (UploadResult.ACCEPTED if ok else UploadResult.TIMEOUT if unanswered
                       else UploadResult.DENIED)
        self.deadline = math.inf
        return []

    def expire(self, now: float, why: str) -> None:
        if not self.done:
            self._end(False, f"{self.what}: {why}", unanswered=True)

    @staticmethod
    def _from_vehicle(msg) -> bool:
        """From the autopilot, not another component (the caller routes by system id; 0,
        MAV_COMP_ID_ALL, is a message that was never on the wire, so has no header)."""
        return msg.get_srcComponent() in (AUTOPILOT, MAV.MAV_COMP_ID_ALL)

    def _waiting(self) -> bool:
        return self.state not in (CommandState.IDLE, CommandState.DONE)

    def on_message(self, msg, now: float) -> list:
        if not self._waiting() or not self._from_vehicle(msg):
            return []
        if msg.get_type() == "COMMAND_ACK" and int(msg.command) == self.command:
            return self._on_ack(int(msg.result), now)
        return []

    def _on_ack(self, result: int, now: float) -> list:
        self.mav_result = result
        if result == MAV.MAV_RESULT_IN_PROGRESS:
            self.state, self.deadline = CommandState.IN_PROGRESS, now + self.s.in_progress_s
            return []
        if result == MAV.MAV_RESULT_TEMPORARILY_REJECTED:
            self.state, self.deadline = CommandState.BUSY, now + self.s.busy_retry_s
            return []
        if result == MAV.MAV_RESULT_ACCEPTED:
            return self._accepted(now)
        return self._end(False, f"{self.what} refused ({result_name(result)})")

    def _accepted(self, now: float) -> list:
        return self._end(True, f"{self.what} accepted")

    def poll(self, now: float) -> list:
        if not self._waiting() or now < self.deadline:
            return []
        if self.attempts < self.s.attempts:
            return self._send(now)
        return self._give_up()

    def _give_up(self) -> list:
        if self.state is CommandState.BUSY:
            return self._end(False, f"{self.what} refused (TEMPORARILY_REJECTED after "
                                    f"{self.attempts} attempts)")
        if self.state is CommandState.IN_PROGRESS:
            return self._end(False, f"{self.what}: no final COMMAND_ACK after IN_PROGRESS "
                                    f"({self.attempts} attempts)", unanswered=True)
        return self._end(False, f"no COMMAND_ACK to {self.what} after {self.attempts} attempts",
                         unanswered=True)


class ModeOp(CommandOp):
    """MAV_CMD_DO_SET_MODE to the mode ``name`` of a vehicle of MAV_TYPE ``mav_type``
    (pymavlink's mode mappings: ArduPilot's numbers by vehicle type; with ``autopilot``
    MAV_AUTOPILOT_PX4, PX4's main and sub mode, ``mavutil.px4_map``), confirmed by the vehicle's
    HEARTBEAT ``custom_mode``.

    Done (ok) as soon as a HEARTBEAT shows the mode (its ACK lost or not).  An ACCEPTED is not
    enough (with ``confirm``): a HEARTBEAT after it that shows another mode (on a FIFO link
    none is in flight: the vehicle sends the ACK after switching), or none within
    ``confirm_s``, has the next poll re-send the command; after ``attempts`` sends it fails.
    ``confirm=False``: the ACK alone (where a HEARTBEAT wait would cost start time).
    """

    def __init__(self, sysid: int, mav_type: int, name: str, confirm: bool = True,
                 settings: CommandSettings = DEFAULT, autopilot: int | None = None):
        modes, params = _modes(mav_type, autopilot)
        if name not in modes:
            raise ValueError(f"vehicle {sysid}: no mode {name} for MAV_TYPE {mav_type}")
        self.mode, self.name, self.confirm = modes[name], name, confirm
        self._names = {v: k for k, v in modes.items()}
        super().__init__(sysid, MAV.MAV_CMD_DO_SET_MODE,
                         [MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, *params[name]], f"mode {name}",
                         settings=settings)
        self.seen_mode: int | None = None  # custom_mode of the last HEARTBEAT after an ACK
        self.confirmed = False

    def on_message(self, msg, now: float) -> list:
        if not self._waiting() or not self._from_vehicle(msg) or msg.get_type() != "HEARTBEAT":
            return super().on_message(msg, now)
        if not msg.base_mode & MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return []
        mode = int(msg.custom_mode)
        if mode == self.mode:
            self.confirmed = True
            return self._end(True, f"{self.what} confirmed by HEARTBEAT")
        if self.state is CommandState.CONFIRM:  # ACCEPTED, yet the vehicle is in another mode
            self.seen_mode = mode
            self.state, self.deadline = CommandState.RETAKE, now  # re-sent (or given up) by the next poll
        return []

    def _accepted(self, now: float) -> list:
        if not self.confirm:
            return super()._accepted(now)
        self.state, self.deadline = CommandState.CONFIRM, now + self.s.confirm_s
        return []

    def poll(self, now: float) -> list:
        if self.state in (CommandState.CONFIRM, CommandState.RETAKE) and now >= self.deadline \
                and self.attempts >= self.s.attempts:
            if self.seen_mode is None:
                return self._end(False, f"{self.what} accepted, but no HEARTBEAT showed it "
                                        f"within {self.s.confirm_s:g} s")
            return self._end(False, f"{self.what} accepted, but HEARTBEAT shows mode "
                                    f"{self._names.get(self.seen_mode, self.seen_mode)}")
        return super().poll(now)


class ArmOp(CommandOp):
    """MAV_CMD_COMPONENT_ARM_DISARM (``arm`` True: arm; False: disarm, ``force`` in the air),
    confirmed by a HEARTBEAT whose armed flag shows it after the ACCEPTED (or before it: done
    as soon as one does)."""

    def __init__(self, sysid: int, arm: bool, force: bool = False, settings: CommandSettings = DEFAULT):
        super().__init__(sysid, MAV.MAV_CMD_COMPONENT_ARM_DISARM,
                         [1.0 if arm else 0.0, FORCE_DISARM if force and not arm else 0.0],
                         "arm" if arm else "disarm", settings=settings)
        self.arm = arm
        self.accepted = False

    def on_message(self, msg, now: float) -> list:
        if self._waiting() and self._from_vehicle(msg) and msg.get_type() == "HEARTBEAT" \
                and msg.type != MAV.MAV_TYPE_GCS:
            if bool(msg.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED) == self.arm and self.attempts:
                if self.accepted or self.state is CommandState.SENT:
                    return self._end(True, f"{self.what} confirmed by HEARTBEAT")
            return []
        return super().on_message(msg, now)

    def _accepted(self, now: float) -> list:
        self.accepted = True
        self.state, self.deadline = CommandState.CONFIRM, now + self.s.confirm_s
        return []

    def poll(self, now: float) -> list:
        if self.state is CommandState.CONFIRM and now >= self.deadline:
            return self._end(False, f"{self.what} accepted, but no HEARTBEAT showed it within "
                                    f"{self.s.confirm_s:g} s")
        return super().poll(now)


def _modes(mav_type: int, autopilot: int | None) -> tuple[dict, dict]:
    """({mode name: HEARTBEAT custom_mode}, {mode name: DO_SET_MODE params 2, 3}) of a vehicle:
    PX4's from ``mavutil.px4_map`` (custom_mode = main << 16 | sub << 24), else ArduPilot's of
    its MAV_TYPE (``mavutil.mode_mapping_byname``)."""
    if autopilot == MAV.MAV_AUTOPILOT_PX4:
        px4 = {k: (main, sub) for k, (_, main, sub) in mavutil.px4_map.items()}
        return {k: main << 16 | sub << 24 for k, (main, sub) in px4.items()}, px4
    modes = mavutil.mode_mapping_byname(mav_type) or {}
    return modes, {k: (v,) for k, v in modes.items()}


def drive(queue: list, now: float, on_end: Callable[[CommandOp, float], None]) -> list:
    """Start or poll the head of ``queue``; each op that ended is popped and given to
    ``on_end(op, now)`` (which may raise), the next one started at once.  Messages to send."""
    out: list = []
    while queue:
        op = queue[0]
        out += op.start(now) if op.state is CommandState.IDLE else op.poll(now)
        if not op.done:
            break
        queue.pop(0)
        on_end(op, now)
    return out


def feed(queue: list, msg, now: float, on_end: Callable[[CommandOp, float], None]) -> list:
    """Give ``msg`` to the head of ``queue`` (popped and handed to ``on_end`` if it ends)."""
    if not queue:
        return []
    op = queue[0]
    out = op.on_message(msg, now)
    if op.done:
        queue.pop(0)
        on_end(op, now)
    return out

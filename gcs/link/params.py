"""The MAVLink parameter protocol, ground side: read a fleet's HEARTBEAT types and named
parameters, and set parameters, every vehicle in parallel within one bounded wait.

* :func:`read_vehicles`: waits for each vehicle's HEARTBEAT (its autopilot component), then asks
  PARAM_REQUEST_READ (by name, ``param_index = -1``) for the limits of its type
  (:data:`gcs.link.vehicle_limits.PARAMS`), re-asking every ``RESEND_S`` until a PARAM_VALUE with that
  ``param_id`` comes from that system (a name the firmware does not know gets no answer: older
  alias names are asked beside the current ones, optional ones wait at most
  ``OPTIONAL_GRACE_S`` after the required ones).
* :func:`write_params`: PARAM_SET with the type the vehicle reported, re-sent every ``RESEND_S``
  until the PARAM_VALUE echo; an echo holding another value (the firmware clamped or refused
  it) is a problem, as is no echo by the deadline.
"""
from __future__ import annotations

import math

from ..dialect import MAV
from .dispatcher import Dispatcher, Operation
from .session import session_for
from .transfer import request_heartbeat
from .vehicle_limits import OPTIONAL, OPTIONAL_GRACE_S, PARAMS, RESEND_S, Problem, VehicleInfo

__all__ = ["ParamRead", "ParamWrite", "read_vehicles", "write_params"]


def _pid(msg) -> str:
    p = msg.param_id
    if isinstance(p, bytes):
        p = p.decode("ascii", errors="replace")
    return p.split("\x00", 1)[0]


MIN_RESEND_S = 0.15  # the soonest re-ask, however short the measured round trip


class _Resending(Operation):
    """The shared timing of a parameter operation: its messages re-sent every ``resend_s``
    (``RESEND_S``, or 4 round trips once one was measured, at least ``MIN_RESEND_S``, doubled
    after each re-send up to ``RESEND_S``) until it is done, everything within ``timeout_s`` of
    its start."""

    def __init__(self, sysid: int, timeout_s: float):
        self.sysid, self.timeout_s = sysid, timeout_s
        self.sent_s = -math.inf
        self.t_end = math.inf
        self.resend_s = RESEND_S
        self._sends = 0

    def messages(self, now: float) -> list:
        """The messages to (re-)send now."""
        return []

    def finished(self, now: float) -> bool:
        return False

    def start(self, now: float) -> list:
        self.t_end = now + self.timeout_s
        return self.poll(now)

    def poll(self, now: float) -> list:
        if self.finished(now) or now >= self.t_end:
            self.done, self.deadline = True, math.inf
            return []
        out = self.messages(now) if now - self.sent_s >= self.resend_s else []
        if out:
            if self._sends:  # a re-send: the answers take longer than thought
                self.resend_s = min(RESEND_S, 2 * self.resend_s)
            self.sent_s, self._sends = now, self._sends + 1
        resend = self.sent_s + self.resend_s if self.sent_s > -math.inf else math.inf
        self.deadline = min(self.t_end, resend, self._wake())
        return out

    def _wake(self) -> float:
        return math.inf


class ParamRead(_Resending):
    """One vehicle's read: its HEARTBEAT (the autopilot component; asked for with
    MAV_CMD_REQUEST_MESSAGE, not waited for at 1 Hz), then PARAM_REQUEST_READ for the limits of
    its type, re-asked until each PARAM_VALUE comes (``info``: what was heard).  ``names``
    ({logical: [(param_id, scale)]}, all required) asks those instead of the limits."""

    def __init__(self, sysid: int, timeout_s: float, names: dict | None = None):
        super().__init__(sysid, timeout_s)
        self.names = names
        self.info = VehicleInfo(sysid)
        self.compid = MAV.MAV_COMP_ID_AUTOPILOT1
        self.pending: dict[str, tuple[str, float]] = {}  # param_id -> (logical, scale)
        self.asked = False
        self.asks = 0  # rounds of PARAM_REQUEST_READ sent
        self.required_done_s: float | None = None

    def on_message(self, msg, now: float) -> list:
        t = msg.get_type()
        if t == "HEARTBEAT" and msg.type != MAV.MAV_TYPE_GCS \
                and msg.autopilot != MAV.MAV_AUTOPILOT_INVALID \
                and msg.get_srcComponent() == MAV.MAV_COMP_ID_AUTOPILOT1:
            if self.info.mav_type is None:
                self.info.mav_type, self.info.autopilot = msg.type, msg.autopilot
                self.compid = msg.get_srcComponent()
            if not self.asked:
                if self.sent_s > -math.inf:  # the answer to our request (or a periodic one: less)
                    self.resend_s = min(RESEND_S, max(MIN_RESEND_S, 4 * (now - self.sent_s)))
                self._ask()
                self.sent_s, self._sends = -math.inf, 0  # at once
                return self.poll(now)
        elif t == "PARAM_VALUE":
            self._on_value(msg)
            if self.finished(now):
                self.done, self.deadline = True, math.inf
            else:
                self.deadline = min(self.deadline, self._wake())
        return []

    def _ask(self) -> None:
        self.asked = True
        if self.info.autopilot != MAV.MAV_AUTOPILOT_ARDUPILOTMEGA:
            return  # ArduPilot's names only: nothing to ask another autopilot
        for logical, names in self._table().items():
            for pid, scale in names:
                self.pending[pid] = (logical, scale)

    def _on_value(self, msg) -> None:
        got = self.pending.pop(_pid(msg), None)
        if got is None:
            return
        logical, scale = got
        self.info.params[logical] = float(msg.param_value) * scale
        self.info.names[logical] = (_pid(msg), int(msg.param_type), scale)
        for pid in [p for p, (lg, _) in self.pending.items() if lg == logical]:
            del self.pending[pid]

    def _table(self) -> dict:
        return self.names if self.names is not None else (PARAMS.get(self.info.kind) or {})

    def _required_pending(self) -> bool:
        optional = OPTIONAL if self.names is None else ()
        return any(lg not in optional for lg, _ in self.pending.values())

    def finished(self, now: float) -> bool:
        if self.info.mav_type is None or not self.asked or self._required_pending():
            return False
        if self.required_done_s is None:
            self.required_done_s = now
        return not self.pending or now - self.required_done_s >= OPTIONAL_GRACE_S

    def _wake(self) -> float:
        """The end of the optional parameters' grace, once the required ones came."""
        return self.required_done_s + OPTIONAL_GRACE_S if self.required_done_s is not None else math.inf

    def messages(self, now: float) -> list:
        """The HEARTBEAT request until one came; then each pending name, the older alias names
        only from the second ask on (the firmware of today answers the current names: half the
        requests, a burst the receiving socket of many vehicles still holds)."""
        s = self.info.sysid
        if not self.asked:
            return [request_heartbeat(s, self.compid)]
        self.asks += 1
        first = {names[0][0] for names in self._table().values()}
        return [MAV.MAVLink_param_request_read_message(s, self.compid, pid.encode(), -1)
                for pid in self.pending if self.asks > 1 or pid in first]


class ParamWrite(_Resending):
    """PARAM_SET of one vehicle's ``changes`` ({logical name: value}), re-sent until each
    PARAM_VALUE echo; an echo of another value (clamped or refused) is kept in ``wrong``."""

    def __init__(self, info: VehicleInfo, changes: dict[str, float], timeout_s: float,
                 compid: int = MAV.MAV_COMP_ID_AUTOPILOT1):
        super().__init__(info.sysid, timeout_s)
        self.info, self.compid = info, compid
        self.want = {}  # param_id -> (logical, wire value, type, scale)
        for logical, value in changes.items():
            pid, ptype, scale = info.names[logical]
            self.want[pid] = (logical, value / scale, ptype, scale)
        self.confirmed: dict[str, float] = {}
        self.wrong: dict[str, float] = {}

    def messages(self, now: float) -> list:
        s = self.info.sysid
        return [MAV.MAVLink_param_set_message(s, self.compid, pid.encode(), float(v), t)
                for pid, (_, v, t, _) in self.want.items() if pid not in self.confirmed and pid not in self.wrong]

    def on_message(self, msg, now: float) -> list:
        if msg.get_type() != "PARAM_VALUE":
            return []
        pid = _pid(msg)
        if pid not in self.want or pid in self.confirmed:
            return []
        logical, v, _, scale = self.want[pid]
        got = float(msg.param_value)
        if abs(got - v) <= 1e-3 * max(1.0, abs(v)):
            self.confirmed[pid] = got
            self.wrong.pop(pid, None)
            self.info.params[logical] = got * scale
        else:
            self.wrong[pid] = got  # an echo of the old value may still be in flight: keep listening
        if self.finished(now):
            self.done, self.deadline = True, math.inf
        return []

    def finished(self, now: float) -> bool:
        return len(self.confirmed) == len(self.want)

    def problems(self) -> list[Problem]:
        """A problem per value not confirmed."""
        out = []
        for pid, (logical, v, _, _) in self.want.items():
            if pid in self.confirmed:
                continue
            if pid in self.wrong:
                out.append(Problem(self.sysid, pid, f"PARAM_SET {pid} = {v:g} but the vehicle holds "
                                   f"{self.wrong[pid]:g}", self.wrong[pid], v))
            else:
                out.append(Problem(self.sysid, pid, f"PARAM_SET {pid} = {v:g}: no PARAM_VALUE echo within "
                                   f"{self.timeout_s:g} s", None, v))
        return out


def _run(session, ops: list[Operation], timeout_s: float) -> None:
    d = Dispatcher(session)
    for op in ops:
        d.add(op)
    d.run(max_seconds=timeout_s + 1.0)  # (each ends itself at its own timeout_s)


def read_vehicles(session, sysids, *, timeout_s: float = 5.0, names: dict | None = None,
                  **connect) -> dict[int, VehicleInfo]:
    """{sysid: VehicleInfo} of every vehicle: its HEARTBEAT type and the limit parameters of that
    type (the vehicle's own type decides what is asked; ``names``: those parameters instead,
    {logical: [(param_id, scale)]}) heard within ``timeout_s`` (s, one wait for all).
    ``session`` as for :func:`gcs.link.uploader.upload_missions`."""
    ops = {s: ParamRead(s, timeout_s, names) for s in sysids}
    with session_for(session, list(sysids), **connect) as ses:
        _run(ses, list(ops.values()), timeout_s)
    return {s: op.info for s, op in ops.items()}


def write_params(session, sysids, infos: dict[int, VehicleInfo], writes: dict[int, dict[str, float]], *,
                 timeout_s: float = 5.0, **connect) -> list[Problem]:
    """PARAM_SET each {sysid: {logical name: value}} of ``writes`` (values in the unit of
    :data:`gcs.link.vehicle_limits.PARAMS`' first name), confirmed by the echo; ``infos`` is updated
    with the confirmed values.  Returns a problem per value not confirmed."""
    ops = [ParamWrite(infos[s], ch, timeout_s) for s, ch in writes.items()]
    with session_for(session, list(sysids), **connect) as ses:
        _run(ses, ops, timeout_s)
    return [p for op in ops for p in op.problems()]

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

import time
from typing import Callable

from ..dialect import MAV
from .connection import gcs_heartbeat, wait_readable
from .routing import open_links
from .vehicle_limits import OPTIONAL, OPTIONAL_GRACE_S, PARAMS, RESEND_S, Problem, VehicleInfo

HEARTBEAT_S = 1.0  # our GCS heartbeat period (s)


def _pid(msg) -> str:
    p = msg.param_id
    if isinstance(p, bytes):
        p = p.decode("ascii", errors="replace")
    return p.split("\x00", 1)[0]


class _Reader:
    """One vehicle's read: its HEARTBEAT, then its parameters."""

    def __init__(self, sysid: int):
        self.info = VehicleInfo(sysid)
        self.compid = MAV.MAV_COMP_ID_AUTOPILOT1
        self.pending: dict[str, tuple[str, float]] = {}  # param_id -> (logical, scale)
        self.asked = False
        self.sent_s = -1e9
        self.required_done_s: float | None = None

    def on_heartbeat(self, msg) -> None:
        if self.info.mav_type is None:
            self.info.mav_type, self.info.autopilot = msg.type, msg.autopilot
            self.compid = msg.get_srcComponent()

    def start_params(self) -> None:
        self.asked = True
        if self.info.autopilot != MAV.MAV_AUTOPILOT_ARDUPILOTMEGA:
            return  # ArduPilot's names only: nothing to ask another autopilot
        kind = self.info.kind
        for logical, names in (PARAMS.get(kind) or {}).items():
            for pid, scale in names:
                self.pending[pid] = (logical, scale)

    def on_value(self, msg) -> None:
        got = self.pending.pop(_pid(msg), None)
        if got is None:
            return
        logical, scale = got
        self.info.params[logical] = float(msg.param_value) * scale
        self.info.names[logical] = (_pid(msg), int(msg.param_type), scale)
        for pid in [p for p, (lg, _) in self.pending.items() if lg == logical]:
            del self.pending[pid]

    def required_pending(self) -> bool:
        return any(lg not in OPTIONAL for lg, _ in self.pending.values())

    def done(self, now: float) -> bool:
        if self.info.mav_type is None or not self.asked:
            return False
        if self.required_pending():
            return False
        if self.required_done_s is None:
            self.required_done_s = now
        return not self.pending or now - self.required_done_s >= OPTIONAL_GRACE_S

    def requests(self):
        s = self.info.sysid
        return [MAV.MAVLink_param_request_read_message(s, self.compid, pid.encode(), -1) for pid in self.pending]


def _unique(by_sysid) -> list:
    out = []
    for link in by_sysid.values():
        if all(link is not o for o in out):
            out.append(link)
    return out


def _run(by_sysid, states: dict, timeout_s: float, clock: Callable[[], float], on_msg, messages, done) -> None:
    """Drive ``states`` until each is ``done(state, now)`` or ``timeout_s`` passes: our
    heartbeat every second, ``messages(state)`` re-sent every RESEND_S, ``on_msg(state, msg)``
    for each message from a state's system."""
    links = _unique(by_sysid)
    t_end = clock() + timeout_s
    next_hb = clock()
    while True:
        now = clock()
        if now >= next_hb:
            for lk in links:
                lk.send(gcs_heartbeat())
            next_hb = now + HEARTBEAT_S
        for lk in links:
            for msg in lk.poll():
                st = states.get(msg.get_srcSystem())
                if st is not None and by_sysid[st.info.sysid] is lk:
                    on_msg(st, msg)
        now = clock()
        if all(done(st, now) for st in states.values()) or now >= t_end:
            return
        for st in states.values():
            if not done(st, now) and now - st.sent_s >= RESEND_S:
                out = messages(st)
                if out:
                    st.sent_s = now
                for m in out:
                    by_sysid[st.info.sysid].send(m)
        wait_readable(links, min(0.05, max(0.0, t_end - clock())))


def read_vehicles(connection, sysids, *, signing_key=None, timeout_s: float = 5.0,
                  clock: Callable[[], float] = time.monotonic) -> dict[int, VehicleInfo]:
    """{sysid: VehicleInfo} of every vehicle: its HEARTBEAT type and the limit parameters of that
    type (the vehicle's own type decides what is asked) heard within ``timeout_s`` (wall s, one
    wait for all).  ``connection`` as for :func:`gcs.link.uploader.upload_missions`."""
    states = {s: _Reader(s) for s in sysids}

    def on_msg(st: _Reader, msg):
        t = msg.get_type()
        if t == "HEARTBEAT" and msg.type != MAV.MAV_TYPE_GCS and msg.autopilot != MAV.MAV_AUTOPILOT_INVALID \
                and msg.get_srcComponent() == MAV.MAV_COMP_ID_AUTOPILOT1:
            st.on_heartbeat(msg)
            if not st.asked:
                st.start_params()
                st.sent_s = -1e9  # ask at once
        elif t == "PARAM_VALUE":
            st.on_value(msg)

    with open_links(connection, list(sysids), signing_key=signing_key) as links:
        _run(links, states, timeout_s, clock, on_msg, lambda st: st.requests(),
             lambda st, now: st.done(now))
    return {s: st.info for s, st in states.items()}


class _Writer:
    def __init__(self, info: VehicleInfo, changes: dict[str, float], compid: int = MAV.MAV_COMP_ID_AUTOPILOT1):
        self.info = info
        self.compid = compid
        self.sent_s = -1e9
        self.want = {}  # param_id -> (logical, wire value, type, scale)
        for logical, value in changes.items():
            pid, ptype, scale = info.names[logical]
            self.want[pid] = (logical, value / scale, ptype, scale)
        self.confirmed: dict[str, float] = {}
        self.wrong: dict[str, float] = {}

    def messages(self):
        s = self.info.sysid
        return [MAV.MAVLink_param_set_message(s, self.compid, pid.encode(), float(v), t)
                for pid, (_, v, t, _) in self.want.items() if pid not in self.confirmed and pid not in self.wrong]

    def on_value(self, msg) -> None:
        pid = _pid(msg)
        if pid not in self.want or pid in self.confirmed:
            return
        logical, v, _, scale = self.want[pid]
        got = float(msg.param_value)
        if abs(got - v) <= 1e-3 * max(1.0, abs(v)):
            self.confirmed[pid] = got
            self.wrong.pop(pid, None)
            self.info.params[logical] = got * scale
        else:
            self.wrong[pid] = got  # an echo of the old value may still be in flight: keep listening

    def done(self) -> bool:
        return len(self.confirmed) == len(self.want)


def write_params(connection, sysids, infos: dict[int, VehicleInfo], writes: dict[int, dict[str, float]], *,
                 signing_key=None, timeout_s: float = 5.0,
                 clock: Callable[[], float] = time.monotonic) -> list[Problem]:
    """PARAM_SET each {sysid: {logical name: value}} of ``writes`` (values in the unit of
    :data:`gcs.link.vehicle_limits.PARAMS`' first name), confirmed by the echo; ``infos`` is updated
    with the confirmed values.  Returns a problem per value not confirmed."""
    sysids = list(sysids)
    states = {s: _Writer(infos[s], ch) for s, ch in writes.items()}

    def on_msg(st: _Writer, msg):
        if msg.get_type() == "PARAM_VALUE":
            st.on_value(msg)

    with open_links(connection, sysids, signing_key=signing_key) as links:
        by = {s: links[s] for s in states}
        _run(by, states, timeout_s, clock, on_msg, lambda st: st.messages(), lambda st, now: st.done())
    out = []
    for s, st in states.items():
        for pid, (logical, v, _, _) in st.want.items():
            if pid in st.confirmed:
                continue
            if pid in st.wrong:
                out.append(Problem(s, pid, f"PARAM_SET {pid} = {v:g} but the vehicle holds {st.wrong[pid]:g}",
                                   st.wrong[pid], v))
            else:
                out.append(Problem(s, pid, f"PARAM_SET {pid} = {v:g}: no PARAM_VALUE echo within {timeout_s:g} s",
                                   None, v))
    return out

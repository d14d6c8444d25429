"""Which vehicles answer: the system ids of the vehicles (not ground stations) heard by HEARTBEAT
on a session's links (:func:`discover`; :class:`Discovery`, a fleet operation of the session's
one loop, pure on its clock)."""
from __future__ import annotations

import math

from ..dialect import MAV
from .dispatcher import Dispatcher, Operation
from .session import session_for

__all__ = ["Discovery", "discover"]


class Discovery(Operation):
    """The system ids of the vehicles (not ground stations) heard by HEARTBEAT.

    Done ``timeout_s`` after the start when nothing was heard, else ``settle_s`` after the last
    new vehicle (so a fleet is complete)."""

    heartbeat_s = 0.5  # our HEARTBEAT period (s): a vehicle behind udpout learns us from it

    def __init__(self, timeout_s: float = 3.0, settle_s: float = 0.5):
        self.timeout_s, self.settle_s = timeout_s, settle_s
        self.found: set[int] = set()
        self.t_end = math.inf
        self.last_new: float | None = None
        self.done = False

    def start(self, now: float) -> list:
        self.t_end = now + self.timeout_s
        self.deadline = self.t_end
        return []

    def on_message(self, msg, now: float) -> list:
        if msg.get_type() == "HEARTBEAT" and msg.type != MAV.MAV_TYPE_GCS \
                and msg.autopilot != MAV.MAV_AUTOPILOT_INVALID \
                and msg.get_srcSystem() not in self.found:
            self.found.add(msg.get_srcSystem())
            self.last_new = now
            self.deadline = min(self.t_end, now + self.settle_s)
        return []

    def poll(self, now: float) -> list:
        if now >= self.t_end or (self.last_new is not None and now - self.last_new >= self.settle_s):
            self.done = True
        return []


def discover(session, *, timeout_s: float = 3.0, **connect) -> list[int]:
    """System ids of the vehicles (not ground stations) heard by HEARTBEAT within ``timeout_s``.

    Listens for the whole ``timeout_s`` when nothing was heard, else returns 0.5 s after the
    last new vehicle (so a fleet is complete).  ``session``: a
    :class:`~gcs.link.session.Session`, a URL or a list of URLs (or links: anything with
    ``poll`` / ``send``); ``connect``: :func:`gcs.link.session.open_session`'s keywords for those.
    """
    machine = Discovery(timeout_s)
    with session_for(session, **connect) as ses:
        d = Dispatcher(ses)
        d.add(machine)
        d.run(max_seconds=timeout_s + 1.0)
    return sorted(machine.found)

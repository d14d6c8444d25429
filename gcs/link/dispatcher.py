"""The one loop that reads the links: every operation of a command registers with a
:class:`Dispatcher`, which sends our HEARTBEAT, reads every link, drops traffic addressed to
another ground station, routes each message by its source system to the operations of that
vehicle (and to the fleet's operations), polls each operation when its deadline is due and waits,
bounded, in between.

An :class:`Operation` is a pure state machine on the injected clock (MAVSDK's work items have the
same shape): ``start(now)``, ``on_message(msg, now)`` and ``poll(now)`` return the messages to
send; ``deadline`` (s of the session's clock) says when it wants its next ``poll``; ``done`` when
finished; ``expire(now, why)`` ends it when the dispatcher's bound runs out.  An operation of one
vehicle (``sysid``) sends on that vehicle's link; a fleet operation (``sysid`` None) sees every
vehicle's messages and its messages go by their ``target_system`` (0: every link).

Operations may register while the dispatcher runs (a mission swap during a flight).  Every
message in and out passes :meth:`Dispatcher.add_hook`'s hooks and the session's own
(:attr:`Session.hooks`): the one place for a logger (:mod:`gcs.link.tlog`).  Work
per message and per deadline is constant, so the loop is linear in the number of vehicles.
"""
from __future__ import annotations

import abc
import math
from typing import Callable

from ..dialect import MAV
from .connection import Link, frame_signed, gcs_heartbeat
from .session import Heard, Session

__all__ = ["Operation", "Dispatcher", "addressed_elsewhere"]

WAIT_CAP_S = 0.05  # the longest single wait: our HEARTBEAT and new registrations are not late


class Operation(abc.ABC):
    """One operation as a pure state machine (see the module docstring)."""

    sysid: int | None = None
    deadline: float = math.inf
    done: bool = False
    heartbeat_s: float | None = None  # the period of our HEARTBEAT it needs (None: any)

    @abc.abstractmethod
    def start(self, now: float) -> list:
        """The first messages to send (time ``now`` in s)."""

    @abc.abstractmethod
    def on_message(self, msg, now: float) -> list:
        """Feed one received message; returns the messages to send."""

    @abc.abstractmethod
    def poll(self, now: float) -> list:
        """Advance the clock to ``now``; returns the messages due by then."""

    def expire(self, now: float, why: str) -> None:
        """The dispatcher's bound ran out while this was running (subclasses say so in their
        result); it is done."""
        self.done = True

    def stop(self, now: float) -> list:
        """The command was stopped (Ctrl-C, SIGTERM: :meth:`Dispatcher.wind_up`): end now, or
        go on to a known state (a mission upload restores the previous mission); the messages
        to send.  By default it ends at once."""
        self.expire(now, "stopped")
        return []


def addressed_elsewhere(msg, gcs_sysid: int, gcs_compid: int) -> bool:
    """Addressed to another ground station (a broadcast, target 0, is for us too)."""
    ts = getattr(msg, "target_system", None)
    if ts is not None and ts not in (0, gcs_sysid):
        return True
    tc = getattr(msg, "target_component", None)
    return ts not in (None, 0) and tc is not None and tc not in (0, gcs_compid)


class Dispatcher:
    """The receive loop of one :class:`~gcs.link.session.Session` (see the module docstring).

    ``heartbeat_period_s``: our HEARTBEAT's period (a running operation may ask for a shorter
    one).  ``hook(direction, msg, link, now)``, ``direction`` "in" or "out", sees every
    message."""

    def __init__(self, session: Session, heartbeat_period_s: float = 1.0):
        self.session = session
        self.heartbeat_period_s = heartbeat_period_s
        self.running: list[Operation] = []
        self._pending: list[Operation] = []
        self._by_sysid: dict[int, list[Operation]] = {}
        self._fleet: list[Operation] = []
        self._hooks: list[Callable] = list(session.hooks)
        self._active = False
        self._next_hb = -math.inf

    # -- registration ---------------------------------------------------------------------
    def add(self, op: Operation) -> Operation:
        """Register ``op``: started at once while the dispatcher runs, else when it starts."""
        if self._active:
            self._start(op, self.session.clock())
        else:
            self._pending.append(op)
        return op

    def add_hook(self, hook: Callable) -> None:
        self._hooks.append(hook)

    def _start(self, op: Operation, now: float) -> None:
        self.running.append(op)
        if op.sysid is None:
            self._fleet.append(op)
        else:
            self._by_sysid.setdefault(op.sysid, []).append(op)
        self._share()
        self._send(op, op.start(now), now)

    def _share(self) -> None:
        """Each operation's RTT estimate learns how many share its link (their exchanges queue
        together)."""
        count: dict[int, int] = {}
        for op in self.running:
            if getattr(op, "rtt", None) is not None and op.sysid is not None:
                k = id(self.session.link(op.sysid))
                count[k] = count.get(k, 0) + 1
        for op in self.running:
            if getattr(op, "rtt", None) is not None and op.sysid is not None:
                op.rtt.share = count[id(self.session.link(op.sysid))]

    # -- the loop -------------------------------------------------------------------------
    def run(self, max_seconds: float = 600.0, until: Callable[[], bool] | None = None) -> None:
        """Run until every operation is done (those registered meanwhile too), or ``until()``
        says so; ``max_seconds`` (of the clock) bounds it: the operations still running then
        expire."""
        clock, links = self.session.clock, self.session.unique_links()
        now = clock()
        t_end = now + max_seconds
        self._active = True
        try:
            self._heartbeat(now, links)
            pending, self._pending = self._pending, []
            for op in pending:
                self._start(op, now)
            while self.running and not (until and until()):
                self._step(links)
                now = clock()
                if self.running and now >= t_end:
                    for op in list(self.running):
                        op.expire(now, f"gave up after {max_seconds:g} s")
                        self._drop(op)
                    return
                if self.running and not (until and until()):
                    nxt = min(self._next_hb, min(op.deadline for op in self.running))
                    self.session.wait(links, min(max(0.0, nxt - clock()), WAIT_CAP_S))
        finally:
            self._active = False

    def wind_up(self, max_seconds: float = 60.0) -> None:
        """After :meth:`run` was interrupted (a KeyboardInterrupt: Ctrl-C, SIGTERM): each
        operation still running is told to stop (:meth:`Operation.stop`), then the loop runs
        until they are done, ``max_seconds`` at most.  Signals during it are the caller's to
        hold back (:class:`gcs.app.stop.StopGuard`)."""
        now = self.session.clock()
        pending, self._pending = self._pending, []
        for op in pending:  # never started: nothing to wind up
            op.stop(now)
        for op in list(self.running):
            self._send(op, op.stop(now), now)
            if op.done:
                self._drop(op)
        self.run(max_seconds=max_seconds)

    def _step(self, links: list[Link]) -> None:
        clock = self.session.clock
        now = clock()
        self._heartbeat(now, links)
        self._read(links, now)
        now = clock()
        if any(op.deadline <= now for op in self.running):
            # Replies that came while we were busy first: a timer fires only for a reply that
            # has not reached our socket (a loaded loop must not make its own re-sends).
            self._read(links, now)
            now = clock()
        for op in [op for op in self.running if op.deadline <= now or op.done]:
            self._send(op, op.poll(now), now)
            if op.done:
                self._drop(op)

    def _heartbeat(self, now: float, links: list[Link]) -> None:
        if now < self._next_hb:
            return
        asked = [op.heartbeat_s for op in self.running if op.heartbeat_s is not None]
        self._next_hb = now + min([self.heartbeat_period_s, *asked])
        hb = gcs_heartbeat()
        for lk in links:
            self._out(lk, hb, now)

    def _read(self, links: list[Link], now: float) -> None:
        s = self.session
        for lk in links:
            for msg in lk.poll():
                for hook in self._hooks:
                    hook("in", msg, lk, now)
                if addressed_elsewhere(msg, s.gcs_sysid, s.gcs_compid):
                    continue
                src = msg.get_srcSystem()
                if not s.serves(src, lk):
                    continue
                if msg.get_type() == "HEARTBEAT":
                    self._heard(msg, src, now)
                    if src not in s.links and len(s.others) > 1:
                        s.links[src] = lk  # several URLs, none tied to it: its link from now on
                for op in self._by_sysid.get(src, []) + self._fleet:
                    if not op.done:
                        self._send(op, op.on_message(msg, now), now)

    def _heard(self, msg, src: int, now: float) -> None:
        if msg.type == MAV.MAV_TYPE_GCS or msg.autopilot == MAV.MAV_AUTOPILOT_INVALID:
            return
        try:
            signed = frame_signed(bytes(msg.get_msgbuf()))
        except (AttributeError, TypeError):
            signed = False
        self.session.heard[src] = Heard(src, msg.get_srcComponent(), int(msg.autopilot),
                                        int(msg.type), signed, now)

    def _drop(self, op: Operation) -> None:
        self.running.remove(op)
        group = self._fleet if op.sysid is None else self._by_sysid.get(op.sysid, [])
        if op in group:
            group.remove(op)

    def _send(self, op: Operation, msgs, now: float) -> None:
        s = self.session
        for m in msgs:
            if op.sysid is not None:
                self._out(s.link(op.sysid), m, now)
                continue
            target = getattr(m, "target_system", 0)
            for lk in self._links_to(target):
                self._out(lk, m, now)

    def _links_to(self, target: int) -> list[Link]:
        """The link of vehicle ``target`` (0: every link; one not yet heard among several
        links tied to no sysid: every link too, until its HEARTBEAT binds it to its own)."""
        s = self.session
        if target:
            try:
                return [s.link(target)]
            except ValueError:
                if not s.others:
                    raise
        return s.unique_links()

    def _out(self, link: Link, msg, now: float) -> None:
        link.send(msg)
        for hook in self._hooks:
            hook("out", msg, link, now)

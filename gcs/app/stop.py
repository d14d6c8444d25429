"""Stops that leave a known state: what a flight command does when it is stopped mid-flight
(Ctrl-C, SIGTERM, a lost link, an error), and what it says.

:func:`stop_flight` runs over the flight's own session once its loop has ended: it tells the
vehicles what ``--on-stop`` says (:class:`OnStop`: ``continue`` leaves them flying their
missions, ``loiter`` / ``rtl`` / ``land`` is sent to each and confirmed by its HEARTBEAT,
:mod:`gcs.link.fleet_command`), reads where each one is (mode, armed, item, position), then
writes and checks the tracks flown so far.  :class:`StopGuard` holds further Ctrl-C / SIGTERM
back until the vehicles have been told; one that came meanwhile is honoured then (the tracks
are skipped).  The result is a :class:`FlightStop` exception carrying the :class:`StopReport`.
"""
from __future__ import annotations

import enum
import signal
import threading
from dataclasses import dataclass, field
from typing import Callable

from ..link.dispatcher import Dispatcher
from ..link.fleet_command import Action, FleetCommand, FleetStatus, Outcome
from ..link.vehicle_state import VehicleState

__all__ = ["OnStop", "Stopping", "StopGuard", "StopReport", "FlightStop", "stop_flight", "describe_cause"]

LISTEN_S = 3.0  # s to hear each vehicle's HEARTBEAT when stopping (they send 1 Hz)


class OnStop(enum.Enum):
    """What the vehicles are told when a flight command stops."""

    CONTINUE = "continue"
    LOITER = "loiter"
    RTL = "rtl"
    LAND = "land"


_ACTION = {OnStop.LOITER: Action.LOITER, OnStop.RTL: Action.RTL, OnStop.LAND: Action.LAND}


class StopGuard:
    """SIGINT and SIGTERM while installed (main thread only): the first one raises
    KeyboardInterrupt (its number in ``signum``) and the stop begins; those after it are held
    back (counted in ``pending``) until :meth:`allow`, which raises for one that came, and from
    then on each raises at once."""

    def __init__(self):
        self.signum: int | None = None
        self.pending = 0
        self._allowed = False
        self._old: dict = {}

    def install(self) -> "StopGuard":
        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._on_signal)
        return self

    def restore(self) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old.clear()

    def _on_signal(self, signum, frame) -> None:
        if self.signum is None:
            self.signum = signum
            raise KeyboardInterrupt
        self.pending += 1
        if self._allowed:
            raise KeyboardInterrupt

    def defer(self) -> None:
        """Hold signals back from now on (a stop that began otherwise: a lost link, an error)."""
        if self.signum is None:
            self.signum = 0

    def allow(self) -> None:
        self._allowed = True
        if self.pending:
            raise KeyboardInterrupt


@dataclass
class Stopping:
    """How a flight command stops: what the vehicles are told, the signal guard (None: signals
    as they are), the command that brings them home (named when they are left flying), and
    whether they live on after the command (mock vehicles in-process do not)."""

    on_stop: OnStop = OnStop.CONTINUE
    guard: StopGuard | None = None
    home_command: str = ""
    vehicles_outlive: bool = True
    on_told: Callable | None = None  # on_told(report): the vehicles were told (before the tracks)


@dataclass
class StopReport:
    """What stopped the flight, what the vehicles were told and where they are."""

    cause: str                 # "Ctrl-C (SIGINT)", "SIGTERM", "lost link to UAV 2", "error: ..."
    kind: str                  # "signal", "lost link", "error"
    signum: int | None
    on_stop: OnStop
    outcomes: dict[int, Outcome]
    states: dict[int, VehicleState]
    now: float
    result: object = None      # gcs.app.replay.ReplayResult of the tracks so far (None: skipped)
    tracks_skipped: str = ""   # why the tracks were not written
    home_command: str = ""     # the command that brings them home (with continue)
    notes: list[str] = field(default_factory=list)


class FlightStop(Exception):
    """A flight command stopped mid-flight; ``report`` says how it left the vehicles."""

    def __init__(self, report: StopReport, cause: BaseException | None = None):
        super().__init__(f"flight stopped: {report.cause}")
        self.report, self.cause = report, cause


def describe_cause(cause: BaseException | None, guard: StopGuard | None) -> tuple[str, str]:
    """(what stopped it, its kind) for the report."""
    if isinstance(cause, KeyboardInterrupt):
        if guard is not None and guard.signum == signal.SIGTERM:
            return "SIGTERM", "signal"
        return "Ctrl-C (SIGINT)", "signal"
    return f"error: {type(cause).__name__}: {cause}", "error"


def tell_vehicles(session, sysids, on_stop: OnStop, listen_s: float | None = None):
    """({sysid: Outcome}, {sysid: VehicleState}, now): ``on_stop`` sent to each vehicle and
    confirmed (continue: their state read only), over ``session`` (a new loop on it);
    ``listen_s`` (default :data:`LISTEN_S`) for each one's HEARTBEAT."""
    listen_s = LISTEN_S if listen_s is None else listen_s
    if on_stop is OnStop.CONTINUE:
        op = FleetStatus(list(sysids), listen_s=listen_s, period_s=1.5)
    else:
        op = FleetCommand(_ACTION[on_stop], list(sysids), listen_s=listen_s)
    d = Dispatcher(session)
    d.add(op)
    d.run(max_seconds=listen_s + 30.0)
    outcomes = getattr(op, "outcomes", None)
    if outcomes is None:
        outcomes = {s: Outcome(s, "ok" if st.heard else "not heard", "left as it was (continue)")
                    for s, st in op.states.items()}
    for s in op.states:
        outcomes.setdefault(s, Outcome(s, "no answer", "no outcome while stopping"))
    return dict(sorted(outcomes.items())), op.states, session.clock()


def stop_flight(session, sysids, cause: BaseException | None, logs: dict, stopping: Stopping,
                judge: Callable[[dict], object], lost: list[int] | None = None) -> FlightStop:
    """Tell the vehicles (``stopping.on_stop``), read their state, then judge the logs so far
    (``judge(logs)``: the tracks written and checked); the :class:`FlightStop` to raise."""
    guard, on_stop, home_command = stopping.guard, stopping.on_stop, stopping.home_command
    if guard is not None:
        guard.defer()
    if lost:
        text, kind = f"lost link to UAV {', '.join(map(str, lost))}", "lost link"
    else:
        text, kind = describe_cause(cause, guard)
    outcomes, states, now = tell_vehicles(session, sysids, on_stop)
    report = StopReport(text, kind, guard.signum if guard else None, on_stop, outcomes, states, now,
                        home_command=home_command if on_stop is OnStop.CONTINUE else "")
    if not stopping.vehicles_outlive:
        report.notes.append("mock vehicles in this process: they stop with the command")
    try:
        if stopping.on_told is not None:
            stopping.on_told(report)
        if guard is not None:
            guard.allow()  # a second Ctrl-C that came while telling them: honoured now
        report.result = judge(logs)
    except KeyboardInterrupt:
        report.tracks_skipped = "interrupted again: the tracks so far were not written"
    return FlightStop(report, cause)

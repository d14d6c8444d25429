"""The fleet's side of a flight as pure state machines: which vehicles answer
(:class:`Discovery`) and the flight itself (:class:`FleetFlight`).

Both are fleet operations of the session's one loop (:class:`gcs.link.dispatcher.Operation`
with ``sysid`` None: every vehicle's messages, their messages sent by target_system), with
``start`` / ``on_message`` / ``poll`` returning the messages to send and ``done`` when finished.
No sockets and no clock of their own: ``now`` is seconds of the session's (injected) clock, so
tests fly a fleet on fake time (tests/gcs/test_control_fleet.py).
"""
from __future__ import annotations

import math
from typing import Callable, Mapping

from ..dialect import MAV
from ..link.dispatcher import Operation
from .vehicle_run import HomeMismatch, VehicleRun

__all__ = ["Discovery", "FleetFlight", "HOME_WAIT_S"]

HOME_WAIT_S = 5.0  # s to hear the other vehicles' homes once one is wrong
POLL_S = 0.01  # a flight is polled this often (its runs' timers are many and short)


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


class FleetFlight(Operation):
    """Every vehicle's run in one machine: telemetry to the runs, the common start once all
    are armable, the runs' commands, the home check (:class:`HomeMismatch` once every home is
    known, or ``HOME_WAIT_S`` after the first wrong one), the re-planner (``dynamic``, polled
    with the runs and the ``dispatcher`` it registers its swaps with)."""

    def __init__(self, runs: Mapping[int, VehicleRun], sitl_hint: str | None = None,
                 progress: Callable | None = None, dynamic=None, dispatcher=None):
        self.runs = dict(runs)
        self.sitl_hint, self.progress, self.dynamic = sitl_hint, progress, dynamic
        self.dispatcher = dispatcher
        self.wrong: dict[int, str] = {}
        self.first_wrong: float | None = None
        self.started = False
        self.done = False

    def start(self, now: float) -> list:
        self.deadline = now  # polled at once, then every POLL_S
        return []

    def on_message(self, msg, now: float) -> list:
        r = self.runs.get(msg.get_srcSystem())
        if r is not None:
            r.on_message(msg, now, self.progress)
        return []

    def poll(self, now: float) -> list:
        runs = self.runs
        if not self.started and all(r.waiting_for_start for r in runs.values()):
            self.started = True  # everyone armable: the common start, in this one poll
            for r in runs.values():
                r.release(now)
        out = []
        for r in runs.values():
            try:
                out += r.poll(now)
            except HomeMismatch as e:
                self.wrong[r.sysid], r.done = str(e), True
                self.first_wrong = self.first_wrong or now
        self._check_homes(now)
        if self.dynamic is not None:
            self.dynamic.poll(now, runs, self.dispatcher)
        self.done = all(r.done for r in runs.values())
        self.deadline = now + POLL_S
        return out

    def _check_homes(self, now: float) -> None:
        runs, wrong = self.runs, self.wrong
        if wrong and (all(r.home_ok or r.sysid in wrong for r in runs.values())
                      or now - self.first_wrong > HOME_WAIT_S):
            hint = f" (or run: {self.sitl_hint})" if self.sitl_hint else ""
            raise HomeMismatch("; ".join(wrong[s] for s in sorted(wrong)) + hint, min(wrong))
        if not wrong and all(r.home_ok for r in runs.values()):
            for r in runs.values():
                r.cleared = True

"""The fleet's side of a flight as a pure state machine (:class:`FleetFlight`; which vehicles
answer is :class:`gcs.link.discovery.Discovery`).

It is a fleet operation of the session's one loop (:class:`gcs.link.dispatcher.Operation`
with ``sysid`` None: every vehicle's messages, their messages sent by target_system), with
``start`` / ``on_message`` / ``poll`` returning the messages to send and ``done`` when finished.
No sockets and no clock of their own: ``now`` is seconds of the session's (injected) clock, so
tests fly a fleet on fake time (tests/gcs/test_control_fleet.py).
"""
from __future__ import annotations

from typing import Callable, Mapping

from ..link.dispatcher import Operation
from .vehicle_run import HomeMismatch, VehicleRun

__all__ = ["FleetFlight", "HOME_WAIT_S"]

HOME_WAIT_S = 5.0  # s to hear the other vehicles' homes once one is wrong
POLL_S = 0.01  # a flight is polled this often (its runs' timers are many and short)


class FleetFlight(Operation):
    """Every vehicle's run in one machine: telemetry to the runs, the common start once all
    are armable, the runs' commands, the home check (:class:`HomeMismatch` once every home is
    known, or ``HOME_WAIT_S`` after the first wrong one), the re-planner (``dynamic``, polled
    with the runs and the ``dispatcher`` it registers its swaps with), the separation monitor
    (``monitor``, :class:`gcs.flight.sepmon.SeparationMonitor`, polled with the runs)."""

    def __init__(self, runs: Mapping[int, VehicleRun], sitl_hint: str | None = None,
                 progress: Callable | None = None, dynamic=None, dispatcher=None, monitor=None):
        self.runs = dict(runs)
        self.monitor = monitor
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
        ground = [r for r in runs.values() if r.join is None]  # (a joined one flies already)
        if not self.started and ground and all(r.waiting_for_start for r in ground):
            self.started = True  # everyone armable: the common start, in this one poll
            for r in ground:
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
        if self.monitor is not None:
            self.monitor.poll(now, runs)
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

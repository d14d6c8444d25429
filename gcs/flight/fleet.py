"""The fleet's side of a flight as pure state machines, and the one loop that drives them.

:class:`Discovery` (which vehicles answer) and :class:`FleetFlight` (one
:class:`~gcs.flight.vehicle_run.VehicleRun` per vehicle, the home check, the common start) have
the uploader's shape (:mod:`gcs.link.job`): ``on_message(msg, link, now)`` and ``poll(now)``
(the messages to send, as ``(sysid, msg)``; sysid None: every link), ``done`` when finished.
No sockets and no clock of their own: ``now`` is seconds of an injected monotonic clock.
:func:`run_loop` drives one of them over the links (a :class:`~gcs.link.connection.Link` per
sysid, or anything with ``poll`` / ``send``) with an injected ``clock`` and ``wait``, so tests
fly a fleet on fake time (tests/gcs/test_control_fleet.py).
"""
from __future__ import annotations

import math
from typing import Callable, Mapping, Sequence

from ..dialect import MAV
from ..link.connection import GCS_COMPID, GCS_SYSID, gcs_heartbeat
from ..link.routing import addressed_elsewhere
from .vehicle_run import HomeMismatch, VehicleRun

__all__ = ["Discovery", "FleetFlight", "run_loop", "HOME_WAIT_S"]

HOME_WAIT_S = 5.0  # s to hear the other vehicles' homes once one is wrong


class Discovery:
    """The system ids of the vehicles (not ground stations) heard by HEARTBEAT.

    Done ``timeout_s`` after the start when nothing was heard, else ``settle_s`` after the last
    new vehicle (so a fleet is complete)."""

    heartbeat_s = 0.5  # our HEARTBEAT period (s): a vehicle behind udpout learns us from it
    wait_s = 0.05

    def __init__(self, timeout_s: float = 3.0, settle_s: float = 0.5):
        self.timeout_s, self.settle_s = timeout_s, settle_s
        self.found: set[int] = set()
        self.t_end = math.inf
        self.last_new: float | None = None
        self.done = False

    def on_message(self, msg, link, now: float) -> None:
        if self.t_end == math.inf:
            self.t_end = now + self.timeout_s  # (a message before the first poll)
        if msg.get_type() == "HEARTBEAT" and msg.type != MAV.MAV_TYPE_GCS \
                and msg.autopilot != MAV.MAV_AUTOPILOT_INVALID \
                and msg.get_srcSystem() not in self.found:
            self.found.add(msg.get_srcSystem())
            self.last_new = now

    def poll(self, now: float) -> list:
        if self.t_end == math.inf:
            self.t_end = now + self.timeout_s
        if now >= self.t_end or (self.last_new is not None and now - self.last_new >= self.settle_s):
            self.done = True
        return []


class FleetFlight:
    """Every vehicle's run in one machine: telemetry to the runs, the common start once all
    are armable, the runs' commands, the home check (:class:`HomeMismatch` once every home is
    known, or ``HOME_WAIT_S`` after the first wrong one), the re-planner (``dynamic``)."""

    heartbeat_s = 1.0
    wait_s = 0.01

    def __init__(self, runs: Mapping[int, VehicleRun], links: Mapping, sitl_hint: str | None = None,
                 progress: Callable | None = None, dynamic=None):
        self.runs, self.links = dict(runs), links
        self.sitl_hint, self.progress, self.dynamic = sitl_hint, progress, dynamic
        self.wrong: dict[int, str] = {}
        self.first_wrong: float | None = None
        self.started = False
        self.done = False

    def on_message(self, msg, link, now: float) -> None:
        r = self.runs.get(msg.get_srcSystem())
        if r is not None and self.links[r.sysid] is link:
            r.on_message(msg, now, self.progress)

    def poll(self, now: float) -> list:
        runs = self.runs
        if not self.started and all(r.waiting_for_start for r in runs.values()):
            self.started = True  # everyone armable: the common start, in this one poll
            for r in runs.values():
                r.release(now)
        out = []
        for r in runs.values():
            try:
                out += [(r.sysid, m) for m in r.poll(now)]
            except HomeMismatch as e:
                self.wrong[r.sysid], r.done = str(e), True
                self.first_wrong = self.first_wrong or now
        self._check_homes(now)
        if self.dynamic is not None:
            self.dynamic.poll(now, runs, self.links)
        self.done = all(r.done for r in runs.values())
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


def run_loop(links: Mapping[int, object], machine, *, clock: Callable[[], float],
             wait: Callable[[Sequence, float], None], gcs_sysid: int = GCS_SYSID,
             gcs_compid: int = GCS_COMPID) -> None:
    """Drive ``machine`` (:class:`Discovery`, :class:`FleetFlight` or alike) until ``done``:
    our HEARTBEAT every ``machine.heartbeat_s``, every link read (traffic addressed to another
    ground station dropped), the machine polled, its messages sent, then a bounded
    ``wait(links, machine.wait_s)``.  Bounded by the machine's own deadlines."""
    unique = list({id(lk): lk for lk in links.values()}.values())
    next_hb = -math.inf
    while True:
        now = clock()
        if now >= next_hb:
            for lk in unique:
                lk.send(gcs_heartbeat())
            next_hb = now + machine.heartbeat_s
        for lk in unique:
            for msg in lk.poll():
                if not addressed_elsewhere(msg, gcs_sysid, gcs_compid):
                    machine.on_message(msg, lk, now)
        for sysid, msg in machine.poll(now):
            for lk in (unique if sysid is None else [links[sysid]]):
                lk.send(msg)
        if machine.done:
            return
        wait(unique, machine.wait_s)

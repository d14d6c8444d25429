"""How datagrams and time reach the vehicles of a fleet: one thread serving every socket.

Each datagram is parsed once (:func:`~sitl_mock.vehicle_link.parse_datagram`) and routed by
``target_system``: behind a router port every vehicle would see it, and a vehicle for which it
holds nothing (another target, another component) only counts it, exactly as if it had looked
(its from_gcs pipe counts it too; with faults on that pipe, or a signing key to judge every
message with, the vehicle gets its own copy through its pipe as before).  Broadcasts
(target_system 0) and messages without a target go to every vehicle.  So N vehicles behind one
port cost one parse per datagram, not N.

The vehicles' clocks are ticked every ``TICK_S`` of wall time, whatever the traffic; the
fault pipes deliver what is due as soon as it is due.
"""
from __future__ import annotations

import selectors
import threading
import traceback
from typing import Callable

from .clock import VehicleClock
from .endpoint import Endpoint
from .faults import FaultyPipe
from .vehicle_link import OUR_COMPONENTS, parse_datagram

#: Wall seconds between two ticks of the vehicles (protocol timers, flight, telemetry).
TICK_S = 0.005
#: A starved thread (held off the CPU longer than this, wall s) does not catch up: the rest of the
#: gap is lost to every vehicle alike (:meth:`VehicleClock.lose`), so the fleet runs slower than
#: its speed-up for that moment, as a starved ArduPilot SITL does, instead of jumping many
#: simulated seconds between two looks of the ground station.
MAX_CATCH_UP_WALL_S = 0.05
#: Exceptions of the vehicles' thread kept before it gives up.
MAX_ERRORS = 20


def audience(msgs) -> tuple[bool, set[int]]:
    """Who the messages of one datagram are for: (everyone, the sysids addressed)."""
    everyone, sysids = False, set()
    for msg in msgs:
        tcomp = getattr(msg, "target_component", None)
        if tcomp is not None and tcomp not in OUR_COMPONENTS:
            continue  # another component: no autopilot takes it
        tgt = getattr(msg, "target_system", None)
        if tgt is None or tgt == 0:
            everyone = True
        else:
            sysids.add(tgt)
    return everyone, sysids


class Router:
    """The sockets, pipes and vehicles of one fleet, and the loop that serves them.

    vehicles: {sysid: MockVehicle}; from_gcs / to_gcs: {sysid: FaultyPipe} (from_gcs delivers
    a list of parsed messages to the vehicle); endpoints: every bound socket; clock: the
    vehicles' :class:`~sitl_mock.clock.VehicleClock` (its ``wall`` times sockets and pipes).
    """

    def __init__(self, vehicles: dict, from_gcs: dict[int, FaultyPipe],
                 to_gcs: dict[int, FaultyPipe], endpoints, clock: VehicleClock):
        self.vehicles = vehicles
        self.from_gcs = from_gcs
        self.to_gcs = to_gcs
        self.endpoints: list[Endpoint] = list(endpoints)
        self.clock = clock
        self.wall: Callable[[], float] = clock.wall
        self._queued: set[FaultyPipe] = set()  # pipes holding datagrams for later
        for pipe in list(from_gcs.values()) + list(to_gcs.values()):
            pipe.on_queue = self._queued.add

    def route(self, ep: Endpoint, data: bytes, now: float) -> None:
        """One datagram that reached ``ep`` at wall time ``now``."""
        msgs = parse_datagram(data)
        vnow = self.clock.now()
        if ep.port_index:  # a vehicle's further port: no faults, every message judged
            for s in ep.vehicles:
                self.vehicles[s].accept(msgs, vnow, port=ep.port_index)
            return
        everyone, sysids = audience(msgs)
        for s in ep.vehicles:
            pipe, veh = self.from_gcs[s], self.vehicles[s]
            if not everyone and s not in sysids and veh.guard is None and pipe.idle:
                pipe.pass_by()
                veh.overhear(len(msgs), vnow)
            else:
                pipe.offer(msgs, now)

    def tick(self, wall: float) -> None:
        """Every vehicle to the vehicle clock's now (HEARTBEATs to ``wall``)."""
        vnow = self.clock.now()
        for v in self.vehicles.values():
            v.tick(vnow, wall)

    def _timeout(self, next_tick: float) -> float:
        due = next_tick
        for p in self._queued:
            d = p.next_due()
            if d is not None and d < due:
                due = d
        return max(0.0, due - self.wall())

    def _run_pipes(self, now: float) -> None:
        for p in list(self._queued):
            p.run_due(now)
            if p.next_due() is None:
                self._queued.discard(p)

    def serve(self, stop: threading.Event, lock, errors: list[str]) -> None:
        """Serve until ``stop`` is set; exceptions are appended to ``errors`` (the vehicles
        keep running) until there are more than MAX_ERRORS."""
        sel = selectors.DefaultSelector()
        for ep in self.endpoints:
            sel.register(ep.sock, selectors.EVENT_READ, ep)
        next_tick = last_tick = self.wall()
        try:
            while not stop.is_set():
                ready = sel.select(self._timeout(next_tick))
                with lock:
                    now = self.wall()
                    try:
                        for key, _ in ready:
                            for data in key.data.datagrams(now):
                                self.route(key.data, data, now)
                        self._run_pipes(now)
                        if now >= next_tick:
                            self.clock.lose(now - last_tick - MAX_CATCH_UP_WALL_S)
                            self.tick(now)
                            next_tick, last_tick = now + TICK_S, now
                    except Exception:  # keep the vehicles alive, report at exit
                        errors.append(traceback.format_exc())
                        if len(errors) > MAX_ERRORS:
                            raise
        finally:
            sel.close()

"""A replay told to an observer as it flies (``gcs replay --view``), or vehicles watched flying
missions started elsewhere (``gcs fly --view``, :func:`watch_fleet`): the vehicles' states,
separation warnings, threats, re-plans and swaps, from the telemetry and the re-planner the
flight already has, and what its separation monitor did.

:class:`ReplayFeed` is the flight's progress callback (``fly_missions(progress=...)``, called on
every position a flying vehicle reports).  At most every ``interval_s`` wall seconds it tells its
:class:`gcs.flight.observer.FlightObserver` (the web view's :class:`gcs.view.state.FleetState`)
the states of the vehicles heard since, the warnings of a
:class:`gcs.flight.watch.SeparationWatch` on the plan's d_ss(t), the arrivals, and what the
:class:`gcs.flight.dynamic.ThreatResponder` did since (a threat known, the re-plan, each swap)
and the actions of its :class:`gcs.flight.sepmon.SeparationMonitor`.
Positions km in the scenario's local frame, times the vehicles' seconds since their start.
"""
from __future__ import annotations

import math
import time
from typing import Callable

from ..flight.monitor import VehicleMonitor
from ..flight.observer import EventKind, FlightEvent, state_from_log
from ..flight.watch import SeparationWatch
from ..link.dispatcher import Dispatcher
from ..mission.geodesy import latlon_e7_to_local

FEED_INTERVAL_S = 0.1  # wall seconds between two publications: the page updates at 4 Hz


class ReplayFeed:
    """The progress callback that feeds ``observer`` (module docstring).  ``warn_margin_m``: a
    pair is warned of within d_ss(t) + this margin (m); ``responder``: the flight's
    :class:`~gcs.flight.dynamic.ThreatResponder` (None: no threats); ``armed_only``: only pairs
    of armed vehicles are watched (vehicles watched on the ground before their start)."""

    def __init__(self, observer, scenario, plan, *, responder=None, warn_margin_m: float = 0.0,
                 interval_s: float = FEED_INTERVAL_S, clock: Callable[[], float] = time.monotonic,
                 armed_only: bool = False, monitor=None):
        c = scenario.constraints
        horizon = max(v.arrival_s for v in plan.vehicles)
        self.observer, self.scenario, self.responder = observer, scenario, responder
        self.monitor, self.told = monitor, 0  # the separation monitor, its actions told so far
        self.watch = SeparationWatch(c.safe_distance_km, c.final_safe_distance_km,
                                     c.final_phase_fraction * horizon, warn_margin_m / 1000.0, armed_only=armed_only)
        self.interval_s, self.clock = interval_s, clock
        self.logs: dict = {}
        self.states: dict = {}
        self.changed: set[int] = set()
        self.arrived: set[int] = set()
        self.next_s = -math.inf
        self._seen: dict[int, list] = {}  # responder event index -> [threat told, re-plan told, swaps told]

    def __call__(self, sysid: int, log) -> None:
        """The flight's progress callback: ``log`` (a FlightLog) has a new position."""
        self.logs[sysid] = log
        self.changed.add(sysid)
        now = self.clock()
        if now >= self.next_s:
            self.next_s = now + self.interval_s
            self.publish()

    def _to_local(self, lat_e7: int, lon_e7: int, alt_m: float) -> tuple[float, float, float]:
        x, y = latlon_e7_to_local(lat_e7, lon_e7, self.scenario.origin)
        return float(x), float(y), (alt_m - self.scenario.origin.alt_m) / 1000.0

    def publish(self) -> None:
        """Tell the observer what changed since the last publication."""
        fresh = []
        for s in sorted(self.changed):
            st = state_from_log(self.logs[s], self._to_local)
            if st is not None:
                self.states[s] = st
                fresh.append(st)
        self.changed.clear()
        if not fresh:
            return
        self.observer.on_states(fresh)
        t = max(st.t_s for st in self.states.values())
        events = self.watch.update(self.states)
        for st in fresh:
            if st.arrived and st.sysid not in self.arrived:
                self.arrived.add(st.sysid)
                events.append(FlightEvent(EventKind.ARRIVED, st.t_s, f"UAV {st.sysid} reached its goal at "
                                                                     f"t = {st.t_s:.0f} s", (st.sysid,)))
        events += responder_events(self.responder.events if self.responder is not None else [], t, self._seen)
        if self.monitor is not None:
            new, self.told = self.monitor.actions[self.told:], len(self.monitor.actions)
            events += [FlightEvent(EventKind.SEPARATION_ACTION, a.t_s, a.text, (a.sysid,)) for a in new]
        for e in events:
            self.observer.on_event(e)

def watch_fleet(session, scenario, plan, missions: dict, observer, *, warn_margin_m: float = 0.0,
                until: Callable[[], bool] | None = None, max_s: float = math.inf) -> dict:
    """Watch the vehicles of ``missions`` over ``session`` (a :class:`gcs.link.session.Session`)
    and tell ``observer`` their states, separation warnings (pairs of armed vehicles) and arrivals
    (a :class:`ReplayFeed`) until ``until()`` says so, ``max_s`` s of the session's clock pass or a
    KeyboardInterrupt;
    nothing is commanded but the telemetry streams (:mod:`gcs.flight.monitor`).  Returns each
    vehicle's :class:`gcs.flight.vehicle_run.FlightLog`."""
    feed = ReplayFeed(observer, scenario, plan, warn_margin_m=warn_margin_m, armed_only=True)
    d = Dispatcher(session)
    monitors = [d.add(VehicleMonitor(s, m, feed)) for s, m in missions.items()]
    try:
        d.run(max_seconds=max_s, until=until)
    finally:
        feed.publish()
    return {m.sysid: m.log for m in monitors}


def responder_events(replans, t: float, seen: dict) -> list[FlightEvent]:
    """What the threat responder's events (gcs.flight.dynamic.ReplanEvent) hold that ``seen``
    ({index: [threat told, re-plan told, swaps told]}, updated) has not told yet, at the fleet's
    time ``t`` (s; inf: everything, after the flight): threats known, re-plans, swaps."""
    out = []
    for i, ev in enumerate(replans):
        done = seen.setdefault(i, [False, False, 0])
        if not done[0] and t >= ev.known_s:
            done[0] = True
            out.append(FlightEvent(EventKind.THREAT, ev.known_s, f"threat {', '.join(ev.threats)} known at "
                                                                 f"t = {ev.known_s:g} s"))
        if not done[1] and (math.isfinite(ev.t_s) or ev.message):
            done[1] = True
            who = ", ".join(f"UAV {s}" for s in ev.replanned) or "no vehicle"
            out.append(FlightEvent(EventKind.REPLAN, ev.t_s if math.isfinite(ev.t_s) else min(t, ev.known_s),
                                   f"re-plan around {', '.join(ev.threats)}: {who} re-planned "
                                   f"({ev.cpu_s:.2f} s CPU); {ev.message}", tuple(ev.replanned), dict(ev.new_paths)))
        for w in ev.swaps[done[2]:]:
            paths = {w.sysid: ev.new_paths[w.sysid]} if w.ok and w.sysid in ev.new_paths else {}
            out.append(FlightEvent(EventKind.SWAP, w.t_s if w.t_s is not None else min(t, ev.known_s),
                                   f"{w.message} ({w.wall_s:.2f} s)", (w.sysid,), paths))
        done[2] = len(ev.swaps)
    return out


def chain(*callbacks):
    """One progress callback calling each of ``callbacks`` (None ones left out) in turn."""
    calls = [c for c in callbacks if c is not None]
    if not calls:
        return None
    if len(calls) == 1:
        return calls[0]

    def call(sysid, log):
        for c in calls:
            c(sysid, log)

    return call

"""The live fleet as the web view knows it: the latest state of each vehicle, its trail, the
events so far and the paths re-planned in flight.  A :class:`gcs.flight.observer.FlightObserver`
(the flight's thread writes) that each page's session reads (the server's thread), under one lock.

Each write bumps a version; a session keeps a :class:`Cursor` and asks :meth:`FleetState.since`
for what is new to it (the states, the trail points, the events), so a page receives only what
changed.  Trail points are kept every ``trail_step_s`` of a vehicle's time.  Positions km in the
scenario's local frame, times the vehicles' seconds since their start.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np

from ..flight.observer import EventKind, FlightEvent, VehicleState

TRAIL_STEP_S = 1.0  # a trail point per second of a vehicle's time


@dataclass
class Cursor:
    """How far one reader has read: the trail points and events it has seen."""

    trail: dict = field(default_factory=dict)  # sysid -> points seen
    events: int = 0
    version: int = -1


@dataclass
class Update:
    """What is new to a reader: the latest states ({sysid: VehicleState}), the trail points it has
    not seen ({sysid: [(t, x, y)]} s, km: each trail goes on from the reader's last point), events,
    re-planned paths ({sysid: (N, 3) km}), the fleet's time (s) and the pairs under a separation
    warning now."""

    states: dict
    trail: dict
    events: list
    paths: dict
    t_s: float
    warned: set


class FleetState:
    """The live fleet (module docstring)."""

    def __init__(self, trail_step_s: float = TRAIL_STEP_S):
        self.trail_step_s = trail_step_s
        self._lock = threading.Lock()
        self._states: dict[int, VehicleState] = {}
        self._trails: dict[int, list[tuple[float, float, float, float]]] = {}  # (t, x, y, z)
        self._events: list[FlightEvent] = []
        self._paths: dict[int, np.ndarray] = {}
        self._warned: set = set()
        self.version = 0

    # ---------------------------------------------------------------- the flight writes
    def on_states(self, states) -> None:
        with self._lock:
            for st in states:
                self._states[st.sysid] = st
                tr = self._trails.setdefault(st.sysid, [])
                if not tr or st.t_s - tr[-1][0] >= self.trail_step_s:
                    tr.append((st.t_s, st.x_km, st.y_km, st.z_km))
            self.version += 1

    def on_event(self, event: FlightEvent) -> None:
        with self._lock:
            self._events.append(event)
            if event.kind is EventKind.SEPARATION:
                self._warned.add(event.sysids)
            elif event.kind is EventKind.SEPARATION_CLEAR:
                self._warned.discard(event.sysids)
            for s, p in event.paths.items():
                self._paths[s] = np.asarray(p, float)
            self.version += 1

    # ---------------------------------------------------------------- a page reads
    def since(self, cursor: Cursor) -> Update | None:
        """What is new to ``cursor`` (None: nothing), and the cursor moved past it."""
        with self._lock:
            if cursor.version == self.version:
                return None
            cursor.version = self.version
            points = {}
            for s, tr in self._trails.items():
                k = cursor.trail.get(s, 0)
                if k < len(tr):
                    points[s] = [(p[0], p[1], p[2]) for p in tr[k:]]
                cursor.trail[s] = len(tr)
            events = self._events[cursor.events:]
            cursor.events = len(self._events)
            t = max((st.t_s for st in self._states.values()), default=0.0)
            return Update(dict(self._states), points, events, dict(self._paths), t, set(self._warned))

    def positions_at(self, t_s: float) -> dict:
        """{sysid: (x_km, y_km, z_km, heading_deg or None)} along each trail at ``t_s`` (s), held at
        its ends: the vehicles where they were at a past time (the page's time slider)."""
        out = {}
        with self._lock:
            for s, tr in self._trails.items():
                if not tr:
                    continue
                a = np.asarray(tr, float)
                pos = [float(np.interp(t_s, a[:, 0], a[:, k])) for k in (1, 2, 3)]
                i = int(np.clip(np.searchsorted(a[:, 0], t_s), 1, len(a) - 1)) if len(a) > 1 else 0
                hdg = None
                if len(a) > 1:
                    dx, dy = a[i, 1] - a[i - 1, 1], a[i, 2] - a[i - 1, 2]
                    hdg = float(np.degrees(np.arctan2(dx, dy)) % 360.0) if abs(dx) + abs(dy) > 1e-9 else None
                out[s] = (*pos, hdg)
        return out

    @property
    def events(self) -> list[FlightEvent]:
        with self._lock:
            return list(self._events)

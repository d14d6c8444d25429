"""What a flight tells whoever watches it (the web view, :mod:`gcs.view`): a snapshot of each
vehicle and the events as they arise, made from the telemetry the flight already receives.

A :class:`FlightObserver` gets :meth:`~FlightObserver.on_states` (one :class:`VehicleState` per
vehicle whose telemetry changed) and :meth:`~FlightObserver.on_event` (a
:class:`FlightEvent`: a separation warning and its end, a threat becoming known, a re-plan, a
mission swap, an arrival, an action of the separation monitor).  :func:`state_from_log` reads a state off a
:class:`gcs.flight.vehicle_run.FlightLog`.  Times are each vehicle's seconds since its start
(the plan's t), positions km in the scenario's local frame (x east, y north, z up above the
datum), headings degrees clockwise from north.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Callable, Protocol, Sequence


@dataclass(frozen=True)
class VehicleState:
    """One vehicle as last reported: ``t_s`` its time since its start, position km, ``heading_deg``
    (None: not reported), ``mode`` (the autopilot's name for it), ``item`` the mission item it
    flies to (-1: none yet), ``armed``, ``arrived`` (reached its goal item)."""

    sysid: int
    t_s: float
    x_km: float
    y_km: float
    z_km: float
    heading_deg: float | None = None
    mode: str = ""
    item: int = -1
    armed: bool = False
    arrived: bool = False


class EventKind(enum.Enum):
    """What a :class:`FlightEvent` is about."""

    SEPARATION = "separation"              # two vehicles closer than d_ss(t) (+ the warning margin)
    SEPARATION_CLEAR = "separation clear"  # ... and apart again
    THREAT = "threat"                      # a threat became known (its known_s passed)
    REPLAN = "re-plan"                     # the fleet was re-planned around it
    SWAP = "swap"                          # a vehicle's mission was swapped in flight
    ARRIVED = "arrived"                    # a vehicle reached its goal item
    SEPARATION_ACTION = "separation action"  # the separation monitor acted on a predicted breach


@dataclass(frozen=True)
class FlightEvent:
    """One event: its kind, the fleet's time (s), a line for a person, the vehicles concerned,
    and for a re-plan the new paths ({sysid: (N, 3) km})."""

    kind: EventKind
    t_s: float
    text: str
    sysids: tuple[int, ...] = ()
    paths: dict = field(default_factory=dict)


class FlightObserver(Protocol):
    """Whoever watches a flight; called from the flight's loop, so each call must be quick."""

    def on_states(self, states: Sequence[VehicleState]) -> None: ...

    def on_event(self, event: FlightEvent) -> None: ...


def state_from_log(log, to_local: Callable[[int, int, float], tuple[float, float, float]]) -> VehicleState | None:
    """The state of a :class:`~gcs.flight.vehicle_run.FlightLog`'s vehicle after its last sample
    (None before its start or without a sample).  ``to_local(lat_e7, lon_e7, alt_amsl_m)``: km
    in the scenario's frame."""
    if not log.samples or log.start_s is None:
        return None
    t, lat, lon, alt, _ = log.samples[-1]
    x, y, z = to_local(lat, lon, alt)
    return VehicleState(log.sysid, t - log.start_s, x, y, z, log.heading_deg, log.mode, log.current_seq,
                        log.armed, log.arrived)

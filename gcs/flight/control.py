"""Vehicle control over MAVLink for replay: discover, check home, wait until armable, start, record.

The ground side of a flight (the uploader does the mission protocol; this module does the rest).
:func:`fly_missions` runs one state machine per vehicle, all in one receive loop:

1. **hello**: the vehicle's HEARTBEAT gives its type (:func:`vehicle_kind`: copter / plane) and
   autopilot.
2. **telemetry**: MAV_CMD_SET_MESSAGE_INTERVAL for GLOBAL_POSITION_INT (``rate_hz``),
   MISSION_CURRENT, SYS_STATUS, GPS_RAW_INT, EKF_STATUS_REPORT and HOME_POSITION (ArduPilot
   sends none of them until asked).  Only GLOBAL_POSITION_INT is required; a vehicle that
   answers UNSUPPORTED for the others is judged without them.
3. **ready**: HOME_POSITION (asked with MAV_CMD_REQUEST_MESSAGE) must be within
   ``home_tolerance_m`` of the mission's home, else one :class:`HomeMismatch` line says which
   ``--home`` to boot each wrong vehicle with, and nothing is commanded; once every home is
   right, each vehicle must be armable: the SYS_STATUS
   pre-arm bit healthy (where the vehicle reports it), a 3D GPS fix (where GPS_RAW_INT comes),
   within ``ready_timeout_s`` of the vehicle's own time (the last "PreArm:" STATUSTEXT is the
   reason when it never is).
4. **start**, all vehicles together (:func:`start_sequence`): ArduCopter GUIDED (before the
   common start, confirmed by HEARTBEAT), then arm,
   AUTO and MISSION_START back to back (an armed copter on the ground disarms itself after
   DISARM_DELAY, 10 s of *simulated* time, half a wall second at 20x); ArduPlane AUTO, then
   arm (it launches on its take-off item); other autopilots arm and MISSION_START.  A vehicle
   seen disarmed on the ground after its start is started again (``START_ATTEMPTS``).
5. **flying**: GLOBAL_POSITION_INT, MISSION_CURRENT and MISSION_ITEM_REACHED are recorded until
   the vehicle reached its goal item and ``tail_s`` more of its time passed.

The parts are pure state machines on an injected clock, as the uploader's: one command
(:mod:`gcs.flight.command_op`: COMMAND_ACK awaited, re-sent with the confirmation incremented
every ``retry_s``, ``attempts`` times at most; IN_PROGRESS and TEMPORARILY_REJECTED waited out;
a mode confirmed by HEARTBEAT ``custom_mode``), one vehicle (:mod:`gcs.flight.vehicle_run`),
the fleet (:mod:`gcs.flight.fleet`: :class:`Discovery`, :class:`FleetFlight` and the loop
:func:`run_loop`).  This module opens the links (one context manager,
:func:`gcs.link.routing.open_links`) and runs them; ``clock`` and ``wait`` are injectable, so
tests fly on fake time (tests/gcs/test_control_fleet.py).  Times in a :class:`FlightLog`
are the vehicle's own ``time_boot_ms`` / 1000 (simulated seconds on a sped-up SITL or mock).
Bounds: ``time_limit_s`` of each vehicle's own time after its start, and a wall-clock bound
derived from it and the measured speed-up (vehicle seconds per wall second); nothing here
blocks without a deadline.
"""
from __future__ import annotations

import time
from typing import Callable, Mapping

from ..mission.items import Mission
from ..link.connection import wait_readable
from ..link.routing import open_links
from .fleet import HOME_WAIT_S, Discovery, FleetFlight, run_loop  # noqa: F401
from .vehicle_run import (ControlError, FlightLog, FlightSettings, HomeMismatch, VehicleRun,  # noqa: F401
                          goal_seq, start_sequence, takeoff_seq, vehicle_kind)


def discover(connection, *, timeout_s: float = 3.0, signing_key=None,
             clock: Callable[[], float] = time.monotonic, wait=wait_readable) -> list[int]:
    """System ids of the vehicles (not ground stations) heard by HEARTBEAT within ``timeout_s``.

    Listens for the whole ``timeout_s`` when nothing was heard, else returns 0.5 s after the
    last new vehicle (so a fleet is complete).  ``connection``: a URL or a list of URLs (or
    links: anything with ``poll`` / ``send``).  ``clock`` (s) and ``wait(links, s)``: the
    time and the bounded wait of the loop (fakes in tests).
    """
    urls = list(connection) if isinstance(connection, (list, tuple)) else [connection]
    machine = Discovery(timeout_s)
    with open_links(urls, range(len(urls)), signing_key=signing_key) as links:
        run_loop(links, machine, clock=clock, wait=wait)
    return sorted(machine.found)


def fly_missions(connection, missions: Mapping[int, Mission], *, homes: Mapping | None = None,
                 settings: FlightSettings = FlightSettings(), signing_key=None,
                 sitl_hint: str | None = None, schedules: Mapping | None = None,
                 progress: Callable[[int, FlightLog], None] | None = None,
                 dynamic=None, clock: Callable[[], float] = time.monotonic,
                 wait=wait_readable) -> dict[int, FlightLog]:
    """Fly the (already uploaded) missions and record the telemetry; one :class:`FlightLog` each.

    ``connection``: a URL or a list of URLs (one, or one per vehicle in the order of
    ``missions``), or links (anything with ``poll`` / ``send``).  ``homes``: {sysid: (lat deg,
    lon deg, alt m AMSL, heading deg)}, the home
    each vehicle must have (None: not checked).  ``sitl_hint``: the command that starts SITL at
    the right homes, named when a home is wrong.  ``schedules``: {sysid:
    :class:`gcs.flight.schedule.ScheduleKeeper`} keep vehicles on the plan's schedule in flight (none:
    each flies its mission's speed as is).  Raises :class:`ControlError` (a
    :class:`HomeMismatch` for a wrong home) before anything flies when a vehicle is not heard,
    never armable, or a command is refused or unanswered; a vehicle that has not arrived when
    time is up is returned with ``arrived`` False and a message naming where it was.
    ``dynamic``: a :class:`gcs.flight.dynamic.ThreatResponder`, polled in the loop with the runs
    and links (re-plans and swaps missions at each threat's known_s).  ``clock`` (s) and
    ``wait(links, s)``: the loop's time and bounded wait (fakes in tests); the "wall" times of
    the settings and the log are this clock's.
    """
    sysids = list(missions)
    with open_links(connection, sysids, signing_key=signing_key) as links:
        homes = homes or {}
        schedules = schedules or {}
        runs = {s: VehicleRun(s, missions[s], homes.get(s), settings, sitl_hint,
                              _name(connection, sysids, s), schedules.get(s)) for s in sysids}
        run_loop(links, FleetFlight(runs, links, sitl_hint, progress, dynamic), clock=clock, wait=wait)
        for r in runs.values():
            r.log.finished_wall = clock()
        return {s: runs[s].log for s in sysids}


def _name(connection, sysids, sysid):
    if isinstance(connection, (list, tuple)):
        return connection[0] if len(connection) == 1 else connection[sysids.index(sysid)]
    return connection

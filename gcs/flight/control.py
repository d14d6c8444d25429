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
4. **start**, all vehicles together (:func:`start_sequence`): ArduCopter GUIDED, then arm,
   AUTO and MISSION_START back to back (an armed copter on the ground disarms itself after
   DISARM_DELAY, 10 s of *simulated* time, half a wall second at 20x); ArduPlane AUTO, then
   arm (it launches on its take-off item); other autopilots arm and MISSION_START.  A vehicle
   seen disarmed on the ground after its start is started again (``START_ATTEMPTS``).
5. **flying**: GLOBAL_POSITION_INT, MISSION_CURRENT and MISSION_ITEM_REACHED are recorded until
   the vehicle reached its goal item and ``tail_s`` more of its time passed.

Every command waits for its COMMAND_ACK and is re-sent (confirmation incremented) every
``CMD_RETRY_S`` wall seconds, ``CMD_ATTEMPTS`` times at most.  Times in a :class:`FlightLog`
are the vehicle's own ``time_boot_ms`` / 1000 (simulated seconds on a sped-up SITL or mock).
Bounds: ``time_limit_s`` of each vehicle's own time after its start, and a wall-clock bound
derived from it and the measured speed-up (vehicle seconds per wall second); nothing here
blocks without a deadline.
"""
from __future__ import annotations

import contextlib
import time
from typing import Callable, Mapping

from ..mission.items import Mission
from ..link.connection import gcs_heartbeat, mavutil, wait_readable
from ..link.routing import open_links
from .vehicle_run import (ControlError, FlightLog, FlightSettings, HomeMismatch, VehicleRun,  # noqa: F401
                          goal_seq, start_sequence, takeoff_seq, vehicle_kind)

MAV = mavutil.mavlink
HOME_WAIT_S = 5.0  # wall seconds to hear the other vehicles' homes once one is wrong


def discover(connection, *, timeout_s: float = 3.0, signing_key=None) -> list[int]:
    """System ids of the vehicles (not ground stations) heard by HEARTBEAT within ``timeout_s``.

    Listens for the whole ``timeout_s`` when nothing was heard, else returns 0.5 s after the
    last new vehicle (so a fleet is complete).  ``connection``: a URL or a list of URLs.
    """
    urls = list(connection) if isinstance(connection, (list, tuple)) else [connection]
    found: set[int] = set()
    with open_links(urls, range(len(urls)), signing_key=signing_key) as by_index:
        links = list(by_index.values())
        t0 = time.monotonic()
        t_end = t0 + timeout_s
        last_new = None
        next_hb = t0
        while True:
            now = time.monotonic()
            if now >= next_hb:
                for lk in links:
                    lk.send(gcs_heartbeat())
                next_hb = now + 0.5
            for lk in links:
                for msg in lk.poll():
                    if msg.get_type() == "HEARTBEAT" and msg.type != MAV.MAV_TYPE_GCS \
                            and msg.autopilot != MAV.MAV_AUTOPILOT_INVALID:
                        s = msg.get_srcSystem()
                        if s not in found:
                            found.add(s)
                            last_new = now
            if now >= t_end or (last_new is not None and now - last_new >= 0.5):
                return sorted(found)
            wait_readable(links, 0.05)


def fly_missions(connection, missions: Mapping[int, Mission], *, homes: Mapping | None = None,
                 settings: FlightSettings = FlightSettings(), signing_key=None,
                 sitl_hint: str | None = None, schedules: Mapping | None = None,
                 progress: Callable[[int, FlightLog], None] | None = None,
                 dynamic=None) -> dict[int, FlightLog]:
    """Fly the (already uploaded) missions and record the telemetry; one :class:`FlightLog` each.

    ``connection``: a URL or a list of URLs (one, or one per vehicle in the order of
    ``missions``).  ``homes``: {sysid: (lat deg, lon deg, alt m AMSL, heading deg)}, the home
    each vehicle must have (None: not checked).  ``sitl_hint``: the command that starts SITL at
    the right homes, named when a home is wrong.  ``schedules``: {sysid:
    :class:`gcs.flight.schedule.ScheduleKeeper`} keep vehicles on the plan's schedule in flight (none:
    each flies its mission's speed as is).  Raises :class:`ControlError` (a
    :class:`HomeMismatch` for a wrong home) before anything flies when a vehicle is not heard,
    never armable, or a command is refused or unanswered; a vehicle that has not arrived when
    time is up is returned with ``arrived`` False and a message naming where it was.
    ``dynamic``: a :class:`gcs.flight.dynamic.ThreatResponder`, polled in the loop with the runs
    and links (re-plans and swaps missions at each threat's known_s).
    """
    sysids = list(missions)
    stack = contextlib.ExitStack()  # closes what open_links opened, a partial open too
    try:
        links = stack.enter_context(open_links(connection, sysids, signing_key=signing_key))
        homes = homes or {}
        schedules = schedules or {}
        runs = {s: VehicleRun(s, missions[s], homes.get(s), settings, sitl_hint,
                              _name(connection, sysids, s), schedules.get(s)) for s in sysids}
        _fly(runs, links, sitl_hint, progress, dynamic)
        for r in runs.values():
            r.log.finished_wall = time.monotonic()
        return {s: runs[s].log for s in sysids}
    finally:
        stack.close()


def _fly(runs: dict, links: dict, sitl_hint: str | None, progress, dynamic) -> None:
    """The flight loop: heartbeats every 1 s, telemetry to the runs, the common start, the runs'
    commands to their links, the home check; returns when every run is done."""
    unique = list({id(lk): lk for lk in links.values()}.values())
    wrong: dict[int, str] = {}
    first_wrong = None
    next_hb = 0.0
    started = False
    while True:
        now = time.monotonic()
        if now >= next_hb:
            for lk in unique:
                lk.send(gcs_heartbeat())
            next_hb = now + 1.0
        for lk in unique:
            for msg in lk.poll():
                r = runs.get(msg.get_srcSystem())
                if r is not None and links[r.sysid] is lk:
                    r.on_message(msg, now, progress)
        if not started and all(r.waiting_for_start for r in runs.values()):
            started = True  # everyone armable: the common start, in this one iteration
            for r in runs.values():
                r.release(now)
        first_wrong = _poll_runs(runs, links, now, wrong, first_wrong)
        _check_homes(runs, wrong, first_wrong, now, sitl_hint)
        if dynamic is not None:
            dynamic.poll(now, runs, links)
        if all(r.done for r in runs.values()):
            return
        wait_readable(unique, 0.01)


def _poll_runs(runs: dict, links: dict, now: float, wrong: dict[int, str], first_wrong):
    """Send each run's due commands; a wrong home goes into ``wrong`` and ends that run.  Returns
    the monotonic time (s) of the first wrong home (None while there is none)."""
    for r in runs.values():
        try:
            for msg in r.poll(now):
                links[r.sysid].send(msg)
        except HomeMismatch as e:
            wrong[r.sysid], r.done = str(e), True
            first_wrong = first_wrong or now
    return first_wrong


def _check_homes(runs: dict, wrong: dict[int, str], first_wrong, now: float,
                 sitl_hint: str | None) -> None:
    """Raise :class:`HomeMismatch` once every home is known (or HOME_WAIT_S s after the first
    wrong one); clear the runs to fly when every home is right."""
    if wrong and (all(r.home_ok or r.sysid in wrong for r in runs.values())
                  or now - first_wrong > HOME_WAIT_S):
        hint = f" (or run: {sitl_hint})" if sitl_hint else ""
        raise HomeMismatch("; ".join(wrong[s] for s in sorted(wrong)) + hint, min(wrong))
    if not wrong and all(r.home_ok for r in runs.values()):
        for r in runs.values():
            r.cleared = True


def _name(connection, sysids, sysid):
    if isinstance(connection, (list, tuple)):
        return connection[0] if len(connection) == 1 else connection[sysids.index(sysid)]
    return connection

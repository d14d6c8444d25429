"""Vehicle control over MAVLink for replay: check home, wait until armable, start, record (which
vehicles answer: :func:`gcs.link.discovery.discover`).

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
(:mod:`gcs.link.command_op`: COMMAND_ACK awaited, re-sent with the confirmation incremented
every ``retry_s``, ``attempts`` times at most; IN_PROGRESS and TEMPORARILY_REJECTED waited out;
a mode confirmed by HEARTBEAT ``custom_mode``), one vehicle (:mod:`gcs.flight.vehicle_run`),
the fleet (:mod:`gcs.flight.fleet`: :class:`FleetFlight`), all run by the
session's one loop (:class:`gcs.link.dispatcher.Dispatcher`).  The facades take a
:class:`gcs.link.session.Session` (or build one from a URL); its ``clock`` and ``wait`` are
injectable, so tests fly on fake time (tests/gcs/test_control_fleet.py).  Times in a :class:`FlightLog`
are the vehicle's own ``time_boot_ms`` / 1000 (simulated seconds on a sped-up SITL or mock).
Bounds: ``time_limit_s`` of each vehicle's own time after its start, and a wall-clock bound
derived from it and the measured speed-up (vehicle seconds per wall second); nothing here
blocks without a deadline.
"""
from __future__ import annotations

from typing import Callable, Mapping

from ..link.dispatcher import Dispatcher
from ..link.uploader import WIND_UP_S
from ..link.session import session_for
from ..mission.items import Mission
from .fleet import HOME_WAIT_S, FleetFlight  # noqa: F401
from .vehicle_run import (ControlError, FlightLog, FlightSettings, HomeMismatch, VehicleRun,  # noqa: F401
                          goal_seq, start_sequence, takeoff_seq, vehicle_kind)


class FlightStopped(Exception):
    """A flight ended before its end: ``cause`` (a KeyboardInterrupt for Ctrl-C / SIGTERM, a
    :class:`ControlError`, any other error) and the logs recorded so far ({sysid: FlightLog})."""

    def __init__(self, cause: BaseException, logs: dict):
        super().__init__(str(cause) or type(cause).__name__)
        self.cause, self.logs = cause, logs


def fly_missions(session, missions: Mapping[int, Mission], *, homes: Mapping | None = None,
                 settings: FlightSettings = FlightSettings(), sitl_hint: str | None = None,
                 schedules: Mapping | None = None,
                 progress: Callable[[int, FlightLog], None] | None = None,
                 dynamic=None, joins: Mapping | None = None, monitor=None, **connect) -> dict[int, FlightLog]:
    """Fly the (already uploaded) missions and record the telemetry; one :class:`FlightLog` each.

    ``session``: a :class:`~gcs.link.session.Session`, or a URL or a list of URLs (one, or one
    per vehicle in the order of ``missions``), or links (anything with ``poll`` / ``send``;
    ``connect``: :func:`gcs.link.session.open_session`'s keywords for those).  ``homes``:
    {sysid: (lat deg, lon deg, alt m AMSL, heading deg)}, the home each vehicle must have (None:
    not checked).  ``sitl_hint``: the command that starts SITL at the right homes, named when a
    home is wrong.  ``schedules``: {sysid: :class:`gcs.flight.schedule.ScheduleKeeper`} keep
    vehicles on the plan's schedule in flight (none: each flies its mission's speed as is).
    Raises :class:`ControlError` (a :class:`HomeMismatch` for a wrong home) before anything
    flies when a vehicle is not heard, never armable, or a command is refused or unanswered; a
    vehicle that has not arrived when time is up is returned with ``arrived`` False and a
    message naming where it was.  ``dynamic``: a :class:`gcs.flight.dynamic.ThreatResponder`,
    polled with the runs (re-plans and swaps missions at each threat's known_s, its swaps
    registered with the same loop).  ``joins``: {sysid: :class:`gcs.flight.attach.Joining`}, the
    vehicles flying their missions already: followed from their current item (AUTO where they
    are in another mode), neither armed nor started, their track's t = 0 at the join's
    ``start_s``; the others start together as usual.  ``monitor``: a
    :class:`gcs.flight.sepmon.SeparationMonitor`, polled with the runs (predicts separation,
    commands the vehicles through their runs).  The "wall" times of the settings and the log are the
    session's clock's.  Interrupted (Ctrl-C), or failing once a vehicle has started, it raises
    :class:`FlightStopped` with the logs so far (the caller decides what the vehicles do); after
    Ctrl-C a mission swap under way is wound up first (:meth:`gcs.link.swap.SwapJob.stop`).
    """
    sysids = list(missions)
    with session_for(session, sysids, **connect) as ses:
        homes = homes or {}
        schedules = schedules or {}
        joins = joins or {}
        runs = {s: VehicleRun(s, missions[s], homes.get(s), settings, sitl_hint, ses.name(s),
                              schedules.get(s), joins.get(s)) for s in sysids}
        d = Dispatcher(ses)
        d.add(FleetFlight(runs, sitl_hint, progress, dynamic, dispatcher=d, monitor=monitor))
        try:
            d.run(max_seconds=float("inf"))  # bounded by the runs' own time limits
        except (KeyboardInterrupt, Exception) as e:
            if not any(r.log.started_wall is not None for r in runs.values()) and not isinstance(e, KeyboardInterrupt):
                raise  # nothing flew: the error as it is (a home mismatch, a vehicle not heard)
            if isinstance(e, KeyboardInterrupt):
                d.wind_up(WIND_UP_S)  # a mission swap under way ends in a whole mission (gcs.link.swap)
            for r in runs.values():
                r.log.finished_wall = ses.clock()
            raise FlightStopped(e, {s: runs[s].log for s in sysids}) from e
        for r in runs.values():
            r.log.finished_wall = ses.clock()
        return {s: runs[s].log for s in sysids}

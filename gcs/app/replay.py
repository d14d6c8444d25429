"""Replay: did the vehicles fly the plan?  Upload the missions, fly them (mock vehicles in-process
or real vehicles and SITL over a connection), record the tracks, check them.

:func:`upload_and_replay` uploads the missions (verified, :func:`gcs.link.uploader.upload_missions`)
and :func:`replay` flies them (:func:`gcs.flight.control.fly_missions`: home checked, telemetry
asked for, armable awaited, the vehicles started together by type, their telemetry followed),
turns each vehicle's GLOBAL_POSITION_INT stream into a track in the scenario's local frame
(:mod:`gcs.app.tracks`), writes the tracks as CSV and checks what was flown
(:func:`gcs.flight.track_checks.check_tracks`: separation, arrival spread, clearance, ceiling,
path deviation; with threats :mod:`gcs.flight.threat_checks`).  Times are each vehicle's seconds
since its start; positions km in the scenario's local frame.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..flight.control import FlightSettings, FlightStopped, fly_missions
from ..flight.dynamic import ThreatResponder
from ..flight.landing import land_airborne
from ..flight.schedule import ScheduleKeeper
from ..flight.avoid import AvoidSettings  # noqa: F401  (part of this API: the monitor's settings)
from ..flight.sepmon import MonitorSettings, SeparationMonitor
from ..flight.threat_checks import threat_checks
from ..flight.track_checks import Check, Tolerances, check_tracks  # Check, Tolerances: part of this API
from ..dialect import MAV
from ..link.settings import UploadSettings
from ..link.swap import start_swaps
from ..link.session import session_for
from ..link.uploader import upload_missions
from ..mission.items import Mission
from .mock import THREAT_SPEEDUP, mock_homes, start_mock_fleet
from .sitl import plan_homes
from .joining import with_start
from .live import ReplayFeed, chain
from .stop import Stopping, stop_flight
from .tracks import record_logs
from .view import write_plan_page

REPLAY_SPEEDUP = 100.0  # vehicle seconds per wall second unless told


@dataclass
class ReplayResult:
    """Tracks ({sysid: (N, 4) t_s, x_km, y_km, z_km}), arrivals (s, None = not arrived), checks."""

    tracks: dict[int, np.ndarray]
    arrivals: dict[int, float | None]
    checks: list[Check]
    files: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    messages: list[str] = field(default_factory=list)
    speedup: float | None = None  # the slowest vehicle's measured vehicle s per wall s
    time_limit_s: float | None = None
    speed_commands: dict[int, list] = field(default_factory=dict)  # {sysid: [(s since start, m/s)]}
    events: list = field(default_factory=list)  # gcs.flight.dynamic.ReplanEvent, one per known_s
    final_plan: object = None  # the plan flown at the end (re-planned paths), None: the first
    separation_actions: list = field(default_factory=list)  # gcs.flight.sepmon.SeparationAction

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    def to_dict(self) -> dict:
        return {"ok": self.ok, "checks": [c.to_dict() for c in self.checks],
                "arrivals_s": {str(k): _num(v) for k, v in self.arrivals.items()},
                "samples": {str(k): int(len(v)) for k, v in self.tracks.items()},
                "files": self.files, "wall_s": self.wall_s, "messages": self.messages,
                "speedup": self.speedup, "time_limit_s": self.time_limit_s,
                "speed_commands": {str(k): [[round(t, 1), round(v, 2)] for t, v in c]
                                   for k, c in self.speed_commands.items()},
                "replans": [e.to_dict() for e in self.events],
                "separation_actions": [a.to_dict() for a in self.separation_actions]}


def _num(x):
    return None if x is None or not math.isfinite(x) else float(x)


# ----------------------------------------------------------------------------------- replay

def default_speedup(scenario, mock: bool) -> float:
    """A replay's speed-up when not told: on mock vehicles 20 for a scenario with ``[[threat]]``
    tables (a re-plan takes wall seconds in which a sped-up vehicle flies on), else 100."""
    return THREAT_SPEEDUP if scenario.threats and mock else REPLAY_SPEEDUP


def flight_time_limit_s(plan, scenario, missions: dict[int, Mission]) -> float:
    """Vehicle seconds a flight may take from its start to its goal before it is called late.

    1.5 x (the plan's latest arrival + the take-off climb at the vehicles' climb limit) + 120 s:
    a real vehicle accelerates, climbs at its own rate and turns wider than the plan's corners.
    In flight, :mod:`gcs.flight.vehicle_run` extends it for a vehicle that is slower than planned but
    still making progress (1.25 x its projected arrival at its measured mean speed, at most 3 x).
    """
    horizon = max(vp.arrival_s for vp in plan.vehicles)
    climb = 0.0
    for s in missions:
        v = scenario.vehicle(s)
        climb = max(climb, scenario.mission.takeoff_alt_m / max(v.max_climb_m_s, 0.1))
    return 1.5 * (horizon + climb) + 120.0


def schedules(plan, scenario, missions: dict[int, Mission]) -> dict:
    """A :class:`gcs.flight.schedule.ScheduleKeeper` per vehicle whose mission commands a speed: its
    planned arrival, that speed and the scenario's speed limits for the vehicle."""
    out = {}
    for s, m in missions.items():
        speed = [it.param2 for it in m.items if it.command == MAV.MAV_CMD_DO_CHANGE_SPEED]
        v, vp = scenario.vehicle(s), plan.vehicle(s)
        if speed and math.isfinite(vp.arrival_s):
            out[s] = ScheduleKeeper(vp.arrival_s, float(speed[0]), v.min_speed_m_s, v.max_speed_m_s)
    return out


def default_swap(signing_key=None, settings=None):
    """The swap call of a replay: :func:`gcs.link.swap.start_swaps` with the flight's own loop
    (upload verified, MISSION_SET_CURRENT confirmed; on failure the old mission restored, else
    a hold at ``hold_at``; each bounded by 60 s); ``settings`` the uploader's (None: its
    defaults).  (``signing_key``: the flight's session signs already; kept for callers.)"""
    st = settings or UploadSettings()

    def swap(dispatcher, swaps, old, hold_at):
        return start_swaps(dispatcher, swaps, st, old=old, hold_at=hold_at, max_seconds=60.0)

    return swap


def replay(scenario, plan, missions: dict[int, Mission], connection, out_dir, *, speedup: float = 1.0,
           signing_key=None, tol: Tolerances = Tolerances(), rate_hz: float = 4.0,
           time_limit_s: float | None = None, sitl_hint: str | None = None, progress=None,
           pictures: bool = True, keep_schedule: bool = True, swap=None, pause=None, observer=None,
           warn_margin_m: float = 0.0, stopping: Stopping | None = None, joins=None,
           separation: MonitorSettings | None = None, say=None) -> ReplayResult:
    """Fly already-uploaded ``missions`` over ``connection`` and check the flown tracks.

    Writes ``track_uav<sysid>.csv``, ``replay_tracks.png`` and ``replay_separation.png`` into
    ``out_dir``.  Each vehicle must be at its mission's home (:func:`gcs.app.sitl.plan_homes`; else
    :class:`gcs.flight.control.HomeMismatch` naming ``sitl_hint``).  ``time_limit_s``: vehicle seconds
    from start to goal (None: :func:`flight_time_limit_s`, extended in flight for a slow but
    progressing vehicle; given: a hard limit); the wall-clock bound is it divided by the
    measured speed-up (``speedup``: the expected one until measured).  ``keep_schedule``: the
    ground station corrects each vehicle's speed in flight to keep the plan's common arrival
    (:mod:`gcs.flight.schedule`).  A scenario with ``[[threat]]`` tables is re-planned and the
    missions swapped in flight at each threat's known_s (:mod:`gcs.flight.dynamic`; ``swap``
    the swap call, default :func:`default_swap`), checked by :mod:`gcs.flight.threat_checks`,
    drawn with the threats and swaps, and animated (``replay.gif``); ``pause``: the in-process
    mock fleet, whose time stands still while the ground station re-plans.  ``observer``: a
    :class:`gcs.flight.observer.FlightObserver` told the flight as it flies (the web view's
    state, :class:`gcs.app.live.ReplayFeed`; separation warnings within d_ss(t) +
    ``warn_margin_m``); ``separation``, ``say``: the separation monitor's settings (None: none)
    and its lines (:mod:`gcs.flight.sepmon`).  With ``pictures`` ``plan.html`` is written too.  Raises :class:`gcs.flight.control.ControlError` when a vehicle cannot be flown; stopped
    mid-flight (Ctrl-C, SIGTERM, a lost link, an error), :class:`gcs.app.stop.FlightStop` once
    the vehicles were told what ``stopping`` says (default: fly on) and the tracks so far judged;
    ``joins``: the vehicles flying their missions already (:func:`gcs.flight.control.fly_missions`)."""
    t_wall = time.monotonic()
    homes = plan_homes(plan, scenario)
    limit = time_limit_s if time_limit_s is not None else flight_time_limit_s(plan, scenario, missions)
    st = FlightSettings(rate_hz=rate_hz, time_limit_s=limit, speedup=speedup, adaptive_limit=time_limit_s is None)
    dyn = (ThreatResponder(scenario, plan, missions, swap=swap or default_swap(signing_key), pause=pause)
           if scenario.threats else None)
    mon, feed = _watchers(scenario, plan, missions, separation, say, dyn, pause, observer, warn_margin_m)
    stopping = stopping or Stopping()
    with session_for(connection, list(missions), signing_key=signing_key) as ses:
        try:
            logs = fly_missions(ses, missions, homes={s: homes[s] for s in missions}, settings=st,
                                sitl_hint=sitl_hint, progress=chain(progress, feed),
                                schedules=schedules(plan, scenario, missions) if keep_schedule else None,
                                dynamic=dyn, joins=joins, monitor=mon)
        except FlightStopped as e:
            raise _stopped(ses, missions, e.cause, e.logs, stopping, scenario, plan, out_dir, tol, pictures,
                           dyn) from None
        finally:
            if dyn:
                dyn.close()
            if feed:
                feed.publish()  # what came after the last publication
        if any(lg.lost_link for lg in logs.values()):
            raise _stopped(ses, missions, None, logs, stopping, scenario, plan, out_dir, tol, pictures, dyn,
                           sorted(s for s, lg in logs.items() if lg.lost_link))
    tracks, arrivals, checks, files, msgs = judge_flight(scenario, plan, missions, logs, out_dir, tol, pictures=pictures,
                                                         dyn=dyn, held_s=mon.hold_windows() if mon else None)
    final, speed = dyn.absolute_plan() if dyn else plan, [lg.speedup for lg in logs.values() if lg.speedup]
    return ReplayResult(tracks, arrivals, checks, files, time.monotonic() - t_wall, msgs,
                        speedup=min(speed) if speed else None, time_limit_s=limit,
                        speed_commands={s: list(lg.speed_commands) for s, lg in logs.items()},
                        events=dyn.events if dyn else [], final_plan=final if dyn else None,
                        separation_actions=list(mon.actions) if mon else [])


def _watchers(scenario, plan, missions, separation, say, dyn, pause, observer, warn_margin_m):
    """(the separation monitor or None, the observer's feed or None) of a flight."""
    mon = (SeparationMonitor(scenario, plan, missions, separation, say=say, dynamic=dyn, pause=pause)
           if separation is not None and len(missions) > 1 else None)
    feed = (ReplayFeed(observer, scenario, plan, responder=dyn, warn_margin_m=warn_margin_m, monitor=mon)
            if observer else None)
    return mon, feed


def _stopped(ses, missions, cause, logs, stopping, scenario, plan, out_dir, tol, pictures, dyn, lost=None):
    """The :class:`FlightStop` of a flight stopped mid-way: the vehicles told, the tracks so far
    written and checked (as a finished flight's, up to where they end)."""
    def judge(logs):
        tracks, arrivals, checks, files, msgs = judge_flight(scenario, plan, missions, logs, out_dir, tol,
                                                             pictures=pictures, dyn=dyn)
        return ReplayResult(tracks, arrivals, checks, files, 0.0, msgs)

    return stop_flight(ses, list(missions), cause, logs, stopping, judge, lost)


def judge_flight(scenario, plan, missions: dict[int, Mission], logs, out_dir, tol: Tolerances = Tolerances(),
                 pictures: bool = True, dyn=None, held_s=None):
    """(tracks, arrivals, checks, files written, messages) of a flight's logs ({sysid: FlightLog},
    flown or read from a ``.tlog``): the track CSVs written into ``out_dir``, the checks of
    :func:`gcs.flight.track_checks.check_tracks` (with ``dyn``, the re-planner, the swapped paths
    and the threat checks; ``held_s`` the separation monitor's holds) and the replay's pictures
    and page."""
    tracks, files, msgs, takeoff, rejoin = record_logs(logs, scenario, out_dir)
    final = dyn.absolute_plan() if dyn else plan
    flown_missions = dyn.missions if dyn else missions
    segs = flown_segments(plan, dyn.events) if dyn else None
    checks, arrivals = check_tracks(scenario, final, flown_missions, tracks, tol, takeoff_end_s=takeoff,
                                    segments=segs, holding=frozenset(dyn.held) if dyn else frozenset(),
                                    hold_end_s=rejoin, held_s=held_s)
    if dyn:
        checks += threat_checks(scenario, tracks, dyn.events, dyn.held)
        msgs += dyn.messages
    if pictures and any(len(t) for t in tracks.values()):
        files += _pictures(scenario, plan, tracks, arrivals, out_dir, dyn.events if dyn else [])
    return tracks, arrivals, checks, files, msgs


def _pictures(scenario, plan, tracks, arrivals, out_dir, events) -> list[str]:
    """The replay's pictures (gcs.plots.plot_replay) and its page, plan.html with the flight."""
    # matplotlib (half a second to load) only once there is a flight to draw
    from ..plots import plot_replay

    files = plot_replay(scenario, plan, tracks, arrivals, out_dir, events or None)
    return files + [write_plan_page(scenario, plan, out_dir, tracks=tracks, replans=events)]


def flown_segments(plan, events) -> dict[int, list]:
    """{sysid: [(t_from_s, path_km)]}: the first plan's path from 0, then each swapped-in path
    from the end of its swap, starting where the vehicle was then (it flies from there)."""
    out = {vp.sysid: [(-math.inf, np.asarray(vp.path_km, float))] for vp in plan.vehicles}
    for e in events:
        for w in e.swaps:
            if w.ok and w.t_s is not None and w.sysid in e.new_paths:
                p = e.new_paths[w.sysid]
                out[w.sysid].append((w.t_s, np.vstack([np.asarray(w.pos_km, float)[None, :], p])))
    return out


@dataclass
class ReplayOutcome:
    """Upload reports ({sysid: UploadReport}) and, when every upload was verified, the replay."""

    uploads: dict
    result: ReplayResult | None
    landed: list = field(default_factory=list)  # notes of vehicles brought down first (gcs.flight.landing)
    heard: list = field(default_factory=list)  # the sysids the session heard (a vehicle with another one)
    joined: list = field(default_factory=list)  # one line per vehicle joined in flight (gcs.flight.attach)

    @property
    def uploaded(self) -> bool:
        return all(r.ok for r in self.uploads.values())

    @property
    def ok(self) -> bool:
        return self.uploaded and self.result is not None and self.result.ok


def _airborne(ses, plan, scenario, missions, speedup, on_joined):
    """(notes of copters brought down, {sysid: Joining} with its start, one line each) of the
    vehicles in the air before a replay (:func:`gcs.flight.landing.land_airborne`); the lines
    told to ``on_joined`` at once, before anything is uploaded or flown."""
    landed, joins = land_airborne(ses, list(missions), speedup=speedup, missions=missions)
    joins = {s: with_start(j, plan, scenario) for s, j in joins.items()}
    joined = [j.line() for j in joins.values()]
    if joined and on_joined is not None:
        on_joined(joined)
    return landed, joins, joined


def upload_and_replay(scenario, plan, missions: dict[int, Mission], out_dir, *, connection=None,
                      mock: bool = False, speedup: float = REPLAY_SPEEDUP, signing_key=None,
                      tol: Tolerances = Tolerances(), upload_settings=None, upload_progress=None,
                      flight_progress=None, time_limit_s: float | None = None,
                      sitl_hint: str | None = None, observer=None, warn_margin_m: float = 0.0, hooks=(),
                      stopping: Stopping | None = None, pictures: bool = True, on_joined=None,
                      mock_options=None, mock_setup=None, separation: MonitorSettings | None = None,
                      say=None, pause=None) -> ReplayOutcome:
    """Upload (verified) and replay ``missions``; ``mock`` starts mock vehicles in-process.

    With ``mock`` the mock fleet runs at ``speedup`` and ``connection`` is ignored.  When an
    upload fails nothing flies (``result`` None).  Over ``connection``, a vehicle in the air flying
    its plan's mission (downloaded and compared) is joined: not uploaded, armed or started again,
    followed from its current item (``joined`` says so); other copters still in the air are first
    brought home (RTL, landed, disarmed: ``landed`` says so), another airborne plane is a
    :class:`gcs.flight.control.ControlError` (:func:`gcs.flight.landing.land_airborne`).
    ``observer``, ``warn_margin_m``: see :func:`replay`.  ``hooks``: the session's
    (:attr:`gcs.link.session.Session.hooks`: a flight log); ``stopping``: what a stop mid-flight
    does (:func:`replay`); ``on_joined(lines)``: told the joined vehicles as soon as they are known.
    With ``mock``: ``mock_options``, more keywords of :func:`gcs.app.mock.start_mock_fleet`
    (``wind``, ``seed``); ``mock_setup(fleet)``, called with the started fleet before the upload
    (faults: a sweep's Monte-Carlo flight, :mod:`gcs.app.sweep`).
    ``separation`` and ``say``: the separation monitor's (:func:`replay`); ``pause``: a mock fleet
    of the caller's behind ``connection`` (``mock`` pauses its own), whose time stands still while
    the ground station re-plans or the monitor chooses.
    """
    settings = upload_settings or UploadSettings()
    fleet = None
    try:
        if mock:
            fleet = start_mock_fleet(scenario, list(missions), speedup=speedup, signing_key=signing_key,
                                     homes=mock_homes(plan, scenario), **(mock_options or {}))
            if mock_setup is not None:
                mock_setup(fleet)
            connection = fleet.urls[next(iter(missions))]
        conn = connection if isinstance(connection, str) or len(connection) > 1 else connection[0]
        with session_for(conn, list(missions), signing_key=signing_key, hooks=hooks) as ses:  # one for all
            landed, joins, joined = ([], {}, []) if mock else _airborne(ses, plan, scenario, missions, speedup,
                                                                       on_joined)
            to_upload = {s: m for s, m in missions.items() if s not in joins}  # (a joined one flies it)
            reports = upload_missions(ses, to_upload, settings=settings, progress=upload_progress) if to_upload else {}
            if not all(r.ok for r in reports.values()):
                return ReplayOutcome(reports, None, landed, sorted(ses.heard), joined)
            if mock and stopping is not None:
                stopping = dataclasses.replace(stopping, vehicles_outlive=False)
            res = replay(scenario, plan, missions, ses, out_dir, speedup=speedup, signing_key=signing_key,
                         tol=tol, time_limit_s=time_limit_s, sitl_hint=sitl_hint, progress=flight_progress,
                         pause=fleet or pause, observer=observer, warn_margin_m=warn_margin_m, stopping=stopping,
                         pictures=pictures, joins=joins, separation=separation, say=say)
        return ReplayOutcome(reports, res, landed, joined=joined)
    finally:
        if fleet is not None:
            fleet.stop()

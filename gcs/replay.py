"""Replay: fly the missions (mock SITL in-process or real vehicles), record the tracks, check them.

:func:`replay` uploads the missions (verified, :func:`gcs.link.uploader.upload_missions`), flies them
(:func:`gcs.flight.control.fly_missions`: home checked, telemetry asked for, armable awaited, the
vehicles started together by type, their telemetry followed), turns each vehicle's
GLOBAL_POSITION_INT stream into a track in the scenario's local frame, writes the tracks as CSV
and checks what was flown (:func:`gcs.flight.track_checks.check_tracks`: separation, arrival spread,
clearance, ceiling, path deviation).

Track times: each vehicle's time (``time_boot_ms``, simulated seconds on a sped-up mock or
SITL) minus its time when its start (MISSION_START / arming) was acknowledged, so t = 0 is the start of each
vehicle's mission, as in the plan.  Local coordinates: x, y from latitude/longitude
(:func:`gcs.mission.geodesy.latlon_e7_to_local`), z = (altitude AMSL - origin altitude) / 1000, the
project's convention.
"""
from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field

import numpy as np

from .flight.control import FlightLog, fly_missions
from .mission.items import Mission
from .link.connection import mavutil
from .mission.geodesy import latlon_e7_to_local
from .flight.track_checks import (Check, Tolerances, arrival_time, check_tracks,  # noqa: F401  (re-exported)
                           distance_to_path_km)

TRACK_COLUMNS = ("t_s", "x_km", "y_km", "z_km", "lat_deg", "lon_deg", "alt_amsl_m", "rel_alt_m")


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
                "replans": [e.to_dict() for e in self.events]}


def _num(x):
    return None if x is None or not math.isfinite(x) else float(x)


# ----------------------------------------------------------------------------------- tracks

def log_to_track(log: FlightLog, scenario) -> tuple[np.ndarray, np.ndarray]:
    """(track (N, 4) t_s, x_km, y_km, z_km, raw (N, 4) lat_deg, lon_deg, alt_amsl_m, rel_alt_m)."""
    if not log.samples:
        return np.zeros((0, 4)), np.zeros((0, 4))
    a = np.array(log.samples, dtype=float)
    t0 = a[0, 0] if log.start_s is None else log.start_s
    keep = a[:, 0] >= t0
    a = a[keep]
    x, y = latlon_e7_to_local(a[:, 1].astype(np.int64), a[:, 2].astype(np.int64), scenario.origin)
    z = (a[:, 3] - scenario.origin.alt_m) / 1000.0
    track = np.column_stack([a[:, 0] - t0, x, y, z])
    raw = np.column_stack([a[:, 1] / 1e7, a[:, 2] / 1e7, a[:, 3], a[:, 4]])
    return track, raw


def write_track_csv(path, track: np.ndarray, raw: np.ndarray) -> str:
    """One row per telemetry sample: TRACK_COLUMNS."""
    path = os.fspath(path)
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(TRACK_COLUMNS)
        for (t, x, y, z), (lat, lon, alt, rel) in zip(track, raw):
            w.writerow([f"{t:.3f}", f"{x:.6f}", f"{y:.6f}", f"{z:.6f}", f"{lat:.7f}", f"{lon:.7f}",
                        f"{alt:.3f}", f"{rel:.3f}"])
    os.replace(tmp, path)
    return path


def read_track_csv(path) -> np.ndarray:
    """The (N, 4) t_s, x_km, y_km, z_km of a track CSV written by :func:`write_track_csv`."""
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return a[:, :4]


# ----------------------------------------------------------------------------------- replay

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
    from .flight.schedule import ScheduleKeeper

    out = {}
    for s, m in missions.items():
        speed = [it.param2 for it in m.items if it.command == mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED]
        v, vp = scenario.vehicle(s), plan.vehicle(s)
        if speed and math.isfinite(vp.arrival_s):
            out[s] = ScheduleKeeper(vp.arrival_s, float(speed[0]), v.min_speed_m_s, v.max_speed_m_s)
    return out


def default_swap(signing_key=None, settings=None):
    """The swap call of a replay: :func:`gcs.link.swap.swap_missions` over the vehicles' flight
    links (upload verified, MISSION_SET_CURRENT confirmed; on failure the old mission restored,
    else a hold at ``hold_at``); ``settings`` the uploader's (None: its defaults)."""
    from .link.settings import UploadSettings
    from .link.swap import swap_missions

    st = settings or UploadSettings()

    def swap(links, swaps, old, hold_at):
        return swap_missions(dict(links), swaps, st, old=old, hold_at=hold_at, signing_key=signing_key,
                             max_seconds=60.0)

    return swap


def replay(scenario, plan, missions: dict[int, Mission], connection, out_dir, *, speedup: float = 1.0,
           signing_key=None, tol: Tolerances = Tolerances(), rate_hz: float = 4.0,
           time_limit_s: float | None = None, sitl_hint: str | None = None, progress=None,
           pictures: bool = True, keep_schedule: bool = True, swap=None) -> ReplayResult:
    """Fly already-uploaded ``missions`` over ``connection`` and check the flown tracks.

    Writes ``track_uav<sysid>.csv``, ``replay_tracks.png`` and ``replay_separation.png`` into
    ``out_dir``.  Each vehicle must be at its mission's home (:func:`gcs.sitl.plan_homes`; else
    :class:`gcs.flight.control.HomeMismatch` naming ``sitl_hint``).  ``time_limit_s``: vehicle seconds
    from start to goal (None: :func:`flight_time_limit_s`, extended in flight for a slow but
    progressing vehicle; given: a hard limit); the wall-clock bound is it divided by the
    measured speed-up (``speedup``: the expected one until measured).  ``keep_schedule``: the
    ground station corrects each vehicle's speed in flight to keep the plan's common arrival
    (:mod:`gcs.flight.schedule`).  A scenario with ``[[threat]]`` tables is re-planned and the
    missions swapped in flight at each threat's known_s (:mod:`gcs.flight.dynamic`; ``swap``
    the swap call, default :func:`default_swap`), checked by :mod:`gcs.flight.threat_checks`,
    drawn with the threats and swaps, and animated (``replay.gif``).  Raises
    :class:`gcs.flight.control.ControlError` when a vehicle cannot be flown.
    """
    import time

    from .flight.control import FlightSettings
    from .flight.dynamic import ThreatResponder
    from .sitl import plan_homes

    t_wall = time.monotonic()
    homes = plan_homes(plan, scenario)
    limit = time_limit_s if time_limit_s is not None else flight_time_limit_s(plan, scenario, missions)
    st = FlightSettings(rate_hz=rate_hz, time_limit_s=limit, speedup=speedup,
                        adaptive_limit=time_limit_s is None)
    dyn = (ThreatResponder(scenario, plan, missions, swap=swap or default_swap(signing_key))
           if scenario.threats else None)
    try:
        logs = fly_missions(connection, missions, homes={s: homes[s] for s in missions}, settings=st,
                            signing_key=signing_key, sitl_hint=sitl_hint, progress=progress,
                            schedules=schedules(plan, scenario, missions) if keep_schedule else None,
                            dynamic=dyn)
    finally:
        if dyn:
            dyn.close()
    tracks, files, msgs, takeoff, rejoin = _record(logs, scenario, out_dir)
    final = dyn.absolute_plan() if dyn else plan
    flown_missions = dyn.missions if dyn else missions
    segs = flown_segments(plan, dyn.events) if dyn else None
    checks, arrivals = check_tracks(scenario, final, flown_missions, tracks, tol, takeoff_end_s=takeoff,
                                    segments=segs, holding=frozenset(dyn.held) if dyn else frozenset(),
                                    hold_end_s=rejoin)
    if dyn:
        from .flight.threat_checks import threat_checks

        checks += threat_checks(scenario, tracks, dyn.events, dyn.held)
        msgs += dyn.messages
    if pictures and any(len(t) for t in tracks.values()):
        files += _pictures(scenario, plan, tracks, arrivals, out_dir, dyn)
    speed = [lg.speedup for lg in logs.values() if lg.speedup]
    return ReplayResult(tracks, arrivals, checks, files, time.monotonic() - t_wall, msgs,
                        speedup=min(speed) if speed else None, time_limit_s=limit,
                        speed_commands={s: list(lg.speed_commands) for s, lg in logs.items()},
                        events=dyn.events if dyn else [], final_plan=final if dyn else None)


def _record(logs, scenario, out_dir):
    """(tracks, CSV files written, messages, {sysid: take-off end s}, {sysid: start-delay hold end
    s}) of the flight logs, times from each vehicle's start."""
    os.makedirs(out_dir, exist_ok=True)
    tracks, files, msgs, takeoff, rejoin = {}, [], [], {}, {}
    for s, log in logs.items():
        tr, raw = log_to_track(log, scenario)
        tracks[s] = tr
        if log.takeoff_end_s is not None and log.start_s is not None:
            takeoff[s] = log.takeoff_end_s - log.start_s
        if log.hold_end_s is not None and log.start_s is not None:
            rejoin[s] = log.hold_end_s - log.start_s
        files.append(write_track_csv(os.path.join(out_dir, f"track_uav{s}.csv"), tr, raw))
        if log.message:
            msgs.append(log.message)
    return tracks, files, msgs, takeoff, rejoin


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


def _pictures(scenario, plan, tracks, arrivals, out_dir, dyn) -> list[str]:
    """replay_tracks.png, replay_separation.png (two or more vehicles) and, with threats,
    replay.gif (:mod:`gcs.animate`)."""
    from .replay_plots import plot_separation, plot_tracks

    files = []
    nonempty = {s: t for s, t in tracks.items() if len(t)}
    files.append(plot_tracks(scenario, plan, nonempty, os.path.join(out_dir, "replay_tracks.png"),
                             events=dyn.events if dyn else None))
    if len(plan.vehicles) >= 2:
        done = [a for a in arrivals.values() if a is not None]
        files.append(plot_separation(scenario, plan, os.path.join(out_dir, "replay_separation.png"),
                                     tracks=nonempty, checked_until_s=max(done) if done else None,
                                     title=f"{scenario.name}: replayed separation over time, flown "
                                           f"(dashed) against the plan"))
    if dyn:
        from .animate import animate_replay

        files.append(animate_replay(scenario, plan, nonempty, dyn.events, os.path.join(out_dir, "replay.gif")))
    return files


@dataclass
class ReplayOutcome:
    """Upload reports ({sysid: UploadReport}) and, when every upload was verified, the replay."""

    uploads: dict
    result: ReplayResult | None
    landed: list = field(default_factory=list)  # notes of vehicles brought down first (gcs.flight.landing)

    @property
    def uploaded(self) -> bool:
        return all(r.ok for r in self.uploads.values())

    @property
    def ok(self) -> bool:
        return self.uploaded and self.result is not None and self.result.ok


def mock_homes(plan, scenario) -> dict[int, tuple[float, float, float]]:
    """{sysid: (lat deg, lon deg, alt m AMSL)}: each planned vehicle's mission home, where a mock
    vehicle boots (as a SITL must, :func:`gcs.sitl.plan_homes`)."""
    from .sitl import plan_homes

    return {s: h[:3] for s, h in plan_homes(plan, scenario).items()}


def start_mock_fleet(scenario, sysids, *, speedup: float, **kw):
    """A started :class:`sitl_mock.MockFleet` (router topology, ephemeral port on 127.0.0.1) of
    the scenario's firmware personality, flying with the scenario's smallest bank limit and the
    vehicles' climb limit (``max_climb_m_s``, also used as the sink limit), telemetry capped at
    200 Hz wall (so a sped-up flight is well sampled).  Pass ``homes=mock_homes(plan, scenario)``
    so the vehicles boot at their missions' homes."""
    from sitl_mock import FlightParams, MockFleet

    vs = [scenario.vehicle(s) for s in sysids]
    flight = FlightParams(max_bank_deg=min(v.max_bank_deg for v in vs),
                          climb_rate_mps=min(v.max_climb_m_s for v in vs),
                          sink_rate_mps=min(v.max_climb_m_s for v in vs),
                          cruise_speed_mps=min(v.cruise_speed_m_s for v in vs))
    kw.setdefault("max_wall_rate_hz", 200.0)
    return MockFleet(sysids=tuple(sysids), personality=scenario.mission.firmware, speedup=speedup,
                     flight=flight, **kw).start()


def upload_and_replay(scenario, plan, missions: dict[int, Mission], out_dir, *, connection=None,
                      sitl: bool = False, speedup: float = 100.0, signing_key=None,
                      tol: Tolerances = Tolerances(), upload_settings=None, upload_progress=None,
                      flight_progress=None, time_limit_s: float | None = None,
                      sitl_hint: str | None = None) -> ReplayOutcome:
    """Upload (verified) and replay ``missions``; ``sitl`` starts mock vehicles in-process.

    With ``sitl`` the mock fleet runs at ``speedup`` and ``connection`` is ignored.  When an
    upload fails nothing flies (``result`` None).  Over ``connection``, copters still in the air
    from an earlier flight are first brought home (RTL, landed, disarmed: ``landed`` says so), an
    airborne plane is a :class:`gcs.flight.control.ControlError` (:func:`gcs.flight.landing.land_airborne`).
    """
    from .flight.landing import land_airborne
    from .link.uploader import UploadSettings, upload_missions

    settings = upload_settings or UploadSettings()
    fleet = None
    try:
        if sitl:
            fleet = start_mock_fleet(scenario, list(missions), speedup=speedup, signing_key=signing_key,
                                     homes=mock_homes(plan, scenario))
            connection = fleet.urls[next(iter(missions))]
        conn = connection if isinstance(connection, str) or len(connection) > 1 else connection[0]
        landed = [] if sitl else land_airborne(conn, list(missions), speedup=speedup, signing_key=signing_key)
        reports = upload_missions(conn, missions, settings=settings, signing_key=signing_key,
                                  progress=upload_progress)
        if not all(r.ok for r in reports.values()):
            return ReplayOutcome(reports, None, landed)
        res = replay(scenario, plan, missions, conn, out_dir, speedup=speedup, signing_key=signing_key,
                     tol=tol, time_limit_s=time_limit_s, sitl_hint=sitl_hint, progress=flight_progress)
        return ReplayOutcome(reports, res, landed)
    finally:
        if fleet is not None:
            fleet.stop()

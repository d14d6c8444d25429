"""A flown track: a vehicle's GLOBAL_POSITION_INT log turned into the scenario's local frame and
written as ``track_uav<sysid>.csv``.

Track times: each vehicle's time (``time_boot_ms``, simulated seconds on a sped-up mock or
SITL) minus its time when its start (MISSION_START / arming) was acknowledged, so t = 0 is the
start of each vehicle's mission, as in the plan.  Local coordinates: x, y from latitude/longitude
(:func:`gcs.mission.geodesy.latlon_e7_to_local`), z = (altitude AMSL - origin altitude) / 1000, the
project's convention.
"""
from __future__ import annotations

import csv
import os

import numpy as np

from ..flight.control import FlightLog
from ..mission.geodesy import latlon_e7_to_local

TRACK_COLUMNS = ("t_s", "x_km", "y_km", "z_km", "lat_deg", "lon_deg", "alt_amsl_m", "rel_alt_m")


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


def record_logs(logs, scenario, out_dir):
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

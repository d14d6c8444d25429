"""A recorded flight for the view's time slider: each vehicle's track, read from what a flight left.

:class:`RecordedFlight` holds one :class:`RecordedTrack` per vehicle: times (s since its start),
positions (km in the scenario's local frame) and, where the recording has them, heading (deg),
mode and mission item per sample, and the flight's events (:class:`gcs.flight.observer.FlightEvent`).
:func:`read_recorded` reads a folder or a file by what it is: a replay's folder of
``track_uav<sysid>.csv`` (:func:`read_track_folder`), or a file whose suffix has a reader in
:data:`READERS` (a ``.tlog`` reader registers itself there with :func:`register_reader`; it gets
the path and the scenario, which gives the local frame, and returns a RecordedFlight).
"""
from __future__ import annotations

import csv
import os
import re
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

TRACK_FILE = re.compile(r"^track_uav(\d+)\.csv$")
NEEDED = ("t_s", "x_km", "y_km", "z_km")


class RecordingError(ValueError):
    """A recorded flight that cannot be read; the message names the file."""


@dataclass
class RecordedTrack:
    """One vehicle's recorded samples: ``t_s``, ``x_km``, ``y_km``, ``z_km`` arrays, and
    ``heading_deg``, ``mode``, ``item`` per sample where recorded (None: not in the recording)."""

    sysid: int
    t_s: np.ndarray
    x_km: np.ndarray
    y_km: np.ndarray
    z_km: np.ndarray
    heading_deg: np.ndarray | None = None
    mode: list[str] | None = None
    item: np.ndarray | None = None

    def headings(self) -> np.ndarray:
        """Heading (deg clockwise from north) per sample: the recorded one, else the course
        between samples (the first sample's is its successor's)."""
        if self.heading_deg is not None:
            return np.asarray(self.heading_deg, float)
        dx, dy = np.diff(self.x_km), np.diff(self.y_km)
        h = np.degrees(np.arctan2(dx, dy)) % 360.0
        return np.concatenate([h[:1], h]) if len(h) else np.zeros(len(self.t_s))


@dataclass
class RecordedFlight:
    """Every vehicle's recorded track ({sysid: RecordedTrack}), the events, where it came from."""

    tracks: dict[int, RecordedTrack]
    source: str
    events: list = field(default_factory=list)

    @property
    def end_s(self) -> float:
        return max((float(tr.t_s[-1]) for tr in self.tracks.values() if len(tr.t_s)), default=0.0)


READERS: dict[str, Callable[[str, object], RecordedFlight]] = {}


def register_reader(suffix: str, reader: Callable[[str, object], RecordedFlight]) -> None:
    """Let :func:`read_recorded` read files ending in ``suffix`` (e.g. ``".tlog"``) with
    ``reader(path, scenario) -> RecordedFlight``."""
    READERS[suffix.lower()] = reader


def read_track_csv(path, sysid: int) -> RecordedTrack:
    """One ``track_uav<sysid>.csv`` (gcs.app.tracks.TRACK_COLUMNS; the columns are found by name,
    so a later column does not break it)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or any(k not in rows[0] for k in NEEDED):
        raise RecordingError(f"{path}: not a track file (needs the columns {', '.join(NEEDED)})")
    head = rows[0]
    try:
        a = np.array([[float(r[head.index(k)]) for k in NEEDED] for r in rows[1:] if r], float).reshape(-1, 4)
    except (ValueError, IndexError) as e:
        raise RecordingError(f"{path}: a row is not numbers ({e})") from None
    a = a[np.argsort(a[:, 0], kind="stable")]
    return RecordedTrack(sysid, a[:, 0], a[:, 1], a[:, 2], a[:, 3])


def read_track_folder(folder, scenario=None) -> RecordedFlight:
    """Every ``track_uav<sysid>.csv`` of a replay's folder."""
    tracks = {}
    for name in sorted(os.listdir(folder)):
        m = TRACK_FILE.match(name)
        if m:
            s = int(m.group(1))
            tracks[s] = read_track_csv(os.path.join(folder, name), s)
    if not tracks:
        raise RecordingError(f"{folder}: no track_uav<sysid>.csv in it (a replay writes them)")
    return RecordedFlight(tracks, os.fspath(folder))


def has_recording(path) -> bool:
    """Whether ``path`` is a folder with track files or a file a reader knows."""
    if os.path.isdir(path):
        return any(TRACK_FILE.match(n) for n in os.listdir(path))
    return os.path.splitext(os.fspath(path))[1].lower() in READERS


def read_recorded(path, scenario=None) -> RecordedFlight:
    """A recorded flight from a replay's folder or a file with a registered reader."""
    path = os.fspath(path)
    if os.path.isdir(path):
        return read_track_folder(path, scenario)
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in READERS:
        known = ", ".join(sorted(READERS)) or "none yet"
        raise RecordingError(f"{path}: no reader for {suffix or 'files without a suffix'} "
                             f"(a folder of track_uav<sysid>.csv, or a file of: {known})")
    if not os.path.isfile(path):
        raise RecordingError(f"{path}: no such file")
    return READERS[suffix](path, scenario)

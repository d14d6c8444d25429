"""The flown track of a mock vehicle: one sample per simulated flight step while it moves.

A vehicle records raw local samples (:meth:`Recorder.record`, cheap, in its thread); the fleet
turns them into geodetic :class:`TrackSample` s on request, per home (home may move on the
ground), vectorised with pymap3d.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymap3d


@dataclass(frozen=True)
class TrackSample:
    """One flown state.  time_s: simulated seconds since boot (= time_boot_ms / 1000);
    lat/lon in degrees, altitudes in metres (AMSL and above home), speed m/s (horizontal, over
    the ground), heading degrees clockwise from north (where the nose points), climb m/s (up),
    seq the current item, armed, mode."""

    time_s: float
    lat: float
    lon: float
    alt_amsl_m: float
    rel_alt_m: float
    speed_m_s: float
    heading_deg: float
    climb_m_s: float
    seq: int
    armed: bool
    mode: str


class Recorder:
    """Raw samples (time_s, e, n, u, speed_m_s, heading_deg, climb_m_s, seq, armed, mode,
    home) of one vehicle since its boot."""

    def __init__(self):
        self.samples: list[tuple] = []

    def clear(self) -> None:
        self.samples = []

    def record(self, time_s: float, body, seq: int, armed: bool, mode: str, home) -> None:
        """One sample of ``body`` (e, n, u, ground speed, heading_rad, vz_m_s) at ``time_s``."""
        self.samples.append((time_s, body.e, body.n, body.u, body.ground_speed_m_s,
                             math.degrees(body.heading_rad) % 360.0, body.vz_m_s, seq, armed,
                             mode, home))


def to_samples(raw: list[tuple]) -> list[TrackSample]:
    """Raw samples (:class:`Recorder`) as geodetic :class:`TrackSample` s."""
    out: list[TrackSample] = []
    i = 0
    while i < len(raw):
        j = i
        while j < len(raw) and raw[j][10] == raw[i][10]:
            j += 1
        chunk = raw[i:j]
        home = chunk[0][10]
        lat, lon, h = pymap3d.enu2geodetic(np.array([r[1] for r in chunk]),
                                           np.array([r[2] for r in chunk]),
                                           np.array([r[3] for r in chunk]), *home)
        for k, r in enumerate(chunk):
            out.append(TrackSample(r[0], float(lat[k]), float(lon[k]), float(h[k]),
                                   float(h[k]) - home[2], r[4], r[5], r[6], r[7], r[8], r[9]))
        i = j
    return out

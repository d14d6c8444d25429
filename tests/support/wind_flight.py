"""A box of legs flown in wind, recorded and measured, for the wind contract tests and
bench/wind_bench.py (mock and real SITL alike, through :class:`ContractClient`).

The mission: take off at home (a plane along its boot heading), fly to a start point ``lead_m``
along the first leg's bearing, then one leg of ``side_m`` per bearing (into, across, with the
wind), then loiter / hover at the end.  The recording keeps GLOBAL_POSITION_INT (position,
ground velocity, heading), VFR_HUD, WIND and MISSION_CURRENT in arrival order; :func:`legs`
measures each leg on its middle part (``MID`` of its length, past the turn onto it): ground
speed, track and crab angle, cross-track error, VFR_HUD airspeed and ground speed, and the leg's
time from MISSION_CURRENT to MISSION_CURRENT.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pymap3d

from tests.support.contract_client import CMAC, M, ContractClient, item

R = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
#: The part of a leg (fractions of its length) measured: past the turn onto it.
MID = (0.35, 0.9)
#: Legs into, across (wind from the left) and with a wind from 250 degrees.
BEARINGS = (250.0, 340.0, 70.0)


def at(n_m: float, e_m: float) -> tuple[float, float]:
    """Latitude, longitude (deg) ``n_m`` north and ``e_m`` east of CMAC."""
    lat, lon, _ = pymap3d.enu2geodetic(e_m, n_m, 0.0, *CMAC)
    return float(lat), float(lon)


@dataclass(frozen=True)
class Box:
    """The legs' corners (north, east m of CMAC), the items and the seq of each leg's end."""

    corners: list
    items: list
    first_leg_seq: int

    def leg(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Leg k's start and end as (east, north) arrays."""
        a, b = self.corners[k], self.corners[k + 1]
        return np.array([a[1], a[0]]), np.array([b[1], b[0]])


def box(kind: str, alt_m: float, side_m: float, lead_m: float, bearings=BEARINGS) -> Box:
    """The mission of a box flight (see the module docstring)."""
    n, e = lead_m * math.cos(math.radians(bearings[0])), lead_m * math.sin(math.radians(bearings[0]))
    corners = [(n, e)]
    for b in bearings:
        n, e = n + side_m * math.cos(math.radians(b)), e + side_m * math.sin(math.radians(b))
        corners.append((n, e))
    items = [item(0, M.MAV_CMD_NAV_WAYPOINT, M.MAV_FRAME_GLOBAL_INT, lat=CMAC[0], lon=CMAC[1],
                  alt=CMAC[2]),
             item(1, M.MAV_CMD_NAV_TAKEOFF, R, p=(15.0 if kind == "plane" else 0.0, 0, 0, 0),
                  lat=CMAC[0], lon=CMAC[1], alt=alt_m)]
    for cn, ce in corners:
        lat, lon = at(cn, ce)
        items.append(item(len(items), M.MAV_CMD_NAV_WAYPOINT, R, lat=lat, lon=lon, alt=alt_m))
    lat, lon = at(*corners[-1])
    items.append(item(len(items), M.MAV_CMD_NAV_LOITER_UNLIM, R, lat=lat, lon=lon, alt=alt_m))
    return Box(corners, items, first_leg_seq=3)


@dataclass
class Recording:
    """What a box flight reported: ``pos`` rows (t_s, e, n, up, ve, vn, heading_deg, seq),
    ``hud`` rows (t_s, seq, airspeed, groundspeed, heading), ``wind`` rows (t_s, direction_deg,
    speed, speed_z), ``reached`` seqs and ``seq_start`` {seq: simulated s it became current}."""

    pos: np.ndarray
    hud: np.ndarray
    wind: np.ndarray
    reached: list
    seq_start: dict


def fly(c: ContractClient, b: Box, kind: str, rates_hz=None, budget_s: float = 600.0) -> Recording:
    """Upload ``b``, arm, start, record until the last leg is done (its end item reached and
    10 simulated seconds more), or ``budget_s`` simulated seconds after the start."""
    c.wait_ready()
    ack, _ = c.upload(b.items)
    assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED, ack
    rates = rates_hz or {M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5, M.MAVLINK_MSG_ID_VFR_HUD: 5,
                         M.MAVLINK_MSG_ID_MISSION_CURRENT: 2, M.MAVLINK_MSG_ID_WIND: 1}
    for mid, hz in rates.items():
        assert c.stream(mid, hz).result == M.MAV_RESULT_ACCEPTED
    if kind == "copter":
        assert c.set_mode(4).result == M.MAV_RESULT_ACCEPTED  # GUIDED, arm, then AUTO + start
        assert c.arm_when_ready().result == M.MAV_RESULT_ACCEPTED
        assert c.set_mode(3).result == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_MISSION_START, 0, 0).result == M.MAV_RESULT_ACCEPTED
    else:
        assert c.set_mode(10).result == M.MAV_RESULT_ACCEPTED  # AUTO: takes off once armed
        assert c.arm_when_ready().result == M.MAV_RESULT_ACCEPTED
    return _record(c, b, budget_s)


def _record(c: ContractClient, b: Box, budget_s: float) -> Recording:
    last = len(b.items) - 1  # the loiter after the last leg
    pos, hud, wind, reached, seq_start = [], [], [], [], {}
    t_s, seq, t_end = None, None, None
    wall_end = time.monotonic() + budget_s / 5.0 + 60.0
    while time.monotonic() < wall_end:
        msg = c.recv(["GLOBAL_POSITION_INT", "VFR_HUD", "WIND", "MISSION_CURRENT",
                      "MISSION_ITEM_REACHED"], 5.0)
        if msg is None:
            continue
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT":
            t_s = msg.time_boot_ms / 1000.0
            e, n, _ = pymap3d.geodetic2enu(msg.lat * 1e-7, msg.lon * 1e-7, 0.0, *CMAC)
            pos.append((t_s, e, n, msg.relative_alt / 1000.0, msg.vy / 100.0, msg.vx / 100.0,
                        msg.hdg / 100.0, -1 if seq is None else seq))
            if t_end is None and seq == last:
                t_end = t_s + 2.0
            if (t_end is not None and t_s >= t_end) or (seq_start and t_s - min(seq_start.values()) > budget_s):
                break
        elif t_s is None:
            continue
        elif kind == "MISSION_CURRENT":
            if msg.seq != seq:
                seq_start.setdefault(msg.seq, t_s)
            seq = msg.seq
        elif kind == "MISSION_ITEM_REACHED":
            reached.append(msg.seq)
        elif kind == "VFR_HUD":
            hud.append((t_s, -1 if seq is None else seq, msg.airspeed, msg.groundspeed, msg.heading))
        else:
            wind.append((t_s, msg.direction, msg.speed, msg.speed_z))
    return Recording(np.array(pos, float), np.array(hud, float).reshape(-1, 5),
                     np.array(wind, float).reshape(-1, 4), reached, seq_start)


def wrap_deg(a):
    """Angles (deg) wrapped to [-180, 180)."""
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


@dataclass(frozen=True)
class Leg:
    """One leg measured on its middle part: bearing (deg), length (m), time (s, MISSION_CURRENT
    to MISSION_CURRENT), ground speed mean / s.d. (m/s), track (deg, median), crab (heading -
    track, deg, median), largest cross-track error (m), VFR_HUD airspeed median / s.d. and
    groundspeed median (m/s), mean height (m)."""

    bearing_deg: float
    length_m: float
    time_s: float
    gs_m_s: float
    gs_sd_m_s: float
    track_deg: float
    crab_deg: float
    cross_track_m: float
    airspeed_m_s: float
    airspeed_sd_m_s: float
    hud_gs_m_s: float
    alt_m: float


def legs(rec: Recording, b: Box) -> list[Leg]:
    """Each leg of ``b`` measured in ``rec``."""
    out = []
    for k in range(len(b.corners) - 1):
        seq = b.first_leg_seq + k
        a, e = b.leg(k)
        length = float(np.linalg.norm(e - a))
        d = (e - a) / length
        rows = rec.pos[rec.pos[:, 7] == seq]
        rel = rows[:, 1:3] - a
        along = rel @ d
        mid = rows[(along > MID[0] * length) & (along < MID[1] * length)]
        assert len(mid) >= 3, f"leg {k}: {len(mid)} samples in its middle"
        relm = mid[:, 1:3] - a
        cross = relm[:, 0] * d[1] - relm[:, 1] * d[0]
        gs = np.hypot(mid[:, 4], mid[:, 5])
        trk = np.degrees(np.arctan2(mid[:, 4], mid[:, 5])) % 360.0
        h = rec.hud[(rec.hud[:, 1] == seq) & (rec.hud[:, 0] >= mid[0, 0]) & (rec.hud[:, 0] <= mid[-1, 0])]
        t0, t1 = rec.seq_start.get(seq), rec.seq_start.get(seq + 1)
        out.append(Leg(math.degrees(math.atan2(d[0], d[1])) % 360.0, length,
                       (t1 - t0) if t0 is not None and t1 is not None else math.nan,
                       float(gs.mean()), float(gs.std()), float(np.median(trk)),
                       float(np.median(wrap_deg(mid[:, 6] - trk))), float(np.abs(cross).max()),
                       float(np.median(h[:, 2])) if len(h) else math.nan,
                       float(h[:, 2].std()) if len(h) else math.nan,
                       float(np.median(h[:, 3])) if len(h) else math.nan, float(mid[:, 3].mean())))
    return out


def table(rows: list[Leg]) -> str:
    """The legs as a plain-text table."""
    head = ("bearing  length  time_s  gs    gs_sd  track  crab   xtrack  air   air_sd  hud_gs  alt")
    lines = [head]
    for r in rows:
        lines.append(f"{r.bearing_deg:7.1f} {r.length_m:7.0f} {r.time_s:7.1f} {r.gs_m_s:5.2f} "
                     f"{r.gs_sd_m_s:6.2f} {r.track_deg:6.1f} {r.crab_deg:6.1f} {r.cross_track_m:7.1f} "
                     f"{r.airspeed_m_s:5.2f} {r.airspeed_sd_m_s:7.2f} {r.hud_gs_m_s:7.2f} {r.alt_m:5.1f}")
    return "\n".join(lines)

"""Vehicle control over MAVLink for replay: discover, set home, arm, start, follow telemetry.

The ground side of a flight (the uploader does the mission protocol; this module does the rest):

* :func:`discover`: the system ids heard by HEARTBEAT on a connection within a bounded time.
* :func:`fly_missions`: for every vehicle, in parallel over one connection or one each,
  MAV_CMD_DO_SET_HOME to the mission's home, telemetry requested (SET_MESSAGE_INTERVAL and
  REQUEST_DATA_STREAM), MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_MISSION_START; each command is
  repeated (confirmation field incremented) until its COMMAND_ACK, a bounded number of times.
  Then GLOBAL_POSITION_INT, MISSION_CURRENT and MISSION_ITEM_REACHED are recorded until every
  vehicle has reached its goal item (plus a short tail) or the wall-clock bound expires.

Times in a :class:`FlightLog` are the vehicle's own ``time_boot_ms`` / 1000 (simulated seconds on
a sped-up SITL or mock), so a track is independent of the speed-up factor.  Nothing here blocks
without a deadline.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

from pymavlink import mavutil

from .items import Mission
from .link import (GCS_COMPID, GCS_SYSID, MavutilLink, gcs_heartbeat, mavlink2, open_connection,
                   wait_readable)

MAV = mavutil.mavlink
CMD_RETRY_S = 0.5  # wall seconds between repeats of an unanswered command
CMD_ATTEMPTS = 6


class ControlError(RuntimeError):
    """A vehicle that cannot be flown (no heartbeat, a command denied or unanswered)."""

    def __init__(self, message: str, sysid: int | None = None, unreachable: bool = False):
        super().__init__(message)
        self.sysid = sysid
        self.unreachable = unreachable


@dataclass
class FlightLog:
    """What one vehicle reported while flying.

    ``samples``: GLOBAL_POSITION_INT as (time_s, lat_e7, lon_e7, alt_amsl_m, rel_alt_m), in the
    order received.  ``reached``: {seq: time_s of the last position before the
    MISSION_ITEM_REACHED}.  ``start_s``: the vehicle's time of the last position received before
    MISSION_START was acknowledged (None: no position yet).
    """

    sysid: int
    goal_seq: int
    samples: list[tuple[float, int, int, float, float]] = field(default_factory=list)
    reached: dict[int, float] = field(default_factory=dict)
    current_seq: int = -1
    start_s: float | None = None
    started_wall: float | None = None
    finished_wall: float | None = None
    message: str = ""

    @property
    def last_time_s(self) -> float | None:
        return self.samples[-1][0] if self.samples else None

    @property
    def arrived(self) -> bool:
        return self.goal_seq in self.reached or self.current_seq > self.goal_seq


def goal_seq(mission: Mission) -> int:
    """The seq of the mission's last NAV_WAYPOINT (the goal), -1 when there is none."""
    seqs = [it.seq for it in mission.items if it.command == MAV.MAV_CMD_NAV_WAYPOINT]
    return max(seqs) if len(seqs) > 1 or (seqs and seqs[0] != 0) else -1


def _links(connection, sysids: Sequence[int], signing_key):
    """{sysid: MavutilLink} and the list of links opened (to close)."""
    opened: list[MavutilLink] = []

    def mk(url):
        link = MavutilLink(open_connection(url, gcs_sysid=GCS_SYSID, gcs_compid=GCS_COMPID,
                                           signing_key=signing_key))
        opened.append(link)
        return link

    if isinstance(connection, (list, tuple)):
        if len(connection) == 1:
            link = mk(connection[0])
            return {s: link for s in sysids}, opened
        if len(connection) != len(sysids):
            raise ValueError(f"{len(connection)} connections for {len(sysids)} vehicles "
                             "(give one --connect, or one per vehicle in sysid order)")
        return {s: mk(c) for s, c in zip(sysids, connection)}, opened
    link = mk(connection)
    return {s: link for s in sysids}, opened


def discover(connection, *, timeout_s: float = 3.0, signing_key=None) -> list[int]:
    """System ids of the vehicles (not ground stations) heard by HEARTBEAT within ``timeout_s``.

    Listens for the whole ``timeout_s`` when nothing was heard, else returns 0.5 s after the
    last new vehicle (so a fleet is complete).  ``connection``: a URL or a list of URLs.
    """
    urls = list(connection) if isinstance(connection, (list, tuple)) else [connection]
    links = [MavutilLink(open_connection(u, signing_key=signing_key)) for u in urls]
    found: set[int] = set()
    try:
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
    finally:
        for lk in links:
            lk.close()


class _Cmd:
    """One COMMAND_LONG waiting for its ACK."""

    def __init__(self, sysid, command, params, what):
        self.sysid, self.command, self.params, self.what = sysid, command, list(params), what
        self.attempts = 0
        self.next_s = 0.0
        self.result: int | None = None

    def message(self):
        p = self.params + [0.0] * (7 - len(self.params))
        return mavlink2.MAVLink_command_long_message(self.sysid, 1, self.command,
                                                     min(self.attempts, 255), *p)


class _Vehicle:
    def __init__(self, sysid, mission: Mission, home, rate_hz, tail_s):
        self.sysid = sysid
        self.tail_s = tail_s
        self.log = FlightLog(sysid, goal_seq(mission))
        self.steps: list[_Cmd] = []
        if home is not None:
            lat_e7, lon_e7, alt_m = home
            self.steps.append(_Cmd(sysid, MAV.MAV_CMD_DO_SET_HOME,
                                   [0, 0, 0, 0, lat_e7 / 1e7, lon_e7 / 1e7, alt_m], "set home"))
        us = 1e6 / rate_hz
        self.steps += [
            _Cmd(sysid, MAV.MAV_CMD_SET_MESSAGE_INTERVAL,
                 [MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, us], "telemetry interval"),
            _Cmd(sysid, MAV.MAV_CMD_SET_MESSAGE_INTERVAL,
                 [MAV.MAVLINK_MSG_ID_MISSION_CURRENT, 1e6], "telemetry interval"),
            _Cmd(sysid, MAV.MAV_CMD_COMPONENT_ARM_DISARM, [1], "arm"),
            _Cmd(sysid, MAV.MAV_CMD_MISSION_START, [0, 0], "mission start"),
        ]
        self.step = 0
        self.heard = False
        self.done = False
        self.failed: str | None = None
        self.tail_until_s: float | None = None


def fly_missions(connection, missions: Mapping[int, Mission], *, homes: Mapping | None = None,
                 rate_hz: float = 4.0, timeout_s: float = 120.0, tail_s: float = 10.0,
                 discover_timeout_s: float = 5.0, signing_key=None,
                 progress: Callable[[int, FlightLog], None] | None = None) -> dict[int, FlightLog]:
    """Fly the (already uploaded) missions and record the telemetry; one :class:`FlightLog` each.

    ``connection``: a URL or a list of URLs (one, or one per vehicle in the order of
    ``missions``).  ``homes``: {sysid: (lat_e7, lon_e7, alt_amsl_m)} sent with DO_SET_HOME before
    arming (None: keep the vehicle's home).  ``rate_hz``: GLOBAL_POSITION_INT rate requested (in
    the vehicle's time).  Recording stops for a vehicle ``tail_s`` vehicle-seconds after it
    reached its goal item; everything stops after ``timeout_s`` wall seconds.  Raises
    :class:`ControlError` when a vehicle is not heard within ``discover_timeout_s`` or a
    command is denied or unanswered; a vehicle that has not arrived when time is up is returned
    with ``arrived`` False and a message.
    """
    sysids = list(missions)
    links, opened = _links(connection, sysids, signing_key)
    unique = list({id(lk): lk for lk in links.values()}.values())
    homes = homes or {}
    veh = {s: _Vehicle(s, missions[s], homes.get(s), rate_hz, tail_s) for s in sysids}
    try:
        t0 = time.monotonic()
        t_end = t0 + timeout_s
        next_hb = t0
        while True:
            now = time.monotonic()
            if now >= next_hb:
                for lk in unique:
                    lk.send(gcs_heartbeat())
                next_hb = now + 1.0
            for lk in unique:
                for msg in lk.poll():
                    v = veh.get(msg.get_srcSystem())
                    if v is None or links[v.sysid] is not lk:
                        continue
                    _on_message(v, msg, now, progress)
            for v in veh.values():
                if v.failed:
                    raise ControlError(f"vehicle {v.sysid}: {v.failed}", v.sysid)
                if not v.heard:
                    if now - t0 > discover_timeout_s:
                        raise ControlError(f"vehicle {v.sysid}: no HEARTBEAT within "
                                           f"{discover_timeout_s:g} s on {_name(connection, sysids, v.sysid)}",
                                           v.sysid, unreachable=True)
                    continue
                if v.step < len(v.steps):
                    c = v.steps[v.step]
                    if now >= c.next_s:
                        if c.attempts >= CMD_ATTEMPTS:
                            raise ControlError(f"vehicle {v.sysid}: no COMMAND_ACK to {c.what} after "
                                               f"{CMD_ATTEMPTS} attempts", v.sysid, unreachable=True)
                        links[v.sysid].send(c.message())
                        c.attempts += 1
                        c.next_s = now + CMD_RETRY_S
            if all(v.done for v in veh.values()):
                break
            if now >= t_end:
                for v in veh.values():
                    if not v.done:
                        v.log.message = (f"vehicle {v.sysid}: did not reach its goal (item "
                                         f"{v.log.goal_seq}) within {timeout_s:g} s wall time; "
                                         f"last item {v.log.current_seq}")
                break
            wait_readable(unique, 0.02)
        for v in veh.values():
            v.log.finished_wall = time.monotonic()
        return {s: veh[s].log for s in sysids}
    finally:
        for lk in opened:
            lk.close()


def _name(connection, sysids, sysid):
    if isinstance(connection, (list, tuple)):
        return connection[0] if len(connection) == 1 else connection[sysids.index(sysid)]
    return connection


def _on_message(v: _Vehicle, msg, now: float, progress) -> None:
    t = msg.get_type()
    log = v.log
    if t == "HEARTBEAT":
        v.heard = True
    elif t == "COMMAND_ACK":
        if v.step < len(v.steps) and msg.command == v.steps[v.step].command:
            c = v.steps[v.step]
            if msg.result == MAV.MAV_RESULT_IN_PROGRESS:
                c.next_s = now + 5 * CMD_RETRY_S
                return
            if msg.result != MAV.MAV_RESULT_ACCEPTED:
                name = MAV.enums["MAV_RESULT"][msg.result].name if msg.result in MAV.enums["MAV_RESULT"] \
                    else str(msg.result)
                v.failed = f"{c.what} refused ({name})"
                return
            v.step += 1
            if c.command == MAV.MAV_CMD_MISSION_START:
                log.start_s = log.last_time_s
                log.started_wall = now
    elif t == "GLOBAL_POSITION_INT":
        ts = msg.time_boot_ms / 1000.0
        if log.samples and ts < log.samples[-1][0]:
            return  # reordered or from before a reboot: keep the track monotonic
        log.samples.append((ts, int(msg.lat), int(msg.lon), msg.alt / 1000.0, msg.relative_alt / 1000.0))
        if v.tail_until_s is not None and ts >= v.tail_until_s:
            v.done = True
        if progress is not None and log.started_wall is not None:
            progress(v.sysid, log)
    elif t == "MISSION_CURRENT":
        if log.started_wall is not None:
            log.current_seq = max(log.current_seq, int(msg.seq))
            _check_arrival(v)
    elif t == "MISSION_ITEM_REACHED":
        if log.started_wall is not None:
            log.reached.setdefault(int(msg.seq), log.last_time_s if log.last_time_s is not None else 0.0)
            _check_arrival(v)


def _check_arrival(v: _Vehicle) -> None:
    if v.tail_until_s is None and v.log.arrived and v.log.goal_seq >= 0:
        v.tail_until_s = (v.log.last_time_s or 0.0) + v.tail_s

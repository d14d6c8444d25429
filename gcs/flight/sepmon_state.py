"""What the separation monitor (:mod:`gcs.flight.sepmon`) reads off the flight: each vehicle's
predicted :class:`gcs.flight.predict.Motion` from its telemetry and mission, whether a fault holds
it up or slows it (then it gets alternatives: it goes on or recovers now or later), and what it
may do now (:class:`gcs.flight.avoid.Room`).  Positions km in the scenario's local frame, times
fleet seconds since the start."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..dialect import MAV
from ..link.command_op import CommandOp
from ..mission.geodesy import latlon_e7_to_local
from .avoid import Room
from .predict import Motion, held, with_speed
from .vehicle_run import RunPhase

NAV = (MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_NAV_LOITER_TIME)
PROGRESS_S = 10.0  # fleet s over which a vehicle's progress along its route is measured
HELD_UP = 0.4      # progress below this fraction of its ground speed: something holds it up
HELD_UP_DELAYS_S = (10.0, 20.0, 40.0)  # a held-up vehicle may go on after these (or now, or never)
SLOWED = 0.75      # flying below this fraction of its commanded speed: it may be slowed by a fault


@dataclass
class _Veh:
    """What the monitor keeps of one vehicle: ``mode`` free | speed (commanded, kept from its
    keeper) | hold (until ``until_s``) | resume; the op pending and the action it carries."""

    mode: str = "free"
    op: CommandOp | None = None
    action: SeparationAction | None = None
    since_s: float = -math.inf
    ground_m_s: float | None = None
    until_s: float = math.inf
    hold_at: tuple = ()
    cap_m_s: float = math.inf
    hold_from_s: float = math.nan  # fleet time its hold began
    progress: list = field(default_factory=list)  # [(fleet s, km still to fly)] of the last PROGRESS_S
    wanted: tuple = (None, None)  # (the sample it is for, its keeper's speed then)
    holds: list = field(default_factory=list)  # [[from s, to s]] of its own time since its start


class PredictionMixin:
    """Needs ``scenario``, ``st`` (MonitorSettings), ``veh`` {sysid: _Veh}, ``missions``,
    ``dynamic`` and ``arrival_s`` {sysid: planned arrival s}."""

    def motion(self, run, t: float) -> Motion | None:
        """The run's predicted motion from fleet time ``t`` (None: not flying or no telemetry)."""
        log, g = run.log, run.last.get("GLOBAL_POSITION_INT")
        if run.phase is not RunPhase.FLYING or g is None or log.start_s is None or not log.samples:
            return None
        _, lat, lon, alt, rel = log.samples[-1]
        pos = self._local(lat, lon, alt)
        v = self.veh[run.sysid]
        if v.mode == "hold":
            route, waits = self._route(run, alt - rel)
            here = (v.hold_at[0], v.hold_at[1], pos[2])  # (climbing to its layer: taken where it is)
            return held(Motion(run.sysid, t, here, np.asarray(route, float).reshape(-1, 3), self._cmd_ground(run),
                               waits), max(v.until_s - t, 0.0), self._radius(run))
        speed = math.hypot(g.vx, g.vy) / 100.0
        if v.mode == "speed" and v.ground_m_s is not None and t < v.since_s + self.st.settle_s:
            speed = v.ground_m_s  # commanded, not yet flown
        elif v.mode == "free" and run.schedule is not None and run._cruising():
            want = self._wanted(run)
            if want is not None:  # its schedule keeper takes it there within seconds
                speed = min(want * run.schedule.ratio, v.cap_m_s)
        route, waits = ([], ()) if log.arrived else self._route(run, alt - rel)
        radius = self._radius(run) if log.arrived else 0.0
        m = Motion(run.sysid, t, pos, np.asarray(route, float).reshape(-1, 3), speed, waits)
        self._progress(v, m, t)
        return held(m, 1e9, radius) if log.arrived and radius > 0 else m

    def _uncertain(self, motions: dict, runs) -> set[int]:
        """The vehicles a fault may be holding up or slowing get alternatives (it goes on, or
        recovers, now or only after HELD_UP_DELAYS_S: every action must do for each); returns the
        held-up ones (they cannot act themselves)."""
        out = set()
        for s, m in list(motions.items()):
            v, run = self.veh[s], runs[s]
            if v.mode != "free" or run.log.arrived:
                continue
            if self.held_up(s, m.speed_m_s):
                r = self._radius(run)
                motions[s] = (m,) + tuple(held(m, d, r) for d in HELD_UP_DELAYS_S + (self.st.avoid.horizon_s + 60.0,))
                out.add(s)
                continue
            nominal = self._nominal_m_s(run)
            if nominal is not None and m.speed_m_s < SLOWED * nominal:  # slowed: it may get its speed back
                motions[s] = (m,) + tuple(with_speed(m, nominal, d) for d in (1e-3,) + HELD_UP_DELAYS_S)
        return out

    def _nominal_m_s(self, run) -> float | None:
        """The ground speed it would fly unhindered: what its keeper wants (else its commanded
        speed), in still air."""
        k = run.schedule
        if k is None:
            return None
        want = self._wanted(run)
        return want if want is not None else k.cmd_m_s

    def _wanted(self, run) -> float | None:
        """The speed its schedule keeper wants now (m/s; None: none), once per sample: the route's
        geodesy is the costly part of a prediction."""
        v, key = self.veh[run.sysid], (run.log.last_time_s, run.log.current_seq)
        if v.wanted[0] != key:
            v.wanted = (key, run.schedule.wanted(_own(run), run._remaining_m()[0]) if run.schedule else None)
        return v.wanted[1]

    def _progress(self, v: _Veh, m: Motion, t: float) -> None:
        pts = np.vstack([np.asarray(m.pos_km, float)[None], m.route_km])
        left = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        v.progress = [(a, b) for a, b in v.progress if a >= t - PROGRESS_S] + [(t, left)]

    def held_up(self, sysid: int, speed_m_s: float) -> bool:
        """It made less than HELD_UP of its ground speed's progress along its route over the last
        PROGRESS_S (a stalled plane circles at its speed, going nowhere)."""
        pr = self.veh[sysid].progress
        if len(pr) < 2 or pr[-1][0] - pr[0][0] < 0.5 * PROGRESS_S or speed_m_s < 1.0:
            return False
        rate = 1000.0 * (pr[0][1] - pr[-1][1]) / (pr[-1][0] - pr[0][0])
        return rate < HELD_UP * speed_m_s

    def _local(self, lat, lon, alt_m) -> tuple[float, float, float]:
        x, y = latlon_e7_to_local(lat, lon, self.scenario.origin)
        return float(x), float(y), (alt_m - self.scenario.origin.alt_m) / 1000.0

    def _mission(self, s):
        dyn = self.dynamic
        return dyn.missions.get(s, self.missions[s]) if dyn is not None else self.missions[s]

    def _route(self, run, home_amsl_m: float):
        """(points km, waits s) of the run's positional items from its current one on."""
        cur = run.log.current_seq
        items = [it for it in self._items(run.sysid) if it[0] >= cur]
        dz = (home_amsl_m - self.scenario.origin.alt_m) / 1000.0
        pts = [(x, y, z + dz) for _, x, y, z, _ in items]
        return pts, tuple(w if seq > cur else 0.0 for seq, _, _, _, w in items)

    def _items(self, s) -> list:
        """[(seq, x km, y km, z km above home, wait s)] of the positional items of the mission
        vehicle ``s`` flies (converted once per mission: the geodesy is the costly part)."""
        m = self._mission(s)
        got = self._item_cache.get(s)
        if got is None or got[0] is not m:
            its = [it for it in m.items if it.command in NAV and it.seq > 0 and (it.x or it.y)]
            xy = [latlon_e7_to_local(it.x, it.y, self.scenario.origin) for it in its]
            got = (m, [(it.seq, float(x), float(y), it.z / 1000.0,
                        it.param1 if it.command == MAV.MAV_CMD_NAV_LOITER_TIME else 0.0)
                       for it, (x, y) in zip(its, xy)])
            self._item_cache[s] = got
        return got[1]

    def _radius(self, run) -> float:
        return self.scenario.mission.loiter_radius_m / 1000.0 if run.log.kind == "plane" else 0.0

    def _cmd_ground(self, run) -> float:
        k = run.schedule
        cmd = k.cmd_m_s if k is not None else self.scenario.vehicle(run.sysid).cruise_speed_m_s
        return cmd * (k.ratio if k is not None else 1.0)

    def room(self, run, m: Motion, t: float, held_up: bool = False, slowed: bool = False) -> Room:
        """What vehicle ``run`` may do now (:class:`gcs.flight.avoid.Room`)."""
        s, sv, v = run.sysid, self.scenario.vehicle(run.sysid), self.veh[run.sysid]
        k = run.schedule
        cmd = k.cmd_m_s if k is not None else sv.cruise_speed_m_s
        measured = m.speed_m_s
        ratio = k.ratio if k is not None else max(measured, 0.5) / max(cmd, 0.5)
        tk, _ = with_speed(m, max(measured, 0.5)).knots()
        slack = self.arrival_s.get(s, math.inf) - float(tk[-1])
        c = self.scenario.constraints
        floor = float(self.scenario.terrain.height_km(np.array(m.pos_km[0]), np.array(m.pos_km[1]))) + c.clearance_km
        ok = (v.op is None and v.mode in ("free", "speed") and run._cruising() and not run.swapping
              and not run.log.arrived)
        return Room(s, ok, cmd, sv.min_speed_m_s, sv.max_speed_m_s, ratio, v.cap_m_s, slack, self._radius(run),
                    floor + 0.01, self.scenario.airspace.z_max_km - 0.01, held_up, slowed, sv.max_climb_m_s)


def _own(run) -> float:
    """The run's own time since its start (s)."""
    return (run.log.last_time_s or 0.0) - (run.log.start_s or 0.0)

"""A vehicle's route to its goal and the swap of its mission in flight: the part of
:class:`gcs.flight.vehicle_run.VehicleRun` that knows where the goal is (the distance left, the
projected arrival, where it is when late) and takes a new mission mid-flight (gcs.flight.dynamic).
Distances in metres (horizontal), times in the vehicle's seconds since its start."""
from __future__ import annotations

import math

from ..dialect import MAV
from ..mission.items import Mission
from .commands import _Cmd, goal_seq, home_distance_m



class RouteMixin:
    """Needs ``self.log`` (FlightLog), ``self.queue``, ``self.schedule``, ``self.speed_type``,
    ``self.sysid``, ``self.sample_wall``, ``self.tail_until_s``, ``self.time_limit_s``."""

    def _set_route(self, mission: Mission) -> None:
        """The goal and the positional items up to it (for the distance left to fly)."""
        g = [it for it in mission.items if it.seq == self.log.goal_seq]
        self.goal_e7 = (g[0].x, g[0].y) if g else None
        nav = (MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_NAV_TAKEOFF)
        self.route = [(it.seq, it.x, it.y) for it in mission.items
                      if it.command in nav and 0 < it.seq <= self.log.goal_seq and (it.x or it.y)]

    def begin_swap(self) -> None:
        """Its mission is being swapped (gcs.flight.dynamic): positions are still recorded, its
        mission progress (MISSION_CURRENT, MISSION_ITEM_REACHED: of a mission half old, half new)
        and the schedule keeper wait until :meth:`end_swap` (and :meth:`adopt`, if it took)."""
        self.swapping = True

    def end_swap(self) -> None:
        self.swapping = False

    def adopt(self, mission: Mission, resume_seq: int, speed_m_s: float, arrival_s: float | None) -> None:
        """A new mission was swapped in (gcs.flight.dynamic) and is active from ``resume_seq``:
        its last waypoint is the goal from now on; ``arrival_s`` (vehicle s since start, None: no
        schedule, e.g. a hold) the schedule keeper's new target; ``speed_m_s`` commanded now."""
        log = self.log
        flown = (log.last_time_s or 0.0) - (log.start_s or 0.0)
        log.swaps.append((flown, resume_seq, log.goal_seq, log.samples[-1]))
        if log.hold_seq >= 0 and log.hold_end_s is None:  # swapped while leaving its start-delay hold
            log.hold_end_s = log.last_time_s
        log.hold_seq = -1  # the old mission's item numbers mean nothing in the new one
        log.goal_seq, log.takeoff_seq = goal_seq(mission), -1
        log.reached, log.current_seq = {}, resume_seq
        self.tail_until_s = None
        self._set_route(mission)
        self.route_t0 = flown
        self.await_seq = (resume_seq, self.sample_wall or 0.0)
        if arrival_s is not None and math.isfinite(arrival_s):
            self.time_limit_s = max(self.time_limit_s, 1.5 * arrival_s + 120.0)
        if self.schedule is not None:
            self.schedule.retime(arrival_s, speed_m_s)
        self.queue.append(_Cmd(self.sysid, MAV.MAV_CMD_DO_CHANGE_SPEED, [self.speed_type, speed_m_s, -1, 0],
                               f"speed {speed_m_s:.1f} m/s", optional=True))
        log.speed_commands.append((flown, speed_m_s))

    def _stale(self, seq: int, now: float) -> bool:
        """After a swap: MISSION_CURRENT / ITEM_REACHED of the old mission may still arrive; they
        count once the new mission's resume item (or the one after) was reported, or 2 s wall on."""
        if self.await_seq is None:
            return False
        resume, wall = self.await_seq
        if resume <= seq <= resume + 1 or now - wall > 2.0:
            self.await_seq = None
            return False
        return True

    def _remaining_m(self) -> tuple[float, float]:
        """(horizontal metres left to the goal along the route, the route's whole length)."""
        if not self.log.samples or not self.route:
            return math.inf, math.inf
        pts = [(la / 1e7, lo / 1e7, 0.0) for _, la, lo in self.route]
        legs = [home_distance_m(a, b)[0] for a, b in zip(pts, pts[1:])]
        first = self.log.swaps[-1][3] if self.log.swaps else self.log.samples[0]
        _, lat, lon, _, _ = first
        total = home_distance_m((lat / 1e7, lon / 1e7, 0.0), pts[0])[0] + sum(legs)
        _, lat, lon, _, _ = self.log.samples[-1]
        i = next((k for k, (seq, _, _) in enumerate(self.route) if seq >= self.log.current_seq), len(pts) - 1)
        return home_distance_m((lat / 1e7, lon / 1e7, 0.0), pts[i])[0] + sum(legs[i:]), total

    def _projected_s(self, flown: float) -> float:
        """Its own time from start to goal at its mean speed so far (0 until it has made progress)."""
        left, total = self._remaining_m()
        done = total - left
        since = flown - self.route_t0
        if not math.isfinite(left) or since <= 0 or done <= 0.05 * total:
            return 0.0
        return flown + left * since / done

    def _where(self) -> str:
        log = self.log
        if not log.samples or self.goal_e7 is None:
            return f"at item {log.current_seq}"
        _, lat, lon, _, rel = log.samples[-1]
        d, _ = home_distance_m((lat / 1e7, lon / 1e7, 0.0), (self.goal_e7[0] / 1e7, self.goal_e7[1] / 1e7, 0.0))
        return f"at item {log.current_seq}, {d / 1000:.2f} km from its goal, {rel:.0f} m above home"

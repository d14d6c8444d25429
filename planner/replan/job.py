"""The shared state of one re-planning call (planner.replan) and the threat-free lattices kept
between calls (a cache: results do not depend on it)."""
from __future__ import annotations

import dataclasses

import numpy as np

from ..problem.geometry import path_length_km
from ..problem.lattice import build_lattice
from ..problem.space import Space
from ..problem.vehicle import vehicle_ends
from .flights import dedupe, pending_hold
from .space import ThreatSpace, cover_margin_km
from ..replan_threat import timed_path

_LATTICES: dict = {}  # threat-free lattices of recent scenarios


def clear_cache() -> None:
    """Forget the cached lattices (the benchmark measures cold calls)."""
    _LATTICES.clear()


class Job:
    """One re-planning call and what its steps share: the scenario ``sc``, the ``plan`` in force,
    ``t_s``, the vehicles' ``states``, the known ``threats``; ``fl[sysid]`` every remaining flight
    (times, points), ``rem[sysid]`` its geometry; ``margin`` (km) kept from the threats, ``lead_s``
    the least time a first leg keeps the heading; ``base_space`` the threat-free space;
    ``pending0[sysid]`` (vertex, seconds) of a start delay left to hold, ``pending`` the same after
    the common arrival shortened it; ``scale[sysid]`` speed factors that cleared a conflict no path
    change could; ``spaces[sysid]`` = (ThreatSpace, Ends, vehicle from its state, latest arrival s)
    of each re-planned vehicle; ``worst`` (min distance, min margin) km of the last separation check."""

    def __init__(self, sc, plan, t_s, states, threats, fl, margin_km, lead_s):
        self.sc, self.plan, self.t_s, self.states, self.threats = sc, plan, t_s, states, threats
        self.fl, self.margin, self.lead_s = fl, margin_km, lead_s
        self.rem = {s: dedupe(p) for s, (_, p) in fl.items()}  # the kept flights' geometry
        self.base_space = Space(sc)
        self.pending0 = {s: pending_hold(*f) for s, f in fl.items()}  # (vertex, seconds) of a start delay left
        self.pending = dict(self.pending0)
        self.scale = {}  # speed factors that clear a conflict no path change could (stage 4)
        self.spaces = {}

    def lattice(self, max_slope):
        """The threat-free lattice (planner.problem.lattice), kept between calls for the same scenario:
        re-planning the same flight again (the next threat) need not rebuild it."""
        sc, a = self.sc, self.sc.algorithm
        key = (id(sc.terrain), sc.airspace, sc.constraints.clearance_km, sc.no_fly, a.grid_km, a.grid_z_km, max_slope)
        hit = _LATTICES.get(key)
        if hit is None:
            hit = (sc.terrain, build_lattice(self.base_space, a.grid_km, a.grid_z_km, max_slope=max_slope))
            while len(_LATTICES) >= 4:
                _LATTICES.pop(next(iter(_LATTICES)))
            _LATTICES[key] = hit  # the terrain is kept with it, so its id is not reused meanwhile
        return hit[1]

    def ends_and_space(self, sysid):
        v, st = self.sc.vehicle(sysid), self.states[sysid]
        sub = dataclasses.replace(v, start_km=tuple(st.position_km))
        e = vehicle_ends(self.base_space, sub)
        if np.linalg.norm(self.rem[sysid][-1] - e.goal) > 1e-6:
            raise ValueError(f"replan: UAV {sysid}'s path does not end at its goal")
        L0 = path_length_km(self.rem[sysid])
        t_late = self.t_s + self.pending[sysid][1] + 3.0 * 1000.0 * max(L0, 1.0) / v.min_speed_m_s
        # a vehicle already nearer a threat than the margin keeps the distance it has (80 % of it)
        now = cover_margin_km(st.position_km[None], self.threats, self.t_s, st.position_km, v.max_speed_m_s / 1000.0,
                              t_late, 0.0)[0]
        margin = min(self.margin, max(0.0, 0.8 * float(now)))
        sp = ThreatSpace(self.sc, self.threats, self.t_s, st.position_km, st.heading_rad, v.max_speed_m_s, t_late,
                         margin, heading_rule=not e.takeoff)
        self.spaces[sysid] = (sp, e, sub, t_late)
        return sp, e, sub

    def others(self, sysid, new):
        return [new.get(s, self.rem[s]) for s in sorted(self.rem) if s != sysid and len(new.get(s, self.rem[s])) > 1]

    def timed(self, s, path, speed):
        """(times, points) of a new path flown from t_s, holding what is left of the vehicle's start
        delay at its start (or at the top of its take-off leg when it is still climbing)."""
        tv = timed_path(path, self.t_s, speed)
        j, wait = self.pending[s]
        if wait <= 0:
            return tv, path
        h = 0 if j == 0 or len(path) < 3 else 1
        return np.concatenate([tv[:h + 1], [tv[h] + wait], tv[h + 1:] + wait]), np.concatenate([path[:h + 1], path[h:]])

    def flights(self, new, speeds):
        """Every remaining flight as (times, points): the new paths at their speeds from t_s."""
        return {s: (self.timed(s, new[s], speeds[s]) if s in new else f) for s, f in self.fl.items()}

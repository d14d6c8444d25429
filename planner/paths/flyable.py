"""From a lattice route to a flyable path between a vehicle's fixed ends (lengths km).

1. shortcut ("string pulling") on the continuous terrain, then relax the corners toward their
   neighbours while the legs stay free (a taut string along the clearance surface);
2. without other vehicles to keep clear of: pulled taut (planner.paths.taut, with a finer level
   where the result stays over its straight line), kept when it keeps every flight limit;
3. with them (a ``coop`` score): an altitude offset or vertex pushes where it falls short;
4. the turn limit (18) by cutting corners, corners it cannot ease re-routed, short legs merged;
5. legs longer than L_max split (17).

Take-off and landing: a start (goal) at or below terrain + clearance gets a vertical leg up to
(down from) the clearance surface; that leg counts in the length, the clearance check does not
apply along it, and the turn limit does not apply at its top corner.
"""
from __future__ import annotations

import numpy as np

from ..problem.geometry import path_length_km, split_long
from ..problem.path_check import check_path
from ..problem.space import Space
from ..problem.vehicle import Ends, assemble, vehicle_space
from ..scenario import Scenario
from .corners import ease_corners
from .corridors import GATE
from .edits import altitude_offset, push_apart
from .frames import terrain_frame_strays
from .smoothing import limit_turns, no_coop, relax, shortcut
from .taut import merge_close, polish


FINE_LEVELS_KM = (0.25,)  # the band's extra level (km) for a path still well over its straight line
FINE_SWEEPS, FINE_OMEGA = 20, 1.9  # over-relaxed: the fine band converges in ~20 sweeps, not 60+
FINE_STOP_KM = 1e-3  # ... and ends when a sweep gains under 1 m


def smooth_route(space: Space, scenario: Scenario, ends: Ends, core: np.ndarray, coop=None,
                 taut: bool = True) -> tuple[np.ndarray, str]:
    """Full path from the lattice route ``core`` (attach nodes included) between the fixed ends.

    ``coop(path) -> shortfall`` (optional) scores a whole path's separation to the vehicles already
    fixed; no smoothing step may make it worse.  Without ``coop`` the path is also pulled taut
    (:func:`planner.paths.taut.polish`, ``taut``); when that version breaks a flight limit the
    smoothed one is returned instead."""
    c = scenario.constraints
    space = vehicle_space(space, ends)
    if coop is None:
        f = no_coop
    else:
        def f(mid):
            return coop(assemble(ends, mid))

        def region(mid):
            # conflict fractions of the full path, mapped onto mid's fractions (close enough)
            return coop.region(assemble(ends, mid)) if hasattr(coop, "region") else (0.0, 1.0)

        f.region = region
    mid = np.concatenate([[ends.top], core, [ends.approach]])
    mid = shortcut(space, mid, f)
    mid = relax(space, mid, coop=f)
    if coop is None and taut and len(mid) > 2:
        q = polish(space, mid)
        tries = [q]
        if path_length_km(q) > (1.0 + GATE) * float(np.linalg.norm(ends.approach - ends.top)):
            # [choice] still more than GATE over its straight line: the 0.5 km band rests where the
            # lattice route put it (e.g. low round a flank); a 0.25 km level, over-relaxed, lets it
            # climb over (paper2_10uav UAV 8: 20.57 -> 20.45 km)
            fine = polish(space, q, levels=FINE_LEVELS_KM, sweeps=FINE_SWEEPS, omega=FINE_OMEGA, stop_km=FINE_STOP_KM)
            # its 125-250 m legs may be shorter than a plane's turn radius: merge those first
            tries.append(merge_close(space, fine, 1.25 * ends.turn_radius_km) if ends.turn_radius_km > 0 else fine)
        done = [p for p in (_taut_path(space, scenario, ends, mid, q) for q in tries) if p is not None]
        if done:  # the finer band's path may break a limit the coarser one keeps, or fly longer once eased
            return min(done, key=path_length_km), ""
    if f(mid) > 0 and coop is not None and hasattr(coop, "region"):
        # climbing or descending over the conflict costs less length than a detour: try it first
        full = assemble(ends, mid)
        lo, hi = coop.region(full)
        for dz in (0.15, -0.15, 0.3, -0.3, 0.5, -0.5, 0.7, 0.9):
            q = altitude_offset(space, scenario, ends, full, lo, hi, dz) if lo <= hi else None
            if q is not None and coop(q) <= 0:
                mid = q[(1 if ends.takeoff else 0): len(q) - (1 if ends.landing else 0)]
                break
    if f(mid) > 0:
        mid = relax(space, push_apart(space, mid, f), coop=f)
    mid, why = limit_turns(space, mid, c.max_turn_deg, coop=f, radius_km=ends.turn_radius_km)
    if why and coop is not None:
        # flight limits come first: cut the corners even at the cost of separation, which the
        # caller checks in time and repairs by re-planning
        mid, why = ease_corners(space, mid, c.max_turn_deg, ends.turn_radius_km)
    elif why or coop is None:
        mid, why = ease_corners(space, mid, c.max_turn_deg, ends.turn_radius_km)
    path = assemble(ends, mid)
    path = split_long(path, c.max_segment_km)
    return path, why


def _taut_path(space, scenario, ends, mid, q):
    """The full path from the polished ``q`` (the smoothed ``mid`` before it), or None when it
    breaks a flight limit."""
    c = scenario.constraints
    # a plane climbs out along its first leg: lengthen it where the sight line is free, else
    # keep the shortcut's first leg (a free sight line)
    while len(q) > 2 and np.linalg.norm(q[1] - q[0]) < ends.climb_out_km and space.segments_ok(q[:1], q[2:3])[0]:
        q = np.delete(q, 1, axis=0)
    if np.linalg.norm(q[1] - q[0]) < ends.climb_out_km:
        q = np.concatenate([mid[:1], polish(space, mid[1:])])
    if not space.segments_ok(q[:-1], q[1:]).all():  # the polish samples every 20 m: re-check at 10 m
        return None
    q, why = ease_corners(space, q, c.max_turn_deg, ends.turn_radius_km)
    path = split_long(assemble(ends, q), c.max_segment_km)
    if why or check_path(space, scenario, ends, path):
        return None
    if scenario.mission.frame == "terrain" and terrain_frame_strays(
            space, path, 1 if ends.takeoff else 0, len(path) - (2 if ends.landing else 1), 3 * ends.turn_radius_km):
        return None  # a taut path hugs the ceiling or a flank: terrain following would cross it
    return path

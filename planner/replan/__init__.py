"""Re-planning in flight around threats that appear (issue 10): ``planner.replan``.

API (stable; exported from ``planner``)::

    Threat(ident, x_km, y_km, radius_km, top_km, known_s, velocity_km_s=(0.0, 0.0), until_s=inf)
        .centre_at(t_s) -> (x_km, y_km)    # fixed before known_s, moving from known_s on
        .exists_at(t_s) -> bool            # known_s <= t_s <= until_s
    VehicleState(sysid, t_s, x_km, y_km, z_km, heading_rad, speed_m_s, next_index)
        heading_rad: course over ground in the planner's local frame, radians from +x (east),
        counter-clockwise (atan2(v_north, v_east)); from a compass heading (0 = north,
        clockwise, as MAVLink's hdg) use heading_from_compass_deg(deg).
        next_index: index into the vehicle's current path_km (in ``plan``) of the next vertex it
        flies to (1 .. len(path_km) - 1; len(path_km) when it has arrived).
    state_on_plan(plan, sysid, t_s) -> VehicleState     # where the plan puts it at t_s
    replan(scenario, plan, t_s, states, threats, *, rng=None, margin_km=0.1, lead_s=10.0, arrival_abs_s=None)
        -> ReplanResult
    ReplanResult(plan, replanned, holds, arrival_spread_s, message, cpu_s, success,
                 start_s, arrival_abs_s, touched, min_threat_distance_km)
        plan: a PlanResult; re-planned (and held) vehicles get a new path_km that STARTS at their
            state's position and runs to the goal (held ones: to their hold point), with the
            speed_m_s to fly it and arrival_s = start_delay_s + length / speed (time along that
            path); start_delay_s is 0 unless the vehicle was still holding out (or had yet to hold
            out) its plan's start delay: then what is left of it (possibly shortened for the
            common arrival) is held at hold_vertex (0: the start, 1: the top of a vertical take-off
            leg still being climbed).  Every other vehicle keeps its VehiclePlan object unchanged.
        replanned: sysids given a new path to the goal, ascending.
        holds: {sysid: Hold(x_km, y_km, z_km, radius_km, reason)} for vehicles that cannot
            avoid a threat (e.g. it covers the goal): a loiter circle outside every threat
            (grown by margin_km) for as long as it exists; their path_km ends at the hold centre.
        arrival_spread_s: spread (s) of the absolute arrival times of the vehicles that go to
            their goals (0 when the speed limits allow the common arrival).
        start_s: {sysid: absolute time (s) at which its path_km starts} (t_s for new paths, 0.0
            for kept ones); arrival_abs_s: {sysid: absolute arrival time (s)}.
        touched: {sysid: ident of the first threat its remaining flight would enter}.
        min_threat_distance_km: smallest horizontal distance (km, negative inside) between any
            vehicle's remaining flight and any threat's wall while both exist, below its top.
        message: one line; cpu_s: process CPU seconds of the call; success: True when every
            touched vehicle got a new path clear of every threat and all checks pass (a held
            vehicle makes it False, with the reason in message and holds).

Which vehicles: a vehicle is touched when its remaining flight (from its state at ``t_s``, at its
planned speed) comes within ``margin_km`` of a threat while the threat exists, checked in space
and time (:func:`planner.replan.threats.path_intrusion`, exact).  Only threats with
``known_s <= t_s`` are known to the ground station; the others are ignored.

How (the planner's own stages on the remaining flight): the touched vehicles are re-planned from
their current positions with the scenario's search strategy (three colonies each, planner.search)
on the set-up's lattice (planner.problem) of the free airspace minus the threats (grown by
``margin_km``, :mod:`planner.replan.space`); a moving threat excludes the points it can occupy at any time
the vehicle could be there (not before ``t_s + distance / v_max``), a conservative space-time
cover.  The route runs to where the old path is clear again (1 km past its last leg in the cover)
and follows the old path from there, or, when that cannot be flown, to the goal.  The path
leaves along the leg being flown / the current heading (its first leg keeps the course for at
least ``lead_s`` s or twice the turn radius; only when that is blocked it turns at the state
within the turn limit, or takes two or three legs that turn 0.9 of the limit each), so the turn
limit (eq. 18) and the turn radius hold from the current heading; smoothing, segment (eq. 17),
climb and clearance limits are the planner's (planner.paths, planner.separation.repair).  Separation (eqs. 1-2) is checked exactly in time against every vehicle, re-planned or
not, each on its own timing from ``t_s``; conflicts are repaired as in ``planner.plan``.  Speeds
of the re-planned vehicles are re-timed for the common arrival (eqs. 3-5) at the kept vehicles'
arrival time, within their speed limits; else the smallest spread is reported.  Every new path is
finally checked against every threat in space-time, exactly.  Same ``rng`` (or the scenario's
seed), same result.

The steps, in order (:func:`replan`): remaining flights and the touched vehicles
(:mod:`.flights`); a new path per touched vehicle (:mod:`.vehicle`); speeds for the common arrival
and separation repairs (:mod:`.timing`); the final check of each new path and holds for the
vehicles left without one (:mod:`.checks`); the result (:mod:`.result`).  :mod:`.job` holds what
the steps share.
"""
from __future__ import annotations

import time
from typing import Mapping, Sequence

import numpy as np

from ..result import PlanResult
from .checks import final_check, hold, hold_flight
from .flights import remaining_flight, state_of, state_on_plan, touched_by
from .job import Job, clear_cache
from .result import replan_result, unchanged_result
from ..replan_threat import Threat, path_intrusion, timed_path
from .timing import repair, retime
from .types import Hold, ReplanResult, VehicleState, heading_from_compass_deg
from .vehicle import plan_vehicle

__all__ = ["Threat", "VehicleState", "Hold", "ReplanResult", "replan", "state_on_plan", "heading_from_compass_deg",
           "path_intrusion", "timed_path", "clear_cache"]


def replan(scenario, plan: PlanResult, t_s: float, states: Mapping[int, VehicleState], threats: Sequence[Threat], *,
           rng=None, margin_km: float = 0.1, lead_s: float = 10.0,
           arrival_abs_s: Mapping[int, float] | None = None) -> ReplanResult:
    """Re-plan the remaining flight of the vehicles whose flight a known threat touches (see the
    module docstring).  ``states[sysid]`` for every vehicle of ``plan``; ``t_s`` s after take-off;
    ``rng`` None (the scenario's seed), an int seed or a numpy Generator; ``margin_km`` the
    distance kept from every threat's wall and top; ``lead_s`` the least time the first leg keeps
    the current heading.  ``arrival_abs_s[sysid]`` (s after take-off): the arrival a vehicle's
    schedule keeper steers it to; a vehicle that keeps its mission is timed to make it (within its
    speed limits) instead of at its planned speed, so a vehicle seconds off its schedule does not
    carry that lag into the common arrival.  Never raises for a threat it cannot avoid: that
    vehicle holds."""
    cpu0 = time.process_time()
    known = [th for th in threats if th.known_s <= t_s + 1e-9 and th.until_s > t_s]
    target = dict(arrival_abs_s or {})
    fl = {vp.sysid: remaining_flight(vp, state_of(states, vp.sysid, t_s), t_s, scenario.vehicle(vp.sysid),
                                     target.get(vp.sysid)) for vp in plan.vehicles}
    touched = touched_by(fl, known, scenario, margin_km)
    if not touched:
        return unchanged_result(plan, fl, t_s, known, cpu0)
    seeds = _vehicle_seeds(scenario, rng, sorted(touched))
    job = Job(scenario, plan, t_s, states, known, fl, margin_km, lead_s)
    new, holds, why = {}, {}, {}
    for sysid in sorted(touched):
        path, reason = plan_vehicle(job, sysid, new, seeds[sysid])
        if path is None:
            why[sysid] = reason
        else:
            new[sysid] = path
    speeds, spread = retime(job, new)
    repair(job, new, speeds, seeds)
    speeds, spread = retime(job, new)
    for sysid in list(new):
        bad = final_check(job, sysid, new[sysid], speeds[sysid])
        if bad:
            why[sysid] = bad
            del new[sysid]
            speeds.pop(sysid)
    speeds, spread = retime(job, new)
    others = {s: f for s, f in job.flights(new, speeds).items() if s not in why}  # a held one leaves its path
    for sysid, reason in sorted(why.items()):
        holds[sysid] = hold(job, sysid, reason, taken=list(holds.values()), others=others)
        others[sysid] = hold_flight(job, sysid, holds[sysid])
    return replan_result(job, new, speeds, holds, touched, spread, cpu0)


def _vehicle_seeds(scenario, rng, sysids) -> dict:
    """One generator per re-planned vehicle, spawned from ``rng`` (None: the scenario's seed)."""
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(
        scenario.algorithm.seed if rng is None else rng)
    if not hasattr(gen.bit_generator, "seed_seq"):
        return {s: gen for s in sysids}
    return {s: np.random.default_rng(c) for s, c in zip(sysids, gen.bit_generator.seed_seq.spawn(len(sysids)))}

"""The last stages: the paths as the mission frame flies them, the final schedule, the final
checks constraint by constraint, and the :class:`~planner.result.PlanResult` they make."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .paths.frames import terrain_frame_split
from .problem.geometry import path_length_km
from .problem.path_check import check_path
from .result import PairSlip, PlanResult, VehiclePlan, Wind
from .separation.legs import leg_speeds, mission_lower_bound_s
from .separation.pairs import leg_speeds as per_leg, separation_summary
from .separation.schedule import Timing, closest_spread, schedule
from .separation.slip import fleet_slips


def frame_paths(setup, separated) -> tuple[np.ndarray, ...]:
    """Stage 5, terrain frame: in ``[mission] frame = "terrain"``, collinear vertices where terrain
    following between waypoints would stray over the ceiling or under the clearance
    (planner.paths.frames); else the paths as they are."""
    problem = setup.problem
    if problem.scenario.mission.frame != "terrain":
        return separated.paths
    return tuple(terrain_frame_split(problem.space, p, 1 if e.takeoff else 0, len(p) - (2 if e.landing else 1),
                                     3 * e.turn_radius_km) for p, e in zip(separated.paths, problem.ends))


def final_schedule(setup, paths) -> Timing:
    """Stage 6, schedule: the common arrival, speeds and start delays of the final paths."""
    return schedule(setup.problem.scenario, list(paths), setup.problem.holds)


@dataclass(frozen=True, eq=False)
class Verdict:
    """Stage 7's output: the ``timing`` the plan carries (the schedule's, or the closest feasible
    alternative's when no common arrival keeps d_ss), its minimum separation and margin (km), and
    every constraint broken (``violations``, one line each; none: success)."""

    timing: Timing
    min_separation_km: float
    margin_km: float
    violations: tuple[str, ...]


def final_checks(setup, separated, paths, timing: Timing) -> Verdict:
    """Stage 7, final checks: every path (planner.problem.path_check), every leg flyable in the
    wind at a ground speed within the vehicle's limits, the separation d_ss(t) of every pair, exact,
    under the schedule tolerance, each flight within its endurance; when a conflict is left, the
    closest feasible alternative with spread arrivals (if no other constraint is broken)."""
    problem = setup.problem
    sc, tm = problem.scenario, timing
    min_sep, margin, conflict = separation_summary(sc, list(paths), tm.speeds, tm.delays, tm.holds)
    violations = []
    for k, v in enumerate(sc.vehicles):
        if separated.reasons[k]:
            violations.append(f"UAV {v.sysid}: {separated.reasons[k]}")
        violations += [f"UAV {v.sysid}: {why}" for why in check_path(problem.space, sc, problem.ends[k], paths[k])]
        violations += [f"UAV {v.sysid}: {why}" for why in leg_problems(sc, v, paths[k], tm.speeds[k])]
    alt = None
    if conflict is not None:
        line, alt = _conflict_line(sc, list(paths), tm, conflict, separated.repairs, not violations)
        violations.append(line)
    elif tm.slip < sc.constraints.schedule_tolerance_s - 1e-6:
        violations.append(_margin_line(sc, tm))
    violations += endurance_problems(sc, paths, tm)
    if alt is not None:  # the failed plan carries the alternative's timing, so it can be inspected
        tm = alt
        min_sep, margin, _ = separation_summary(sc, list(paths), tm.speeds, tm.delays, tm.holds)
    return Verdict(tm, min_sep, margin, tuple(violations))


def leg_problems(scenario, vehicle, path, ground) -> list[str]:
    """Each leg that the wind makes unflyable, and each ground speed outside the leg's range."""
    legs = leg_speeds(scenario, vehicle, path)
    if legs.why:
        return [legs.why]
    g = per_leg(path, ground)
    bad = np.nonzero((g < legs.lo - 1e-6) | (g > legs.hi + 1e-6))[0]
    return [f"leg {i}: ground speed {g[i]:.2f} m/s outside the {legs.lo[i]:.2f}-{legs.hi[i]:.2f} m/s its limits "
            f"allow there ({vehicle.min_speed_m_s:g}-{vehicle.max_speed_m_s:g} m/s "
            f"{'airspeed' if vehicle.type == 'plane' else 'ground speed'})" for i in bad[:1]]


def endurance_problems(scenario, paths, tm: Timing) -> list[str]:
    """The vehicles whose flight, holds included (take-off at 0 to the arrival), outlasts their
    endurance, each with the closest plan that fits: the earliest common arrival these paths allow
    (every vehicle at its top speed, no hold) and what to change."""
    fastest = [leg_speeds(scenario, v, p).min_flight_s() for v, p in zip(scenario.vehicles, paths)]
    k0 = int(np.argmax(fastest))
    out = []
    for k, v in enumerate(scenario.vehicles):
        if tm.arrivals[k] <= v.endurance_s + 1e-6:
            continue
        if fastest[k0] > v.endurance_s:
            fix = (f"no common arrival fits: the earliest is {fastest[k0]:.0f} s (UAV {scenario.vehicles[k0].sysid}'s "
                   f"{path_length_km(paths[k0]):.1f} km at top speed, no hold); raise endurance_s to at least "
                   f"{math.ceil(fastest[k0])}")
        else:
            fix = (f"the closest plan that fits arrives at {fastest[k0]:.0f} s (every UAV at its top speed, no hold), "
                   "which these paths cannot keep apart: lower schedule_tolerance_s, raise endurance_s or give the "
                   "UAVs more room")
        out.append(f"UAV {v.sysid}: its flight of {tm.arrivals[k]:.0f} s (holds included) is longer than its "
                   f"endurance_s = {v.endurance_s:g}; {fix}")
    return out


def _margin_line(sc, tm: Timing) -> str:
    return (f"no schedule keeps d_ss(t) with schedule_tolerance_s = {sc.constraints.schedule_tolerance_s:g}: the best "
            f"keeps every pair apart only while no UAV is more than {tm.slip:.0f} s off its schedule")


def _conflict_line(sc, paths, tm: Timing, conflict, repairs: int, alone: bool):
    """(the line of a conflict left on the nominal schedule, the closest alternative or None)."""
    a, b, t, d, need = conflict
    if not math.isfinite(d):  # a conflict only a slip off the schedule makes
        return (f"no schedule keeps UAV {sc.vehicles[a].sysid} and UAV {sc.vehicles[b].sysid} d_ss(t) apart with "
                f"schedule_tolerance_s = {sc.constraints.schedule_tolerance_s:g} (after {repairs} re-plans; the best "
                f"keeps them apart only while neither is more than {tm.slip:.0f} s off its schedule)"), None
    why = (f"no cooperative plan with a common arrival: UAV {sc.vehicles[a].sysid} and UAV {sc.vehicles[b].sysid} "
           f"are {1000 * d:.1f} m apart at t = {t:.1f} s; d_ss requires {1000 * need:.1f} m (after "
           f"{repairs} re-plans; the speed limits leave no timetable that keeps them apart)")
    alt = closest_spread(sc, paths, tm) if alone else None
    if alt is None:
        return why + "; no feasible alternative found by delaying starts either", None
    waits = ", ".join(f"UAV {v.sysid} {alt.delays[k]:.0f} s" for k, v in enumerate(sc.vehicles))
    return why + (f"; closest feasible alternative: arrivals spread over {alt.spread:.0f} s (start delays {waits}; "
                  "these paths with these delays keep d_ss)"), alt


def seed_used(scenario, rng):
    """The seed a plan records: the scenario's for None, the int given, None for a Generator."""
    return scenario.algorithm.seed if rng is None else (rng if isinstance(rng, (int, np.integer)) else None)


def plan_result(run, t0: float) -> PlanResult:
    """The PlanResult of a pipeline run that went through every stage (``run``: planner.pipeline.PlanRun)."""
    sc, colonies, paths, verdict = run.scenario, run.search, run.final_paths, run.verdict
    tm, V = verdict.timing, len(sc.vehicles)
    vplans = []
    for k, v in enumerate(sc.vehicles):
        straight = float(np.linalg.norm(np.subtract(v.goal_km, v.start_km)))
        ground = per_leg(paths[k], tm.speeds[k])
        air = leg_speeds(sc, v, paths[k]).air(ground)
        length = path_length_km(paths[k])
        mean = float(tm.speeds[k]) if np.ndim(tm.speeds[k]) == 0 else 1000.0 * length / (tm.arrivals[k] - tm.delays[k])
        vplans.append(VehiclePlan(v.sysid, paths[k], length, straight, mean,
                                  float(tm.arrivals[k]), colonies.vehicle_cost(k), float(tm.delays[k]),
                                  int(tm.holds[k]), tuple(float(x) for x in ground), tuple(float(x) for x in air)))
    T = float(np.max(tm.arrivals))
    slips = fleet_slips(sc, paths, tm.speeds, tm.delays, tm.holds, T)
    pairs = tuple(PairSlip((sc.vehicles[a].sysid, sc.vehicles[b].sysid), s[0]) for (a, b), s in slips.items())
    success = not verdict.violations
    if success:
        msg = f"planned {V} UAV{'s' if V > 1 else ''} with {sc.algorithm.name}"
        if tm.spread > 1e-6:
            msg += f"; arrival spread {tm.spread:.1f} s (speed limits do not allow equal arrival)"
        waits = [f"UAV {v.sysid} {tm.delays[k]:.0f} s" for k, v in enumerate(sc.vehicles) if tm.delays[k] > 0.05]
        if waits:
            msg += f"; start delays {', '.join(waits)}"
        repairs = run.separated.repairs
        if repairs:
            msg += f"; {repairs} re-plan{'s' if repairs > 1 else ''} to resolve conflicts"
    else:
        n = len(verdict.violations)
        msg = verdict.violations[0] + (f" (+{n - 1} more)" if n > 1 else "")
    return PlanResult(
        scenario=sc.name, algorithm=sc.algorithm.name, success=success, message=msg, vehicles=tuple(vplans),
        best_sysid=min(vplans, key=lambda p: p.efficiency).sysid, min_separation_km=verdict.min_separation_km,
        min_separation_margin_km=verdict.margin_km, arrival_spread_s=tm.spread, history=colonies.history,
        nit=colonies.nit, seconds=time.perf_counter() - t0, seed=seed_used(sc, run.rng),
        violations=verdict.violations, **colonies.figures(),
        schedule_tolerance_s=sc.constraints.schedule_tolerance_s,
        tolerated_slip_s=min((p.slip_s for p in pairs), default=math.inf), pair_slips=pairs, mission_time_s=T,
        mission_lower_bound_s=mission_lower_bound_s(sc), wind=_wind(sc),
    )


def _wind(scenario) -> Wind:
    env = scenario.environment
    return Wind(env.wind_speed_m_s, env.wind_from_deg, env.gust_m_s)


def failed_result(run, message: str, t0: float) -> PlanResult:
    """The PlanResult of a run a stage ended (:class:`planner.problem.setup.PlanFailed`): no paths,
    the reason, the search's history so far."""
    sc, col = run.scenario, run.search
    return PlanResult(
        scenario=sc.name, algorithm=sc.algorithm.name, success=False, message=message, vehicles=(),
        best_sysid=None, min_separation_km=math.inf, min_separation_margin_km=math.inf, arrival_spread_s=math.inf,
        history=col.history if col else {v.sysid: [] for v in sc.vehicles}, nit=col.nit if col else 0,
        seconds=time.perf_counter() - t0, seed=seed_used(sc, run.rng), violations=(message,),
        **(col.figures() if col else {}),
    )

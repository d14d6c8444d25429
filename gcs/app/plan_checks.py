"""A loaded ``plan.json`` re-checked against its scenario before its missions are written or flown.

``plan.json`` is a text file a person can edit: a path moved by hand may bring two UAVs too close
or cut a no-fly zone while ``success`` still says true.  :func:`recheck_plan` runs the planner's
own final checks on the file's paths, speeds and start delays (the ones ``planner.plan`` ran
before it wrote ``success = true``), so such a file is refused with one line instead of
becoming missions:

* each path: ends at the vehicle's start and goal, clearance above the terrain, ceiling, airspace
  box, no-fly cylinders (sampled every 10 m), segment length (eq. 17), turns (eq. 18), climb and
  descent slopes, turn-radius fit (``planner.path_violations``);
* each speed within the vehicle's [min, max] (m/s);
* separation d_ss(t) of every pair, exact in continuous time with the start delays held
  (eqs. 1-2, ``planner.separation_summary``).

A plan whose ``success`` is false is left to the mission builder, which refuses it as a failed plan.
"""
from __future__ import annotations

import numpy as np

from planner import path_violations, separation_summary

from .errors import InputError


class PlanCheckError(InputError):
    """A ``plan.json`` that says success but breaks a constraint of its scenario (exit 2)."""


def plan_problems(plan, scenario) -> list[str]:
    """Every broken constraint of ``plan``'s paths in ``scenario``, one message per problem naming
    the UAV(s); [] when the plan keeps them all.  Distances in the messages are km, times s from
    the common start."""
    known = {v.sysid: v for v in scenario.vehicles}
    out = [f"UAV {vp.sysid}: not in scenario {scenario.name!r}" for vp in plan.vehicles if vp.sysid not in known]
    if out:
        return out
    outside = {vp.sysid: _outside(scenario, np.asarray(vp.path_km, float)) for vp in plan.vehicles}
    out = [f"UAV {s}: {why}" for s, why in outside.items() if why]
    if out:  # far outside the airspace: not sampled every 10 m (1e9 km would take terabytes)
        return out
    for vp in plan.vehicles:
        v = known[vp.sysid]
        path = np.asarray(vp.path_km, float)
        out += [f"UAV {vp.sysid}: {why}" for why in path_violations(scenario, v, path)]
        if not v.min_speed_m_s - 1e-9 <= vp.speed_m_s <= v.max_speed_m_s + 1e-9:
            out.append(f"UAV {vp.sysid}: speed {vp.speed_m_s:.2f} m/s outside [{v.min_speed_m_s}, {v.max_speed_m_s}] m/s")
    if len(plan.vehicles) > 1:
        vs = plan.vehicles
        _, _, conflict = separation_summary(scenario, [np.asarray(p.path_km, float) for p in vs],
                                            np.array([p.speed_m_s for p in vs]),
                                            np.array([p.start_delay_s for p in vs]), tuple(p.hold_vertex for p in vs))
        if conflict is not None:
            a, b, t, d, need = conflict
            out.append(f"UAVs {vs[a].sysid} and {vs[b].sysid} are {d:.3f} km apart at t = {t:.1f} s; "
                       f"d_ss requires {need:.3f} km (eqs. 1-2)")
    for vp in plan.vehicles:  # last: the separation above does not use arrival_s
        path = np.asarray(vp.path_km, float)
        length_m = 1000.0 * float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        flight_s = vp.start_delay_s + length_m / max(vp.speed_m_s, 1e-9)
        if abs(flight_s - vp.arrival_s) > 1e-3 * max(1.0, vp.arrival_s):
            out.append(f"UAV {vp.sysid}: arrival_s {vp.arrival_s:.1f} s is not start delay + length / speed = "
                       f"{flight_s:.1f} s")
    return out


def _outside(scenario, path) -> str:
    """The first path point outside the scenario's airspace box (x, y in its ``x_km`` / ``y_km``,
    z in [-1, z_max] km, with 1 km of slack: the fine checks judge the edges), or ""."""
    a = scenario.airspace
    lo = np.array([a.x_km[0] - 1.0, a.y_km[0] - 1.0, -1.0])
    hi = np.array([a.x_km[1] + 1.0, a.y_km[1] + 1.0, a.z_max_km + 1.0])
    if path.ndim != 2 or path.shape[1] != 3:
        return ""  # the path checks name the shape
    bad = np.nonzero(~((path >= lo) & (path <= hi)).all(axis=1))[0]
    if not len(bad):
        return ""
    k = int(bad[0])
    x, y, z = (f"{v:.6g}" for v in path[k])
    return (f"path point {k} ({x}, {y}, {z}) km is outside the airspace x {a.x_km[0]:g}..{a.x_km[1]:g}, "
            f"y {a.y_km[0]:g}..{a.y_km[1]:g}, z up to {a.z_max_km:g} km")


def recheck_plan(plan, scenario, source) -> None:
    """Raise :class:`PlanCheckError` (one line: ``source``, the first problem, how many more)
    when a plan that says ``success = true`` breaks a constraint of its scenario."""
    if not plan.success:
        return
    problems = plan_problems(plan, scenario)
    if problems:
        more = f" (+{len(problems) - 1} more)" if len(problems) > 1 else ""
        raise PlanCheckError(f"{source}: says success but {problems[0]}{more}; edited by hand? "
                             "plan it again with 'gcs plan SCENARIO'")

"""Planning steps shared by ``gcs plan``, ``fly``, ``export``, ``replay`` and ``sitl``: planning with
a progress bar, the plan's table and its JSON form, the default output folder."""
from __future__ import annotations

import math
import os

from ..app.planning import run_plan
from .output import _Out, _f, _metres, _num, _table


def _plan_step(out: _Out, scenario):
    bar = out.bar(total=scenario.algorithm.iterations, desc=f"planning {scenario.name}", unit="it")
    last = [0]

    def cb(it, best):
        done = int(it) + 1  # planner.plan passes the 0-based index of the iteration just finished
        if done > last[0]:
            bar.update(done - last[0])
            last[0] = done
        bar.set_postfix_str(" ".join(f"{k}:{v:.2f}km" for k, v in best.items() if math.isfinite(v)), refresh=False)

    try:
        plan = run_plan(scenario, callback=cb)
    finally:
        bar.close()
    return plan


def _plan_rows(plan):
    return [[v.sysid, f"{v.length_km:.3f}", f"{v.straight_km:.3f}", f"{v.efficiency:.4f}", f"{v.start_delay_s:.0f}",
             f"{v.arrival_s:.1f}", _speed_range(v.ground_speeds_m_s())] for v in plan.vehicles]


def _speed_range(speeds) -> str:
    lo, hi = float(min(speeds)), float(max(speeds))
    return f"{lo:.1f}" if hi - lo < 0.05 else f"{lo:.1f}-{hi:.1f}"


def _slip(s: float) -> str:
    return "any" if math.isinf(s) else f"{s:.0f} s"


def _schedule_lines(plan) -> list[str]:
    """The schedule margin (each pair's tolerated slip, which pairs only time keeps apart) and the
    mission time against its lower bound, in words."""
    out = []
    if math.isfinite(plan.mission_time_s) and math.isfinite(plan.mission_lower_bound_s):
        out.append(f"mission {plan.mission_time_s:.0f} s, {plan.mission_time_s / plan.mission_lower_bound_s:.2f} x "
                   f"its lower bound {plan.mission_lower_bound_s:.0f} s (the longest straight line at top speed)")
    if plan.pair_slips:
        pairs = ", ".join(f"{a}-{b} {_slip(p.slip_s)}" + (" (time)" if p.by == "time" else "")
                          for p in plan.pair_slips for a, b in [p.sysids])
        asked = f" (asked {plan.schedule_tolerance_s:.0f} s)" if plan.schedule_tolerance_s > 0 else ""
        out.append(f"schedule margin {_slip(plan.tolerated_slip_s)}{asked}: any one UAV may run this far ahead of or "
                   f"behind its schedule; per pair {pairs}")
        timed = plan.time_separated
        out.append("separated by time alone: " + (", ".join(f"UAVs {a} and {b}" for p in timed for a, b in [p.sysids])
                                                  if timed else "none (every pair's paths stay d_ss apart)"))
    return out


def _plan_doc(plan) -> dict:
    return {"success": plan.success, "message": plan.message, "algorithm": plan.algorithm,
            "best_sysid": plan.best_sysid, "min_separation_km": _num(plan.min_separation_km),
            "min_separation_margin_km": _num(plan.min_separation_margin_km),
            "arrival_spread_s": _num(plan.arrival_spread_s), "iterations": plan.nit, "seconds": plan.seconds,
            "mission_time_s": _num(plan.mission_time_s), "mission_lower_bound_s": _num(plan.mission_lower_bound_s),
            "schedule_tolerance_s": plan.schedule_tolerance_s, "tolerated_slip_s": _num(plan.tolerated_slip_s),
            "pair_slips": [{"sysids": list(p.sysids), "slip_s": _num(p.slip_s), "by": p.by} for p in plan.pair_slips],
            "vehicles": [{"sysid": v.sysid, "length_km": v.length_km, "straight_km": v.straight_km,
                          "ratio": v.efficiency, "arrival_s": v.arrival_s, "speed_m_s": v.speed_m_s,
                          "start_delay_s": v.start_delay_s}
                         for v in plan.vehicles]}


def _print_plan(out: _Out, plan, scenario) -> None:
    out.print(f"{scenario.name}: {plan.message} ({plan.nit} iterations, {plan.seconds:.2f} s)")
    if plan.vehicles:
        out.print(_table(_plan_rows(plan), ["UAV", "length km", "straight km", "ratio", "hold s", "arrival s",
                                            "ground m/s"]))
        out.print(f"min separation {_f(plan.min_separation_km, '.3f')} km "
                  f"(margin over d_ss {_f(_metres(plan.min_separation_margin_km), '+.0f')} m); "
                  f"arrival spread {_f(plan.arrival_spread_s, '.1f')} s; best colony: UAV {plan.best_sysid}")
        for line in _schedule_lines(plan):
            out.print(line)
    for v in plan.violations[1:]:
        out.print(f"  also: {v}")


def _stem(path) -> str:
    base = os.path.basename(os.path.normpath(str(path)))
    return os.path.splitext(base)[0] or "out"

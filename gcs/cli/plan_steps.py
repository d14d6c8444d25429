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
    return [[v.sysid, f"{v.length_km:.3f}", f"{v.straight_km:.3f}", f"{v.efficiency:.4f}",
             f"{v.arrival_s:.1f}", f"{v.speed_m_s:.2f}"] for v in plan.vehicles]


def _plan_doc(plan) -> dict:
    return {"success": plan.success, "message": plan.message, "algorithm": plan.algorithm,
            "best_sysid": plan.best_sysid, "min_separation_km": _num(plan.min_separation_km),
            "min_separation_margin_km": _num(plan.min_separation_margin_km),
            "arrival_spread_s": _num(plan.arrival_spread_s), "iterations": plan.nit, "seconds": plan.seconds,
            "vehicles": [{"sysid": v.sysid, "length_km": v.length_km, "straight_km": v.straight_km,
                          "ratio": v.efficiency, "arrival_s": v.arrival_s, "speed_m_s": v.speed_m_s}
                         for v in plan.vehicles]}


def _print_plan(out: _Out, plan, scenario) -> None:
    out.print(f"{scenario.name}: {plan.message} ({plan.nit} iterations, {plan.seconds:.2f} s)")
    if plan.vehicles:
        out.print(_table(_plan_rows(plan), ["UAV", "length km", "straight km", "ratio", "arrival s", "speed m/s"]))
        out.print(f"min separation {_f(plan.min_separation_km, '.3f')} km "
                  f"(margin over d_ss {_f(_metres(plan.min_separation_margin_km), '+.0f')} m); "
                  f"arrival spread {_f(plan.arrival_spread_s, '.1f')} s; best colony: UAV {plan.best_sysid}")
    for v in plan.violations[1:]:
        out.print(f"  also: {v}")


def _stem(path) -> str:
    base = os.path.basename(os.path.normpath(str(path)))
    return os.path.splitext(base)[0] or "out"

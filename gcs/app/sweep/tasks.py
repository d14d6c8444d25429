"""What a worker does with one run of a sweep, each returning the run's row (a flat dict).

* a plan (:func:`plan_task`, or :func:`make_plan` then :func:`plan_row` when flights need the
  plan): ``planner.plan`` on the scenario with the run's algorithm, seed and overrides, judged as
  ``gcs plan`` judges it (the planner's own final checks: ``success``) and re-checked as a
  ``plan.json`` is before it is flown (:func:`gcs.app.plan_checks.plan_problems`);
* a Monte-Carlo flight (:func:`flight_row`): the plan's missions built, uploaded and flown on mock
  vehicles in the flight's drawn wind, start delays and link loss, judged by ``gcs replay``'s
  path (:func:`gcs.app.replay.upload_and_replay` and its checks).

A run that raises is a row with ``status = "error"`` and the message, never a lost run.  CPU
seconds are the worker thread's (``time.thread_time``); wall seconds the task's.
"""
from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass

import numpy as np

import planner
from sitl_mock import Wind

from ...mission.build import build_missions
from ..plan_checks import plan_problems
from ..replay import upload_and_replay
from ..stop import FlightStop
from .spec import FlightRun, PlanRun


@dataclass
class Planned:
    """A plan of a run, kept on the worker for the run's flights: the plan, CPU and wall seconds."""

    plan: object
    cpu_s: float
    wall_s: float


def _worker() -> str:
    try:
        from distributed import get_worker  # the worker running this task (loaded there already)

        return get_worker().address
    except (ImportError, ValueError):
        return "local"


def make_plan(scenario, run: PlanRun) -> Planned:
    """``planner.plan`` of the run (the seed is the run's: the plan ``gcs plan --seed`` makes)."""
    sc = run.apply(scenario)
    c0, w0 = time.thread_time(), time.perf_counter()
    plan = planner.plan(sc)
    return Planned(plan, time.thread_time() - c0, time.perf_counter() - w0)


def plan_task(scenario, run: PlanRun, judge=None, prepared=None) -> dict:
    """Plan the run and return its row (one task: the runs no flight needs the plan of)."""
    w0 = time.perf_counter()
    try:
        planned = make_plan(scenario, run)
    except Exception as e:  # noqa: BLE001 - a run that raises is a row, not a lost sweep
        return _error_row(_plan_base(run), e, time.perf_counter() - w0)
    return plan_row(scenario, planned, run, judge, prepared)


def _plan_base(run: PlanRun) -> dict:
    row = {"key": run.key, "kind": "plan", "plan_key": run.key, "scenario": run.scenario,
           "algorithm": run.algorithm or "", "variant": run.variant, "seed": run.seed}
    for k, v in run.overrides:
        row[k] = float(v)
    return row


def _error_row(base: dict, e: BaseException, wall_s: float) -> dict:
    return {**base, "status": "error", "ok": False, "message": f"{type(e).__name__}: {e}"[:500],
            "wall_s": wall_s, "worker": _worker()}


def plan_row(scenario, planned: Planned, run: PlanRun, judge=None, prepared=None) -> dict:
    """The row of a plan: success and the re-check, lengths against the straight lines, CPU,
    the mission time against its bound, the schedule margin, separation; ``judge.columns``'s
    own columns (e.g. the benchmark's independent checker) beside them."""
    w0 = time.perf_counter()
    base = _plan_base(run)
    try:
        sc = run.apply(scenario)
        p = planned.plan
        problems = plan_problems(p, sc) if p.success else []
        length = sum(v.length_km for v in p.vehicles)
        straight = sum(v.straight_km for v in p.vehicles)
        ratios = [v.length_km / v.straight_km for v in p.vehicles if v.straight_km > 0]
        row = {**base, "status": "ok" if p.success and not problems else ("failed" if not p.success else "recheck"),
               "ok": bool(p.success and not problems), "success": bool(p.success),
               "message": (p.message if not problems else "; ".join(problems))[:500],
               "n_uav": len(sc.vehicles), "iterations_run": int(p.nit), "cpu_s": planned.cpu_s,
               "plan_wall_s": planned.wall_s, "length_km": _f(length if p.success else math.nan),
               "straight_km": _f(straight), "length_ratio": _f(float(np.mean(ratios)) if p.success and ratios else math.nan),
               "length_ratio_worst": _f(max(ratios) if p.success and ratios else math.nan),
               "mission_time_s": _f(p.mission_time_s), "mission_lower_bound_s": _f(p.mission_lower_bound_s),
               "tolerated_slip_s": _f(p.tolerated_slip_s), "min_separation_km": _f(p.min_separation_km),
               "separation_margin_m": _f(1000.0 * p.min_separation_margin_km),
               "arrival_spread_s": _f(p.arrival_spread_s), "ant_evaluations": int(p.ant_evaluations)}
        if judge is not None:
            row.update(judge.columns(sc, p, prepared, planned.cpu_s))
    except Exception as e:  # noqa: BLE001
        return _error_row(base, e, planned.wall_s + time.perf_counter() - w0)
    row["wall_s"] = planned.wall_s + time.perf_counter() - w0
    row["worker"] = _worker()
    return row


def _f(x) -> float:
    """A float column's value: inf stays inf (an unlimited slip), NaN means none."""
    return float(x) if x is not None else math.nan


def _flight_base(frun: FlightRun) -> dict:
    return {**_plan_base(frun.plan), "key": frun.key, "kind": "flight", "flight": frun.index,
            "wind_speed_m_s": frun.wind_speed_m_s, "wind_from_deg": frun.wind_from_deg,
            "turbulence_m_s": frun.turbulence_m_s, "gust_m_s": frun.gust_m_s, "link_loss": frun.link_loss,
            "start_delay_max_s": max((d for _, d in frun.start_delays_s), default=0.0),
            "start_delays_s": ",".join(f"{s}:{d:g}" for s, d in frun.start_delays_s), "mock_seed": frun.mock_seed}


def flight_row(scenario, planned: Planned, frun: FlightRun) -> dict:
    """Fly the plan's missions on mock vehicles with the flight's draws and judge the flight as
    ``gcs replay`` does: every check's verdict, the closest approach to d_ss(t), the arrival
    spread, the mission time flown."""
    w0 = time.perf_counter()
    base = _flight_base(frun)
    plan = planned.plan
    if not plan.success:
        return {**base, "status": "no plan", "ok": False, "message": f"its plan failed: {plan.message}"[:500],
                "wall_s": 0.0, "worker": _worker()}
    try:
        row = _fly(frun.plan.apply(scenario), plan, frun, base)
    except Exception as e:  # noqa: BLE001
        return _error_row(base, e, time.perf_counter() - w0)
    row["wall_s"] = time.perf_counter() - w0
    row["worker"] = _worker()
    return row


def _fly(sc, plan, frun: FlightRun, base: dict) -> dict:
    missions = build_missions(plan, sc)
    wind = Wind(frun.wind_speed_m_s, frun.wind_from_deg, turbulence_m_s=frun.turbulence_m_s, gust_m_s=frun.gust_m_s)

    def faults(fleet):
        if frun.link_loss > 0:
            fleet.set_faults(loss=frun.link_loss)
        for s, d in frun.start_delays_s:
            if d > 0 and s in missions:
                fleet.stall(s, d, after_arm_s=0.0)  # held where it took off: it leaves d s late

    with tempfile.TemporaryDirectory(prefix="gcs-sweep-") as d:
        try:
            got = upload_and_replay(sc, plan, missions, d, mock=True, speedup=frun.speedup, pictures=False,
                                    mock_options={"wind": wind, "seed": frun.mock_seed}, mock_setup=faults)
        except FlightStop as e:
            return {**base, "status": "stopped", "ok": False, "message": str(e)[:500]}
    if got.result is None:
        bad = "; ".join(f"UAV {s}: {r.message}" for s, r in got.uploads.items() if not r.ok)
        return {**base, "status": "upload failed", "ok": False, "message": bad[:500]}
    res = got.result
    checks = {c.name: c for c in res.checks}
    row = {**base, "status": "ok" if res.ok else "checks failed", "ok": bool(res.ok),
           "message": "; ".join(c.line() for c in res.checks if not c.ok)[:500], "n_uav": len(missions),
           "planned_mission_s": _f(plan.mission_time_s)}
    for name, c in checks.items():
        row[f"{name}_ok"] = bool(c.ok)
    if "separation" in checks:
        row["closest_margin_m"] = 1000.0 * float(checks["separation"].value)  # over d_ss(t): < 0 inside it
    if "arrival_spread" in checks:
        row["arrival_spread_s"] = float(checks["arrival_spread"].value)
    arrived = [a for a in res.arrivals.values() if a is not None]
    row["flown_mission_s"] = float(max(arrived)) if len(arrived) == len(res.arrivals) and arrived else math.nan
    return row

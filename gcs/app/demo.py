"""The demo: the whole job on mock vehicles, in-process, in well under a minute.

Paper scenario 2 (``missions/paper_scenario2.toml``) is planned, its pictures drawn, its missions
exported (``.waypoints``, ``.plan``, GeoJSON) and read back from the ``.waypoints`` files, uploaded
to three mock vehicles (``sitl_mock``, verified by download), flown at a speed-up, and the flown
tracks checked (:mod:`gcs.app.replay`).  Everything lands in one folder, with ``summary.md`` (for a
person) and ``summary.json`` (for a script).
"""
from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

from ..link.session import session_for
from ..link.uploader import upload_missions
from ..mission.build import MissionError
from ..plots import plot_plan
from .errors import InputError
from .export import export
from .inputs import load_scenario
from .missions import load_missions
from .mock import THREAT_SPEEDUP, mock_homes, start_mock_fleet
from .planning import run_plan, save_plan
from .replay import ReplayOutcome, Tolerances, replay

DEMO_SCENARIO = "paper_scenario2.toml"
DYNAMIC_SCENARIO = "paper_scenario2_dynamic.toml"  # gcs demo --dynamic: threats appear in flight
SPEEDUP = 200.0  # with threats THREAT_SPEEDUP: a re-plan takes wall seconds in which a vehicle flies on


def find_demo_scenario(explicit=None, dynamic: bool = False) -> str:
    """The demo's scenario: ``explicit`` if given, else ``missions/paper_scenario2.toml`` (with
    ``dynamic``: ``paper_scenario2_dynamic.toml``) next to the installed package (the repository
    checkout), else under the working directory."""
    if explicit is not None:
        if not Path(explicit).is_file():
            raise InputError(f"{explicit}: no such file")
        return str(explicit)
    name = DYNAMIC_SCENARIO if dynamic else DEMO_SCENARIO
    here = Path(__file__).resolve().parents[2] / "missions" / name  # gcs/app/demo.py -> the checkout
    cwd = Path.cwd() / "missions" / name
    for p in (here, cwd):
        if p.is_file():
            return str(p)
    raise InputError(f"demo scenario {name} not found (looked in {here.parent} and {cwd.parent}); "
                     "run from the repository checkout or give --scenario FILE")


def run_demo(scenario_path, out_dir, *, speedup: float | None = None, plan_step=None, on_stage=None,
             hooks=(), stopping=None) -> dict:
    """Run the demo into ``out_dir``; returns the summary (also written as summary.json / .md).

    ``speedup`` None: 200, or 20 for a scenario with ``[[threat]]`` tables (re-planned and
    swapped in flight, :mod:`gcs.flight.dynamic`; the re-plans are in the summary and replay.gif
    among the pictures).

    ``plan_step(scenario) -> PlanResult`` (default ``planner.plan``) lets a caller show progress;
    ``on_stage(name, **info)`` is told ``planned``, ``exported``, ``uploaded``, ``flying`` (may
    return a flight progress callback) and ``flown``.  ``summary["ok"]`` says whether every step
    and check passed; on failure ``summary["error"]`` and ``summary["exit_code"]`` (1 check,
    3 vehicle) say why.  ``hooks``: the flight session's (a flight log, :mod:`gcs.link.tlog`);
    ``stopping``: what a stop mid-flight does (:mod:`gcs.app.stop`: raises its FlightStop).
    """
    stage = on_stage or (lambda name, **info: None)
    t0 = time.monotonic()
    timings = {}
    os.makedirs(out_dir, exist_ok=True)
    scenario = load_scenario(scenario_path)
    if speedup is None:
        speedup = THREAT_SPEEDUP if scenario.threats else SPEEDUP
    summary = {"scenario": scenario.name, "scenario_path": str(scenario_path), "out_dir": str(out_dir),
               "speedup": speedup, "ok": False, "pictures": [], "files": []}

    def finish(error=None, code=0):
        summary["ok"] = error is None
        if error:
            summary["error"], summary["exit_code"] = error, code
        summary["seconds"] = time.monotonic() - t0
        summary["timings_s"] = timings
        summary["summary_file"] = _write_summary(summary, out_dir)
        return summary

    plan = _plan_step(scenario, plan_step, out_dir, summary, timings, stage)
    if not plan.success:
        return finish(f"plan failed: {plan.message}", 1)
    t = time.monotonic()
    summary["pictures"] += plot_plan(scenario, plan, out_dir)
    timings["plan_pictures"] = time.monotonic() - t
    missions, error = _export_step(plan, scenario, out_dir, summary, stage)
    if error:
        return finish(error, 1)
    done, reports, res = _fly_step(scenario, plan, missions, out_dir, speedup, summary, timings,
                                   stage, finish, hooks, stopping)
    if done is not None:
        return done
    return _judge_step(reports, res, summary, finish)


def _plan_step(scenario, plan_step, out_dir, summary: dict, timings: dict, stage):
    """Plan (``plan_step`` or ``planner.plan``; its CPU wall time in ``timings["plan"]``, s), save
    plan.json and record the plan (km, s, m/s) in ``summary``; returns the PlanResult."""
    t = time.monotonic()
    plan = plan_step(scenario) if plan_step else run_plan(scenario)
    timings["plan"] = time.monotonic() - t
    summary["files"].append(save_plan(plan, os.path.join(out_dir, "plan.json"), scenario))
    summary["plan"] = {"success": plan.success, "message": plan.message, "best_sysid": plan.best_sysid,
                       "min_separation_km": _num(plan.min_separation_km),
                       "arrival_spread_s": _num(plan.arrival_spread_s), "seconds": plan.seconds,
                       "vehicles": [{"sysid": v.sysid, "length_km": v.length_km, "straight_km": v.straight_km,
                                     "ratio": v.efficiency, "speed_m_s": v.speed_m_s, "arrival_s": v.arrival_s}
                                    for v in plan.vehicles]}
    stage("planned", plan=plan, scenario=scenario)
    return plan


def _export_step(plan, scenario, out_dir, summary: dict, stage):
    """Export the missions to out_dir/missions and read them back; returns (missions, None) or
    (None, the error)."""
    mdir = os.path.join(out_dir, "missions")
    try:
        built, files = export(plan, scenario, mdir)
    except MissionError as e:
        return None, f"mission check failed: {e}"
    summary["files"] += files
    missions = load_missions([mdir])  # fly what was written: the files round-trip
    if missions != built:
        return None, "the exported .waypoints files do not read back as the built missions"
    stage("exported", files=files, dir=mdir)
    return missions, None


def _fly_step(scenario, plan, missions, out_dir, speedup: float, summary: dict, timings: dict,
              stage, finish, hooks=(), stopping=None):
    """Start the mock fleet (``speedup`` x), upload, fly and check (timings in s); returns
    (None, reports, replay result), or (the finished summary, None, None) when a step failed."""
    fleet = start_mock_fleet(scenario, list(missions), speedup=speedup, homes=mock_homes(plan, scenario))
    try:
        url = fleet.urls[next(iter(missions))]
        summary["vehicles"] = fleet.describe()
        with session_for(url, list(missions), hooks=hooks) as ses:  # one socket: upload and flight
            return _upload_fly(scenario, plan, missions, ses, fleet, out_dir, speedup, summary, timings,
                               stage, finish, stopping)
    finally:
        fleet.stop()


def _upload_fly(scenario, plan, missions, ses, fleet, out_dir, speedup, summary, timings, stage, finish,
                stopping=None):
    """_fly_step's upload, flight and checks over the mock fleet's session ``ses``."""
    t = time.monotonic()
    reports = upload_missions(ses, missions)
    timings["upload"] = time.monotonic() - t
    summary["uploads"] = [{"sysid": s, "result": r.result.value, "verified": r.verified, "items": r.items,
                           "retries": r.retries, "seconds": r.seconds, "message": r.message}
                          for s, r in reports.items()]
    stage("uploaded", reports=reports)
    bad = [f"UAV {s}: {r.result.value}: {r.message}" for s, r in reports.items() if not r.ok]
    if bad:
        return finish("upload failed: " + "; ".join(bad), 3), None, None
    stored_ok = all(len(fleet.mission(s)) == len(m) for s, m in missions.items())
    if not stored_ok:
        return finish("a mock vehicle does not hold the uploaded mission", 1), None, None
    progress = stage("flying", plan=plan)
    t = time.monotonic()
    try:
        res = replay(scenario, plan, missions, ses, out_dir, speedup=speedup, tol=Tolerances(),
                     progress=progress, pause=fleet, stopping=stopping)
    finally:
        stage("flown")
    timings["flight_and_checks"] = time.monotonic() - t
    return None, reports, res


def _judge_step(reports, res, summary: dict, finish) -> dict:
    """Record the replay's checks and files in ``summary`` and finish it (exit code 1 on a failed
    check)."""
    outcome = ReplayOutcome(reports, res)
    summary["replay"] = res.to_dict()
    summary["pictures"] += [f for f in res.files if f.endswith((".png", ".gif"))]
    summary["files"] += [f for f in res.files if not f.endswith((".png", ".gif"))]
    if not outcome.ok:
        failed = [c for c in res.checks if not c.ok]
        return finish("replay check failed: " + "; ".join(f"{c.name}: {c.detail}" for c in failed)
                      if failed else "; ".join(res.messages) or "replay failed", 1)
    return finish()


def _num(x):
    return None if x is None or not math.isfinite(x) else float(x)


def _replans_md(replans) -> list[str]:
    """The summary's table of the re-plans in flight (one row per threat's known_s)."""
    n = lambda x, f: "-" if x is None else format(x, f)  # noqa: E731
    L = ["## Re-planned in flight", "", "| known s | threat | re-planned | hold | re-plan CPU s | swaps | "
         "reaction s | reaction wall s |", "|---|---|---|---|---|---|---|---|"]
    for e in replans:
        swaps = ", ".join(f"UAV {w['sysid']} {'ok' if w['ok'] else 'FAILED'} {n(w['wall_s'], '.2f')} s"
                          for w in e["swaps"]) or "-"
        L.append(f"| {e['known_s']:g} | {', '.join(e['threats'])} | {', '.join(map(str, e['replanned'])) or '-'} | "
                 f"{', '.join(e['holds']) or '-'} | {n(e['cpu_s'], '.2f')} | {swaps} | {n(e['reaction_s'], '.1f')} | "
                 f"{n(e['reaction_wall_s'], '.2f')} |")
    return L + ["", *[f"- {e['known_s']:g} s: {e['message']}" for e in replans], ""]


def _write_summary(summary: dict, out_dir) -> str:
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
        f.write("\n")
    L = [f"# Demo: {summary['scenario']}", "",
         f"Result: **{'passed' if summary['ok'] else 'FAILED'}** in {summary.get('seconds', 0):.1f} s "
         f"(mock flight at {summary['speedup']:g}x speed-up).", ""]
    if summary.get("error"):
        L += [f"Error: {summary['error']}", ""]
    p = summary.get("plan")
    if p:
        L += ["## Plan", "", p["message"], "",
              "| UAV | length km | straight km | ratio | speed m/s | arrival s |", "|---|---|---|---|---|---|"]
        L += [f"| {v['sysid']} | {v['length_km']:.3f} | {v['straight_km']:.3f} | {v['ratio']:.4f} | "
              f"{v['speed_m_s']:.2f} | {v['arrival_s']:.1f} |" for v in p["vehicles"]]
        ms = p["min_separation_km"]
        L += ["", f"Minimum planned separation {ms:.3f} km; best colony: UAV {p['best_sysid']}." if ms is not None
              else f"Best colony: UAV {p['best_sysid']}.", ""]
    if summary.get("uploads"):
        L += ["## Upload (verified by download)", "", "| UAV | result | verified | items | retries | s |",
              "|---|---|---|---|---|---|"]
        L += [f"| {u['sysid']} | {u['result']} | {'yes' if u['verified'] else 'no'} | {u['items']} | "
              f"{u['retries']} | {u['seconds']:.2f} |" for u in summary["uploads"]]
        L.append("")
    r = summary.get("replay")
    if r:
        L += ["## Replay checks of the flown tracks", ""]
        L += [f"- {c['name']}: {'ok' if c['ok'] else 'FAILED'}: {c['detail']}" for c in r["checks"]]
        L.append("")
    if r and r.get("replans"):
        L += _replans_md(r["replans"])
    if summary["pictures"]:
        L += ["## Pictures", ""] + [f"- {os.path.relpath(x, out_dir)}" for x in summary["pictures"]] + [""]
    if summary["files"]:
        L += ["## Files", ""] + [f"- {os.path.relpath(x, out_dir)}" for x in summary["files"]] + [""]
    path = os.path.join(out_dir, "summary.md")
    with open(path, "w") as f:
        f.write("\n".join(L))
    return path

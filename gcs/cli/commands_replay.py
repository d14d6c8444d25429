"""``gcs replay``, ``gcs sitl`` and ``gcs demo``: flying missions and checking the flown tracks."""
from __future__ import annotations

import json
import math
import os
import sys
import time

from ..app.demo import find_demo_scenario, run_demo
from ..app.recorded import recorded_flight
from ..app.inputs import load_inputs, missions_to_fly
from ..app.planning import save_plan
from ..app.replay import AvoidSettings, Check, MonitorSettings, Tolerances, default_speedup, upload_and_replay
from ..app.stop import FlightStop
from ..app.sitl import SitlError, SitlFleet, find_build, plan_homes
from ..app.vehicles import check_url, connection_arg
from ..link.uploader import UploadSettings
from ..mission.build import MissionError
from .output import EXIT_CHECK, EXIT_INPUT, EXIT_OK, EXIT_VEHICLE, _Fail, _Out, _f, _table
from .commands_view import live_view
from .plan_steps import _plan_step, _print_plan, _stem
from .signals import interrupt_on_stop_signals
from .stops import guarded, report_stop
from .steps import _limit_step, _print_uploads, _recording, _signing_key, _upload_doc, _upload_failure

SITL_ALIAS_NOTE = "gcs replay: --sitl is now --mock (mock vehicles); real ArduPilot SITL is `gcs sitl`"


def _replay_inputs(out: _Out, args):
    """(scenario, plan, missions, out_dir) for replay: a scenario is planned and built, a plan.json
    built, a folder's own mission files used as they are (what would be flown)."""
    scenario, plan, folder = load_inputs(args.input, args.scenario)
    out_dir = args.out or (folder if folder else os.path.join("out", _stem(args.input)))
    if plan is None:
        plan = _plan_step(out, scenario)
        save_plan(plan, os.path.join(out_dir, "plan.json"), scenario)
        _print_plan(out, plan, scenario)
        if not plan.success:
            raise _Fail(EXIT_CHECK, f"plan failed, nothing flown: {plan.message}")
    return scenario, plan, missions_to_fly(scenario, plan, folder), out_dir


def _flight_bars(out: _Out, plan):
    bars = {v.sysid: out.bar(total=round(v.arrival_s), desc=f"flight UAV {v.sysid}", unit="s", position=i)
            for i, v in enumerate(plan.vehicles)}

    def progress(sysid, log):
        b = bars.get(sysid)
        if b is not None and log.samples:
            t0 = log.start_s if log.start_s is not None else log.samples[0][0]
            n = min(int(log.samples[-1][0] - t0), b.total)
            if n > b.n:
                b.n = n
                b.refresh()
    return bars, progress


def _print_replay(out: _Out, res) -> None:
    rows = [[s, len(res.tracks[s]), _f(res.arrivals.get(s), ".1f")] for s in res.tracks]
    out.print(_table(rows, ["UAV", "samples", "arrival s"]))
    if res.time_limit_s is not None:
        out.print(f"flown in {res.wall_s:.0f} s wall at a measured speed-up of {_f(res.speedup, '.1f')}x; "
                  f"time limit {res.time_limit_s:.0f} s of vehicle time (--time-limit-s)")
    if res.events:
        out.print(_replan_table(res.events))
    acts = [a for a in res.separation_actions if a.kind in ("speed", "hold", "layer")]
    if acts:
        out.print(f"separation monitor: {len(acts)} action(s) on predicted breaches, "
                  f"{sum(1 for a in acts if a.ok)} confirmed by the vehicles (lines above; --json: separation_actions)")
    for m in res.messages:
        out.print(m)
    for c in res.checks:
        out.print(c.line())


def _replan_table(events) -> str:
    """One row per threat event: what was re-planned or held, the re-plan's CPU, each swap's wall
    time and the reaction (known_s to every new mission active) in vehicle and wall seconds."""
    rows = []
    for e in events:
        swaps = ", ".join(f"UAV {w.sysid} {'ok' if w.ok else 'FAILED'} {w.wall_s:.2f} s" for w in e.swaps) or "-"
        held = ", ".join(map(str, sorted(e.holds))) or "-"
        rows.append([f"{e.known_s:g}", ", ".join(e.threats), ", ".join(map(str, e.replanned)) or "-", held,
                     f"{e.cpu_s:.2f}", swaps, _f(e.reaction_s, ".1f"), _f(e.reaction_wall_s, ".2f")])
    return "re-plans in flight:\n" + _table(rows, ["known s", "threat", "re-planned", "hold", "re-plan CPU s",
                                                  "swap (wall)", "reaction s", "reaction wall s"])


def _replay_doc(outcome) -> dict:
    d = {"uploads": _upload_doc(outcome.uploads), "ok": outcome.ok, "landed": list(outcome.landed),
         "joined": list(outcome.joined)}
    if outcome.result is not None:
        d["replay"] = outcome.result.to_dict()
    return d


def cmd_replay(args, out: _Out) -> int:
    if args.check_only:
        return _check_only(args, out)
    if args.input is None:
        raise _Fail(EXIT_INPUT, "give the SCENARIO, plan.json or folder to fly (or --check-only LOG.tlog)")
    if args.sitl_alias:  # the old name of --mock
        print(SITL_ALIAS_NOTE, file=sys.stderr, flush=True)
        args.mock = True
    if not args.mock and not args.connect:
        raise _Fail(EXIT_INPUT, "give --connect URL (vehicles or SITL) or --mock (mock vehicles in-process)")
    if args.mock and args.connect:
        raise _Fail(EXIT_INPUT, "give either --connect URL (vehicles or SITL) or --mock (mock vehicles "
                                "in-process), not both")
    key = _signing_key(args)
    if args.connect:  # the connection strings are checked before anything is planned or written
        for u in args.connect:
            check_url(u)
    try:
        scenario, plan, missions, out_dir = _replay_inputs(out, args)
    except MissionError as e:
        raise _Fail(EXIT_CHECK, f"mission check failed, nothing flown: {e}") from None
    if args.speedup is None:
        args.speedup = default_speedup(scenario, args.mock)
    try:
        with _recording(out, args, out_dir, "replay") as hooks, \
                guarded(out, args, [] if args.mock else args.connect, outlive=not args.mock) as stopping, \
                live_view(args, out, scenario, plan) as observer:  # with --view-keep-s, served after the report too
            outcome = _fly_replay(args, out, scenario, plan, missions, out_dir, key, hooks, stopping, observer)
            return _judge_replay(out, args, outcome, out_dir)
    except FlightStop as e:
        report_stop(out, e, lambda res: _print_stopped(out, res, out_dir))


def _fly_replay(args, out: _Out, scenario, plan, missions, out_dir, key, hooks, stopping, observer):
    """The limit check (over --connect), the upload and the flight, with one bar per vehicle."""
    conn = None
    if not args.mock:
        conn = connection_arg(args.connect, missions)
        _limit_step(out, args, conn, missions, scenario, key, hooks)
    bars, progress = _flight_bars(out, plan)
    tol = _tolerances(args)
    try:
        return upload_and_replay(scenario, plan, missions, out_dir, connection=conn, mock=args.mock,
                                 speedup=args.speedup, signing_key=key, tol=tol,
                                 upload_settings=UploadSettings(discover_timeout_s=args.timeout),
                                 flight_progress=progress, time_limit_s=args.time_limit_s,
                                 sitl_hint=_sitl_hint(args, scenario), hooks=hooks, stopping=stopping,
                                 pictures=not args.no_pictures, observer=observer,
                                 warn_margin_m=args.warn_margin_m,
                                 on_joined=lambda lines: [out.print(ln) for ln in lines],
                                 separation=monitor_settings(args), say=out.print)
    finally:
        for b in bars.values():
            b.close()


def monitor_settings(args) -> MonitorSettings | None:
    """The separation monitor's settings from ``--separation-*`` (None: no ``--separation-monitor``)."""
    if not args.separation_monitor:
        return None
    acts = set(args.separation_actions)
    return MonitorSettings(AvoidSettings(horizon_s=args.separation_horizon_s, margin_m=args.separation_margin_m,
                                         retime="retime" in acts, hold="hold" in acts, layer="layer" in acts))


def _print_stopped(out: _Out, res, out_dir) -> None:
    _print_replay(out, res)
    out.print(f"wrote {len(res.files)} files to {out_dir}/")


def _tolerances(args) -> Tolerances:
    return Tolerances(alt_m=args.alt_tolerance_m, separation_km=args.separation_tolerance_m / 1000.0,
                      spread_s=args.spread_tolerance_s, deviation_m=args.deviation_tolerance_m)


def _judge_replay(out: _Out, args, outcome, out_dir) -> int:
    out.doc.update(_replay_doc(outcome))
    for note in outcome.landed:  # copters still in the air from an earlier flight, brought home first
        out.print(note)
    _print_uploads(out, outcome.uploads)
    bad = _upload_failure(outcome.uploads, args.connect or (), outcome.heard, args.timeout)
    if bad:
        raise _Fail(EXIT_VEHICLE, f"upload failed, nothing flown: {bad}")
    return _judge_result(out, outcome.result, out_dir, "replay")


def _judge_result(out: _Out, res, out_dir, what: str) -> int:
    """Print a flight's tracks and checks; exit 1 when one failed."""
    _print_replay(out, res)
    out.print(f"wrote {len(res.files)} files to {out_dir}/")
    failed = [c for c in res.checks if not c.ok]
    if failed or res.messages:
        raise _Fail(EXIT_CHECK, f"{what} check failed: " + "; ".join(
            res.messages + [f"{c.name}: {c.detail}" for c in failed]))
    return EXIT_OK


def _check_only(args, out: _Out) -> int:
    """``gcs replay --check-only LOG.tlog [PLAN]``: the checks of a recorded flight."""
    out_dir = args.out or os.path.join(os.path.dirname(os.path.abspath(args.check_only)),
                                       _stem(args.check_only) + "_check")
    res = recorded_flight(args.check_only, args.input, out_dir, _tolerances(args), args.scenario,
                          pictures=not args.no_pictures)
    out.doc["replay"] = res.to_dict()
    return _judge_result(out, res, out_dir, "recorded flight")


def cmd_tracks(args, out: _Out) -> int:
    """``gcs tracks LOG.tlog [PLAN]``: the track CSVs and pictures of a recorded flight."""
    out_dir = args.out or os.path.join(os.path.dirname(os.path.abspath(args.tlog)), _stem(args.tlog))
    res = recorded_flight(args.tlog, args.plan, out_dir, scenario_path=args.scenario,
                          pictures=not args.no_pictures)
    rows = [[s, len(t), _f(float(t[0, 0]) if len(t) else None, ".1f"), _f(float(t[-1, 0]) if len(t) else None, ".1f"),
             _f(res.arrivals.get(s), ".1f")] for s, t in res.tracks.items()]
    out.print(_table(rows, ["UAV", "samples", "from s", "to s", "arrival s"]))
    out.print(f"wrote {len(res.files)} files to {out_dir}/")
    out.doc.update(ok=True, files=res.files, samples={str(s): len(t) for s, t in res.tracks.items()},
                   arrivals_s={str(s): a for s, a in res.arrivals.items()})
    return EXIT_OK


def _sitl_hint(args, scenario) -> str:
    """The ``gcs sitl`` command that boots this replay's vehicles at their missions' homes."""
    kinds = sorted({v.type for v in scenario.vehicles})
    kind = kinds[0] if len(kinds) == 1 else "plane"
    return f"gcs sitl {args.input} --vehicle {kind} --speedup {args.speedup:g}"


def cmd_sitl(args, out: _Out) -> int:
    """Start real ArduPilot SITL vehicles at the homes of a scenario's or plan's missions and run
    until Ctrl-C."""
    build, why = find_build(args.vehicle, args.sitl_dir)
    if build is None:
        raise _Fail(EXIT_INPUT, why)
    scenario, plan, _ = load_inputs(args.input, args.scenario)
    if plan is None:
        plan = _plan_step(out, scenario)
        if not plan.success:
            raise _Fail(EXIT_CHECK, f"plan failed, no home to start SITL at: {plan.message}")
    homes = plan_homes(plan, scenario)
    sysids = sorted(homes)
    with interrupt_on_stop_signals() as shield:
        return _run_sitl(args, out, homes, sysids, shield)


def _run_sitl(args, out: _Out, homes, sysids, shield) -> int:
    """Boot the SITL fleet at ``homes`` and run until a stop signal (``shield``: see
    :func:`gcs.cli.signals.interrupt_on_stop_signals`) or a vehicle exits."""
    try:
        fleet = SitlFleet(args.vehicle, sysids, homes=[homes[s] for s in sysids], speedup=args.speedup,
                          folder=args.sitl_dir).start()
    except SitlError as e:
        raise _Fail(EXIT_VEHICLE, str(e)) from None
    try:
        rows = [[v.sysid, args.vehicle, v.instance, f"{v.home[0]:.7f},{v.home[1]:.7f},{v.home[2]:.2f},{v.home[3]:.0f}",
                 v.url, v.serial_url(1)] for v in fleet.vehicles]
        out.doc.update(ok=True, vehicles=[{"sysid": r[0], "kind": r[1], "instance": r[2], "home": r[3],
                                           "url": r[4], "serial1": r[5]} for r in rows])
        out.print(_table(rows, ["UAV", "type", "-I", "home (--home)", "connect", "SERIAL1"]))
        connects = " ".join(f"--connect {v.url}" for v in fleet.vehicles)
        out.print(f"fly it with:  gcs replay {args.input} {connects} --speedup {args.speedup:g}")
        out.print(f"SITL {args.vehicle} x{len(sysids)} at {args.speedup:g}x running; Ctrl-C stops it")
        if out.json:
            print(json.dumps(out.doc), flush=True)
            out.json = False  # printed already; main() must not print it again
        dead = fleet.wait_until_one_exits()
        raise _Fail(EXIT_VEHICLE, f"SITL sysid {dead.sysid} exited (code {dead.proc.returncode}): "
                    + dead.log_tail(2).replace("\n", " | "))
    except KeyboardInterrupt:
        if not args.json:
            out.print("stopping SITL")
        return EXIT_OK
    finally:
        shield()  # a second Ctrl-C must not orphan a SITL
        fleet.stop()


def cmd_demo(args, out: _Out) -> int:
    if args.dynamic and args.scenario:
        raise _Fail(EXIT_INPUT, "give either --dynamic (missions/paper_scenario2_dynamic.toml) or --scenario FILE, not both")
    scenario_path = find_demo_scenario(args.scenario, dynamic=args.dynamic)
    t0 = time.monotonic()
    stage = {"bars": {}}

    def on_stage(name, **info):
        if name == "planned":
            _print_plan(out, info["plan"], info["scenario"])
        elif name == "exported":
            out.print(f"exported {len(info['files'])} mission files to {info['dir']}/")
        elif name == "uploaded":
            _print_uploads(out, info["reports"])
        elif name == "flying":
            bars, progress = _flight_bars(out, info["plan"])
            stage["bars"] = bars
            return progress
        elif name == "flown":
            for b in stage["bars"].values():
                b.close()
        return None

    try:
        with _recording(out, args, args.out, "demo") as hooks, guarded(out, args, outlive=False) as stopping:
            summary = run_demo(scenario_path, args.out, speedup=args.speedup,
                               plan_step=lambda sc: _plan_step(out, sc), on_stage=on_stage, hooks=hooks,
                               stopping=stopping)
    except FlightStop as e:
        for b in stage["bars"].values():
            b.close()
        report_stop(out, e, lambda res: _print_stopped(out, res, args.out))
    for r in (summary.get("replay") or {}).get("replans", []):
        swaps = ", ".join(f"UAV {w['sysid']} {'ok' if w['ok'] else 'FAILED'}" for w in r["swaps"]) or "nothing to swap"
        out.print(f"threat {', '.join(r['threats'])} known at {r['known_s']:g} s: {r['message']}; swaps: {swaps}; "
                  f"reaction {_f(r['reaction_s'], '.1f')} s ({_f(r['reaction_wall_s'], '.2f')} s wall)")
    out.doc.update(summary)
    if summary.get("replay"):
        for c in summary["replay"]["checks"]:
            out.print(Check(c["name"], c["ok"], c["value"] or math.nan, c["limit"] or math.nan, c["unit"],
                            c["detail"]).line())
    out.print(f"demo {'passed' if summary['ok'] else 'FAILED'} in {time.monotonic() - t0:.1f} s; "
              f"summary: {summary['summary_file']}; pictures: " + ", ".join(
                  os.path.relpath(p, args.out) for p in summary["pictures"]))
    if not summary["ok"]:
        raise _Fail(summary.get("exit_code", EXIT_CHECK), summary["error"])
    return EXIT_OK

"""The ``gcs`` command: plan, export, upload, download, clear, setup-signing, fly, replay, sitl, demo.

Each subcommand parses its arguments, calls library functions (``planner``, ``gcs.workflow``,
``gcs.link.uploader``, ``gcs.replay``, ``gcs.demo``) and turns their results into a printed table
(or, with ``--json``, one JSON document on stdout) and an exit code.  This is the only module
that does so.

Exit codes:

====  =====================================================================================
0     everything succeeded
1     a check failed: the plan failed, a mission broke a limit, a download did not match,
      a replayed track broke a check
2     bad input or usage: missing or malformed file, invalid scenario, wrong option
3     a vehicle problem: unreachable, upload rejected or failed, command refused
4     internal error (a bug: please report it with the message)
130   interrupted (Ctrl-C)
====  =====================================================================================

Every error is one line on stderr (``gcs <command>: error: ...``), never a traceback.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

EXIT_OK, EXIT_CHECK, EXIT_INPUT, EXIT_VEHICLE, EXIT_INTERNAL = 0, 1, 2, 3, 4


class _Fail(Exception):
    def __init__(self, code: int, message: str, prog: str | None = None):
        super().__init__(message)
        self.code = code
        self.prog = prog


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message):
        raise _Fail(EXIT_INPUT, f"{message} (see '{self.prog} --help')", prog=self.prog)


# ------------------------------------------------------------------------------------ output

class _Out:
    def __init__(self, args, command: str):
        self.json = bool(getattr(args, "json", False))
        self.quiet = bool(getattr(args, "quiet", False)) or self.json
        self.command = command
        self.doc: dict = {"command": command}

    def print(self, text: str = "") -> None:
        if not self.json:
            print(text, flush=True)

    def bar(self, **kw):
        from tqdm import tqdm

        mode = os.environ.get("GCS_PROGRESS", "auto")
        show = not self.quiet and mode != "never" and (mode == "always" or sys.stderr.isatty())
        return tqdm(file=sys.stderr, disable=not show, leave=True, dynamic_ncols=True, mininterval=0.2, **kw)


def _table(rows: list[list], header: list[str]) -> str:
    cells = [header] + [[str(c) for c in r] for r in rows]
    w = [max(len(r[i]) for r in cells) for i in range(len(header))]
    line = lambda r: "  ".join(c.rjust(w[i]) if i else c.ljust(w[i]) for i, c in enumerate(r))  # noqa: E731
    return "\n".join([line(cells[0]), "  ".join("-" * x for x in w)] + [line(r) for r in cells[1:]])


def _f(x, fmt=".2f", none="-"):
    return none if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def _num(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


# ------------------------------------------------------------------------------------ steps

def _plan_step(out: _Out, scenario):
    from .workflow import run_plan

    bar = out.bar(total=scenario.algorithm.iterations, desc=f"planning {scenario.name}", unit="it")
    last = [0]

    def cb(it, best):
        n = int(it) - last[0]
        if n > 0:
            bar.update(n)
            last[0] = int(it)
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


def _upload_step(out: _Out, connection, missions, signing_key, timeout_s):
    from .link.uploader import UploadSettings, upload_missions

    settings = UploadSettings(discover_timeout_s=timeout_s)
    bars = {}
    for i, (s, m) in enumerate(missions.items()):
        bars[s] = out.bar(total=len(m), desc=f"upload UAV {s}", unit="item", position=i)

    def progress(sysid, done, total):
        b = bars.get(sysid)
        if b is not None:
            b.total = total
            b.n = done
            b.refresh()

    try:
        return upload_missions(connection, missions, settings=settings, signing_key=signing_key,
                               progress=progress)
    finally:
        for b in bars.values():
            b.close()


def _upload_doc(reports) -> list[dict]:
    return [{"sysid": s, "result": r.result.value, "ok": r.ok, "verified": r.verified, "items": r.items,
             "retries": r.retries, "seconds": r.seconds, "opaque_id": r.opaque_id, "restored": r.restored,
             "holds": r.holds.value, "differences": list(r.differences),
             "message": r.message} for s, r in reports.items()]


def _print_uploads(out: _Out, reports) -> None:
    rows = [[s, r.result.value, "yes" if r.verified else "no", r.items, r.retries, f"{r.seconds:.2f}", r.holds.value,
             r.message] for s, r in reports.items()]
    out.print(_table(rows, ["UAV", "result", "verified", "items", "retries", "s", "vehicle holds", "message"]))


def _upload_failure(reports) -> str | None:
    bad = [r for r in reports.values() if not r.ok]
    if not bad:
        return None
    return "; ".join(f"UAV {r.sysid}: {r.result.value}: {r.message} [holds: {r.holds.value}]" for r in bad)


def _signing_key(args):
    from .link.connection import load_signing_key

    if getattr(args, "signing_key", None) is None:
        return None
    try:
        return load_signing_key(args.signing_key)
    except ValueError as e:
        raise _Fail(EXIT_INPUT, f"--signing-key: {e}") from None


def _sysids(args, connection, key) -> list[int]:
    from .flight.control import discover

    if args.sysid:
        out = []
        for part in args.sysid:
            for p in str(part).split(","):
                if not p.strip():
                    raise _Fail(EXIT_INPUT, f"--sysid: empty entry in {part!r} (give N[,N...], each 1..254)")
                if p.strip():
                    try:
                        v = int(p)
                    except ValueError:
                        raise _Fail(EXIT_INPUT, f"--sysid: not an integer: {p!r}") from None
                    if not 1 <= v <= 254:
                        raise _Fail(EXIT_INPUT, f"--sysid: {v} outside 1..254")
                    out.append(v)
        return sorted(set(out))
    found = discover(connection, timeout_s=args.timeout, signing_key=key)
    if not found:
        raise _Fail(EXIT_VEHICLE, f"no vehicle heard on {', '.join(args.connect)} within {args.timeout:g} s")
    return found


def _limit_step(out: _Out, args, connection, missions, scenario, key) -> None:
    """Read every vehicle's type and limits and refuse (exit 1, nothing uploaded) a mission it
    cannot fly as planned; ``--set-params`` writes the parameters instead, ``--no-limit-check``
    skips it (vehicles that do not answer parameters)."""
    if getattr(args, "no_limit_check", False):
        out.doc["limits"] = "skipped"
        out.print("vehicle limit check skipped (--no-limit-check)")
        return
    from .workflow import check_limits

    problems, infos = check_limits(connection, missions, scenario, set_params=args.set_params,
                                   signing_key=key, timeout_s=args.timeout)
    from .link.vehicle_limits import unchecked

    out.doc["limits"] = {"problems": [str(p) for p in problems],
                         "vehicles": {str(s): {"mav_type": i.mav_type, "autopilot": i.autopilot, "params": i.params,
                                               "unchecked": unchecked(i)} for s, i in infos.items()}}
    for s, i in infos.items():
        if unchecked(i):
            out.print(f"UAV {s}: {unchecked(i)}")
    if problems:
        for p in problems:
            out.print(str(p))
        raise _Fail(EXIT_CHECK, "check failed, nothing uploaded: " + "; ".join(str(p) for p in problems)
                    + " (--set-params writes the parameters a plan needs; --no-limit-check skips this check)")
    n = sum(1 for i in infos.values() if not unchecked(i))
    if n:
        out.print(f"vehicle limits fit the missions ({n} vehicle{'s' if n > 1 else ''} checked"
                  + (", parameters set" if args.set_params else "") + ")")


# ------------------------------------------------------------------------------------ commands

def cmd_plan(args, out: _Out) -> int:
    from .plots import plot_plan
    from .workflow import load_scenario, save_plan, with_overrides

    scenario = with_overrides(load_scenario(args.scenario), args.algorithm, args.seed)
    out_dir = args.out or os.path.join("out", _stem(args.scenario))
    plan = _plan_step(out, scenario)
    files = [save_plan(plan, os.path.join(out_dir, "plan.json"), scenario)]
    if plan.vehicles and not args.no_pictures:
        files += plot_plan(scenario, plan, out_dir)
    out.doc.update(_plan_doc(plan), files=files, ok=plan.success)
    _print_plan(out, plan, scenario)
    out.print(f"wrote {len(files)} files to {out_dir}/: " + ", ".join(os.path.basename(f) for f in files))
    if not plan.success:
        raise _Fail(EXIT_CHECK, f"plan failed: {plan.message}")
    return EXIT_OK


def cmd_export(args, out: _Out) -> int:
    from .workflow import export, load_inputs, parse_formats

    formats = parse_formats(args.format)
    scenario, plan, _ = load_inputs(args.input, args.scenario)
    if plan is None:
        plan = _plan_step(out, scenario)
        if not plan.success:
            raise _Fail(EXIT_CHECK, f"plan failed: {plan.message}")
    missions, files = export(plan, scenario, args.out, formats)
    out.doc.update(ok=True, files=files, items={str(s): len(m) for s, m in missions.items()})
    out.print(_table([[s, len(m)] for s, m in missions.items()], ["UAV", "items"]))
    out.print(f"wrote {len(files)} files to {args.out}/: " + ", ".join(os.path.basename(f) for f in files))
    return EXIT_OK


def cmd_upload(args, out: _Out) -> int:
    from .workflow import connection_arg, load_missions

    from .workflow import scenario_of

    missions = load_missions(args.files)
    key = _signing_key(args)
    conn = connection_arg(args.connect, missions)
    _limit_step(out, args, conn, missions, scenario_of(args.files), key)
    reports = _upload_step(out, conn, missions, key, args.timeout)
    out.doc.update(ok=all(r.ok for r in reports.values()), vehicles=_upload_doc(reports))
    _print_uploads(out, reports)
    bad = _upload_failure(reports)
    if bad:
        raise _Fail(EXIT_VEHICLE, f"upload failed: {bad}")
    return EXIT_OK


def _vehicle_links(args):
    """(signing key, sysids, connection or one per vehicle) for download / clear: the --connect
    strings checked, the vehicles given by --sysid or heard within --timeout."""
    from .workflow import check_url, connection_arg

    key = _signing_key(args)
    urls = [check_url(u) for u in args.connect]
    sysids = _sysids(args, urls if len(urls) > 1 else urls[0], key)
    return key, sysids, connection_arg(args.connect, sysids)


def cmd_download(args, out: _Out) -> int:
    from .mission.items import Mission
    from .link.uploader import UploadSettings, download_mission
    from .mission.waypoints import write_waypoints

    key, sysids, conn = _vehicle_links(args)
    settings = UploadSettings(discover_timeout_s=args.timeout)
    rows, docs, files, bad = [], [], [], []
    os.makedirs(args.out, exist_ok=True)
    for i, s in enumerate(sysids):
        c = conn if isinstance(conn, str) else conn[i]
        bar = out.bar(total=None, desc=f"download UAV {s}", unit="item")
        try:
            r = download_mission(c, s, settings=settings, signing_key=key)
        finally:
            bar.close()
        path = None
        if r.result.ok:
            path = os.path.join(args.out, f"uav{s}.waypoints")
            # A cleared ArduPilot reports 0 items: the file still gets its home line (item 0),
            # so Mission Planner / mavwp read it.
            items = tuple(r.items) or ((r.home,) if r.home is not None else ())
            write_waypoints(Mission(s, items), path)
            files.append(path)
        else:
            bad.append(f"UAV {s}: {r.result.value}: {r.message}")
        rows.append([s, r.result.value, len(r.items), r.retries, f"{r.seconds:.2f}", path or "-", r.message])
        docs.append({"sysid": s, "result": r.result.value, "items": len(r.items), "retries": r.retries,
                     "seconds": r.seconds, "opaque_id": r.opaque_id, "file": path, "message": r.message,
                     "home_line": bool(r.items) or r.home is not None})
    out.doc.update(ok=not bad, vehicles=docs, files=files)
    out.print(_table(rows, ["UAV", "result", "items", "retries", "s", "file", "message"]))
    if bad:
        raise _Fail(EXIT_VEHICLE, "download failed: " + "; ".join(bad))
    return EXIT_OK


def cmd_clear(args, out: _Out) -> int:
    from .link.uploader import UploadSettings, clear_mission

    key, sysids, conn = _vehicle_links(args)
    settings = UploadSettings(discover_timeout_s=args.timeout)
    return _each_vehicle(out, "clear", sysids, conn,
                         lambda c, s: clear_mission(c, s, settings=settings, signing_key=key))


def _each_vehicle(out: _Out, what: str, sysids, conn, op) -> int:
    """Run ``op(connection, sysid)`` (an OperationReport) for each vehicle in turn; print the table
    and fail with every vehicle's reason (exit 3) when any did not succeed."""
    rows, docs, bad = [], [], []
    for i, s in enumerate(sysids):
        r = op(conn if isinstance(conn, str) else conn[i], s)
        if not r.result.ok:
            bad.append(f"UAV {s}: {r.result.value}: {r.message}")
        rows.append([s, r.result.value, r.retries, f"{r.seconds:.2f}", r.message])
        docs.append({"sysid": s, "result": r.result.value, "retries": r.retries, "seconds": r.seconds,
                     "message": r.message})
    out.doc.update(ok=not bad, vehicles=docs)
    out.print(_table(rows, ["UAV", "result", "retries", "s", "message"]))
    if bad:
        raise _Fail(EXIT_VEHICLE, f"{what} failed: " + "; ".join(bad))
    return EXIT_OK


def cmd_setup_signing(args, out: _Out) -> int:
    from .link.connection import load_signing_key
    from .link.signing_setup import setup_signing_on_vehicle
    from .link.uploader import UploadSettings
    from .workflow import check_url, connection_arg

    new_key = _signing_key(args)
    if new_key is None:
        raise _Fail(EXIT_INPUT, "--signing-key: give the key to install (64 hex digits or a file)")
    try:
        current = load_signing_key(args.current_key) if args.current_key else None
    except ValueError as e:
        raise _Fail(EXIT_INPUT, f"--current-key: {e}") from None
    urls = [check_url(u) for u in args.connect]
    sysids = _sysids(args, urls if len(urls) > 1 else urls[0], current)
    conn = connection_arg(args.connect, sysids)
    settings = UploadSettings(discover_timeout_s=args.timeout)
    return _each_vehicle(out, "setup-signing", sysids, conn,
                         lambda c, s: setup_signing_on_vehicle(c, s, new_key, signing_key=current,
                                                               settings=settings))


def cmd_fly(args, out: _Out) -> int:
    from .workflow import connection_arg, export, load_scenario, save_plan, with_overrides

    key = _signing_key(args)
    scenario = with_overrides(load_scenario(args.scenario), args.algorithm, args.seed)
    conn = connection_arg(args.connect, [v.sysid for v in scenario.vehicles])
    out_dir = args.out or os.path.join("out", _stem(args.scenario))
    plan = _plan_step(out, scenario)
    files = [save_plan(plan, os.path.join(out_dir, "plan.json"), scenario)]
    out.doc.update(plan=_plan_doc(plan), files=files, ok=False)
    _print_plan(out, plan, scenario)
    if not plan.success:
        raise _Fail(EXIT_CHECK, f"plan failed, nothing uploaded: {plan.message}")
    from .mission.build import MissionError

    try:
        missions, written = export(plan, scenario, out_dir, ("waypoints", "plan", "geojson"))
    except MissionError as e:
        raise _Fail(EXIT_CHECK, f"mission check failed, nothing uploaded: {e}") from None
    files += written
    out.print(f"wrote {len(files)} files to {out_dir}/")
    _limit_step(out, args, conn, missions, scenario, key)
    reports = _upload_step(out, conn, missions, key, args.timeout)
    out.doc.update(ok=all(r.ok for r in reports.values()), vehicles=_upload_doc(reports), files=files)
    _print_uploads(out, reports)
    bad = _upload_failure(reports)
    if bad:
        raise _Fail(EXIT_VEHICLE, f"upload failed: {bad}")
    return EXIT_OK


def _replay_inputs(out: _Out, args):
    """(scenario, plan, missions, out_dir) for replay: a scenario is planned and built, a plan.json
    built, a folder's own mission files used as they are (what would be flown)."""
    from .mission.build import build_missions
    from .workflow import load_inputs, load_missions, save_plan

    scenario, plan, folder = load_inputs(args.input, args.scenario)
    out_dir = args.out or (folder if folder else os.path.join("out", _stem(args.input)))
    if plan is None:
        plan = _plan_step(out, scenario)
        save_plan(plan, os.path.join(out_dir, "plan.json"), scenario)
        _print_plan(out, plan, scenario)
        if not plan.success:
            raise _Fail(EXIT_CHECK, f"plan failed, nothing flown: {plan.message}")
    missions = None
    if folder:
        from .workflow import mission_files

        try:
            mission_files([folder])
            missions = load_missions([folder])
        except Exception as e:  # no mission files: build them from the plan
            from .workflow import InputError

            if not isinstance(e, InputError) or "has no" not in str(e):
                raise
    if missions is None:
        missions = build_missions(plan, scenario)
    want = {v.sysid for v in plan.vehicles}
    if set(missions) != want:
        raise _Fail(EXIT_INPUT, f"mission files are for UAV {sorted(missions)} but the plan has UAV {sorted(want)}")
    return scenario, plan, missions, out_dir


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


def _print_replay(out: _Out, outcome) -> None:
    res = outcome.result
    rows = [[s, len(res.tracks[s]), _f(res.arrivals.get(s), ".1f")] for s in res.tracks]
    out.print(_table(rows, ["UAV", "samples", "arrival s"]))
    if res.time_limit_s is not None:
        out.print(f"flown in {res.wall_s:.0f} s wall at a measured speed-up of {_f(res.speedup, '.1f')}x; "
                  f"time limit {res.time_limit_s:.0f} s of vehicle time (--time-limit-s)")
    for m in res.messages:
        out.print(m)
    for c in res.checks:
        out.print(c.line())


def _replay_doc(outcome) -> dict:
    d = {"uploads": _upload_doc(outcome.uploads), "ok": outcome.ok}
    if outcome.result is not None:
        d["replay"] = outcome.result.to_dict()
    return d


def cmd_replay(args, out: _Out) -> int:
    from .mission.build import MissionError
    from .replay import Tolerances, upload_and_replay
    from .link.uploader import UploadSettings

    if not args.sitl and not args.connect:
        raise _Fail(EXIT_INPUT, "give --connect URL (vehicles or SITL) or --sitl (mock vehicles in-process)")
    if args.sitl and args.connect:
        raise _Fail(EXIT_INPUT, "give either --connect URL (vehicles or SITL) or --sitl (mock vehicles "
                                "in-process), not both")
    key = _signing_key(args)
    try:
        scenario, plan, missions, out_dir = _replay_inputs(out, args)
    except MissionError as e:
        raise _Fail(EXIT_CHECK, f"mission check failed, nothing flown: {e}") from None
    conn = None
    if not args.sitl:
        from .workflow import connection_arg

        conn = connection_arg(args.connect, missions)
        _limit_step(out, args, conn, missions, scenario, key)
    bars, progress = _flight_bars(out, plan)
    tol = Tolerances(alt_m=args.alt_tolerance_m, separation_km=args.separation_tolerance_m / 1000.0,
                     spread_s=args.spread_tolerance_s, deviation_m=args.deviation_tolerance_m)
    try:
        outcome = upload_and_replay(scenario, plan, missions, out_dir, connection=conn, sitl=args.sitl,
                                    speedup=args.speedup, signing_key=key, tol=tol,
                                    upload_settings=UploadSettings(discover_timeout_s=args.timeout),
                                    flight_progress=progress, time_limit_s=args.time_limit_s,
                                    sitl_hint=_sitl_hint(args, scenario))
    finally:
        for b in bars.values():
            b.close()
    out.doc.update(_replay_doc(outcome))
    _print_uploads(out, outcome.uploads)
    bad = _upload_failure(outcome.uploads)
    if bad:
        raise _Fail(EXIT_VEHICLE, f"upload failed, nothing flown: {bad}")
    _print_replay(out, outcome)
    out.print(f"wrote {len(outcome.result.files)} files to {out_dir}/")
    failed = [c for c in outcome.result.checks if not c.ok]
    if failed or outcome.result.messages:
        raise _Fail(EXIT_CHECK, "replay check failed: " + "; ".join(
            outcome.result.messages + [f"{c.name}: {c.detail}" for c in failed]))
    return EXIT_OK


def _sitl_hint(args, scenario) -> str:
    """The ``gcs sitl`` command that boots this replay's vehicles at their missions' homes."""
    kinds = sorted({v.type for v in scenario.vehicles})
    kind = kinds[0] if len(kinds) == 1 else "plane"
    return f"gcs sitl {args.input} --vehicle {kind} --speedup {args.speedup:g}"


def cmd_sitl(args, out: _Out) -> int:
    """Start real ArduPilot SITL vehicles at the homes of a scenario's or plan's missions and run
    until Ctrl-C."""
    from .sitl import SitlError, SitlFleet, find_build, plan_homes
    from .workflow import load_inputs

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
        while all(v.alive() for v in fleet.vehicles):
            time.sleep(0.5)
        dead = [v for v in fleet.vehicles if not v.alive()]
        raise _Fail(EXIT_VEHICLE, f"SITL sysid {dead[0].sysid} exited (code {dead[0].proc.returncode}): "
                    + dead[0].log_tail(2).replace("\n", " | "))
    except KeyboardInterrupt:
        if not args.json:
            out.print("stopping SITL")
        return EXIT_OK
    finally:
        fleet.stop()


def cmd_demo(args, out: _Out) -> int:
    from .demo import find_demo_scenario, run_demo

    scenario_path = find_demo_scenario(args.scenario)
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

    summary = run_demo(scenario_path, args.out, speedup=args.speedup,
                       plan_step=lambda sc: _plan_step(out, sc), on_stage=on_stage)
    out.doc.update(summary)
    if summary.get("replay"):
        from .replay import Check

        for c in summary["replay"]["checks"]:
            out.print(Check(c["name"], c["ok"], c["value"] or math.nan, c["limit"] or math.nan, c["unit"],
                            c["detail"]).line())
    out.print(f"demo {'passed' if summary['ok'] else 'FAILED'} in {time.monotonic() - t0:.1f} s; "
              f"summary: {summary['summary_file']}; pictures: " + ", ".join(
                  os.path.relpath(p, args.out) for p in summary["pictures"]))
    if not summary["ok"]:
        raise _Fail(summary.get("exit_code", EXIT_CHECK), summary["error"])
    return EXIT_OK


def _stem(path) -> str:
    base = os.path.basename(os.path.normpath(str(path)))
    return os.path.splitext(base)[0] or "out"


# ------------------------------------------------------------------------------------ parser

def _number(low: float, high: float = math.inf, *, low_open: bool = False):
    """An argparse type: a finite float in [low, high] (``low_open``: low excluded)."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        ok = math.isfinite(v) and (v > low if low_open else v >= low) and v <= high
        if not ok:
            rng = f"{'>' if low_open else '>='} {low:g}" + (f" and <= {high:g}" if math.isfinite(high) else "")
            raise argparse.ArgumentTypeError(f"must be a finite number {rng}, got {text}")
        return v
    return parse


def _seed(text: str) -> int:
    """An argparse type: a seed in 0 .. 2**63 - 1 (what plan.json and numpy keep)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 0 <= v < 2**63:
        raise argparse.ArgumentTypeError(f"must be in 0 .. 2**63 - 1, got {text}")
    return v


_POSITIVE = _number(0.0, low_open=True)
_NONNEG = _number(0.0)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gcs", description="Plan cooperative multi-UAV paths (MMACO-DE), export, upload and replay "
                "MAVLink missions.", epilog="exit codes: 0 ok, 1 a check failed, 2 bad input, "
                "3 vehicle unreachable or upload failed, 4 internal error")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def common(sp):
        sp.add_argument("--json", action="store_true", help="machine-readable result on stdout")
        sp.add_argument("-q", "--quiet", action="store_true", help="no progress bars")

    def planning(sp):
        sp.add_argument("--algorithm", choices=("mmaco-de", "mmaco", "aco"), help="override [algorithm] name")
        sp.add_argument("--seed", type=_seed, help="override [algorithm] seed (0 .. 2**63 - 1)")

    def link(sp, required=True):
        sp.add_argument("--connect", action="append", required=required, metavar="URL",
                        help="pymavlink connection string (udpout:HOST:PORT, tcp:HOST:PORT, /dev/ttyUSB0,57600...);"
                             " repeat for one per vehicle, in sysid order")
        sp.add_argument("--signing-key", metavar="HEX|FILE", help="MAVLink 2 signing key: 64 hex digits or a file")
        sp.add_argument("--timeout", type=_POSITIVE, default=5.0, metavar="S",
                        help="seconds to wait for each vehicle's heartbeat (default 5)")

    def limits(sp):
        g = sp.add_mutually_exclusive_group()
        g.add_argument("--set-params", action="store_true",
                       help="write the vehicle parameters the missions need (WPNAV_SPEED_UP, ANGLE_MAX, "
                            "AIRSPEED_MAX, ROLL_LIMIT_DEG, TECS_CLMB_MAX...) instead of refusing them")
        g.add_argument("--no-limit-check", action="store_true",
                       help="upload without reading the vehicles' type and limits (vehicles that do not "
                            "answer parameters)")

    sp = sub.add_parser("plan", help="plan a scenario: table, plan.json and pictures")
    sp.add_argument("scenario", metavar="SCENARIO", help="scenario .toml")
    sp.add_argument("--out", metavar="DIR", help="output folder (default out/<scenario name>)")
    sp.add_argument("--no-pictures", action="store_true", help="skip the PNG pictures")
    planning(sp)
    common(sp)
    sp.set_defaults(func=cmd_plan)

    sp = sub.add_parser("export", help="write .waypoints, .plan and GeoJSON files")
    sp.add_argument("input", metavar="SCENARIO|plan.json|DIR")
    sp.add_argument("--format", default="waypoints,plan,geojson", help="comma-separated: waypoints,plan,geojson")
    sp.add_argument("--out", required=True, metavar="DIR")
    sp.add_argument("--scenario", metavar="FILE", help="scenario of a plan.json (default: the one recorded in it)")
    common(sp)
    sp.set_defaults(func=cmd_export)

    sp = sub.add_parser("upload", help="upload mission files, verified by download")
    sp.add_argument("files", nargs="+", metavar="FILES|DIR", help="uav<sysid>.waypoints / .plan files or a folder")
    link(sp)
    limits(sp)
    common(sp)
    sp.set_defaults(func=cmd_upload)

    for name, func, helptext in (("download", cmd_download, "download missions to uav<sysid>.waypoints"),
                                 ("clear", cmd_clear, "clear the vehicles' missions")):
        sp = sub.add_parser(name, help=helptext)
        sp.add_argument("--sysid", action="append", metavar="N[,N...]",
                        help="vehicle system ids (default: every vehicle heard within --timeout)")
        if name == "download":
            sp.add_argument("--out", default=".", metavar="DIR", help="folder for the files (default .)")
        link(sp)
        common(sp)
        sp.set_defaults(func=func)

    sp = sub.add_parser("setup-signing", help="install a MAVLink 2 signing key on vehicles (SETUP_SIGNING)",
                        description="Send SETUP_SIGNING with --signing-key to each vehicle and confirm it by a "
                        "HEARTBEAT signed with that key.  Send it on a port that accepts unsigned traffic "
                        "(ArduPilot's SERIAL0), or give the key the port needs now with --current-key.")
    sp.add_argument("--sysid", action="append", metavar="N[,N...]",
                    help="vehicle system ids (default: every vehicle heard within --timeout)")
    sp.add_argument("--current-key", metavar="HEX|FILE", help="key to talk with now (default: unsigned)")
    link(sp)
    common(sp)
    sp.set_defaults(func=cmd_setup_signing)

    sp = sub.add_parser("fly", help="plan, check, export and upload to every vehicle in one step")
    sp.add_argument("scenario", metavar="SCENARIO")
    sp.add_argument("--out", metavar="DIR", help="output folder (default out/<scenario name>)")
    planning(sp)
    link(sp)
    limits(sp)
    common(sp)
    sp.set_defaults(func=cmd_fly)

    sp = sub.add_parser("replay", help="upload, fly and check the flown tracks (SITL or mock vehicles)")
    sp.add_argument("input", metavar="SCENARIO|plan.json|DIR",
                    help="a folder's own uav<sysid>.waypoints are flown as they are")
    sp.add_argument("--sitl", action="store_true", help="fly on mock vehicles started in-process")
    sp.add_argument("--speedup", type=_number(0.0, 1e5, low_open=True), default=100.0,
                    help="simulated seconds per wall second (mock: its speed; SITL: sets the timeouts); default 100")
    sp.add_argument("--out", metavar="DIR", help="output folder (default: DIR itself, or out/<name>)")
    sp.add_argument("--scenario", metavar="FILE", help="scenario of a plan.json (default: the one recorded in it)")
    sp.add_argument("--alt-tolerance-m", type=_NONNEG, default=10.0, help="slack of clearance and z_max (default 10)")
    sp.add_argument("--separation-tolerance-m", type=_NONNEG, default=25.0, help="slack under d_ss(t) (default 25)")
    sp.add_argument("--spread-tolerance-s", type=_NONNEG, default=15.0,
                    help="arrival spread allowed beyond the plan's (default 15)")
    sp.add_argument("--deviation-tolerance-m", type=_NONNEG, default=60.0,
                    help="distance from the planned path allowed beyond the acceptance radius (default 60)")
    sp.add_argument("--time-limit-s", type=_POSITIVE, metavar="S",
                    help="simulated (vehicle) seconds each vehicle may take from its start to its goal "
                         "(default: 1.5 x (the plan's duration + take-off climb) + 120, extended for a slower "
                         "vehicle still making progress); the wall-clock bound is it / the measured speed-up")
    link(sp, required=False)
    limits(sp)
    common(sp)
    sp.set_defaults(func=cmd_replay)

    sp = sub.add_parser("sitl", help="start real ArduPilot SITL vehicles at a scenario's or plan's homes "
                        "(until Ctrl-C) and print the replay command")
    sp.add_argument("input", metavar="SCENARIO|plan.json|DIR")
    sp.add_argument("--vehicle", choices=("copter", "plane"), default="plane", help="default plane")
    sp.add_argument("--speedup", type=_number(0.0, 1000.0, low_open=True), default=10.0,
                    help="SITL --speedup (default 10)")
    sp.add_argument("--sitl-dir", metavar="DIR",
                    help="folder with arducopter / arduplane and copter.parm / plane.parm "
                         "(default $ARDUPILOT_SITL_DIR, else ../shared/ardupilot)")
    sp.add_argument("--scenario", metavar="FILE", help="scenario of a plan.json (default: the one recorded in it)")
    common(sp)
    sp.set_defaults(func=cmd_sitl)

    sp = sub.add_parser("demo", help="the whole job on mock vehicles: paper scenario 2 planned, exported, "
                        "uploaded, verified, replayed and checked")
    sp.add_argument("--out", default=os.path.join("out", "demo"), metavar="DIR", help="default out/demo")
    sp.add_argument("--speedup", type=_number(0.0, 1e5, low_open=True), default=200.0,
                    help="mock flight speed-up (default 200)")
    sp.add_argument("--scenario", metavar="FILE", help="another scenario than missions/paper_scenario2.toml")
    common(sp)
    sp.set_defaults(func=cmd_demo)
    return p


def _classify(e: BaseException) -> tuple[int, str] | None:
    """Exit code and message of a library error, None for an unexpected one."""
    from planner import ScenarioError

    from .flight.control import ControlError
    from .mission.build import MissionError
    from .mission.waypoints import WaypointsFileError
    from .workflow import InputError

    if isinstance(e, _Fail):
        return e.code, str(e)
    if isinstance(e, (ScenarioError, InputError, WaypointsFileError)):
        return EXIT_INPUT, str(e)
    if isinstance(e, MissionError):
        return EXIT_CHECK, f"mission check failed: {e}"
    if isinstance(e, ControlError):
        return EXIT_VEHICLE, str(e)
    if isinstance(e, ModuleNotFoundError) and e.name == "serial":
        return EXIT_VEHICLE, "serial links need the pyserial package (pip install pyserial)"
    if isinstance(e, (ConnectionError, TimeoutError)):
        return EXIT_VEHICLE, f"connection failed: {e}"
    if isinstance(e, FileNotFoundError):
        return EXIT_INPUT, f"{e.filename}: no such file"
    if isinstance(e, PermissionError):
        return EXIT_INPUT, f"{e.filename}: permission denied"
    if isinstance(e, OSError):
        return EXIT_VEHICLE, f"connection or file error: {e.strerror or e}"
    if isinstance(e, ValueError):  # library argument checks (e.g. connections vs vehicles)
        return EXIT_INPUT, str(e)
    return None


def _metres(km):
    """km -> m for display; None when not finite; float noise under 1 mm shows as 0, not -0."""
    if km is None or not math.isfinite(km):
        return None
    m = 1000.0 * km
    return 0.0 if abs(m) < 1e-3 else m


def main(argv=None) -> int:
    """Run the ``gcs`` command; returns the exit code (see the module docstring)."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    command = "gcs"
    args = None
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_INPUT
        command = f"gcs {args.command}"
        out = _Out(args, args.command)
        code = args.func(args, out)
        if out.json:
            out.doc.setdefault("ok", code == EXIT_OK)
            out.doc["exit_code"] = code
            print(json.dumps(out.doc, default=_json_default), flush=True)
        return code
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return 130
    except SystemExit as e:  # argparse --help / --version
        return int(e.code or 0) if isinstance(e.code, int) or e.code is None else EXIT_INPUT
    except BaseException as e:  # noqa: BLE001 - the one place that turns errors into exit codes
        got = _classify(e)
        if got is None:
            if os.environ.get("GCS_DEBUG"):
                raise
            got = (EXIT_INTERNAL, f"internal error: {type(e).__name__}: {e} (GCS_DEBUG=1 shows the traceback)")
        code, msg = got
        if isinstance(e, _Fail) and e.prog:
            command = e.prog
        msg = " ".join(str(msg).split())  # one line
        # --json is one document on stdout whatever failed, the arguments themselves included
        wants_json = getattr(args, "json", False) if args is not None else "--json" in argv
        if wants_json:
            name = getattr(args, "command", None) if args is not None else next(
                (a for a in argv if not a.startswith("-")), None)
            doc = {"command": name, "ok": False, "exit_code": code, "error": msg}
            if "out" in locals():
                doc = {**out.doc, **doc}
            print(json.dumps(doc, default=_json_default), flush=True)
        print(f"{command}: error: {msg}", file=sys.stderr, flush=True)
        return code


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


if __name__ == "__main__":
    sys.exit(main())

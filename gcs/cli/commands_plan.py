"""``gcs plan``, ``gcs export`` and ``gcs fly``: the commands that plan (``fly`` then uploads)."""
from __future__ import annotations

import os

from ..app.export import export, parse_formats
from ..app.inputs import load_inputs, load_scenario
from ..app.joining import joined_in_flight
from ..app.planning import save_plan, save_plan_and_pictures, with_overrides
from ..app.vehicles import connection_arg, open_vehicles
from ..mission.build import MissionError
from .commands_view import watch_uploaded
from .output import EXIT_CHECK, EXIT_OK, EXIT_VEHICLE, _Fail, _Out, _table
from .plan_steps import _plan_doc, _plan_step, _print_plan, _stem
from .stops import upload_stops
from .steps import _limit_step, _print_uploads, _recording, _signing_key, _upload_doc, _upload_failure, _upload_step


def cmd_plan(args, out: _Out) -> int:
    scenario = with_overrides(load_scenario(args.scenario), args.algorithm, args.seed)
    out_dir = args.out or os.path.join("out", _stem(args.scenario))
    plan = _plan_step(out, scenario)
    files = save_plan_and_pictures(plan, scenario, out_dir, pictures=not args.no_pictures)
    out.doc.update(_plan_doc(plan), files=files, ok=plan.success)
    _print_plan(out, plan, scenario)
    out.print(f"wrote {len(files)} files to {out_dir}/: " + ", ".join(os.path.basename(f) for f in files))
    if not plan.success:
        raise _Fail(EXIT_CHECK, f"plan failed: {plan.message}")
    return EXIT_OK


def cmd_export(args, out: _Out) -> int:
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


def cmd_fly(args, out: _Out) -> int:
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
    try:
        missions, written = export(plan, scenario, out_dir, ("waypoints", "plan", "geojson"))
    except MissionError as e:
        raise _Fail(EXIT_CHECK, f"mission check failed, nothing uploaded: {e}") from None
    files += written
    out.print(f"wrote {len(files)} files to {out_dir}/")
    with _recording(out, args, out_dir, "fly") as hooks, \
            open_vehicles(conn, missions, signing_key=key, hooks=hooks) as session:  # one socket for every step
        with upload_stops(out, session, missions):
            _limit_step(out, args, session, missions, scenario, key)
            joins = joined_in_flight(session, missions)  # flying the plan already: left as they are
            for j in joins.values():
                out.print(j.upload_line())
            to_upload = {s: m for s, m in missions.items() if s not in joins}
            reports = _upload_step(out, session, to_upload, key, args.timeout) if to_upload else {}
        out.doc.update(ok=all(r.ok for r in reports.values()), vehicles=_upload_doc(reports), files=files)
        _print_uploads(out, reports)
        bad = _upload_failure(reports, args.connect, session.heard, args.timeout)
        if bad:
            raise _Fail(EXIT_VEHICLE, f"upload failed: {bad}")
        watch_uploaded(args, out, session, scenario, plan, missions)
    return EXIT_OK

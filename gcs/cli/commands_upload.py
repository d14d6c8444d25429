"""``gcs upload``: mission files (or a folder of them) to their vehicles, each verified by download,
after the vehicles' limits are checked against them (matplotlib is never loaded)."""
from __future__ import annotations

from ..app.missions import load_missions, plan_file_in
from ..app.vehicles import connection_arg, open_vehicles
from .output import EXIT_OK, EXIT_VEHICLE, _Fail, _Out
from .steps import _limit_step, _print_uploads, _signing_key, _upload_doc, _upload_failure, _upload_step


def cmd_upload(args, out: _Out) -> int:
    missions = load_missions(args.files)
    notes = [n for m in missions.values() for n in m.notes]
    for n in notes:  # what reading a file changed (a renumbered gap): said before anything is sent
        out.print(f"note: {n}")
    if notes:
        out.doc["notes"] = notes
    key = _signing_key(args)
    conn = connection_arg(args.connect, missions)
    scenario = None
    if plan_file_in(args.files):
        # the planner (scipy: about 0.6 s to load) only for a folder with a plan.json: its scenario
        # gives the vehicle types, and the plan is checked against it before anything is sent
        from ..app.inputs import scenario_of

        scenario = scenario_of(args.files)
    with open_vehicles(conn, missions, signing_key=key) as session:  # one socket for both steps
        _limit_step(out, args, session, missions, scenario, key)
        reports = _upload_step(out, session, missions, key, args.timeout)
    out.doc.update(ok=all(r.ok for r in reports.values()), vehicles=_upload_doc(reports))
    _print_uploads(out, reports)
    bad = _upload_failure(reports)
    if bad:
        raise _Fail(EXIT_VEHICLE, f"upload failed: {bad}")
    return EXIT_OK

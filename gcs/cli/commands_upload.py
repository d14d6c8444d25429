"""``gcs upload``: mission files (or a folder of them) to their vehicles, each verified by download,
after the vehicles' limits are checked against them, then their fences (switched on) and rally
points (matplotlib is never loaded)."""
from __future__ import annotations

from ..app.fences import FenceSetting, check_fence_params, fences_for, rally_for, switch_fences
from ..app.missions import load_fences, load_missions, load_rally, plan_file_in
from ..app.vehicles import connection_arg, open_vehicles
from .output import EXIT_CHECK, EXIT_OK, EXIT_VEHICLE, _Fail, _Out
from .stops import upload_guard
from .steps import _limit_step, _print_uploads, _recording, _signing_key, _upload_doc, _upload_failure, _upload_step


def cmd_upload(args, out: _Out) -> int:
    missions = load_missions(args.files)
    notes = [n for m in missions.values() for n in m.notes]
    for n in notes:  # what reading a file changed (a renumbered gap): said before anything is sent
        out.print(f"note: {n}")
    if notes:
        out.doc["notes"] = notes
    key = _signing_key(args)
    conn = connection_arg(args.connect, missions)
    scenario = plan = None
    if plan_file_in(args.files):
        # the planner (scipy: about 0.6 s to load) only for a folder with a plan.json: its scenario
        # gives the vehicle types, the no-fly zones and the rally points, and the plan is checked
        # against it before anything is sent
        from ..app.inputs import plan_inputs_of

        scenario, plan = plan_inputs_of(args.files)
    # the fences: a .plan's own geoFence, else the no-fly zones of the folder's scenario; rally
    # points likewise
    fences = (load_fences(args.files) or fences_for(scenario, plan, missions)) if args.fence else {}
    rally = (load_rally(args.files) or rally_for(scenario, missions)) if args.rally else {}
    for n in sorted({n for f in fences.values() for n in f.notes}):
        out.print(f"note: {n}")
    with _recording(out, args, None, "upload") as hooks, upload_guard(out), \
            open_vehicles(conn, missions, signing_key=key, hooks=hooks) as session:  # one socket for every step
        _limit_step(out, args, session, missions, scenario, key)
        done = _board_step(out, args, session, (missions, fences, rally), key)
    reports, freports, rreports, states = done
    out.doc.update(ok=all(r.ok for r in (*reports.values(), *freports.values(), *rreports.values())),
                   vehicles=_upload_doc(reports))
    _print_uploads(out, reports)
    for name, title, reps in (("fences", "fences (no-fly zones as exclusion circles):", freports),
                              ("rally", "rally points:", rreports)):
        if reps:
            out.doc[name] = _upload_doc(reps)
            out.print(title)
            _print_uploads(out, reps)
    bad = _upload_failure(reports, args.connect, session.heard, args.timeout) or (
        _upload_failure(freports) and f"fence: {_upload_failure(freports)}") or (
        _upload_failure(rreports) and f"rally points: {_upload_failure(rreports)}")
    if freports and not _upload_failure(freports):
        bad = _print_fence_params(out, states) or bad
    if bad:
        raise _Fail(EXIT_VEHICLE, f"upload failed: {bad}")
    return EXIT_OK


def _board_step(out: _Out, args, session, what, key):
    """The fence parameters checked, then the missions, the fences (switched on once verified)
    and the rally points uploaded, each verified; (reports, fence reports, rally reports, fence
    states)."""
    missions, fences, rally = what
    setting = FenceSetting(on=not args.fence_off, action=args.fence_action)
    states = _fence_check(out, session, fences, setting, args.timeout) if fences else {}
    reports = _upload_step(out, session, missions, key, args.timeout)
    freports, rreports = {}, {}
    if fences and not _upload_failure(reports):  # the no-fly zones once the missions are on board
        freports = _upload_step(out, session, fences, key, args.timeout)
        if not _upload_failure(freports):
            states = switch_fences(session, states, setting, timeout_s=args.timeout)
    if rally and not _upload_failure(reports):
        rreports = _upload_step(out, session, rally, key, args.timeout)
    return reports, freports, rreports, states


def _fence_check(out: _Out, session, fences, setting, timeout_s):
    """The vehicles' fence parameters read and the setting checked before anything is sent."""
    states = check_fence_params(session, fences, setting, timeout_s=timeout_s)
    problems = [p for st in states.values() for p in st.problems]
    if problems:
        raise _Fail(EXIT_CHECK, "fence check failed, nothing uploaded: " + _grouped(problems)
                    + " (--no-fence sends no fence)")
    return states


def _grouped(problems) -> str:
    """The problems in one line, vehicles with the same one together (``UAV 1, 2: ...``)."""
    who: dict[str, list[int]] = {}
    for p in problems:
        who.setdefault(p.message, []).append(p.sysid)
    return "; ".join(f"UAV {', '.join(map(str, s))}: {msg}" for msg, s in who.items())


def _print_fence_params(out: _Out, states) -> str | None:
    """Each vehicle's fence parameters as read back; the failure line, or None."""
    out.doc["fence_params"] = {str(s): {"before": st.before, "after": st.after, "note": st.note,
                                        "problems": [str(p) for p in st.problems]} for s, st in states.items()}
    for s, st in states.items():
        out.print(f"UAV {s}: {st.line()}")
    problems = [p for st in states.values() for p in st.problems]
    return problems and "fence parameters: " + _grouped(problems)

"""``gcs upload``, ``download``, ``clear``, ``setup-signing`` and ``fly``: commands that talk to vehicles."""
from __future__ import annotations

import os

from .output import EXIT_CHECK, EXIT_INPUT, EXIT_OK, EXIT_VEHICLE, _Fail, _Out, _table
from .steps import (_limit_step, _plan_doc, _plan_step, _print_plan, _print_uploads, _signing_key, _stem, _sysids,
                    _upload_doc, _upload_failure, _upload_step)


def cmd_upload(args, out: _Out) -> int:
    from ..workflow import connection_arg, load_missions

    from ..workflow import scenario_of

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
    from ..workflow import check_url, connection_arg

    key = _signing_key(args)
    urls = [check_url(u) for u in args.connect]
    sysids = _sysids(args, urls if len(urls) > 1 else urls[0], key)
    return key, sysids, connection_arg(args.connect, sysids)


def cmd_download(args, out: _Out) -> int:
    from ..mission.items import Mission
    from ..link.uploader import UploadSettings, download_mission
    from ..mission.waypoints import write_waypoints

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
    from ..link.uploader import UploadSettings, clear_mission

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
    from ..link.connection import load_signing_key
    from ..link.signing_setup import setup_signing_on_vehicle
    from ..link.uploader import UploadSettings
    from ..workflow import check_url, connection_arg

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
    from ..workflow import connection_arg, export, load_scenario, save_plan, with_overrides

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
    from ..mission.build import MissionError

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

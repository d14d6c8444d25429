"""``gcs download``, ``clear`` and ``setup-signing``: commands that only talk to vehicles, no
mission file read (none of them loads the planner or matplotlib)."""
from __future__ import annotations

from ..app.vehicles import (check_url, clear, connection_arg, download_to_file, install_signing_key, link_of,
                            load_signing_key)
from .output import EXIT_INPUT, EXIT_OK, EXIT_VEHICLE, _Fail, _Out, _table
from .steps import _recording, _signing_key, _sysids


def _vehicle_links(args, key, hooks=()):
    """(sysids, connection or one per vehicle) for download / clear / setup-signing: the
    --connect strings checked, the vehicles given by --sysid or heard within --timeout (talking
    with ``key``; ``hooks``: the flight log)."""
    for u in args.connect:
        check_url(u)
    sysids = _sysids(args, key, hooks)
    return sysids, connection_arg(args.connect, sysids)


def cmd_download(args, out: _Out) -> int:
    key = _signing_key(args)
    with _recording(out, args, None, "download") as hooks:  # its --out is for the mission files only
        return _download(args, out, key, hooks)


def _download(args, out: _Out, key, hooks) -> int:
    sysids, conn = _vehicle_links(args, key, hooks)
    rows, docs, files, bad = [], [], [], []
    for i, s in enumerate(sysids):
        bar = out.bar(total=None, desc=f"download UAV {s}", unit="item")
        try:
            r, path = download_to_file(link_of(conn, i), s, args.out, timeout_s=args.timeout, signing_key=key,
                                       hooks=hooks)
        finally:
            bar.close()
        if path:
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
    key = _signing_key(args)
    with _recording(out, args, None, "clear") as hooks:
        sysids, conn = _vehicle_links(args, key, hooks)
        return _each_vehicle(out, "clear", sysids, conn,
                             lambda c, s: clear(c, s, timeout_s=args.timeout, signing_key=key, hooks=hooks))


def _each_vehicle(out: _Out, what: str, sysids, conn, op) -> int:
    """Run ``op(connection, sysid)`` (an OperationReport) for each vehicle in turn; print the table
    and fail with every vehicle's reason (exit 3) when any did not succeed."""
    rows, docs, bad = [], [], []
    for i, s in enumerate(sysids):
        r = op(link_of(conn, i), s)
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
    new_key = _signing_key(args)
    if new_key is None:
        raise _Fail(EXIT_INPUT, "--signing-key: give the key to install (64 hex digits or a file)")
    try:
        current = load_signing_key(args.current_key) if args.current_key else None
    except ValueError as e:
        raise _Fail(EXIT_INPUT, f"--current-key: {e}") from None
    with _recording(out, args, None, "setup-signing") as hooks:
        sysids, conn = _vehicle_links(args, current, hooks)
        return _each_vehicle(out, "setup-signing", sysids, conn,
                             lambda c, s: install_signing_key(c, s, new_key, current_key=current,
                                                              timeout_s=args.timeout, hooks=hooks))

"""Vehicle steps shared by several ``gcs`` commands: uploading with one bar per vehicle, the
upload table, the signing key and --sysid arguments, the vehicle limit check."""
from __future__ import annotations

import contextlib

from ..app.flightlog import open_tlog, tlog_path
from ..app.operator import no_vehicle_hint
from ..app.vehicles import check_limits, find_vehicles, load_signing_key, unchecked, upload
from ..link.results import UploadResult
from .output import EXIT_CHECK, EXIT_INPUT, EXIT_VEHICLE, _Fail, _Out, _table


def _upload_step(out: _Out, connection, missions, signing_key, timeout_s):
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
        return upload(connection, missions, timeout_s=timeout_s, signing_key=signing_key, progress=progress)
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


def _upload_failure(reports, urls=(), heard=(), timeout_s: float = 5.0) -> str | None:
    """Every failed upload in one line; for vehicles not heard, the sysids heard instead and the
    udpin / udpout hint (``heard``: the sysids the session heard on ``urls``)."""
    bad = [r for r in reports.values() if not r.ok]
    if not bad:
        return None
    text = "; ".join(f"UAV {r.sysid}: {r.result.value}: {r.message} [holds: {r.holds.value}]" for r in bad)
    if urls and any(r.result is UploadResult.NO_VEHICLE for r in bad):
        text += "; " + no_vehicle_hint(list(urls), sorted(set(heard) - set(reports)), timeout_s)
    return text


def _signing_key(args):
    if getattr(args, "signing_key", None) is None:
        return None
    try:
        return load_signing_key(args.signing_key)
    except ValueError as e:
        raise _Fail(EXIT_INPUT, f"--signing-key: {e}") from None


def _parse_sysids(texts) -> list[int]:
    """--sysid N[,N...] (repeatable) -> the sorted vehicle ids, each 1..254."""
    out = []
    for part in texts:
        for p in str(part).split(","):
            if not p.strip():
                raise _Fail(EXIT_INPUT, f"--sysid: empty entry in {part!r} (give N[,N...], each 1..254)")
            try:
                v = int(p)
            except ValueError:
                raise _Fail(EXIT_INPUT, f"--sysid: not an integer: {p!r}") from None
            if not 1 <= v <= 254:
                raise _Fail(EXIT_INPUT, f"--sysid: {v} outside 1..254")
            out.append(v)
    return sorted(set(out))


@contextlib.contextmanager
def _recording(out: _Out, args, out_dir, command: str):
    """The command's flight log (``--tlog PATH``, default ``<out_dir or out>/logs/...``; none with
    ``--no-tlog``): yields the session hooks that write it, says where it is at the end."""
    if getattr(args, "no_tlog", False):
        yield ()
        return
    path = tlog_path(getattr(args, "tlog", None), out_dir, command)
    writer = open_tlog(path)
    try:
        yield (writer,)
    finally:
        writer.close()
        out.doc["tlog"] = path
        out.after.append(f"flight log: {path} ({writer.count} messages, {writer.out_count} of them sent)")


def _sysids(args, key, hooks=()) -> list[int]:
    """The vehicles of ``--sysid``, else every vehicle heard on ``--connect`` within ``--timeout``."""
    if args.sysid:
        return _parse_sysids(args.sysid)
    found = find_vehicles(args.connect, timeout_s=args.timeout, signing_key=key, hooks=hooks)
    if not found:
        raise _Fail(EXIT_VEHICLE, no_vehicle_hint(args.connect, [], args.timeout))
    return found


def _limit_step(out: _Out, args, connection, missions, scenario, key, hooks=()) -> None:
    """Read every vehicle's type and limits and refuse (exit 1, nothing uploaded) a mission it
    cannot fly as planned; ``--set-params`` writes the parameters instead, ``--no-limit-check``
    skips it (vehicles that do not answer parameters)."""
    if getattr(args, "no_limit_check", False):
        out.doc["limits"] = "skipped"
        out.print("vehicle limit check skipped (--no-limit-check)")
        return
    extra = {"hooks": hooks} if hooks else {}  # (a session has its own)
    problems, infos = check_limits(connection, missions, scenario, set_params=args.set_params,
                                   signing_key=key, timeout_s=args.timeout, **extra)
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

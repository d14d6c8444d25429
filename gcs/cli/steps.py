"""Steps shared by several ``gcs`` commands: planning with a progress bar, uploading with one bar
per vehicle, the signing key and --sysid arguments, the vehicle limit check."""
from __future__ import annotations

import math
import os

from .output import EXIT_CHECK, EXIT_INPUT, EXIT_VEHICLE, _Fail, _Out, _f, _metres, _num, _table


def _plan_step(out: _Out, scenario):
    from ..workflow import run_plan

    bar = out.bar(total=scenario.algorithm.iterations, desc=f"planning {scenario.name}", unit="it")
    last = [0]

    def cb(it, best):
        done = int(it) + 1  # planner.plan passes the 0-based index of the iteration just finished
        if done > last[0]:
            bar.update(done - last[0])
            last[0] = done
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
    from ..link.uploader import UploadSettings, upload_missions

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
    from ..link.connection import load_signing_key

    if getattr(args, "signing_key", None) is None:
        return None
    try:
        return load_signing_key(args.signing_key)
    except ValueError as e:
        raise _Fail(EXIT_INPUT, f"--signing-key: {e}") from None


def _sysids(args, connection, key) -> list[int]:
    from ..flight.control import discover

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
    from ..workflow import check_limits

    problems, infos = check_limits(connection, missions, scenario, set_params=args.set_params,
                                   signing_key=key, timeout_s=args.timeout)
    from ..link.vehicle_limits import unchecked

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


def _stem(path) -> str:
    base = os.path.basename(os.path.normpath(str(path)))
    return os.path.splitext(base)[0] or "out"

"""``gcs rtl``, ``land``, ``loiter``, ``resume``, ``arm``, ``disarm``, ``mode NAME`` and ``status``:
the operator's commands to a fleet over one link, one line per vehicle (neither the planner nor
matplotlib is loaded; ``gcs status --view PLAN`` loads the plan and the web view)."""
from __future__ import annotations

import sys

from ..app.operator import ACTIONS, command_fleet, fleet_status, no_vehicle_hint, status_session
from ..app.stop import StopGuard
from .output import EXIT_INPUT, EXIT_OK, EXIT_VEHICLE, _Fail, _Out, _table
from .steps import _parse_sysids, _recording, _signing_key

_DONE = {"rtl": "returning to launch", "land": "landing", "loiter": "holding", "resume": "flying its mission",
         "arm": "armed", "disarm": "disarmed", "mode": "changed mode"}


def _vehicle_line(o, st, what: str) -> str:
    kind = st.kind if st is not None and st.heard else "?"
    head = f"UAV {o.sysid} ({kind}): "
    if not o.ok:
        hint = ""
        if what == "disarmed" and o.result == "refused" and st is not None and st.pos is not None \
                and st.pos.relative_alt > 2000:
            hint = f" (it is {st.pos.relative_alt / 1000.0:.0f} m up: land it first, or --force to stop its motors)"
        return head + f"{o.result.upper()}: {o.message}{hint}"
    took = f" in {o.seconds:.2f} s" if o.seconds == o.seconds else ""
    return head + f"{what} ({o.message}{took}); now {st.line()}"


def cmd_fleet(args, out: _Out) -> int:
    """One fleet command (args.command: rtl, land, loiter, resume, arm, disarm, mode)."""
    key = _signing_key(args)
    sysids = _parse_sysids(args.sysid) if args.sysid else None
    action = ACTIONS[args.command]
    with _recording(out, args, None, args.command) as hooks:
        res = command_fleet(args.connect, action, sysids, timeout_s=args.timeout,
                            mode=getattr(args, "name", None), force=getattr(args, "force", False),
                            signing_key=key, hooks=hooks)
    if not res.outcomes:
        raise _Fail(EXIT_VEHICLE, no_vehicle_hint(args.connect, res.heard_elsewhere, args.timeout))
    what = f"mode {args.name.upper()}" if args.command == "mode" else _DONE[args.command]
    for s, o in res.outcomes.items():
        out.print(_vehicle_line(o, res.states.get(s), what))
    out.doc.update(ok=res.ok, vehicles=[{"sysid": s, "result": o.result, "message": o.message,
                                         "seconds": o.seconds if o.seconds == o.seconds else None,
                                         "state": res.states[s].to_dict(res.now) if s in res.states else None}
                                        for s, o in res.outcomes.items()])
    bad = [o for o in res.outcomes.values() if not o.ok]
    if bad:
        if all(o.result == "not heard" for o in res.outcomes.values()):
            raise _Fail(EXIT_VEHICLE, no_vehicle_hint(args.connect, res.heard_elsewhere, args.timeout))
        raise _Fail(EXIT_VEHICLE, f"{args.command}: {len(bad)} of {len(res.outcomes)} vehicle(s) not confirmed: "
                    + "; ".join(f"UAV {o.sysid} {o.result}" for o in bad))
    return EXIT_OK


def _status_table(states, now) -> str:
    rows = [[s, st.kind, st.mode, "-" if st.armed is None else ("yes" if st.armed else "no"), st.battery(),
             st.position(), st.item(), st.link(now)] for s, st in sorted(states.items())]
    return _table(rows, ["UAV", "type", "mode", "armed", "battery", "position", "mission", "link"])


def _status_view(args, out: _Out, key, sysids) -> int:
    """``gcs status --view PLAN``: the vehicles of the plan heard on the link, on the live page over
    the plan's map (position, altitude, heading, mode, item, arming, trails, separation) until Ctrl-C."""
    from ..app.inputs import load_inputs, missions_to_fly  # deferred: the planner's inputs only for --view
    from .commands_view import watch_uploaded  # deferred: the web view only for --view (gcs status starts without)

    scenario, plan, folder = load_inputs(args.view, args.scenario)
    if plan is None:
        raise _Fail(EXIT_INPUT, f"--view {args.view}: a scenario, not a plan; give the flight's plan.json or its "
                    "folder (the vehicles are those of its missions)")
    missions = {s: m for s, m in missions_to_fly(scenario, plan, folder).items() if sysids is None or s in sysids}
    if not missions:
        have = ", ".join(str(v.sysid) for v in plan.vehicles)
        raise _Fail(EXIT_INPUT, f"--sysid {args.sysid}: none of the plan's vehicles ({have})")
    with _recording(out, args, None, "status") as hooks, \
            status_session(args.connect, signing_key=key, hooks=hooks) as session:
        watch_uploaded(args, out, session, scenario, plan, missions,
                       "the vehicles heard on the link, live over the plan's map; Ctrl-C stops")
    out.doc.update(ok=True)
    return EXIT_OK


def cmd_status(args, out: _Out) -> int:
    key = _signing_key(args)
    sysids = _parse_sysids(args.sysid) if args.sysid else None
    if getattr(args, "view", None):
        return _status_view(args, out, key, sysids)

    def on_round(states, now):
        if args.watch and not out.json:
            if sys.stdout.isatty():
                print("\x1b[H\x1b[2J", end="")  # a live view: the table in place
            out.print(_status_table(states, now) + ("\n(Ctrl-C stops)" if sys.stdout.isatty() else "\n"))

    guard = StopGuard().install()  # Ctrl-C and SIGTERM end --watch, also where SIGINT was ignored (a job's &)
    try:
        with _recording(out, args, None, "status") as hooks:
            res = fleet_status(args.connect, sysids, timeout_s=args.timeout, watch=args.watch,
                               period_s=args.interval, on_round=on_round, signing_key=key, hooks=hooks)
    except KeyboardInterrupt:
        if args.watch:
            return EXIT_OK
        raise
    finally:
        guard.restore()
    heard = {s: st for s, st in res.states.items() if st.heard}
    if not heard:
        raise _Fail(EXIT_VEHICLE, no_vehicle_hint(args.connect, res.heard_elsewhere, args.timeout))
    if not args.watch:
        out.print(_status_table(res.states, res.now))
    out.doc.update(ok=len(heard) == len(res.states), vehicles=[st.to_dict(res.now) for st in res.states.values()])
    missing = sorted(set(res.states) - set(heard))
    if missing:
        raise _Fail(EXIT_VEHICLE, f"vehicle(s) {', '.join(map(str, missing))} not heard within {args.timeout:g} s")
    return EXIT_OK

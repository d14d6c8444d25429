"""Stopping a flight command (``gcs replay``, ``gcs demo``): the ``--on-stop`` choice, the signal
guard around the flight, and the stop report: each vehicle's state, what the tool did, the
command that brings them home, the tracks so far (:mod:`gcs.app.stop` does the work)."""
from __future__ import annotations

import contextlib
import signal

from ..app.stop import FlightStop, OnStop, StopGuard, Stopping, tell_vehicles
from ..flight.errors import ControlError
from ..link.uploader import UploadStopped
from .output import EXIT_INTERNAL, EXIT_VEHICLE, _Fail, _Out, _table

EXIT_SIGINT, EXIT_SIGTERM = 130, 143
_TOLD = {OnStop.CONTINUE: "left them flying (--on-stop continue)", OnStop.LOITER: "told each one to LOITER",
         OnStop.RTL: "told each one to return to launch (RTL)", OnStop.LAND: "told each one to LAND"}


def home_command(urls) -> str:
    return "gcs rtl " + " ".join(f"--connect {u}" for u in urls)


def _signal_name(guard: StopGuard) -> str:
    return "SIGTERM" if guard.signum == signal.SIGTERM else "Ctrl-C (SIGINT)"


def _exit_code(guard: StopGuard) -> int:
    return EXIT_SIGTERM if guard.signum == signal.SIGTERM else EXIT_SIGINT


def upload_stopped(out: _Out, e: UploadStopped, guard: StopGuard, started: str = "") -> None:
    """The uploads a stop cut short, each wound up (gcs.link.uploader.UploadStopped): what each
    vehicle holds, one row each, then fail with 130 / 143."""
    reports = e.reports
    out.print(f"stopped by {_signal_name(guard)} during the upload{started}; each vehicle was left with a whole "
              "mission:")
    out.print(_table([[s, r.holds.value if hasattr(r, "holds") else r.result.value, r.message]
                      for s, r in reports.items()], ["UAV", "vehicle holds", "message"]))
    out.doc["stopped_upload"] = {str(s): getattr(r, "holds", r.result).value for s, r in reports.items()}
    held = ", ".join(f"UAV {s} {r.holds.value}" for s, r in reports.items() if hasattr(r, "holds"))
    raise _Fail(_exit_code(guard), f"stopped by {_signal_name(guard)} during the upload" + (f": {held}" if held else ""))


@contextlib.contextmanager
def guarded(out: _Out, args, urls=(), outlive: bool = True):
    """The :class:`Stopping` of a flight command, its signal guard installed while inside; the
    vehicles' state is printed as soon as they were told (the tracks take a while longer); a
    stop during its upload says what each vehicle holds (nothing was started)."""
    guard = StopGuard().install()
    try:
        yield Stopping(OnStop(args.on_stop), guard, home_command(urls) if urls else "", outlive,
                       on_told=lambda report: print_told(out, report))
    except UploadStopped as e:
        upload_stopped(out, e, guard, ": no vehicle was started")
    finally:
        guard.restore()


@contextlib.contextmanager
def upload_guard(out: _Out):
    """``gcs upload``: Ctrl-C or SIGTERM winds the uploads up (each vehicle keeps its previous
    mission or the new one verified; a second signal is held until then), exit 130 / 143."""
    guard = StopGuard().install()
    try:
        yield
    except UploadStopped as e:
        upload_stopped(out, e, guard)
    finally:
        guard.restore()


@contextlib.contextmanager
def upload_stops(out: _Out, session, sysids):
    """Ctrl-C or SIGTERM during ``gcs fly``'s limit check and upload: nothing was started; the
    uploads are wound up (what each holds is printed), each vehicle's state is read and printed
    (a second signal is held until then), exit 130 / 143."""
    guard = StopGuard().install()
    try:
        yield
    except KeyboardInterrupt as e:
        outcomes, states, now = tell_vehicles(session, list(sysids), OnStop.CONTINUE)
        for s, o in outcomes.items():
            st = states.get(s)
            out.print(f"UAV {s} ({st.kind if st is not None else '?'}): {st.line() if st is not None else 'not heard'}")
        if isinstance(e, UploadStopped):
            upload_stopped(out, e, guard, ": no vehicle was started")
        why = _signal_name(guard)
        raise _Fail(_exit_code(guard), f"stopped by {why} before the upload: no vehicle was started, none "
                                       "was sent a mission") from None
    finally:
        guard.restore()


def _vehicle_line(o, st) -> str:
    kind = st.kind if st is not None and st.heard else "?"
    state = st.line() if st is not None else "not heard"
    if o.ok:
        return f"UAV {o.sysid} ({kind}): {o.message}; {state}"
    return f"UAV {o.sysid} ({kind}): {o.result.upper()}: {o.message}; {state}"


def print_told(out: _Out, r) -> None:
    """What stopped it, what each vehicle was told and where it is."""
    out.print(f"flight stopped: {r.cause}; {_TOLD[r.on_stop]}")
    for s, o in r.outcomes.items():
        out.print(_vehicle_line(o, r.states.get(s)))
    for note in r.notes:
        out.print(note)
    if r.home_command and any(st.armed for st in r.states.values()):
        out.print(f"they fly on; to bring them home: {r.home_command}")
    if r.result is None and not r.tracks_skipped:
        out.print("writing the tracks so far (Ctrl-C skips them) ...")


def report_stop(out: _Out, e: FlightStop, print_result) -> None:
    """Print the rest of the stop report (the tracks so far; :func:`print_told` printed the
    vehicles) and fail with the exit code of its cause (130 SIGINT, 143 SIGTERM, 3 lost link,
    4 error); ``print_result(result)`` prints the tracks' table and checks."""
    r = e.report
    if r.result is not None:
        out.print("the tracks so far, checked up to where they end:")
        print_result(r.result)
    elif r.tracks_skipped:
        out.print(r.tracks_skipped)
    out.doc["stop"] = {"cause": r.cause, "on_stop": r.on_stop.value, "home_command": r.home_command or None,
                       "vehicles": [{**(r.states[s].to_dict(r.now) if s in r.states else {"sysid": s}),
                                     "result": o.result, "message": o.message} for s, o in r.outcomes.items()],
                       "tracks": None if r.result is None else r.result.to_dict()}
    bad = [o for o in r.outcomes.values() if not o.ok]
    told = "" if not bad else "; not confirmed: " + ", ".join(f"UAV {o.sysid} {o.result}" for o in bad)
    if r.kind == "signal":
        code = EXIT_SIGTERM if r.signum == signal.SIGTERM else EXIT_SIGINT
    else:
        code = EXIT_VEHICLE if r.kind == "lost link" or _is_control(e.cause) else EXIT_INTERNAL
    raise _Fail(code, f"flight stopped: {r.cause} (--on-stop {r.on_stop.value}){told}")


def _is_control(cause) -> bool:
    return isinstance(cause, ControlError)

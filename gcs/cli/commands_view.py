"""``gcs view`` and the ``--view`` of ``gcs replay`` and ``gcs fly``: the web view served on
127.0.0.1 (the work is :mod:`gcs.app.view`'s and :mod:`gcs.app.live`'s; this prints the address
and waits)."""
from __future__ import annotations

import contextlib
import sys
import threading
import webbrowser

from ..app.live import watch_fleet
from ..app.view import serve_view, start_live_view
from .output import EXIT_OK, _Out
from .signals import interrupt_on_stop_signals


def cmd_view(args, out: _Out) -> int:
    """Serve the page of a scenario, plan, replay folder or flight log until Ctrl-C."""
    from ..app import tlog_view  # noqa: F401  deferred: registers the .tlog reader (the replay's code) for gcs view only

    server, what = serve_view(args.input, args.scenario, port=args.port, tiles=args.tiles,
                              warn_margin_m=args.warn_margin_m)
    try:
        with interrupt_on_stop_signals() as shield:
            out.doc.update(ok=True, url=server.url, shows=what)
            _notice(out, f"view: {server.url}  ({what}); Ctrl-C stops it")
            if args.open:
                webbrowser.open(server.url)
            try:
                threading.Event().wait()
            except KeyboardInterrupt:
                shield()
    finally:
        server.stop()
    return EXIT_OK


def _notice(out: _Out, text: str) -> None:
    """A line about the page: on stdout, or on stderr under --json (stdout is the document)."""
    print(text, file=sys.stderr if out.json else sys.stdout, flush=True)


@contextlib.contextmanager
def live_view(args, out: _Out, scenario, plan,
              note: str = "the flight, live; afterwards plan.html beside the tracks"):
    """With ``--view``: the flight's page served while inside (yields its observer, else None);
    with ``--view-keep-s`` still served that long after (Ctrl-C ends it sooner), unless
    interrupted."""
    if not getattr(args, "view", False):
        yield None
        return
    view = start_live_view(scenario, plan, port=args.view_port, tiles=args.tiles)
    out.doc.update(view=view.url)
    _notice(out, f"view: {view.url}  ({note})")
    if args.open:
        webbrowser.open(view.url)
    wait_s = getattr(args, "view_wait_s", 0.0)
    if wait_s:
        _notice(out, f"waiting up to {wait_s:g} s for the page to be opened before flying")
        view.wait_until_shown(wait_s)
    interrupted = False
    try:
        yield view.state
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        try:
            if not interrupted:
                _keep(out, view, getattr(args, "view_keep_s", 0.0))
        finally:
            view.stop()


def _keep(out: _Out, view, keep_s: float) -> None:
    """The page still served ``keep_s`` s after the flight, or until Ctrl-C."""
    if keep_s <= 0:
        return
    with interrupt_on_stop_signals() as shield:
        try:  # told only once a Ctrl-C is taken as the end of the wait, not of the command
            _notice(out, f"view: the flight is over; {view.url} stays up {keep_s:g} s more (Ctrl-C ends it now)")
            threading.Event().wait(keep_s)
        except KeyboardInterrupt:
            shield()


FLY_NOTE = "the vehicles, live: start their missions from your transmitter or ground station; Ctrl-C stops"


def watch_uploaded(args, out: _Out, session, scenario, plan, missions, note: str = FLY_NOTE) -> None:
    """``gcs fly --view`` (and ``gcs status --view``): the vehicles of ``missions``, watched on the
    live page until Ctrl-C (their missions are started from elsewhere: a transmitter, another
    ground station)."""
    with live_view(args, out, scenario, plan, note) as observer:
        if observer is None:
            return
        with interrupt_on_stop_signals() as shield:
            try:
                watch_fleet(session, scenario, plan, missions, observer, warn_margin_m=args.warn_margin_m)
            except KeyboardInterrupt:
                shield()

"""The web view served on 127.0.0.1 by Bokeh's server, in a thread of its own: each browser that
opens the page gets its own document, which the server keeps up to date.

:class:`ViewServer` serves one page; ``make_doc(doc)`` fills each new document.  A live page
(:func:`live_document`) has a :class:`LiveSession` that reads the :class:`gcs.view.state.FleetState`
every ``period_ms`` (250 ms: 4 updates a second) and sends the browser only what changed: the
vehicles' columns that changed, the trails' newest parts (:mod:`gcs.view.trails`: a few points a
vehicle, the whole trail bounded), the threats where they are at the fleet's time, the events,
the warnings in force, the re-planned paths; the fleet's table and the status line at most every
``TEXT_PERIOD_S``; a text or a column that did not change is not sent again.  The page tells when
it has drawn an update of the vehicles; the next is sent only then (or ``ACK_WAIT_S`` later), so
a busy browser gets fewer, fresher updates instead of a queue.  Moving the time slider stops
following the flight and shows the fleet at the chosen time (from the trails); "follow the
flight" goes back to live.  BokehJS comes from the server itself: nothing from a CDN.
"""
from __future__ import annotations

import asyncio
import logging
import math
import threading
import time

import numpy as np
from bokeh.application import Application
from bokeh.application.handlers.function import FunctionHandler
from bokeh.events import DocumentReady
from bokeh.server.server import Server
from bokeh.server.util import bind_sockets
from tornado.ioloop import IOLoop

from ..flight.observer import EventKind
from .page import Page, build_page, columns_of, events_html, fleet_html, status_text, vehicle_row
from .scene import Scene, threat_rows
from .state import Cursor, FleetState
from .trails import TrailFeed

PERIOD_MS = 250
PORT_TRIES = 8
TEXT_PERIOD_S = 1.0  # wall s between two redraws of the table and the status line (each lays the page out)
ACK_WAIT_S = 2.0  # wall s a page may take to draw an update before the next is sent all the same
ECHO_S = 2.0  # wall s: the slider's own last value coming back this soon is its echo, not a person's choice


class ViewError(RuntimeError):
    """The page could not be served (no free port, the port taken)."""


def _same(a, b) -> bool:
    """Whether two columns hold the same values (NaN equal to NaN)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype.kind == b.dtype.kind and \
            bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))
    return list(a) == list(b)


def put_columns(source, data: dict) -> list[str]:
    """Give ``source`` the columns ``data``, sending the browser only the columns that changed
    (every column when the rows changed in number or the columns in name); returns those sent."""
    old = source.data
    if set(old) != set(data) or any(len(old[k]) != len(v) for k, v in data.items()):
        source.data = data
        return sorted(data)
    changed = {k: v for k, v in data.items() if not _same(old[k], v)}
    if changed:
        source.data.update(changed)
    return sorted(changed)


def put(model, attr: str, value) -> bool:
    """Set ``model.attr`` only if it differs (an unchanged text is not sent again)."""
    if getattr(model, attr) == value:
        return False
    setattr(model, attr, value)
    return True


class LiveSession:
    """One browser's live page: ``tick`` brings it up to date with ``state``.  ``clock``: wall
    seconds (the texts' throttle, the wait for the browser, the slider's echo)."""

    def __init__(self, page: Page, state: FleetState, clock=time.monotonic):
        self.page, self.state, self.scene, self.clock = page, state, page.scene, clock
        self.cursor = Cursor()
        self.events: list = []
        self.follow = True
        self.t_live = 0.0
        self.warned: set = set()
        self.states: dict = {}
        self.trails = TrailFeed(page.trails, page.trails_new, self.scene.frame, self.scene.colour)
        self._held: dict = {}  # id(Div) -> (Div, the text it shows once its time comes)
        self._texts_at = -math.inf  # wall s the held texts were last sent
        self._set = (None, -1.0)  # (value, wall s): the slider value this session set last (its echo ignored)
        self._drawn = [0, 0, -math.inf]  # the vehicles' updates sent, drawn by the browser; wall s of the last sent
        page.slider.on_change("value_throttled", self._on_time)
        if page.ack is not None:
            page.ack.on_change("data", self._on_drawn)
        page.follow.on_change("active", self._on_follow)

    def tick(self) -> None:
        sent, drawn, at = self._drawn
        if sent > drawn and self.clock() - at < ACK_WAIT_S:
            return  # the browser has not drawn the last update yet: the next waits (a busy one falls no further back)
        u = self.state.since(self.cursor)
        if u is not None:
            self._update(u)
        self._send_held()

    def _update(self, u) -> None:
        p = self.page
        self.t_live, self.warned, self.states = u.t_s, u.warned, u.states
        self.events += u.events
        self.trails.add(u.trail)
        if u.paths:
            xy = {s: self.scene.frame.xy(q[:, 0], q[:, 1]) for s, q in u.paths.items()}
            p.replanned.data = {"xs": [xy[s][0].tolist() for s in xy], "ys": [xy[s][1].tolist() for s in xy],
                                "colour": [self.scene.colour(s) for s in xy]}
        if u.t_s > p.slider.end:  # the flight outlasts the slider: room for a while more (a change lays it out)
            p.slider.end = u.t_s + max(60.0, 0.1 * u.t_s)
        if self.follow:
            self._show_live()

    def _send_held(self, now: bool = False) -> None:
        """The texts held back by their throttle, once their time has come (``now``: at once)."""
        if self._held and (now or self.clock() - self._texts_at >= TEXT_PERIOD_S):
            self._texts_at = self.clock()
            for model, text in self._held.values():
                put(model, "text", text)
            self._held = {}

    def _show_vehicles(self, rows: list) -> None:
        if put_columns(self.page.vehicles, columns_of(rows)) and self.page.ack is not None:
            self._drawn[0] += 1
            self._drawn[2] = self.clock()

    def _on_drawn(self, attr, old, new) -> None:
        self._drawn[1] = max(self._drawn[1], int(new["seen"][0]))

    def started(self) -> None:
        """The page's document is made (what it holds so far goes with it, not as updates)."""
        self._drawn = [0, 0, -math.inf]

    def _hold(self, model, text: str) -> None:
        self._held[id(model)] = (model, text)

    def _at(self, sysids, x_km, y_km) -> dict:
        """{sysid: (x, y)} in the page's frame, converted at once."""
        if not len(sysids):
            return {}
        x, y = self.scene.frame.xy(np.asarray(x_km, float), np.asarray(y_km, float))
        return {s: (float(a), float(b)) for s, a, b in zip(sysids, np.atleast_1d(x), np.atleast_1d(y))}

    def _show_live(self) -> None:
        p, scene = self.page, self.scene
        sts = [st for _, st in sorted(self.states.items())]
        at = self._at([st.sysid for st in sts], [st.x_km for st in sts], [st.y_km for st in sts])
        rows = [vehicle_row(scene, st.sysid, *at[st.sysid], st.t_s, st.z_km, st.heading_deg, st.mode, st.item,
                            st.armed) for st in sts]
        self._show_vehicles(rows)
        self._hold(p.table, fleet_html(rows))
        p.slider.value = self.t_live
        self._set = (self.t_live, self.clock())
        self._show_common(self.t_live, at, self.warned, len(rows), live=True)

    def _show_common(self, t: float, at: dict, warned: set, n: int, live: bool) -> None:
        p = self.page
        put_columns(p.threats, threat_rows(self.scene, t))
        pairs = [(a, b) for a, b in sorted(warned) if a in at and b in at]
        put_columns(p.warnings, {"x0": [at[a][0] for a, _ in pairs], "y0": [at[a][1] for a, _ in pairs],
                                 "x1": [at[b][0] for _, b in pairs], "y1": [at[b][1] for _, b in pairs],
                                 "text": [f"UAV {a} - UAV {b}" for a, b in pairs]})
        put(p.events, "text", events_html(self.events, None if live else t))
        what = "live" if live else (f"the flight at a past time (live: t = {self.t_live:.0f} s; "
                                       "follow the flight to go back)")
        self._hold(p.status, status_text(self.scene, t, what, n, len(pairs)))

    def _on_time(self, attr, old, new) -> None:
        """The person moved the slider: the fleet at that time, no longer following."""
        v, at = self._set
        if new is None or (v is not None and abs(new - v) < 1e-6 and self.clock() - at < ECHO_S):
            return  # the value this session set just now, echoed back by the browser
        self.follow = False
        self.page.follow.active = False
        new = min(float(new), self.t_live)  # past times only: the flight is known up to its live time
        self.page.slider.value = new
        self.page.slider.trigger("value", new, new)  # sent even if equal here: over a live value sent meanwhile
        pos = sorted(self.state.positions_at(new).items())
        at = self._at([s for s, _ in pos], [q[0] for _, q in pos], [q[1] for _, q in pos])
        rows = [vehicle_row(self.scene, s, *at[s], new, z, h) for s, (_, _, z, h) in pos]
        self._show_vehicles(rows)
        self._hold(self.page.table, fleet_html(rows))
        warned = {e.sysids for e in self.events if e.kind is EventKind.SEPARATION and e.t_s <= new}
        warned -= {e.sysids for e in self.events if e.kind is EventKind.SEPARATION_CLEAR and e.t_s <= new}
        self._show_common(new, at, warned, len(rows), False)
        self._send_held(now=True)  # a person's choice: shown at once

    def _on_follow(self, attr, old, new) -> None:
        self.follow = bool(new)
        if self.follow:
            self._show_live()
            self._send_held(now=True)


def live_document(scene: Scene, state: FleetState, *, tiles: str | None = None, period_ms: int = PERIOD_MS,
                  shown: threading.Event | None = None):
    """``make_doc`` of a live page over ``state``; ``shown`` is set once a browser has rendered one."""

    def make_doc(doc) -> None:
        page = build_page(scene, live=True, tiles=tiles)
        session = LiveSession(page, state)
        doc.add_root(page.layout)
        doc.add_root(page.ack)
        doc.title = f"{scene.title}: live"
        session.tick()
        session.started()
        doc.add_periodic_callback(session.tick, period_ms)
        if shown is not None:
            doc.on_event(DocumentReady, lambda _: shown.set())

    return make_doc


def static_document(make_page, title: str):
    """``make_doc`` of a page that needs no updates (a plan, a recorded flight): ``make_page()``
    returns a fresh :class:`Page` for each browser."""

    def make_doc(doc) -> None:
        doc.add_root(make_page().layout)
        doc.title = title

    return make_doc


class ViewServer:
    """Bokeh's server on 127.0.0.1:``port`` (0: a free one) serving ``make_doc`` at ``/``, in a
    daemon thread; :attr:`url` once started.  A context manager (stops on exit)."""

    def __init__(self, make_doc, *, port: int = 0, address: str = "127.0.0.1"):
        self.make_doc, self.port, self.address = make_doc, port, address
        self._thread: threading.Thread | None = None
        self._loop = None
        self._server = None
        self._ready = threading.Event()
        self._error: BaseException | None = None

    @property
    def url(self) -> str:
        return f"http://{self.address}:{self.port}/"

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def start(self, timeout_s: float = 30.0) -> "ViewServer":
        self._thread = threading.Thread(target=self._run, name="gcs-view", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise ViewError(f"the view's server did not start within {timeout_s:g} s")
        if self._error is not None:
            raise ViewError(f"cannot serve the view on {self.address}:{self.port or 'a free port'}: "
                            f"{self._error}") from None
        return self

    def _run(self) -> None:
        asyncio.set_event_loop(asyncio.new_event_loop())
        logging.getLogger("bokeh").setLevel(logging.ERROR)
        try:
            self._loop = IOLoop.current()
            self._server = self._bind(Server, Application(FunctionHandler(self.make_doc)))
            self._server.start()
        except BaseException as e:  # noqa: BLE001  (reported to start(), never lost)
            self._error = e
            self._ready.set()
            return
        self._ready.set()
        self._loop.start()

    def _bind(self, Server, app):
        """The server on ``port`` (given), or on a free port found by binding (a few tries)."""

        tries = 1 if self.port else PORT_TRIES
        for i in range(tries):
            port = self.port
            if not port:
                socks, port = bind_sockets(self.address, 0)
                for s in socks:
                    s.close()
            try:
                server = Server({"/": app}, io_loop=self._loop, address=self.address, port=port,
                                allow_websocket_origin=[f"{self.address}:{port}", f"localhost:{port}"])
            except OSError:
                if i == tries - 1:
                    raise
                continue
            self.port = port
            return server
        raise ViewError("no free port")

    def stop(self) -> None:
        if self._loop is None or self._thread is None:
            return

        def _stop():
            self._server.stop()
            self._loop.stop()

        self._loop.add_callback(_stop)
        self._thread.join(10.0)
        self._thread = None

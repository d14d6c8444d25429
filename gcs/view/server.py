"""The web view served on 127.0.0.1 by Bokeh's server, in a thread of its own: each browser that
opens the page gets its own document, which the server keeps up to date.

:class:`ViewServer` serves one page; ``make_doc(doc)`` fills each new document.  A live page
(:func:`live_document`) has a :class:`LiveSession` that reads the :class:`gcs.view.state.FleetState`
every ``period_ms`` (250 ms: 4 updates a second) and sends the browser only what changed: the
vehicles' rows, the new trail segments (streamed; the newest ``TRAIL_ROWS`` kept), the threats where they are at the fleet's
time, the events, the warnings in force, the re-planned paths.  Moving the time slider stops
following the flight and shows the fleet at the chosen time (from the trails); "follow the
flight" goes back to live.  BokehJS comes from the server itself: nothing from a CDN.
"""
from __future__ import annotations

import asyncio
import logging
import threading
import time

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

PERIOD_MS = 250
PORT_TRIES = 8
TRAIL_ROWS = 20000  # trail segments a live page keeps, the newest (the browser redraws them all each update)
ECHO_S = 2.0  # wall s: the slider's own last value coming back this soon is its echo, not a person's choice


class ViewError(RuntimeError):
    """The page could not be served (no free port, the port taken)."""


class LiveSession:
    """One browser's live page: ``tick`` brings it up to date with ``state``."""

    def __init__(self, page: Page, state: FleetState):
        self.page, self.state, self.scene = page, state, page.scene
        self.cursor = Cursor()
        self.events: list = []
        self.follow = True
        self.t_live = 0.0
        self.warned: set = set()
        self.states: dict = {}
        self._set = (None, -1.0)  # (value, wall s): the slider value this session set last (its echo ignored)
        page.slider.on_change("value_throttled", self._on_time)
        page.follow.on_change("active", self._on_follow)

    def _xy(self, x_km, y_km) -> tuple[float, float]:
        x, y = self.scene.frame.xy(x_km, y_km)
        return float(x), float(y)

    def tick(self) -> None:
        u = self.state.since(self.cursor)
        if u is None:
            return
        p, scene = self.page, self.scene
        self.t_live, self.warned, self.states = u.t_s, u.warned, u.states
        self.events += u.events
        segs = [(*self._xy(a, b), *self._xy(c, d), scene.colour(s), t) for s, rows in u.segments.items()
                for a, b, c, d, t in rows]
        if segs:
            p.trails.stream({k: [r[i] for r in segs] for i, k in enumerate(("x0", "y0", "x1", "y1", "colour", "t"))},
                            rollover=TRAIL_ROWS)
        if u.paths:
            xy = {s: self.scene.frame.xy(q[:, 0], q[:, 1]) for s, q in u.paths.items()}
            p.replanned.data = {"xs": [xy[s][0].tolist() for s in xy], "ys": [xy[s][1].tolist() for s in xy],
                                "colour": [scene.colour(s) for s in xy]}
        p.slider.end = max(u.t_s, 1.0)
        if self.follow:
            self._show_live()

    def _show_live(self) -> None:
        p, scene = self.page, self.scene
        rows = [vehicle_row(scene, s, *self._xy(st.x_km, st.y_km), st.t_s, st.z_km, st.heading_deg, st.mode, st.item,
                            st.armed) for s, st in sorted(self.states.items())]
        p.vehicles.data = columns_of(rows)
        p.table.text = fleet_html(rows)
        p.slider.value = self.t_live
        self._set = (self.t_live, time.monotonic())
        self._show_common(self.t_live, {s: self._xy(st.x_km, st.y_km) for s, st in self.states.items()},
                          self.warned, len(rows), live=True)

    def _show_common(self, t: float, at: dict, warned: set, n: int, live: bool) -> None:
        p = self.page
        p.threats.data = threat_rows(self.scene, t)
        pairs = [(a, b) for a, b in sorted(warned) if a in at and b in at]
        p.warnings.data = {"x0": [at[a][0] for a, _ in pairs], "y0": [at[a][1] for a, _ in pairs],
                           "x1": [at[b][0] for _, b in pairs], "y1": [at[b][1] for _, b in pairs],
                           "text": [f"UAV {a} - UAV {b}" for a, b in pairs]}
        p.events.text = events_html(self.events, None if live else t)
        what = "live" if live else (f"the flight at a past time (live: t = {self.t_live:.0f} s; "
                                       "follow the flight to go back)")
        p.status.text = status_text(self.scene, t, what, n, len(pairs))

    def _on_time(self, attr, old, new) -> None:
        """The person moved the slider: the fleet at that time, no longer following."""
        v, at = self._set
        if new is None or (v is not None and abs(new - v) < 1e-6 and time.monotonic() - at < ECHO_S):
            return  # the value this session set just now, echoed back by the browser
        self.follow = False
        self.page.follow.active = False
        self.page.slider.value = new  # the person's choice stands over a live value sent meanwhile
        pos = self.state.positions_at(float(new))
        rows = [vehicle_row(self.scene, s, *self._xy(x, y), float(new), z, h) for s, (x, y, z, h) in sorted(pos.items())]
        self.page.vehicles.data = columns_of(rows)
        self.page.table.text = fleet_html(rows)
        warned = {e.sysids for e in self.events if e.kind is EventKind.SEPARATION and e.t_s <= new}
        warned -= {e.sysids for e in self.events if e.kind is EventKind.SEPARATION_CLEAR and e.t_s <= new}
        self._show_common(float(new), {s: self._xy(x, y) for s, (x, y, _, _) in pos.items()}, warned, len(rows), False)

    def _on_follow(self, attr, old, new) -> None:
        self.follow = bool(new)
        if self.follow:
            self._show_live()


def live_document(scene: Scene, state: FleetState, *, tiles: str | None = None, period_ms: int = PERIOD_MS,
                  shown: threading.Event | None = None):
    """``make_doc`` of a live page over ``state``; ``shown`` is set once a browser has rendered one."""

    def make_doc(doc) -> None:
        page = build_page(scene, live=True, tiles=tiles)
        session = LiveSession(page, state)
        doc.add_root(page.layout)
        doc.title = f"{scene.title}: live"
        session.tick()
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

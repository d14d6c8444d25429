"""The web view as functions (``gcs view``, ``--view`` on ``gcs replay``, ``plan.html``): serve a
plan or a recorded flight, serve a flight as it flies, write the self-contained page.

Bokeh (about a second to import) is loaded by these functions only, never when this module is
imported, so the commands that show no page start as quickly as before.
"""
from __future__ import annotations

import os
import threading
from dataclasses import dataclass, field

from ..view.recorded import RecordedFlight, RecordedTrack, RecordingError, has_recording, read_recorded
from ..view.scene import build_scene
from ..view.state import FleetState
from .errors import InputError
from .flightlog import flight_folder, newest_log
from .inputs import load_inputs
from .live import responder_events

PLAN_PAGE = "plan.html"


def replay_flight(tracks: dict):
    """A replay's tracks ({sysid: (N, 4) t_s, x_km, y_km, z_km}) as a recorded flight."""
    return RecordedFlight({s: RecordedTrack(s, a[:, 0], a[:, 1], a[:, 2], a[:, 3]) for s, a in tracks.items() if len(a)},
                          "replay")


def write_plan_page(scenario, plan, out_dir, *, tracks: dict | None = None, replans=(), tiles: str | None = None) -> str:
    """Write ``out_dir/plan.html`` (:func:`gcs.view.standalone.write_plan_html`): the plan, or with
    ``tracks`` the replayed flight on the time slider with its ``replans``
    (gcs.flight.dynamic.ReplanEvent) as events; returns its path."""
    from ..view.standalone import write_plan_html  # Bokeh loads only when a page is written

    recorded = replay_flight(tracks) if tracks else None
    events = responder_events(replans, float("inf"), {}) if replans else []
    return write_plan_html(scenario, plan, os.path.join(out_dir, PLAN_PAGE), recorded=recorded, events=events,
                           tiles=tiles)


def check_tiles(tiles: str | None) -> None:
    """A basemap URL must be a tile template: http(s) with {x}, {y} and {z}."""
    if tiles is None:
        return
    if not tiles.startswith(("http://", "https://", "file://")) or not all(k in tiles for k in ("{x}", "{y}", "{z}")):
        raise InputError(f"--tiles must be a tile URL template with {{z}}, {{x}} and {{y}}, e.g. "
                         f"http://127.0.0.1:8080/{{z}}/{{x}}/{{y}}.png; got {tiles!r}")


def serve_view(path, scenario_path=None, *, port: int = 0, tiles: str | None = None, warn_margin_m: float = 0.0):
    """Serve the page of a scenario, a ``plan.json``, a folder (with its replay's tracks, or else
    the newest flight log in its ``logs/``, on the time slider) or a flight log (``.tlog``: the
    plan of its flight's folder) on 127.0.0.1; returns ``(server, what)``, the server started
    (:class:`gcs.view.server.ViewServer`, its ``url``) and a line saying what it shows."""
    from ..view.server import ViewServer, static_document  # Bokeh loads only when a page is served
    from ..view.standalone import page_document

    check_tiles(tiles)
    log = os.fspath(path) if os.path.isfile(path) and os.fspath(path).lower().endswith(".tlog") else None
    scenario, plan, folder = load_inputs(flight_folder(log) if log else path, scenario_path)
    where = folder or (os.path.dirname(os.fspath(path)) if os.path.isfile(path) else None)
    found = newest_log(where) if log is None and where and not has_recording(where) else None
    recorded, note = None, ""
    if log or found or (where and has_recording(where)):
        try:
            recorded = read_recorded(log or found or where, scenario)
        except RecordingError as e:
            if not found:
                raise InputError(str(e)) from None
            note = f" (its newest log shows no flight: {e})"  # a log of an upload, say: the plan then
    what = (f"{scenario.name}: " + ("the recorded flight in " + recorded.source if recorded else
                                    "the plan" if plan is not None else "the scenario (not planned)") + note)

    def make_page():
        return page_document(scenario, plan, recorded=recorded, tiles=tiles, warn_margin_m=warn_margin_m)

    server = ViewServer(static_document(make_page, what), port=port)
    return server.start(), what


@dataclass
class LiveView:
    """A flight's page being served: ``state`` (the flight's observer: give it to
    :func:`gcs.app.replay.replay` as ``observer``), ``server`` (its ``url``)."""

    state: object
    server: object
    scenario: object
    plan: object
    shown: threading.Event = field(default_factory=threading.Event)

    @property
    def url(self) -> str:
        return self.server.url

    def wait_until_shown(self, timeout_s: float) -> bool:
        """Wait (at most ``timeout_s``) until a browser has rendered the page; whether one has."""
        return self.shown.wait(timeout_s)

    def stop(self) -> None:
        self.server.stop()


def start_live_view(scenario, plan, *, port: int = 0, tiles: str | None = None) -> LiveView:
    """Serve the live page of a flight of ``plan`` on 127.0.0.1 (``port`` 0: a free one)."""
    from ..view.server import ViewServer, live_document  # Bokeh loads only when a page is served

    check_tiles(tiles)
    state, shown = FleetState(), threading.Event()
    scene = build_scene(scenario, plan, tiles=tiles is not None)
    server = ViewServer(live_document(scene, state, tiles=tiles, shown=shown), port=port).start()
    return LiveView(state, server, scenario, plan, shown)

"""``plan.html``: the view as one self-contained file, opened from disk (file://) with no server and
no network: BokehJS is written inside it (Bokeh's INLINE resources), the data too.

A plan's page shows the paths, no-fly zones and threats, and its time slider flies the vehicles
along their planned paths at their planned speeds (the threats appear at their known_s and move);
a replay's page flies the recorded tracks instead, with the separation warnings the live view
would have raised and the flight's re-plans and swaps as their time passes.
"""
from __future__ import annotations

import os

from bokeh.embed import file_html
from bokeh.resources import INLINE

from .page import build_page
from .recorded import RecordedFlight, read_recorded
from .scene import build_scene
from .timeline import attach_timeline, planned_flight, warning_intervals


def page_document(scenario, plan, *, recorded: RecordedFlight | str | os.PathLike | None = None, events=(),
                  tiles: str | None = None, warn_margin_m: float = 0.0):
    """The page's layout for a plan (``recorded`` None: the planned flight on the slider) or a
    recorded flight (a RecordedFlight, or a path :func:`gcs.view.recorded.read_recorded` reads);
    ``events``: the flight's events (gcs.flight.observer.FlightEvent) besides its warnings."""
    scene = build_scene(scenario, plan, tiles=tiles is not None)
    flight = planned_flight(plan) if recorded is None and plan is not None else recorded
    if isinstance(flight, (str, os.PathLike)):
        flight = read_recorded(flight, scenario)
    page = build_page(scene, live=False, tiles=tiles, end_s=flight.end_s if flight is not None else None)
    if flight is not None:
        warns, spans = (warning_intervals(scenario, plan, flight, warn_margin_m) if plan is not None and
                        flight.source != "plan" and len(flight.tracks) > 1 else ([], []))
        allev = sorted(list(events) + list(flight.events) + warns, key=lambda e: e.t_s)
        attach_timeline(page, flight, allev, spans)
    return page


def write_plan_html(scenario, plan, path, *, recorded=None, events=(), tiles: str | None = None,
                    warn_margin_m: float = 0.0) -> str:
    """Write the page (:func:`page_document`) as one self-contained HTML file; returns its path."""
    page = page_document(scenario, plan, recorded=recorded, events=events, tiles=tiles, warn_margin_m=warn_margin_m)
    title = f"{scenario.name}: " + ("recorded flight" if recorded is not None else "plan")
    text = file_html(page.layout, INLINE, title)
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)
    return path

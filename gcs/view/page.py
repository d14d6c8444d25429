"""The web view's page, built with Bokeh: the map (terrain, contours, no-fly zones, threats,
planned and re-planned paths, the vehicles with their trails, separation warnings) beside the
fleet's table, the time slider and the list of events.

:func:`build_page` makes the models; :class:`Page` holds the data sources the live server
(:mod:`gcs.view.server`) and the standalone page (:mod:`gcs.view.standalone`) fill.  Each
renderer and widget has a ``name`` (``vehicles``, ``trails``, ``threats``, ``warnings``,
``trails new``, ``replanned``, ``paths``, ``starts``, ``goals``, ``nofly``, ``table``, ``time``, ``status``, ``events``),
so a script or a test finds it with ``Bokeh.documents[0].get_model_by_name(name)``.  Each kind of
thing is one renderer over one source (the paths are one multi-line, a row per vehicle; the trails
two, ``trails`` and ``trails new``): the page's cost grows with its renderers and models (the browser
paints each, the server walks them all for every message), not with the vehicles.  Coordinates are the scene's
frame (:class:`gcs.view.scene.Frame`), headings degrees clockwise from north, altitudes m above
the datum in the table.
"""
from __future__ import annotations

import html
import math
from dataclasses import dataclass

import numpy as np

from bokeh.layouts import column, row
from bokeh.models import (ColumnDataSource, CustomJS, Div, HoverTool, Legend, LegendItem, Range1d, Slider, Toggle,
                          WMTSTileSource)
from bokeh.plotting import figure

from ..flight.observer import EventKind
from .scene import Scene, threat_rows

MAP_PX = (860, 760)
EVENTS_SHOWN = 40
VEHICLE_COLUMNS = ("sysid", "x", "y", "angle", "colour", "label", "short", "t_s", "alt_m", "heading_deg", "mode",
                   "item", "armed")
NUMERIC = frozenset(("x", "y", "angle", "t_s", "alt_m", "heading_deg"))  # sent as binary arrays, not JSON lists
FULL_LABELS = 12  # past this many vehicles a marker is labelled by its sysid only
EVENT_CLASS = {EventKind.SEPARATION: "warning", EventKind.SEPARATION_CLEAR: "clear", EventKind.THREAT: "threat",
               EventKind.REPLAN: "replan", EventKind.SWAP: "swap", EventKind.ARRIVED: "arrived",
               EventKind.SEPARATION_ACTION: "action"}
EVENT_STYLE = ("<style>.ev{font:12px sans-serif;margin:1px 0}.ev.warning{color:#c00;font-weight:bold}"
               ".ev.threat{color:#808}.ev.replan,.ev.swap{color:#05a}.ev.clear{color:#070}"
               ".ev.action{color:#a50;font-weight:bold}</style>")


@dataclass
class Page:
    """The page's layout and the sources that move."""

    layout: object
    fig: object
    vehicles: ColumnDataSource
    threats: ColumnDataSource
    warnings: ColumnDataSource
    replanned: ColumnDataSource
    slider: Slider
    follow: Toggle
    status: Div
    table: Div
    events: Div
    scene: Scene
    trails: ColumnDataSource      # xs, ys, colour, sysid: each vehicle's trail (live: its older part)
    trails_new: ColumnDataSource  # live: each vehicle's trail from the older part on (gcs.view.trails)
    ack: ColumnDataSource | None = None  # live: {"seen": [the vehicles' updates the browser has drawn]}


def empty_vehicles() -> dict:
    return columns_of([])


def empty_trails() -> dict:
    return {"xs": [], "ys": [], "colour": [], "sysid": []}


def vehicle_row(scene: Scene, sysid: int, x: float, y: float, t_s: float, z_km: float, heading: float | None,
                mode: str = "", item: int = -1, armed: bool | None = None) -> dict:
    """One row of the vehicles' source (page coordinates ``x``, ``y``)."""
    h = float("nan") if heading is None else float(heading)
    label = f"UAV {sysid} {1000 * z_km:.0f} m" + (f" {mode}" if mode else "") + (f" #{item}" if item >= 0 else "")
    return {"sysid": sysid, "x": x, "y": y, "angle": 0.0 if heading is None else -math.radians(h),
            "colour": scene.colour(sysid), "label": label, "short": str(sysid), "t_s": round(t_s, 1), "alt_m": round(1000 * z_km, 1),
            "heading_deg": h, "mode": mode or "-", "item": str(item) if item >= 0 else "-", "armed": "-" if armed is None else
            ("yes" if armed else "no")}


def columns_of(rows: list[dict], keys=VEHICLE_COLUMNS) -> dict:
    """The rows as the vehicles' source's columns (the numbers as float arrays)."""
    return {k: np.array([r[k] for r in rows], float) if k in NUMERIC else [r[k] for r in rows] for k in keys}


FLEET_HEAD = ("UAV", "t (s)", "alt (m)", "heading (deg)", "mode", "item", "armed")
TABLE_STYLE = ("<style>table.fleet{font:12px sans-serif;border-collapse:collapse;width:100%}"
               "table.fleet td,table.fleet th{padding:2px 6px;border-bottom:1px solid #ddd;text-align:right}"
               "table.fleet th{background:#f4f4f4}</style>")


def fleet_html(rows: list[dict]) -> str:
    """The fleet's table (one row per vehicle, its colour beside its sysid) as HTML."""
    def cell(r):
        h = r["heading_deg"]
        sw = f'<span style="color:{r["colour"]}">&#9650;</span> '
        return (f"<tr><td>{sw}{r['sysid']}</td><td>{r['t_s']:.1f}</td><td>{r['alt_m']:.0f}</td>"
                f"<td>{'-' if h != h else f'{h:.0f}'}</td><td>{html.escape(str(r['mode']))}</td><td>{r['item']}</td>"
                f"<td>{r['armed']}</td></tr>")
    head = "".join(f"<th>{h}</th>" for h in FLEET_HEAD)
    return TABLE_STYLE + f'<table class="fleet"><tr>{head}</tr>' + "".join(map(cell, rows)) + "</table>"


def events_html(events, t_s: float | None = None) -> str:
    """The events list (newest first; up to ``t_s`` when given) as the events panel's HTML."""
    shown = [e for e in events if t_s is None or e.t_s <= t_s + 1e-6][-EVENTS_SHOWN:]
    items = "".join(f'<div class="ev {EVENT_CLASS.get(e.kind, "")}">{e.t_s:7.0f} s &nbsp;{html.escape(e.text)}</div>'
                    for e in reversed(shown))
    return EVENT_STYLE + "<b>events</b>" + (items or '<div class="ev">none yet</div>')


def _map(scene: Scene, tiles: str | None):
    x0, y0, x1, y1 = scene.bounds
    pad = 0.03 * max(x1 - x0, y1 - y0)
    fig = figure(width=MAP_PX[0], height=MAP_PX[1], match_aspect=True, title=scene.title,
                 x_range=Range1d(x0 - pad, x1 + pad), y_range=Range1d(y0 - pad, y1 + pad),
                 tools="pan,wheel_zoom,box_zoom,reset,save", active_scroll="wheel_zoom", output_backend="canvas")
    fig.xaxis.axis_label = f"east ({scene.frame.units})"
    fig.yaxis.axis_label = f"north ({scene.frame.units})"
    if tiles:
        fig.add_tile(WMTSTileSource(url=tiles, attribution=f"basemap: {html.escape(tiles)}"))
    fig.image_rgba(image=[scene.terrain_rgba], x=x0, y=y0, dw=x1 - x0, dh=y1 - y0, name="terrain",
                   dw_units="data", dh_units="data")
    fig.rect(x=(x0 + x1) / 2, y=(y0 + y1) / 2, width=x1 - x0, height=y1 - y0, fill_alpha=0, line_color="#555")
    fig.multi_line(xs="xs", ys="ys", source=ColumnDataSource(scene.contours), line_color="#8b4513", line_alpha=0.6,
                   line_width=0.8, name="contours")
    fig.text(x="x", y="y", text="text", source=ColumnDataSource(scene.contour_labels), text_font_size="8pt",
             text_color="#8b4513", text_align="center", text_baseline="middle")
    nf = fig.circle(x="x", y="y", radius="r", source=ColumnDataSource(scene.no_fly), fill_color="red",
                    fill_alpha=0.15, line_color="red", line_width=1.5, name="nofly")
    fig.text(x="x", y="y", text="text", source=ColumnDataSource(scene.no_fly), text_font_size="8pt",
             text_color="darkred", text_align="center")
    return fig, nf


def build_page(scene: Scene, *, live: bool, tiles: str | None = None, end_s: float | None = None) -> Page:
    """The page's models for ``scene``: ``live`` (a flight being flown: the slider follows it)
    or not (a plan, or a recorded flight of ``end_s`` s)."""
    fig, nf = _map(scene, tiles)
    vs = scene.vehicles
    pr = fig.multi_line(xs="xs", ys="ys", line_color="colour", line_width=2, line_dash="dashed", line_alpha=0.9,
                        name="paths", source=ColumnDataSource({"xs": [v["xs"] for v in vs], "ys": [v["ys"] for v in vs],
                                                               "colour": [v["colour"] for v in vs],
                                                               "sysid": [v["sysid"] for v in vs]}))
    for name, k, marker, size in (("starts", 0, "circle", 9), ("goals", -1, "star", 15)):
        fig.scatter(x=[v["xs"][k] for v in vs], y=[v["ys"][k] for v in vs], fill_color=[v["colour"] for v in vs],
                    marker=marker, size=size, line_color="black", name=name)
    items = [LegendItem(label=v["label"], renderers=[pr], index=i) for i, v in enumerate(vs)]
    replanned = ColumnDataSource({"xs": [], "ys": [], "colour": []})
    fig.multi_line(xs="xs", ys="ys", line_color="colour", source=replanned, line_dash="dashed", line_width=2.2,
                   name="replanned")
    threats = ColumnDataSource(threat_rows(scene, 0.0))
    th = fig.circle(x="x", y="y", radius="r", source=threats, fill_color="purple", fill_alpha=0.18,
                    line_color="purple", line_width=2, name="threats")
    fig.text(x="lx", y="ly", text="text", source=threats, text_font_size="8pt", text_color="purple",
             text_baseline="bottom", text_align="align", background_fill_color="white", background_fill_alpha=0.85)
    trails, trails_new = ColumnDataSource(empty_trails()), ColumnDataSource(empty_trails())
    for src, name in ((trails, "trails"), (trails_new, "trails new")):
        fig.multi_line(xs="xs", ys="ys", line_color="colour", line_width=4, line_alpha=0.75, line_cap="round",
                       line_join="round", source=src, name=name)
    warnings = ColumnDataSource({"x0": [], "y0": [], "x1": [], "y1": [], "text": []})
    fig.segment(x0="x0", y0="y0", x1="x1", y1="y1", line_color="red", line_width=3, line_dash="dotted",
                source=warnings, name="warnings")
    vehicles = ColumnDataSource(empty_vehicles())
    vr = fig.scatter(x="x", y="y", marker="triangle", size=16, angle="angle", fill_color="colour",
                     line_color="black", source=vehicles, name="vehicles")
    fig.text(x="x", y="y", text="label" if len(scene.vehicles) <= FULL_LABELS else "short", source=vehicles,
             x_offset=10, y_offset=-6, text_font_size="9pt",
             background_fill_color="white", background_fill_alpha=0.7)
    fig.add_tools(HoverTool(renderers=[vr], tooltips=[("UAV", "@sysid"), ("t", "@t_s s"), ("alt", "@alt_m m"),
                                                      ("heading", "@heading_deg{0} deg"), ("mode", "@mode"),
                                                      ("item", "@item"), ("armed", "@armed")]))
    extra = [LegendItem(label="no-fly zone", renderers=[nf])] if scene.no_fly["x"] else []
    if scene.threats:
        extra.append(LegendItem(label="threat (from its known_s)", renderers=[th]))
    if len(items) <= 12:
        fig.add_layout(Legend(items=items + extra, ncols=3, label_text_font_size="8pt", border_line_alpha=0), "below")
    end = end_s if end_s is not None else max(scene.horizon_s, 1.0)
    slider = Slider(start=0.0, end=max(end, 1.0), value=0.0, step=1.0, title="time since start (s)",
                    width=350 if live else 520, name="time")
    follow = Toggle(label="follow the flight", active=live, name="follow", visible=live, width=150)
    status = Div(text=status_text(scene, 0.0, "live" if live else "plan", 0, 0), name="status", width=520, height=40)
    table = Div(text=fleet_html([]), name="table", width=520, height=260, styles={"overflow-y": "auto"})
    events = Div(text=events_html([]), name="events", width=520, height=300, styles={"overflow-y": "auto"})
    side = column(status, row(slider, follow), table, events)
    layout = row(fig, side)
    page = Page(layout, fig, vehicles, threats, warnings, replanned, slider, follow, status, table, events, scene,
                trails, trails_new)
    if live:
        page.ack = ColumnDataSource({"seen": [0]}, name="ack")
        vehicles.js_on_change("data", CustomJS(args={"ack": page.ack}, code=ACK_JS))
    return page


# The live page tells the server how many updates of the vehicles it has drawn: counted as they
# come, told once the browser has painted (after its next animation frame), so the server sends
# the next one when this one is on the screen (gcs.view.server.LiveSession).
ACK_JS = """
cb_obj.__drawn = (cb_obj.__drawn || 0) + 1;
const n = cb_obj.__drawn;
requestAnimationFrame(() => setTimeout(() => { if (ack.data.seen[0] < n) ack.data = {seen: [n]}; }, 0));
"""


def status_text(scene: Scene, t_s: float, what: str, vehicles: int, warnings: int) -> str:
    """The status line: the time shown, ``what`` is shown (live, a past time of the live flight,
    a recorded flight, a plan), the vehicles, the warnings then."""
    warn = f' &middot; <b style="color:#c00">{warnings} separation warning(s)</b>' if warnings else ""
    return (f"<b>t = {t_s:.0f} s</b> &middot; {what} &middot; {vehicles} vehicle(s){warn}<br><small>map in "
            f"{scene.frame.units} (x east, y north), altitudes m above the datum, times s since the start</small>")

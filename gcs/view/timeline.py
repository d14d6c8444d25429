"""A flight known from start to end on the page's time slider: a recorded flight
(:mod:`gcs.view.recorded`) or, for a plan, the vehicles flying their planned paths at their
planned speeds.  The page's own script (``SLIDER_JS``, run by BokehJS in the browser, no server
needed) puts each vehicle where it was at the slider's time, draws its trail up to then, moves
the threats that exist then, shows the events up to then and the separation warnings in force.

The separation warnings of a recorded flight are those the live view would have raised: the
same :class:`gcs.flight.watch.SeparationWatch`, run over the tracks every ``step_s``.
Positions in the scene's frame, times s since the start.
"""
from __future__ import annotations

import numpy as np
from bokeh.models import ColumnDataSource, CustomJS

from ..flight.observer import EventKind, FlightEvent, VehicleState
from ..flight.watch import SeparationWatch
from .page import EVENT_CLASS, EVENT_STYLE, EVENTS_SHOWN, FLEET_HEAD, TABLE_STYLE, Page
from .recorded import RecordedFlight, RecordedTrack
from .scene import Scene, threat_defs

MAX_POINTS = 1500  # samples per vehicle sent to the page (a trail point every ~1 s of a 25 min flight)


def planned_flight(plan, step_s: float = 2.0) -> RecordedFlight:
    """Every vehicle flying its planned path at its planned speed with its start delay
    (planner.positions_at), sampled every ``step_s``, mode "planned"."""
    from planner import positions_at  # deferred: the planner's package loads scipy; a recorded flight needs none

    tracks = {}
    for v in plan.vehicles:
        t = np.arange(0.0, v.arrival_s + step_s, step_s)
        p = positions_at(v.path_km, v.speed_m_s, t, v.start_delay_s, v.hold_vertex)
        tracks[v.sysid] = RecordedTrack(v.sysid, t, p[:, 0], p[:, 1], p[:, 2], mode=["planned"] * len(t))
    return RecordedFlight(tracks, "plan")


def warning_intervals(scenario, plan, flight: RecordedFlight, warn_margin_m: float = 0.0, step_s: float = 1.0):
    """The separation warnings of ``flight`` as the live view raises them: (events, [(a, b, t0,
    t1)]) from a :class:`SeparationWatch` on the plan's d_ss(t) fed every ``step_s``."""
    c = scenario.constraints
    horizon = max(v.arrival_s for v in plan.vehicles)
    watch = SeparationWatch(c.safe_distance_km, c.final_safe_distance_km, c.final_phase_fraction * horizon,
                            warn_margin_m / 1000.0)
    arrival = {v.sysid: v.arrival_s for v in plan.vehicles}
    events, open_, spans = [], {}, []
    for t in np.arange(0.0, flight.end_s + step_s, step_s):
        states = {}
        for s, tr in flight.tracks.items():
            if len(tr.t_s) and tr.t_s[0] <= t:
                pos = [float(np.interp(t, tr.t_s, a)) for a in (tr.x_km, tr.y_km, tr.z_km)]
                states[s] = VehicleState(s, float(t), *pos, arrived=t >= min(tr.t_s[-1], arrival.get(s, np.inf)))
        for e in watch.update(states):
            events.append(e)
            if e.kind is EventKind.SEPARATION:
                open_[e.sysids] = e.t_s
            elif e.sysids in open_:
                spans.append((*e.sysids, open_.pop(e.sysids), e.t_s))
    spans += [(*k, t0, np.inf) for k, t0 in open_.items()]
    return events, spans


def _decimated(tr: RecordedTrack) -> np.ndarray:
    n = len(tr.t_s)
    return np.unique(np.concatenate([np.linspace(0, n - 1, min(n, MAX_POINTS)).astype(int), [n - 1]])) if n else \
        np.zeros(0, int)


def flight_source(scene: Scene, flight: RecordedFlight) -> ColumnDataSource:
    """One row per vehicle: its samples (decimated to ``MAX_POINTS``) in the scene's frame."""
    cols = {k: [] for k in ("sysid", "colour", "t", "x", "y", "z", "h", "mode", "item")}
    for s, tr in sorted(flight.tracks.items()):
        k = _decimated(tr)
        x, y = scene.frame.xy(tr.x_km[k], tr.y_km[k])
        cols["sysid"].append(s)
        cols["colour"].append(scene.colour(s))
        for name, a in (("t", tr.t_s[k]), ("x", x), ("y", y), ("z", tr.z_km[k]), ("h", tr.headings()[k])):
            cols[name].append(np.asarray(a, float).tolist())
        cols["mode"].append([tr.mode[i] for i in k] if tr.mode is not None else [])
        cols["item"].append([int(tr.item[i]) for i in k] if tr.item is not None else [])
    return ColumnDataSource(cols)


def attach_timeline(page: Page, flight: RecordedFlight, events: list[FlightEvent] = (), spans=()) -> None:
    """Make ``page``'s slider run over ``flight`` (its end the flight's end), with ``events``
    listed as their time passes and the warnings ``spans`` ((a, b, t0, t1)) drawn in force."""
    scene = page.scene
    page.slider.end = max(flight.end_s, 1.0)
    ev = ColumnDataSource({"t": [e.t_s for e in events], "text": [e.text for e in events],
                           "cls": [EVENT_CLASS.get(e.kind, "") for e in events]})
    warn = ColumnDataSource({"a": [w[0] for w in spans], "b": [w[1] for w in spans], "t0": [w[2] for w in spans],
                             "t1": [w[3] if np.isfinite(w[3]) else 1e12 for w in spans]})
    args = dict(slider=page.slider, rec=flight_source(scene, flight), tdefs=ColumnDataSource(threat_defs(scene)),
                evs=ev, warn=warn, vehicles=page.vehicles, trails=page.trails, threats=page.threats,
                warnings=page.warnings, status=page.status, events=page.events, table=page.table,
                table_style=TABLE_STYLE, table_head=list(FLEET_HEAD), units=scene.frame.units,
                style=EVENT_STYLE, shown=EVENTS_SHOWN, kind="plan" if flight.source == "plan" else "recorded flight")
    cb = CustomJS(args=args, code=SLIDER_JS)
    page.slider.js_on_change("value", cb)
    page.fig.js_on_event("document_ready", cb)


SLIDER_JS = """
const t = slider.value, R = rec.data, n = R.sysid.length;
const V = {sysid: [], x: [], y: [], angle: [], colour: [], label: [], short: [], t_s: [], alt_m: [], heading_deg: [],
           mode: [], item: [], armed: []};
const S = {xs: [], ys: [], colour: [], sysid: []};
const at = {};
function index(ts, v) {  // the last sample at or before v
  let lo = 0, hi = ts.length - 1;
  if (v <= ts[0]) return 0;
  if (v >= ts[hi]) return hi;
  while (hi - lo > 1) { const m = (lo + hi) >> 1; if (ts[m] <= v) lo = m; else hi = m; }
  return lo;
}
for (let i = 0; i < n; i++) {
  const ts = R.t[i], xs = R.x[i], ys = R.y[i], zs = R.z[i], hs = R.h[i];
  if (!ts.length || t < ts[0]) continue;
  const k = index(ts, t), k1 = Math.min(k + 1, ts.length - 1);
  const u = k1 > k ? Math.min(Math.max((t - ts[k]) / (ts[k1] - ts[k]), 0), 1) : 0;
  const x = xs[k] + u * (xs[k1] - xs[k]), y = ys[k] + u * (ys[k1] - ys[k]), z = zs[k] + u * (zs[k1] - zs[k]);
  const TX = Array.from(xs.slice(0, k + 1)), TY = Array.from(ys.slice(0, k + 1));
  TX.push(x); TY.push(y);  // its trail up to the slider's time
  S.xs.push(TX); S.ys.push(TY); S.colour.push(R.colour[i]); S.sysid.push(R.sysid[i]);
  const h = hs[k], mode = R.mode[i].length ? R.mode[i][k] : "-", item = R.item[i].length ? R.item[i][k] : -1;
  at[R.sysid[i]] = [x, y];
  V.sysid.push(R.sysid[i]); V.x.push(x); V.y.push(y); V.angle.push(isFinite(h) ? -h * Math.PI / 180 : 0);
  V.colour.push(R.colour[i]); V.t_s.push(Math.round(t * 10) / 10); V.alt_m.push(Math.round(z * 10000) / 10);
  V.heading_deg.push(h); V.mode.push(mode); V.item.push(item >= 0 ? String(item) : "-"); V.armed.push("-");
  V.short.push(String(R.sysid[i]));
  V.label.push("UAV " + R.sysid[i] + " " + Math.round(z * 1000) + " m" + (mode !== "-" ? " " + mode : "") +
               (item >= 0 ? " #" + item : ""));
}
const D = tdefs.data, T = {x: [], y: [], r: [], lx: [], ly: [], align: [], text: []};
for (let i = 0; i < D.x.length; i++) {
  if (t < D.known_s[i] || (D.until_s[i] >= 0 && t > D.until_s[i])) continue;
  const dt = t - D.known_s[i];
  const cx = D.x[i] + D.vx[i] * dt, cy = D.y[i] + D.vy[i] * dt;
  const east = cx <= D.mid[i];
  T.x.push(cx); T.y.push(cy); T.r.push(D.r[i]); T.lx.push(cx + (east ? 0.72 : -0.72) * D.r[i]);
  T.ly.push(cy + 0.72 * D.r[i]); T.align.push(east ? "left" : "right");
  T.text.push(D.text[i]);
}
const W = warn.data, X = {x0: [], y0: [], x1: [], y1: [], text: []};
for (let i = 0; i < W.a.length; i++) {
  const p = at[W.a[i]], q = at[W.b[i]];
  if (W.t0[i] <= t && t < W.t1[i] && p && q) {
    X.x0.push(p[0]); X.y0.push(p[1]); X.x1.push(q[0]); X.y1.push(q[1]); X.text.push("UAV " + W.a[i] + " - UAV " + W.b[i]);
  }
}
const E = evs.data, rows = [];
for (let i = E.t.length - 1; i >= 0 && rows.length < shown; i--) {
  if (E.t[i] > t + 1e-6) continue;
  const txt = String(E.text[i]).replace(/&/g, "&amp;").replace(/</g, "&lt;");
  rows.push('<div class="ev ' + E.cls[i] + '">' + String(Math.round(E.t[i])).padStart(7) + " s &nbsp;" + txt + "</div>");
}
vehicles.data = V; trails.data = S; threats.data = T; warnings.data = X;
let tab = table_style + '<table class="fleet"><tr>' + table_head.map((h) => "<th>" + h + "</th>").join("") + "</tr>";
for (let i = 0; i < V.sysid.length; i++) {
  const h = V.heading_deg[i];
  tab += '<tr><td><span style="color:' + V.colour[i] + '">&#9650;</span> ' + V.sysid[i] + "</td><td>" +
    V.t_s[i].toFixed(1) + "</td><td>" + V.alt_m[i].toFixed(0) + "</td><td>" + (isFinite(h) ? h.toFixed(0) : "-") +
    "</td><td>" + V.mode[i] + "</td><td>" + V.item[i] + "</td><td>" + V.armed[i] + "</td></tr>";
}
table.text = tab + "</table>";
events.text = style + "<b>events</b>" + (rows.length ? rows.join("") : '<div class="ev">none yet</div>');
const warn_txt = X.x0.length ? ' &middot; <b style="color:#c00">' + X.x0.length + " separation warning(s)</b>" : "";
status.text = "<b>t = " + Math.round(t) + " s</b> &middot; " + kind + " &middot; " + V.sysid.length +
  " vehicle(s)" + warn_txt + "<br><small>map in " + units +
  " (x east, y north), altitudes m above the datum, times s since the start</small>";
"""

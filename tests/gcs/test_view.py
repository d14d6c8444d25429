"""The web view's parts without a browser: the separation watch, the live fleet's store, the feed
from a replay's flight logs, recorded flights and their readers, the scene, the standalone page,
and the command's one-line errors.  Expected values are computed here from the test's own data."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from planner import load_scenario
from planner.replan_threat import Threat

from gcs.app.live import ReplayFeed, responder_events
from gcs.app.tracks import write_track_csv
from gcs.flight.dynamic import ReplanEvent, SwapRecord
from gcs.flight.observer import EventKind, FlightEvent, VehicleState, state_from_log
from gcs.flight.vehicle_run import FlightLog
from gcs.flight.watch import SeparationWatch
from gcs.mission.geodesy import latlon_e7_to_local, local_to_latlon_e7
from gcs.view import recorded
from gcs.view.scene import Frame, build_scene, hillshade, threat_rows
from gcs.view.state import FleetState, Cursor

from tests.support.cli_helpers import REPO, error_line, run

SCENARIO2 = REPO / "missions" / "paper_scenario2.toml"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENARIO2)


def _st(s, t, x, y, z=0.5, arrived=False):
    return VehicleState(s, t, x, y, z, arrived=arrived)


def test_separation_watch_warns_once_clears_with_hysteresis_and_follows_d_ss():
    w = SeparationWatch(D_km=1.0, d_km=0.2, t_lm_s=100.0, margin_km=0.1)
    ev = w.update({1: _st(1, 10, 0, 0), 2: _st(2, 10, 1.05, 0)})  # 1.05 < 1.0 + 0.1
    assert [(e.kind, e.sysids) for e in ev] == [(EventKind.SEPARATION, (1, 2))]
    assert "1.050 km apart" in ev[0].text and "within d_ss 1.000 km + 100 m" in ev[0].text
    assert w.update({1: _st(1, 11, 0, 0), 2: _st(2, 11, 1.0, 0)}) == []  # still warned: not again
    assert w.update({1: _st(1, 12, 0, 0), 2: _st(2, 12, 1.11, 0)}) == []  # inside the hysteresis
    ev = w.update({1: _st(1, 13, 0, 0), 2: _st(2, 13, 1.2, 0)})
    assert [e.kind for e in ev] == [EventKind.SEPARATION_CLEAR]
    # after T_lm, d = 0.2 km applies: 0.5 km apart is fine, 0.25 km is not
    assert w.update({1: _st(1, 150, 0, 0), 2: _st(2, 150, 0.5, 0)}) == []
    assert [e.kind for e in w.update({1: _st(1, 151, 0, 0), 2: _st(2, 151, 0, 0.25)})] == [EventKind.SEPARATION]
    # both at their goals: no longer watched, so the warning ends
    ev = w.update({1: _st(1, 160, 0, 0, arrived=True), 2: _st(2, 160, 0, 0.1, arrived=True)})
    assert [e.kind for e in ev] == [EventKind.SEPARATION_CLEAR] and "both at their goals" in ev[0].text
    assert w.update({1: _st(1, 161, 0, 0, arrived=True), 2: _st(2, 161, 0, 0.05, arrived=True)}) == []


def test_fleet_state_gives_each_reader_only_what_is_new():
    fs = FleetState(trail_step_s=1.0)
    a, b = Cursor(), Cursor()
    fs.on_states([_st(1, 0.0, 0, 0), _st(2, 0.0, 5, 5)])
    fs.on_states([_st(1, 0.5, 0.01, 0)])  # under the trail step: the state moves, the trail does not
    fs.on_states([_st(1, 1.0, 0.02, 0), _st(2, 1.0, 5, 5.02)])
    u = fs.since(a)
    assert u.states[1].x_km == 0.02 and u.t_s == 1.0
    assert u.trail == {1: [(0.0, 0, 0), (1.0, 0.02, 0)], 2: [(0.0, 5, 5), (1.0, 5, 5.02)]}
    assert fs.since(a) is None  # nothing new
    fs.on_states([_st(1, 2.0, 0.04, 0)])
    fs.on_event(FlightEvent(EventKind.SEPARATION, 2.0, "close", (1, 2)))
    u = fs.since(a)
    assert u.trail == {1: [(2.0, 0.04, 0)]} and [e.text for e in u.events] == ["close"]  # on from its last point
    assert u.warned == {(1, 2)}
    ub = fs.since(b)  # a reader that comes late gets the whole trail at once
    assert len(ub.trail[1]) == 3 and len(ub.events) == 1
    fs.on_event(FlightEvent(EventKind.SEPARATION_CLEAR, 3.0, "apart", (1, 2), {1: np.zeros((2, 3))}))
    u = fs.since(a)
    assert u.warned == set() and set(u.paths) == {1}
    x, y, z, h = fs.positions_at(1.5)[1]
    assert (x, y) == pytest.approx((0.03, 0.0)) and h == pytest.approx(90.0)  # flying east


def test_state_from_log_and_the_feed_from_flight_logs(scenario):
    lat, lon = local_to_latlon_e7(np.array([1.0, 2.0]), np.array([3.0, 3.5]), scenario.origin)
    alt = scenario.origin.alt_m + 400.0
    logs = {}
    for s, (la, lo) in zip((1, 2), zip(lat, lon)):
        lg = FlightLog(s, goal_seq=9)
        lg.samples = [(100.0, int(la), int(lo), alt, 400.0)]
        lg.start_s, lg.heading_deg, lg.mode, lg.armed, lg.current_seq = 90.0, 45.0, "AUTO", True, 4
        logs[s] = lg

    class Observer:
        def __init__(self):
            self.states, self.events = [], []

        def on_states(self, st):
            self.states += st

        def on_event(self, e):
            self.events.append(e)

    obs, now = Observer(), [0.0]
    ev = ReplanEvent(5.0, ["storm"], t_s=8.0, cpu_s=0.5, message="UAV 2 re-planned", replanned=[2],
                     new_paths={2: np.ones((3, 3))})

    class Responder:
        events = [ev]

    feed = ReplayFeed(obs, scenario, _plan2(), responder=Responder(), warn_margin_m=5000, interval_s=1.0,
                      clock=lambda: now[0])
    feed(1, logs[1])
    assert [s.sysid for s in obs.states] == [1]
    st = obs.states[0]
    want = latlon_e7_to_local(int(lat[0]), int(lon[0]), scenario.origin)
    assert (st.x_km, st.y_km) == pytest.approx((float(want[0]), float(want[1])), abs=1e-9)
    assert st.z_km == pytest.approx(0.4) and st.t_s == 10.0 and (st.heading_deg, st.mode, st.item, st.armed) == \
        (45.0, "AUTO", 4, True)
    feed(2, logs[2])  # within the interval: held back
    assert len(obs.states) == 1
    now[0] = 1.5
    feed(2, logs[2])
    assert [s.sysid for s in obs.states] == [1, 2]
    kinds = [e.kind for e in obs.events]
    assert EventKind.SEPARATION in kinds  # 1.1 km apart < 1 km + 5 km margin
    assert kinds.count(EventKind.THREAT) == 1 and kinds.count(EventKind.REPLAN) == 1
    rp = next(e for e in obs.events if e.kind is EventKind.REPLAN)
    assert rp.sysids == (2,) and set(rp.paths) == {2} and rp.t_s == 8.0
    ev.swaps.append(SwapRecord(2, True, 70.0, 0.05, "UAV 2: new path; new mission active from item 3"))
    now[0] = 3.0
    feed(2, logs[2])
    assert [e.kind for e in obs.events].count(EventKind.SWAP) == 1  # the swap told once, when it came
    assert state_from_log(FlightLog(3, goal_seq=1), feed._to_local) is None


def _plan2():
    from planner import PlanResult, VehiclePlan

    p = np.array([[0.0, 0.0, 0.1], [10.0, 10.0, 1.0]])
    return PlanResult("t", "mmaco-de", True, "", (VehiclePlan(1, p, 14.2, 14.2, 20.0, 710.0),
                                                 VehiclePlan(2, p + [0, 1, 0], 14.2, 14.2, 20.0, 710.0)),
                      1, 1.0, 0.5, 0.0, {1: [14.2], 2: [14.2]}, 1, 0.1)


def test_responder_events_after_the_flight_tell_everything_at_its_time():
    ev = ReplanEvent(420.0, ["SAM"], t_s=425.0, message="ok", replanned=[1], new_paths={1: np.zeros((2, 3))})
    ev.swaps = [SwapRecord(1, True, 470.0, 0.04, "UAV 1: new path"), SwapRecord(3, False, 471.0, 1.0, "UAV 3: swap failed")]
    out = responder_events([ev], math.inf, {})
    assert [(e.kind, e.t_s) for e in out] == [(EventKind.THREAT, 420.0), (EventKind.REPLAN, 425.0),
                                              (EventKind.SWAP, 470.0), (EventKind.SWAP, 471.0)]
    assert out[2].paths and not out[3].paths  # a failed swap draws no new path


def test_recorded_flight_from_track_csvs_and_a_plugged_reader(tmp_path, scenario):
    t = np.arange(0.0, 10.0, 1.0)
    tr = np.column_stack([t, t * 0.1, np.zeros_like(t), np.full_like(t, 0.3)])
    write_track_csv(tmp_path / "track_uav2.csv", tr, np.zeros((len(t), 4)))
    fl = recorded.read_recorded(tmp_path, scenario)
    assert list(fl.tracks) == [2] and fl.end_s == 9.0
    np.testing.assert_allclose(fl.tracks[2].x_km, t * 0.1)
    np.testing.assert_allclose(fl.tracks[2].headings(), 90.0)  # east, from the course
    assert recorded.has_recording(tmp_path)
    (tmp_path / "empty").mkdir()
    with pytest.raises(recorded.RecordingError, match="no track_uav"):
        recorded.read_recorded(tmp_path / "empty")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "track_uav1.csv").write_text("t_s,x_km,y_km,z_km\n1,2,x,4\n")
    with pytest.raises(recorded.RecordingError, match="not numbers"):
        recorded.read_recorded(tmp_path / "bad")
    with pytest.raises(recorded.RecordingError, match="no reader for .fake"):
        recorded.read_recorded(tmp_path / "flight.fake")
    seen = []

    def reader(path, sc):
        seen.append((path, sc))
        return recorded.RecordedFlight({1: recorded.RecordedTrack(1, t, t, t, t, item=np.arange(10))}, path)

    recorded.register_reader(".fake", reader)
    try:
        (tmp_path / "flight.fake").write_text("x")
        assert recorded.has_recording(tmp_path / "flight.fake")
        fl = recorded.read_recorded(tmp_path / "flight.fake", scenario)
        assert seen == [(os.fspath(tmp_path / "flight.fake"), scenario)] and fl.tracks[1].item[3] == 3
    finally:
        recorded.READERS.pop(".fake")


def test_scene_hillshade_frame_and_threats(scenario):
    z = np.add.outer(np.zeros(20), np.linspace(0.0, 1.0, 20))  # rising to the east: a slope facing west
    flat = hillshade(np.zeros((20, 20)), (0.1, 0.1)).mean()
    # lit from the north-west: the west-facing slope brighter than flat ground, the east-facing darker
    assert hillshade(z, (0.1, 0.1)).mean() > flat > hillshade(-z, (0.1, 0.1)).mean()
    assert flat == pytest.approx(math.cos(math.radians(45.0)))  # the sun 45 deg up
    sc = build_scene(scenario, None, grid=60)
    assert sc.terrain_rgba.shape == (60, 60) and sc.terrain_rgba.dtype == np.uint32
    assert sc.contours["xs"] and len(sc.vehicles) == 3
    f = Frame(scenario.origin, mercator=True)
    x0, y0 = f.xy(0.0, 0.0)
    x1, y1 = f.xy(1.0, 0.0)
    assert float(x1 - x0) == pytest.approx(f.per_km(), rel=1e-3)  # 1 km east in Mercator metres there
    th = Threat("storm", 5.0, 5.0, 0.5, 2.0, known_s=100.0, velocity_km_s=(0.01, 0.0), until_s=300.0)
    sc.threats = [th]
    assert threat_rows(sc, 99.0)["x"] == [] and threat_rows(sc, 301.0)["x"] == []
    assert threat_rows(sc, 200.0)["x"] == [pytest.approx(6.0)]


def test_plan_html_is_self_contained(tmp_path, scenario):
    from planner import PlanResult

    from gcs.view.standalone import write_plan_html

    plan = PlanResult.load(REPO / "missions" / "paper_scenario2" / "plan.json")
    path = write_plan_html(scenario, plan, tmp_path / "plan.html")
    text = open(path, encoding="utf-8").read()
    assert "<script src=" not in text and "cdn.bokeh.org" not in text  # BokehJS inside, nothing fetched
    assert "Bokeh" in text and "time since start" in text


@pytest.mark.parametrize("argv, want", [
    (("view", "missing.toml"), "missing.toml"),
    (("view", str(SCENARIO2), "--tiles", "not-a-url"), "--tiles must be a tile URL"),
    (("view", str(SCENARIO2), "--port", "70000"), "must be in 0 .. 65535"),
    (("replay", str(SCENARIO2), "--mock", "--view", "--view-wait-s", "-1"), "--view-wait-s"),
])
def test_view_bad_input_is_one_line(capsys, argv, want):
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert want in error_line(err)


def test_a_basemap_puts_the_map_in_web_mercator_over_the_tiles(scenario):
    from bokeh.models import TileRenderer

    from gcs.view.standalone import page_document

    url = "http://127.0.0.1:8080/{z}/{x}/{y}.png"
    page = page_document(scenario, None, tiles=url)
    tiles = [r for r in page.fig.renderers if isinstance(r, TileRenderer)]
    assert len(tiles) == 1 and tiles[0].tile_source.url == url
    x0, y0, x1, y1 = page.scene.bounds
    assert x1 - x0 == pytest.approx(20.0 * page.scene.frame.per_km(), rel=0.01)  # 20 km wide, in metres
    assert page.fig.xaxis[0].axis_label == "east (Web Mercator m)"


def test_vehicle_monitor_asks_the_streams_and_keeps_the_log_of_a_mission_flown_elsewhere():
    from gcs.dialect import MAV, mavutil
    from gcs.flight.monitor import REASK_S, VehicleMonitor
    from gcs.mission.items import Mission, MissionItem

    items = tuple(MissionItem(i, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                              0, 0, 100.0) for i in range(4))  # the goal: item 3
    calls = []
    mon = VehicleMonitor(3, Mission(3, items), lambda s, log: calls.append((s, log.last_time_s)), rate_hz=4.0)
    out = mon.start(0.0)
    assert [(m.get_type(), m.command, m.param1, m.param2) for m in out] == \
        [("COMMAND_LONG", MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 250000.0)]
    ack = MAV.MAVLink_command_ack_message(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAV_RESULT_ACCEPTED)
    out = mon.on_message(ack, 0.1)  # the next request goes out at once
    assert [(m.command, m.param1) for m in out] == [(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_MISSION_CURRENT)]
    mon.on_message(MAV.MAVLink_command_ack_message(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAV_RESULT_DENIED), 0.2)
    assert mon.refused == ["mission item stream"] and mon.queue == []
    modes = mavutil.mode_mapping_byname(MAV.MAV_TYPE_QUADROTOR)
    mon.on_message(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_QUADROTOR, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                 MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV.MAV_MODE_FLAG_SAFETY_ARMED,
                                                 modes["AUTO"], MAV.MAV_STATE_ACTIVE, 3), 0.3)
    assert (mon.log.kind, mon.log.mode, mon.log.armed) == ("copter", "AUTO", True)

    def pos(t_ms, hdg=9000):
        return MAV.MAVLink_global_position_int_message(t_ms, -353632610, 1491652300, 684000, 100000, 0, 0, 0, hdg)

    for t_ms, now in ((50_000, 0.5), (50_250, 0.75), (50_100, 0.8)):  # the last one reordered: dropped
        mon.on_message(pos(t_ms), now)
    assert calls == [(3, 50.0), (3, 50.25)] and mon.log.start_s == 50.0 and mon.log.heading_deg == 90.0
    mon.on_message(pos(1_000, hdg=65535), 1.0)  # rebooted: its time goes on from where it was
    assert mon.log.last_time_s == 50.25 and mon.log.heading_deg is None
    mon.on_message(pos(1_500), 1.5)
    assert mon.log.last_time_s == pytest.approx(50.75)
    mon.on_message(MAV.MAVLink_mission_current_message(2), 1.6)
    assert mon.log.current_seq == 2 and not mon.log.arrived
    mon.on_message(MAV.MAVLink_mission_item_reached_message(3), 1.7)
    assert mon.log.arrived
    # streams flowing: nothing asked again; quiet for REASK_S: asked again
    assert mon.poll(REASK_S) == [] and mon.deadline == pytest.approx(1.5 + REASK_S)
    again = mon.poll(1.5 + REASK_S)
    assert [m.param1 for m in again] == [MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT]
    # on the ground before it is armed its time since the start stays 0; from its arming it counts
    mon = VehicleMonitor(4, Mission(4, items))
    for t_ms in (10_000, 11_000):
        mon.on_message(pos(t_ms), 0.0)
    assert mon.log.start_s == 11.0
    mon.on_message(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_QUADROTOR, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                 MAV.MAV_MODE_FLAG_SAFETY_ARMED, modes["GUIDED"], 4, 3), 0.0)
    for t_ms in (12_000, 13_000):
        mon.on_message(pos(t_ms), 0.0)
    assert mon.log.start_s == 11.0 and mon.log.armed


def test_separation_watch_armed_only_skips_vehicles_on_the_ground():
    w = SeparationWatch(D_km=1.0, d_km=0.2, t_lm_s=100.0, armed_only=True)
    on_ground = {1: VehicleState(1, 0, 0, 0, 0), 2: VehicleState(2, 0, 0.1, 0, 0, armed=True)}
    assert w.update(on_ground) == []
    flying = {1: VehicleState(1, 5, 0, 0, 0.1, armed=True), 2: VehicleState(2, 5, 0.1, 0, 0.1, armed=True)}
    assert [e.kind for e in w.update(flying)] == [EventKind.SEPARATION]
    ev = w.update({1: VehicleState(1, 6, 0, 0, 0), 2: flying[2]})  # one disarmed (landed): no longer watched
    assert [e.kind for e in ev] == [EventKind.SEPARATION_CLEAR] and "not both armed" in ev[0].text


def test_live_session_sends_only_what_changed(scenario):
    """A live page's tick without a browser: the columns that changed only, the trails' newest
    parts (moved onto the older parts, which keep the newest points, once one has its fill), the
    table and the status at most every TEXT_PERIOD_S of the fake clock, nothing again that did not
    change, the next update of the vehicles only once the browser has drawn the last (or
    ACK_WAIT_S on)."""
    from bokeh.document import Document

    from gcs.view import server
    from gcs.view.page import build_page

    scene = build_scene(scenario, _plan2(), grid=20)
    page, fs, now = build_page(scene, live=True), FleetState(trail_step_s=1.0), [0.0]
    doc = Document()
    sess = server.LiveSession(page, fs, clock=lambda: now[0])
    sess.trails.max_points, sess.trails.new_points = 5, 3
    doc.add_root(page.layout)
    sent = []
    doc.callbacks.on_change(lambda ev: sent.append(ev))
    names = {id(m): n for n, m in (("vehicles", page.vehicles), ("threats", page.threats), ("table", page.table),
                                    ("warnings", page.warnings), ("events", page.events), ("status", page.status),
                                    ("time", page.slider), ("trails", page.trails),
                                    ("trails new", page.trails_new))}

    assert server.TEXT_PERIOD_S == 1.0  # the wall times below

    def tick(t, dt_wall=0.5, mode="AUTO", drawn=True):  # {model: [the columns sent, or the kind of event]}
        now[0] += dt_wall
        fs.on_states([VehicleState(1, t, 1.0 + 0.02 * t, 3.0, 0.5, 90.0, mode, 4, True),
                      VehicleState(2, t, 2.0, 3.5 + 0.01 * t, 0.6, 0.0, "AUTO", 3, True)])
        sent.clear()
        sess.tick()
        if drawn:  # the browser tells it has drawn the vehicles' updates so far
            page.ack.data = {"seen": [sess._drawn[0]]}
        out = {}
        for e in sent:
            cols = getattr(e, "cols", None)
            out.setdefault(names.get(id(e.model), "?"), []).append(sorted(cols) if cols else type(e).__name__)
        return out

    def xs(src, s):
        d = src.data
        return [float(x) for row, q in zip(d["xs"], d["sysid"]) if q == s for x in row]

    tick(0.0)
    assert list(page.vehicles.data["sysid"]) == [1, 2] and "AUTO" in page.table.text
    got = tick(1.0)
    assert got["vehicles"] == [["t_s", "x", "y"]]  # the mode, heading, labels... unchanged: not sent
    assert "table" not in got and "status" not in got  # 0.5 s of wall time since they were drawn: held back
    assert "threats" not in got and "warnings" not in got and "events" not in got  # unchanged: not sent
    assert got["trails new"] == ["ColumnDataChangedEvent"] and "trails" not in got
    assert xs(page.trails_new, 1) == pytest.approx([1.0, 1.02]) and xs(page.trails, 1) == []
    got = tick(2.0)
    assert "table" in got and "2.0" in page.table.text  # a second of wall time on: drawn again
    tick(3.0)  # 4 points > 3: onto the older part, the newest part starts at its last point
    assert xs(page.trails, 1) == pytest.approx([1.0, 1.02, 1.04, 1.06]) and xs(page.trails_new, 1) == \
        pytest.approx([1.06])
    assert page.trails.data["sysid"] == page.trails_new.data["sysid"] == [1, 2]  # a row a vehicle
    for t in (4.0, 5.0, 6.0, 7.0):
        tick(t)
    assert xs(page.trails, 1) == pytest.approx([1.04, 1.06, 1.08, 1.10, 1.12])  # the newest TRAIL_POINTS
    assert xs(page.trails_new, 1) == pytest.approx([1.12, 1.14])
    assert tick(7.5, drawn=False)["vehicles"] == [["t_s", "x", "y"]]
    assert tick(7.6, drawn=False) == {}  # the browser has not drawn the last update: the next one waits
    assert tick(7.7, dt_wall=server.ACK_WAIT_S, drawn=False)["vehicles"] == [["t_s", "x", "y"]]  # ... so long
    page.ack.data = {"seen": [sess._drawn[0]]}
    got = tick(8.0, mode="RTL")  # a mode change goes out with the markers' labels
    assert "label" in got["vehicles"][0] and "mode" in got["vehicles"][0]
    sent.clear()
    sess.tick()  # nothing new: nothing sent until the held table's time comes
    assert sent == []
    now[0] += 1.0
    sess.tick()
    assert "RTL" in page.table.text


def _flight_folder_with_a_log(tmp_path, scenario, positions):
    """A flight's folder: plan.json (paper scenario 2's, its scenario beside it) and logs/fly.tlog
    holding each vehicle's HEARTBEAT and GLOBAL_POSITION_INT at ``positions`` ({sysid: [(t_s, x_km,
    y_km)]}), framed by pymavlink, as a gcs fly would have logged them."""
    import json
    import shutil

    from gcs.dialect import MAV, mavutil
    from gcs.link.tlog import TlogWriter

    folder = tmp_path / "flight"
    folder.mkdir()
    shutil.copy(SCENARIO2, folder / "s.toml")
    doc = json.loads((REPO / "missions" / "paper_scenario2" / "plan.json").read_text())
    (folder / "plan.json").write_text(json.dumps({**doc, "scenario_path": str(folder / "s.toml")}))
    now = [1_798_000_000.0]
    with TlogWriter(folder / "logs" / "fly-20261225-101500.tlog", clock=lambda: now[0]) as w:
        for s, pts in positions.items():
            mav = mavutil.mavlink.MAVLink(None, srcSystem=s, srcComponent=1)
            for t, x, y in pts:
                lat, lon = local_to_latlon_e7(np.array([x]), np.array([y]), scenario.origin)
                for m in (mav.heartbeat_encode(MAV.MAV_TYPE_FIXED_WING, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 10, 4),
                          mav.global_position_int_encode(int(1000 * t), int(lat[0]), int(lon[0]),
                                                         int(1000 * (scenario.origin.alt_m + 500)), 500000, 0, 0, 0,
                                                         9000)):
                    m.pack(mav)
                    w("in", m, None, 0.0)
                    now[0] += 0.01
    return folder


def test_a_flight_log_on_the_time_slider(tmp_path, scenario):
    """gcs view LOG.tlog / a flight's folder with logs/: the log's positions, rebuilt by the
    replay's rules, as the recorded flight (times from each vehicle's first position: no start
    command in it); a log without its plan is one clear line."""
    from gcs.app.tlog_view import newest_log, tlog_flight

    pts = {1: [(10.0, 1.0, 2.0), (11.0, 1.1, 2.0), (12.0, 1.2, 2.05)], 2: [(20.0, 5.0, 5.0), (22.0, 5.0, 5.2)]}
    folder = _flight_folder_with_a_log(tmp_path, scenario, pts)
    log = newest_log(folder)
    assert log is not None and log.endswith("fly-20261225-101500.tlog") and newest_log(tmp_path) is None
    flight = recorded.read_recorded(log, scenario)  # the reader registered for .tlog
    assert set(flight.tracks) == {1, 2} and flight.source == log
    tr = flight.tracks[1]
    assert list(tr.t_s) == pytest.approx([0.0, 1.0, 2.0])
    assert list(tr.x_km) == pytest.approx([1.0, 1.1, 1.2], abs=2e-4) and list(tr.y_km) == pytest.approx(
        [2.0, 2.0, 2.05], abs=2e-4)
    assert list(flight.tracks[2].t_s) == pytest.approx([0.0, 2.0]) and flight.end_s == pytest.approx(2.0)
    assert tlog_flight(log, scenario).tracks[2].y_km[-1] == pytest.approx(5.2, abs=2e-4)
    lone = tmp_path / "lone.tlog"
    lone.write_bytes(open(log, "rb").read())
    with pytest.raises(recorded.RecordingError, match="lone.tlog: the plan of its flight is needed"):
        recorded.read_recorded(lone, scenario)

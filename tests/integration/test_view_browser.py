"""The web view in a real headless Chromium (Debian's chromium + chromium-driver, through Selenium).

One mock replay (``gcs replay --mock --view`` as a person runs it, at 25x: a 28 s flight, room
for a loaded browser's reads) serves the live page for every live check: it loads with no console
error, each vehicle's marker moves between two reads, the threats on the page are those that
exist at the page's time (none before a threat's known_s), a separation warning appears when the
test forces one (``--warn-margin-m 5000``: every pair starts closer than d_ss + 5 km), and the
slider takes the page back in time: no threat before the known_s, then the moving one where its
velocity puts it, later farther on.  Then the files the replay wrote: ``plan.html`` opened from
disk with the paths, the no-fly zone, the threats and the flown tracks on the slider; ``gcs view
DIR`` serving the same folder until Ctrl-C (the replay keeps its page up after the flight,
``--view-keep-s``, until the live checks are done, then is stopped with Ctrl-C), and the replay's
flight log (``gcs view LOG.tlog``) on the slider.  Last ``gcs fly
--view`` on mock vehicles of its own, started by another ground station, and ``gcs status
--view`` watching them.  Screenshots go to the
test's folder.  Every wait is bounded (the browser's waits, the process's); no wall-clock
duration is asserted.
"""
from __future__ import annotations

import math
import queue
import re
import signal
import subprocess
import sys
import threading
import time

import pytest

from tests.integration.test_cli_replay_dynamic import SMALL, _threat
from tests.support.browser import Browser, missing
from tests.support.cli_helpers import REPO

pytestmark = pytest.mark.skipif(missing() is not None, reason=f"no browser to drive: {missing()}")

NOFLY = "\n[[no_fly]]\nx_km = 2.0\ny_km = 8.5\nradius_km = 0.6\ntop_km = 1.5\n"
STATIC = ("far away", 1.5, 9.0, 0.4, 300.0)                           # away from every path
MOVING = ("drifting", 8.5, 1.5, 0.4, 250.0, (0.0, 0.004), 650.0)      # north at 4 m/s, far from the paths
URL = re.compile(r"view: (http://127\.0\.0\.1:\d+/)")
WAIT_S = 300.0  # every wait's bound: a loaded 2-core machine slows the page, never the vehicles' clock


def _lines(proc, q):
    for line in proc.stdout:
        q.put(line)
    q.put(None)


def _end_replay(proc, q, timeout_s: float = 600.0) -> tuple[int, str]:
    """Once the replay is over and says its page stays up (--view-keep-s), Ctrl-C it: (its exit
    code, what it printed since the address); the same again when called again."""
    if proc.poll() is None or not hasattr(proc, "rest"):
        lines = []
        while (line := q.get(timeout=timeout_s)) is not None:
            lines.append(line)
            if "stays up" in line:
                proc.send_signal(signal.SIGINT)
        proc.rest = "".join(lines)
        proc.wait(60)
    return proc.returncode, proc.rest


def _url(q, timeout_s=120.0) -> str:
    """The page's address from the command's output (bounded)."""
    seen = []
    while True:
        line = q.get(timeout=timeout_s)
        assert line is not None, "the command ended before printing its view address:\n" + "".join(seen)
        seen.append(line)
        m = URL.search(line)
        if m:
            return m.group(1)


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    """The replay, running: (process, output lines queue, page URL, out folder, browser)."""
    tmp = tmp_path_factory.mktemp("view")
    scen = tmp / "s.toml"
    scen.write_text(SMALL + NOFLY + _threat(*STATIC) + _threat(MOVING[0], *MOVING[1:5], v=MOVING[5], until=MOVING[6]))
    out = tmp / "out"
    proc = subprocess.Popen([sys.executable, "-m", "gcs", "replay", str(scen), "--mock", "--speedup", "25",
                             "--out", str(out), "--view", "--view-wait-s", "300", "--view-keep-s", "600",
                             "--warn-margin-m", "5000", "-q"], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    q: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(proc, q), daemon=True).start()
    browser = Browser(width=1440, height=900)
    try:
        url = _url(q)
        browser.open(url)
        browser.wait_for_page()
        yield proc, q, url, out, browser, tmp
    finally:
        browser.close()
        if proc.poll() is None:
            proc.kill()
        proc.wait(60)


def _now(b):
    """(fleet time shown s, threat labels) read in one go."""
    return b.driver.execute_script(
        "const d = Bokeh.documents[0]; const th = d.get_model_by_name('threats').data_source.data;"
        "return [d.get_model_by_name('time').value, Array.from(th.text), Array.from(th.x), Array.from(th.y)];")


def _threats_hold_at(t, names, xs, ys):
    """The threats on the page at its time ``t`` are those that exist then, where they are then."""
    want = {STATIC[0]} if STATIC[4] <= t else set()
    if MOVING[4] <= t <= MOVING[6]:
        want.add(MOVING[0])
    assert {n.split(" (")[0] for n in names} == want, (t, names)
    for n, x, y in zip(names, xs, ys):
        if n.startswith(MOVING[0]):
            assert math.hypot(x - MOVING[1], y - (MOVING[2] + MOVING[5][1] * (t - MOVING[4]))) < 1e-6, (t, x, y)


@pytest.mark.timeout(900)
def test_live_page_follows_the_flight(flight):
    proc, q, url, out, b, tmp = flight
    assert b.errors() == []
    b.wait_for("Bokeh.documents[0].get_model_by_name('vehicles').data_source.data.x.length == 3", WAIT_S)
    first = b.data("vehicles")
    _threats_hold_at(*_now(b))
    b.screenshot(tmp / "live_start.png")
    # each vehicle's marker moves between two reads
    b.wait_for("((v) => v.x.length == 3 && [0, 1, 2].every((i) => Math.hypot(v.x[i] - arguments[0][i], "
               "v.y[i] - arguments[1][i]) > 0.05))(Bokeh.documents[0].get_model_by_name('vehicles').data_source.data)",
               WAIT_S, args=(first["x"], first["y"]))
    assert b.data("vehicles")["sysid"] == first["sysid"] == [1, 2, 3]
    # once the moving threat's known_s has passed, the threats on the live page are those of its time
    b.wait_for(f"Bokeh.documents[0].get_model_by_name('time').value >= {MOVING[4]}", WAIT_S)
    _threats_hold_at(*_now(b))
    # the forced separation warning: in the events, drawn between the two vehicles, in the status
    b.wait_for("Bokeh.documents[0].get_model_by_name('events').text.includes('ev warning')", WAIT_S)
    b.wait_for("Bokeh.documents[0].get_model_by_name('warnings').data_source.data.x0.length >= 1", WAIT_S)
    assert "separation warning" in b.text("status")
    assert "AUTO" in b.text("table")
    b.screenshot(tmp / "live_mid.png")
    # back in time with the slider (the page's own clock): before the threats' known_s none, then
    # the moving one, then both, the moving one where its velocity puts it each time: it moves
    times = (MOVING[4] - 40.0, MOVING[4] + 20.0, STATIC[4] + 30.0)
    b.wait_for(f"Bokeh.documents[0].get_model_by_name('time').value >= {max(times)}", WAIT_S)  # all in the past
    seen = []
    for t in times:
        b.driver.execute_script("const s = Bokeh.documents[0].get_model_by_name('time');"
                                "s.value = arguments[0]; s.value_throttled = arguments[0];", t)
        b.wait_for("Bokeh.documents[0].get_model_by_name('status').text.includes(arguments[0]) && "
                   "Bokeh.documents[0].get_model_by_name('time').value == arguments[1]", WAIT_S,
                   args=(f"t = {t:.0f} s", t))
        seen.append(_now(b))
        _threats_hold_at(*seen[-1])
    moving = [y for _, names, _, ys in seen[1:] for n, y in zip(names, ys) if n.startswith(MOVING[0])]
    assert len(moving) == 2 and moving[1] > moving[0]
    assert "past time" in b.text("status")
    assert not b.driver.execute_script("return Bokeh.documents[0].get_model_by_name('follow').active;")
    b.screenshot(tmp / "live_back_in_time.png")
    assert b.errors() == []
    code, rest = _end_replay(proc, q)
    assert "Traceback" not in rest
    assert code in (0, 1), rest  # the checks are the replay's business; the page is this test's
    assert (out / "plan.html").exists()


@pytest.mark.timeout(300)
def test_plan_html_opens_from_disk(flight):
    proc, q, url, out, b, tmp = flight
    _end_replay(proc, q)
    b.open((out / "plan.html").as_uri())
    b.wait_for_page()
    assert b.errors() == []
    paths = b.data("paths")  # each planned path, as planned
    assert paths["sysid"] == [1, 2, 3] and all(len(x) >= 2 for x in paths["xs"])
    assert b.data("nofly")["r"] == [0.6]
    b.set_slider(0.5)
    b.wait_for("((d) => d.sysid.length == 3 && d.xs.every((x) => x.length > 10))"
               "(Bokeh.documents[0].get_model_by_name('trails').data_source.data)", 30)
    _threats_hold_at(*_now(b))
    assert len(b.data("vehicles")["x"]) == 3
    b.screenshot(tmp / "plan_html_replay.png")
    assert b.errors() == []


@pytest.mark.timeout(300)
def test_gcs_view_serves_a_replay_folder_until_ctrl_c(flight):
    proc, q, url, out, b, tmp = flight
    _end_replay(proc, q)
    view = subprocess.Popen([sys.executable, "-m", "gcs", "view", str(out)], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    vq: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(view, vq), daemon=True).start()
    try:
        b.open(_url(vq))
        b.wait_for_page()
        b.set_slider(0.8)
        b.wait_for("Bokeh.documents[0].get_model_by_name('vehicles').data_source.data.x.length == 3", 30)
        assert "recorded flight" in b.text("status")
        b.screenshot(tmp / "gcs_view_folder.png")
        assert b.errors() == []
    finally:
        view.send_signal(signal.SIGINT)
        code = view.wait(60)
    rest = []
    while (line := vq.get(timeout=60)) is not None:
        rest.append(line)
    assert code == 0 and "Traceback" not in "".join(rest), "".join(rest)


@pytest.mark.timeout(300)
def test_gcs_view_of_the_replays_flight_log(flight):
    """gcs view LOG.tlog: the replay's own flight log (its folder's logs/) on the time slider, its
    vehicles rebuilt from the log over the plan of the folder above logs/."""
    from gcs.app import tlog_view  # noqa: F401  (registers the .tlog reader, as gcs view does)
    from gcs.app.view import serve_view

    proc, q, url, out, b, tmp = flight
    _end_replay(proc, q)
    log = next((out / "logs").glob("replay-*.tlog"))
    server, what = serve_view(log)
    try:
        assert what.endswith(f"the recorded flight in {log}"), what
        b.open(server.url)
        b.wait_for_page()
        b.set_slider(0.8)
        b.wait_for("Bokeh.documents[0].get_model_by_name('vehicles').data_source.data.x.length == 3", 30)
        assert "recorded flight" in b.text("status")
        b.screenshot(tmp / "gcs_view_tlog.png")
        assert b.errors() == []
    finally:
        b.open("about:blank")
        server.stop()


def _start_missions(url: str, sysids, timeout_s: float = WAIT_S) -> None:
    """Start each vehicle's mission as another ground station would (pymavlink, system 250): for
    ArduCopter GUIDED, arm, AUTO, MISSION_START, each command re-sent until ACCEPTED (bounded)."""
    from pymavlink import mavutil

    mav = mavutil.mavlink_connection(url, source_system=250)
    m = mav.mav
    hb, end = {}, time.monotonic() + timeout_s
    try:
        while set(hb) != set(sysids):
            assert time.monotonic() < end, f"no HEARTBEAT from {set(sysids) - set(hb)}"
            m.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            msg = mav.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)
            if msg is not None and msg.get_srcSystem() in sysids:
                hb[msg.get_srcSystem()] = msg
        for s in sysids:
            modes = mavutil.mode_mapping_byname(hb[s].type)
            for cmd, params in ((mavutil.mavlink.MAV_CMD_DO_SET_MODE,
                                 (mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, modes["GUIDED"])),
                                (mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,)),
                                (mavutil.mavlink.MAV_CMD_DO_SET_MODE,
                                 (mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, modes["AUTO"])),
                                (mavutil.mavlink.MAV_CMD_MISSION_START, (0, 0))):
                while True:
                    assert time.monotonic() < end, f"vehicle {s} did not accept command {cmd}"
                    p = list(params) + [0] * (7 - len(params))
                    m.command_long_send(s, 1, cmd, 0, *p)
                    ack = mav.recv_match(type="COMMAND_ACK", blocking=True, timeout=1.0)
                    if ack is not None and ack.get_srcSystem() == s and ack.command == cmd and \
                            ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED:
                        break
    finally:
        mav.close()


@pytest.mark.timeout(400)
def test_gcs_fly_view_watches_vehicles_started_elsewhere(flight):
    """gcs fly --view: after the upload the page shows the vehicles (mode, item, armed) and, once
    another ground station starts their missions, each marker moves; Ctrl-C ends it with 0."""
    from planner import PlanResult, load_scenario

    from gcs.app.mock import mock_homes, start_mock_fleet

    proc, q, url, out, b, tmp = flight
    _end_replay(proc, q)
    scenario = load_scenario(tmp / "s.toml")
    fleet = start_mock_fleet(scenario, [1, 2, 3], speedup=50.0,
                             homes=mock_homes(PlanResult.load(out / "plan.json"), scenario))
    fly = None
    try:
        fly = subprocess.Popen([sys.executable, "-m", "gcs", "fly", str(tmp / "s.toml"), "--connect", fleet.urls[1],
                                "--out", str(tmp / "fly"), "--view", "--no-limit-check", "-q"], cwd=REPO, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
        fq: queue.Queue = queue.Queue()
        threading.Thread(target=_lines, args=(fly, fq), daemon=True).start()
        b.open(_url(fq))
        b.wait_for_page()
        b.wait_for("Bokeh.documents[0].get_model_by_name('vehicles').data_source.data.x.length == 3", WAIT_S)
        first = b.data("vehicles")
        assert "<td>no</td>" in b.text("table")  # not armed yet
        _start_missions(fleet.urls[1], [1, 2, 3])
        b.wait_for("((v) => v.x.length == 3 && [0, 1, 2].every((i) => Math.hypot(v.x[i] - arguments[0][i], "
                   "v.y[i] - arguments[1][i]) > 0.05))(Bokeh.documents[0].get_model_by_name('vehicles').data_source"
                   ".data)", WAIT_S, args=(first["x"], first["y"]))
        # the mode and armed state come with the vehicles' HEARTBEATs (1 Hz of wall time on the mock,
        # when at 50x a marker moves a kilometre a second): the table follows within a few of them
        b.wait_for("((t) => t.includes('AUTO') && t.includes('<td>yes</td>'))"
                   "(Bokeh.documents[0].get_model_by_name('table').text)", WAIT_S)
        b.screenshot(tmp / "fly_view.png")
        assert b.errors() == []
        fly.send_signal(signal.SIGINT)
        code = fly.wait(60)
        _status_view(b, fleet.urls[1], out, tmp)  # the same vehicles, watched by gcs status
    finally:
        if fly is not None and fly.poll() is None:
            fly.send_signal(signal.SIGINT)
            code = fly.wait(60)
        fleet.stop()
    rest = []
    while (line := fq.get(timeout=60)) is not None:
        rest.append(line)
    assert code == 0 and "Traceback" not in "".join(rest), "".join(rest)


def _status_view(b, url: str, plan_dir, tmp) -> None:
    """gcs status --view PLAN: the plan's vehicles heard on the link on the live page, their
    arming in the table; Ctrl-C ends it with 0."""
    st = subprocess.Popen([sys.executable, "-m", "gcs", "status", "--connect", url, "--view", str(plan_dir),
                           "--no-tlog"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sq: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(st, sq), daemon=True).start()
    try:
        b.open(_url(sq))
        b.wait_for_page()
        b.wait_for("Bokeh.documents[0].get_model_by_name('vehicles').data_source.data.x.length == 3", WAIT_S)
        assert b.data("vehicles")["sysid"] == [1, 2, 3]
        b.wait_for("(Bokeh.documents[0].get_model_by_name('table').text.match(/<td>(yes|no)<\\/td>/g) || [])"
                   ".length == 3", WAIT_S)  # each one's arming, from its HEARTBEATs
        b.screenshot(tmp / "status_view.png")
        assert b.errors() == []
    finally:
        st.send_signal(signal.SIGINT)
        code = st.wait(60)
    rest = []
    while (line := sq.get(timeout=60)) is not None:
        rest.append(line)
    assert code == 0 and "Traceback" not in "".join(rest), "".join(rest)

"""Property tests (hypothesis): random valid missions survive files and MAVLink 2 unchanged,
random corrupt files fail with a line number and nothing else, random plans either build
missions whose items decode back onto the path or fail with a MissionError (counted: the
independent checker's clean plans must all be built)."""
from __future__ import annotations

import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav2

from gcs.mission.items import Mission, MissionItem
from gcs.mission.build import MissionError, build_missions
from gcs.mission.geodesy import home_z_km, item_local_km
from gcs.mission.waypoints import (
    KNOWN_COMMANDS, KNOWN_FRAMES, WaypointsFileError, parse_waypoints, plan_dict, waypoints_text,
)

from tests.support.mission_helpers import load, make_plan

from bench.oracle import checker  # noqa: E402

MAV = mav2
# a Mission carries MISSION_ITEM_INT frames: the plain global frames (0, 3, 10) are file-only
ITEM_FRAMES = sorted(KNOWN_FRAMES - {MAV.MAV_FRAME_GLOBAL, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                      MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT})
f32s = st.floats(width=32, allow_nan=False, allow_infinity=False)


@st.composite
def missions(draw, max_items=25, current_first=False):
    n = draw(st.integers(0, max_items))
    items = []
    for seq in range(n):
        items.append(MissionItem(
            seq=seq, frame=draw(st.sampled_from(ITEM_FRAMES)), command=draw(st.sampled_from(sorted(KNOWN_COMMANDS))),
            current=(1 if seq == 0 else 0) if current_first else draw(st.integers(0, 1)),
            autocontinue=draw(st.integers(0, 1)),
            param1=draw(f32s), param2=draw(f32s), param3=draw(f32s), param4=draw(f32s),
            x=draw(st.integers(-900_000_000, 900_000_000)), y=draw(st.integers(-1_800_000_000, 1_800_000_000)),
            z=draw(f32s)))
    return Mission(draw(st.integers(1, 254)), tuple(items))


@settings(max_examples=200, deadline=None)
@given(missions())
def test_waypoints_round_trip(m):
    back = parse_waypoints(waypoints_text(m), sysid=m.sysid)
    assert back == m


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(missions(current_first=True), st.integers(-900_000_000, 900_000_000),
       st.integers(-1_800_000_000, 1_800_000_000), f32s)
def test_plan_round_trip_px4(m, lat, lon, alt):
    from gcs.mission.waypoints import read_plan, write_plan
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"uav{m.sysid}.plan"
        write_plan(m, p, firmware="px4", home=(lat, lon, alt), cruise_speed_m_s=15.0)
        back, home = read_plan(p)
    assert back == m
    assert home == (lat, lon, alt)


@settings(max_examples=100, deadline=None)
@given(missions(max_items=10), st.integers(1, 254))
def test_mavlink2_round_trip(m, target):
    tx = mav2.MAVLink(None, srcSystem=255, srcComponent=190)
    rx = mav2.MAVLink(None)
    for it in m.items:
        buf = it.to_message(tx, target).pack(tx)
        assert buf[0] == 0xFD
        assert MissionItem.from_message(rx.decode(bytearray(buf))) == it


JUNK = st.sampled_from(["", "abc", "nan", "NaN", "inf", "-inf", "1e39", "0x10", "1,5", "--1", "9" * 30, "½", "\x00"])


@settings(max_examples=300, deadline=None)
@given(missions(max_items=8), st.data())
def test_corrupt_files_fail_with_line_number(m, data):
    lines = waypoints_text(m).splitlines()
    kind = data.draw(st.sampled_from(["field", "drop_field", "extra_field", "drop_line", "dup_line", "junk_line",
                                      "header", "any"]))
    n_items = len(lines) - 1
    if kind in ("field", "drop_field", "extra_field", "drop_line", "dup_line"):
        assume(n_items > 0)
        k = data.draw(st.integers(1, n_items))
        f = lines[k].split("\t")
        if kind == "field":
            i = data.draw(st.integers(0, 11))
            f[i] = data.draw(JUNK)
            lines[k] = "\t".join(f)
        elif kind == "drop_field":
            del f[data.draw(st.integers(0, 11))]
            lines[k] = "\t".join(f)
        elif kind == "extra_field":
            f.insert(data.draw(st.integers(0, 12)), "0")
            lines[k] = "\t".join(f)
        elif kind == "drop_line":
            assume(k < n_items)  # dropping the last line leaves a valid, shorter mission
            del lines[k]
        else:
            lines.insert(k, lines[k])
    elif kind == "junk_line":
        lines.insert(data.draw(st.integers(1, len(lines))), data.draw(st.text(min_size=1, max_size=40)))
    elif kind == "header":
        lines[0] = data.draw(st.text(max_size=20).filter(lambda s: s.strip() != "QGC WPL 110"))
    else:
        lines = data.draw(st.text(max_size=200)).splitlines()
    text = "\n".join(lines) + "\n"
    try:
        got = parse_waypoints(text, "f.waypoints")
    except WaypointsFileError as e:
        assert 1 <= e.line <= max(1, len(text.splitlines()))
        assert str(e).startswith(f"f.waypoints:{e.line}: ")
        if kind in ("drop_field", "extra_field", "drop_line", "dup_line"):
            assert e.line >= 2  # the header is intact: the error is on an item line
        return
    # a mutation that left a valid file: only these can (e.g. a junk "#..." comment line); a
    # dropped middle line leaves a gap in the sequence numbers, renumbered (as MAVProxy) and said
    assert kind in ("field", "junk_line", "any") or (kind == "drop_line" and got.notes), kind
    assert isinstance(got, Mission)


@st.composite
def walks(draw):
    """Random flyable-looking paths over scenario 2's terrain: legs of 0.2-2.1 km, heading changes
    up to 70 deg, 0.08-0.6 km above the ground (a few under the 0.1 km clearance), capped at 2.05 km."""
    def z_at(x, y, lo=0.08):
        return min(2.05, float(_S2.terrain.height_km(x, y)) + draw(st.floats(lo, 0.6)))

    x, y = draw(st.floats(0, 20)), draw(st.floats(0, 20))
    h = draw(st.floats(0, 2 * np.pi))
    pts = [(x, y, z_at(x, y, lo=0.11))]  # airborne start (a ground start needs a vertical climb leg)
    for _ in range(draw(st.integers(1, 7))):
        h += np.radians(draw(st.floats(-70, 70)))
        d = draw(st.floats(0.2, 2.1))
        x, y = x + d * np.cos(h), y + d * np.sin(h)
        pts.append((x, y, z_at(x, y)))
    return pts


@st.composite
def clean_walks(draw):
    """Random paths meant to keep every limit of scenario 2's UAV 1 (the independent checker has the
    last word): legs of 0.6-1.9 km turning at most 50 deg, 0.15-0.45 km above the ground at each
    vertex, slopes at most 15 %, under 1.95 km."""
    def z_at(x, y, prev=None, leg=None):
        z = float(_S2.terrain.height_km(x, y)) + draw(st.floats(0.15, 0.45))
        if prev is not None:
            z = float(np.clip(z, prev - 0.15 * leg, prev + 0.15 * leg))
        return min(1.95, z)

    x, y = draw(st.floats(4, 16)), draw(st.floats(4, 16))
    h = draw(st.floats(0, 2 * np.pi))
    pts = [(x, y, z_at(x, y))]
    for _ in range(draw(st.integers(1, 6))):
        h += np.radians(draw(st.floats(-50, 50)))
        d = draw(st.floats(0.6, 1.9))
        x, y = x + d * np.cos(h), y + d * np.sin(h)
        pts.append((x, y, z_at(x, y, pts[-1][2], d)))
    return pts


def _loiter_dips(sc, v, goal, speed, frame) -> bool:
    """Whether a plane's loiter circle at ``goal`` (km) dips under terrain + clearance, judged here
    on its own (720 samples): radius = max([mission] loiter_radius_m, v^2 / (g tan(max bank))) m rounded up, at
    the goal's altitude (in the terrain frame the circle follows the ground, so it never dips)."""
    if sc.mission.end != "loiter" or v.type != "plane" or frame == "terrain":
        return False
    r_km = np.ceil(max(sc.mission.loiter_radius_m, speed ** 2 / (9.80665 * np.tan(np.radians(v.max_bank_deg))))) / 1000.0  # whole m, as param3 carries it
    ang = np.linspace(0.0, 2 * np.pi, 720, endpoint=False)
    g = np.asarray(sc.terrain.height_km(goal[0] + r_km * np.sin(ang), goal[1] + r_km * np.cos(ang)), float)
    return bool(np.any(g + sc.constraints.clearance_km > goal[2]))


def _build_case(pts, speed, frame, firmware) -> tuple[str, str]:
    """Build the mission of one random one-vehicle plan over scenario 2 and check the outcome;
    returns (``clean`` | ``unclean`` by the independent checker, ``built`` | ``refused``).

    A path the checker (bench/oracle/checker.py: clearance, ceiling, box, segment, turn, slope,
    fillet; its ends are the walk's own) passes, flown within the speed limits, must be built; a
    refusal is one line naming the vehicle; a built mission's waypoints decode onto the path."""
    import dataclasses

    s2 = _S2
    sc = s2.replace(vehicles=(s2.vehicle(1),),
                    mission=dataclasses.replace(s2.mission, frame=frame, firmware=firmware))
    path = np.array(pts, float)
    plan = make_plan(sc, {1: path}, speeds={1: speed})
    v = sc.vehicle(1)
    bad = checker.check_path(sc, v, path, skip=("ends",)) or _loiter_dips(sc, v, path[-1], speed, frame)
    clean = "unclean" if bad or not v.min_speed_m_s <= speed <= v.max_speed_m_s else "clean"
    try:
        m = build_missions(plan, sc)[1]
    except MissionError as e:
        assert clean == "unclean", f"a path the checker passes was refused: {e}"
        assert str(e).startswith("vehicle 1: ") and "\n" not in str(e)
        event(f"refused: {e.limit}")
        return clean, "refused"
    event("built")
    vp = plan.vehicle(1)
    hz = home_z_km(vp, sc)
    wps = [it for it in m.items[1 if firmware == "ardupilot" else 0:] if it.command == MAV.MAV_CMD_NAV_WAYPOINT]
    # airborne start: every path point is a waypoint, but a final vertical landing leg's ground point
    landing = (np.hypot(*(path[-1, :2] - path[-2, :2])) <= 1e-6
               and path[-1, 2] <= float(sc.terrain.height_km(*path[-1, :2])) + sc.constraints.clearance_km + 5e-4)
    assert len(wps) == len(path) - (1 if landing else 0)
    for it in wps:
        x, y, z = item_local_km(it, sc, hz)
        assert z <= sc.airspace.z_max_km + 5e-4
        assert z >= float(sc.terrain.height_km(x, y)) + sc.constraints.clearance_km - 5e-4
    # the waypoints decode back onto the path's points (within 2 cm)
    dec = np.array([item_local_km(it, sc, hz) for it in wps])
    assert np.min(np.linalg.norm(dec[:, None, :] - path[None, :, :], axis=2), axis=1).max() < 2e-5
    assert plan_dict(m, firmware=firmware, home=(0, 0, 0.0))["mission"]["items"]
    return clean, "built"


PLAN_CASES = 300


def test_random_plans_build_or_fail_cleanly():
    """Random plans (rough walks, walks meant to be clean, random points): every case counted;
    the checker-clean ones must all be built, and enough of each kind must have been checked
    (derandomized: the same examples every run, so the counts cannot flake)."""
    counts: Counter = Counter()

    @settings(max_examples=PLAN_CASES, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))  # too_slow is a wall-clock check: flaky under load
    @given(st.one_of(walks(), clean_walks(),
                     st.lists(st.tuples(st.floats(0, 20), st.floats(0, 20), st.floats(0.0, 2.2)), min_size=2, max_size=8)),
           st.one_of(st.floats(14.0, 28.0), st.floats(10.0, 32.0)), st.sampled_from(["relative", "amsl", "terrain"]),
           st.sampled_from(["ardupilot", "px4"]))
    def case(pts, speed, frame, firmware):
        assume(not (frame == "terrain" and firmware == "px4"))
        assume(np.all(np.linalg.norm(np.diff(np.array(pts, float), axis=0), axis=1) > 1e-3))
        counts[_build_case(pts, speed, frame, firmware)] += 1

    case()
    assert sum(counts.values()) == PLAN_CASES, counts
    assert counts[("clean", "built")] >= 40, counts  # checked end to end (built, decoded onto the path)
    assert counts[("unclean", "refused")] >= 60, counts  # refusals checked for their one line
    assert counts[("clean", "refused")] == 0


_S2 = load("paper_scenario2.toml")

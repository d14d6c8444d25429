"""gcs replay with threats that appear in flight (issue 10), on mock vehicles: the vehicles are
followed, re-planned at each threat's known_s and their missions swapped while they fly.

What a user relies on: the replay exits 0 with every check passed (the five of a replay and
threat_clearance, reaction, hold), the re-plans are reported (--json ``replans``), no flown sample
is inside a threat after known_s + the measured reaction (the tool's check; checked here again with
the test's own geometry on the track CSVs, from known_s itself: every vehicle is 3.4 km or more
from every threat's wall at its known_s, over 100 s of flight at 28 m/s straight at it, so the
test's check does not widen with the reaction in vehicle seconds, which grows with the speed-up:
4.5-5.8 s at 10x, 14.6-17.6 s at 40x on the shipped scenario), a threat over a goal sends that
vehicle to hold outside it, and a swap that fails (a fault injected on the mock's link) leaves the
vehicle on its old mission and the tool says so. The mock flies at 40x (the replay's default with
threats is 20x); no wall-clock bound is asserted. What the speed-up costs is room for the re-plan:
at a threat's known_s no vehicle is less than 100 s of its time from the threat's wall (3.4 km,
closing at 28 m/s plus the threat's speed), 2.5 s wall at 40x (10 s at 10x), and by the plan's
timing the re-planned vehicles are some 170 s or more from it, against re-plans of 0.4-0.6 s CPU and
swaps of 0.01 s wall; the vehicles' time and telemetry are the mock's own (4 Hz of vehicle time,
160 Hz wall per vehicle at 40x, under the 200 Hz cap): 5066 samples per vehicle on the shipped
scenario at 40x, 5104 at 10x.
"""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from tests.support.cli_helpers import REPO, run_json

SMALL = """
name = "small-dynamic"
[origin]
lat_deg = -35.363261
lon_deg = 149.165230
alt_m = 584.0
[airspace]
x_km = [0.0, 10.0]
y_km = [0.0, 10.0]
z_max_km = 2.0
[terrain]
kind = "peaks"
peaks = [
  { x_km = 5.0, y_km = 1.0, height_km = 0.4, sx_km = 0.8, sy_km = 0.6 },
  { x_km = 7.0, y_km = 7.5, height_km = 0.5, sx_km = 1.0, sy_km = 1.0 },
]
[constraints]
clearance_km = 0.1
max_turn_deg = 60.0
max_segment_km = 2.0
safe_distance_km = 1.0
final_safe_distance_km = 0.2
final_phase_fraction = 0.85
[algorithm]
name = "mmaco-de"
ants = 10
iterations = 25
alpha = 2.0
beta = 3.0
rho = 0.75
q = 10.0
tau_min = 0.1
tau_max = 1.0
de_f = 0.5
de_cr = 0.9
grid_km = 0.5
grid_z_km = 0.25
seed = 1
[mission]
firmware = "ardupilot"
frame = "relative"
end = "loiter"
takeoff_alt_m = 100.0
""" + "".join(f"""
[[vehicle]]
sysid = {s}
start_km = [0.0, {y0}, 0.0]
goal_km = [{gx}, {gy}, 0.8]
cruise_speed_m_s = 20.0
min_speed_m_s = 14.0
max_speed_m_s = 28.0
max_bank_deg = 30.0
type = "plane"
""" for s, y0, gx, gy in ((1, 0.0, 10.0, 9.6), (2, 2.5, 9.6, 9.6), (3, 5.0, 9.6, 10.0)))


def _threat(name, x, y, r, known, v=None, until=None):
    t = f'\n[[threat]]\nname = "{name}"\nx_km = {x}\ny_km = {y}\nradius_km = {r}\ntop_km = 2.0\nknown_s = {known}\n'
    if v is not None:
        t += f"velocity_km_s = [{v[0]}, {v[1]}]\n"
    if until is not None:
        t += f"until_s = {until}\n"
    return t


THREAT_CHECKS = {"threat_clearance", "reaction"}
REPLAY_CHECKS = {"terrain_clearance", "z_max", "separation", "arrival_spread", "path_deviation"}


SPEEDUP = 40  # the re-plan's wall seconds are vehicle seconds x this (module docstring: the room left)


def _replay(capsys, scenario, out, *extra):
    code, doc, err = run_json(capsys, "replay", scenario, "--mock", "--out", out, "--speedup", SPEEDUP, *extra)
    assert "Traceback" not in err, err
    return code, doc, err


def _tracks(out, sysids):
    return {s: np.array(list(csv.reader(open(out / f"track_uav{s}.csv")))[1:], dtype=float)[:, :4] for s in sysids}


def _inside(track, threat, t_from):
    """Samples of ``track`` (t, x, y, z) inside the cylinder of ``threat`` (the scenario's table)
    from ``t_from`` to its until_s, the centre moving at its velocity from known_s on."""
    t = track[:, 0]
    vx, vy = threat.get("velocity_km_s", (0.0, 0.0))
    dt = np.maximum(t - threat["known_s"], 0.0)
    d = np.hypot(track[:, 1] - threat["x_km"] - vx * dt, track[:, 2] - threat["y_km"] - vy * dt)
    live = (t >= t_from) & (t <= threat.get("until_s", math.inf)) & (track[:, 3] < threat["top_km"])
    return track[live & (d < threat["radius_km"])]


def _assert_clear_of_threats(scenario_path, out, doc):
    import tomllib

    threats = tomllib.loads(open(scenario_path).read())["threat"]
    reaction = {r["known_s"]: r["reaction_s"] for r in doc["replay"]["replans"]}
    tracks = _tracks(out, [1, 2, 3])
    for th in threats:
        assert reaction[th["known_s"]] is not None, doc["replay"]["replans"]
        for s, tr in tracks.items():
            bad = _inside(tr, th, th["known_s"])  # from known_s, not known_s + reaction (docstring)
            assert len(bad) == 0, f"UAV {s} inside {th['name']} at t = {bad[0, 0]:.1f} s"


def _checks(doc):
    return {c["name"]: c for c in doc["replay"]["checks"]}


@pytest.mark.timeout(1800)  # a whole flight at 40x: 20-45 s wall, several times that under load
def test_shipped_dynamic_scenario_replays_with_every_check_passing(tmp_path, capsys):
    scen = REPO / "missions" / "paper_scenario2_dynamic.toml"
    code, doc, err = _replay(capsys, scen, tmp_path)
    checks = _checks(doc)
    assert code == 0, (err, checks)
    assert REPLAY_CHECKS | THREAT_CHECKS <= set(checks) and all(c["ok"] for c in checks.values()), checks
    replans = {r["known_s"]: r for r in doc["replay"]["replans"]}
    assert set(replans) == {420.0, 500.0}
    # the pop-up threat is on UAV 1's path, the moving one crosses UAV 3's: each re-planned and swapped
    assert 1 in replans[420.0]["replanned"] and all(w["ok"] for w in replans[420.0]["swaps"])
    assert 3 in replans[500.0]["replanned"] + replans[420.0]["replanned"]
    assert all(r["reaction_s"] is not None and r["reaction_s"] >= 0 for r in replans.values())
    _assert_clear_of_threats(scen, tmp_path, doc)
    from PIL import Image

    gif = tmp_path / "replay.gif"
    im = Image.open(gif)
    assert im.n_frames <= 150 and gif.stat().st_size <= 2_000_000
    assert (tmp_path / "replay_tracks.png").exists()


@pytest.mark.timeout(1200)  # a whole flight at 40x: 20-45 s wall, several times that under load
def test_static_and_moving_threats_elsewhere_on_the_paths(tmp_path, capsys):
    """A static threat ahead of UAV 1 (known at 200 s, ~4.7 km ahead of it) and one moving south
    across UAV 3's path (known at 316 s): both re-planned around, every check passes.  (Known
    between 306 and 322 s the re-plan finds UAV 3 a path from where the mock puts it; earlier or
    later, the goal's approach on the airspace's edge is cut off by the threat's space-time cover
    and UAV 3 holds instead: a test of a hold is below.)"""
    scen = tmp_path / "s.toml"
    scen.write_text(SMALL + _threat("static A", 6.4, 6.15, 0.5, 200.0)
                    + _threat("moving B", 6.85, 9.77, 0.5, 316.0, v=(0.0, -0.006), until=650.0))
    out = tmp_path / "out"
    code, doc, err = _replay(capsys, scen, out)
    checks = _checks(doc)
    assert code == 0, (err, checks)
    assert all(c["ok"] for c in checks.values()), checks
    replans = {r["known_s"]: r for r in doc["replay"]["replans"]}
    assert 1 in replans[200.0]["replanned"] and 3 in replans[316.0]["replanned"]
    _assert_clear_of_threats(scen, out, doc)


@pytest.mark.timeout(1200)  # a whole flight at 40x: 20-45 s wall, several times that under load
def test_threat_over_a_goal_sends_that_vehicle_to_hold_outside_it(tmp_path, capsys):
    """A threat over UAV 2's goal (the others' goals are 0.4 km away, outside it and its margin):
    UAV 2 cannot reach its goal, it is sent to a hold circle outside the threat, reported, and
    never flown into the threat; the others fly on to their goals."""
    scen = tmp_path / "s.toml"
    scen.write_text(SMALL + _threat("over goal 2", 9.6, 9.6, 0.15, 250.0))
    out = tmp_path / "out"
    code, doc, err = _replay(capsys, scen, out)
    checks = _checks(doc)
    ev = doc["replay"]["replans"][0]
    assert "2" in ev["holds"] and "hold" in checks, (ev, checks)
    h = ev["holds"]["2"]
    assert ev["holds"]["2"]["reason"] and "UAV 2 holds" in ev["message"]
    assert math.hypot(h["x_km"] - 9.6, h["y_km"] - 9.6) >= 0.15 + h["radius_km"]  # the circle is outside
    assert checks["hold"]["ok"] and checks["threat_clearance"]["ok"], checks
    tr = _tracks(out, [2])[2]
    assert len(_inside(tr, {"x_km": 9.6, "y_km": 9.6, "radius_km": 0.15, "top_km": 2.0, "known_s": 250.0}, 0.0)) == 0
    assert np.hypot(tr[-1, 1] - h["x_km"], tr[-1, 2] - h["y_km"]) <= h["radius_km"] + 0.15  # it is at its hold
    assert checks["arrival_spread"]["ok"] and "at its hold" in checks["arrival_spread"]["detail"]
    assert code == 0, (err, checks)


@pytest.mark.timeout(1200)  # a whole flight at 40x: 20-45 s wall, several times that under load
def test_failed_swap_leaves_the_old_mission_and_says_so(tmp_path):
    """The link to UAV 1 drops everything the ground station sends while its mission is swapped
    (sitl_mock's fault injection): the swap fails, UAV 1 still holds and flies its old mission
    (read from the mock), and the replay says so (reaction check failed, the message names UAV 1)."""
    import planner
    from planner import load_scenario

    from gcs.link.settings import UploadSettings
    from gcs.link.uploader import upload_missions
    from gcs.mission.build import build_missions
    from gcs.app.mock import mock_homes, start_mock_fleet
    from gcs.app.replay import default_swap, replay

    scen = tmp_path / "s.toml"
    scen.write_text(SMALL + _threat("static A", 6.4, 6.15, 0.5, 200.0))
    scenario = load_scenario(scen)
    plan = planner.plan(scenario)
    missions = build_missions(plan, scenario)
    fleet = start_mock_fleet(scenario, [1, 2, 3], speedup=SPEEDUP, homes=mock_homes(plan, scenario))
    fast = UploadSettings(stall_timeout_s=1.0, upload_attempts=1, max_retries=3, min_retries=1)
    real = default_swap(settings=fast)
    held = {}

    class Faulty:
        """The swaps of the batch, UAV 1's link silent until they have all ended."""

        def __init__(self, batch):
            self.batch = batch

        @property
        def done(self):
            if self.batch.done and 1 not in held:
                fleet.set_faults(1, "from_gcs", silent=False)
                held[1] = [(it.command, it.x, it.y) for it in fleet.mission(1)]
            return self.batch.done

        @property
        def reports(self):
            return self.batch.reports

    def faulty_swap(dispatcher, swaps, old, hold_at):
        fleet.set_faults(1, "from_gcs", silent=True)
        return Faulty(real(dispatcher, swaps, old, hold_at))

    try:
        url = fleet.urls[1]
        assert all(r.ok for r in upload_missions(url, missions).values())
        before = [(it.command, it.x, it.y) for it in fleet.mission(1)]
        res = replay(scenario, plan, missions, url, tmp_path, speedup=SPEEDUP, swap=faulty_swap, pictures=False,
                         pause=fleet)
    finally:
        fleet.stop()
    ev = res.events[0]
    w = next(w for w in ev.swaps if w.sysid == 1)
    assert not w.ok and "old mission" in w.message, w.message
    assert held[1] == before  # what the vehicle held right after the failed swap: its old mission
    checks = {c.name: c for c in res.checks}
    assert not checks["reaction"].ok and "UAV 1" in checks["reaction"].detail
    assert any(m.startswith("UAV 1: swap failed") for m in res.messages), res.messages

"""The separation monitor on mock vehicles (issue 21, item 2): two ArduPlanes whose paths cross,
kept apart by timing alone; a fault in flight (a stall, a slowing) makes one late, so that
without the monitor they would meet at the crossing.  The monitor must act before the breach
it predicts, the vehicle must confirm, and the separation the vehicles flew (their own
simulated tracks, judged by bench.oracle.flown) must keep d_ss(t)."""
from __future__ import annotations

import pytest

from bench.oracle.flown import enu_km, flown_separation
from gcs.app.mock import mock_homes, start_mock_fleet
from gcs.app.replay import upload_and_replay
from gcs.flight.sepmon import MonitorSettings
from tests.support.crossing import crossing_dir

SPEEDUP = 100


@pytest.fixture(scope="module")
def crossing(tmp_path_factory):
    """(folder, scenario, plan, missions) of tests.support.crossing."""
    return crossing_dir(tmp_path_factory.mktemp("crossing"))


def _fly(crossing, tmp_path, fault, separation=MonitorSettings()):
    folder, sc, plan, missions = crossing
    fleet = start_mock_fleet(sc, [1, 2], speedup=SPEEDUP, homes=mock_homes(plan, sc))
    lines = []
    try:
        fault(fleet)
        out = upload_and_replay(sc, plan, missions, tmp_path, connection=fleet.urls[1], speedup=SPEEDUP,
                                pictures=False, separation=separation, say=lines.append, pause=fleet)
        tracks = {s: [(p.time_s, p.lat, p.lon, p.alt_amsl_m) for p in fleet.track(s)] for s in (1, 2)}
        start = min(next(p.time_s for p in fleet.track(s) if p.armed) for s in (1, 2))
    finally:
        fleet.stop()
    for ln in lines:
        print(ln)
    for c in out.result.checks:
        print(c.line())
    o = sc.origin
    enu = {s: enu_km(tr, (o.lat_deg, o.lon_deg, o.alt_m)) for s, tr in tracks.items()}
    c = sc.constraints
    T = max(vp.arrival_s for vp in plan.vehicles)
    end = start + max(v for v in out.result.arrivals.values() if v is not None)
    flown = flown_separation(enu, start, end, c.final_phase_fraction * T, c.safe_distance_km,
                             c.final_safe_distance_km)
    return out.result, lines, flown


def _acted_before(res):
    acts = [a for a in res.separation_actions if a.kind in ("speed", "hold", "layer")]
    assert acts, [a.text for a in res.separation_actions]
    assert all(a.ok for a in acts), [(a.text, a.answer) for a in acts]
    assert all(a.t_s < a.breach_s for a in acts)  # each before the breach it was predicted to be
    return acts


def test_a_stall_before_the_crossing_is_seen_coming_and_avoided(crossing, tmp_path):
    res, lines, (margin, where) = _fly(crossing, tmp_path, lambda f: f.stall(1, 45.0, after_arm_s=40.0))
    acts = _acted_before(res)
    assert len(lines) >= len(acts) and all("UAV" in ln for ln in lines)
    assert margin >= 0.0, where  # flown: every pair >= d_ss(t) all the way
    sep = next(c for c in res.checks if c.name == "separation")
    assert sep.ok, sep.detail


def test_a_slowed_vehicle_is_seen_coming_and_avoided(crossing, tmp_path):
    res, lines, (margin, where) = _fly(crossing, tmp_path, lambda f: f.slow(1, 12.0, for_s=120.0, after_arm_s=20.0))
    _acted_before(res)
    assert margin >= 0.0, where


def test_without_the_monitor_the_stalled_pair_meets(crossing, tmp_path):
    """A longer stall with the monitor off: the pair does come within d_ss, by some 240 m (so the
    tests above test the monitor, not a scenario that never breaches; 45 s breaches by 15 m only,
    too little to be sure of beside other work)."""
    res, lines, (margin, where) = _fly(crossing, tmp_path, lambda f: f.stall(1, 70.0, after_arm_s=40.0), None)
    assert not res.separation_actions and not lines
    assert margin < 0.0, where


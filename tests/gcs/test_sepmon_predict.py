"""The separation monitor's predictor and its choice of action (gcs.flight.predict,
gcs.flight.avoid), on made-up states: no clock, no link."""
from __future__ import annotations

import numpy as np
import pytest

from gcs.flight.avoid import AvoidSettings, Room, choose, first_clear, layers
from gcs.flight.predict import Motion, conflicts, held, least_margin_km, with_speed


def dss(t):
    return np.full(np.shape(t), 0.3)  # d_ss = 300 m throughout


def east(t_s=0.0, speed=20.0, y=0.0, x0=-1.0):
    """Flying east along y from x0 to x0 + 4 km."""
    return Motion(1, t_s, (x0, y, 0.2), np.array([[x0 + 2.0, y, 0.2], [x0 + 4.0, y, 0.2]]), speed)


def north(t_s=0.0, speed=20.0, y0=-1.0, sysid=2):
    return Motion(sysid, t_s, (0.0, y0, 0.2), np.array([[0.0, y0 + 4.0, 0.2]]), speed)


def test_motion_follows_its_route_at_its_speed_then_stays():
    m = Motion(1, 10.0, (0.0, 0.0, 0.1), np.array([[1.0, 0.0, 0.1], [1.0, 1.0, 0.1]]), 20.0)
    p = m.at([10.0, 35.0, 60.0, 85.0, 110.0, 500.0])
    assert p[:, 0] == pytest.approx([0.0, 0.5, 1.0, 1.0, 1.0, 1.0])
    assert p[:, 1] == pytest.approx([0.0, 0.0, 0.0, 0.5, 1.0, 1.0])


def test_a_hold_and_a_wait_delay_the_motion():
    m = Motion(1, 0.0, (0.0, 0.0, 0.1), np.array([[1.0, 0.0, 0.1], [2.0, 0.0, 0.1]]), 20.0, waits_s=(30.0,))
    h = held(m, 20.0, 0.08)
    p = h.at([10.0, 20.0, 70.0, 100.0, 150.0])
    assert p[:, 0] == pytest.approx([0.0, 0.0, 1.0, 1.0, 2.0])  # held 20 s, 50 s to the point, 30 s there
    # on another layer: taken at its old height until it has climbed there (at 5 m/s: 40 s)
    assert held(m, 60.0, 0.08, z_km=0.3).at([10.0, 45.0])[:, 2] == pytest.approx([0.1, 0.3])
    assert held(m, 60.0, 0.08, z_km=0.3, climb_m_s=50.0).at([10.0])[0, 2] == pytest.approx(0.3)
    assert h.radius_at([10.0, 30.0]) == pytest.approx([0.08, 0.0])


def test_crossing_at_the_same_time_is_a_conflict_and_timing_apart_is_none():
    # both reach the crossing (0, 0) at t = 50 s
    c = conflicts({1: east(), 2: north()}, 0.0, 60.0, dss, 0.05)
    assert len(c) == 1 and c[0].pair == (1, 2)
    assert c[0].t_s == pytest.approx(50.0, abs=0.5) and c[0].distance_km == pytest.approx(0.0, abs=0.02)
    assert c[0].first_s < c[0].t_s
    # UAV 2 40 s later: 800 m behind, closest about 570 m
    assert not conflicts({1: east(), 2: north(y0=-1.8)}, 0.0, 60.0, dss, 0.05)
    # ... but beyond the horizon it is not looked for
    assert not conflicts({1: east(x0=-3.0), 2: north(y0=-3.0)}, 0.0, 60.0, dss, 0.05)
    assert least_margin_km({1: east(), 2: north(y0=-1.8)}, 0.0, 90.0, dss) > 0.2


def room(s, **kw):
    base = dict(actionable=True, cmd_m_s=20.0, min_m_s=12.0, max_m_s=28.0, slack_s=0.0, radius_km=0.08,
                z_floor_km=0.1, z_ceiling_km=1.0)
    base.update(kw)
    return Room(s, **base)


def test_the_first_choice_is_the_smallest_speed_change_that_keeps_clear():
    ms = {1: east(), 2: north(y0=-1.3)}  # UAV 2 at the crossing 15 s after UAV 1
    c = conflicts(ms, 0.0, 60.0, dss, 0.05)[0]
    a = choose(c, ms, {1: room(1), 2: room(2)}, 0.0, AvoidSettings(clear_m=50.0), dss)
    assert a.kind == "speed" and a.sysid in (1, 2)
    trial = dict(ms)
    trial[a.sysid] = with_speed(ms[a.sysid], a.ground_m_s)
    assert not conflicts(trial, 0.0, 90.0, dss, 0.05)
    # one step less change is not clear (the smallest one was taken)
    step = 0.5 if a.cmd_m_s > 20.0 else -0.5
    trial[a.sysid] = with_speed(ms[a.sysid], a.ground_m_s - step)
    assert conflicts(trial, 0.0, 90.0, dss, 0.05)


def test_without_speed_room_the_vehicle_with_more_slack_holds():
    ms = {1: east(), 2: north()}
    c = conflicts(ms, 0.0, 60.0, dss, 0.05)[0]
    rooms = {1: room(1, min_m_s=20.0, max_m_s=20.0, slack_s=5.0), 2: room(2, min_m_s=20.0, max_m_s=20.0, slack_s=30.0)}
    a = choose(c, ms, rooms, 0.0, AvoidSettings(), dss)
    assert a.kind == "hold" and a.sysid == 2 and a.hold_s % 10.0 == 0.0
    trial = {**ms, 2: held(ms[2], a.hold_s, 0.08)}
    assert not conflicts(trial, 0.0, 90.0 + a.hold_s, dss, 0.05)
    shorter = {**ms, 2: held(ms[2], a.hold_s - 10.0, 0.08)}
    assert conflicts(shorter, 0.0, 90.0 + a.hold_s, dss, 0.05)


def test_a_layer_when_no_hold_on_its_own_altitude_is_clear():
    # UAV 2's goal is where UAV 1 will pass: holding does not help; a layer well above does
    ms = {1: east(), 2: Motion(2, 0.0, (0.0, 0.0, 0.2), np.array([[0.0, 0.1, 0.2]]), 20.0)}
    c = conflicts(ms, 0.0, 60.0, dss, 0.05)[0]
    rooms = {1: room(1, actionable=False), 2: room(2, min_m_s=20.0, max_m_s=20.0, climb_m_s=25.0)}
    st = AvoidSettings(layer_step_m=100.0, layers=5)
    a = choose(c, ms, rooms, 0.0, st, dss)
    assert a.kind == "layer" and a.sysid == 2 and a.z_km > 0.2
    assert choose(c, ms, rooms, 0.0, AvoidSettings(layer=False), dss) is None
    assert layers(rooms[2], ms[2], st) == pytest.approx([0.3, 0.1, 0.4, 0.5, 0.6, 0.7])  # nearest first, floor 0.1 km
    assert layers(rooms[2], ms[2], st, gap_km=0.25) == pytest.approx([0.5, 0.6, 0.7])  # height alone clears
    trial = {**ms, 2: held(ms[2], a.hold_s, 0.08, a.z_km, 25.0)}
    assert not conflicts(trial, 0.0, 90.0 + a.hold_s, dss, 0.05)


@pytest.mark.parametrize("first", [0, 1, 5, 17, 29, None])
def test_first_clear_finds_the_first_of_a_monotone_run(first):
    values = list(range(30))
    seen = []

    def ok(v):
        seen.append(v)
        return first is not None and v >= first

    assert first_clear(values, ok) == first
    assert len(seen) <= 11  # doubling, then halving: not all 30

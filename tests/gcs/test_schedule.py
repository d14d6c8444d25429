"""gcs.flight.schedule.ScheduleKeeper on a simulated vehicle (no sockets, virtual time): a plane that
flies faster over the ground than it is told (ArduPlane's equivalent airspeed at altitude) still
arrives at the planned time; the commands stay inside the vehicle's limits."""
from __future__ import annotations

import pytest

from gcs.flight.schedule import ScheduleKeeper

DT = 0.25  # s between telemetry samples (4 Hz of vehicle time)


def fly(route_m, gain, keeper: ScheduleKeeper | None, speed, dt=DT, t_max=5000.0):
    """Arrival time (s) of a vehicle whose ground speed is ``gain`` x the commanded speed."""
    cmd, left, t = speed, route_m, 0.0
    while left > 0 and t < t_max:
        ground = gain * cmd
        if keeper is not None:
            keeper.sample(ground)
            new = keeper.update(t, left)
            if new is not None:
                cmd = new
        left -= ground * dt
        t += dt
    return t


@pytest.mark.parametrize("gain", [1.19, 1.13, 1.0, 0.9])
def test_a_vehicle_off_its_commanded_speed_arrives_on_schedule(gain):
    route, speed = 22_000.0, 20.0
    planned = route / speed  # 1100 s
    open_loop = fly(route, gain, None, speed)
    kept = fly(route, gain, ScheduleKeeper(planned, speed, 14.0, 28.0), speed)
    assert abs(kept - planned) < 3.0, (kept, planned)
    if gain != 1.0:  # the test could fail: without the keeper it is 100+ s off
        assert abs(open_loop - planned) > 90.0


def test_commands_stay_within_the_vehicle_limits_and_come_at_most_every_update_s():
    k = ScheduleKeeper(600.0, 20.0, 14.0, 28.0)
    arrival = fly(22_000.0, 1.0, k, 20.0)  # 36.7 m/s would be needed: it cannot make it
    assert k.history and all(14.0 <= c <= 28.0 for _, c in k.history)
    assert k.history[-1][1] == 28.0 and arrival > 600.0
    times = [t for t, _ in k.history]
    assert all(b - a >= k.update_s - 1e-9 for a, b in zip(times, times[1:]))


def test_no_command_near_the_goal_or_when_on_schedule():
    k = ScheduleKeeper(100.0, 20.0, 14.0, 28.0)
    assert k.update(50.0, 250.0) is None  # inside final_m: the approach is the vehicle's own
    k = ScheduleKeeper(1100.0, 20.0, 14.0, 28.0)
    assert k.update(100.0, 20_000.0) is None  # exactly on schedule: nothing to correct


def test_retime_after_a_swap_aims_at_the_new_arrival_and_keeps_the_measured_ratio():
    from gcs.flight.schedule import ScheduleKeeper

    k = ScheduleKeeper(600.0, 20.0, 14.0, 28.0)
    for _ in range(200):
        k.sample(22.0)  # flies 10 % faster than commanded
    ratio = k.ratio
    assert k.update(100.0, 10_000.0) is not None
    k.retime(700.0, 21.0)  # a re-planned path: 700 s after take-off, commanded 21 m/s
    assert k.ratio == ratio and k.cmd_m_s == 21.0
    cmd = k.update(101.0, 12_000.0)  # at once (no wait for update_s): 12 km in 599 s at ratio 1.1
    assert cmd == pytest.approx(12_000.0 / 599.0 / ratio)
    k.retime(None, 15.0)  # a hold: no schedule any more
    assert k.update(200.0, 5_000.0) is None

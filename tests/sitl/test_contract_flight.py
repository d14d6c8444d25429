"""Contract: flight within the vehicle's parameter limits, sitl_mock against real ArduPilot SITL.

A short mission is flown at speed-up 10 on a fresh vehicle of each backend, with telemetry
(GLOBAL_POSITION_INT, VFR_HUD, MISSION_CURRENT) requested by our raw pymavlink client.  The
bounds are the real vehicles' as measured with default parameters (README "sitl_mock").
"""
from __future__ import annotations

import math
import time

import numpy as np
import pymap3d
import pytest

from tests.support.contract_client import CMAC, M, ContractClient, fresh, item  # noqa: F401

R = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
MOCK = {"boot_no_space_s": 0.0, "max_wall_rate_hz": 400.0}


def ll(n_m: float, e_m: float) -> tuple[float, float]:
    """Latitude, longitude (deg) ``n_m`` north and ``e_m`` east of CMAC."""
    lat, lon, _ = pymap3d.enu2geodetic(e_m, n_m, 0.0, *CMAC)
    return float(lat), float(lon)


def fly(c: ContractClient, items, kind: str, sim_s: float):
    """Upload, arm (when the GPS / EKF allow), start; record until ``sim_s`` simulated seconds
    after the start.  Returns (positions as rows t_s, e, n, up, vh, vz; VFR_HUD list; reached
    seqs; MISSION_CURRENT list)."""
    c.wait_ready()
    ack, _ = c.upload(items)
    assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
    for mid, hz in ((M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10), (M.MAVLINK_MSG_ID_VFR_HUD, 4),
                    (M.MAVLINK_MSG_ID_MISSION_CURRENT, 2)):
        assert c.stream(mid, hz).result == M.MAV_RESULT_ACCEPTED
    if kind == "copter":
        assert c.set_mode(4).result == M.MAV_RESULT_ACCEPTED  # GUIDED, arm, then AUTO + start
        assert c.arm_when_ready().result == M.MAV_RESULT_ACCEPTED
        assert c.set_mode(3).result == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_MISSION_START, 0, 0).result == M.MAV_RESULT_ACCEPTED
    else:
        assert c.set_mode(10).result == M.MAV_RESULT_ACCEPTED  # AUTO: takes off once armed
        assert c.arm_when_ready().result == M.MAV_RESULT_ACCEPTED
    n0 = len(c.seen)
    rows, t0 = [], None
    deadline = time.monotonic() + sim_s / 10.0 * 3 + 60.0
    while time.monotonic() < deadline:
        p = c.recv("GLOBAL_POSITION_INT", 5.0)
        if p is None:
            continue
        t0 = p.time_boot_ms if t0 is None else t0
        e, n, _ = pymap3d.geodetic2enu(p.lat * 1e-7, p.lon * 1e-7, 0.0, *CMAC)
        rows.append(((p.time_boot_ms - t0) / 1000.0, e, n, p.relative_alt / 1000.0,
                     math.hypot(p.vx, p.vy) / 100.0, -p.vz / 100.0))
        if rows[-1][0] >= sim_s:
            break
    seen = c.seen[n0:]
    assert rows and rows[-1][0] >= sim_s, "telemetry stopped"
    reached = [x.seq for x in seen if x.get_type() == "MISSION_ITEM_REACHED"]
    hud = [x for x in seen if x.get_type() == "VFR_HUD"]
    cur = [x for x in seen if x.get_type() == "MISSION_CURRENT"]
    return np.array(rows), hud, reached, cur


def window_rate(rows, window_s: float) -> np.ndarray:
    """Mean climb rate (m/s, up positive) over each ``window_s`` simulated seconds."""
    t, u = rows[:, 0], rows[:, 3]
    j = np.searchsorted(t, t + window_s)
    ok = j < len(t)
    return (u[j[ok]] - u[ok]) / (t[j[ok]] - t[ok])


def cross_track(rows, a, b) -> np.ndarray:
    """Distance (m) of each row's (e, n) from the line a -> b (e, n tuples)."""
    a, b = np.array(a), np.array(b)
    d = (b - a) / np.linalg.norm(b - a)
    rel = rows[:, 1:3] - a
    return np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0])


@pytest.mark.parametrize("source", ["mock", "sitl"])
def test_copter_flies_within_its_limits(fresh, source):
    b = fresh(f"{source}-copter", **MOCK)
    A, B, C = (400.0, 0.0, 20.0), (400.0, 300.0, 50.0), (300.0, 300.0, 80.0)
    items = [item(0, M.MAV_CMD_NAV_WAYPOINT, M.MAV_FRAME_GLOBAL_INT, lat=CMAC[0], lon=CMAC[1],
                  alt=CMAC[2]),
             item(1, M.MAV_CMD_NAV_TAKEOFF, R, lat=CMAC[0], lon=CMAC[1], alt=20.0),
             # far above what ANGLE_MAX 30 deg allows (~11 m/s)
             item(2, M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_FRAME_MISSION, p=(1.0, 20.0, -1.0, 0.0))]
    items += [item(3 + i, M.MAV_CMD_NAV_WAYPOINT, R, p=(0.0, 30.0, 0.0, 0.0), lat=ll(n, e)[0],
                   lon=ll(n, e)[1], alt=u) for i, (n, e, u) in enumerate((A, B, C))]
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        rows, hud, reached, cur = fly(c, items, "copter", sim_s=130.0)
    t, vh, vz = rows[:, 0], rows[:, 4], rows[:, 5]
    assert 9.5 <= vh.max() <= 11.8  # ANGLE_MAX, not DO_CHANGE_SPEED, caps the speed
    assert 2.2 <= vz.max() <= 2.5 + 0.2  # WPNAV_SPEED_UP 250 cm/s (take-off, steep leg)
    assert vz.min() >= -(1.5 + 0.2)  # WPNAV_SPEED_DN
    # within 2 m of the leg A -> B (param2 30 m ignored: WPNAV_RADIUS and S-curves)
    leg = rows[(rows[:, 2] > 380.0) & (rows[:, 1] > 30.0) & (rows[:, 1] < 270.0)]
    assert len(leg) > 20 and cross_track(leg, A[1::-1], B[1::-1]).max() <= 2.0
    assert reached[:4] == [2, 3, 4, 5] and 1 not in reached  # no REACHED for the take-off
    # hovers at the last waypoint
    end = rows[t >= t[-1] - 10.0]
    assert np.hypot(end[:, 1] - C[1], end[:, 2] - C[0]).max() <= 3.0
    assert end[:, 4].max() <= 0.5 and abs(end[:, 3] - C[2]).max() <= 1.0
    last = cur[-1]
    assert (last.seq, last.total, last.mission_state, last.mission_mode) == \
        (5, 5, M.MISSION_STATE_COMPLETE, 1)


@pytest.mark.parametrize("source", ["mock", "sitl"])
def test_plane_flies_within_its_limits(fresh, source):
    b = fresh(f"{source}-plane", **MOCK)
    A, B, L = (1000.0, 0.0, 50.0), (1000.0, 600.0, 200.0), (0.0, 600.0, 60.0)
    items = [item(0, M.MAV_CMD_NAV_WAYPOINT, M.MAV_FRAME_GLOBAL_INT, lat=CMAC[0], lon=CMAC[1],
                  alt=CMAC[2]),
             item(1, M.MAV_CMD_NAV_TAKEOFF, R, p=(15.0, 0, 0, 0), lat=CMAC[0], lon=CMAC[1],
                  alt=50.0),
             # an airspeed above AIRSPEED_MAX 30: ArduPlane ignores it
             item(2, M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_FRAME_MISSION, p=(0.0, 40.0, -1.0, 0.0))]
    items += [item(3 + i, M.MAV_CMD_NAV_WAYPOINT, R, lat=ll(n, e)[0], lon=ll(n, e)[1], alt=u)
              for i, (n, e, u) in enumerate((A, B))]
    items.append(item(5, M.MAV_CMD_NAV_LOITER_UNLIM, R, lat=ll(L[0], L[1])[0],
                      lon=ll(L[0], L[1])[1], alt=L[2]))
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        rows, hud, reached, cur = fly(c, items, "plane", sim_s=260.0)
    t, up, vh, vz = rows[:, 0], rows[:, 3], rows[:, 4], rows[:, 5]
    climbed = np.nonzero(up > 45.0)[0][0]
    after = rows[climbed + 100:]  # past the take-off climb-out (pitch-limited, not TECS)
    assert after[:, 4].min() >= 10.0 and after[:, 4].max() <= 30.0 + 2.0  # AIRSPEED_MIN/MAX
    air = np.array([h.airspeed for h in hud if h.alt > CMAC[2] + 40.0])
    assert air.max() <= 30.0 + 1.0 and np.median(air) == pytest.approx(22.0, abs=2.5)
    rate = window_rate(after, 5.0)  # SITL zooms briefly (~1 s, 8 m/s) in turns: 5 s means
    assert rate.max() <= 5.0 + 0.5 and rate.min() >= -(5.0 + 0.5)  # TECS_CLMB/SINK_MAX
    assert rate.max() >= 4.0  # the steep leg asks for more: it climbs at the limit
    assert reached[:3] == [2, 3, 4] and 1 not in reached and 5 not in reached
    # loiters at the end around L, at about WP_LOITER_RAD (80 m) plus the turn's own radius
    end = rows[t >= t[-1] - 60.0]
    r = np.hypot(end[:, 1] - L[1], end[:, 2] - L[0])
    assert 60.0 <= r.min() and r.max() <= 140.0
    assert abs(end[:, 3] - L[2]).max() <= 8.0
    last = cur[-1]
    assert (last.seq, last.total, last.mission_state, last.mission_mode) == \
        (5, 5, M.MISSION_STATE_ACTIVE, 1)


@pytest.mark.parametrize("source", ["mock", "sitl"])
@pytest.mark.parametrize("param,value,asked,lo,hi,sim_s", [
    ("ANGLE_MAX", 4500, 25.0, 14.5, 17.5, 80.0),  # SITL: 15.2 m/s level at 45 deg
    ("WPNAV_SPEED", 500, None, 4.7, 5.3, 150.0),  # no DO_CHANGE_SPEED: WPNAV_SPEED, cm/s
])
def test_copter_speed_follows_its_parameters(fresh, source, param, value, asked, lo, hi, sim_s):
    b = fresh(f"{source}-copter", **MOCK)
    far = ll(600.0, 0.0)
    items = [item(0, M.MAV_CMD_NAV_WAYPOINT, M.MAV_FRAME_GLOBAL_INT, lat=CMAC[0], lon=CMAC[1],
                  alt=CMAC[2]),
             item(1, M.MAV_CMD_NAV_TAKEOFF, R, lat=CMAC[0], lon=CMAC[1], alt=20.0)]
    if asked is not None:
        items.append(item(2, M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_FRAME_MISSION,
                          p=(1.0, asked, -1.0, 0.0)))
    items.append(item(len(items), M.MAV_CMD_NAV_WAYPOINT, R, lat=far[0], lon=far[1], alt=20.0))
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        ptype = M.MAV_PARAM_TYPE_INT16 if param == "ANGLE_MAX" else M.MAV_PARAM_TYPE_REAL32
        echo = c.param_set(param, value, ptype)
        assert echo is not None and echo.param_value == value
        rows, _, _, _ = fly(c, items, "copter", sim_s=sim_s)
    assert lo <= rows[:, 4].max() <= hi

"""Wind and faults in flight on a running MockFleet: set_wind while flying, per-vehicle wind,
slow and stall (now and after arming), and VFR_HUD / WIND as a ground station receives them.

Judged in simulated time (the fleet's flown track and ``time_boot_ms``); wall-clock waits only
bound how long a test may take.
"""
import math

import pymap3d
import pytest

from gcs.app.inputs import load_inputs
from gcs.app.mock import start_mock_fleet
from sitl_mock import Item, MockFleet
from sitl_mock._mav import MAVLINK_MSG_ID_WIND, mavlink2 as m
from sitl_mock.personality import AP_MODES, COPTER_MODES
from sitl_mock.testing import GroundSide, wait_for
from sitl_mock.wind import Wind, tas_per_eas
from tests.support.cli_helpers import small_plan_dir
from tests.support.contract_client import ContractClient

HOME = (47.397742, 8.545594, 488.0)
ALT = 80.0
SPEEDUP = 50.0


def wp(seq, e, n, alt, cmd=m.MAV_CMD_NAV_WAYPOINT):
    lat, lon, _ = pymap3d.enu2geodetic(e, n, 0.0, *HOME)
    return Item(seq, 6, cmd, 0, 1, 0.0, 0.0, 0.0, 0.0, round(lat * 1e7), round(lon * 1e7), alt)


def north_mission():
    """Home, take off to ALT, one leg north (5 km: the mock's flat local frame lowers its end
    by 2 m, so the height, and with it the true airspeed, hardly changes along it)."""
    return [wp(0, 0, 0, 0), wp(1, 0, 0, ALT, cmd=m.MAV_CMD_NAV_TAKEOFF), wp(2, 0, 5000, ALT)]


def launch(fleet, gs, sysid, kind="plane"):
    """Upload the mission to ``sysid`` and fly it (a plane arms in AUTO and takes off, a copter
    arms in GUIDED and starts in AUTO); returns once it is on the leg north."""
    assert gs.upload(sysid, north_mission())[0].type == m.MAV_MISSION_ACCEPTED
    modes = AP_MODES if kind == "plane" else COPTER_MODES
    if kind == "plane":
        gs.command(sysid, m.MAV_CMD_DO_SET_MODE, 1, modes["AUTO"])
        assert gs.command(sysid, m.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == m.MAV_RESULT_ACCEPTED
    else:
        gs.command(sysid, m.MAV_CMD_DO_SET_MODE, 1, modes["GUIDED"])
        assert gs.command(sysid, m.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == m.MAV_RESULT_ACCEPTED
        gs.command(sysid, m.MAV_CMD_DO_SET_MODE, 1, modes["AUTO"])
        assert gs.command(sysid, m.MAV_CMD_MISSION_START, 0, 0).result == m.MAV_RESULT_ACCEPTED
    assert wait_for(lambda: fleet.state(sysid)["seq"] == 2, 10.0)


def sim_wait(fleet, sysid, until_s):
    assert wait_for(lambda: fleet.sim_time_s(sysid) >= until_s, 30.0), "simulated time stood still"


def between(track, t0, t1):
    return [s for s in track if t0 <= s.time_s <= t1]


def tas(eas):
    return eas * tas_per_eas(HOME[2] + ALT)


def fleet_of(sysids=(1,), **kw):
    kw.setdefault("homes", {s: HOME for s in sysids})
    return MockFleet(sysids=sysids, boot_no_space_s=0, speedup=SPEEDUP, **kw)


def test_set_wind_while_flying_changes_one_vehicles_ground_speed():
    with fleet_of((1, 2)) as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        launch(fleet, gs, 1)
        launch(fleet, gs, 2)
        t0 = fleet.sim_time_s(1) + 10.0
        sim_wait(fleet, 1, t0)
        fleet.set_wind("8,0", sysid=1)  # from the north: a headwind for vehicle 1 only
        t1 = fleet.sim_time_s(1)
        assert fleet.wind(1) == Wind(8.0, 0.0) and fleet.wind(2).calm
        sim_wait(fleet, 1, t1 + 30.0)
        before = between(fleet.track(1), t0 - 8.0, t1 - 0.2)
        after = between(fleet.track(1), t1 + 0.2, t1 + 30.0)
        assert before and after
        assert all(s.speed_m_s == pytest.approx(tas(22.0), abs=0.02) for s in before)
        head = math.hypot(*Wind(8.0, 0.0).steady_m_s(ALT))  # 8 m/s: above the 60 m of the profile
        # (0.05: the leg's end is 2 m lower in the flat frame, and the true airspeed with it)
        assert all(s.speed_m_s == pytest.approx(tas(22.0) - head, abs=0.05) for s in after)
        other = between(fleet.track(2), t1 + 0.2, t1 + 30.0)
        assert other and all(s.speed_m_s == pytest.approx(tas(22.0), abs=0.02) for s in other)
        st = fleet.state(1)
        assert st["airspeed_m_s"] == pytest.approx(22.0, abs=0.01)  # it still flies its airspeed
        assert st["speed_m_s"] == pytest.approx(tas(22.0) - head, abs=0.05)


def test_per_vehicle_wind_at_start_and_bad_winds_refused():
    with fleet_of((1, 2), wind={2: "6,90,0.5"}) as fleet:
        assert fleet.wind(1).calm and fleet.wind(2) == Wind(6.0, 90.0, 0.5)
        with pytest.raises(ValueError, match="wind speed"):
            fleet.set_wind("-3,0")
    with pytest.raises(ValueError, match="not one of the fleet's"):
        MockFleet(sysids=(1,), wind={4: "6,90"})


def test_slow_caps_the_speed_for_its_simulated_time_then_lifts():
    with fleet_of() as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        launch(fleet, gs, 1)
        fleet.slow(1, 12.0, for_s=40.0)
        t0 = fleet.sim_time_s(1)
        assert fleet.state(1)["speed_cap_m_s"] == 12.0
        sim_wait(fleet, 1, t0 + 60.0)
        slowed = between(fleet.track(1), t0 + 0.2, t0 + 39.8)
        after = between(fleet.track(1), t0 + 40.2, t0 + 60.0)
        assert slowed and all(s.speed_m_s == pytest.approx(tas(12.0), abs=0.02) for s in slowed)
        assert after and all(s.speed_m_s == pytest.approx(tas(22.0), abs=0.02) for s in after)
        assert fleet.state(1)["speed_cap_m_s"] is None
        assert {s.seq for s in slowed + after} == {2} and {s.mode for s in slowed} == {"AUTO"}
        with pytest.raises(ValueError, match="AIRSPEED_MIN"):
            fleet.slow(1, 5.0, for_s=10.0)  # below a plane's minimum airspeed


@pytest.mark.parametrize("kind", ["plane", "copter"])
def test_stall_holds_the_vehicle_where_it_is_then_it_flies_on(kind):
    with fleet_of(vehicle=kind) as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        launch(fleet, gs, 1, kind)
        fleet.stall(1, 40.0)
        t0 = fleet.sim_time_s(1)
        here = fleet.state(1)
        assert 0.0 < here["held_s"] <= 40.0
        sim_wait(fleet, 1, t0 + 60.0)
        held = between(fleet.track(1), t0 + 0.2, t0 + 39.8)
        later = between(fleet.track(1), t0 + 40.2, t0 + 60.0)

        def off(s):
            e, n, _ = pymap3d.geodetic2enu(s.lat, s.lon, 0.0, here["lat"], here["lon"], 0.0)
            return math.hypot(e, n)

        reach = 0.5 if kind == "copter" else 2 * 80.0 + 10.0  # hovers / circles WP_LOITER_RAD
        assert held and max(off(s) for s in held) <= reach
        assert {s.seq for s in held} == {2} and {s.mode for s in held} == {"AUTO"}
        assert off(later[-1]) > reach  # then on its way north again
        assert fleet.state(1)["held_s"] == 0.0
    with fleet_of() as fleet, pytest.raises(ValueError, match="in the air"):
        fleet.stall(1, 10.0)  # on the ground


def test_faults_after_arming_wait_for_it():
    with fleet_of() as fleet, GroundSide(fleet.ports[1]) as gs:
        gs.hello()
        fleet.slow(1, 12.0, for_s=30.0, after_arm_s=40.0)
        sim_wait(fleet, 1, 60.0)  # not armed: nothing happens
        assert fleet.state(1)["speed_cap_m_s"] is None
        launch(fleet, gs, 1)
        armed_at = next(s.time_s for s in fleet.track(1) if s.armed)
        sim_wait(fleet, 1, armed_at + 80.0)
        track = fleet.track(1)
        assert all(s.speed_m_s > tas(20.0) for s in between(track, armed_at + 20.0, armed_at + 39.8))
        slowed = between(track, armed_at + 40.2, armed_at + 69.8)
        assert slowed and all(s.speed_m_s == pytest.approx(tas(12.0), abs=0.02) for s in slowed)
        assert all(s.speed_m_s > tas(20.0) for s in between(track, armed_at + 70.2, armed_at + 80.0))


def test_vfr_hud_and_wind_as_a_ground_station_receives_them():
    """Over the wire (pymavlink's default dialect, as gcs parses): VFR_HUD's airspeed and
    groundspeed, GLOBAL_POSITION_INT's velocity over the ground, ArduPlane's WIND estimate."""
    with fleet_of(wind="7,250") as fleet, GroundSide(fleet.ports[1]) as gs, \
            ContractClient(fleet.urls[1], 1) as c:
        gs.hello()
        launch(fleet, gs, 1)
        for mid in (m.MAVLINK_MSG_ID_VFR_HUD, m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, MAVLINK_MSG_ID_WIND):
            assert c.stream(mid, 2.0).result == m.MAV_RESULT_ACCEPTED
        settled_ms = (fleet.sim_time_s(1) + 40.0) * 1000.0  # the estimate settles (5 s lag)
        pos = c.recv("GLOBAL_POSITION_INT", 10.0, lambda p: p.time_boot_ms >= settled_ms)
        hud = c.recv("VFR_HUD", 5.0)  # the ones after it: as recent
        wind = c.recv("WIND", 5.0)
        assert hud is not None and pos is not None and wind is not None
        # the track is the leg's line: from where the take-off ended to the waypoint (ArduPlane),
        # about north; the wind from 250 comes from behind-left: a crab to the left, faster
        start = next(s for s in fleet.track(1) if s.seq == 2)
        se, sn, _ = pymap3d.geodetic2enu(start.lat, start.lon, 0.0, HOME[0], HOME[1], 0.0)
        bearing = math.atan2(-se, 5000.0 - sn)
        te, tn = Wind(7.0, 250.0).steady_m_s(ALT)
        along = te * math.sin(bearing) + tn * math.cos(bearing)
        across = te * math.cos(bearing) - tn * math.sin(bearing)
        v = 22.0 * tas_per_eas(HOME[2] + pos.relative_alt / 1000.0)  # at the height it flies
        gs_expect = math.sqrt(v ** 2 - across ** 2) + along
        assert hud.airspeed == pytest.approx(22.0, abs=0.01)
        assert hud.groundspeed == pytest.approx(gs_expect, abs=0.02)
        assert math.hypot(pos.vx, pos.vy) / 100.0 == pytest.approx(gs_expect, abs=0.02)
        assert math.atan2(pos.vy, pos.vx) == pytest.approx(bearing, abs=0.002)
        assert hud.heading == round(math.degrees(bearing - math.asin(across / v))) % 360
        assert wind.direction == pytest.approx(-110.0, abs=0.5)  # 250 deg, as -180..180
        assert wind.speed == pytest.approx(math.hypot(te, tn), abs=0.1) and wind.speed_z == 0.0


def test_a_replay_on_the_mock_flies_in_the_scenarios_wind(tmp_path):
    """gcs replay --mock / gcs demo start their vehicles in the scenario's [environment] wind."""
    scenario, _, _ = load_inputs(small_plan_dir(tmp_path))
    windy = scenario.replace(environment={"wind_speed_m_s": 6.0, "wind_from_deg": 250.0, "gust_m_s": 3.0})
    for sc, expect in ((scenario, Wind()), (windy, Wind(6.0, 250.0, gust_m_s=3.0))):
        fleet = start_mock_fleet(sc, [1, 2, 3], speedup=1.0)
        try:
            assert [fleet.wind(s) for s in (1, 2, 3)] == [expect] * 3
        finally:
            fleet.stop()

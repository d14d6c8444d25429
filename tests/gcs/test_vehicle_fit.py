"""Does the vehicle fit the mission: the needs of a mission, the check on fabricated limits, the
parameter values --set-params writes, and the parameter protocol against a fake vehicle that
loses messages (real MAVLink 2 frames both ways, packed and parsed by pymavlink)."""
from __future__ import annotations

import math

import pymap3d
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from gcs.mission.items import Mission, MissionItem
from gcs.link.params import read_vehicles, write_params
from gcs.link.limit_check import check_vehicles
from gcs.link.vehicle_limits import (Needs, VehicleInfo, check_fit, copter_angle_for_speed,
                                copter_speed_at_angle, mission_needs, param_changes)

MAV = mavlink2
HOME = (-35.363261, 149.165230, 584.0)
COPTER_DEFAULTS = {"WPNAV_SPEED": 1000.0, "WPNAV_SPEED_UP": 250.0, "WPNAV_SPEED_DN": 150.0, "ANGLE_MAX": 3000.0,
                   "PSC_ANGLE_MAX": 0.0}
PLANE_DEFAULTS = {"AIRSPEED_MIN": 10.0, "AIRSPEED_MAX": 30.0, "AIRSPEED_CRUISE": 22.0, "ROLL_LIMIT_DEG": 65.0,
                  "TECS_CLMB_MAX": 5.0, "TECS_SINK_MAX": 5.0}


def copter(sysid=2, **params):
    return VehicleInfo(sysid, MAV.MAV_TYPE_QUADROTOR, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, {**COPTER_DEFAULTS, **params})


def plane(sysid=1, **params):
    return VehicleInfo(sysid, MAV.MAV_TYPE_FIXED_WING, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, {**PLANE_DEFAULTS, **params})


# --------------------------------------------------------------------------------------------
# what a mission needs


def item(seq, command, frame=MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, east_m=0.0, north_m=0.0, z=0.0, p1=0.0, p2=0.0,
         p3=0.0):
    lat, lon, _ = pymap3d.enu2geodetic(east_m, north_m, 0.0, *HOME)
    return MissionItem(seq=seq, frame=frame, command=command, current=int(seq == 0), autocontinue=1, param1=p1,
                       param2=p2, param3=p3, param4=0.0, x=round(lat * 1e7), y=round(lon * 1e7), z=z)


def mission(speed_type=MAV.SPEED_TYPE_GROUNDSPEED, speed=20.0, radius=0.0):
    """Home; take-off to 100 m; speed; 1 km north climbing to 300 m; 1 km east descending to 250 m;
    loiter there."""
    return Mission(1, (
        item(0, MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_FRAME_GLOBAL_INT, z=584.0),
        item(1, MAV.MAV_CMD_NAV_TAKEOFF, z=100.0),
        MissionItem(seq=2, frame=MAV.MAV_FRAME_MISSION, command=MAV.MAV_CMD_DO_CHANGE_SPEED, current=0,
                    autocontinue=1, param1=float(speed_type), param2=speed, param3=-1.0, param4=0.0, x=0, y=0, z=0.0),
        item(3, MAV.MAV_CMD_NAV_WAYPOINT, north_m=1000.0, z=300.0, p2=radius),
        item(4, MAV.MAV_CMD_NAV_WAYPOINT, east_m=1000.0, north_m=1000.0, z=250.0, p2=radius),
        item(5, MAV.MAV_CMD_NAV_LOITER_UNLIM, east_m=1000.0, north_m=1000.0, z=250.0, p3=80.0),
    ))


def test_needs_of_a_mission():
    """200 m up over 1 km at 20 m/s: 4 m/s; 50 m down over 1 km: 1 m/s; a 70.6 m turn radius at
    20 m/s is a 30 deg bank, the 80 m loiter circle 27 deg."""
    n = mission_needs(mission(radius=20.0 ** 2 / (9.80665 * math.tan(math.radians(30.0)))))
    assert n.kind == "copter" and n.speed_m_s == 20.0
    assert n.climb_m_s == pytest.approx(4.0, rel=2e-3) and n.where["climb"] == "leg item 1 -> 3"
    assert n.descent_m_s == pytest.approx(1.0, rel=2e-3) and n.where["descent"] == "leg item 3 -> 4"
    assert n.bank_deg == pytest.approx(30.0, abs=1e-3)
    n = mission_needs(mission(MAV.SPEED_TYPE_AIRSPEED))
    assert n.kind == "plane"
    assert n.bank_deg == pytest.approx(math.degrees(math.atan(400 / (9.80665 * 80))), abs=1e-6)
    assert mission_needs(mission(MAV.SPEED_TYPE_AIRSPEED), "copter").kind == "copter"  # the scenario wins


def test_copter_speed_from_the_lean_angle():
    assert [copter_speed_at_angle(a) for a in (30, 45, 60)] == [10.3, 15.2, 18.6]  # measured on SITL
    assert copter_speed_at_angle(20) == pytest.approx(10.3 * math.sqrt(math.tan(math.radians(20)) /
                                                                       math.tan(math.radians(30))))
    assert copter_speed_at_angle(70) == 18.6
    assert copter_angle_for_speed(15.2) == pytest.approx(45.0, abs=1e-6)
    assert copter_angle_for_speed(18.7) is None


# --------------------------------------------------------------------------------------------
# the check on fabricated limits


def test_a_fitting_plan_passes():
    assert check_fit(copter(), Needs(2, "copter", 8.0, 2.4, 1.4, 30.0)) == []
    assert check_fit(plane(), Needs(1, "plane", 22.3, 4.0, 3.0, 30.0)) == []


def test_copter_refusals_name_the_parameter():
    needs = Needs(2, "copter", 12.0, 4.1, 2.0, 30.0, {"climb": "leg item 3 -> 4"})
    got = {p.parameter: str(p) for p in check_fit(copter(), needs)}
    assert got == {
        "WPNAV_SPEED_UP": "UAV 2: WPNAV_SPEED_UP = 250 cm/s (2.5 m/s) but the plan climbs at 4.1 m/s (leg item 3 -> 4)",
        "WPNAV_SPEED_DN": "UAV 2: WPNAV_SPEED_DN = 150 cm/s (1.5 m/s) but the plan descends at 2.0 m/s",
        "ANGLE_MAX": "UAV 2: ANGLE_MAX = 3000 cdeg (30 deg) allows about 10.3 m/s but the plan flies 12.0 m/s",
    }
    # a position-controller lean limit overrides ANGLE_MAX
    got = check_fit(copter(ANGLE_MAX=4500.0, PSC_ANGLE_MAX=30.0), Needs(2, "copter", 12.0))
    assert [p.parameter for p in got] == ["PSC_ANGLE_MAX"]
    assert check_fit(copter(ANGLE_MAX=4500.0), Needs(2, "copter", 12.0)) == []


def test_plane_refusals_name_the_parameter():
    p = plane()
    assert [str(x) for x in check_fit(p, Needs(1, "plane", 32.0))] == [
        "UAV 1: AIRSPEED_MAX = 30 m/s but the plan flies 32.0 m/s (ArduPlane ignores a speed outside "
        "[AIRSPEED_MIN, AIRSPEED_MAX])"]
    assert [x.parameter for x in check_fit(p, Needs(1, "plane", 8.0))] == ["AIRSPEED_MIN"]
    got = check_fit(plane(ROLL_LIMIT_DEG=25.0), Needs(1, "plane", 20.0, 6.0, 5.5, 30.0))
    assert [x.parameter for x in got] == ["ROLL_LIMIT_DEG", "TECS_CLMB_MAX", "TECS_SINK_MAX"]
    assert str(got[0]) == "UAV 1: ROLL_LIMIT_DEG = 25 deg but the plan's turns need 30.0 deg"


def test_type_mismatch_is_named_and_limits_still_judged():
    got = check_fit(copter(), Needs(2, "plane", 22.0))
    assert str(got[0]) == ('UAV 2: HEARTBEAT type MAV_TYPE_QUADROTOR (2) is a copter but the mission is built '
                           'for a plane ([[vehicle]] type = "plane")')
    assert [p.parameter for p in got] == ["HEARTBEAT", "ANGLE_MAX"]
    rover = VehicleInfo(3, MAV.MAV_TYPE_GROUND_ROVER, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, {})
    assert "no limit check for this vehicle type" in str(check_fit(rover, Needs(3, None))[0])


def test_missing_parameters_are_problems():
    p = copter()
    del p.params["WPNAV_SPEED_DN"]
    got = check_fit(p, Needs(2, "copter", 8.0))
    assert [str(x) for x in got] == ["UAV 2: no answer to PARAM_REQUEST_READ WPNAV_SPEED_DN: limits unknown (give "
                                     "--no-limit-check for a vehicle that does not answer parameters)"]
    del p.params["PSC_ANGLE_MAX"]  # optional: older firmware
    p.params["WPNAV_SPEED_DN"] = 150.0
    assert check_fit(p, Needs(2, "copter", 8.0)) == []


def test_param_changes_raise_with_margin_and_refuse_what_no_range_holds():
    ch, left = param_changes(copter(), Needs(2, "copter", 14.0, 4.1, 2.0))
    assert left == []
    assert ch["WPNAV_SPEED_UP"] == 460.0 and ch["WPNAV_SPEED_DN"] == 220.0  # 410 and 200 cm/s + 10 %
    assert ch["WPNAV_SPEED"] == 1400.0
    assert copter_speed_at_angle(ch["ANGLE_MAX"] / 100) >= 14.0 * 1.1
    assert ch["ANGLE_MAX"] % 100 == 0
    ch, left = param_changes(copter(), Needs(2, "copter", 8.0, 1.0, 6.0))
    assert [str(p) for p in left] == ["UAV 2: WPNAV_SPEED_DN cannot hold 600 cm/s: its valid range is 10 .. 500 cm/s"]
    ch, left = param_changes(copter(), Needs(2, "copter", 19.0))
    assert [p.parameter for p in left] == ["ANGLE_MAX"] and "no ANGLE_MAX gives 19.0 m/s" in str(left[0])
    ch, left = param_changes(plane(), Needs(1, "plane", 8.0))
    assert [p.parameter for p in left] == ["AIRSPEED_MIN"] and "is not lowered" in str(left[0])
    ch, left = param_changes(plane(ROLL_LIMIT_DEG=25.0), Needs(1, "plane", 33.0, 6.0, 1.0, 30.0))
    assert left == [] and ch == {"AIRSPEED_MAX": 36.3, "ROLL_LIMIT_DEG": 33.0, "TECS_CLMB_MAX": 6.6}


# --------------------------------------------------------------------------------------------
# the parameter protocol against a fake vehicle


class FakeVehicle:
    """A Link to one ArduPilot-like vehicle: HEARTBEAT, PARAM_REQUEST_READ by name answered with
    PARAM_VALUE (index 65535), PARAM_SET echoed (clamped to ``ranges``), unknown names
    unanswered; the first ``lose`` answers to each name are lost.  Frames are packed by the
    vehicle's pymavlink instance and parsed by the ground's, as on a wire."""

    def __init__(self, sysid, mav_type, params, lose=0, ranges=None):
        self.sysid = sysid
        self.mav_type = mav_type
        self.params = dict(params)
        self.lose = lose
        self.ranges = ranges or {}
        self.asked: dict[str, int] = {}
        self.sets: list[tuple[str, float]] = []
        self.tx = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.rx = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        self.out: list = []
        self.heartbeats = 0

    def _emit(self, msg):
        self.out += self.rx.parse_buffer(msg.pack(self.tx)) or []

    def _value(self, name):
        self._emit(MAV.MAVLink_param_value_message(name.encode(), self.params[name], MAV.MAV_PARAM_TYPE_REAL32,
                                                   len(self.params), 65535))

    def send(self, msg):
        msg = self.tx.parse_buffer(msg.pack(self.rx))[0]  # over the "wire"
        t = msg.get_type()
        if getattr(msg, "target_system", self.sysid) != self.sysid:
            return
        if t == "PARAM_REQUEST_READ":
            name = msg.param_id
            n = self.asked[name] = self.asked.get(name, 0) + 1
            if name in self.params and n > self.lose:
                self._value(name)
        elif t == "PARAM_SET" and msg.param_id in self.params:
            lo, hi = self.ranges.get(msg.param_id, (-math.inf, math.inf))
            self.params[msg.param_id] = min(max(msg.param_value, lo), hi)
            self.sets.append((msg.param_id, msg.param_value))
            self._value(msg.param_id)

    def poll(self):
        if self.heartbeats < 3 or len(self.out) == 0:  # a heartbeat now and then
            self.heartbeats += 1
            self._emit(MAV.MAVLink_heartbeat_message(self.mav_type, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 3, 3))
        out, self.out = self.out, []
        return out

    def fileno(self):
        return None


def test_read_with_loss_re_asks_until_answered():
    vs = {1: FakeVehicle(1, MAV.MAV_TYPE_FIXED_WING, PLANE_DEFAULTS, lose=2),
          2: FakeVehicle(2, MAV.MAV_TYPE_QUADROTOR, COPTER_DEFAULTS, lose=1)}
    infos = read_vehicles(vs, [1, 2], timeout_s=10.0)
    assert infos[1].kind == "plane" and infos[1].params == PLANE_DEFAULTS
    assert infos[2].kind == "copter" and infos[2].params == COPTER_DEFAULTS
    # every name it knows asked until answered (the first two answers to each lost); the older
    # alias names (unknown to it) only from the second round on, so asked fewer times
    assert all(vs[1].asked[n] >= 3 for n in PLANE_DEFAULTS) and all(vs[2].asked[n] >= 2 for n in COPTER_DEFAULTS)
    aliases = set(vs[1].asked) - set(PLANE_DEFAULTS)
    assert aliases and all(0 < vs[1].asked[a] < vs[1].asked["AIRSPEED_MIN"] for a in aliases)


def test_read_bounded_when_a_name_is_never_answered():
    params = {k: v for k, v in COPTER_DEFAULTS.items() if k != "WPNAV_SPEED_UP"}
    vs = {3: FakeVehicle(3, MAV.MAV_TYPE_HEXAROTOR, params)}
    infos = read_vehicles(vs, [3], timeout_s=1.5)
    assert "WPNAV_SPEED_UP" not in infos[3].params and vs[3].asked["WPNAV_SPEED_UP"] >= 2
    probs = check_fit(infos[3], Needs(3, "copter", 5.0))
    assert [p.parameter for p in probs] == ["WPNAV_SPEED_UP"]


def test_check_vehicles_refuses_then_set_params_writes_and_confirms():
    m = mission(MAV.SPEED_TYPE_GROUNDSPEED, speed=10.0)  # climbs at 2 m/s, descends at 0.5 m/s
    z = {3: 500.0, 4: 450.0, 5: 450.0}  # 400 m up, then 50 m down
    steep = Mission(1, tuple(MissionItem(**{**it.__dict__, "z": z[it.seq]}) if it.seq in z else it for it in m.items))
    fake = FakeVehicle(1, MAV.MAV_TYPE_QUADROTOR, COPTER_DEFAULTS, lose=1)
    assert check_vehicles({1: fake}, {1: m}, timeout_s=10.0) == []
    probs = check_vehicles({1: fake}, {1: steep}, timeout_s=10.0)  # 400 m up over 1 km at 10 m/s
    assert [str(p) for p in probs] == ["UAV 1: WPNAV_SPEED_UP = 250 cm/s (2.5 m/s) but the plan climbs at 4.0 m/s "
                                       "(leg item 1 -> 3)"]
    assert fake.sets == []
    assert check_vehicles({1: fake}, {1: steep}, set_params=True, timeout_s=10.0) == []
    assert fake.sets == [("WPNAV_SPEED_UP", 440.0)] and fake.params["WPNAV_SPEED_UP"] == 440.0
    assert check_vehicles({1: fake}, {1: steep}, timeout_s=10.0) == []  # read back: fits now


def test_set_params_reports_a_clamped_value():
    fake = FakeVehicle(1, MAV.MAV_TYPE_QUADROTOR, COPTER_DEFAULTS, ranges={"WPNAV_SPEED_UP": (10, 300)})
    infos = read_vehicles({1: fake}, [1], timeout_s=10.0)
    probs = write_params({1: fake}, [1], infos, {1: {"WPNAV_SPEED_UP": 440.0}}, timeout_s=1.0)
    assert [str(p) for p in probs] == ["UAV 1: PARAM_SET WPNAV_SPEED_UP = 440 but the vehicle holds 300"]
    assert infos[1].params["WPNAV_SPEED_UP"] == 250.0  # not taken as set


# --------------------------------------------------------------------------------------------
# the command line against mock vehicles (real UDP on 127.0.0.1; the mock serves ArduPilot's
# default parameters)


def _gcs(capsys, *argv):
    from gcs.cli import main

    capsys.readouterr()
    code = main([str(a) for a in argv])
    got = capsys.readouterr()
    return code, got.out, got.err


def test_cli_refuses_before_upload_and_no_limit_check_skips(capsys):
    from pathlib import Path

    from sitl_mock.fleet import MockFleet

    paper = Path(__file__).resolve().parents[2] / "missions" / "paper_scenario2"
    with MockFleet(sysids=(1, 2, 3), vehicle="copter") as fleet:
        code, out, err = _gcs(capsys, "upload", paper, "--connect", fleet.urls[1])
        assert code == 1
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("gcs upload: error: check failed, nothing uploaded: ")
        assert "UAV 3: ANGLE_MAX = 3000 cdeg (30 deg) allows about 10.3 m/s but the plan flies 17.5 m/s" in lines[0]
        printed = [ln for ln in out.splitlines() if ln.startswith("UAV ")]  # one line per problem
        for s in (1, 2, 3):
            assert sum(ln.startswith(f"UAV {s}: HEARTBEAT type MAV_TYPE_QUADROTOR") for ln in printed) == 1
            assert sum(ln.startswith(f"UAV {s}: ANGLE_MAX = 3000 cdeg") for ln in printed) == 1
        assert all(ln in lines[0] for ln in printed)
        assert all(fleet.mission(s) == [] for s in (1, 2, 3))
        code, out, err = _gcs(capsys, "upload", paper, "--connect", fleet.urls[1], "--no-limit-check")
        assert code == 0, err
        assert "vehicle limit check skipped (--no-limit-check)" in out
        assert all(len(fleet.mission(s)) > 0 for s in (1, 2, 3))
        code, out, err = _gcs(capsys, "upload", paper, "--connect", fleet.urls[1], "--no-limit-check", "--set-params")
        assert code == 2 and "not allowed with argument" in err

"""The replay's per-vehicle state machine (gcs.flight.vehicle_run) driven message by message, no sockets:
the command sequence per vehicle type as ArduPilot SITL needs it, the home check, the armable wait,
a copter that disarmed on the ground started again, the time limit."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.mission.items import Mission, MissionItem
from gcs.flight.vehicle_run import ControlError, FlightSettings, HomeMismatch, RunPhase, VehicleRun

HOME = (-35.363261, 149.16523, 584.0, 38.7)
LAT, LON = round(HOME[0] * 1e7), round(HOME[1] * 1e7)


def _mission():
    def it(seq, cmd, x=LAT, y=LON, z=100.0, frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
        return MissionItem(seq, frame, cmd, 0, 1, 0.0, 0.0, 0.0, 0.0, x, y, z, 0)
    return Mission(1, (it(0, mav.MAV_CMD_NAV_WAYPOINT, z=584.0, frame=mav.MAV_FRAME_GLOBAL_INT),
                       it(1, mav.MAV_CMD_NAV_TAKEOFF),
                       it(2, mav.MAV_CMD_NAV_WAYPOINT, x=LAT + 10000),
                       it(3, mav.MAV_CMD_NAV_WAYPOINT, x=LAT + 20000)))


def _hb(mav_type, armed=False, mode=0):
    base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return mav.MAVLink_heartbeat_message(mav_type, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base, mode, 3, 3)


class Sim:
    """Feeds a VehicleRun what ArduPilot SITL sends; records the commands it answers."""

    def __init__(self, mav_type, home=HOME, **settings):
        self.run = VehicleRun(1, _mission(), home, FlightSettings(**settings), "gcs sitl X", "tcp:x")
        self.type, self.t, self.boot_ms, self.commands = mav_type, 0.0, 100_000, []
        self.home_e7 = (LAT, LON)
        self.rel_alt = 0.0
        self.refuse = {}

    def telemetry(self, prearm=True, fix=3):
        r, bit = self.run, mav.MAV_SYS_STATUS_PREARM_CHECK
        self.boot_ms += 250
        r.on_message(mav.MAVLink_global_position_int_message(self.boot_ms, LAT, LON, 584000,
                                                             int(self.rel_alt * 1000), 0, 0, 0, 0), self.t)
        r.on_message(mav.MAVLink_sys_status_message(bit, bit, bit if prearm else 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0),
                     self.t)
        r.on_message(mav.MAVLink_gps_raw_int_message(0, fix, LAT, LON, 0, 0, 0, 0, 0, 10), self.t)
        r.on_message(mav.MAVLink_ekf_status_report_message(0x33f, 0, 0, 0, 0, 0), self.t)
        r.on_message(mav.MAVLink_mission_current_message(0, 4, 0, 0), self.t)

    def step(self, **telemetry):
        """One loop iteration: telemetry in, the run's messages out, each command acknowledged."""
        self.t += 0.05
        self.telemetry(**telemetry)
        for m in self.run.poll(self.t):
            if m.get_type() != "COMMAND_LONG":
                continue
            if m.command == mav.MAV_CMD_REQUEST_MESSAGE:
                self.run.on_message(mav.MAVLink_home_position_message(
                    self.home_e7[0], self.home_e7[1], 584090, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0), self.t)
                continue
            self.commands.append((m.command, int(m.param2)))
            res = self.refuse.get(m.command, mav.MAV_RESULT_ACCEPTED)
            self.run.on_message(mav.MAVLink_command_ack_message(m.command, res, 0, 0, 255, 190), self.t)
            if m.command == mav.MAV_CMD_DO_SET_MODE and res == mav.MAV_RESULT_ACCEPTED:  # as SITL's next
                self.run.on_message(_hb(self.type, mode=int(m.param2)), self.t)  # HEARTBEAT shows it

    def start(self, **telemetry):
        self.run.on_message(_hb(self.type), self.t)
        for _ in range(40):
            self.step(**telemetry)
            self.run.cleared = self.run.home_ok  # what fly_missions does once every home is right
            if self.run.waiting_for_start:
                self.run.release(self.t)
        return self.run


def _flow(cmds):
    names = {mav.MAV_CMD_DO_SET_MODE: "mode", mav.MAV_CMD_COMPONENT_ARM_DISARM: "arm",
             mav.MAV_CMD_MISSION_START: "start"}
    return [f"{names[c]} {p}" if c == mav.MAV_CMD_DO_SET_MODE else names[c]
            for c, p in cmds if c in names]


def test_copter_guided_then_arm_auto_start_and_telemetry_asked():
    sim = Sim(mav.MAV_TYPE_QUADROTOR)
    run = sim.start()
    asked = [p for c, p in sim.commands if c == mav.MAV_CMD_SET_MESSAGE_INTERVAL]
    assert len(asked) == 6  # GLOBAL_POSITION_INT, MISSION_CURRENT, SYS_STATUS, GPS_RAW_INT, EKF, HOME
    # ArduCopter: GUIDED (4) before the common start, then arm, AUTO (3), MISSION_START back to back
    assert _flow(sim.commands) == ["mode 4", "arm", "mode 3", "start"]
    assert run.phase is RunPhase.FLYING and run.log.kind == "copter" and run.log.start_s is not None


def test_plane_auto_then_arm():
    sim = Sim(mav.MAV_TYPE_FIXED_WING)
    sim.start()
    assert _flow(sim.commands) == ["mode 10", "arm"]  # ArduPlane AUTO (10), then arm: it launches


def test_copter_disarmed_on_the_ground_is_started_again_then_given_up():
    sim = Sim(mav.MAV_TYPE_QUADROTOR)
    run = sim.start()
    sim.t += 1.0
    run.on_message(_hb(mav.MAV_TYPE_QUADROTOR, armed=False), sim.t)  # DISARM_DELAY ran out
    for _ in range(10):
        sim.step()
    assert _flow(sim.commands) == ["mode 4", "arm", "mode 3", "start"] + ["arm", "mode 3", "start"]
    with pytest.raises(ControlError, match="vehicle 1: disarmed on the ground after 3 starts"):
        for _ in range(3):
            sim.t += 1.0
            run.on_message(_hb(mav.MAV_TYPE_QUADROTOR, armed=False), sim.t)
            for _ in range(10):
                sim.step()


def test_wrong_home_names_the_home_to_boot_with_and_commands_nothing():
    sim = Sim(mav.MAV_TYPE_FIXED_WING)
    sim.home_e7 = (LAT + 450_000, LON)  # 5 km north
    with pytest.raises(HomeMismatch) as e:
        sim.start()
    assert str(e.value).startswith("vehicle 1: its home -35.3182610,149.1652300,584.1 m is 5009 m")  # 0.045 deg of latitude
    assert "start its SITL with --home -35.3632610,149.1652300,584.00,39" in str(e.value)
    assert _flow(sim.commands) == []


def test_never_armable_gives_the_prearm_reason():
    sim = Sim(mav.MAV_TYPE_QUADROTOR, ready_timeout_s=5.0)
    sim.run.on_message(mav.MAVLink_statustext_message(2, b"PreArm: Gyros inconsistent"), 0.0)
    with pytest.raises(ControlError, match=r"vehicle 1: not armable after 5 s of its time .*: "
                                           r"PreArm: Gyros inconsistent"):
        sim.start(prearm=False)
    assert _flow(sim.commands) == []


def test_the_armable_wait_counts_from_when_it_begins_not_from_the_first_position_ever():
    """Telemetry seen long before the run waits for armable (a vehicle booted long ago, a start
    delayed by uploads or a re-plan) is not time waited: found on SITL, where such a run failed
    "not armable after 3185 s of its time (0 s wall)" the moment it began to wait."""
    sim = Sim(mav.MAV_TYPE_FIXED_WING, ready_timeout_s=300.0)
    for _ in range(2000):  # 500 s of the vehicle's time before the run is polled
        sim.telemetry()
    run = sim.start()
    assert run.phase is not RunPhase.READY and _flow(sim.commands) == ["mode 10", "arm"]


def test_arm_refused_names_the_reason():
    sim = Sim(mav.MAV_TYPE_FIXED_WING)
    sim.refuse[mav.MAV_CMD_COMPONENT_ARM_DISARM] = mav.MAV_RESULT_FAILED
    sim.run.on_message(mav.MAVLink_statustext_message(2, b"Arm: Throttle too high"), 0.0)
    with pytest.raises(ControlError, match=r"vehicle 1: arm refused \(FAILED\): Arm: Throttle too high"):
        sim.start()


def test_time_limit_stops_a_late_vehicle_with_where_it_was():
    sim = Sim(mav.MAV_TYPE_FIXED_WING, time_limit_s=20.0)
    run = sim.start()
    sim.rel_alt = 50.0
    for _ in range(120):  # 30 s of vehicle time at 0.25 s a step, going nowhere
        sim.step()
        if run.done:
            break
    assert run.done and not run.log.arrived
    assert run.log.message.startswith("UAV 1: did not reach its goal (item 3) within the time limit of 20 s")
    assert "at item 0, 0.22 km from its goal, 50 m above home" in run.log.message


def test_speed_corrections_while_cruising_by_the_missions_speed_type():
    from gcs.flight.schedule import ScheduleKeeper

    sim = Sim(mav.MAV_TYPE_FIXED_WING)
    sim.run.schedule = ScheduleKeeper(10.0, 20.0, 14.0, 28.0, final_m=10.0, update_s=0.0)
    run = sim.start()
    assert run.phase is RunPhase.FLYING
    run.log.takeoff_end_s = run.log.last_time_s  # past its take-off item
    for _ in range(5):
        sim.step()
    speeds = [p for c, p in sim.commands if c == mav.MAV_CMD_DO_CHANGE_SPEED]
    # 2.2 km left and ~10 s to go: it asks for its top speed (28 m/s), as ground speed (1: the
    # mission's DO_CHANGE_SPEED type is absent here, so the ground-speed default)
    assert speeds and speeds[0] == 28 and run.log.speed_commands[0][1] == 28.0


def test_an_unanswered_speed_correction_is_dropped_not_fatal():
    from gcs.flight.schedule import ScheduleKeeper

    sim = Sim(mav.MAV_TYPE_FIXED_WING)
    sim.run.schedule = ScheduleKeeper(10.0, 20.0, 14.0, 28.0, final_m=10.0, update_s=1e9)
    run = sim.start()
    run.log.takeoff_end_s = run.log.last_time_s
    run._keep_schedule(1.0)
    assert run.queue and run.queue[0].command == mav.MAV_CMD_DO_CHANGE_SPEED
    for _ in range(20):  # telemetry goes on, the command is never acknowledged
        sim.t += 1.0
        sim.telemetry()
        run.poll(sim.t)
    assert not run.queue and not run.done


def _resume_mission():
    def it(seq, cmd, x=LAT, y=LON, z=100.0, frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
        return MissionItem(seq, frame, cmd, 0, 1, 0.0, 0.0, 0.0, 0.0, x, y, z, 0)
    return Mission(1, (it(0, mav.MAV_CMD_NAV_WAYPOINT, z=584.0, frame=mav.MAV_FRAME_GLOBAL_INT),
                       it(1, mav.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 0.0, mav.MAV_FRAME_MISSION),
                       it(2, mav.MAV_CMD_NAV_WAYPOINT, x=LAT + 12000, y=LON + 3000),
                       it(3, mav.MAV_CMD_NAV_WAYPOINT, x=LAT + 15000, y=LON + 6000),
                       it(4, mav.MAV_CMD_NAV_WAYPOINT, x=LAT + 30000, y=LON + 6000),
                       it(5, mav.MAV_CMD_NAV_LOITER_UNLIM, x=LAT + 30000, y=LON + 6000)))


def test_a_mission_swapped_in_flight_becomes_the_run_s_route_and_goal():
    """gcs.flight.dynamic hands a new mission to a flying run: its goal is the new last waypoint,
    the speed is commanded, a MISSION_CURRENT of the old mission still on its way is not taken for
    progress on the new one, and the goal reached is the new one's."""
    sim = Sim(mav.MAV_TYPE_FIXED_WING)
    run = sim.start()
    assert run.phase is RunPhase.FLYING and run.log.goal_seq == 3
    sim.commands.clear()
    run.adopt(_resume_mission(), 2, 23.5, 900.0)
    assert run.log.goal_seq == 4 and run.log.current_seq == 2 and run.goal_e7 == (LAT + 30000, LON + 6000)
    assert [seq for seq, _, _ in run.route] == [2, 3, 4]
    sim.step()  # Sim's telemetry reports MISSION_CURRENT 0: the old mission's, not counted
    assert run.log.current_seq == 2 and not run.log.arrived
    assert (mav.MAV_CMD_DO_CHANGE_SPEED, 23) in [(c, int(p)) for c, p in sim.commands]
    assert run.log.speed_commands[-1][1] == 23.5 and len(run.log.swaps) == 1
    run.on_message(mav.MAVLink_mission_current_message(2, 6, 0, 0), sim.t)  # the resume item confirmed
    run.on_message(mav.MAVLink_mission_item_reached_message(4), sim.t)
    assert run.log.arrived and run.log.reached == {4: run.log.last_time_s}

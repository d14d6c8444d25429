"""A recorded flight (a ``.tlog`` of :mod:`gcs.link.tlog`) turned back into the replay's tracks
and checks.

:func:`flight_logs` reads a log back into one :class:`gcs.flight.vehicle_run.FlightLog` per
vehicle by the replay's own rules (positions in the order received and never back in time, the
start at the acknowledgement of the last start command, take-off end and item progress from
MISSION_CURRENT / MISSION_ITEM_REACHED after it), so :func:`recorded_flight` writes the same
``track_uav<sysid>.csv`` as the replay that flew it, and runs the same checks.
"""
from __future__ import annotations

import os

from ..dialect import MAV
from ..flight.commands import goal_seq, takeoff_seq, vehicle_kind
from ..flight.control import FlightLog
from ..link.connection import GCS_COMPID, GCS_SYSID
from ..link.dispatcher import addressed_elsewhere
from ..link.tlog import read_tlog
from ..mission.items import Mission
from .errors import InputError
from .flightlog import flight_folder
from .inputs import load_inputs, missions_to_fly
from .replay import ReplayResult, Tolerances, judge_flight

__all__ = ["flight_logs", "recorded_flight"]


def _start_command(records, sysid: int) -> int:
    """The command whose ACK starts ``sysid``'s flight: MISSION_START where one was sent (a
    copter, a generic autopilot), else the arming (ArduPlane launches on being armed in AUTO)."""
    for r in records:
        m = r.msg
        if r.out and m.get_type() == "COMMAND_LONG" and m.target_system == sysid \
                and m.command == MAV.MAV_CMD_MISSION_START:
            return MAV.MAV_CMD_MISSION_START
    return MAV.MAV_CMD_COMPONENT_ARM_DISARM


class _Rebuild:
    """One vehicle's FlightLog rebuilt from its messages (the rules of VehicleRun.on_message)."""

    def __init__(self, sysid: int, mission: Mission, start_cmd: int):
        self.log = FlightLog(sysid, goal_seq(mission), takeoff_seq(mission),
                             hold_seq=next((it.seq for it in mission.items
                                            if it.command == MAV.MAV_CMD_NAV_LOITER_TIME), -1))
        self.start_cmd = start_cmd
        self.sent = False  # the start command sent afresh, its ACK awaited
        self.started = False

    def sent_command(self, m) -> None:
        if m.command == self.start_cmd and m.confirmation == 0 and \
                (self.start_cmd != MAV.MAV_CMD_COMPONENT_ARM_DISARM or m.param1 >= 0.5):
            self.sent = True

    def received(self, m, t_s: float) -> None:
        log, t = self.log, m.get_type()
        if t == "HEARTBEAT" and m.type != MAV.MAV_TYPE_GCS and log.kind == "other":
            log.kind = vehicle_kind(m)
        elif t == "COMMAND_ACK" and self.sent and m.command == self.start_cmd \
                and m.result == MAV.MAV_RESULT_ACCEPTED:
            self.sent, self.started = False, True
            log.start_s = log.last_time_s
            log.started_wall = t_s
        elif t == "GLOBAL_POSITION_INT":
            log.add_position(m)
        elif t == "MISSION_CURRENT" and self.started:
            log.passed_item(int(m.seq))
        elif t == "MISSION_ITEM_REACHED" and self.started:
            log.reached.setdefault(int(m.seq), log.last_time_s if log.last_time_s is not None else 0.0)


def flight_logs(path, missions: dict[int, Mission], gcs_sysid: int = GCS_SYSID,
                gcs_compid: int = GCS_COMPID) -> dict[int, FlightLog]:
    """{sysid: FlightLog} of the vehicles of ``missions`` in the ``.tlog`` at ``path`` (an
    :class:`InputError` for a file that is not one, or holds none of them)."""
    try:
        records = list(read_tlog(path, gcs_sysid))
    except OSError as e:
        raise InputError(f"{path}: {e.strerror or e}") from None
    heard = sorted({r.msg.get_srcSystem() for r in records if not r.out})
    if not any(s in heard for s in missions):
        raise InputError(f"{path}: no message from vehicle(s) {sorted(missions)} in it"
                         + (f" (it holds {heard})" if heard else " (not a .tlog, or empty)"))
    runs = {s: _Rebuild(s, m, _start_command(records, s)) for s, m in missions.items()}
    for r in records:
        m = r.msg
        if r.out:
            if m.get_type() == "COMMAND_LONG" and m.target_system in runs:
                runs[m.target_system].sent_command(m)
            continue
        if addressed_elsewhere(m, gcs_sysid, gcs_compid):
            continue
        run = runs.get(m.get_srcSystem())
        if run is not None:
            run.received(m, r.t_s)
    return {s: run.log for s, run in runs.items()}


def recorded_flight(tlog: str, plan_input: str | None, out_dir: str, tol=None, scenario_path=None,
                    pictures: bool = True):
    """The replay's result (:class:`gcs.app.replay.ReplayResult`) of a recorded flight: the
    vehicles' tracks rebuilt from ``tlog``, written as CSVs (and pictures) into ``out_dir`` and
    checked against the plan of ``plan_input`` (a plan.json or a folder with one; None: the
    flight's folder, :func:`flight_folder`).  A flight whose scenario re-plans in flight
    (``[[threat]]``) is refused: its swaps are not rebuilt from a log yet."""
    if not os.path.isfile(tlog):
        raise InputError(f"{tlog}: no such file")
    scenario, plan, folder = load_inputs(plan_input or flight_folder(tlog), scenario_path)
    if plan is None:
        raise InputError(f"{plan_input}: a scenario, not a plan; give the flight's plan.json or its folder "
                         "(--plan)")
    if scenario.threats:
        raise InputError(f"{scenario.name}: its [[threat]] re-plans are not rebuilt from a log; "
                         "tracks and checks of a recorded flight need a scenario without threats")
    missions = missions_to_fly(scenario, plan, folder)
    logs = flight_logs(tlog, missions)
    tracks, arrivals, checks, files, msgs = judge_flight(scenario, plan, missions, logs, out_dir,
                                                         tol or Tolerances(), pictures=pictures)
    return ReplayResult(tracks, arrivals, checks, files, 0.0, msgs)

"""Swap the missions of flying vehicles: upload in AUTO, verify, resume at the right item.

What ArduPilot does with a mission written while it flies it (measured on ArduCopter and
ArduPlane SITL, tests/sitl/test_contract_swap.py; ArduPilot's AP_Mission and
MissionItemProtocol): no mode change, the current seq is kept; MISSION_COUNT truncates the
stored mission and each item is stored as it arrives, so a failed upload leaves a mix the
vehicle flies; ArduPlane finishes the nav item it had loaded, ArduCopter restarts a running
waypoint from the new item at the same seq at once; MISSION_SET_CURRENT makes either fly the
stored item ``seq`` from where it is (MISSION_CURRENT answers at once).

:func:`swap_missions` does, for every vehicle in parallel (:class:`SwapJob`, one receive loop):

1. the verified upload of the new mission (the uploader's :class:`~gcs.link.job.VehicleJob`;
   no backup download when the caller gives the old mission);
2. MISSION_SET_CURRENT ``resume_seq``, confirmed by MISSION_CURRENT: the swap is active;
3. on a failure: the old mission uploaded again (verified) and the current item set back to
   where the vehicle was (its last MISSION_CURRENT), so it keeps flying its old mission;
4. if that fails too: a hold, DO_REPOSITION to the caller's safe point (GUIDED, ArduPilot
   loiters there; confirmed by COMMAND_ACK) or, without one, mode LOITER where it is (confirmed
   by HEARTBEAT); both the one command operation of :mod:`gcs.link.command_op`.

Every wait is bounded (the uploader's settings, ``max_seconds`` for the whole run).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, replace
from typing import Mapping

from ..dialect import MAV, mavutil
from ..mission.items import Mission
from .command_op import CommandOp, ModeOp
from .dispatcher import Operation
from .job import VehicleJob
from .uploader import run_jobs
from .results import Holds, UploadReport, UploadResult
from .session import session_for
from .settings import UploadSettings
from .short_ops import SetCurrentOp
from .transfer import src_of

__all__ = ["SwapAction", "SwapStep", "SwapReport", "SwapJob", "SwapBatch", "swap_missions",
           "start_swaps", "swap_jobs"]



class SwapAction(str, enum.Enum):
    """What the vehicle does after :func:`swap_missions`."""

    SWAPPED = "flies the new mission"
    RESTORED = "flies its old mission again (restored, current item set back)"
    KEPT = "flies its old mission (the new one never reached it)"
    HOLD = "holds at the safe point / loiters (swap and restore failed)"
    UNKNOWN = "unknown: swap, restore and hold failed"


class SwapStep(enum.Enum):
    """Where a :class:`SwapJob` is: the new mission's upload, setting its resume item, the old
    mission's restore, setting the old current item back, the hold."""

    IDLE = "idle"
    UPLOAD = "upload"
    RESUME = "resume"
    RESTORE = "restore"
    SET_BACK = "set back"
    HOLD = "hold"


@dataclass(frozen=True)
class SwapReport:
    """One vehicle's swap.  ``seconds``: wall s from the start to the new current item confirmed
    by MISSION_CURRENT (``ok``), else to the end of the last step.  ``current``: the current seq
    the vehicle last reported (None: none seen).  ``upload`` / ``restore``: the uploader's
    reports of the new and of the old mission (None: not tried).  ``message`` says in one line
    what happened, what the vehicle holds / flies and the action taken."""

    sysid: int
    ok: bool
    action: SwapAction
    message: str
    seconds: float
    resume_seq: int
    current: int | None = None
    upload: UploadReport | None = None
    restore: UploadReport | None = None
    hold_result: UploadResult | None = None


class SwapJob(Operation):
    """The swap of one vehicle as a pure state machine (the uploader's job interface:
    ``start`` / ``on_message`` / ``poll`` return messages to send; ``deadline``, ``done``,
    ``report``), a chain of the uploader's own jobs: upload, set current, restore, set back,
    hold.  Times are seconds of an injected clock."""

    def __init__(self, sysid: int, new: Mission, resume_seq: int, settings: UploadSettings,
                 old: Mission | None = None, hold_at: tuple[float, float, float] | None = None,
                 signing: bool = False, max_seconds: float = 120.0):
        self.sysid, self.new, self.resume_seq, self.old = sysid, new, int(resume_seq), old
        self.s, self.hold_at, self.signing = settings, hold_at, signing
        self.current: int | None = None  # last MISSION_CURRENT seq seen
        self.back_to: int | None = None  # where it was before the swap
        self.vehicle_type: int | None = None
        self.autopilot: int | None = None
        self.sub = None
        self.step = SwapStep.IDLE
        self.upload: UploadReport | None = None
        self.restore: UploadReport | None = None
        self.done, self.report, self.deadline = False, None, math.inf
        self.started_at = 0.0
        self.max_seconds, self.t_end = max_seconds, math.inf
        self._why = ""

    # -- driving --------------------------------------------------------------------------
    def start(self, now: float) -> list:
        self.started_at, self.t_end = now, now + self.max_seconds
        ask = MAV.MAVLink_command_long_message(self.sysid, self.s.target_component,
                                             MAV.MAV_CMD_REQUEST_MESSAGE, 0,
                                             MAV.MAVLINK_MSG_ID_MISSION_CURRENT, 0, 0, 0, 0, 0, 0)
        # no backup download: the caller gave the old mission; we restore ourselves
        s = replace(self.s, backup=self.old is None, restore=False)
        job = VehicleJob(self.sysid, s, kind="upload", mission=self.new, signing=self.signing)
        return [ask] + self._run(job, SwapStep.UPLOAD, now)

    def on_message(self, msg, now: float) -> list:
        if self.done:
            return []
        kind = msg.get_type()
        if kind == "MISSION_CURRENT" and src_of(msg)[1] == self.s.target_component:
            self.current = int(msg.seq)
            if self.step is SwapStep.UPLOAD:  # ArduPilot keeps its current seq through the upload
                self.back_to = self.current
        elif kind == "HEARTBEAT" and src_of(msg)[1] == self.s.target_component:
            self.vehicle_type, self.autopilot = int(msg.type), int(msg.autopilot)
        out = self.sub.on_message(msg, now)
        return out + self._after(now)

    def poll(self, now: float) -> list:
        if self.done:
            return []
        if now >= self.t_end:
            self.expire(now, f"gave up after {self.max_seconds:g} s")
            return []
        out = self.sub.poll(now)
        return out + self._after(now)

    def stop(self, now: float) -> list:
        """The command was stopped (Ctrl-C, SIGTERM): the step under way runs to a whole mission
        (:meth:`gcs.link.job.VehicleJob.stop`: no backup is taken here, so an upload under way is
        finished and verified, one not yet begun ends) and the chain goes on as after it: the new
        mission set current, or the old one kept."""
        if self.done:
            return []
        out = self.sub.stop(now) if isinstance(self.sub, VehicleJob) else []
        return out + self._after(now)

    def expire(self, now: float, why: str) -> None:
        """The whole run timed out."""
        if not self.done:
            self._finish(False, SwapAction.UNKNOWN, f"{why} during {self.step.value}", now)

    def _run(self, job, step: SwapStep, now: float) -> list:
        self.sub, self.step = job, step
        out = job.start(now)
        self.deadline = min(job.deadline, self.t_end)
        return out

    def _after(self, now: float) -> list:
        if not self.sub.done:
            self.deadline = min(self.sub.deadline, self.t_end)
            return []
        # a VehicleJob's report, or a bare transfer (same result / message)
        return self._next(getattr(self.sub, "report", None) or self.sub, now)

    # -- the chain ------------------------------------------------------------------------
    def _next(self, rep, now: float) -> list:
        step = self.step
        if step is SwapStep.UPLOAD:
            self.upload = rep
            if rep.ok:
                return self._set_current(self.resume_seq, SwapStep.RESUME, now)
            self._why = f"new mission: {_cause(rep)}"
            if rep.holds in (Holds.NOT_REACHED, Holds.PREVIOUS_KEPT, Holds.PREVIOUS_VERIFIED):
                return self._finish(False, SwapAction.KEPT, f"{self._why}; it still flies its "
                                    f"old mission ({rep.holds.value}); nothing to restore", now)
            return self._restore(now)
        if step is SwapStep.RESUME:
            if rep.result.ok:
                self.current = self.resume_seq
                return self._finish(True, SwapAction.SWAPPED,
                                    f"new mission verified ({len(self.new)} items), current "
                                    f"item {self.resume_seq} confirmed by MISSION_CURRENT", now)
            self._why = f"new mission verified but set current {self.resume_seq}: {rep.message}"
            return self._restore(now)
        if step is SwapStep.RESTORE:
            self.restore = rep
            if rep.ok:
                back = self.back_to if self.back_to is not None else self.current
                if back is None:
                    return self._hold(f"old mission restored, but where it was is unknown "
                                      f"(no MISSION_CURRENT seen)", now)
                return self._set_current(back, SwapStep.SET_BACK, now)
            return self._hold(f"restoring the old mission failed ({_cause(rep)})", now)
        if step is SwapStep.SET_BACK:
            if rep.result.ok:
                return self._finish(False, SwapAction.RESTORED,
                                    f"{self._why}; old mission restored (verified) and current "
                                    f"item set back to {self.current}: it keeps flying its old "
                                    f"mission", now)
            return self._hold(f"old mission restored, set current back failed ({rep.message})",
                              now)
        if step is SwapStep.HOLD:
            ok = rep.result.ok
            what = self._hold_text()
            if ok:
                return self._finish(False, SwapAction.HOLD, f"{self._why}; {what}: accepted", now)
            return self._finish(False, SwapAction.UNKNOWN,
                                f"{self._why}; {what}: {rep.message}; the vehicle flies what it "
                                f"holds, may be a partial mission: take it over", now)
        return self._finish(False, SwapAction.UNKNOWN, f"internal: step {step.value}", now)

    def _set_current(self, seq: int, step: SwapStep, now: float) -> list:
        # the vehicle answered a moment ago: no discovery again, the upload's RTT estimate
        rtt = getattr(self.sub, "rtt", None)
        return self._run(SetCurrentOp(self.sysid, seq, self.s, rtt), step, now)

    def _restore(self, now: float) -> list:
        if self.old is None:
            prev = self.upload.previous if self.upload is not None else None
            if prev is None:
                return self._hold("no old mission to restore (none given, no backup)", now)
            self.old = Mission(self.sysid, tuple(prev))
        s = replace(self.s, backup=False, restore=False)
        return self._run(VehicleJob(self.sysid, s, kind="upload", mission=self.old,
                                    signing=self.signing), SwapStep.RESTORE, now)

    def _hold(self, why: str, now: float) -> list:
        self._why = f"{self._why}; {why}" if self._why else why
        op = self._hold_op()
        job = VehicleJob(self.sysid, self.s, kind="op", op_factory=lambda j: op,
                         signing=self.signing)
        return self._run(job, SwapStep.HOLD, now)

    def _hold_op(self) -> CommandOp:
        """DO_REPOSITION to the safe point (COMMAND_INT: GUIDED there, ArduPilot loiters), or
        mode LOITER where it is in the autopilot's own numbers (pymavlink's mode mappings;
        ArduCopter's for a vehicle type without a LOITER), confirmed by HEARTBEAT."""
        if self.hold_at is not None:
            lat, lon, alt = self.hold_at
            return CommandOp(self.sysid, MAV.MAV_CMD_DO_REPOSITION,
                             [-1.0, MAV.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0.0, math.nan,
                              lat, lon, float(alt)], "hold: DO_REPOSITION",
                             frame=MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
        mav_type = self.vehicle_type
        if self.autopilot != MAV.MAV_AUTOPILOT_PX4 \
                and "LOITER" not in (mavutil.mode_mapping_byname(mav_type) or {}):
            mav_type = MAV.MAV_TYPE_QUADROTOR
        return ModeOp(self.sysid, mav_type, "LOITER", autopilot=self.autopilot)

    def _hold_text(self) -> str:
        if self.hold_at is not None:
            lat, lon, alt = self.hold_at
            return f"hold: DO_REPOSITION to {lat:.6f}, {lon:.6f}, {alt:g} m (GUIDED)"
        return "hold: mode LOITER where it is"

    def _finish(self, ok: bool, action: SwapAction, message: str, now: float) -> list:
        hold = self.sub.report.result if self.step is SwapStep.HOLD and self.sub.report else None
        self.done, self.deadline = True, math.inf
        self.report = SwapReport(self.sysid, ok, action, f"{action.value}: {message}",
                                 now - self.started_at, self.resume_seq, self.current,
                                 self.upload, self.restore, hold)
        return []


def _cause(rep: UploadReport) -> str:
    """The uploader's message without its own restore note (the swap restores by itself)."""
    return rep.message.split("; not restored (")[0]


def swap_missions(session, swaps: Mapping[int, tuple[Mission, int]],
                  settings: UploadSettings = UploadSettings(), *,
                  old: Mapping[int, Mission] | None = None,
                  hold_at: Mapping[int, tuple[float, float, float]] | None = None,
                  max_seconds: float = 120.0, **connect) -> dict[int, SwapReport]:
    """Replace the missions of flying vehicles and make each continue on its new path.

    ``swaps``: ``{sysid: (new_mission, resume_seq)}``, ``resume_seq`` the item of the new
    mission to fly from now on (ArduPilot: seq 0 is home, so the first leg after it is >= 1).
    ``old``: ``{sysid: the mission it flies now}`` as uploaded (then no backup download is
    made; without it the uploader downloads one first).  ``hold_at``: ``{sysid: (lat deg, lon
    deg, alt m above home)}``, a safe point outside the threat used only if the swap and the
    restore both fail (without one: mode LOITER where it is).  ``session``: a
    :class:`~gcs.link.session.Session` or what :func:`gcs.link.uploader.upload_missions` takes
    (``connect``: for a URL).  All vehicles in parallel; every wait bounded, the whole run by
    ``max_seconds`` (wall s).  Returns ``{sysid: SwapReport}``: ``ok`` when the new mission was
    verified by download and MISSION_CURRENT confirmed ``resume_seq``.
    """
    with session_for(session, list(swaps), **connect) as ses:
        jobs = swap_jobs(swaps, settings, old=old, hold_at=hold_at, signing=ses.signing,
                         max_seconds=max_seconds)
        run_jobs(ses, jobs, settings, max_seconds)
        return {s: jobs[s].report for s in swaps}


class SwapBatch:
    """Swaps registered with a running dispatcher (:func:`start_swaps`): ``done`` once every
    one has ended, ``reports`` {sysid: SwapReport}."""

    def __init__(self, jobs: dict[int, SwapJob]):
        self.jobs = jobs

    @property
    def done(self) -> bool:
        return all(j.done for j in self.jobs.values())

    @property
    def reports(self) -> dict[int, SwapReport]:
        return {s: j.report for s, j in self.jobs.items()}


def start_swaps(dispatcher, swaps: Mapping[int, tuple[Mission, int]],
                settings: UploadSettings = UploadSettings(), *,
                old: Mapping[int, Mission] | None = None,
                hold_at: Mapping[int, tuple[float, float, float]] | None = None,
                max_seconds: float = 120.0) -> SwapBatch:
    """:func:`swap_missions` as operations of a ``dispatcher`` that is running (a flight's):
    registered now, each bounded by ``max_seconds``; the batch says when all have ended."""
    jobs = swap_jobs(swaps, settings, old=old, hold_at=hold_at,
                     signing=dispatcher.session.signing, max_seconds=max_seconds)
    for job in jobs.values():
        dispatcher.add(job)
    return SwapBatch(jobs)


def swap_jobs(swaps: Mapping[int, tuple[Mission, int]], settings: UploadSettings, *,
              old: Mapping[int, Mission] | None = None,
              hold_at: Mapping[int, tuple[float, float, float]] | None = None,
              signing: bool = False, max_seconds: float = 120.0) -> dict[int, SwapJob]:
    """One :class:`SwapJob` per vehicle of ``swaps`` (checked: each mission under its own
    sysid, each ``resume_seq`` inside its mission), for a dispatcher to run."""
    for s, (m, seq) in swaps.items():
        if m.sysid != s:
            raise ValueError(f"mission for system {m.sysid} given under key {s}")
        if not 0 <= int(seq) < len(m):
            raise ValueError(f"system {s}: resume_seq {seq} outside its mission 0..{len(m) - 1}")
    old, hold_at = old or {}, hold_at or {}
    return {s: SwapJob(s, m, seq, settings, old.get(s), hold_at.get(s), signing=signing,
                       max_seconds=max_seconds) for s, (m, seq) in swaps.items()}

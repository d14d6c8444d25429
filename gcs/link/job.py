"""Everything the uploader does for one vehicle, as a pure state machine (:class:`VehicleJob`).

Discovery by HEARTBEAT (and the signing problems that hide a vehicle), then one operation
(download, clear, set current, a caller's own) or the verified upload of
:mod:`gcs.link.job_upload`.  Same interface as the transfers: ``start`` / ``on_message`` /
``poll`` return the messages to send; ``report`` is set when ``done``.  Times are seconds of
an injected clock.
"""
from __future__ import annotations

import math
from typing import Callable

from ..mission.items import Mission, MissionItem
from ..mission.verify import Firmware
from ..dialect import MAV
from .connection import frame_signed
from .dispatcher import Operation
from .download_op import DownloadOp
from .phases import JobKind, JobPhase
from .job_upload import UploadPhases
from .results import DownloadReport, Holds, OperationReport, UploadReport, UploadResult
from .rtt import RttEstimator
from .settings import UploadSettings
from .short_ops import ClearOp, HomeOp, SetCurrentOp
from .transfer import Transfer, mission_type_of, request_heartbeat, to_us
from .upload_op import UploadOp

__all__ = ["VehicleJob", "SIGNING_GRACE_S", "UNANSWERED_SIGNED_S"]

# Messages that only come as an answer to us (a vehicle that ignores us sends none of them;
# HOME_POSITION comes unasked).
_ANSWERS = frozenset({"MISSION_COUNT", "MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK",
                      "MISSION_ITEM_INT", "MISSION_ITEM", "COMMAND_ACK"})
SIGNING_GRACE_S = 1.0  # after the first rejected frame, time for a frame that verifies
UNANSWERED_SIGNED_S = 1.5  # a signing vehicle silent to our unsigned requests this long (s)


class VehicleJob(UploadPhases, Operation):
    """Everything for one vehicle, as a pure state machine (same interface as the ops).

    ``kind`` (a :class:`~gcs.link.phases.JobKind` or its value) is ``"upload"`` (discover,
    back up, upload, verify, restore on failure), ``"download"``, ``"clear"``,
    ``"set_current"`` or ``"op"`` (``op_factory(job)`` after discovery); ``phase`` a
    :class:`~gcs.link.phases.JobPhase`.  ``report`` is set when ``done``.
    """

    def __init__(self, sysid: int, settings: UploadSettings, *,
                 kind: JobKind | str = JobKind.UPLOAD,
                 mission: Mission | None = None, seq: int = 0, mission_type: int = MAV.MAV_MISSION_TYPE_MISSION,
                 progress: Callable[[int, int, int], None] | None = None,
                 signing: bool = False,
                 op_factory: Callable[["VehicleJob"], Transfer] | None = None):
        self.sysid = sysid
        self.op_factory = op_factory
        self.signing = signing  # do we sign (and require signatures)?
        self.s = settings
        self.kind = JobKind(kind)
        self.mission = mission
        self.seq = seq
        self.mission_type = mission.mission_type if mission is not None else mission_type
        self.progress = progress
        self.rtt = RttEstimator(settings)
        self.op: Transfer | None = None
        self.phase = JobPhase.DISCOVER
        self.done = False
        self.report = None
        self.deadline = math.inf
        self.started_at = 0.0
        self.last_heard = -math.inf
        self.autopilot: int | None = None
        self.vehicle_type: int | None = None
        self.vehicle_signs = False  # its HEARTBEATs carry a signature
        self.answered = False  # any answer to our requests (not just periodic traffic)
        self.discovered_at: float | None = None
        self.sig_rejects = {True: 0, False: 0}  # frames dropped: signed (bad key) / unsigned
        self.sig_first: float | None = None
        self.home: MissionItem | None = None
        self.retries = 0
        self.downloaded: DownloadOp | None = None
        self.last_upload: UploadOp | None = None
        self.last_download_ack: DownloadOp | None = None
        self.early: DownloadOp | None = None  # the backup download begun during discovery
        self.discover_deadline = math.inf
        self._init_upload()

    # -- vehicle traits -------------------------------------------------------------------
    @property
    def ardupilot(self) -> bool:
        if self.s.ardupilot is not None:
            return self.s.ardupilot
        return self.autopilot == MAV.MAV_AUTOPILOT_ARDUPILOTMEGA

    @property
    def firmware(self) -> Firmware:
        """Autopilot and vehicle type for :mod:`gcs.mission.verify` (settings may force
        ArduPilot)."""
        ap = self.autopilot
        if self.s.ardupilot is True:
            ap = MAV.MAV_AUTOPILOT_ARDUPILOTMEGA
        elif self.s.ardupilot is False and ap == MAV.MAV_AUTOPILOT_ARDUPILOTMEGA:
            ap = None
        return Firmware(ap, self.vehicle_type)

    @property
    def lookahead(self) -> bool:
        """Takes items sent ahead of its request (all known but PX4, which aborts; not before
        the HEARTBEAT told the autopilot)."""
        if self.s.lookahead is not None:
            return self.s.lookahead
        return self.autopilot is not None and self.autopilot != MAV.MAV_AUTOPILOT_PX4

    @property
    def atomic(self) -> bool:
        if self.s.atomic is not None:
            return self.s.atomic
        return self.autopilot == MAV.MAV_AUTOPILOT_PX4

    # -- driving --------------------------------------------------------------------------
    def start(self, now: float) -> list:
        """Ask for the HEARTBEAT; an upload's backup download starts at once beside it (it
        changes nothing, and a vehicle that sends HEARTBEAT only at 1 Hz, MAVSDK, is not
        waited for first)."""
        self.started_at = now
        self.discover_deadline = now + self.s.discover_timeout_s
        out = [request_heartbeat(self.sysid, self.s.target_component)]
        out = self._with_ping(out, now)  # a first RTT sample from the vehicles that answer
        if self.kind is JobKind.UPLOAD and self.s.backup:
            self.early = self._download()
            out += self.early.start(now)
        self._discover_wake()
        return out

    def _discover_wake(self) -> None:
        early = self.early
        self.deadline = min(self.discover_deadline,
                            early.deadline if early is not None else math.inf)

    def _elapsed(self, now):
        return now - self.started_at

    def _begin(self, op: Transfer, phase: JobPhase, now: float) -> list:
        self.op, self.phase = op, phase
        out = op.start(now)
        self.deadline = self._wake(op.deadline)
        return out

    def _wake(self, deadline: float) -> float:
        """``deadline``, or earlier when the unsigned-requests check of :meth:`poll` is due."""
        if self._ignored_unsigned():
            return min(deadline, self.discovered_at + UNANSWERED_SIGNED_S)
        return deadline

    def on_message(self, msg, now: float) -> list:
        if self.done or msg.get_srcSystem() != self.sysid:
            return []
        kind = msg.get_type()
        if kind == "SIGNATURE_REJECT":
            return self._on_signature_reject(msg, now)
        self.last_heard = now
        if kind in _ANSWERS:
            self.answered = True
        if kind == "HEARTBEAT":
            return self._on_heartbeat(msg, now)
        if kind == "PING":
            self.rtt.on_ping(msg, now)
            return []
        if self.phase is JobPhase.DISCOVER and self.early is not None:
            out = self.early.on_message(msg, now)
            if self.early.done and self.early.result.ok:
                # It answers the mission protocol: go on without waiting for its HEARTBEAT
                # (MAVSDK sends it at 1 Hz and ignores the request), as an unknown firmware
                # (no lookahead, no ArduPilot rules) until the HEARTBEAT tells which.
                self.discovered_at = now
                return out + self._after_discovery(now)
            self._discover_wake()
            return out
        if self.op is None:
            return []
        out = list(self.op.on_message(msg, now))
        if not out and not self.op.done:
            out = self._answer_stray(msg)
        return self._with_ping(out + self._advance(now), now)

    def _with_ping(self, out: list, now: float) -> list:
        """``out`` and, while the RTT rests on upper bounds only, a PING that measures it
        (only with other traffic, such as re-sends: ``out`` empty, nothing added)."""
        if out:
            ping = self.rtt.ping(now)
            if ping is not None:
                out.append(ping)
        return out

    def _on_signature_reject(self, msg, now) -> list:
        self.sig_rejects[bool(msg.signed)] += 1
        if self.sig_first is None:
            self.sig_first = now
        if self.phase is JobPhase.DISCOVER:
            self.discover_deadline = min(self.discover_deadline, now + SIGNING_GRACE_S)
            self._discover_wake()
            return []
        # an operation may expect frames signed with another key (signing set-up)
        return self.op.on_message(msg, now) + self._advance(now) if self.op else []

    def _on_heartbeat(self, msg, now) -> list:
        if msg.get_srcComponent() == self.s.target_component \
                and int(msg.autopilot) != MAV.MAV_AUTOPILOT_INVALID:
            self.autopilot = int(msg.autopilot)
            self.vehicle_type = int(msg.type)
            try:
                self.vehicle_signs = frame_signed(bytes(msg.get_msgbuf()))
            except (AttributeError, TypeError):
                self.vehicle_signs = False
            if self.phase is JobPhase.DISCOVER:
                self.discovered_at = now
                # We asked for this HEARTBEAT at start: a first (upper-bound) RTT sample.
                # An upper bound only: a vehicle that does not answer the request (MAVSDK)
                # is heard on its 1 Hz HEARTBEAT instead.
                if now - self.started_at < self.s.rto_initial_s and self.rtt.srtt is None:
                    self.rtt.sample(now - self.started_at, upper_bound=True)
                return self._after_discovery(now)
        if isinstance(self.op, DownloadOp):
            self.op.lookahead = self.lookahead
        if isinstance(self.op, UploadOp) and not self.op.done:
            self.op.lookahead, self.op.ardupilot = self.lookahead, self.ardupilot
            self.op.boot_retry = self.ardupilot
        if self.op is None or self.op.done:
            return []
        return list(self.op.on_message(msg, now)) + self._advance(now)  # e.g. SetupSigningOp

    def _answer_stray(self, msg) -> list:
        """Answer a late duplicate of an earlier transfer's traffic (harmless if unneeded)."""
        kind = msg.get_type()
        up = self.last_upload
        if up is not None and up is not self.op and up.result is not UploadResult.ACCEPTED \
                and kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and to_us(msg) \
                and mission_type_of(msg) == up.mission_type and 0 <= int(msg.seq) < up.count:
            # (after the final ACK a re-sent item only draws ArduPilot's MAV_MISSION_ERROR)
            return [up.item_msg(int(msg.seq))]
        dl = self.last_download_ack
        if dl is None or dl is self.op or mission_type_of(msg) != dl.mission_type:
            return []
        if kind == "MISSION_ITEM_INT" and dl.count and int(msg.seq) == dl.count - 1:
            return [dl.ack()]
        if dl.done and not isinstance(self.op, DownloadOp) and kind == "MISSION_COUNT" \
                and int(msg.count) == dl.count:
            # The vehicle re-sends the MISSION_COUNT of a download we finished: our final ACK
            # was lost and it is still waiting (MAVSDK: busy for 2.5 s, holding back our
            # upload).  ACK again.
            return [dl.ack()]
        return []

    def poll(self, now: float) -> list:
        if self.done:
            return []
        if self.phase is JobPhase.DISCOVER:
            if now >= self.discover_deadline:
                return self._end(*self._not_discovered(), now)
            out = self.early.poll(now) if self.early is not None else []
            self._discover_wake()
            return out
        if self.op is None:
            return []
        if self._ignored_unsigned() and now - self.discovered_at >= UNANSWERED_SIGNED_S:
            self.op.done = True
            return self._end(UploadResult.ERROR, "no answer", now)  # named by _end
        out = list(self.op.poll(now))
        return self._with_ping(out + self._advance(now), now)

    def _ignored_unsigned(self) -> bool:
        """A vehicle that signs, heard, and not one answer to our unsigned messages."""
        return (self.vehicle_signs and not self.signing and not self.answered
                and self.discovered_at is not None)

    def _not_discovered(self) -> tuple[UploadResult, str]:
        """Why discovery failed: named signing problems, else no HEARTBEAT."""
        bad, unsigned = self.sig_rejects[True], self.sig_rejects[False]
        if bad:
            return (UploadResult.SIGNING,
                    f"bad signature: the vehicle signs with another key (the signed frames of "
                    f"system {self.sysid} do not verify with our key)")
        if unsigned:
            return (UploadResult.SIGNING,
                    f"system {self.sysid} does not sign its messages: it has no signing key set "
                    f"up; drop --signing-key or install the key with 'gcs setup-signing'")
        return (UploadResult.NO_VEHICLE,
                f"no HEARTBEAT from system {self.sysid} within {self.s.discover_timeout_s:g} s")

    def _advance(self, now) -> list:
        op = self.op
        if op is None:
            return []
        if not op.done:
            self.deadline = self._wake(op.deadline)
            return []
        self.retries += op.retries
        return self._next(op, now)

    # -- sequencing -----------------------------------------------------------------------
    def _after_discovery(self, now) -> list:
        s, sysid, mt = self.s, self.sysid, self.mission_type
        if self.kind is JobKind.DOWNLOAD:
            return self._begin(DownloadOp(sysid, s, self.rtt, mt, lookahead=self.lookahead),
                               JobPhase.DOWNLOAD, now)
        if self.kind is JobKind.CLEAR:
            return self._begin(ClearOp(sysid, s, self.rtt, mt), JobPhase.CLEAR, now)
        if self.kind is JobKind.SET_CURRENT:
            return self._begin(SetCurrentOp(sysid, self.seq, s, self.rtt), JobPhase.SET_CURRENT,
                               now)
        if self.kind is JobKind.OP and self.op_factory is not None:
            return self._begin(self.op_factory(self), JobPhase.OP, now)
        return self._begin_upload_job(now)

    def _next(self, op: Transfer, now) -> list:
        """The phase after ``op`` ended."""
        phase = self.phase
        if phase is JobPhase.DOWNLOAD:
            return self._after_download(op, now)
        if phase is JobPhase.HOME:
            return self._after_home(op, now)
        if phase in (JobPhase.CLEAR, JobPhase.SET_CURRENT, JobPhase.OP):
            return self._end(op.result, op.message, now)
        handler = self._UPLOAD_PHASES.get(phase)
        if handler is None:
            return self._end(UploadResult.ERROR, f"internal: unknown phase {phase.value}", now)
        return handler(self, op, now)

    def _after_download(self, op: DownloadOp, now) -> list:
        self.downloaded = op
        self.last_download_ack = op
        if op.result.ok and not op.items and self.ardupilot:
            # A cleared ArduPilot reports 0 items, not even its home (item 0 of a file).
            return self._begin(HomeOp(self.sysid, self.s, self.rtt), JobPhase.HOME, now)
        return self._end(op.result, op.message, now)

    def _after_home(self, op: HomeOp, now) -> list:
        self.home = op.home
        dl = self.downloaded
        note = "" if op.home else f" ({op.message}: the file has no home line)"
        return self._end(dl.result, dl.message + note, now)

    def expire(self, now: float, why: str) -> None:
        self._end(UploadResult.TIMEOUT, why, now)

    def stop(self, now: float) -> list:
        """The command was stopped (:meth:`gcs.link.dispatcher.Dispatcher.wind_up`): an upload
        ends in a whole mission (:meth:`~gcs.link.job_upload.UploadPhases.stop_upload`); a
        download ends at once; a clear or set-current (one short exchange) runs to its end."""
        if self.done:
            return []
        if self.kind is JobKind.UPLOAD:
            return self.stop_upload(now)
        if self.kind is JobKind.DOWNLOAD or self.phase is JobPhase.DISCOVER:
            return self._end(UploadResult.CANCELLED, "stopped (Ctrl-C / SIGTERM); nothing changed", now)
        return []

    def _end(self, result: UploadResult, message: str, now: float) -> list:
        if self.phase is JobPhase.DISCOVER and self.kind is JobKind.UPLOAD:
            self.holds = Holds.NOT_REACHED  # nothing was sent that changes a mission
        if not result.ok and self._ignored_unsigned():
            # Not a timeout: the port requires signing and we sent unsigned messages.
            result = UploadResult.SIGNING
            message = (f"system {self.sysid} signs its messages and ignores our unsigned ones "
                       f"on this port: give its key with --signing-key")
            self.holds = Holds.NOT_REACHED
        self.done = True
        self.deadline = math.inf
        self.report = self._make_report(result, message, self._elapsed(now))
        return []

    def _make_report(self, result: UploadResult, message: str, secs: float):
        if self.kind is JobKind.UPLOAD:
            up = self.upload_result
            return UploadReport(
                sysid=self.sysid, result=result, message=message, retries=self.retries,
                seconds=secs, opaque_id=up.opaque_id if up is not None else 0,
                items=len(self.mission), verified=self.verified, restored=self.restored,
                previous=self.backup, rtt_s=self.rtt.srtt, autopilot=self.autopilot,
                holds=self.holds, differences=self.differences, vehicle_type=self.vehicle_type)
        if self.kind is JobKind.DOWNLOAD:
            dl = self.downloaded
            return DownloadReport(
                self.sysid, result, message, tuple(dl.items) if dl and result.ok else (),
                self.retries, secs, dl.opaque_id if dl else 0, home=self.home)
        return OperationReport(self.sysid, result, message, self.retries, secs)

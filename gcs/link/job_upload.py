"""The verified upload of :class:`gcs.link.job.VehicleJob`, phase by phase.

backup (download what the vehicle holds) -> upload -> verify (download, compared by what the
firmware keeps, :mod:`gcs.mission.verify`); after a failure, inspect (download what it holds):
a complete new mission (a lost final ACK) is kept, the previous one left alone, and only a
partial or wrong mission replaced by the backup (restore), checked by download again
(restore_check).  ``UploadReport.holds`` says which.
"""
from __future__ import annotations

from ..mission.items import MissionItem
from ..mission.verify import compare_mission, summary, wire_item
from ..dialect import MAV
from .download_op import DownloadOp
from .phases import JobPhase
from .results import Holds, UploadResult
from .short_ops import ClearOp
from .upload_op import UploadOp

__all__ = ["UploadPhases", "RETRYABLE"]

RETRYABLE = frozenset({UploadResult.TIMEOUT, UploadResult.ERROR, UploadResult.INVALID_SEQUENCE,
                       UploadResult.PROTOCOL_ERROR, UploadResult.VERIFY_FAILED,
                       UploadResult.CANCELLED})


class UploadPhases:
    """The upload phases of a :class:`~gcs.link.job.VehicleJob` (a mixin: it holds the
    job's clock-free state; ``_begin`` / ``_end`` / ``firmware`` come from the job)."""

    def _init_upload(self) -> None:
        self.holds = Holds.UNKNOWN
        self.differences: tuple[str, ...] = ()
        self.attempts = 0
        self.backup: tuple[MissionItem, ...] | None = None
        self.backup_note = ""
        self.upload_result: UploadOp | None = None
        self.failure: tuple[UploadResult, str] | None = None
        self.restored: bool | None = None
        self.verified = False
        self.touched = False  # did any upload attempt get past MISSION_COUNT?
        self.backup_attempts = 0
        self.verify_attempts = 1
        self.ack_lost = 0  # upload attempts that ended with every item taken but no ACK
        self.stopping = False  # the command was stopped: no new attempt (stop_upload)

    def _begin_upload_job(self, now) -> list:
        early, self.early = self.early, None
        if early is not None:  # the backup download begun during discovery
            self.op, self.phase = early, JobPhase.BACKUP
            if early.done:
                return self._advance(now)
            self.deadline = self._wake(early.deadline)
            return []
        if self.s.backup:
            return self._begin(self._download(), JobPhase.BACKUP, now)
        return self._start_upload(now)

    def _upload_op(self, items) -> UploadOp:
        prog = None
        if self.progress is not None and items is self.mission.items:
            sysid, cb = self.sysid, self.progress
            prog = lambda done, total: cb(sysid, done, total)  # noqa: E731
        fw = self.firmware
        if fw.ardupilot:  # altitudes it stores to the nearest cm, not truncated
            items = tuple(wire_item(it, fw) for it in items)
        op = UploadOp(self.sysid, items, self.s, self.rtt, self.mission_type,
                      boot_retry=self.ardupilot or self.autopilot is None,  # (may boot)
                      # INVALID_SEQUENCE not terminal unless the vehicle is known not to be
                      # ArduPilot: with its HEARTBEAT lost it ended all 3 attempts at 20 % loss
                      ardupilot=self.ardupilot or self.autopilot is None, progress=prog,
                      lookahead=self.lookahead)
        self.last_upload = op
        return op

    def _start_upload(self, now) -> list:
        self.attempts += 1
        if self.attempts > 1:
            self.retries += 1
        return self._begin(self._upload_op(self.mission.items), JobPhase.UPLOAD, now)

    def _silent(self, now) -> bool:
        return now - self.last_heard > self.s.silent_after_s

    def _download(self) -> DownloadOp:
        naks = ({MAV.MAV_MISSION_ERROR} if self.ardupilot and self.last_upload is not None
                else ())
        return DownloadOp(self.sysid, self.s, self.rtt, self.mission_type, late_naks=naks,
                          lookahead=self.lookahead)

    # -- phase ends -----------------------------------------------------------------------
    def _after_backup(self, op: DownloadOp, now) -> list:
        self.last_download_ack = op
        if op.result.ok:
            self.backup = tuple(op.items)
        elif op.result is UploadResult.TIMEOUT:
            self.backup_attempts += 1
            if self.backup_attempts < self.s.upload_attempts and not self._silent(now):
                self.retries += 1
                return self._begin(self._download(), JobPhase.BACKUP, now)
            self.holds = Holds.PREVIOUS_KEPT
            return self._end(UploadResult.TIMEOUT,
                             f"could not read the current mission first ({op.message}); "
                             f"nothing was changed", now)
        else:
            self.backup_note = f"no backup: vehicle answered {op.result.value}"
        return self._start_upload(now)

    def _after_upload(self, op: UploadOp, now) -> list:
        self.upload_result = op
        self.touched = self.touched or bool(op.requested)
        if not op.result.ok:
            return self._upload_failed(op.result, op.message, op, now)
        if not self.s.verify:
            self.holds = Holds.NEW_UNVERIFIED
            return self._end(UploadResult.ACCEPTED, op.message + " (not verified)", now)
        return self._begin(self._download(), JobPhase.VERIFY, now)

    def _after_verify(self, op: DownloadOp, now) -> list:
        self.last_download_ack = op
        self.downloaded = op
        if op.result.ok:
            diffs = compare_mission(self.mission.items, op.items, self.firmware)
            if not diffs:
                return self._verified(now, "")
            self.differences = tuple(str(d) for d in diffs)
            return self._upload_failed(UploadResult.VERIFY_FAILED,
                                       f"download differs: {summary(diffs)}", None, now,
                                       held=tuple(op.items))
        if op.result in RETRYABLE and not self._silent(now) \
                and self.verify_attempts < self.s.upload_attempts:
            self.verify_attempts += 1
            self.retries += 1
            return self._begin(self._download(), JobPhase.VERIFY, now)
        # Accepted, so never wiped: it most likely holds the new mission, unconfirmed.
        self.holds = Holds.NEW_UNVERIFIED
        return self._end(UploadResult.VERIFY_FAILED if op.result is not UploadResult.TIMEOUT
                         else UploadResult.TIMEOUT,
                         f"accepted but not verified: {op.message}", now)

    def _after_inspect(self, op: DownloadOp, now) -> list:
        self.last_download_ack = op
        held = tuple(op.items) if op.result.ok else None
        if (held is None or compare_mission(self.mission.items, held, self.firmware)) \
                and self.failure[0] in RETRYABLE and self.attempts < self._budget() \
                and not self._silent(now):
            return self._start_upload(now)  # not the new mission: upload again
        return self._decide(held, now)

    def _budget(self) -> int:
        if self.stopping:
            return self.attempts  # no attempt after this one
        return self.s.upload_attempts + min(self.ack_lost, self.s.final_ack_attempts)

    def _after_restore(self, op, now) -> list:
        self.restored = bool(op.result.ok)
        if not self.restored and self._silent(now):
            self.holds = Holds.UNKNOWN
            return self._fail(f"restoring the previous mission failed ({op.message}); "
                              f"the vehicle may hold a partial mission", now)
        # (failed but answering: a download says what it holds; ArduPilot answers a re-sent
        # last item with MAV_MISSION_ERROR once it has stored the whole mission, its ACK lost)
        return self._begin(self._download(), JobPhase.RESTORE_CHECK, now)

    def _after_restore_check(self, op: DownloadOp, now) -> list:
        self.last_download_ack = op
        if not op.result.ok and not self.restored:
            self.holds = Holds.UNKNOWN
            return self._fail(f"restoring the previous mission failed, and so did the download after it "
                              f"({op.message}); the vehicle may hold a partial mission", now)
        if not op.result.ok:
            self.holds = Holds.PREVIOUS_RESTORED_UNVERIFIED
            return self._fail(f"previous mission restored (not verified: {op.message})", now)
        if self._is_backup(op.items):
            self.restored = True
            self.holds = Holds.NOTHING if not self.backup else Holds.PREVIOUS_RESTORED
            return self._fail("previous mission restored and verified by download"
                              + (" (it had no mission)" if not self.backup else ""), now)
        self.holds = Holds.PARTIAL
        return self._fail("previous mission restored but the download differs: "
                          + summary(compare_mission(self.backup, op.items, self.firmware)), now)

    _UPLOAD_PHASES = {JobPhase.BACKUP: _after_backup, JobPhase.UPLOAD: _after_upload,
                      JobPhase.VERIFY: _after_verify, JobPhase.INSPECT: _after_inspect,
                      JobPhase.RESTORE: _after_restore, JobPhase.RESTORE_CHECK: _after_restore_check}

    # -- a stop ---------------------------------------------------------------------------
    def stop_upload(self, now) -> list:
        """Ctrl-C / SIGTERM: leave the vehicle with a whole mission, its previous one or the new
        one verified, never a half one.  Before anything was uploaded it ends (the previous
        mission kept); mid-upload with a backup, the previous mission is restored at once
        (ArduPilot takes a new MISSION_COUNT from the same ground station as a restart; a
        MISSION_CLEAR_ALL ends its upload) and checked by download; with every item sent
        already, or without a backup, the upload runs to its end and is verified; a verification, inspection or
        restore under way runs to its end.  No new upload attempt is made after a stop."""
        self.stopping = True
        why = "stopped (Ctrl-C / SIGTERM)"
        if self.phase in (JobPhase.DISCOVER, JobPhase.BACKUP):
            if self.phase is JobPhase.BACKUP:
                self.holds = Holds.NOTHING if self.backup == () else Holds.PREVIOUS_KEPT
            return self._end(UploadResult.CANCELLED, f"{why} before the upload: the vehicle kept its previous "
                                                     "mission", now)
        if self.phase is JobPhase.UPLOAD and self.backup is not None and not self.op.all_taken():
            self.op.done = True
            self.last_upload = None  # its late item requests are not answered any more
            self.failure = (UploadResult.CANCELLED, f"{why} during the upload")
            self.touched = True
            return self._restore(now, cut_off=True)
        return []

    def _restore(self, now, cut_off: bool = False) -> list:
        """Put the backup back: cleared when it was empty, else uploaded (then checked);
        ``cut_off``: right after an upload stopped mid-way (its requests may still come)."""
        if not self.backup:
            return self._begin(ClearOp(self.sysid, self.s, self.rtt, self.mission_type), JobPhase.RESTORE, now)
        op = self._upload_op(self.backup)
        op.after_transfer = cut_off
        return self._begin(op, JobPhase.RESTORE, now)

    # -- outcomes -------------------------------------------------------------------------
    def _verified(self, now, how: str) -> list:
        self.verified = True
        n = len(self.mission)
        if n == 0:
            self.holds = Holds.NOTHING
            return self._end(UploadResult.ACCEPTED, "0 items: the vehicle's mission was cleared "
                             "(verified by download)" + how, now)
        self.holds = Holds.NEW_VERIFIED
        fw = self.firmware
        home = "seq 0 is its home, " if self.mission_type == MAV.MAV_MISSION_TYPE_MISSION else ""
        rules = f" ({fw.name}: {home}items compared as it stores them)" if fw.ardupilot else ""
        return self._end(UploadResult.ACCEPTED,
                         f"{n} items accepted and verified by download{how}{rules}", now)

    def _is_backup(self, items) -> bool:
        return self.backup is not None and not compare_mission(self.backup, items, self.firmware)

    def _fail(self, note: str, now) -> list:
        res, msg = self.failure
        return self._end(res, f"{msg}; {note}", now)

    def _upload_failed(self, result, message, op: UploadOp | None, now, held=None) -> list:
        if (op is not None and result is UploadResult.ERROR and self.ardupilot and op.count
                and op.all_taken() and held is None and not self._silent(now)):
            # ArduPilot answers a re-sent item with MAV_MISSION_ERROR once it has stored the
            # whole mission and its final ACK was lost (every item was sent, the last perhaps
            # ahead in a window whose request was lost): look at what it holds before uploading
            # again (a second upload over a lossy link can leave it partial).
            self.failure = (result, message)
            self.touched = True
            return self._begin(self._download(), JobPhase.INSPECT, now)
        if (op is not None and result is UploadResult.TIMEOUT and op.count
                and op.all_taken()):
            # Every item was taken, only the final MISSION_ACK is missing: lost on the way
            # (MAVSDK sends it once and answers no re-sent item after it).  A download shows
            # whether the vehicle holds the mission (it verifies it too), far cheaper than a
            # new upload; new attempts after it have their own budget.
            self.ack_lost += 1
            if held is None and not self._silent(now):
                self.failure = (result, message)
                self.touched = True
                return self._begin(self._download(), JobPhase.INSPECT, now)
        if result in RETRYABLE and self.attempts < self._budget() and not self._silent(now):
            return self._start_upload(now)
        self.failure = (result, message)
        return self._after_failure(held, now)

    def _after_failure(self, held, now) -> list:
        """No attempt left: say what the vehicle holds (a download where it is not known)."""
        if (not self.touched or self.atomic) and held is None:
            # (an atomic vehicle that accepted a wrong mission replaced it all the same)
            self.holds = Holds.NOTHING if self.backup == () else Holds.PREVIOUS_KEPT
            return self._fail("the vehicle kept its previous mission" if not self.touched
                              else "atomic vehicle: previous mission kept", now)
        if self._silent(now):
            self.restored = False
            self.holds = Holds.UNKNOWN
            return self._fail("vehicle silent, previous mission not restored: it may hold a "
                              "partial mission", now)
        if held is None:
            # What does it hold now?  A lost final ACK may hide a complete, correct mission.
            return self._begin(self._download(), JobPhase.INSPECT, now)
        return self._decide(held, now)

    def _decide(self, held, now) -> list:
        """After a failed upload: keep what is right, restore only a partial or wrong mission.
        ``held``: what a download found (None: the download failed)."""
        if held is not None and not compare_mission(self.mission.items, held, self.firmware):
            res, msg = self.failure
            return self._verified(now, f" (after: {res.value}: {msg})")
        if held is not None and self._is_backup(held):
            self.holds = Holds.NOTHING if not self.backup else Holds.PREVIOUS_VERIFIED
            return self._fail("the vehicle still holds its previous mission (checked by "
                              "download)", now)
        if not self.s.restore or self.backup is None:
            why = self.backup_note or "no backup taken"
            self.holds = Holds.PARTIAL if held is not None else Holds.UNKNOWN
            return self._fail(f"not restored ({why})", now)
        return self._restore(now)

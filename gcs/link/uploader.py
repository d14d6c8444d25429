"""Verified multi-vehicle mission upload over MAVLink: the facade.

:func:`upload_missions`, :func:`download_mission`, :func:`clear_mission` and
:func:`set_current_item` take a :class:`~gcs.link.session.Session` (or build one from a URL,
:func:`gcs.link.session.session_for`), make one :class:`~gcs.link.job.VehicleJob` per vehicle
and run them in the session's one loop (:class:`gcs.link.dispatcher.Dispatcher`).  The parts,
from pure to I/O:

* :mod:`gcs.link.results` (results, what a vehicle holds, reports), :mod:`gcs.link.settings`
  (:class:`UploadSettings`), :mod:`gcs.link.rtt` (the round-trip estimate);
* the transfers, pure objects on an injected clock: :mod:`gcs.link.transfer` (shared
  bookkeeping), :mod:`gcs.link.upload_op`, :mod:`gcs.link.download_op`,
  :mod:`gcs.link.short_ops` (clear, set current, home);
* the per-vehicle job: :mod:`gcs.link.job` (discovery, signing problems, one operation) and
  :mod:`gcs.link.job_upload` (backup, upload, verify, inspect, restore);
* :mod:`gcs.link.session` (the links, our ids, signing, clock) and :mod:`gcs.link.dispatcher`
  (the one receive loop every operation registers with).

The types of these functions' arguments and results (:class:`UploadSettings`,
:class:`UploadResult`, :class:`UploadReport`, :class:`DownloadReport`,
:class:`OperationReport`, :class:`Holds`) are importable from here too.  ``**connect``: the
keyword arguments of :func:`gcs.link.session.open_session` (``signing_key``, ``gcs_sysid``,
``gcs_compid``, ``clock``, ``wait``), for a facade given a URL instead of a session.
"""
from __future__ import annotations

from typing import Callable, Mapping

from ..dialect import MAV
from ..mission.items import Mission
from .dispatcher import Dispatcher
from .job import VehicleJob
from .results import DownloadReport, Holds, OperationReport, UploadReport, UploadResult
from .session import session_for
from .settings import UploadSettings

__all__ = ["upload_missions", "download_mission", "clear_mission", "set_current_item",
           "run_jobs", "UploadStopped", "WIND_UP_S", "UploadSettings", "UploadResult", "UploadReport", "DownloadReport",
           "OperationReport", "Holds"]


WIND_UP_S = 60.0  # s for the jobs of a stopped command to reach a known state (a restore)


class UploadStopped(KeyboardInterrupt):
    """Ctrl-C or SIGTERM came while jobs ran: each was wound up first (an upload restored the
    previous mission, or finished verifying the new one: :meth:`gcs.link.job.VehicleJob.stop`);
    ``reports`` ({sysid: report}) say what each vehicle holds now."""

    def __init__(self, reports: dict):
        super().__init__("stopped")
        self.reports = reports


def run_jobs(session, jobs: Mapping, settings: UploadSettings, max_seconds: float) -> None:
    """Drive ``jobs`` (operations by sysid) to completion in one dispatcher over ``session``;
    ``max_seconds`` bounds the whole run (the jobs still running end as timeouts).  Interrupted
    (KeyboardInterrupt), the jobs are wound up (:meth:`Dispatcher.wind_up`, ``WIND_UP_S`` at
    most) and :class:`UploadStopped` raised with their reports."""
    d = Dispatcher(session, heartbeat_period_s=settings.heartbeat_period_s)
    for job in jobs.values():
        d.add(job)
    try:
        d.run(max_seconds=max_seconds)
    except UploadStopped:
        raise
    except KeyboardInterrupt as e:
        d.wind_up(WIND_UP_S)
        raise UploadStopped({s: j.report for s, j in jobs.items()}) from e


def upload_missions(session, missions: Mapping[int, Mission], *,
                    settings: UploadSettings = UploadSettings(),
                    progress: Callable[[int, int, int], None] | None = None,
                    max_seconds: float = 600.0, **connect) -> dict[int, UploadReport]:
    """Upload each mission to its vehicle, all in parallel; one verified report per sysid.

    ``session``: a :class:`~gcs.link.session.Session`, or a pymavlink connection or URL shared
    by all vehicles (routed by target_system), a dict ``{sysid: connection or URL}`` or a list
    in the order of ``missions``.  ``progress(sysid, items_done, items_total)`` is called as
    items are taken.  A report is ``ok`` only when the vehicle ACKed ACCEPTED after requesting
    every seq and a download then matched item by item.  ``max_seconds`` bounds the whole run
    (s).  ``signing_key`` (in ``connect``, for a URL): 32 bytes, 64 hex digits or a key file.
    """
    sysids = list(missions)
    for s, m in missions.items():
        if m.sysid != s:
            raise ValueError(f"mission for system {m.sysid} given under key {s}")
    with session_for(session, sysids, **connect) as ses:
        jobs = {s: VehicleJob(s, settings, kind="upload", mission=missions[s], progress=progress,
                              signing=ses.signing)
                for s in sysids}
        run_jobs(ses, jobs, settings, max_seconds)
        return {s: jobs[s].report for s in sysids}


def run_single(job: VehicleJob, session, *, max_seconds: float = 600.0, **connect):
    """Run one vehicle's ``job`` over ``session`` (a URL is opened and closed here); its
    report.  ``max_seconds`` bounds the run (s)."""
    with session_for(session, [job.sysid], **connect) as ses:
        job.signing = ses.signing
        run_jobs(ses, {job.sysid: job}, job.s, max_seconds)
        return job.report


def download_mission(session, sysid: int, *, mission_type: int = MAV.MAV_MISSION_TYPE_MISSION,
                     settings: UploadSettings = UploadSettings(), **connect) -> DownloadReport:
    """Download the mission (or fence / rally with ``mission_type``) of one vehicle."""
    job = VehicleJob(sysid, settings, kind="download", mission_type=mission_type)
    return run_single(job, session, **connect)


def clear_mission(session, sysid: int, *, mission_type: int = MAV.MAV_MISSION_TYPE_MISSION,
                  settings: UploadSettings = UploadSettings(), **connect) -> OperationReport:
    """MISSION_CLEAR_ALL on one vehicle; ACCEPTED when it ACKs so."""
    job = VehicleJob(sysid, settings, kind="clear", mission_type=mission_type)
    return run_single(job, session, **connect)


def set_current_item(session, sysid: int, seq: int, *,
                     settings: UploadSettings = UploadSettings(), **connect) -> OperationReport:
    """Make ``seq`` the current mission item; ACCEPTED when MISSION_CURRENT reports it."""
    job = VehicleJob(sysid, settings, kind="set_current", seq=seq)
    return run_single(job, session, **connect)

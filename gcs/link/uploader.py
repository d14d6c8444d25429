"""Verified multi-vehicle mission upload over MAVLink: the facade.

:func:`upload_missions`, :func:`download_mission`, :func:`clear_mission` and
:func:`set_current_item` open the links (:func:`gcs.link.routing.open_links`), make one
:class:`~gcs.link.job.VehicleJob` per vehicle and run them in one receive loop
(:func:`gcs.link.routing.run_jobs`).  The parts, from pure to I/O:

* :mod:`gcs.link.results` (results, what a vehicle holds, reports), :mod:`gcs.link.settings`
  (:class:`UploadSettings`), :mod:`gcs.link.rtt` (the round-trip estimate);
* the transfers, pure objects on an injected clock: :mod:`gcs.link.transfer` (shared
  bookkeeping), :mod:`gcs.link.upload_op`, :mod:`gcs.link.download_op`,
  :mod:`gcs.link.short_ops` (clear, set current, home);
* the per-vehicle job: :mod:`gcs.link.job` (discovery, signing problems, one operation) and
  :mod:`gcs.link.job_upload` (backup, upload, verify, inspect, restore);
* :mod:`gcs.link.routing`: the links and the receive loop.

The types of these functions' arguments and results (:class:`UploadSettings`,
:class:`UploadResult`, :class:`UploadReport`, :class:`DownloadReport`,
:class:`OperationReport`, :class:`Holds`) are importable from here too.
"""
from __future__ import annotations

import time
from typing import Callable, Mapping

from ..dialect import MAV
from ..mission.items import Mission
from .connection import GCS_COMPID, GCS_SYSID
from .job import VehicleJob
from .results import DownloadReport, Holds, OperationReport, UploadReport, UploadResult
from .routing import open_links, run_jobs
from .settings import UploadSettings

__all__ = ["upload_missions", "download_mission", "clear_mission", "set_current_item",
           "UploadSettings", "UploadResult", "UploadReport", "DownloadReport",
           "OperationReport", "Holds"]


def upload_missions(connection, missions: Mapping[int, Mission], *,
                    settings: UploadSettings = UploadSettings(),
                    gcs_sysid: int = GCS_SYSID, gcs_compid: int = GCS_COMPID,
                    signing_key=None,
                    progress: Callable[[int, int, int], None] | None = None,
                    clock: Callable[[], float] = time.monotonic,
                    max_seconds: float = 600.0) -> dict[int, UploadReport]:
    """Upload each mission to its vehicle, all in parallel; one verified report per sysid.

    ``connection``: a pymavlink connection or URL shared by all vehicles (routed by
    target_system), or a dict ``{sysid: connection or URL}`` / a list in the order of
    ``missions``.  ``signing_key``: 32 bytes, 64 hex digits or a key file; signs all
    outgoing messages.  ``progress(sysid, items_done, items_total)`` is called as items are
    taken.  A report is ``ok`` only when the vehicle ACKed ACCEPTED after requesting every seq
    and a download then matched item by item.  ``max_seconds`` bounds the whole run (s).
    """
    sysids = list(missions)
    for s, m in missions.items():
        if m.sysid != s:
            raise ValueError(f"mission for system {m.sysid} given under key {s}")
    with open_links(connection, sysids, gcs_sysid=gcs_sysid, gcs_compid=gcs_compid,
                    signing_key=signing_key) as links:
        jobs = {s: VehicleJob(s, settings, kind="upload", mission=missions[s], progress=progress,
                              signing=signing_key is not None)
                for s in sysids}
        run_jobs(links, jobs, gcs_sysid=gcs_sysid, gcs_compid=gcs_compid,
                 heartbeat_period_s=settings.heartbeat_period_s, clock=clock,
                 max_seconds=max_seconds)
        return {s: jobs[s].report for s in sysids}


def run_single(job: VehicleJob, connection, *, gcs_sysid: int = GCS_SYSID,
               gcs_compid: int = GCS_COMPID, signing_key=None,
               clock: Callable[[], float] = time.monotonic, max_seconds: float = 600.0):
    """Run one vehicle's ``job`` over ``connection`` (opened and closed here); its report.
    ``max_seconds`` bounds the run (s)."""
    with open_links(connection, [job.sysid], gcs_sysid=gcs_sysid, gcs_compid=gcs_compid,
                    signing_key=signing_key) as links:
        run_jobs(links, {job.sysid: job}, gcs_sysid=gcs_sysid, gcs_compid=gcs_compid,
                 heartbeat_period_s=job.s.heartbeat_period_s, clock=clock,
                 max_seconds=max_seconds)
        return job.report


def _single(kind, connection, sysid, settings, gcs_sysid, gcs_compid, signing_key, clock,
            **kw):
    job = VehicleJob(sysid, settings, kind=kind, signing=signing_key is not None, **kw)
    return run_single(job, connection, gcs_sysid=gcs_sysid, gcs_compid=gcs_compid,
                      signing_key=signing_key, clock=clock)


def download_mission(connection, sysid: int, *, mission_type: int = MAV.MAV_MISSION_TYPE_MISSION,
                     settings: UploadSettings = UploadSettings(), gcs_sysid: int = GCS_SYSID,
                     gcs_compid: int = GCS_COMPID, signing_key=None,
                     clock: Callable[[], float] = time.monotonic) -> DownloadReport:
    """Download the mission (or fence / rally with ``mission_type``) of one vehicle."""
    return _single("download", connection, sysid, settings, gcs_sysid, gcs_compid, signing_key,
                   clock, mission_type=mission_type)


def clear_mission(connection, sysid: int, *, mission_type: int = MAV.MAV_MISSION_TYPE_MISSION,
                  settings: UploadSettings = UploadSettings(), gcs_sysid: int = GCS_SYSID,
                  gcs_compid: int = GCS_COMPID, signing_key=None,
                  clock: Callable[[], float] = time.monotonic) -> OperationReport:
    """MISSION_CLEAR_ALL on one vehicle; ACCEPTED when it ACKs so."""
    return _single("clear", connection, sysid, settings, gcs_sysid, gcs_compid, signing_key,
                   clock, mission_type=mission_type)


def set_current_item(connection, sysid: int, seq: int, *,
                     settings: UploadSettings = UploadSettings(), gcs_sysid: int = GCS_SYSID,
                     gcs_compid: int = GCS_COMPID, signing_key=None,
                     clock: Callable[[], float] = time.monotonic) -> OperationReport:
    """Make ``seq`` the current mission item; ACCEPTED when MISSION_CURRENT reports it."""
    return _single("set_current", connection, sysid, settings, gcs_sysid, gcs_compid,
                   signing_key, clock, seq=seq)

"""The receive loop: every vehicle's job over the links, messages routed by source system.

:func:`open_links` turns the accepted forms of a connection into one link per sysid (one
context manager: whatever it opened is closed, a partial open included);
:func:`run_jobs` drives the jobs: our HEARTBEAT first and at 1 Hz (a vehicle behind ``udpout``
learns our address from it), every link polled, each message given to the job of its source
system (traffic addressed to another ground station dropped), each job polled when its
deadline is due, and a bounded wait on the sockets in between.  Work per message and per
deadline is constant, so the loop scales linearly with the number of vehicles.
"""
from __future__ import annotations

import contextlib
import time
from typing import Callable, Iterable, Iterator, Mapping, Sequence

from .connection import (GCS_COMPID, GCS_SYSID, Link, MavutilLink, gcs_heartbeat,
                         open_connection, setup_signing, wait_readable)
from .results import UploadResult

__all__ = ["open_links", "run_jobs", "addressed_elsewhere"]


@contextlib.contextmanager
def open_links(connection, sysids: Iterable[int], *, gcs_sysid: int = GCS_SYSID,
               gcs_compid: int = GCS_COMPID, signing_key=None) -> Iterator[dict[int, Link]]:
    """``{sysid: Link}`` for ``connection``: a URL or pymavlink connection shared by all (a
    list of one is too), a list in the order of ``sysids``, or a dict ``{sysid: URL or
    connection}`` (equal URLs share one link).  URLs are opened here and closed on exit, also
    when a later one fails to open; connections given are left open."""
    sysids = list(sysids)
    with contextlib.ExitStack() as stack:
        def as_link(c):
            if isinstance(c, str):
                conn = open_connection(c, gcs_sysid=gcs_sysid, gcs_compid=gcs_compid,
                                       signing_key=signing_key)
                return stack.enter_context(contextlib.closing(MavutilLink(conn)))
            if hasattr(c, "poll") and hasattr(c, "send") and not hasattr(c, "mav"):
                return c
            setup_signing(c, signing_key)
            return MavutilLink(c)

        yield _by_sysid(connection, sysids, as_link)


def _by_sysid(connection, sysids: list[int], as_link) -> dict[int, Link]:
    if isinstance(connection, Mapping):
        missing = [s for s in sysids if s not in connection]
        if missing:
            raise ValueError(f"no connection given for system(s) {missing}")
        cache: dict = {}
        made: dict[int, Link] = {}
        for s in sysids:
            c = connection[s]
            key = c if isinstance(c, str) else id(c)
            if key not in cache:
                cache[key] = as_link(c)
            made[s] = cache[key]
        return made
    if isinstance(connection, (list, tuple)):
        if len(connection) == 1:
            connection = connection[0]
        elif len(connection) != len(sysids):
            raise ValueError(f"{len(connection)} connections for {len(sysids)} vehicles "
                             "(give one connection, or one per vehicle in sysid order)")
        else:
            return {s: as_link(c) for s, c in zip(sysids, connection)}
    link = as_link(connection)
    return {s: link for s in sysids}


def addressed_elsewhere(msg, gcs_sysid: int, gcs_compid: int) -> bool:
    """Addressed to another ground station (a broadcast, target 0, is for us too)."""
    ts = getattr(msg, "target_system", None)
    if ts is not None and ts not in (0, gcs_sysid):
        return True
    tc = getattr(msg, "target_component", None)
    return ts not in (None, 0) and tc is not None and tc not in (0, gcs_compid)


def run_jobs(links: Mapping[int, Link], jobs: Mapping, *,
             gcs_sysid: int = GCS_SYSID, gcs_compid: int = GCS_COMPID,
             heartbeat_period_s: float = 1.0, clock: Callable[[], float] = time.monotonic,
             wait: Callable[[Sequence[Link], float], None] = wait_readable,
             max_seconds: float = 600.0) -> None:
    """Drive ``jobs`` (by sysid; :class:`~gcs.link.job.VehicleJob` or alike) to completion
    over ``links`` (the link of each sysid).  All vehicles run in parallel; ``max_seconds``
    bounds the whole run (the jobs still running end as timeouts)."""
    unique = list({id(lk): lk for lk in links.values()}.values())
    share = {id(lk): sum(1 for s in jobs if links[s] is lk) for lk in unique}
    for sysid, job in jobs.items():
        rtt = getattr(job, "rtt", None)
        if rtt is not None:
            rtt.share = share[id(links[sysid])]
    now = clock()
    t_end = now + max_seconds
    for link in unique:
        link.send(gcs_heartbeat())
    next_hb = now + heartbeat_period_s
    for sysid, job in jobs.items():
        _send(links[sysid], job.start(now))
    running = dict(jobs)
    while running:
        now = clock()
        if now >= next_hb:
            for link in unique:
                link.send(gcs_heartbeat())
            next_hb = now + heartbeat_period_s
        for link in unique:
            _route(link.poll(), link, links, running, now, gcs_sysid, gcs_compid)
        now = clock()
        if any(j.deadline <= now for j in running.values()):
            # Replies that came while we were busy first: a timer fires only for a reply that
            # has not reached our socket (a loaded loop must not make its own re-sends).
            for link in unique:
                _route(link.poll(), link, links, running, now, gcs_sysid, gcs_compid)
            now = clock()
        for sysid in [s for s, j in running.items() if j.deadline <= now or j.done]:
            job = running[sysid]
            _send(links[sysid], job.poll(now))
            if job.done:
                del running[sysid]
        if running and now >= t_end:
            for job in running.values():
                job._end(UploadResult.TIMEOUT, f"gave up after {max_seconds:g} s", now)
            return
        if running:
            nxt = min(next_hb, min(j.deadline for j in running.values()))
            wait(unique, min(max(0.0, nxt - clock()), 0.05))


def _send(link: Link, msgs) -> None:
    for m in msgs:
        link.send(m)


def _route(msgs, link, links, running, now, gcs_sysid, gcs_compid) -> None:
    """Give each message to the job of its source system (on the link of that system)."""
    for msg in msgs:
        if addressed_elsewhere(msg, gcs_sysid, gcs_compid):
            continue
        src = msg.get_srcSystem()
        job = running.get(src)
        if job is None or links[src] is not link:
            continue
        _send(link, job.on_message(msg, now))

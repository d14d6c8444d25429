"""One MAVLink session: the links by sysid, our sysid / compid, the signing key, the clock and
the bounded wait, made once per command (:func:`open_session`) and handed to every facade
(upload, download, clear, parameters, vehicle limits, signing set-up, swap, flight, landing).

A facade given a URL (or a pymavlink connection, a :class:`~gcs.link.connection.Link`, a list
or a dict of them) builds its own session with :func:`session_for`, so a script need not make
one; the ``gcs`` command makes one per command and passes it down.  The session also keeps what
the dispatcher heard of each vehicle (:attr:`Session.heard`: its last autopilot HEARTBEAT), so a
second operation of the same command need not discover the vehicle again.
"""
from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Iterator, Mapping, Sequence

from .connection import (GCS_COMPID, GCS_SYSID, Link, MavutilLink, load_signing_key,
                         open_connection, setup_signing, wait_readable)

__all__ = ["Session", "Heard", "open_session", "session_for"]


@dataclass(frozen=True)
class Heard:
    """A vehicle's last autopilot HEARTBEAT as the dispatcher saw it (times: the session's
    clock, s)."""

    sysid: int
    compid: int
    autopilot: int
    mav_type: int
    signed: bool
    at_s: float


@dataclass
class Session:
    """The links of one command and the settings every operation shares.

    ``links``: ``{sysid: Link}`` (several sysids may share one link); ``others``: links not tied
    to a sysid: the one connection of a whole fleet (any sysid), or the links of a discovery
    over several URLs.  ``clock`` (s) and ``wait(links, timeout_s)`` are the dispatcher's
    (fakes in tests).
    """

    links: dict[int, Link] = field(default_factory=dict)
    others: tuple[Link, ...] = ()
    gcs_sysid: int = GCS_SYSID
    gcs_compid: int = GCS_COMPID
    signing_key: bytes | None = None
    clock: Callable[[], float] = time.monotonic
    wait: Callable[[Sequence[Link], float], None] = wait_readable
    heard: dict[int, Heard] = field(default_factory=dict)
    names: dict[int, str] = field(default_factory=dict)  # id(link) -> what it was opened from
    hooks: tuple[Callable, ...] = ()  # every Dispatcher of the session calls them (a flight log)

    def name(self, sysid: int) -> str:
        """What the link of ``sysid`` was opened from (its URL), for messages."""
        try:
            lk = self.link(sysid)
        except ValueError:
            return "no link"
        return self.names.get(id(lk), str(lk))

    @property
    def signing(self) -> bool:
        """Do we sign (and require signatures)?"""
        return self.signing_key is not None

    def link(self, sysid: int) -> Link:
        """The link of vehicle ``sysid`` (ValueError when the session cannot tell it)."""
        lk = self.links.get(sysid)
        if lk is None and len(self.others) == 1:
            return self.others[0]
        if lk is None:
            raise ValueError(f"no connection given for system {sysid}")
        return lk

    def serves(self, sysid: int, link: Link) -> bool:
        """Whether a message from ``sysid`` arriving on ``link`` is from a vehicle of this
        session: on the link of that vehicle, or on a link not tied to one."""
        lk = self.links.get(sysid)
        return lk is link if lk is not None else any(link is o for o in self.others)

    def unique_links(self) -> list[Link]:
        """Every link once, in the order given."""
        return list({id(lk): lk for lk in (*self.links.values(), *self.others)}.values())


def _as_link(c, stack: contextlib.ExitStack, key, gcs_sysid: int, gcs_compid: int,
             names: dict) -> Link:
    """A Link for a URL (opened here, closed with ``stack``), a pymavlink connection (signed
    with ``key``, left open) or a Link (as is); ``names[id(link)]``: what it came from."""
    if isinstance(c, str):
        conn = open_connection(c, gcs_sysid=gcs_sysid, gcs_compid=gcs_compid, signing_key=key)
        lk = stack.enter_context(contextlib.closing(MavutilLink(conn)))
    elif hasattr(c, "poll") and hasattr(c, "send") and not hasattr(c, "mav"):
        lk = c
    else:
        setup_signing(c, key)
        lk = MavutilLink(c)
    names[id(lk)] = c if isinstance(c, str) else str(c)
    return lk


def _links(connection, sysids: list[int] | None, make) -> tuple[dict[int, Link], tuple]:
    """({sysid: Link}, links tied to no sysid) of ``connection``: one (shared by all), a list
    in sysid order (without sysids: none tied), or a dict {sysid: connection} (equal URLs share
    one link)."""
    if isinstance(connection, Mapping):
        missing = [s for s in sysids or () if s not in connection]
        if missing:
            raise ValueError(f"no connection given for system(s) {missing}")
        cache: dict = {}
        made = {}
        for s, c in connection.items():
            key = c if isinstance(c, str) else id(c)
            if key not in cache:
                cache[key] = make(c)
            made[s] = cache[key]
        return made, ()
    if isinstance(connection, (list, tuple)):
        if len(connection) == 1 or sysids is None:
            return {}, tuple(make(c) for c in connection)
        if len(connection) != len(sysids):
            raise ValueError(f"{len(connection)} connections for {len(sysids)} vehicles "
                             "(give one connection, or one per vehicle in sysid order)")
        return {s: make(c) for s, c in zip(sysids, connection)}, ()
    return {}, (make(connection),)


@contextlib.contextmanager
def open_session(connection, sysids: Iterable[int] | None = None, *, gcs_sysid: int = GCS_SYSID,
                 gcs_compid: int = GCS_COMPID, signing_key=None,
                 clock: Callable[[], float] = time.monotonic,
                 wait: Callable[[Sequence[Link], float], None] = wait_readable,
                 hooks: Iterable[Callable] = ()) -> Iterator[Session]:
    """A :class:`Session` over ``connection`` (a URL, pymavlink connection or Link shared by all
    vehicles, a list of them in the order of ``sysids``, or a dict {sysid: ...}).  URLs are
    opened here and closed on exit, also when a later one fails to open; connections given are
    left open.  ``signing_key``: 32 bytes, 64 hex digits or a key file.  ``hooks``: called by
    every dispatcher of the session with every message in and out (a
    :class:`gcs.link.tlog.TlogWriter`)."""
    key = load_signing_key(signing_key)
    sysids = None if sysids is None else list(sysids)
    with contextlib.ExitStack() as stack:
        names: dict[int, str] = {}
        links, others = _links(connection, sysids,
                               lambda c: _as_link(c, stack, key, gcs_sysid, gcs_compid, names))
        yield Session(links, others, gcs_sysid, gcs_compid, key, clock, wait, names=names,
                      hooks=tuple(hooks))


@contextlib.contextmanager
def session_for(connection, sysids: Iterable[int] | None = None, **kw) -> Iterator[Session]:
    """``connection`` itself when it is a :class:`Session`, else :func:`open_session` over it
    (the facades' way to take either).  With a session, a keyword that is not None must agree
    with it (a signing key the session does not have is an error, not ignored)."""
    if isinstance(connection, Session):
        for k, v in kw.items():
            mine = getattr(connection, k, None)
            if k == "hooks":
                v = tuple(v) if v else None
            if v is not None and (load_signing_key(v) if k == "signing_key" else v) != mine:
                raise ValueError(f"{k} given beside a session that has its own")
        yield connection
        return
    with open_session(connection, sysids, **kw) as session:
        yield session

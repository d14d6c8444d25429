"""Talking to vehicles: are the connection strings well formed, which vehicles answer, do their
limits fit the missions, and upload (verified by download), download to files, clear, install a
signing key.  ``gcs.link`` speaks the protocol and ``gcs.flight`` finds the vehicles; this is what
a command calls.  Loads neither the planner nor matplotlib, so these commands start quickly."""
from __future__ import annotations

import os
import re
from typing import Callable, Mapping

from ..link.discovery import discover
from ..link.connection import load_signing_key
from ..link.signing_setup import setup_signing_on_vehicle
from ..link.uploader import UploadSettings, clear_mission, download_mission, upload_missions
from ..link.limit_check import check_vehicles
from ..link.session import open_session
from ..link.vehicle_limits import unchecked
from ..mission.items import Mission
from ..mission.waypoints import write_waypoints
from .errors import InputError

__all__ = ["check_url", "connection_arg", "link_of", "open_vehicles", "find_vehicles", "check_limits", "unchecked",
           "upload",
           "download_to_file", "clear", "install_signing_key", "load_signing_key"]

_NET = ("udp", "udpin", "udpout", "udpbcast", "tcp", "tcpin")


_MAVSDK = {"udp": "udpin", "udpin": "udpin", "udpout": "udpout", "tcp": "tcp", "tcpin": "tcpin"}


def from_mavsdk_url(url: str) -> str:
    """A MAVSDK / QGroundControl style URL as pymavlink's connection string: ``udp://:14540`` and
    ``udpin://HOST:PORT`` listen (``udpin:0.0.0.0:14540``), ``udpout://HOST:PORT`` sends,
    ``tcp://HOST:PORT`` connects, ``serial:///dev/ttyUSB0:57600`` is ``/dev/ttyUSB0,57600``;
    anything else is returned as it is."""
    scheme, sep, rest = url.partition("://")
    if not sep:
        return url
    scheme = scheme.lower()
    if scheme == "serial":
        dev, colon, baud = rest.rpartition(":")
        return f"{dev},{baud}" if colon and baud.isdigit() else rest
    if scheme not in _MAVSDK:
        return url
    host, colon, port = rest.rpartition(":")
    if not host and _MAVSDK[scheme] in ("udpin", "tcpin"):
        host = "0.0.0.0"
    return f"{_MAVSDK[scheme]}:{host}:{port}" if colon else f"{_MAVSDK[scheme]}:{rest}"


def check_url(url: str) -> str:
    """A pymavlink connection string checked for shape: ``udpout:HOST:PORT`` (udp, udpin,
    udpbcast, tcp, tcpin alike) or a serial device ``/dev/ttyUSB0[,BAUD]`` / ``COM3[,BAUD]``;
    MAVSDK's URLs (``udp://:14540``, ``udpin://``, ``udpout://``, ``tcp://``, ``serial://``)
    are accepted and returned as pymavlink's (:func:`from_mavsdk_url`)."""
    url = from_mavsdk_url(url)
    shown = url if url.isprintable() else repr(url)  # one line whatever the string holds
    proto, sep, rest = url.partition(":")
    if sep and proto.lower() in _NET:
        host, sep2, port = rest.rpartition(":")
        # ASCII digits only: str.isdigit() takes other scripts' digits, which sockets do not
        if not sep2 or not host.strip() or not re.fullmatch(r"[0-9]{1,5}", port) or not 0 < int(port) < 65536:
            raise InputError(f"--connect {shown}: expected {proto}:HOST:PORT with a host and a port 1-65535, "
                             "e.g. udpout:127.0.0.1:14550 (or MAVSDK's udp://:14540, tcp://HOST:PORT)")
        return url
    dev, comma, baud = url.partition(",")
    if comma and not (re.fullmatch(r"[0-9]{1,8}", baud) and int(baud) > 0):
        raise InputError(f"--connect {shown}: baud rate {baud!r} is not a positive number (e.g. /dev/ttyUSB0,57600)")
    if not dev or (":" in dev and not re.match(r"^[A-Za-z]:\\", dev)):
        raise InputError(f"--connect {shown}: not a connection string (udpout:HOST:PORT, tcp:HOST:PORT, "
                         "udp://:14540, or a serial device such as /dev/ttyUSB0,57600)")
    return url


def connection_arg(urls: list[str], sysids) -> str | list[str]:
    """One URL for all vehicles, or one per vehicle in sysid order (else :class:`InputError`)."""
    sysids = list(sysids)
    urls = [check_url(u) for u in urls]
    if len(urls) == 1:
        return urls[0]
    if len(urls) != len(sysids):
        raise InputError(f"{len(urls)} --connect URLs for {len(sysids)} vehicles ({', '.join(map(str, sysids))}): "
                         "give one URL, or one per vehicle in sysid order")
    return list(urls)


def link_of(connection, index: int):
    """The connection of the ``index``-th vehicle: the one shared URL, or its own."""
    return connection if isinstance(connection, str) else connection[index]


def open_vehicles(connection, sysids, *, signing_key=None, hooks=()):
    """One MAVLink session (:func:`gcs.link.session.open_session`, a context manager) for every
    operation of a command with these vehicles: the limit check, the upload, the flight share
    its links (one socket per --connect) and what it heard of each vehicle.  ``hooks``: see
    every message in and out (the command's flight log, :mod:`gcs.link.tlog`)."""
    return open_session(connection, None if sysids is None else list(sysids), signing_key=signing_key,
                        hooks=hooks)


def find_vehicles(urls: list[str], *, timeout_s: float, signing_key=None, hooks=()) -> list[int]:
    """System ids of the vehicles heard (HEARTBEAT) on the checked ``urls`` within ``timeout_s``."""
    urls = [check_url(u) for u in urls]
    return discover(urls if len(urls) > 1 else urls[0], timeout_s=timeout_s, signing_key=signing_key,
                    hooks=hooks)


def check_limits(connection, missions: dict[int, Mission], scenario=None, *,
                 set_params: bool = False, signing_key=None, timeout_s: float = 5.0, **connect):
    """(problems, {sysid: VehicleInfo}): every vehicle's type and limits read over MAVLink and
    compared with its mission (``gcs.link.limit_check.check_vehicles``); with ``set_params`` the
    parameters that make it fit are written first.  Nothing is uploaded here."""
    infos: dict = {}
    problems = check_vehicles(connection, missions, scenario, set_params=set_params, signing_key=signing_key,
                              timeout_s=timeout_s, infos=infos, **connect)
    return problems, infos


def upload(connection, missions: Mapping[int, Mission], *, timeout_s: float, signing_key=None,
           progress: Callable[[int, int, int], None] | None = None) -> dict:
    """Upload every mission in parallel, each verified by download: {sysid: UploadReport}
    (``timeout_s``: seconds to wait for each vehicle's heartbeat)."""
    settings = UploadSettings(discover_timeout_s=timeout_s)
    return upload_missions(connection, missions, settings=settings, signing_key=signing_key, progress=progress)


def download_to_file(connection, sysid: int, out_dir, *, timeout_s: float, signing_key=None, hooks=()):
    """(DownloadReport, path of ``out_dir/uav<sysid>.waypoints`` or None when it failed)."""
    settings = UploadSettings(discover_timeout_s=timeout_s)
    r = download_mission(connection, sysid, settings=settings, signing_key=signing_key, hooks=hooks)
    if not r.result.ok:
        return r, None
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, f"uav{sysid}.waypoints")
    # A cleared ArduPilot reports 0 items: the file still gets its home line (item 0),
    # so Mission Planner / mavwp read it.
    items = tuple(r.items) or ((r.home,) if r.home is not None else ())
    write_waypoints(Mission(sysid, items), path)
    return r, path


def clear(connection, sysid: int, *, timeout_s: float, signing_key=None, hooks=()):
    """Clear the mission of one vehicle (MISSION_CLEAR_ALL): an OperationReport."""
    settings = UploadSettings(discover_timeout_s=timeout_s)
    return clear_mission(connection, sysid, settings=settings, signing_key=signing_key, hooks=hooks)


def install_signing_key(connection, sysid: int, new_key, *, current_key=None, timeout_s: float, hooks=()):
    """Install ``new_key`` on one vehicle (SETUP_SIGNING), talking with ``current_key`` (None:
    unsigned), and confirm it by a HEARTBEAT signed with it: an OperationReport."""
    settings = UploadSettings(discover_timeout_s=timeout_s)
    return setup_signing_on_vehicle(connection, sysid, new_key, signing_key=current_key, settings=settings,
                                    hooks=hooks)

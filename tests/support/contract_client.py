"""A small raw pymavlink client for the contract tests (mock and real SITL alike).

Deliberately independent of ``gcs`` (the uploader under test elsewhere) and of
``sitl_mock.testing`` (the mock's own ground side): it is the oracle both backends are held to.
Every receive has a deadline (wall seconds); nothing sleeps for a fixed time.
"""
from __future__ import annotations

import math
import os
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

M = mavutil.mavlink


class ContractClient:
    """One ground station (sysid 255, compid 190) on ``url`` (tcp:... for SITL, udpout:... for
    the mock) talking to vehicle ``sysid``.  ``signing_key``: 32 bytes, sign everything sent."""

    def __init__(self, url: str, sysid: int, signing_key: bytes | None = None,
                 source_system: int = 255):
        self.url, self.sysid = url, sysid
        self.conn = mavutil.mavlink_connection(url, source_system=source_system,
                                               source_component=190, autoreconnect=False)
        self.mav = self.conn.mav
        if signing_key is not None:
            self.conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=None)
        self.seen: list = []

    def close(self) -> None:
        self.conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- receiving -------------------------------------------------------------------
    def heartbeat(self) -> None:
        """Send our GCS HEARTBEAT (the mock's UDP socket learns our address from it)."""
        self.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def recv(self, types, timeout: float = 5.0, cond=None, ping_s: float = 1.0):
        """The next message of ``types`` from our vehicle meeting ``cond``, or None after
        ``timeout`` wall seconds; a HEARTBEAT is sent every ``ping_s`` while waiting."""
        types = [types] if isinstance(types, str) else list(types)
        end = time.monotonic() + timeout
        next_ping = 0.0
        while True:
            now = time.monotonic()
            if now >= end:
                return None
            if now >= next_ping:
                self.heartbeat()
                next_ping = now + ping_s
            msg = self.conn.recv_match(blocking=True, timeout=min(0.2, end - now))
            if msg is None or msg.get_srcSystem() != self.sysid:
                continue
            self.seen.append(msg)
            if msg.get_type() in types and (cond is None or cond(msg)):
                return msg

    def wait_heartbeat(self, timeout: float = 30.0):
        """The vehicle's first HEARTBEAT from component 1 (autopilot)."""
        return self.recv("HEARTBEAT", timeout, lambda h: h.get_srcComponent() == 1)

    def flush(self) -> int:
        """Drop what is already waiting to be read (a backlog kept while another connection did
        the work), so what is read next is what the vehicle sends from now on; the count dropped."""
        n = 0
        while self.conn.recv_match(blocking=False) is not None:
            n += 1
        return n

    def drain(self, seconds: float) -> list:
        """Everything our vehicle sends during ``seconds`` wall (for "is X sent?" checks)."""
        start = len(self.seen)
        self.recv(["__nothing__"], seconds)
        return self.seen[start:]

    def texts(self) -> list[str]:
        """The STATUSTEXTs received so far."""
        return [x.text for x in self.seen if x.get_type() == "STATUSTEXT"]

    def wait_ready(self, timeout: float = 30.0) -> None:
        """Wait until the vehicle takes missions (after ArduPilot's boot window): a one-item
        upload is retried until accepted; the stored mission is then cleared."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            ack, _ = self.upload([item(0, M.MAV_CMD_NAV_WAYPOINT, M.MAV_FRAME_GLOBAL_INT)], 1.5)
            if ack is not None and ack.type == M.MAV_MISSION_ACCEPTED:
                self.clear()
                return
        raise TimeoutError(f"{self.url}: never accepted a mission")

    # --- parameters --------------------------------------------------------------------
    def param_read(self, name: str | None = None, index: int = -1, timeout: float = 3.0,
                   tries: int = 3):
        """PARAM_VALUE for ``name`` (or ``index`` with name None); None if never answered."""
        for _ in range(tries):
            pid = (name or "").encode()
            self.mav.param_request_read_send(self.sysid, 1, pid, index)
            if name is not None:
                cond = lambda p: _pid(p) == name  # noqa: E731
            else:
                cond = lambda p: p.param_index == index  # noqa: E731
            msg = self.recv("PARAM_VALUE", timeout, cond)
            if msg is not None:
                return msg
        return None

    def param_set(self, name: str, value: float, ptype: int, timeout: float = 3.0):
        """PARAM_SET and the PARAM_VALUE echo (None if none)."""
        for _ in range(3):
            self.mav.param_set_send(self.sysid, 1, name.encode(), value, ptype)
            msg = self.recv("PARAM_VALUE", timeout, lambda p: _pid(p) == name)
            if msg is not None:
                return msg
        return None

    def param_list(self, timeout: float = 60.0) -> dict:
        """{name: PARAM_VALUE} of a PARAM_REQUEST_LIST, missing indexes re-read by index."""
        self.mav.param_request_list_send(self.sysid, 1)
        got: dict[int, object] = {}
        total = None
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            msg = self.recv("PARAM_VALUE", 2.0)
            if msg is None:
                break
            total = msg.param_count
            if msg.param_index >= total:  # an echo of an earlier read by name
                continue
            got[msg.param_index] = msg
            if len(got) >= total:
                break
        for i in range(total or 0):
            if i not in got and time.monotonic() < end:
                msg = self.param_read(None, i)
                if msg is not None:
                    got[i] = msg
        return {_pid(p): p for p in got.values()}

    # --- missions ------------------------------------------------------------------------
    def upload(self, items, timeout: float = 20.0, answer=None):
        """Upload MISSION_ITEM_INT ``items`` (tuples of the message's fields after
        target_component, seq first); returns (final MISSION_ACK or None, request types seen).

        ``answer(seq)`` may return False to leave a request unanswered (tests of re-requests).
        """
        self.mav.mission_count_send(self.sysid, 1, len(items), M.MAV_MISSION_TYPE_MISSION)
        kinds = []
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            msg = self.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"],
                            end - time.monotonic())
            if msg is None:
                return None, kinds
            if msg.get_type() == "MISSION_ACK":
                if msg.type == M.MAV_MISSION_INVALID_SEQUENCE:
                    continue
                return msg, kinds
            kinds.append(msg.get_type())
            if answer is None or answer(msg.seq):
                self.send_item(items[msg.seq])
        return None, kinds

    def send_item(self, it) -> None:
        """One MISSION_ITEM_INT from a field tuple (seq, frame, command, current, autocontinue,
        p1..p4, x degE7, y degE7, z m)."""
        self.mav.mission_item_int_send(self.sysid, 1, *it, M.MAV_MISSION_TYPE_MISSION)

    def download(self, timeout: float = 20.0, use_int: bool = True):
        """The stored mission as a list of MISSION_ITEM_INT (or MISSION_ITEM) messages."""
        end = time.monotonic() + timeout
        count = None
        while count is None and time.monotonic() < end:
            self.mav.mission_request_list_send(self.sysid, 1, M.MAV_MISSION_TYPE_MISSION)
            count = self.recv("MISSION_COUNT", 2.0)
        if count is None:
            raise TimeoutError(f"{self.url}: no MISSION_COUNT")
        out = []
        want = "MISSION_ITEM_INT" if use_int else "MISSION_ITEM"
        for seq in range(count.count):
            got = None
            while got is None and time.monotonic() < end:
                if use_int:
                    self.mav.mission_request_int_send(self.sysid, 1, seq, 0)
                else:
                    self.mav.mission_request_send(self.sysid, 1, seq, 0)
                got = self.recv(want, 2.0, lambda i, s=seq: i.seq == s)
            if got is None:
                raise TimeoutError(f"{self.url}: no item {seq}")
            out.append(got)
        self.mav.mission_ack_send(self.sysid, 1, M.MAV_MISSION_ACCEPTED, 0)
        return out

    def clear(self, timeout: float = 5.0):
        """MISSION_CLEAR_ALL; the MISSION_ACK (None if none)."""
        self.mav.mission_clear_all_send(self.sysid, 1, M.MAV_MISSION_TYPE_MISSION)
        return self.recv("MISSION_ACK", timeout)

    # --- commands ------------------------------------------------------------------------
    def command(self, cmd: int, *params, timeout: float = 3.0):
        """COMMAND_LONG and its COMMAND_ACK (None if none)."""
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(self.sysid, 1, cmd, 0, *p)
        return self.recv("COMMAND_ACK", timeout, lambda a: a.command == cmd)

    def set_mode(self, custom_mode: int, timeout: float = 3.0):
        """MAV_CMD_DO_SET_MODE to a custom mode; the COMMAND_ACK."""
        return self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                            custom_mode, timeout=timeout)

    def stream(self, msg_id: int, hz: float):
        """MAV_CMD_SET_MESSAGE_INTERVAL for one message; the COMMAND_ACK."""
        return self.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)

    def arm(self, timeout: float = 3.0):
        """MAV_CMD_COMPONENT_ARM_DISARM arm; the COMMAND_ACK."""
        return self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout=timeout)

    def arm_when_ready(self, timeout: float = 120.0):
        """Arm, retrying every 2 s until accepted (GPS / EKF settle); the last COMMAND_ACK."""
        end = time.monotonic() + timeout
        ack = None
        while time.monotonic() < end:
            ack = self.arm()
            if ack is not None and ack.result == M.MAV_RESULT_ACCEPTED:
                return ack
            self.recv(["__none__"], 2.0)
        return ack


def _pid(p) -> str:
    pid = p.param_id
    if isinstance(pid, bytes):
        pid = pid.decode(errors="replace")
    return pid.rstrip("\x00")


def item(seq, cmd, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, p=(0.0, 0.0, 0.0, 0.0),
         lat=0.0, lon=0.0, alt=0.0, current=0):
    """A MISSION_ITEM_INT field tuple (lat / lon degrees -> degE7, alt metres)."""
    return (seq, frame, cmd, current, 1, *p, round(lat * 1e7), round(lon * 1e7), float(alt))


# --- backends ------------------------------------------------------------------------------
BACKENDS = ("mock-copter", "sitl-copter", "mock-plane", "sitl-plane")
CMAC = (-35.3632621, 149.1652374, 584.0)


class MockBackend:
    """A started sitl_mock fleet shaped like a SITL fleet (one port per vehicle, CMAC homes)."""

    sitl = False

    def __init__(self, kind: str, sysids=(1, 2, 3), heading_deg: float | None = None, **kw):
        from sitl_mock import MockFleet

        self.kind = kind
        kw.setdefault("speedup", 10.0)
        self.fleet = MockFleet(sysids=tuple(sysids), personality="ardupilot", vehicle=kind,
                               port_per_vehicle=True, homes={s: CMAC for s in sysids},
                               **kw).start()
        if heading_deg is not None:  # boot heading, as SITL's --home
            for s in sysids:
                self.fleet.vehicle(s).flight.body.heading_rad = math.radians(heading_deg)
        self.urls = [self.fleet.urls[s] for s in sysids]

    def serial_url(self, sysid: int, n: int = 1) -> str:
        return self.fleet.serial_url(sysid, n)

    def stop(self) -> None:
        self.fleet.stop()


class SitlBackend:
    """A started gcs.app.sitl.SitlFleet."""

    sitl = True

    def __init__(self, kind: str, fleet):
        self.kind, self.fleet = kind, fleet
        self.urls = fleet.urls

    def serial_url(self, sysid: int, n: int = 1) -> str:
        return self.fleet.by_sysid(sysid).serial_url(n)

    def stop(self) -> None:
        self.fleet.stop()


@pytest.fixture(params=BACKENDS)
def backend(request):
    """Each backend in turn: a fresh mock fleet (3 vehicles) or the shared SITL fleet of the
    kind (``copters`` / ``planes``, skipped with the reason where SITL is absent)."""
    source, kind = request.param.split("-")
    if source == "sitl":
        yield SitlBackend(kind, request.getfixturevalue("copters" if kind == "copter" else "planes"))
        return
    b = MockBackend(kind, serial_ports=1)
    yield b
    b.stop()


@pytest.fixture
def fresh(sitl_fleet):
    """A factory: ``fresh("sitl-plane")`` / ``fresh("mock-copter", **MockFleet options)`` gives
    a newly booted one-vehicle backend (sysid 1 at CMAC), stopped after the test.  ``wind``
    (speed m/s, from deg, turbulence m/s) is SITL's SIM_WIND_SPD / DIR / TURB from boot and the
    mock's Wind; ``heading_deg`` the boot heading of both (SITL's ``--home``)."""
    made = []

    def make(name: str, speedup: float = 10.0, wind=None, heading_deg=None, **mock_kw):
        source, kind = name.split("-")
        if source == "sitl":
            kw = {}
            if wind is not None:
                kw["params"] = dict(zip(("SIM_WIND_SPD", "SIM_WIND_DIR", "SIM_WIND_TURB"), wind))
            if heading_deg is not None:
                kw["homes"] = [CMAC + (heading_deg,)]
            return SitlBackend(kind, sitl_fleet(kind, sysids=(1,), speedup=speedup, **kw))
        mock_kw["speedup"] = speedup
        if wind is not None:
            from sitl_mock.wind import Wind
            mock_kw["wind"] = Wind(*wind)
        b = MockBackend(kind, sysids=(1,), heading_deg=heading_deg, **mock_kw)
        made.append(b)
        return b

    yield make
    for b in made:
        b.stop()

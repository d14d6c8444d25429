"""Fuzz the MAVLink side: random and truncated frames and hostile messages into the mock vehicle
(``sitl_mock.MockVehicle``, in-process, on its injected clock), and a hostile vehicle (a scripted
UDP peer answering MISSION_REQUEST with wrong seqs, absurd counts, a wrong sysid, garbage) into
the uploader (``gcs.link.uploader.upload_missions`` / ``download_mission``).

Properties: the mock never raises and still sends its HEARTBEAT afterwards; the uploader returns
(bounded by its own ``max_seconds``; a hang fails the bounded join) with a report that never says
"accepted and verified" for a vehicle that never held the mission, and names what it holds.
"""
from __future__ import annotations

import math
import select
import socket
import threading

from hypothesis import given
from hypothesis import strategies as st

from tests.support.fuzz_helpers import count, fuzz_settings, one_line
from gcs.mission.items import Mission, MissionItem
from sitl_mock import ARDUPILOT, PX4, FlightParams, MockVehicle
from sitl_mock._mav import MAVLink, mavlink2 as m
from sitl_mock.personality import with_vehicle

HOME = (-35.363261, 149.16523, 584.0)
SYSID = 7

# the messages the mock's handlers take (mission protocol, commands, modes, parameters, signing)
HANDLED = [m.MAVLink_mission_count_message, m.MAVLink_mission_item_int_message, m.MAVLink_mission_item_message,
           m.MAVLink_mission_request_int_message, m.MAVLink_mission_request_message,
           m.MAVLink_mission_request_list_message, m.MAVLink_mission_ack_message,
           m.MAVLink_mission_clear_all_message, m.MAVLink_mission_set_current_message,
           m.MAVLink_command_long_message, m.MAVLink_command_int_message, m.MAVLink_set_mode_message,
           m.MAVLink_param_set_message, m.MAVLink_param_request_read_message,
           m.MAVLink_param_request_list_message, m.MAVLink_request_data_stream_message,
           m.MAVLink_setup_signing_message, m.MAVLink_heartbeat_message]

_INT_RANGE = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-2**15, 2**15 - 1),
              "uint16_t": (0, 2**16 - 1), "int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1),
              "int64_t": (-2**63, 2**63 - 1), "uint64_t": (0, 2**64 - 1)}
_SPECIAL = {"target_system": [0, SYSID, SYSID, SYSID], "target_component": [0, 1],
            "seq": [0, 1, 2, 65535], "count": [0, 1, 65535, 700], "mission_type": [0, 1, 2, 255]}


def _field(name: str, ftype: str, length: int):
    if ftype == "char":
        return st.binary(max_size=length)
    if ftype in ("float", "double"):
        base = st.one_of(st.floats(width=32, allow_nan=True, allow_infinity=True),
                         st.sampled_from([0.0, 1.0, -1.0, 1e9, math.nan]))
    else:
        lo, hi = _INT_RANGE[ftype]
        base = st.one_of(st.integers(lo, hi), st.sampled_from([v for v in _SPECIAL.get(name, [lo, hi])
                                                               if lo <= v <= hi] or [lo]))
    return st.lists(base, min_size=length, max_size=length) if length else base


@st.composite
def hostile_message(draw):
    cls = draw(st.sampled_from(HANDLED))
    args = []
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))  # array_lengths are in wire order
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes):
        args.append(draw(_field(name, ftype, lengths[name])))
    return cls(*args)


def _pack(msg, sysid=255, comp=190) -> bytes:
    return msg.pack(MAVLink(None, srcSystem=sysid, srcComponent=comp))


@st.composite
def datagram(draw):
    """One datagram from a hostile ground side: a hostile message, cut short, corrupted, or noise."""
    kind = draw(st.sampled_from(["message", "message", "truncated", "flipped", "noise", "two"]))
    if kind == "noise":
        return draw(st.binary(max_size=300))
    frame = _pack(draw(hostile_message()), sysid=draw(st.sampled_from([255, 255, SYSID, 0])))
    if kind == "truncated":
        return frame[:draw(st.integers(0, len(frame) - 1))]
    if kind == "flipped":
        k = draw(st.integers(0, len(frame) - 1))
        return frame[:k] + bytes([frame[k] ^ draw(st.integers(1, 255))]) + frame[k + 1:]
    if kind == "two":
        return frame + _pack(draw(hostile_message()))
    return frame


class _Link:
    def __init__(self):
        self.parser = MAVLink(None)
        self.parser.robust_parsing = True
        self.types: list[str] = []

    def emit(self, data):
        self.types += [x.get_type() for x in (self.parser.parse_buffer(data) or [])]


@fuzz_settings(150)
@given(personality=st.sampled_from(["px4", "copter", "plane"]), grams=st.lists(datagram(), min_size=1, max_size=12),
       dt=st.sampled_from([0.0, 0.01, 0.5, 3.0]))
def test_fuzz_mock_vehicle_takes_any_datagram(personality, grams, dt):
    count("mavlink_mock")
    pers = PX4 if personality == "px4" else with_vehicle(ARDUPILOT, personality)
    link = _Link()
    v = MockVehicle(SYSID, pers, 100, HOME, 10.0, None, FlightParams() if personality == "px4" else None,
                    link.emit, 0.0)
    t = 0.0
    for g in grams:
        v.receive(g, t)
        t += dt
        v.tick(t)
    link.types.clear()
    for k in range(1, 40):  # a few simulated seconds on: timers of half-done transfers fire
        v.tick(t + 0.1 * k)
    assert "HEARTBEAT" in link.types, "the mock stopped sending its HEARTBEAT"


def test_fuzz_mock_setup_signing_huge_timestamp():
    """Found by the fuzz: SETUP_SIGNING with initial_timestamp 2**64 - 1 made the ArduPilot mock's
    next signed HEARTBEAT overflow its packing (the frame holds 48 bits); it keeps sending."""
    count("mavlink_mock")
    link = _Link()
    v = MockVehicle(SYSID, with_vehicle(ARDUPILOT, "copter"), 100, HOME, 10.0, None, None, link.emit, 0.0)
    v.receive(_pack(m.MAVLink_setup_signing_message(SYSID, 1, bytes(range(1, 33)), 2**64 - 1)), 0.0)
    for k in range(1, 30):
        v.tick(0.1 * k)
    assert "HEARTBEAT" in link.types


def test_fuzz_mock_vehicle_signed_rejects_noise():
    """A signing mock fed unsigned hostile frames: ignored, never raises."""
    count("mavlink_mock")
    link = _Link()
    v = MockVehicle(SYSID, with_vehicle(ARDUPILOT, "copter"), 100, HOME, 10.0, bytes(range(32)), None,
                    link.emit, 0.0)
    for k in range(200):
        v.receive(bytes([0xFD, k % 256, 0, 0, k % 7]) + bytes(k % 40), 0.01 * k)
        v.tick(0.01 * k)


# ------------------------------------------------------------------------------------ hostile vehicle

ACTIONS = ["request", "request_int", "request_wrong_seq", "request_far_seq", "ack_random", "ack_accepted",
           "count_absurd", "count_zero", "item_random", "wrong_sysid", "garbage", "truncated", "nothing"]


class HostileVehicle:
    """A UDP peer that says it is vehicle ``sysid`` and answers the mission protocol by script:
    ``script[message type]`` is a list of actions, used in turn for each message of that type."""

    def __init__(self, script: dict, hb_sysid: int = 1, autopilot: int = m.MAV_AUTOPILOT_ARDUPILOTMEGA):
        self.script = {k: list(v) for k, v in script.items()}
        self.turn = {k: 0 for k in script}
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.hb_sysid, self.autopilot = hb_sysid, autopilot
        self.peer = None
        self.stop = threading.Event()
        self.rx = MAVLink(None)
        self.rx.robust_parsing = True
        self.thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join(10)
        self.sock.close()

    def _send(self, msg, sysid=None):
        if self.peer is not None:
            self.sock.sendto(_pack(msg, sysid or self.hb_sysid, 1), self.peer)

    def _raw(self, data: bytes):
        if self.peer is not None:
            self.sock.sendto(data, self.peer)

    def _run(self):
        hb = m.MAVLink_heartbeat_message(m.MAV_TYPE_QUADROTOR, self.autopilot, 0, 0, m.MAV_STATE_STANDBY, 3)
        n = 0
        while not self.stop.is_set():
            r, _, _ = select.select([self.sock], [], [], 0.05)
            n += 1
            if n % 4 == 0:
                self._send(hb)
            if not r:
                continue
            try:
                data, self.peer = self.sock.recvfrom(4096)
            except OSError:
                return
            for msg in self.rx.parse_buffer(data) or []:
                t = msg.get_type()
                if t in self.turn and self.script[t]:
                    act = self.script[t][self.turn[t] % len(self.script[t])]
                    self.turn[t] += 1
                    self._act(act, msg)

    def _act(self, act: str, msg):
        seq = getattr(msg, "seq", getattr(msg, "count", 1) - 1)
        mt = getattr(msg, "mission_type", 0)
        tgt = (msg.get_srcSystem(), msg.get_srcComponent())
        if act == "request":
            self._send(m.MAVLink_mission_request_message(*tgt, max(0, seq) + 1 if msg.get_type() != "MISSION_COUNT"
                                                         else 0, mt))
        elif act == "request_int":
            self._send(m.MAVLink_mission_request_int_message(*tgt, 0, mt))
        elif act == "request_wrong_seq":
            self._send(m.MAVLink_mission_request_int_message(*tgt, (max(0, seq) + 2) % 65536, mt))
        elif act == "request_far_seq":
            self._send(m.MAVLink_mission_request_int_message(*tgt, 65535, mt))
        elif act == "ack_random":
            self._send(m.MAVLink_mission_ack_message(*tgt, (seq * 7 + 3) % 256, mt))
        elif act == "ack_accepted":
            self._send(m.MAVLink_mission_ack_message(*tgt, m.MAV_MISSION_ACCEPTED, mt))
        elif act == "count_absurd":
            self._send(m.MAVLink_mission_count_message(*tgt, 65535, mt))
        elif act == "count_zero":
            self._send(m.MAVLink_mission_count_message(*tgt, 0, mt))
        elif act == "item_random":
            self._send(m.MAVLink_mission_item_int_message(*tgt, max(0, seq) % 65536, 99, 60000, 0, 1, math.nan,
                                                          1e38, -1.0, 0.0, 2**31 - 1, -2**31, math.inf, mt))
        elif act == "wrong_sysid":
            self._send(m.MAVLink_mission_request_int_message(*tgt, 0, mt), sysid=self.hb_sysid + 1)
        elif act == "garbage":
            self._raw(bytes([0xFD, 9, 0, 0, 0, self.hb_sysid, 1, 40, 0, 0]) + b"\xff" * 5)
        elif act == "truncated":
            frame = _pack(m.MAVLink_mission_request_int_message(*tgt, 0, mt), self.hb_sysid, 1)
            self._raw(frame[: len(frame) // 2])


def _mission(n=3, sysid=1):
    return Mission(sysid, tuple(MissionItem(k, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT,
                                            1 if k == 0 else 0, 1, 0.0, 2.0, 0.0, 0.0, -353632610 + 1000 * k,
                                            1491652300, 50.0) for k in range(n)))


def _settings():
    from gcs.link.uploader import UploadSettings

    return UploadSettings(discover_timeout_s=0.6, rto_initial_s=0.05, rto_min_s=0.02, rto_max_s=0.1, max_retries=3,
                          min_retries=1, stall_timeout_s=0.6, upload_attempts=2, final_ack_attempts=1,
                          fast_resends=2, slow_resends=1, final_resends=2, slow_resend_s=0.1,
                          download_restart_after=2, download_restarts=1, no_space_retry_s=0.3,
                          no_space_backoff_s=0.05, heartbeat_period_s=0.2, silent_after_s=0.6)


def _bounded(fn):
    """Run ``fn`` in a thread; a hang fails here (the bound is far above the op's own limit)."""
    box = {}

    def run():
        try:
            box["value"] = fn()
        except BaseException as e:  # noqa: BLE001 - re-raised in the test thread
            box["error"] = e
    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(120)
    assert not t.is_alive(), "the uploader hung past its own max_seconds"
    if "error" in box:
        raise box["error"]
    return box["value"]


script_strategy = st.fixed_dictionaries({
    "MISSION_COUNT": st.lists(st.sampled_from(ACTIONS), min_size=1, max_size=3),
    "MISSION_ITEM_INT": st.lists(st.sampled_from(ACTIONS), min_size=1, max_size=4),
    "MISSION_REQUEST_LIST": st.lists(st.sampled_from(ACTIONS), min_size=1, max_size=2),
    "MISSION_REQUEST_INT": st.lists(st.sampled_from(ACTIONS), min_size=1, max_size=3),
    "MISSION_CLEAR_ALL": st.lists(st.sampled_from(ACTIONS), min_size=1, max_size=2),
})


@fuzz_settings(12)
@given(script=script_strategy, wrong_hb=st.booleans(),
       autopilot=st.sampled_from([m.MAV_AUTOPILOT_ARDUPILOTMEGA, m.MAV_AUTOPILOT_PX4]))
def test_fuzz_hostile_vehicle_into_uploader(script, wrong_hb, autopilot):
    """A vehicle that never holds the mission is never reported "accepted and verified"; the
    report is one line and says what the vehicle holds."""
    from gcs.link.uploader import upload_missions

    count("mavlink_uploader")
    with HostileVehicle(script, hb_sysid=2 if wrong_hb else 1, autopilot=autopilot) as v:
        reports = _bounded(lambda: upload_missions(f"udpout:127.0.0.1:{v.port}", {1: _mission()},
                                                   settings=_settings(), max_seconds=15.0))
    r = reports[1]
    assert not r.ok, f"a hostile vehicle was reported accepted and verified: {script}"
    assert one_line(r.message) and r.message
    assert r.holds is not None


@fuzz_settings(8)
@given(script=script_strategy)
def test_fuzz_hostile_vehicle_into_download(script):
    """Download from a hostile vehicle: a report, never an exception; a success only with items
    the vehicle sent."""
    from gcs.link.uploader import download_mission

    count("mavlink_uploader")
    with HostileVehicle(script) as v:
        r = _bounded(lambda: download_mission(f"udpout:127.0.0.1:{v.port}", 1, settings=_settings()))
    assert one_line(r.message) or not r.message
    if r.result.ok:
        assert all(0 <= it.seq < 65535 for it in r.items)

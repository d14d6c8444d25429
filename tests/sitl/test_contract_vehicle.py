"""Contract: HEARTBEAT, modes, telemetry streams, arming rules and signing of sitl_mock and of
real ArduPilot SITL (mock copter / SITL copter / mock plane / SITL plane)."""
from __future__ import annotations

import os

import pytest

from tests.support.contract_client import BACKENDS, M, ContractClient, backend, fresh  # noqa: F401

TYPES = {"copter": M.MAV_TYPE_QUADROTOR, "plane": M.MAV_TYPE_FIXED_WING}
# custom modes to switch through (no position needed), and the mode a fresh vehicle settles in
MODES = {"copter": ((2, 0), 0), "plane": ((5, 0), 0)}  # ALT_HOLD, STABILIZE / FBWA, MANUAL
_BASE = (M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
         | M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
# disarmed in the settled mode (Copter STABILIZE, Plane MANUAL): 81, no GUIDED flag
BASE_DISARMED = {"copter": _BASE, "plane": _BASE}
# Simulated seconds until the SITL GPS / EKF allow arming (measured ~40 s); the mock is told.
READY_S = 40.0


def test_heartbeat_type_and_modes(backend):
    modes, settled = MODES[backend.kind]
    with ContractClient(backend.urls[0], 1) as c:
        # settled: booted (SITL reports BOOT / CALIBRATING first) in its start mode
        hb = c.recv("HEARTBEAT", 30.0, lambda h: h.get_srcComponent() == 1
                    and h.custom_mode == settled and h.system_status == M.MAV_STATE_STANDBY)
        assert hb is not None
        assert (hb.type, hb.autopilot) == (TYPES[backend.kind], M.MAV_AUTOPILOT_ARDUPILOTMEGA)
        assert hb.base_mode == BASE_DISARMED[backend.kind]
        for mode in modes:
            ack = c.set_mode(mode)
            assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, mode
            assert c.recv("HEARTBEAT", 10.0, lambda h: h.custom_mode == mode) is not None, mode


@pytest.mark.parametrize("name", BACKENDS)
def test_telemetry_streams_as_the_real_one(fresh, name):
    b = fresh(name, boot_no_space_s=0.0)
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        early = [x for x in c.drain(2.0) if x.get_type() == "GLOBAL_POSITION_INT"]
        if b.kind == "copter":  # only HEARTBEAT, STATUSTEXT and a few until asked
            assert early == []
            assert c.stream(M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 2).result == M.MAV_RESULT_ACCEPTED
        else:  # ArduPlane streams at 1 Hz (simulated) from boot
            assert len(early) >= 3
            gaps = [(b2.time_boot_ms - a.time_boot_ms) for a, b2 in zip(early, early[1:])]
            assert sum(gaps) / len(gaps) == pytest.approx(1000, abs=150)
        assert c.recv("GLOBAL_POSITION_INT", 5.0) is not None
    # the request persists on the port after the client has gone
    with ContractClient(b.urls[0], 1) as c2:
        assert c2.recv("GLOBAL_POSITION_INT", 10.0) is not None


@pytest.mark.parametrize("name", BACKENDS)
def test_arming_waits_for_gps_ekf_and_mode(fresh, name):
    b = fresh(name, boot_no_space_s=0.0, ready_s=READY_S)
    with ContractClient(b.urls[0], 1) as c:
        assert c.wait_heartbeat() is not None
        early = c.arm()
        assert early is not None and early.result == M.MAV_RESULT_FAILED
        assert any(t.startswith(("Arm:", "PreArm:")) for t in c.texts() + [
            getattr(c.recv("STATUSTEXT", 3.0, lambda t: t.text.startswith("Arm")), "text", "")])
        if b.kind == "copter":
            assert c.set_mode(4).result == M.MAV_RESULT_ACCEPTED  # GUIDED
        ack = c.arm_when_ready(timeout=120.0)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        hb = c.recv("HEARTBEAT", 5.0, lambda h: h.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        assert hb is not None and hb.system_status == M.MAV_STATE_STANDBY  # ACTIVE once flying
        off = c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0)
        assert off is not None and off.result == M.MAV_RESULT_ACCEPTED
        if b.kind == "copter":  # AUTO may be entered disarmed but not armed in
            assert c.set_mode(3).result == M.MAV_RESULT_ACCEPTED
            assert c.recv("HEARTBEAT", 5.0, lambda h: h.custom_mode == 3) is not None
            refused = c.arm()  # "Arm: AUTO mode not armable" (SITL rate-limits the text)
            assert refused is not None and refused.result == M.MAV_RESULT_FAILED


@pytest.mark.parametrize("name", BACKENDS)
def test_setup_signing_first_port_unsigned_other_ports_signed(fresh, name):
    b = fresh(name, boot_no_space_s=0.0, serial_ports=1)
    key = os.urandom(32)
    with ContractClient(b.urls[0], 1) as c0:
        assert c0.wait_heartbeat() is not None
        import time
        ts = int((time.time() - 1420070400) * 100_000)
        c0.mav.setup_signing_send(1, 1, list(key), ts)
        signed = c0.recv("HEARTBEAT", 10.0, lambda h: h._header.incompat_flags
                         & M.MAVLINK_IFLAG_SIGNED)
        assert signed is not None  # the vehicle now signs what it sends
        assert c0.param_read("MAV_SYSID") is not None  # SERIAL0 still takes unsigned
        with ContractClient(b.serial_url(1, 1), 1) as c1:
            assert c1.wait_heartbeat() is not None
            assert c1.param_read("MAV_SYSID", timeout=1.5, tries=2) is None  # unsigned: ignored
        with ContractClient(b.serial_url(1, 1), 1, signing_key=key) as c1s:
            assert c1s.wait_heartbeat() is not None
            assert c1s.param_read("MAV_SYSID") is not None

"""Contract: the parameter protocol of sitl_mock and of real ArduPilot SITL.

Names, default values (frame defaults copter.parm / plane.parm) and MAV_PARAM_TYPEs as real
ArduCopter / ArduPlane SITL report them; gcs/link/vehicle_limits.py reads these to refuse plans.
"""
from __future__ import annotations

import pytest

from tests.support.contract_client import M, ContractClient, _pid, backend  # noqa: F401

I8, I16, I32, F32 = (M.MAV_PARAM_TYPE_INT8, M.MAV_PARAM_TYPE_INT16, M.MAV_PARAM_TYPE_INT32,
                     M.MAV_PARAM_TYPE_REAL32)
DEFAULTS = {
    "copter": {"WPNAV_SPEED": (1000, F32), "WPNAV_SPEED_UP": (250, F32),
               "WPNAV_SPEED_DN": (150, F32), "WPNAV_ACCEL": (250, F32),
               "WPNAV_RADIUS": (200, F32), "ANGLE_MAX": (3000, I16), "MAV_SYSID": (1, I16),
               "LAND_SPEED": (50, I16), "RTL_ALT": (1500, I32), "ARMING_CHECK": (1, I32)},
    "plane": {"AIRSPEED_MIN": (10, I16), "AIRSPEED_MAX": (30, I16),
              "AIRSPEED_CRUISE": (22, F32), "ROLL_LIMIT_DEG": (65, F32),
              "TECS_CLMB_MAX": (5, F32), "TECS_SINK_MAX": (5, F32), "WP_LOITER_RAD": (80, I16),
              "WP_RADIUS": (50, I16), "TKOFF_ALT": (50, I16), "MAV_SYSID": (1, I16),
              "PTCH_LIM_MAX_DEG": (25, F32), "NAVL1_PERIOD": (15, F32)},
}
SETTABLE = {"copter": ("WPNAV_SPEED", F32, 750.0), "plane": ("AIRSPEED_CRUISE", F32, 18.0)}
INT_SETTABLE = {"copter": ("ANGLE_MAX", I16, 4500.7, 4500.0),
                "plane": ("WP_LOITER_RAD", I16, 95.6, 95.0)}


def _client(b, sysid=1) -> ContractClient:
    c = ContractClient(b.urls[sysid - 1], sysid)
    assert c.wait_heartbeat() is not None
    return c


def test_defaults_by_name_with_real_types(backend):
    with _client(backend, 2) as c:
        for name, (value, ptype) in DEFAULTS[backend.kind].items():
            want = 2 if name == "MAV_SYSID" else value
            p = c.param_read(name)
            assert p is not None, name
            assert (p.param_value, p.param_type) == (pytest.approx(want), ptype), name
            assert p.param_index == 65535  # a read by name answers without the index


def test_read_by_index_and_list_agree(backend):
    with _client(backend) as c:
        first = c.param_read(None, 0)
        assert first is not None and (_pid(first), first.param_index) == ("FORMAT_VERSION", 0)
        n = first.param_count
        last = c.param_read(None, n - 1)
        assert last is not None and last.param_index == n - 1
        listed = c.param_list()
    assert len(listed) == n
    assert set(DEFAULTS[backend.kind]) <= set(listed)
    assert _pid(last) in listed and listed[_pid(last)].param_index == n - 1
    assert sorted(p.param_index for p in listed.values()) == list(range(n))


def test_set_echoes_and_holds_unknown_gets_no_answer(backend):
    name, ptype, value = SETTABLE[backend.kind]
    iname, itype, ivalue, istored = INT_SETTABLE[backend.kind]
    with _client(backend, 3) as c:
        old = c.param_read(name).param_value
        iold = c.param_read(iname).param_value
        try:
            echo = c.param_set(name, value, ptype)
            assert echo is not None and echo.param_value == pytest.approx(value)
            assert c.param_read(name).param_value == pytest.approx(value)
            echo = c.param_set(iname, ivalue, itype)  # integers are stored truncated
            assert echo is not None and echo.param_value == pytest.approx(istored)
        finally:
            c.param_set(name, old, ptype)
            c.param_set(iname, iold, itype)
        assert c.param_read(name).param_value == pytest.approx(old)
        assert c.param_read("NO_SUCH_PARAM", timeout=1.0, tries=1) is None
        assert c.param_set("NO_SUCH_PARAM", 1.0, F32, timeout=1.0) is None
